// The smallest integration of mpc::Planner: follow the paper's lemniscate past
// one spherical obstacle, and turn each acceleration command into the roll,
// pitch and thrust setpoint a flight controller takes.
//
//   state   x = (px, py, pz, vx, vy, vz): position (m) and velocity (m/s),
//           world frame, z up
//   command u = (ax, ay, az): acceleration (m/s², gravity excluded), |u_i| <= 1
//
// Here the vehicle is the MPC's own model (mpc::stepModel); on a real one,
// x comes from the state estimate and the setpoint goes to the autopilot.

#include <mpc/mpc.hpp>

#include <cstdio>

int main() {
  constexpr double h = 0.2;            // sampling time, s
  constexpr double deg = 57.29577951;  // degrees per radian
  mpc::PlannerConfig<double> config;   // the paper's weights and bounds
  config.sampling_time = h;
  mpc::Planner<20> planner(config);  // horizon N = 20: 4 s ahead
  if (planner.setupStatus() != mpc::PlannerSetupStatus::Success) {
    std::printf("bad config: %s\n", mpc::toString(planner.configIssue()));
    return 1;
  }

  mpc::Obstacle<double> obstacle;  // a 0.25 m sphere on the path
  obstacle.centre = {0.0, 0.0, 0.75};
  obstacle.radius = 0.25;
  const mpc::Obstacle<double> obstacles[] = {obstacle};
  if (planner.setObstacles(obstacles) != mpc::PlannerSetupStatus::Success) return 1;

  const mpc::Lemniscate<double> lemniscate;  // c = 1 m, 20 s per loop, z = 0.75 m
  const mpc::AttitudeThrustMap<double> map;  // 1 kg vehicle, hover at 50 % thrust
  mpc::State<double> x;
  x << 0.0, 0.0, 0.2, 0.0, 0.0, 0.0;       // at rest, 0.2 m up
  Eigen::Matrix<double, 3, 20> reference;  // desired positions at (k+1)h … (k+20)h

  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(lemniscate, k * h, h, reference);
    const mpc::PlannerStatus status = planner.step(x, reference);
    if (!mpc::succeeded(status)) {  // still a safe, bounded command: report and go on
      std::printf("step %d: %s (fallback: %s)\n", k, mpc::toString(status),
                  mpc::toString(planner.result().fallback));
    }
    const mpc::Input<double> u = planner.result().command;

    mpc::AttitudeCommand<double> setpoint;
    map.exact(u, setpoint);  // roll, pitch (rad) and collective thrust (N) for this u
    if (k % 10 == 0) {
      std::printf("k %3d  p (%6.3f %6.3f %5.3f)  roll %6.2f deg  pitch %6.2f deg  thrust %5.2f N\n",
                  k, x(0), x(1), x(2), setpoint.roll * deg, setpoint.pitch * deg, setpoint.thrust);
    }
    x = mpc::stepModel<double>(x, u, h);  // the vehicle flies u for one period
  }
  return 0;
}
