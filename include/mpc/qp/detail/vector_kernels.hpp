// Dot products, scaled additions and finiteness tests over contiguous
// scalars. With SIMD, Eigen's reductions; without (a Cortex-M's FPU), loops
// unrolled by four with four partial sums and fused multiply-adds where the
// target has them, which spend about half the instructions of Eigen's scalar
// reductions there. On a Cortex-M with a single-precision FPU the float
// loops move four entries with one VLDM or VSTM (fourLoads, fourStore).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace mpc::detail {

/// Whether the kernels' scalar paths fuse a·b + c into one rounding: where
/// the target has a fast fused multiply-add for Scalar (a Cortex-M4F's
/// VFMA.F32), or when MPC_FUSED_MULTIPLY_ADD asks for it (a host build that
/// must compute the same bits as such a target: examples/mcu/host).
template <typename Scalar>
constexpr bool fusedKernels() {
#if defined(MPC_FUSED_MULTIPLY_ADD)
  return true;
#else
  if constexpr (std::is_same_v<Scalar, float>) {
#if defined(__FP_FAST_FMAF)
    return true;
#endif
  } else if constexpr (std::is_same_v<Scalar, double>) {
#if defined(__FP_FAST_FMA)
    return true;
#endif
  }
  return false;
#endif
}

/// a·b + c for the kernels' scalar paths (fusedKernels()).
template <typename Scalar>
Scalar mulAdd(Scalar a, Scalar b, Scalar c) {
  if constexpr (fusedKernels<Scalar>()) {
    return std::fma(a, b, c);
  } else {
    return a * b + c;
  }
}

#if !defined(EIGEN_VECTORIZE) && defined(__GNUC__) && defined(__ARM_ARCH_PROFILE) && \
    __ARM_ARCH_PROFILE == 'M' && defined(__ARM_FP) && (__ARM_FP & 4)
#define MPC_DETAIL_FOUR_FLOAT_MOVES 1
/// Four consecutive floats from each of p and q (from p alone: fourLoad),
/// moved by one VLDMIA each (and stored by one VSTMIA, fourStore) that
/// advances the pointer: one instruction where GCC emits four VLDR or VSTR
/// (the Cortex-M4 manual lists 1 + N cycles for VLDM and VSTM, 2 for each
/// VLDR and VSTR). The registers are fixed, s8–s15 (caller-saved), for VLDM
/// needs a run of them.
inline void fourLoads(const float*& p, float (&x)[4], const float*& q, float (&y)[4]) {
  const auto& from_p = *reinterpret_cast<const float(*)[4]>(p);
  const auto& from_q = *reinterpret_cast<const float(*)[4]>(q);
  register float x0 asm("s8"), x1 asm("s9"), x2 asm("s10"), x3 asm("s11");
  register float y0 asm("s12"), y1 asm("s13"), y2 asm("s14"), y3 asm("s15");
  asm("vldmia %[p]!, {s8-s11}\n\tvldmia %[q]!, {s12-s15}"
      : [p] "+r"(p), [q] "+r"(q), "=t"(x0), "=t"(x1), "=t"(x2), "=t"(x3), "=t"(y0), "=t"(y1),
        "=t"(y2), "=t"(y3)
      : "m"(from_p), "m"(from_q));
  x[0] = x0, x[1] = x1, x[2] = x2, x[3] = x3;
  y[0] = y0, y[1] = y1, y[2] = y2, y[3] = y3;
}

inline void fourLoad(const float*& p, float (&x)[4]) {
  const auto& from_p = *reinterpret_cast<const float(*)[4]>(p);
  register float x0 asm("s8"), x1 asm("s9"), x2 asm("s10"), x3 asm("s11");
  asm("vldmia %[p]!, {s8-s11}" : [p] "+r"(p), "=t"(x0), "=t"(x1), "=t"(x2), "=t"(x3) : "m"(from_p));
  x[0] = x0, x[1] = x1, x[2] = x2, x[3] = x3;
}

inline void fourStore(float*& p, const float (&in)[4]) {
  auto& target = *reinterpret_cast<float(*)[4]>(p);
  register float y0 asm("s12") = in[0], y1 asm("s13") = in[1], y2 asm("s14") = in[2],
                    y3 asm("s15") = in[3];
  asm("vstmia %[p]!, {s12-s15}" : [p] "+r"(p), "=m"(target) : "t"(y0), "t"(y1), "t"(y2), "t"(y3));
}
#endif

template <typename Scalar>
Scalar dotProduct(const Scalar* a, const Scalar* b, int n) {
#ifdef EIGEN_VECTORIZE
  using Map = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  return Map(a, n).dot(Map(b, n));
#else
  Scalar sum[4] = {};
  int j = 0;
#ifdef MPC_DETAIL_FOUR_FLOAT_MOVES
  if constexpr (std::is_same_v<Scalar, float>) {
    const float* pa = a;
    const float* pb = b;
    for (; j + 4 <= n; j += 4) {
      float x[4], y[4];
      fourLoads(pa, x, pb, y);
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) sum[i] = mulAdd(x[i], y[i], sum[i]);
    }
  }
#endif
  for (; j + 4 <= n; j += 4) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) sum[i] = mulAdd(a[j + i], b[j + i], sum[i]);
  }
  for (; j < n; ++j) sum[0] = mulAdd(a[j], b[j], sum[0]);
  return (sum[0] + sum[1]) + (sum[2] + sum[3]);
#endif
}

/// max |a_j| over n finite entries (0 for none).
template <typename Scalar>
Scalar largestMagnitude(const Scalar* a, int n) {
#ifdef EIGEN_VECTORIZE
  if (n == 0) return Scalar(0);
  return Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(a, n).cwiseAbs().maxCoeff();
#else
  Scalar big[4] = {};
  int j = 0;
  for (; j + 4 <= n; j += 4) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) big[i] = std::max(big[i], std::abs(a[j + i]));
  }
  for (; j < n; ++j) big[0] = std::max(big[0], std::abs(a[j]));
  return std::max(std::max(big[0], big[1]), std::max(big[2], big[3]));
#endif
}

/// out += weight·a (absolute: out += weight·|a|), entry by entry. a and out
/// are one array or do not overlap: the four-float path reads four entries
/// of each before it writes.
template <bool Absolute, typename Scalar>
void addScaled(Scalar weight, const Scalar* a, int n, Scalar* out) {
#ifdef EIGEN_VECTORIZE
  for (int j = 0; j < n; ++j) out[j] += weight * (Absolute ? std::abs(a[j]) : a[j]);
#else
  int j = 0;
#ifdef MPC_DETAIL_FOUR_FLOAT_MOVES
  if constexpr (std::is_same_v<Scalar, float>) {
    const float* pa = a;
    const float* read = out;
    float* write = out;
    for (; j + 4 <= n; j += 4) {
      float x[4], y[4];
      fourLoads(pa, x, read, y);
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) y[i] = mulAdd(weight, Absolute ? std::abs(x[i]) : x[i], y[i]);
      fourStore(write, y);
    }
  }
#endif
  for (; j + 4 <= n; j += 4) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) {
      out[j + i] = mulAdd(weight, Absolute ? std::abs(a[j + i]) : a[j + i], out[j + i]);
    }
  }
  for (; j < n; ++j) out[j] = mulAdd(weight, Absolute ? std::abs(a[j]) : a[j], out[j]);
#endif
}

/// True when every entry is finite. The plain sum is finite when they all
/// are (an infinite or NaN entry makes it infinite or NaN) and costs one
/// addition an entry; a sum that is not, which finite entries can also give
/// by overflowing, is decided by Σ (x − x): exactly 0 only for finite
/// entries, and it cannot overflow.
template <typename Scalar>
bool allFiniteEntries(const Scalar* v, int n) {
#ifdef EIGEN_VECTORIZE
  if (n == 0) return true;
  const auto m = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(v, n);
  const Scalar total = m.sum();
  return total - total == Scalar(0) || (m - m).sum() == Scalar(0);
#else
  Scalar sum[4] = {};
  int j = 0;
#ifdef MPC_DETAIL_FOUR_FLOAT_MOVES
  if constexpr (std::is_same_v<Scalar, float>) {
    const float* p = v;
    for (; j + 4 <= n; j += 4) {
      float x[4];
      fourLoad(p, x);
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) sum[i] += x[i];
    }
  }
#endif
  for (; j + 4 <= n; j += 4) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) sum[i] += v[j + i];
  }
  for (; j < n; ++j) sum[0] += v[j];
  const Scalar total = (sum[0] + sum[1]) + (sum[2] + sum[3]);
  if (total - total == Scalar(0)) return true;
  Scalar zero = Scalar(0);
  for (int k = 0; k < n; ++k) zero += v[k] - v[k];
  return zero == Scalar(0);
#endif
}

/// One past the last entry of a[0, n) that is not ±0 (0 when all are).
/// Entries are tested by their bits without the sign, four at a time: an
/// integer OR and shift where a float comparison costs a compare, a flag
/// transfer and a branch (NaN, never equal to 0, is not ±0 either).
template <typename Scalar>
int nonZeroEnd(const Scalar* a, int n) {
  static_assert(std::numeric_limits<Scalar>::is_iec559, "nonZeroEnd reads IEEE 754 bits");
  using Bits = std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t>;
  static_assert(sizeof(Bits) == sizeof(Scalar), "nonZeroEnd: float or double");
  const auto magnitude = [a](int j) {
    Bits bits;
    std::memcpy(&bits, a + j, sizeof bits);
    return static_cast<Bits>(bits << 1);
  };
  int end = n;
  while (end >= 4 &&
         (magnitude(end - 1) | magnitude(end - 2) | magnitude(end - 3) | magnitude(end - 4)) == 0) {
    end -= 4;
  }
  while (end > 0 && magnitude(end - 1) == 0) --end;
  return end;
}

/// allFiniteEntries for any Eigen expression: a plain matrix by its storage,
/// anything else as one sum of x − x (which Eigen vectorises, where
/// allFinite() tests entry by entry).
template <typename Derived>
bool allFiniteSum(const Eigen::MatrixBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  if constexpr (std::is_base_of_v<Eigen::PlainObjectBase<Derived>, Derived>) {
    return allFiniteEntries(m.derived().data(), static_cast<int>(m.size()));
  } else {
    if (m.size() == 0) return true;
    return (m - m).sum() == Scalar(0);
  }
}

}  // namespace mpc::detail
