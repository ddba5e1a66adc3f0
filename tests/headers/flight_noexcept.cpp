// Flight-code build check that also runs: a float planner steps the paper's
// obstacle scenario and the attitude map turns each command into roll,
// pitch and thrust, compiled with -fno-exceptions -fno-rtti. Exit 0 only if
// every step gives a finite command within the bounds and a finite attitude.

#include <mpc/mpc.hpp>

#include <array>
#include <cmath>

int main() {
  using Planner = mpc::Planner<20, float>;
  static Planner planner;  // static: flight code keeps it off the stack too
  if (planner.setupStatus() != mpc::PlannerSetupStatus::Success) return 1;
  mpc::Obstacle<float> sphere;
  sphere.centre << 0.0f, 0.0f, 0.75f;
  sphere.radius = 0.25f;
  const std::array<mpc::Obstacle<float>, 1> obstacles{sphere};
  if (planner.setObstacles(obstacles) != mpc::PlannerSetupStatus::Success) return 2;
  const mpc::AttitudeThrustMap<float> map{mpc::AttitudeThrustMapSettings<float>{}};
  mpc::State<float> x;
  x << 0.0f, 0.0f, 0.2f, 0.0f, 0.0f, 0.0f;
  Eigen::Matrix<float, 3, 20> reference;
  const mpc::Lemniscate<float> path;
  int rows = 0;
  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(path, 0.2f * static_cast<float>(k), 0.2f, reference);
    planner.step(x, reference);
    const auto& r = planner.result();
    const auto& c = planner.config();
    if (!r.command.allFinite() || (r.command.array() < c.input_lower.array()).any() ||
        (r.command.array() > c.input_upper.array()).any()) {
      return 3;
    }
    mpc::AttitudeThrustMap<float>::Command attitude;
    map.exact(r.command, attitude);
    if (!std::isfinite(attitude.roll) || !std::isfinite(attitude.pitch) ||
        !std::isfinite(attitude.thrust)) {
      return 4;
    }
    rows += r.num_rows;
    x = mpc::stepModel<float>(x, r.command, 0.2f);
  }
  return rows > 0 ? 0 : 5;  // the run must have met the sphere
}
