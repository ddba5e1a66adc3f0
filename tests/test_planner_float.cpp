// Float behaves like double: on the paper's scenarios a Planner<N, float>
// and a Planner<N, double>, each closing its own loop around the same
// point-mass plant and the same kicks, report the same status at every step
// and commands within 1e-3 m/s² of each other. Decisions that compare floats
// (a sample on a sphere's surface, the vehicle inside) use tolerances scaled
// to the precision, so rounding alone never changes a status.

#include "scenario.hpp"

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include "compiled_once.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace {

struct Trace {
  std::vector<mpc::PlannerStatus> status;
  std::vector<Eigen::Vector3d> command;
};

template <typename Scalar, int N>
Trace run(const mpc::sim::Scenario& scenario, mpc::SmoothingMode mode) {
  mpc::PlannerConfig<Scalar> config;
  config.sampling_time = static_cast<Scalar>(scenario.sampling_time);
  config.smoothing = mode;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>(config);
  std::vector<mpc::Obstacle<Scalar>> obstacles;
  for (const auto& o : scenario.obstacles) {
    mpc::Obstacle<Scalar> cast;
    cast.centre = o.centre.cast<Scalar>();
    cast.velocity = o.velocity.cast<Scalar>();
    cast.radius = static_cast<Scalar>(o.radius);
    obstacles.push_back(cast);
  }
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  mpc::State<Scalar> x = scenario.start.cast<Scalar>();
  const Scalar h = config.sampling_time;
  const mpc::Lemniscate<Scalar> path;
  Eigen::Matrix<Scalar, 3, N> reference;
  Trace trace;
  for (int k = 0; k < scenario.steps; ++k) {
    mpc::sampleHorizon(path, h * Scalar(k), h, reference);
    trace.status.push_back(planner->step(x, reference));
    const auto& u = planner->result().command;
    trace.command.push_back(u.template cast<double>());
    mpc::Input<Scalar> applied = u;
    for (const auto& d : scenario.disturbances) {
      if (d.step == k) applied += d.acceleration.cast<Scalar>();
    }
    x = mpc::stepModel<Scalar>(x, applied, h);
  }
  return trace;
}

template <int N>
void compare(const std::string& name) {
  const auto scenario = mpc::sim::makeScenario(name);
  REQUIRE(scenario);
  for (mpc::SmoothingMode mode :
       {mpc::SmoothingMode::Asynchronous, mpc::SmoothingMode::Continuous}) {
    CAPTURE(name, N, mpc::toString(mode));
    const Trace f = run<float, N>(*scenario, mode);
    const Trace d = run<double, N>(*scenario, mode);
    int mismatches = 0;
    double max_du = 0.0;
    for (std::size_t k = 0; k < f.status.size(); ++k) {
      if (f.status[k] != d.status[k]) {
        ++mismatches;
        UNSCOPED_INFO("step " << k << ": float " << mpc::toString(f.status[k]) << ", double "
                              << mpc::toString(d.status[k]));
      }
      max_du = std::max(max_du, (f.command[k] - d.command[k]).cwiseAbs().maxCoeff());
    }
    CHECK(mismatches == 0);
    CHECK(max_du <= 1e-3);
  }
}

}  // namespace

TEST_CASE("planner float: the paper's scenarios give double's statuses and commands",
          "[planner][float][scenario]") {
  for (const char* name : {"tracking", "obstacle", "aps-vs-cps", "full"}) {
    compare<10>(name);
    compare<20>(name);
  }
}
