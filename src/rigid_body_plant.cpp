// Rigid-body quadrotor plant: RK4 integration of the model documented in rigid_body_plant.hpp.
#include "rigid_body_plant.hpp"

#include <mpc/detail/attitude_geometry.hpp>

#include <algorithm>
#include <cmath>

namespace mpc::sim {

namespace {

constexpr int kRoll = 6;    // index of roll in the state vector
constexpr int kThrust = 9;  // index of thrust in the state vector
constexpr double kMaxSubsteps = 1e6;

bool finiteCommand(const AttitudeCommand<double>& c) {
  return detail::allFiniteScalars(c.roll, c.pitch, c.yaw, c.thrust);
}

}  // namespace

const char* toString(PlantStatus status) {
  switch (status) {
    case PlantStatus::Success: return "success";
    case PlantStatus::InvalidInput: return "invalid input (NaN/Inf), previous command held";
    case PlantStatus::InvalidSettings: return "invalid plant settings";
  }
  return "unknown";
}

PlantStatus validate(const RigidBodyPlantSettings& s) {
  const bool finite =
      detail::allFiniteScalars(s.mass, s.gravity, s.attitude_time_constant, s.thrust_time_constant,
                               s.control_period, s.integration_step) &&
      s.drag.allFinite();
  if (!finite || !(s.mass > 0.0) || !(s.gravity > 0.0) || !(s.attitude_time_constant >= 0.0) ||
      !(s.thrust_time_constant >= 0.0) || !(s.drag.minCoeff() >= 0.0) ||
      !(s.control_period > 0.0) || !(s.integration_step > 0.0) ||
      !(s.control_period / s.integration_step <= kMaxSubsteps)) {
    return PlantStatus::InvalidSettings;
  }
  return PlantStatus::Success;
}

RigidBodyPlant::RigidBodyPlant(const RigidBodyPlantSettings& settings)
    : settings_(settings), status_(validate(settings)) {
  if (status_ == PlantStatus::Success) {
    // Whole number of RK4 steps per period; the small tolerance keeps 0.2 / 0.005 at 40, not 41.
    const double ratio = settings_.control_period / settings_.integration_step;
    substeps_ = std::max(1, static_cast<int>(std::ceil(ratio - 1e-9)));
    h_ = settings_.control_period / substeps_;
  }
  reset(Vector3::Zero(), Vector3::Zero());
}

PlantStatus RigidBodyPlant::reset(const Vector3& position, const Vector3& velocity, double yaw) {
  const bool ok = position.allFinite() && velocity.allFinite() && std::isfinite(yaw);
  x_.segment<3>(0) = position.allFinite() ? position : Vector3::Zero();
  x_.segment<3>(3) = velocity.allFinite() ? velocity : Vector3::Zero();
  const double hover = status_ == PlantStatus::Success ? settings_.mass * settings_.gravity : 0.0;
  held_ = AttitudeCommand<double>{};
  held_.yaw = std::isfinite(yaw) ? detail::wrapAngle(yaw) : 0.0;
  held_.thrust = hover;
  held_.attitude = detail::quaternionFromZyx(0.0, 0.0, held_.yaw);
  x_.segment<3>(kRoll) = Vector3(0.0, 0.0, held_.yaw);
  x_(kThrust) = hover;
  time_ = 0.0;
  return ok ? PlantStatus::Success : PlantStatus::InvalidInput;
}

AttitudeCommand<double> RigidBodyPlant::attitude() const {
  AttitudeCommand<double> a{};
  a.roll = x_(kRoll);
  a.pitch = x_(kRoll + 1);
  a.yaw = x_(kRoll + 2);
  a.thrust = x_(kThrust);
  a.attitude = detail::quaternionFromZyx(a.roll, a.pitch, a.yaw);
  return a;
}

RigidBodyPlant::StateVector RigidBodyPlant::derivative(const StateVector& x,
                                                       const Vector3& disturbance) const {
  StateVector dx = StateVector::Zero();
  const Vector3 v = x.segment<3>(3);
  dx.segment<3>(0) = v;
  // Same thrust-along-body-z force model as AttitudeThrustMap::acceleration().
  dx.segment<3>(3) = detail::rigidBodyAcceleration(x(kRoll), x(kRoll + 1), x(kRoll + 2), x(kThrust),
                                                   settings_.mass, settings_.gravity) -
                     settings_.drag.cwiseProduct(v) + disturbance;
  const double tau = settings_.attitude_time_constant;
  if (tau > 0.0) {
    dx(kRoll) = (held_.roll - x(kRoll)) / tau;
    dx(kRoll + 1) = (held_.pitch - x(kRoll + 1)) / tau;
    // Turn the short way round: the yaw error is wrapped to (-pi, pi].
    dx(kRoll + 2) = detail::wrapAngle(held_.yaw - x(kRoll + 2)) / tau;
  }
  const double tau_thrust = settings_.thrust_time_constant;
  if (tau_thrust > 0.0) {
    dx(kThrust) = (held_.thrust - x(kThrust)) / tau_thrust;
  }
  return dx;
}

PlantStatus RigidBodyPlant::step(const AttitudeCommand<double>& command,
                                 const Vector3& extra_acceleration) {
  if (status_ != PlantStatus::Success) {
    return PlantStatus::InvalidSettings;
  }
  PlantStatus result = PlantStatus::Success;
  if (finiteCommand(command)) {
    held_ = command;
    held_.yaw = detail::wrapAngle(command.yaw);
    held_.thrust = std::max(command.thrust, 0.0);  // rotors cannot pull the vehicle down
    held_.attitude = detail::quaternionFromZyx(held_.roll, held_.pitch, held_.yaw);
  } else {
    result = PlantStatus::InvalidInput;  // keep the previous held_
  }
  Vector3 disturbance = extra_acceleration;
  if (!disturbance.allFinite()) {
    disturbance.setZero();
    result = PlantStatus::InvalidInput;
  }

  const StateVector before = x_;
  // Instantaneous channels take the command for the whole period (zero-order hold).
  if (!(settings_.attitude_time_constant > 0.0)) {
    x_.segment<3>(kRoll) = Vector3(held_.roll, held_.pitch, held_.yaw);
  }
  if (!(settings_.thrust_time_constant > 0.0)) {
    x_(kThrust) = held_.thrust;
  }

  // Classical RK4; exact for polynomial trajectories of degree <= 4, hence exact for constant
  // acceleration (instantaneous attitude, no drag).
  for (int i = 0; i < substeps_; ++i) {
    const StateVector k1 = derivative(x_, disturbance);
    const StateVector k2 = derivative(x_ + 0.5 * h_ * k1, disturbance);
    const StateVector k3 = derivative(x_ + 0.5 * h_ * k2, disturbance);
    const StateVector k4 = derivative(x_ + h_ * k3, disturbance);
    x_ += (h_ / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    x_(kRoll + 2) = detail::wrapAngle(x_(kRoll + 2));
  }
  if (!x_.allFinite()) {
    // A finite but absurd command (say 1e300 N) overflowed: keep the last finite state.
    x_ = before;
    result = PlantStatus::InvalidInput;
  }
  time_ += settings_.control_period;
  return result;
}

}  // namespace mpc::sim
