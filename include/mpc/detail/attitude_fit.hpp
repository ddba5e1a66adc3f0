// Internal least-squares helpers for calibrating the paper's affine map (eq. 23) and its
// piecewise-linear thrust variant. Calibration code: these allocate (dynamic Eigen types).
// Not part of the public API: include <mpc/attitude_calibration.hpp> instead.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>

#include <cmath>
#include <limits>

namespace mpc::detail {

template <typename Scalar>
using DynamicMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <typename Scalar>
using DynamicVector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

/// Least-squares solution of design * x ~= rhs.
///
/// Each column is scaled to unit norm first, so the rank test measures collinearity of the
/// regressors rather than their units (thrust in N next to angles in rad). A column-pivoting QR
/// then declares the problem degenerate when a pivot falls below sqrt(epsilon) times the largest
/// one, i.e. when the scaled design has a condition number beyond about 1/sqrt(epsilon).
/// @param[in,out] design  k x n, overwritten by its column-scaled copy.
/// @param[in]     rhs     k values.
/// @param[out]    solution n values; untouched when false is returned.
/// @return false when a column is zero, the design is rank deficient or the result not finite.
template <typename Scalar>
bool solveLeastSquares(DynamicMatrix<Scalar>& design, const DynamicVector<Scalar>& rhs,
                       DynamicVector<Scalar>& solution) {
  const Eigen::Index n = design.cols();
  DynamicVector<Scalar> scale(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Scalar norm = design.col(j).stableNorm();
    if (!(norm > Scalar(0)) || !std::isfinite(norm)) {
      return false;
    }
    scale(j) = Scalar(1) / norm;
    design.col(j) *= scale(j);
  }
  Eigen::ColPivHouseholderQR<DynamicMatrix<Scalar>> qr(design);
  qr.setThreshold(std::sqrt(std::numeric_limits<Scalar>::epsilon()));
  if (qr.rank() < n) {
    return false;
  }
  DynamicVector<Scalar> x = qr.solve(rhs).cwiseProduct(scale);
  if (!x.allFinite()) {
    return false;
  }
  solution = x;
  return true;
}

/// Root-mean-square of design * solution - rhs without overflow of its squares (stableNorm);
/// not finite only when a residual itself overflows.
template <typename Scalar>
Scalar residualRms(const DynamicMatrix<Scalar>& design, const DynamicVector<Scalar>& solution,
                   const DynamicVector<Scalar>& rhs) {
  const DynamicVector<Scalar> residual = design * solution - rhs;
  return residual.stableNorm() / std::sqrt(static_cast<Scalar>(rhs.size()));
}

/// Straight-line fit y ~= slope * x + intercept over k >= 2 points.
/// @param[out] rms root-mean-square residual of the fit.
/// @return false when the x values are (numerically) all equal, i.e. the slope is
///         undetermined, or, with `overflow` set, when a residual is beyond the range.
template <typename Scalar>
bool fitLine(const DynamicVector<Scalar>& x, const DynamicVector<Scalar>& y, Scalar& slope,
             Scalar& intercept, Scalar& rms, bool& overflow) {
  const Eigen::Index k = x.size();
  DynamicMatrix<Scalar> design(k, 2);
  design.col(0) = x;
  design.col(1).setOnes();
  DynamicVector<Scalar> solution;
  DynamicMatrix<Scalar> work = design;
  if (!solveLeastSquares(work, y, solution)) {
    return false;
  }
  slope = solution(0);
  intercept = solution(1);
  rms = residualRms(design, solution, y);
  overflow = !std::isfinite(rms);
  return !overflow;
}

}  // namespace mpc::detail
