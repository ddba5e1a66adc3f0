// Acceleration -> attitude and collective thrust for a flight controller (paper eq. 22-23):
// the paper's per-axis affine map and the exact rigid-body map with tilt/thrust limits.
// The PX4 NED/FRD conversion is <mpc/ned_frd_setpoint.hpp>; the least-squares calibration of
// the affine coefficients is <mpc/attitude_calibration.hpp>.
#pragma once

#include <mpc/detail/attitude_geometry.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>

/// \file
///
/// Frames and signs (used by the map, the NED/FRD conversion and the calibration fits)
/// ------------------------------------------------------------------------------
/// * World frame W: right-handed, z up, gravity g along -z. x is "forward" at yaw 0. By default
///   (WorldFrame::EastNorthUp) x = east, y = north, z = up (ROS REP-103 / MAVROS ENU); the
///   alternative WorldFrame::NorthWestUp reads x = north, y = west. Only toNedFrd() cares which
///   (<mpc/ned_frd_setpoint.hpp>).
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
/// The per-call functions (exact, affine, acceleration, and toNedFrd of ned_frd_setpoint.hpp)
/// use fixed-size storage only and do not allocate; the calibration functions of
/// attitude_calibration.hpp (fitAffine, fitPiecewiseThrust) allocate.

namespace mpc {

/// Outcome of a map, conversion or calibration call. succeeded() is true when the output is the
/// answer (Success, Limited); the failures' outputs are the documented finite fallbacks.
enum class AttitudeMapStatus {
  NotRun,               ///< initial value of result structs
  Success,              ///< output is the exact (or fitted) answer
  Limited,              ///< output valid, but a tilt or thrust limit changed it
  InvalidInput,         ///< NaN/Inf or overflowing input, or mismatched sample sizes
  InvalidSettings,      ///< the map's settings failed validate()
  InvalidCoefficients,  ///< affine coefficients failed validate()
  BelowFreeFall,        ///< commanded downward acceleration reaches free fall (t . e_z <= 0)
  TooFewSamples,        ///< calibration needs more samples than unknowns
  DegenerateSamples,    ///< calibration samples collinear / not spread over the unknowns
  NotMonotone,          ///< fitted relation not strictly monotone, so it cannot be inverted
};

/// True for statuses whose output is the (possibly limited) answer: Success and Limited.
constexpr bool succeeded(AttitudeMapStatus status) {
  return status == AttitudeMapStatus::Success || status == AttitudeMapStatus::Limited;
}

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
  return "unknown";
}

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
/// mass, gravity and m g positive normal numbers (not below the smallest normal, where a
/// product keeps too few digits for the limits, and 1/m and the hover thrust would be lost),
/// 0 <= max_tilt < pi/2 (with a finite tangent),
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
  constexpr Scalar smallest_normal = std::numeric_limits<Scalar>::min();
  if (!(s.mass >= smallest_normal) || !(s.gravity >= smallest_normal)) {
    return bad;
  }
  const Scalar tan_tilt = std::tan(s.max_tilt);
  if (!(s.max_tilt >= Scalar(0)) || !(s.max_tilt < detail::pi<Scalar>() / Scalar(2)) ||
      !std::isfinite(tan_tilt) || !(tan_tilt >= Scalar(0))) {
    return bad;
  }
  const Scalar hover = s.mass * s.gravity;
  if (!(s.min_thrust >= Scalar(0)) || !(s.min_thrust < s.max_thrust) || !std::isfinite(hover) ||
      !(hover >= smallest_normal) || !(hover >= s.min_thrust) || !(hover <= s.max_thrust)) {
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

/// Continuous piecewise-linear vertical acceleration a_z(T) through `count` breakpoints, extended
/// linearly beyond the end ones. Both columns strictly increasing makes it invertible.
template <typename Scalar = double>
struct PiecewiseThrustCurve {
  /// Capacity: most breakpoints a curve can hold (so maps stay allocation-free).
  static constexpr int max_breakpoints = 16;
  /// Breakpoints in use: 0 = no curve (the affine m_z, c_z apply), else 2 ... max_breakpoints.
  int count = 0;
  /// Thrust at each breakpoint, N, strictly increasing (first `count` entries used).
  Eigen::Matrix<Scalar, max_breakpoints, 1> thrust =
      Eigen::Matrix<Scalar, max_breakpoints, 1>::Zero();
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
/// max_breakpoints and both columns finite and strictly increasing, with finite steps between
/// breakpoints (a segment whose length overflows cannot be interpolated).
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
    if (j == 0) continue;
    const Scalar thrust_step = curve.thrust(j) - curve.thrust(j - 1);
    const Scalar acceleration_step = curve.acceleration(j) - curve.acceleration(j - 1);
    if (!(thrust_step > Scalar(0)) || !(acceleration_step > Scalar(0)) ||
        !detail::allFiniteScalars(thrust_step, acceleration_step)) {
      return bad;
    }
  }
  return AttitudeMapStatus::Success;
}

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
///      The tilt aimed at is max_tilt less 16 units of rounding (detail::tiltCap), so that the
///      rounding of the angles never puts the output's tilt above max_tilt.
///   Then min_thrust <= t_z <= T <= max_thrust, and the status is Limited if any step changed t.
///
/// affine(): theta = (a_x - c_x) / m_x, phi = (a_y - c_y) / m_y, T = (a_z - c_z) / m_z (or the
/// inverse thrust curve), accelerations in the heading frame; T <= 0 gives BelowFreeFall as
/// above, T is clipped to [min_thrust, max_thrust], and (phi, theta) are scaled down together
/// when hypot(phi, theta) > max_tilt (the same cap as exact's), which bounds the true tilt
/// acos(cos phi cos theta).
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

  /// Stores and validates the settings (see setupStatus()).
  explicit AttitudeThrustMap(const Settings& settings = Settings{});

  /// Success, or InvalidSettings when validate(settings()) failed (every call then falls back).
  AttitudeMapStatus setupStatus() const { return status_; }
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
  AttitudeMapStatus affine(const Vector3& acceleration,
                           const AffineCoefficients<Scalar>& coefficients, Command& out,
                           Scalar yaw = Scalar(0)) const;

  /// Rigid-body force model, the inverse of exact(): a = (T/m) R_WB e_z - g e_z from the command's
  /// roll, pitch, yaw and thrust.
  /// @param[out] out world acceleration, m/s^2; zero on failure.
  /// @return Success, InvalidInput or InvalidSettings.
  AttitudeMapStatus acceleration(const Command& command, Vector3& out) const;

  /// The small-angle limit of the rigid body: m_x = g, m_y = -g, m_z = 1/m, c_x = c_y = 0,
  /// c_z = -g (struct defaults if the settings are invalid).
  AffineCoefficients<Scalar> smallAngleCoefficients() const;

  /// The fallback of a failed call: level attitude at `yaw` (0 if not finite) with hover
  /// thrust m g (sanitised when the settings are invalid, see the class comment), limited.
  Command hover(Scalar yaw = Scalar(0)) const {
    Command out;
    level(out, yaw, fallback_thrust_);
    return out;
  }
  /// PX4 normalisation h T / (m g), clipped to [0, 1] (the sanitised hover value when the
  /// settings are invalid or the quotient is not finite).
  Scalar normalisedThrust(Scalar thrust) const;

 private:
  /// Level attitude at `yaw` (0 if not finite) with the given thrust; marks the output limited.
  void level(Command& out, Scalar yaw, Scalar thrust) const;
  /// Fills yaw-wrapped angles, thrust, normalised thrust and quaternion.
  void fill(Command& out, Scalar roll, Scalar pitch, Scalar yaw, Scalar thrust, bool limited) const;

  Settings settings_;                   ///< as given
  AttitudeMapStatus status_;            ///< validate(settings_)
  Scalar tilt_cap_ = Scalar(0);         ///< detail::tiltCap(max_tilt): the tilt the limits aim at
  Scalar tan_tilt_cap_ = Scalar(0);     ///< tan(tilt_cap_)
  Scalar fallback_thrust_ = Scalar(0);  ///< hover thrust m g, N (sanitised if settings invalid)
  Scalar fallback_normalised_ = Scalar(0);  ///< hover normalised thrust (sanitised)
};

}  // namespace mpc

#include <mpc/detail/attitude_thrust_map_impl.hpp>
