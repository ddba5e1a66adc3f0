// Member definitions of mpc::AttitudeThrustMap; included at the end of
// <mpc/attitude_thrust_map.hpp>, which holds the interface and the documentation.
#pragma once

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/detail/attitude_geometry.hpp>

#include <algorithm>
#include <cmath>

namespace mpc {

template <typename Scalar>
AttitudeThrustMap<Scalar>::AttitudeThrustMap(const Settings& settings)
    : settings_(settings), status_(validate(settings)) {
  if (status_ == AttitudeMapStatus::Success) {
    tilt_cap_ = detail::tiltCap(settings_.max_tilt);
    tan_tilt_cap_ = std::tan(tilt_cap_);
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
Scalar AttitudeThrustMap<Scalar>::normalisedThrust(Scalar thrust) const {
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
  out.thrust_normalised = normalisedThrust(thrust);
  out.attitude = detail::quaternionFromZyx(out.roll, out.pitch, out.yaw);
  out.limited = limited;
}

template <typename Scalar>
void AttitudeThrustMap<Scalar>::level(Command& out, Scalar yaw, Scalar thrust) const {
  // normalisedThrust() already returns the sanitised fallback when the settings are invalid.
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
  const Scalar h_max =
      std::min(v * tan_tilt_cap_, std::sqrt(std::max(Scalar(0), (max_t - v) * (max_t + v))));
  if (detail::shrinkToLength(h_x, h_y, h_max)) limited = true;

  // Attitude with body z along (h_x, h_y, v) in the heading frame, where R = Ry(theta) Rx(phi)
  // gives body z = (cos phi sin theta, -sin phi, cos phi cos theta). v > 0 keeps both angles in
  // (-pi/2, pi/2), away from the Euler singularity.
  const Scalar xz = std::hypot(h_x, v);  // = T cos(phi)
  const Scalar pitch = std::atan2(h_x, v);
  const Scalar roll = std::atan2(-h_y, xz);
  // |(h, v)| at the cap is max_thrust only up to rounding: the last ulp is clamped.
  const Scalar thrust = std::min(std::hypot(xz, h_y), max_t);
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
  if (detail::shrinkToLength(roll, pitch, tilt_cap_)) limited = true;
  fill(out, roll, pitch, yaw, thrust, limited);
  return limited ? AttitudeMapStatus::Limited : AttitudeMapStatus::Success;
}

template <typename Scalar>
AttitudeMapStatus AttitudeThrustMap<Scalar>::acceleration(const Command& command,
                                                          Vector3& out) const {
  out.setZero();
  if (status_ != AttitudeMapStatus::Success) {
    return AttitudeMapStatus::InvalidSettings;
  }
  if (!detail::allFiniteScalars(command.roll, command.pitch, command.yaw, command.thrust)) {
    return AttitudeMapStatus::InvalidInput;
  }
  const Vector3 a = detail::rigidBodyAcceleration(
      command.roll, command.pitch, command.yaw, command.thrust, settings_.mass, settings_.gravity);
  if (!a.allFinite()) {
    return AttitudeMapStatus::InvalidInput;
  }
  out = a;
  return AttitudeMapStatus::Success;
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

}  // namespace mpc
