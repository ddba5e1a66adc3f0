// Dot products, scaled additions and finiteness tests over contiguous
// scalars. With SIMD, Eigen's reductions; without (a Cortex-M's FPU), loops
// unrolled by four with four partial sums and fused multiply-adds where the
// target has them, which spend about half the instructions of Eigen's scalar
// reductions there.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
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

template <typename Scalar>
Scalar dotProduct(const Scalar* a, const Scalar* b, int n) {
#ifdef EIGEN_VECTORIZE
  using Map = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  return Map(a, n).dot(Map(b, n));
#else
  Scalar sum[4] = {};
  int j = 0;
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

/// out += weight·a (absolute: out += weight·|a|), entry by entry.
template <bool Absolute, typename Scalar>
void addScaled(Scalar weight, const Scalar* a, int n, Scalar* out) {
#ifdef EIGEN_VECTORIZE
  for (int j = 0; j < n; ++j) out[j] += weight * (Absolute ? std::abs(a[j]) : a[j]);
#else
  int j = 0;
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
