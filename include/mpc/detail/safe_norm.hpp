// Euclidean norms without overflow or underflow in the squares, for the
// distances and errors the library reports (a sphere 2⁶⁰⁰ m away is 2⁶⁰⁰ m
// away, not infinitely far).
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <limits>

namespace mpc::detail {

/// ‖v‖∞·‖v/‖v‖∞‖: no square overflows or underflows.
template <typename Scalar, int Rows>
Scalar scaledNorm(const Eigen::Matrix<Scalar, Rows, 1>& v) {
  const Scalar scale = v.cwiseAbs().maxCoeff();
  if (!(scale > Scalar(0)) || !std::isfinite(scale)) return scale;
  return scale * (v / scale).norm();
}

/// ‖v‖: the plain norm when its square is comfortably normal and finite,
/// else scaledNorm.
template <typename Derived>
inline typename Derived::Scalar safeNorm(const Eigen::MatrixBase<Derived>& v) {
  using Scalar = typename Derived::Scalar;
  const Scalar squared = v.squaredNorm();
  if (squared < std::numeric_limits<Scalar>::max() / Scalar(4) &&
      squared > std::numeric_limits<Scalar>::min() * Scalar(4)) {
    return std::sqrt(squared);
  }
  return scaledNorm(typename Derived::PlainObject(v));
}

}  // namespace mpc::detail
