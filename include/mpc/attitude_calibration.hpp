// Least-squares calibration of the paper's affine map (eq. 23) from logged flight samples:
// straight lines per axis, and a piecewise-linear thrust curve. Set-up code, not the control
// loop: these functions allocate, and this header is not part of <mpc/mpc.hpp>.
#pragma once

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/detail/attitude_fit.hpp>
#include <mpc/detail/attitude_geometry.hpp>

#include <Eigen/Core>

#include <cmath>

namespace mpc {

/// Result of fitAffine().
template <typename Scalar = double>
struct AffineFit {
  /// Outcome; coefficients and residuals are meaningful only when succeeded(status).
  AttitudeMapStatus status = AttitudeMapStatus::NotRun;
  /// Fitted coefficients (thrust_curve unused); the struct defaults when the fit failed.
  AffineCoefficients<Scalar> coefficients{};
  /// RMS of the residual per axis (heading-frame x, y, and z), m/s^2; zero when the fit failed.
  Eigen::Matrix<Scalar, 3, 1> residual_rms = Eigen::Matrix<Scalar, 3, 1>::Zero();
  /// Number of samples used.
  int samples = 0;
};

/// Result of fitPiecewiseThrust().
template <typename Scalar = double>
struct PiecewiseThrustFit {
  /// Outcome; NotMonotone still fills curve and residual_rms for inspection.
  AttitudeMapStatus status = AttitudeMapStatus::NotRun;
  /// Fitted curve (count = 0 when the fit failed before solving).
  PiecewiseThrustCurve<Scalar> curve{};
  /// RMS of the vertical-acceleration residual, m/s^2.
  Scalar residual_rms = Scalar(0);
  /// Number of samples used.
  int samples = 0;
};

/// Least-squares fit of the paper's affine coefficients (eq. 23) from logged samples.
/// Sample i: attitude (roll, pitch, yaw), thrust T (N), measured world acceleration (m/s^2).
/// Each sample's horizontal acceleration is rotated into its heading frame by Rz(-yaw); then
/// three independent straight lines are fitted: a_x over pitch, a_y over roll, a_z over T.
/// Allocates (calibration, not the control loop). Cost O(k).
/// @param[in]  attitudes     k x 3 [roll, pitch, yaw], rad.
/// @param[in]  thrusts       k values (row or column vector), N.
/// @param[in]  accelerations k x 3 world accelerations, m/s^2.
/// @param[out] out           coefficients, per-axis residual RMS and sample count.
/// @return Success; InvalidInput (sizes, NaN/Inf, or a sample whose rotation into its heading
///         frame, or a residual, is beyond the range); TooFewSamples (k < 3); DegenerateSamples
///         (pitch, roll or thrust does not vary: the slope is undetermined); NotMonotone (fitted
///         m_z <= 0 or m_x, m_y = 0: the map could not be inverted; coefficients still written).
template <typename DerivedAttitude, typename DerivedThrust, typename DerivedAcceleration,
          typename Scalar>
AttitudeMapStatus fitAffine(const Eigen::MatrixBase<DerivedAttitude>& attitudes,
                            const Eigen::MatrixBase<DerivedThrust>& thrusts,
                            const Eigen::MatrixBase<DerivedAcceleration>& accelerations,
                            AffineFit<Scalar>& out);

/// Continuous piecewise-linear least-squares fit of a_z over T with given breakpoints (the
/// paper's suggestion for a non-linear thrust curve). The unknowns are a_z at the breakpoints
/// (hat-function basis); samples beyond the end breakpoints use the extended end segments.
/// Allocates (calibration). Cost O(k n^2) for n breakpoints.
/// @param[in]  thrusts                k values, N.
/// @param[in]  vertical_accelerations k measured a_z, m/s^2 (same order).
/// @param[in]  breakpoints            2 ... PiecewiseThrustCurve::max_breakpoints thrusts, N,
///                                    strictly increasing.
/// @param[out] out                    curve, residual RMS and sample count.
/// The inputs may be views of `out`'s own curve (a refit from its breakpoints).
/// @return Success; InvalidInput (sizes, NaN/Inf, bad breakpoints, a residual beyond the
///         range); TooFewSamples (k <= n);
///         DegenerateSamples (some breakpoint value undetermined, e.g. an empty stretch);
///         NotMonotone (the fitted a_z does not strictly increase: not invertible).
template <typename DerivedThrust, typename DerivedAcceleration, typename DerivedBreakpoints,
          typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(
    const Eigen::MatrixBase<DerivedThrust>& thrusts,
    const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
    const Eigen::MatrixBase<DerivedBreakpoints>& breakpoints, PiecewiseThrustFit<Scalar>& out);

/// As above with `segments` equal segments between the smallest and largest sample thrust
/// (segments + 1 breakpoints, 1 <= segments < max_breakpoints, else InvalidInput);
/// DegenerateSamples when the thrusts are too close together for that many distinct
/// breakpoints (all equal included).
template <typename DerivedThrust, typename DerivedAcceleration, typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(
    const Eigen::MatrixBase<DerivedThrust>& thrusts,
    const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations, int segments,
    PiecewiseThrustFit<Scalar>& out);

namespace detail {

/// Copies a row or column vector of `expected` entries into a column vector; false otherwise.
template <typename Derived, typename Scalar>
bool copyVector(const Eigen::MatrixBase<Derived>& in, Eigen::Index expected,
                DynamicVector<Scalar>& out) {
  if (in.size() != expected || (in.rows() != 1 && in.cols() != 1)) {
    return false;
  }
  out.resize(expected);
  for (Eigen::Index i = 0; i < expected; ++i) {
    out(i) = static_cast<Scalar>(in.cols() == 1 ? in(i, 0) : in(0, i));
  }
  return true;
}

}  // namespace detail

template <typename DerivedAttitude, typename DerivedThrust, typename DerivedAcceleration,
          typename Scalar>
AttitudeMapStatus fitAffine(const Eigen::MatrixBase<DerivedAttitude>& attitudes,
                            const Eigen::MatrixBase<DerivedThrust>& thrusts,
                            const Eigen::MatrixBase<DerivedAcceleration>& accelerations,
                            AffineFit<Scalar>& out) {
  out = AffineFit<Scalar>{};
  const Eigen::Index k = attitudes.rows();
  detail::DynamicVector<Scalar> thrust;
  if (attitudes.cols() != 3 || accelerations.cols() != 3 || accelerations.rows() != k ||
      !detail::copyVector(thrusts, k, thrust)) {
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  out.samples = static_cast<int>(k);
  detail::DynamicVector<Scalar> roll(k), pitch(k), a_x(k), a_y(k), a_z(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    roll(i) = static_cast<Scalar>(attitudes(i, 0));
    pitch(i) = static_cast<Scalar>(attitudes(i, 1));
    const Scalar yaw = static_cast<Scalar>(attitudes(i, 2));
    const Scalar wx = static_cast<Scalar>(accelerations(i, 0));
    const Scalar wy = static_cast<Scalar>(accelerations(i, 1));
    // Heading frame of sample i: eq. 23 relates pitch to the acceleration along the nose.
    a_x(i) = std::cos(yaw) * wx + std::sin(yaw) * wy;
    a_y(i) = -std::sin(yaw) * wx + std::cos(yaw) * wy;
    a_z(i) = static_cast<Scalar>(accelerations(i, 2));
    // Finite samples whose rotation overflows are out of range too.
    if (!detail::allFiniteScalars(roll(i), pitch(i), yaw, thrust(i), a_x(i), a_y(i), a_z(i))) {
      return out.status = AttitudeMapStatus::InvalidInput;
    }
  }
  if (k < 3) {  // two unknowns per line plus one degree of freedom for a residual
    return out.status = AttitudeMapStatus::TooFewSamples;
  }
  AffineCoefficients<Scalar> c{};
  Eigen::Matrix<Scalar, 3, 1> rms;
  bool overflow = false;
  if (!detail::fitLine(pitch, a_x, c.m_x, c.c_x, rms(0), overflow) ||
      !detail::fitLine(roll, a_y, c.m_y, c.c_y, rms(1), overflow) ||
      !detail::fitLine(thrust, a_z, c.m_z, c.c_z, rms(2), overflow)) {
    return out.status =
               overflow ? AttitudeMapStatus::InvalidInput : AttitudeMapStatus::DegenerateSamples;
  }
  out.coefficients = c;
  out.residual_rms = rms;
  const bool invertible = c.m_x != Scalar(0) && c.m_y != Scalar(0) && c.m_z > Scalar(0);
  return out.status = invertible ? AttitudeMapStatus::Success : AttitudeMapStatus::NotMonotone;
}

template <typename DerivedThrust, typename DerivedAcceleration, typename DerivedBreakpoints,
          typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(
    const Eigen::MatrixBase<DerivedThrust>& thrusts,
    const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
    const Eigen::MatrixBase<DerivedBreakpoints>& breakpoints, PiecewiseThrustFit<Scalar>& out) {
  constexpr int max_n = PiecewiseThrustCurve<Scalar>::max_breakpoints;
  const Eigen::Index k = thrusts.size();
  const Eigen::Index n = breakpoints.size();
  detail::DynamicVector<Scalar> thrust, a_z, knots;
  // The inputs are copied before `out` is reset: they may be its own curve (a refit).
  const bool copied = n >= 2 && n <= max_n && detail::copyVector(thrusts, k, thrust) &&
                      detail::copyVector(vertical_accelerations, k, a_z) &&
                      detail::copyVector(breakpoints, n, knots);
  out = PiecewiseThrustFit<Scalar>{};
  if (!copied || !thrust.allFinite() || !a_z.allFinite() || !knots.allFinite()) {
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  for (Eigen::Index j = 1; j < n; ++j) {
    if (!(knots(j) > knots(j - 1))) {
      return out.status = AttitudeMapStatus::InvalidInput;
    }
  }
  out.samples = static_cast<int>(k);
  if (k <= n) {  // n unknowns plus one degree of freedom for a residual
    return out.status = AttitudeMapStatus::TooFewSamples;
  }
  // Hat-function design: a sample in segment [b_j, b_j+1] (end segments extended) has weight
  // (1 - w) on value j and w on value j+1, w = (T - b_j) / (b_j+1 - b_j). Continuity is built in.
  detail::DynamicMatrix<Scalar> design = detail::DynamicMatrix<Scalar>::Zero(k, n);
  for (Eigen::Index i = 0; i < k; ++i) {
    Eigen::Index j = 0;
    while (j + 2 < n && thrust(i) > knots(j + 1)) {
      ++j;
    }
    const Scalar w = (thrust(i) - knots(j)) / (knots(j + 1) - knots(j));
    design(i, j) = Scalar(1) - w;
    design(i, j + 1) = w;
  }
  detail::DynamicMatrix<Scalar> work = design;
  detail::DynamicVector<Scalar> values;
  if (!detail::solveLeastSquares(work, a_z, values)) {
    return out.status = AttitudeMapStatus::DegenerateSamples;
  }
  out.curve.count = static_cast<int>(n);
  out.curve.thrust.head(n) = knots;
  out.curve.acceleration.head(n) = values;
  const Scalar rms = detail::residualRms(design, values, a_z);
  if (!std::isfinite(rms)) {  // a residual beyond the range: samples out of range
    out.curve = PiecewiseThrustCurve<Scalar>{};
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  out.residual_rms = rms;
  for (Eigen::Index j = 1; j < n; ++j) {
    if (!(values(j) > values(j - 1))) {
      return out.status = AttitudeMapStatus::NotMonotone;
    }
  }
  return out.status = AttitudeMapStatus::Success;
}

template <typename DerivedThrust, typename DerivedAcceleration, typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(
    const Eigen::MatrixBase<DerivedThrust>& thrusts,
    const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations, int segments,
    PiecewiseThrustFit<Scalar>& out) {
  detail::DynamicVector<Scalar> thrust, a_z;
  const bool copied = detail::copyVector(thrusts, thrusts.size(), thrust) &&
                      detail::copyVector(vertical_accelerations, thrust.size(), a_z);
  out = PiecewiseThrustFit<Scalar>{};
  if (segments < 1 || segments >= PiecewiseThrustCurve<Scalar>::max_breakpoints || !copied ||
      !thrust.allFinite()) {
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  if (thrust.size() <= segments + 1) {
    out.samples = static_cast<int>(thrust.size());
    return out.status = AttitudeMapStatus::TooFewSamples;
  }
  const Scalar lo = thrust.minCoeff();
  const Scalar hi = thrust.maxCoeff();
  const detail::DynamicVector<Scalar> knots =
      detail::DynamicVector<Scalar>::LinSpaced(segments + 1, lo, hi);
  if (!knots.allFinite()) {  // a spread beyond the range
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  // Every sample at one thrust, or a spread too small for distinct breakpoints: no slope to fit.
  for (Eigen::Index j = 1; j < knots.size(); ++j) {
    if (!(knots(j) > knots(j - 1))) {
      out.samples = static_cast<int>(thrust.size());
      return out.status = AttitudeMapStatus::DegenerateSamples;
    }
  }
  return fitPiecewiseThrust(thrust, a_z, knots, out);
}

}  // namespace mpc
