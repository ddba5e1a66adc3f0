// Acceleration -> attitude and collective thrust for a flight controller (paper eq. 22-23):
// the paper's per-axis affine map, the exact rigid-body map with tilt/thrust limits, its least-
// squares calibration (affine and piecewise-linear thrust), and conversion to PX4 NED/FRD setpoints.
#pragma once

#include "detail/attitude_fit.hpp"
#include "detail/attitude_geometry.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

/// \file
///
/// Frames and signs (used by every function in this header unless said otherwise)
/// ------------------------------------------------------------------------------
/// * World frame W: right-handed, z up, gravity g along -z. x is "forward" at yaw 0. By default
///   (WorldFrame::EastNorthUp) x = east, y = north, z = up (ROS REP-103 / MAVROS ENU); the
///   alternative WorldFrame::NorthWestUp reads x = north, y = west. Only toNedFrd() cares which.
/// * Body frame B: FLU, x forward, y left, z up. Collective thrust T >= 0 acts along +z_B.
/// * Attitude: ZYX Euler angles (yaw psi, then pitch theta, then roll phi, each about the current
///   axis), R_WB = Rz(psi) Ry(theta) Rx(phi), mapping body vectors to world vectors. The
///   quaternion in AttitudeCommand is the same rotation (Hamilton, q = q_z q_y q_x).
/// * Body z in world: R_WB e_z = (cos phi sin theta cos psi + sin phi sin psi,
///                                cos phi sin theta sin psi - sin phi cos psi,
///                                cos phi cos theta).
/// * Signs at psi = 0: positive pitch tilts the thrust toward +x, so level-altitude flight with
///   pitch theta accelerates at a_x = g tan(theta); positive roll tilts the thrust toward -y
///   (right-hand rule about +x). Hence a pure +x acceleration gives theta > 0, phi = 0 and a pure
///   +y acceleration gives phi < 0, theta = 0. For yaw psi != 0 the same holds in the heading
///   frame (world frame turned by psi about z): horizontal accelerations are first rotated by
///   Rz(-psi).
/// * Rigid-body force model (the inverse of the exact map, and the model of src/ plants):
///   a = (T / m) R_WB e_z - g e_z.
/// * Units: angles rad, thrust N, acceleration m/s^2. Normalised thrust follows PX4: with
///   hover_thrust_normalised h, normalised = h * T / (m g), clipped to [0, 1].
///
/// Conventions of the public API: every call that computes something returns an
/// AttitudeMapStatus (succeeded() tells usable from failed), and never writes a NaN or Inf.
/// The per-call functions (exact, affine, acceleration, toNedFrd) use fixed-size storage only and
/// do not allocate; the calibration functions (fitAffine, fitPiecewiseThrust) allocate.

namespace mpc {

/// Outcome of a map, conversion or calibration call. Positive values mean the output is the
/// answer (possibly limited), zero means nothing was run, negative values are failures whose
/// outputs are the documented finite fallbacks.
enum class AttitudeMapStatus : int {
  Success = 1,               ///< output is the exact (or fitted) answer
  Limited = 2,               ///< output valid, but a tilt or thrust limit changed it
  NotRun = 0,                ///< initial value of result structs
  InvalidInput = -1,         ///< NaN/Inf or overflowing input, or mismatched sample sizes
  InvalidSettings = -2,      ///< the map's settings failed validate()
  InvalidCoefficients = -3,  ///< affine coefficients failed validate()
  BelowFreeFall = -4,        ///< commanded downward acceleration reaches free fall (t . e_z <= 0)
  TooFewSamples = -5,        ///< calibration needs more samples than unknowns
  DegenerateSamples = -6,    ///< calibration samples collinear / not spread over the unknowns
  NotMonotone = -7           ///< fitted relation not strictly monotone, so it cannot be inverted
};

/// True for statuses whose output is the (possibly limited) answer: Success and Limited.
constexpr bool succeeded(AttitudeMapStatus status) { return static_cast<int>(status) > 0; }

/// Short English description of a status (static storage, never null).
constexpr const char* toString(AttitudeMapStatus status) {
  switch (status) {
    case AttitudeMapStatus::Success: return "success";
    case AttitudeMapStatus::Limited: return "success, limited by tilt or thrust limits";
    case AttitudeMapStatus::NotRun: return "not run";
    case AttitudeMapStatus::InvalidInput: return "invalid input (NaN/Inf or wrong sizes)";
    case AttitudeMapStatus::InvalidSettings: return "invalid map settings";
    case AttitudeMapStatus::InvalidCoefficients: return "invalid affine coefficients";
    case AttitudeMapStatus::BelowFreeFall: return "commanded acceleration below free fall";
    case AttitudeMapStatus::TooFewSamples: return "too few samples";
    case AttitudeMapStatus::DegenerateSamples: return "degenerate (collinear) samples";
    case AttitudeMapStatus::NotMonotone: return "fitted relation not monotone, not invertible";
  }
  return "unknown status";
}

/// Which axes the library's world frame has, for the conversion to NED (see toNedFrd()).
enum class WorldFrame {
  EastNorthUp,  ///< x east, y north, z up (ROS/MAVROS ENU); yaw 0 faces east (NED yaw +90 deg)
  NorthWestUp   ///< x north, y west, z up; yaw 0 faces north (NED yaw 0)
};

/// Vehicle parameters and limits of AttitudeThrustMap. Check with validate().
/// \tparam Scalar float or double.
template <typename Scalar = double>
struct AttitudeThrustMapSettings {
  // Vehicle
  /// Vehicle mass m, kg, > 0.
  Scalar mass = Scalar(1);
  /// Gravitational acceleration g, m/s^2, > 0, acting along world -z.
  Scalar gravity = Scalar(9.81);
  /// Thrust the vehicle needs to hover, as a normalised thrust in (0, 1] (PX4 MPC_THR_HOVER).
  Scalar hover_thrust_normalised = Scalar(0.5);

  // Limits
  /// Largest angle between body z and world z, rad, in [0, pi/2) (default 35 deg).
  Scalar max_tilt = Scalar(35) * detail::pi<Scalar>() / Scalar(180);
  /// Smallest collective thrust, N, in [0, m g].
  Scalar min_thrust = Scalar(1);
  /// Largest collective thrust, N, at least m g (default 2 m g for the default mass, g and hover).
  Scalar max_thrust = Scalar(19.62);
};

/// Success when the settings are usable, InvalidSettings otherwise: every value finite,
/// mass > 0, gravity > 0, 0 <= max_tilt < pi/2 (with a finite tangent),
/// 0 <= min_thrust <= m g <= max_thrust with min_thrust < max_thrust and
/// 2·max_thrust² finite, and
/// 0 < hover_thrust_normalised <= 1. Update together with AttitudeThrustMapSettings.
template <typename Scalar>
AttitudeMapStatus validate(const AttitudeThrustMapSettings<Scalar>& s) {
  const auto bad = AttitudeMapStatus::InvalidSettings;
  if (!detail::allFiniteScalars(s.mass, s.gravity, s.hover_thrust_normalised, s.max_tilt,
                                s.min_thrust, s.max_thrust)) {
    return bad;
  }
  if (!(s.mass > Scalar(0)) || !(s.gravity > Scalar(0))) {
    return bad;
  }
  const Scalar tan_tilt = std::tan(s.max_tilt);
  if (!(s.max_tilt >= Scalar(0)) || !(s.max_tilt < detail::pi<Scalar>() / Scalar(2)) ||
      !std::isfinite(tan_tilt) || !(tan_tilt >= Scalar(0))) {
    return bad;
  }
  const Scalar hover = s.mass * s.gravity;
  if (!(s.min_thrust >= Scalar(0)) || !(s.min_thrust < s.max_thrust) || !std::isfinite(hover) ||
      !(hover >= s.min_thrust) || !(hover <= s.max_thrust)) {
    return bad;
  }
  // The thrust cap compares squares (|t|² ≤ max_thrust²): they must exist.
  if (!std::isfinite(Scalar(2) * s.max_thrust * s.max_thrust)) return bad;
  if (!(s.hover_thrust_normalised > Scalar(0)) || !(s.hover_thrust_normalised <= Scalar(1))) {
    return bad;
  }
  return AttitudeMapStatus::Success;
}

/// Attitude and collective-thrust setpoint in the library's frames (see the file comment).
/// Functions that read a command (acceleration(), toNedFrd(), the plants in src/) use roll,
/// pitch, yaw and thrust; attitude and thrust_normalised are derived outputs.
template <typename Scalar = double>
struct AttitudeCommand {
  /// Roll phi about body x, rad (positive tilts thrust toward world -y at yaw 0).
  Scalar roll = Scalar(0);
  /// Pitch theta about body y, rad (positive tilts thrust toward world +x at yaw 0).
  Scalar pitch = Scalar(0);
  /// Yaw psi about world z, rad, in (-pi, pi].
  Scalar yaw = Scalar(0);
  /// Collective thrust T along body +z, N.
  Scalar thrust = Scalar(0);
  /// Normalised thrust hover_thrust_normalised * T / (m g), clipped to [0, 1].
  Scalar thrust_normalised = Scalar(0);
  /// R_WB = Rz(yaw) Ry(pitch) Rx(roll) as a unit quaternion (body FLU -> world).
  Eigen::Quaternion<Scalar> attitude = Eigen::Quaternion<Scalar>::Identity();
  /// True when the output differs from the exact answer: a limit was applied or a fallback used.
  bool limited = false;
};

/// The same setpoint in PX4 / MAVLink SET_ATTITUDE_TARGET conventions: world NED, body FRD.
template <typename Scalar = double>
struct NedFrdSetpoint {
  /// Rotation body FRD -> world NED, Hamilton, w >= 0. MAVLink q[4] = {w, x, y, z}.
  Eigen::Quaternion<Scalar> attitude = Eigen::Quaternion<Scalar>::Identity();
  /// NED/FRD roll, rad (ZYX Euler of `attitude`; positive = right side down), in (-pi, pi].
  Scalar roll = Scalar(0);
  /// NED/FRD pitch, rad (positive = nose up), in (-pi, pi].
  Scalar pitch = Scalar(0);
  /// NED/FRD yaw, rad (heading from north toward east), in (-pi, pi].
  Scalar yaw = Scalar(0);
  /// Thrust force along body FRD z, N; thrust pushes up so this is -T <= 0.
  Scalar thrust_body_z = Scalar(0);
  /// Normalised thrust in [0, 1]: MAVLink SET_ATTITUDE_TARGET.thrust.
  Scalar thrust_normalised = Scalar(0);
  /// (0, 0, -thrust_normalised): MAVLink thrust_body[3] / PX4 vehicle_attitude_setpoint.thrust_body.
  Eigen::Matrix<Scalar, 3, 1> thrust_body_normalised = Eigen::Matrix<Scalar, 3, 1>::Zero();
};

/// Continuous piecewise-linear vertical acceleration a_z(T) through `count` breakpoints, extended
/// linearly beyond the end ones. Both columns strictly increasing makes it invertible.
template <typename Scalar = double>
struct PiecewiseThrustCurve {
  /// Capacity: most breakpoints a curve can hold (so maps stay allocation-free).
  static constexpr int max_breakpoints = 16;
  /// Breakpoints in use: 0 = no curve (the affine m_z, c_z apply), else 2 ... max_breakpoints.
  int count = 0;
  /// Thrust at each breakpoint, N, strictly increasing (first `count` entries used).
  Eigen::Matrix<Scalar, max_breakpoints, 1> thrust = Eigen::Matrix<Scalar, max_breakpoints, 1>::Zero();
  /// Vertical acceleration at each breakpoint, m/s^2, strictly increasing for the map's inverse.
  Eigen::Matrix<Scalar, max_breakpoints, 1> acceleration =
      Eigen::Matrix<Scalar, max_breakpoints, 1>::Zero();
};

/// Coefficients of the paper's eq. 23, per axis in the heading frame (yaw 0: the world frame):
/// a_x = m_x theta + c_x, a_y = m_y phi + c_y, a_z = m_z T + c_z (or thrust_curve when set).
/// The defaults are the small-angle limit of the rigid body for m = 1 kg, g = 9.81 m/s^2;
/// AttitudeThrustMap::smallAngleCoefficients() gives them for the actual vehicle.
template <typename Scalar = double>
struct AffineCoefficients {
  /// Slope of a_x over pitch, m/s^2/rad (small-angle rigid body: g).
  Scalar m_x = Scalar(9.81);
  /// Slope of a_y over roll, m/s^2/rad (small-angle rigid body: -g).
  Scalar m_y = Scalar(-9.81);
  /// Slope of a_z over thrust, m/s^2/N (rigid body: 1/m); > 0.
  Scalar m_z = Scalar(1);
  /// Offset of a_x, m/s^2 (rigid body: 0).
  Scalar c_x = Scalar(0);
  /// Offset of a_y, m/s^2 (rigid body: 0).
  Scalar c_y = Scalar(0);
  /// Offset of a_z, m/s^2 (rigid body: -g).
  Scalar c_z = Scalar(-9.81);
  /// Optional non-linear thrust curve; when count > 0 it replaces m_z, c_z.
  PiecewiseThrustCurve<Scalar> thrust_curve{};
};

/// Success when the coefficients can be inverted, InvalidCoefficients otherwise: all finite,
/// m_x != 0, m_y != 0, m_z > 0, and a thrust curve (if count > 0) with 2 <= count <=
/// max_breakpoints and both columns finite and strictly increasing.
template <typename Scalar>
AttitudeMapStatus validate(const AffineCoefficients<Scalar>& c) {
  const auto bad = AttitudeMapStatus::InvalidCoefficients;
  if (!detail::allFiniteScalars(c.m_x, c.m_y, c.m_z, c.c_x, c.c_y, c.c_z)) {
    return bad;
  }
  if (c.m_x == Scalar(0) || c.m_y == Scalar(0) || !(c.m_z > Scalar(0))) {
    return bad;
  }
  const auto& curve = c.thrust_curve;
  if (curve.count == 0) {
    return AttitudeMapStatus::Success;
  }
  if (curve.count < 2 || curve.count > PiecewiseThrustCurve<Scalar>::max_breakpoints) {
    return bad;
  }
  for (int j = 0; j < curve.count; ++j) {
    if (!detail::allFiniteScalars(curve.thrust(j), curve.acceleration(j))) {
      return bad;
    }
    if (j > 0 && (!(curve.thrust(j) > curve.thrust(j - 1)) ||
                  !(curve.acceleration(j) > curve.acceleration(j - 1)))) {
      return bad;
    }
  }
  return AttitudeMapStatus::Success;
}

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

/// Maps a world-frame acceleration command u (the MPC input) to roll, pitch, yaw and collective
/// thrust, exactly for a rigid body (exact()) or with the paper's affine fit (affine(), eq. 23).
///
/// exact(): the thrust vector t = m (u + g e_z) (world), T = |t|, and the attitude whose body z
/// points along t for the requested yaw. Limits keep altitude first:
///   1. t_z = m (u_z + g). If t_z <= 0 the command asks to fall faster than free fall: status
///      BelowFreeFall, output level attitude with min_thrust.
///   2. t_z is clipped into [min_thrust, max_thrust].
///   3. Only the horizontal part is shrunk (direction kept) so that the tilt <= max_tilt, i.e.
///      |t_h| <= t_z tan(max_tilt), and |t| <= max_thrust, i.e. |t_h| <= sqrt(max^2 - t_z^2).
///   Then min_thrust <= t_z <= T <= max_thrust, and the status is Limited if any step changed t.
///
/// affine(): theta = (a_x - c_x) / m_x, phi = (a_y - c_y) / m_y, T = (a_z - c_z) / m_z (or the
/// inverse thrust curve), accelerations in the heading frame; T <= 0 gives BelowFreeFall as
/// above, T is clipped to [min_thrust, max_thrust], and (phi, theta) are scaled down together
/// when hypot(phi, theta) > max_tilt, which bounds the true tilt acos(cos phi cos theta).
///
/// Fallbacks (failure statuses): level attitude at the requested yaw (0 if not finite) and hover
/// thrust m g with normalised hover_thrust_normalised; with invalid settings, thrust m g if that
/// is finite and positive (else 0) and normalised hover_thrust_normalised if in (0, 1] (else 0).
/// Every output has limited = true on failure.
///
/// Cost: a few trigonometric calls per map, no allocation, no exceptions. The object is
/// immutable after construction, so it can be shared between threads.
/// \tparam Scalar float or double.
template <typename Scalar = double>
class AttitudeThrustMap {
 public:
  /// World-frame 3-vector.
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  /// Settings type.
  using Settings = AttitudeThrustMapSettings<Scalar>;
  /// Output type.
  using Command = AttitudeCommand<Scalar>;

  /// Stores and validates the settings (see status()).
  explicit AttitudeThrustMap(const Settings& settings = Settings{});

  /// Success, or InvalidSettings when validate(settings()) failed (every call then falls back).
  AttitudeMapStatus status() const { return status_; }
  /// The settings given at construction.
  const Settings& settings() const { return settings_; }

  /// Exact rigid-body map (see the class comment).
  /// @param[in]  acceleration commanded world acceleration u, m/s^2.
  /// @param[out] out          attitude and thrust; always finite.
  /// @param[in]  yaw          desired yaw psi, rad (any finite value; output wrapped).
  /// @return Success, Limited, BelowFreeFall, InvalidInput or InvalidSettings.
  AttitudeMapStatus exact(const Vector3& acceleration, Command& out, Scalar yaw = Scalar(0)) const;

  /// The paper's affine map, eq. 22-23 (see the class comment).
  /// @param[in]  acceleration commanded world acceleration u, m/s^2.
  /// @param[in]  coefficients fitted or small-angle coefficients (in newtons for thrust).
  /// @param[out] out          attitude and thrust; always finite.
  /// @param[in]  yaw          desired yaw psi, rad (eq. 22 is yaw = 0).
  /// @return Success, Limited, BelowFreeFall, InvalidInput, InvalidCoefficients or InvalidSettings.
  AttitudeMapStatus affine(const Vector3& acceleration, const AffineCoefficients<Scalar>& coefficients,
                           Command& out, Scalar yaw = Scalar(0)) const;

  /// Rigid-body force model, the inverse of exact(): a = (T/m) R_WB e_z - g e_z from the command's
  /// roll, pitch, yaw and thrust.
  /// @param[out] out world acceleration, m/s^2; zero on failure.
  /// @return Success, InvalidInput or InvalidSettings.
  AttitudeMapStatus acceleration(const Command& command, Vector3& out) const;

  /// Converts a command to PX4/MAVLink conventions (world NED, body FRD):
  /// R_NED,FRD = M * R_WB * F, with F = diag(1, -1, -1) (FRD -> FLU) and M the world axes change:
  /// EastNorthUp: (x, y, z)_NED = (y, x, -z)_W; NorthWestUp: (x, y, z)_NED = (x, -y, -z)_W.
  /// So NED roll = phi, NED pitch = -theta, NED yaw = pi/2 - psi (ENU) or -psi (NWU).
  /// Thrust: thrust_body_z = -T (N), thrust_normalised as in the command rule (recomputed from
  /// T), thrust_body_normalised = (0, 0, -thrust_normalised). Negative T is treated as 0.
  /// @return Success, InvalidInput (non-finite command: converts the fallback) or InvalidSettings.
  AttitudeMapStatus toNedFrd(const Command& command, NedFrdSetpoint<Scalar>& out,
                             WorldFrame world = WorldFrame::EastNorthUp) const;

  /// The small-angle limit of the rigid body: m_x = g, m_y = -g, m_z = 1/m, c_x = c_y = 0,
  /// c_z = -g (struct defaults if the settings are invalid).
  AffineCoefficients<Scalar> smallAngleCoefficients() const;

 private:
  /// Level attitude at `yaw` (0 if not finite) with the given thrust; marks the output limited.
  void level(Command& out, Scalar yaw, Scalar thrust) const;
  /// Fills yaw-wrapped angles, thrust, normalised thrust and quaternion.
  void fill(Command& out, Scalar roll, Scalar pitch, Scalar yaw, Scalar thrust, bool limited) const;
  /// PX4 normalisation h T / (m g), clipped to [0, 1].
  Scalar normalised(Scalar thrust) const;

  Settings settings_;                  ///< as given
  AttitudeMapStatus status_;           ///< validate(settings_)
  Scalar tan_max_tilt_ = Scalar(0);    ///< tan(max_tilt)
  Scalar fallback_thrust_ = Scalar(0);  ///< hover thrust m g, N (sanitised if settings invalid)
  Scalar fallback_normalised_ = Scalar(0);  ///< hover normalised thrust (sanitised)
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
/// @return Success; InvalidInput (sizes or NaN/Inf); TooFewSamples (k < 3); DegenerateSamples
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
/// @return Success; InvalidInput (sizes, NaN/Inf, bad breakpoints); TooFewSamples (k <= n);
///         DegenerateSamples (some breakpoint value undetermined, e.g. an empty stretch);
///         NotMonotone (the fitted a_z does not strictly increase: not invertible).
template <typename DerivedThrust, typename DerivedAcceleration, typename DerivedBreakpoints,
          typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(const Eigen::MatrixBase<DerivedThrust>& thrusts,
                                     const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
                                     const Eigen::MatrixBase<DerivedBreakpoints>& breakpoints,
                                     PiecewiseThrustFit<Scalar>& out);

/// As above with `segments` equal segments between the smallest and largest sample thrust
/// (segments + 1 breakpoints, 1 <= segments < max_breakpoints, else InvalidInput).
template <typename DerivedThrust, typename DerivedAcceleration, typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(const Eigen::MatrixBase<DerivedThrust>& thrusts,
                                     const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
                                     int segments, PiecewiseThrustFit<Scalar>& out);

// ---------------------------------------------------------------------------------------------
// Definitions
// ---------------------------------------------------------------------------------------------

template <typename Scalar>
AttitudeThrustMap<Scalar>::AttitudeThrustMap(const Settings& settings)
    : settings_(settings), status_(validate(settings)) {
  if (status_ == AttitudeMapStatus::Success) {
    tan_max_tilt_ = std::tan(settings_.max_tilt);
    fallback_thrust_ = settings_.mass * settings_.gravity;  // within [min, max] by validate()
    fallback_normalised_ = settings_.hover_thrust_normalised;
    return;
  }
  // Invalid settings: keep the fallback finite with the best hover guess available.
  const Scalar hover = settings_.mass * settings_.gravity;
  fallback_thrust_ = (std::isfinite(hover) && hover > Scalar(0)) ? hover : Scalar(0);
  const Scalar h = settings_.hover_thrust_normalised;
  fallback_normalised_ = (std::isfinite(h) && h > Scalar(0) && h <= Scalar(1)) ? h : Scalar(0);
}

template <typename Scalar>
Scalar AttitudeThrustMap<Scalar>::normalised(Scalar thrust) const {
  if (status_ != AttitudeMapStatus::Success) {
    return fallback_normalised_;
  }
  const Scalar n = settings_.hover_thrust_normalised * thrust / fallback_thrust_;
  return std::isfinite(n) ? detail::clampScalar(n, Scalar(0), Scalar(1)) : fallback_normalised_;
}

template <typename Scalar>
void AttitudeThrustMap<Scalar>::fill(Command& out, Scalar roll, Scalar pitch, Scalar yaw,
                                     Scalar thrust, bool limited) const {
  out.roll = roll;
  out.pitch = pitch;
  out.yaw = detail::wrapAngle(yaw);
  out.thrust = thrust;
  out.thrust_normalised = normalised(thrust);
  out.attitude = detail::quaternionFromZyx(out.roll, out.pitch, out.yaw);
  out.limited = limited;
}

template <typename Scalar>
void AttitudeThrustMap<Scalar>::level(Command& out, Scalar yaw, Scalar thrust) const {
  // normalised() already returns the sanitised fallback when the settings are invalid.
  fill(out, Scalar(0), Scalar(0), std::isfinite(yaw) ? yaw : Scalar(0), thrust, true);
}

template <typename Scalar>
AttitudeMapStatus AttitudeThrustMap<Scalar>::exact(const Vector3& acceleration, Command& out,
                                                   Scalar yaw) const {
  if (status_ != AttitudeMapStatus::Success) {
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidSettings;
  }
  if (!acceleration.allFinite() || !std::isfinite(yaw)) {
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidInput;
  }
  const Scalar m = settings_.mass;
  // Thrust vector t = m (u + g e_z). Its vertical part decides everything else (altitude first).
  const Scalar t_z = m * (acceleration.z() + settings_.gravity);
  // Horizontal part in the heading frame: t_h = Rz(-yaw) (t_x, t_y).
  const Scalar cy = std::cos(yaw), sy = std::sin(yaw);
  Scalar h_x = m * (cy * acceleration.x() + sy * acceleration.y());
  Scalar h_y = m * (-sy * acceleration.x() + cy * acceleration.y());
  if (!detail::allFiniteScalars(t_z, h_x, h_y)) {  // finite input that overflowed
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidInput;
  }
  if (!(t_z > Scalar(0))) {
    // Asked to fall faster than gravity (or exactly free fall): thrust cannot pull down.
    level(out, yaw, settings_.min_thrust);
    return AttitudeMapStatus::BelowFreeFall;
  }

  // Step 2: vertical thrust into [min_thrust, max_thrust].
  bool limited = false;
  Scalar v = t_z;
  if (v < settings_.min_thrust) {
    v = settings_.min_thrust;
    limited = true;
  } else if (v > settings_.max_thrust) {
    v = settings_.max_thrust;
    limited = true;
  }
  // Step 3: shrink only the horizontal part. tan(tilt) = |t_h| / t_z and |t|^2 = |t_h|^2 + t_z^2;
  // (max - v)(max + v) avoids overflow and cancellation of max^2 - v^2.
  const Scalar max_t = settings_.max_thrust;
  const Scalar h_norm = std::hypot(h_x, h_y);
  const Scalar h_max =
      std::min(v * tan_max_tilt_, std::sqrt(std::max(Scalar(0), (max_t - v) * (max_t + v))));
  if (h_norm > h_max) {
    // Direction first, then length: h_max / h_norm could underflow to a
    // subnormal for a huge request and lose the cap's digits.
    h_x = h_max * (h_x / h_norm);  // h_norm > h_max >= 0, so no division by zero
    h_y = h_max * (h_y / h_norm);
    limited = true;
  }

  // Attitude with body z along (h_x, h_y, v) in the heading frame, where R = Ry(theta) Rx(phi)
  // gives body z = (cos phi sin theta, -sin phi, cos phi cos theta). v > 0 keeps both angles in
  // (-pi/2, pi/2), away from the Euler singularity.
  const Scalar xz = std::hypot(h_x, v);   // = T cos(phi)
  const Scalar pitch = std::atan2(h_x, v);
  const Scalar roll = std::atan2(-h_y, xz);
  const Scalar thrust = std::hypot(xz, h_y);
  fill(out, roll, pitch, yaw, thrust, limited);
  return limited ? AttitudeMapStatus::Limited : AttitudeMapStatus::Success;
}

template <typename Scalar>
AttitudeMapStatus AttitudeThrustMap<Scalar>::affine(const Vector3& acceleration,
                                                    const AffineCoefficients<Scalar>& coefficients,
                                                    Command& out, Scalar yaw) const {
  if (status_ != AttitudeMapStatus::Success) {
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidSettings;
  }
  if (validate(coefficients) != AttitudeMapStatus::Success) {
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidCoefficients;
  }
  if (!acceleration.allFinite() || !std::isfinite(yaw)) {
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidInput;
  }
  const auto& c = coefficients;
  // Eq. 22-23 hold with yaw = 0; for another yaw they hold in the heading frame.
  const Scalar cy = std::cos(yaw), sy = std::sin(yaw);
  const Scalar a_x = cy * acceleration.x() + sy * acceleration.y();
  const Scalar a_y = -sy * acceleration.x() + cy * acceleration.y();
  Scalar pitch = (a_x - c.c_x) / c.m_x;
  Scalar roll = (a_y - c.c_y) / c.m_y;
  const auto& curve = c.thrust_curve;
  const Scalar thrust_raw =
      curve.count > 0
          ? detail::piecewiseLinear(curve.acceleration, curve.thrust, curve.count, acceleration.z())
          : (acceleration.z() - c.c_z) / c.m_z;
  if (!detail::allFiniteScalars(pitch, roll, thrust_raw)) {  // overflow of a huge input
    level(out, yaw, fallback_thrust_);
    return AttitudeMapStatus::InvalidInput;
  }
  if (!(thrust_raw > Scalar(0))) {
    level(out, yaw, settings_.min_thrust);
    return AttitudeMapStatus::BelowFreeFall;
  }
  const Scalar thrust = detail::clampScalar(thrust_raw, settings_.min_thrust, settings_.max_thrust);
  bool limited = thrust != thrust_raw;
  // The true tilt acos(cos phi cos theta) is the hypotenuse of a right spherical triangle with
  // legs phi and theta, never longer than the planar hypot(phi, theta): bounding the latter by
  // max_tilt bounds the tilt, and common scaling keeps the commanded horizontal direction.
  const Scalar angle = std::hypot(roll, pitch);
  if (angle > settings_.max_tilt) {
    const Scalar k = settings_.max_tilt / angle;
    roll *= k;
    pitch *= k;
    limited = true;
  }
  fill(out, roll, pitch, yaw, thrust, limited);
  return limited ? AttitudeMapStatus::Limited : AttitudeMapStatus::Success;
}

template <typename Scalar>
AttitudeMapStatus AttitudeThrustMap<Scalar>::acceleration(const Command& command, Vector3& out) const {
  out.setZero();
  if (status_ != AttitudeMapStatus::Success) {
    return AttitudeMapStatus::InvalidSettings;
  }
  if (!detail::allFiniteScalars(command.roll, command.pitch, command.yaw, command.thrust)) {
    return AttitudeMapStatus::InvalidInput;
  }
  const Vector3 a = detail::rigidBodyAcceleration(command.roll, command.pitch, command.yaw,
                                                  command.thrust, settings_.mass, settings_.gravity);
  if (!a.allFinite()) {
    return AttitudeMapStatus::InvalidInput;
  }
  out = a;
  return AttitudeMapStatus::Success;
}

template <typename Scalar>
AttitudeMapStatus AttitudeThrustMap<Scalar>::toNedFrd(const Command& command,
                                                      NedFrdSetpoint<Scalar>& out,
                                                      WorldFrame world) const {
  AttitudeMapStatus status = AttitudeMapStatus::Success;
  Command source = command;
  if (status_ != AttitudeMapStatus::Success) {
    level(source, command.yaw, fallback_thrust_);
    status = AttitudeMapStatus::InvalidSettings;
  } else if (!detail::allFiniteScalars(command.roll, command.pitch, command.yaw, command.thrust)) {
    level(source, command.yaw, fallback_thrust_);
    status = AttitudeMapStatus::InvalidInput;
  }
  const Scalar r = static_cast<Scalar>(0.70710678118654752440L);  // 1/sqrt(2)
  // Fixed rotations as quaternions (w, x, y, z): pi about x is FRD -> FLU (and NWU -> NED);
  // pi about (1, 1, 0)/sqrt(2) swaps x and y and flips z, which is ENU -> NED.
  const Eigen::Quaternion<Scalar> frd_to_flu(Scalar(0), Scalar(1), Scalar(0), Scalar(0));
  const Eigen::Quaternion<Scalar> world_to_ned =
      world == WorldFrame::EastNorthUp ? Eigen::Quaternion<Scalar>(Scalar(0), r, r, Scalar(0))
                                       : Eigen::Quaternion<Scalar>(Scalar(0), Scalar(1), Scalar(0), Scalar(0));
  const Eigen::Quaternion<Scalar> q_wb = detail::quaternionFromZyx(source.roll, source.pitch, source.yaw);
  Eigen::Quaternion<Scalar> q = world_to_ned * q_wb * frd_to_flu;
  q.normalize();
  if (q.w() < Scalar(0)) {
    q.coeffs() = -q.coeffs();  // same rotation; w >= 0 makes the output unique
  }
  out.attitude = q;
  // F Rx(phi) F = Rx(phi), F Ry(theta) F = Ry(-theta), F Rz(psi) F = Rz(-psi), and the ENU axes
  // change adds a +90 deg yaw on the left.
  const Scalar yaw_offset = world == WorldFrame::EastNorthUp ? detail::pi<Scalar>() / Scalar(2) : Scalar(0);
  out.roll = detail::wrapAngle(source.roll);
  out.pitch = detail::wrapAngle(-source.pitch);
  out.yaw = detail::wrapAngle(yaw_offset - source.yaw);
  const Scalar thrust = std::max(source.thrust, Scalar(0));
  out.thrust_body_z = -thrust;
  out.thrust_normalised =
      status == AttitudeMapStatus::Success ? normalised(thrust) : source.thrust_normalised;
  out.thrust_body_normalised = Eigen::Matrix<Scalar, 3, 1>(Scalar(0), Scalar(0), -out.thrust_normalised);
  return status;
}

template <typename Scalar>
AffineCoefficients<Scalar> AttitudeThrustMap<Scalar>::smallAngleCoefficients() const {
  AffineCoefficients<Scalar> c{};
  if (status_ != AttitudeMapStatus::Success) {
    return c;
  }
  // Small angles: a_x = (T/m) cos(phi) sin(theta) ~ g theta, a_y = -(T/m) sin(phi) ~ -g phi,
  // a_z = (T/m) cos(phi) cos(theta) - g ~ T/m - g.
  c.m_x = settings_.gravity;
  c.m_y = -settings_.gravity;
  c.m_z = Scalar(1) / settings_.mass;
  c.c_x = Scalar(0);
  c.c_y = Scalar(0);
  c.c_z = -settings_.gravity;
  return c;
}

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
    if (!detail::allFiniteScalars(roll(i), pitch(i), yaw, thrust(i), wx, wy, a_z(i))) {
      return out.status = AttitudeMapStatus::InvalidInput;
    }
  }
  if (k < 3) {  // two unknowns per line plus one degree of freedom for a residual
    return out.status = AttitudeMapStatus::TooFewSamples;
  }
  AffineCoefficients<Scalar> c{};
  Eigen::Matrix<Scalar, 3, 1> rms;
  if (!detail::fitLine(pitch, a_x, c.m_x, c.c_x, rms(0)) ||
      !detail::fitLine(roll, a_y, c.m_y, c.c_y, rms(1)) ||
      !detail::fitLine(thrust, a_z, c.m_z, c.c_z, rms(2))) {
    return out.status = AttitudeMapStatus::DegenerateSamples;
  }
  out.coefficients = c;
  out.residual_rms = rms;
  const bool invertible = c.m_x != Scalar(0) && c.m_y != Scalar(0) && c.m_z > Scalar(0);
  return out.status = invertible ? AttitudeMapStatus::Success : AttitudeMapStatus::NotMonotone;
}

template <typename DerivedThrust, typename DerivedAcceleration, typename DerivedBreakpoints,
          typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(const Eigen::MatrixBase<DerivedThrust>& thrusts,
                                     const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
                                     const Eigen::MatrixBase<DerivedBreakpoints>& breakpoints,
                                     PiecewiseThrustFit<Scalar>& out) {
  constexpr int max_n = PiecewiseThrustCurve<Scalar>::max_breakpoints;
  out = PiecewiseThrustFit<Scalar>{};
  const Eigen::Index k = thrusts.size();
  const Eigen::Index n = breakpoints.size();
  detail::DynamicVector<Scalar> thrust, a_z, knots;
  if (n < 2 || n > max_n || !detail::copyVector(thrusts, k, thrust) ||
      !detail::copyVector(vertical_accelerations, k, a_z) ||
      !detail::copyVector(breakpoints, n, knots) || !thrust.allFinite() || !a_z.allFinite() ||
      !knots.allFinite()) {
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
  out.residual_rms = std::sqrt((design * values - a_z).squaredNorm() / static_cast<Scalar>(k));
  for (Eigen::Index j = 1; j < n; ++j) {
    if (!(values(j) > values(j - 1))) {
      return out.status = AttitudeMapStatus::NotMonotone;
    }
  }
  return out.status = AttitudeMapStatus::Success;
}

template <typename DerivedThrust, typename DerivedAcceleration, typename Scalar>
AttitudeMapStatus fitPiecewiseThrust(const Eigen::MatrixBase<DerivedThrust>& thrusts,
                                     const Eigen::MatrixBase<DerivedAcceleration>& vertical_accelerations,
                                     int segments, PiecewiseThrustFit<Scalar>& out) {
  out = PiecewiseThrustFit<Scalar>{};
  detail::DynamicVector<Scalar> thrust;
  if (segments < 1 || segments >= PiecewiseThrustCurve<Scalar>::max_breakpoints ||
      !detail::copyVector(thrusts, thrusts.size(), thrust) || !thrust.allFinite()) {
    return out.status = AttitudeMapStatus::InvalidInput;
  }
  if (thrust.size() <= segments + 1) {
    out.samples = static_cast<int>(thrust.size());
    return out.status = AttitudeMapStatus::TooFewSamples;
  }
  const Scalar lo = thrust.minCoeff();
  const Scalar hi = thrust.maxCoeff();
  if (!(hi > lo)) {  // every sample at one thrust: no slope to fit
    out.samples = static_cast<int>(thrust.size());
    return out.status = AttitudeMapStatus::DegenerateSamples;
  }
  const detail::DynamicVector<Scalar> knots =
      detail::DynamicVector<Scalar>::LinSpaced(segments + 1, lo, hi);
  return fitPiecewiseThrust(thrusts, vertical_accelerations, knots, out);
}

}  // namespace mpc
