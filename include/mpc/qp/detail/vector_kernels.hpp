// Dot products and finiteness tests over contiguous scalars. With SIMD,
// Eigen's reductions; without (a Cortex-M's FPU), loops unrolled by four with
// four partial sums, which spend about half the instructions of Eigen's scalar
// reductions there.
#pragma once

#include <Eigen/Core>

#include <type_traits>

namespace mpc::detail {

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
    for (int i = 0; i < 4; ++i) sum[i] += a[j + i] * b[j + i];
  }
  for (; j < n; ++j) sum[0] += a[j] * b[j];
  return (sum[0] + sum[1]) + (sum[2] + sum[3]);
#endif
}

/// True when every entry is finite: x − x is 0 for finite x and NaN for ±Inf
/// and NaN, so the sum is exactly 0 only then (and cannot overflow).
template <typename Scalar>
bool allFiniteEntries(const Scalar* v, int n) {
#ifdef EIGEN_VECTORIZE
  if (n == 0) return true;
  const auto m = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(v, n);
  return (m - m).sum() == Scalar(0);
#else
  Scalar sum[4] = {};
  int j = 0;
  for (; j + 4 <= n; j += 4) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) sum[i] += v[j + i] - v[j + i];
  }
  for (; j < n; ++j) sum[0] += v[j] - v[j];
  return (sum[0] + sum[1]) + (sum[2] + sum[3]) == Scalar(0);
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
