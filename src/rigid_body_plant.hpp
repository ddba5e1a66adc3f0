// Simulated rigid-body quadrotor taking (roll, pitch, yaw, thrust) setpoints, the plant that sits
// behind the paper's acceleration -> attitude/thrust map (eq. 22-23) in closed-loop scenarios.
// Part of the mpc_sim harness (src/), not of the installed header-only library.
#pragma once

#include <mpc/attitude_thrust_map.hpp>

#include <Eigen/Core>

namespace mpc::sim {

/// Physical and numerical parameters of RigidBodyPlant. Check with validate().
struct RigidBodyPlantSettings {
  // Vehicle
  /// Mass m, kg, > 0.
  double mass = 1.0;
  /// Gravitational acceleration g, m/s^2, > 0, along world -z.
  double gravity = 9.81;
  /// Linear drag per world axis, 1/s, >= 0: adds -drag(i) * v(i) to acceleration axis i.
  Eigen::Vector3d drag = Eigen::Vector3d::Zero();

  // Actuation (first-order responses to the held command)
  /// Time constant of roll, pitch and yaw, s, >= 0; 0 = the attitude jumps to the command.
  double attitude_time_constant = 0.1;
  /// Time constant of the collective thrust, s, >= 0; 0 = instantaneous.
  double thrust_time_constant = 0.0;

  // Integration
  /// Time advanced by one step(), s, > 0 (the MPC sampling time h).
  double control_period = 0.2;
  /// Largest RK4 step, s, > 0; shortened so that a whole number of steps fills a period.
  double integration_step = 0.005;
};

/// Outcome of a plant call.
enum class PlantStatus {
  Success,          ///< advanced (or reset) as asked
  InvalidInput,     ///< NaN/Inf command or disturbance: see RigidBodyPlant::step()
  InvalidSettings,  ///< settings failed validate(); the plant does not move
};

/// Short English description of a status (static storage, never null).
const char* toString(PlantStatus status);

/// The call did what it was asked.
inline bool succeeded(PlantStatus status) { return status == PlantStatus::Success; }

/// Success, or InvalidSettings unless: all values finite, mass > 0, gravity > 0, time constants
/// >= 0, drag >= 0, control_period > 0, integration_step > 0 and at most 1e6 steps per period.
PlantStatus validate(const RigidBodyPlantSettings& settings);

/// Rigid-body quadrotor in the library's frames (world z up, body FLU, R = Rz(yaw) Ry(pitch)
/// Rx(roll), see <mpc/attitude_thrust_map.hpp>):
///
///   p' = v
///   v' = (T / m) R e_z - g e_z - drag .* v + d          (d: disturbance acceleration)
///   angle' = (angle_cmd - angle) / tau_att               (roll, pitch, yaw; yaw error wrapped)
///   T' = (T_cmd - T) / tau_T
///
/// The thrust force term is mpc::detail::rigidBodyAcceleration(), the model that
/// AttitudeThrustMap::acceleration() inverts, so with tau_att = 0 and no drag the exact map
/// followed by this plant reproduces the commanded acceleration. A zero time constant makes that
/// channel equal to the command from the start of each period. The command is held (zero-order
/// hold) over one control period and the whole 10-state system is integrated with classical RK4.
class RigidBodyPlant {
 public:
  /// World 3-vector.
  using Vector3 = Eigen::Vector3d;
  /// Stacked (position, velocity), like the linear plant's state.
  using Vector6 = Eigen::Matrix<double, 6, 1>;

  /// Validates the settings and resets to rest at the origin, level, hovering.
  explicit RigidBodyPlant(const RigidBodyPlantSettings& settings = RigidBodyPlantSettings{});

  /// Success, or InvalidSettings (then step() does nothing).
  PlantStatus status() const { return status_; }
  /// The settings given at construction.
  const RigidBodyPlantSettings& settings() const { return settings_; }

  /// Puts the vehicle at (position, velocity), level at the given yaw, with hover thrust m g,
  /// and makes that level hover the held command; time restarts at 0.
  /// @return Success, or InvalidInput (non-finite argument: the offending value is zeroed).
  PlantStatus reset(const Vector3& position, const Vector3& velocity, double yaw = 0.0);

  /// Advances one control period under `command` (roll, pitch, yaw, thrust are read; thrust
  /// below 0 counts as 0) plus a constant disturbance acceleration.
  /// A command with NaN/Inf in those fields is ignored and the previous valid command is held;
  /// a non-finite disturbance is replaced by zero. Both still advance time and return
  /// InvalidInput. If a finite command still overflows the integration, the state before the
  /// step is kept and InvalidInput returned, so the state is always finite.
  PlantStatus step(const AttitudeCommand<double>& command,
                   const Vector3& extra_acceleration = Vector3::Zero());

  /// Position, m, world frame.
  Vector3 position() const { return x_.segment<3>(0); }
  /// Velocity, m/s, world frame.
  Vector3 velocity() const { return x_.segment<3>(3); }
  /// (position, velocity).
  Vector6 state() const { return x_.head<6>(); }
  /// Current attitude and thrust (roll, pitch, yaw, thrust, quaternion; normalised thrust 0,
  /// limited false).
  AttitudeCommand<double> attitude() const;
  /// The command currently held (the last valid one).
  const AttitudeCommand<double>& heldCommand() const { return held_; }
  /// Simulated time since the last reset, s.
  double time() const { return time_; }
  /// RK4 steps per control period.
  int substeps() const { return substeps_; }

 private:
  /// p(3), v(3), roll, pitch, yaw, thrust.
  using StateVector = Eigen::Matrix<double, 10, 1>;

  /// Right-hand side of the model above for the held command and disturbance.
  StateVector derivative(const StateVector& x, const Vector3& disturbance) const;

  RigidBodyPlantSettings settings_;      ///< as given
  PlantStatus status_;                   ///< validate(settings_)
  StateVector x_ = StateVector::Zero();  ///< 10 x 1 state (see StateVector)
  AttitudeCommand<double> held_{};       ///< zero-order-held command
  double time_ = 0.0;                    ///< s since reset
  int substeps_ = 1;                     ///< RK4 steps per period
  double h_ = 0.0;                       ///< RK4 step, s = control_period / substeps_
};

}  // namespace mpc::sim
