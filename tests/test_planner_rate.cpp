// The timed step (Planner::step(time, …)): calls h apart are the untimed
// step bit for bit; calls at five times the rate, or with ±20 % jitter,
// keep the continuous clearance and track about as well (the same h, so the
// same horizon); the clock refuses times that are not later.
#include "planner_test_utils.hpp"
#include "scenario.hpp"

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

using plantest::Vector3;
using plantest::Vector6;

namespace {

constexpr int kN = 20;

mpc::sim::RunResult runAt(const std::string& name, std::optional<double> rate, double jitter = 0.0,
                          unsigned seed = 1) {
  const auto scenario = mpc::sim::makeScenario(name);
  REQUIRE(scenario);
  mpc::sim::RunOptions options;
  options.rate_hz = rate;
  options.jitter = jitter;
  options.seed = seed;
  auto runs = mpc::sim::runScenario(*scenario, options);
  REQUIRE(runs.size() == 1);
  REQUIRE(runs.front().error.empty());
  return runs.front();
}

}  // namespace

TEST_CASE("timed step: calls exactly h apart are the untimed step, bit for bit",
          "[planner][rate]") {
  const bool moving = GENERATE(false, true);
  CAPTURE(moving);
  auto untimed = std::make_unique<mpc::Planner<kN>>();
  auto timed = std::make_unique<mpc::Planner<kN>>();
  mpc::Obstacle<double> sphere;
  sphere.centre = Vector3(0, 0, 0.75);
  if (moving) sphere.velocity = Vector3(0.05, -0.03, 0.0);
  for (auto* p : {untimed.get(), timed.get()}) {
    REQUIRE(p->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
            mpc::PlannerSetupStatus::Success);
  }
  const mpc::Lemniscate<double> path;
  Eigen::Matrix<double, 3, kN> reference;
  Vector6 x;
  x << 0, 0, 0.2, 0, 0, 0;
  double t = 0.0;  // the untimed clock's own sum
  int with_rows = 0;
  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(path, 0.2 * k, 0.2, reference);
    Vector6 measured = x;
    if (k == 30 || k == 31) measured(3) += 0.4;  // APS resets and fallbacks too
    const auto a = untimed->step(measured, reference);
    // Static: any h-spaced times; moving: the same clock values.
    const auto b = timed->step(moving ? t : 0.2 * k, measured, reference);
    INFO("step " << k);
    REQUIRE(a == b);
    const auto& ra = untimed->result();
    const auto& rb = timed->result();
    REQUIRE(ra.planned_inputs == rb.planned_inputs);
    REQUIRE(ra.predicted_states == rb.predicted_states);
    REQUIRE(ra.smoothing.fed_state == rb.smoothing.fed_state);
    REQUIRE(ra.num_rows == rb.num_rows);
    REQUIRE(ra.active_set_changes == rb.active_set_changes);
    with_rows += ra.num_rows > 0;
    x = mpc::stepModel<double>(x, ra.command, 0.2);
    t = untimed->time() + 0.2;
  }
  CHECK(with_rows >= 10);
}

TEST_CASE("timed step: five times the rate keeps the path out and tracks as well",
          "[planner][rate][continuous]") {
  const auto once = runAt("obstacle", std::nullopt);
  const auto fast = runAt("obstacle", 25.0);  // h/5 apart, h = 0.2 s
  CHECK(fast.steps.size() == 5 * once.steps.size());
  const double radius = mpc::sim::makeScenario("obstacle")->obstacles[0].radius;
  WARN("obstacle at 1/h: rmse after take-off "
       << once.metrics.rmse_after_takeoff << " m, path clearance "
       << once.metrics.min_obstacle_distance_continuous[0]
       << " m; at 5/h: " << fast.metrics.rmse_after_takeoff << " m, "
       << fast.metrics.min_obstacle_distance_continuous[0] << " m, not clean "
       << fast.metrics.not_clean << ", fallbacks " << fast.metrics.fallbacks);
  CHECK(fast.metrics.min_obstacle_distance_continuous[0] >= radius - 1e-6);
  CHECK(fast.metrics.rmse_after_takeoff <= 1.2 * once.metrics.rmse_after_takeoff);
  CHECK(fast.metrics.fallbacks == 0);
}

TEST_CASE("timed step: periods jittered by 20 % stay clean", "[planner][rate][continuous]") {
  const double rate = GENERATE(5.0, 25.0, 50.0);
  const unsigned seed = GENERATE(1u, 2u, 3u);
  CAPTURE(rate, seed);
  const auto run = runAt("obstacle", rate, 0.2, seed);
  const double radius = mpc::sim::makeScenario("obstacle")->obstacles[0].radius;
  CHECK(run.metrics.not_clean == 0);
  CHECK(run.metrics.min_obstacle_distance_continuous[0] >= radius - 1e-6);
  for (const auto& s : run.steps) REQUIRE(s.command.allFinite());
}

TEST_CASE("timed step: a time that is not later is refused and changes nothing",
          "[planner][rate]") {
  auto planner = std::make_unique<mpc::Planner<kN>>();
  Vector6 x;
  x << 0, 0, 1, 0.5, 0, 0;
  const Eigen::Matrix<double, 3, kN> reference = Vector3(1, 0, 1).replicate(1, kN);
  REQUIRE(planner->step(3.0, x, reference) == mpc::PlannerStatus::Success);
  const auto plan = planner->result().predicted_states;
  for (double bad : {3.0, 2.9, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    CAPTURE(bad);
    CHECK(planner->step(bad, x, reference) == mpc::PlannerStatus::InvalidTime);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    CHECK(planner->result().command.allFinite());
    CHECK(planner->result().command(0) < 0.0);  // braking against the motion
    CHECK(planner->time() == 3.0);
  }
  // The clock and the plan were kept: a call h later reads it at sample 1.
  const Vector6 next = plan.col(0);
  REQUIRE(planner->step(3.2, next, reference) == mpc::PlannerStatus::Success);
  CHECK_FALSE(planner->result().smoothing.reset);
  CHECK(planner->result().smoothing.error == 0.0);
  // Between samples APS compares with the model's own solution there.
  const Vector6 mid =
      mpc::stepModel<double>(planner->result().smoothing.fed_state, planner->result().command, 0.1);
  REQUIRE(planner->step(3.3, mid, reference) == mpc::PlannerStatus::Success);
  CHECK(planner->result().smoothing.error < 1e-12);
  // Beyond the horizon the plan is forgotten: the measurement is fed.
  REQUIRE(planner->step(3.3 + 0.2 * kN + 0.1, x, reference) == mpc::PlannerStatus::Success);
  CHECK(planner->result().smoothing.fed_measured);
  CHECK(planner->result().smoothing.error == 0.0);
}

TEST_CASE("timed step: a moving sphere that has reached the vehicle counts as inside",
          "[planner][rate]") {
  // Given at time 0 two metres away, moving at 1 m/s: at time 2 s it is
  // centred on the (hovering) vehicle, which the step must see as inside.
  auto planner = std::make_unique<mpc::Planner<kN>>();
  mpc::Obstacle<double> sphere;
  sphere.centre = Vector3(-2.0, 0.0, 1.0);
  sphere.velocity = Vector3(1.0, 0.0, 0.0);
  sphere.radius = 0.3;
  sphere.time = 0.0;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  Vector6 x;
  x << 0, 0, 1, 0, 0, 0;
  const Eigen::Matrix<double, 3, kN> reference = Vector3(0, 0, 1).replicate(1, kN);
  CHECK(planner->step(0.0, x, reference) == mpc::PlannerStatus::Success);
  CHECK(planner->step(2.0, x, reference) == mpc::PlannerStatus::InsideObstacle);
  CHECK((planner->obstacleCentre(0) - x.head<3>()).norm() < 1e-12);
}
