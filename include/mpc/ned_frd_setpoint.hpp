// The attitude map's command in PX4 / MAVLink conventions (world NED, body FRD), for a flight
// stack that takes SET_ATTITUDE_TARGET or vehicle_attitude_setpoint.
#pragma once

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/detail/attitude_geometry.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>

namespace mpc {

/// Which axes the library's world frame has, for the conversion to NED (see toNedFrd()).
enum class WorldFrame {
  EastNorthUp,  ///< x east, y north, z up (ROS/MAVROS ENU); yaw 0 faces east (NED yaw +90 deg)
  NorthWestUp   ///< x north, y west, z up; yaw 0 faces north (NED yaw 0)
};

/// The same setpoint in PX4 / MAVLink SET_ATTITUDE_TARGET conventions: world NED, body FRD.
template <typename Scalar = double>
struct NedFrdSetpoint {
  /// Rotation body FRD -> world NED, Hamilton, w >= 0. MAVLink q[4] = {w, x, y, z}.
  Eigen::Quaternion<Scalar> attitude = Eigen::Quaternion<Scalar>::Identity();
  /// NED/FRD roll, rad (ZYX Euler of `attitude`; positive = right side down), in (-pi, pi].
  Scalar roll = Scalar(0);
  /// NED/FRD pitch, rad (positive = nose up), in [-pi/2, pi/2] (the canonical ZYX triple).
  Scalar pitch = Scalar(0);
  /// NED/FRD yaw, rad (heading from north toward east), in (-pi, pi].
  Scalar yaw = Scalar(0);
  /// Thrust force along body FRD z, N; thrust pushes up so this is -T <= 0.
  Scalar thrust_body_z = Scalar(0);
  /// Normalised thrust in [0, 1]: MAVLink SET_ATTITUDE_TARGET.thrust.
  Scalar thrust_normalised = Scalar(0);
  /// (0, 0, -thrust_normalised): MAVLink thrust_body[3] / PX4
  /// vehicle_attitude_setpoint.thrust_body.
  Eigen::Matrix<Scalar, 3, 1> thrust_body_normalised = Eigen::Matrix<Scalar, 3, 1>::Zero();
};

/// Converts a command of `map` to PX4/MAVLink conventions (world NED, body FRD):
/// R_NED,FRD = M * R_WB * F, with F = diag(1, -1, -1) (FRD -> FLU) and M the world axes change:
/// EastNorthUp: (x, y, z)_NED = (y, x, -z)_W; NorthWestUp: (x, y, z)_NED = (x, -y, -z)_W.
/// So NED roll = phi, NED pitch = -theta, NED yaw = pi/2 - psi (ENU) or -psi (NWU).
/// Thrust: thrust_body_z = -T (N), thrust_normalised as in the command rule (recomputed from
/// T), thrust_body_normalised = (0, 0, -thrust_normalised). Negative T is treated as 0.
/// @return Success, InvalidInput (non-finite command: converts the fallback) or InvalidSettings.
template <typename Scalar>
AttitudeMapStatus toNedFrd(const AttitudeThrustMap<Scalar>& map,
                           const AttitudeCommand<Scalar>& command, NedFrdSetpoint<Scalar>& out,
                           WorldFrame world = WorldFrame::EastNorthUp) {
  AttitudeMapStatus status = AttitudeMapStatus::Success;
  AttitudeCommand<Scalar> source = command;
  if (map.setupStatus() != AttitudeMapStatus::Success) {
    source = map.hover(command.yaw);
    status = AttitudeMapStatus::InvalidSettings;
  } else if (!detail::allFiniteScalars(command.roll, command.pitch, command.yaw, command.thrust)) {
    source = map.hover(command.yaw);
    status = AttitudeMapStatus::InvalidInput;
  }
  const Scalar r = static_cast<Scalar>(0.70710678118654752440L);  // 1/sqrt(2)
  // Fixed rotations as quaternions (w, x, y, z): pi about x is FRD -> FLU (and NWU -> NED);
  // pi about (1, 1, 0)/sqrt(2) swaps x and y and flips z, which is ENU -> NED.
  const Eigen::Quaternion<Scalar> frd_to_flu(Scalar(0), Scalar(1), Scalar(0), Scalar(0));
  const Eigen::Quaternion<Scalar> world_to_ned =
      world == WorldFrame::EastNorthUp
          ? Eigen::Quaternion<Scalar>(Scalar(0), r, r, Scalar(0))
          : Eigen::Quaternion<Scalar>(Scalar(0), Scalar(1), Scalar(0), Scalar(0));
  const Eigen::Quaternion<Scalar> q_wb =
      detail::quaternionFromZyx(source.roll, source.pitch, source.yaw);
  Eigen::Quaternion<Scalar> q = world_to_ned * q_wb * frd_to_flu;
  q.normalize();
  if (q.w() < Scalar(0)) {
    q.coeffs() = -q.coeffs();  // same rotation; w >= 0 makes the output unique
  }
  out.attitude = q;
  // F Rx(phi) F = Rx(phi), F Ry(theta) F = Ry(-theta), F Rz(psi) F = Rz(-psi), and the ENU axes
  // change adds a +90 deg yaw on the left.
  const Scalar yaw_offset =
      world == WorldFrame::EastNorthUp ? detail::pi<Scalar>() / Scalar(2) : Scalar(0);
  Scalar roll = source.roll;
  Scalar pitch = detail::wrapAngle(-source.pitch);
  Scalar yaw = yaw_offset - source.yaw;
  // A pitch beyond ±pi/2 (a command not from the map) is the same rotation as
  // (roll + pi, ±pi − pitch, yaw + pi): the canonical triple has |pitch| <= pi/2.
  const Scalar half_pi = detail::pi<Scalar>() / Scalar(2);
  if (pitch > half_pi || pitch < -half_pi) {
    pitch = (pitch > Scalar(0) ? detail::pi<Scalar>() : -detail::pi<Scalar>()) - pitch;
    roll += detail::pi<Scalar>();
    yaw += detail::pi<Scalar>();
  }
  out.roll = detail::wrapAngle(roll);
  out.pitch = pitch;
  out.yaw = detail::wrapAngle(yaw);
  const Scalar thrust = std::max(source.thrust, Scalar(0));
  out.thrust_body_z = -thrust;
  out.thrust_normalised = status == AttitudeMapStatus::Success ? map.normalisedThrust(thrust)
                                                               : source.thrust_normalised;
  out.thrust_body_normalised =
      Eigen::Matrix<Scalar, 3, 1>(Scalar(0), Scalar(0), -out.thrust_normalised);
  return status;
}

}  // namespace mpc
