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

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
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

namespace {

struct PassFlight {
  int fallbacks = 0;       ///< steps that used the previous plan or braked
  double clearance = 1e9;  ///< min over the flown states of ‖p − O‖ − r, m
};

// A sphere centred on the reference line 4 m ahead, the vehicle flying at
// the reference's speed: a pass through the centre, the deepest there is.
template <typename Scalar>
PassFlight flyPass(double radius, double speed) {
  constexpr int N = 20;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>();
  mpc::Obstacle<Scalar> sphere;
  sphere.centre = Eigen::Matrix<Scalar, 3, 1>(4, 0, 1);
  sphere.radius = static_cast<Scalar>(radius);
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<Scalar>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  const Scalar h = planner->config().sampling_time;
  mpc::State<Scalar> x;
  x << 0, 0, 1, static_cast<Scalar>(speed), 0, 0;
  PassFlight flight;
  for (int k = 0; k < 40; ++k) {
    Eigen::Matrix<Scalar, 3, N> reference;
    for (int j = 0; j < N; ++j) {
      reference.col(j) << static_cast<Scalar>(speed) * h * static_cast<Scalar>(k + j + 1), 0, 1;
    }
    planner->step(x, reference);
    const auto fallback = planner->result().fallback;
    flight.fallbacks +=
        fallback == mpc::Fallback::PreviousPlan || fallback == mpc::Fallback::Braking;
    x = mpc::stepModel<Scalar>(x, planner->result().command, h);
    flight.clearance =
        std::min(flight.clearance,
                 static_cast<double>((x.template head<3>() - sphere.centre).norm()) - radius);
  }
  return flight;
}

}  // namespace

TEST_CASE("planner float: a pass through a sphere's centre is flown as in double",
          "[planner][float][obstacles]") {
  // Float once fell back at most steps of these passes and flew up to 1 m
  // into the sphere: its QPs went round (infeasible hard QPs) or ended
  // Inaccurate (soft QPs, whose exact penalty dwarfs the cost's multipliers).
  for (const auto& [radius, speed] :
       {std::pair{0.5, 3.0}, std::pair{1.0, 2.0}, std::pair{1.0, 3.0}, std::pair{2.0, 2.0}}) {
    CAPTURE(radius, speed);
    const PassFlight f = flyPass<float>(radius, speed);
    const PassFlight d = flyPass<double>(radius, speed);
    CAPTURE(f.fallbacks, d.fallbacks, f.clearance, d.clearance);
    CHECK(d.clearance > 0.0);
    CHECK(f.clearance > 0.0);
    CHECK(f.fallbacks <= d.fallbacks + 1);
  }
}

namespace {

// Cruise on the reference line at its speed: the plan's inputs along the
// path decay geometrically, into the subnormal range after a few dozen steps
// in float and a few hundred in double. Returns the steps not Success.
template <typename Scalar>
int cruise(int steps) {
  constexpr int N = 20;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>();
  const Scalar h = planner->config().sampling_time;
  mpc::State<Scalar> x;
  x << 0, 0, 1, Scalar(2.5), 0, 0;
  int failures = 0;
  for (int k = 0; k < steps; ++k) {
    Eigen::Matrix<Scalar, 3, N> reference;
    for (int j = 0; j < N; ++j) reference.col(j) << Scalar(2.5) * h * Scalar(k + j + 1), 0, 1;
    failures += planner->step(x, reference) != mpc::PlannerStatus::Success;
    x = mpc::stepModel<Scalar>(x, planner->result().command, h);
  }
  return failures;
}

}  // namespace

TEST_CASE("planner float: a steady cruise never falls back as its inputs become subnormal",
          "[planner][float]") {
  // The QP's dual test had no absolute floor: an axis whose gradient and
  // solution were all subnormal failed it (allowance τd·size underflowing to
  // zero), every solve ended NumericalError, and after five previous-plan
  // steps the planner braked, in float from step 28, in double from 238.
  CHECK(cruise<float>(200) == 0);
  CHECK(cruise<double>(300) == 0);
}
