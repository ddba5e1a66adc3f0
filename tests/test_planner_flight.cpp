// The planner's flight promises at the edges: statuses that say what
// happened (hard and soft QP reported apart, softened only when rows made the
// hard QP infeasible), the per-step budget, bounded plan reuse, overflow-safe
// distances, the row capacity keeping the earliest samples, any Eigen shape
// of reference, and the attitude map at extreme but valid settings.

#include "planner_test_utils.hpp"
#include "scenario.hpp"

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <set>
#include <vector>

namespace {

template <typename PlannerType>
void checkCommand(const PlannerType& planner) {
  const auto& r = planner.result();
  const auto& c = planner.config();
  REQUIRE(r.command.allFinite());
  REQUIRE(r.planned_inputs.allFinite());
  REQUIRE(r.predicted_states.allFinite());
  CHECK((r.command.array() >= c.input_lower.array()).all());
  CHECK((r.command.array() <= c.input_upper.array()).all());
}

mpc::Obstacle<double> paperSphere() {
  mpc::Obstacle<double> o;
  o.centre = Eigen::Vector3d(0.0, 0.0, 0.75);
  o.radius = 0.25;
  return o;
}

// A reference far away: many input bounds active, many active-set changes.
Eigen::Matrix<double, 3, 20> farReference() {
  Eigen::Matrix<double, 3, 20> ref;
  for (int j = 0; j < 20; ++j) ref.col(j) = Eigen::Vector3d(50.0, -40.0, 30.0);
  return ref;
}

}  // namespace

TEST_CASE("planner flight: a hard QP that fails without rows is not reported softened",
          "[planner][flight][status]") {
  mpc::PlannerConfig<double> config;
  config.qp.max_iterations = 1;  // every solve that needs two changes stops
  auto planner = std::make_unique<mpc::Planner<20>>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  const mpc::State<double> x = mpc::State<double>::Zero();
  const mpc::PlannerStatus s = planner->step(x, farReference());
  const auto& r = planner->result();
  CHECK(r.num_rows == 0);
  CHECK(r.hard_qp == mpc::QpStatus::IterationLimit);
  CHECK(r.soft_qp == mpc::QpStatus::NotRun);
  CHECK(s == mpc::PlannerStatus::Braking);  // no plan yet to fall back on
  CHECK(r.fallback == mpc::Fallback::Braking);
  checkCommand(*planner);
}

TEST_CASE("planner flight: a warm-started solve that fails numerically is repeated cold once",
          "[planner][flight][status]") {
  // Tolerances no rounding meets, and no refinement: every solve fails its
  // verification (a reference within reach, so that some inputs are free:
  // held bounds' multipliers balance their entries exactly). The first step
  // has no warm start and solves once; the next starts warm, fails, and
  // tries once more from cold.
  mpc::PlannerConfig<double> config;
  config.qp.primal_tolerance = 1e-300;
  config.qp.dual_tolerance = 1e-300;
  config.qp.refinement_steps = 0;
  auto planner = std::make_unique<mpc::Planner<20>>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  const mpc::State<double> x = mpc::State<double>::Zero();
  const auto failed = [](mpc::QpStatus s) {
    return s == mpc::QpStatus::NumericalError || s == mpc::QpStatus::Inaccurate;
  };
  const Eigen::Matrix<double, 3, 20> near = Eigen::Matrix<double, 3, 20>::Constant(0.1);
  CHECK(planner->step(x, near) == mpc::PlannerStatus::Braking);
  CHECK(planner->result().qp_solves == 1);
  CHECK(failed(planner->result().hard_qp));
  CHECK(planner->step(x, near) == mpc::PlannerStatus::PreviousPlanUsed);
  CHECK(planner->result().qp_solves == 2);
  CHECK(failed(planner->result().hard_qp));
  CHECK(planner->result().soft_qp == mpc::QpStatus::NotRun);
  checkCommand(*planner);
}

TEST_CASE("planner flight: the step budget bounds the work and the plan is reused a bounded "
          "number of times",
          "[planner][flight][budget]") {
  mpc::PlannerConfig<double> config;
  config.active_set_budget = 2;
  config.max_plan_reuse = 3;
  auto planner = std::make_unique<mpc::Planner<20>>(config);
  mpc::State<double> x = mpc::State<double>::Zero();
  std::vector<mpc::Fallback> fallbacks;
  for (int k = 0; k < 6; ++k) {
    CHECK(planner->step(x, farReference()) == mpc::PlannerStatus::BudgetExhausted);
    CHECK(planner->result().active_set_changes <= 2);
    checkCommand(*planner);
    fallbacks.push_back(planner->result().fallback);
    x = mpc::stepModel<double>(x, planner->result().command, 0.2);
  }
  using F = mpc::Fallback;
  // Braking first (no plan), then that plan three times, then braking
  // afresh from the state reached, whose plan may stand in again.
  CHECK(fallbacks == std::vector<F>{F::Braking, F::PreviousPlan, F::PreviousPlan, F::PreviousPlan,
                                    F::Braking, F::PreviousPlan});

  // The default budget is never what ends a paper-scenario step.
  auto paper = std::make_unique<mpc::Planner<20>>();
  REQUIRE(paper->setObstacles(std::vector<mpc::Obstacle<double>>{paperSphere()}) ==
          mpc::PlannerSetupStatus::Success);
  x << 0, 0, 0.2, 0, 0, 0;
  const mpc::Lemniscate<double> path;
  Eigen::Matrix<double, 3, 20> ref;
  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(path, 0.2 * k, 0.2, ref);
    CHECK(paper->step(x, ref) != mpc::PlannerStatus::BudgetExhausted);
    x = mpc::stepModel<double>(x, paper->result().command, 0.2);
  }
}

TEST_CASE("planner flight: a finite reference so large that the cost overflows is refused",
          "[planner][flight][status]") {
  auto planner = std::make_unique<mpc::Planner<20>>();
  mpc::State<double> x = mpc::State<double>::Zero();
  x(3) = 0.8;
  const Eigen::Matrix<double, 3, 20> ref = Eigen::Matrix<double, 3, 20>::Constant(1e308);
  for (int k = 0; k < 3; ++k) {
    CHECK(planner->step(x, ref) == mpc::PlannerStatus::InvalidReference);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    checkCommand(*planner);
    CHECK(planner->result().command(0) < 0.0);  // braking against the motion
  }
  // A finite state as large: refused as a state.
  x(0) = 1e308;
  CHECK(planner->step(x, Eigen::Matrix<double, 3, 20>::Zero()) == mpc::PlannerStatus::InvalidState);
  checkCommand(*planner);
  // A velocity whose free motion over the horizon overflows, even where the
  // cost would not see it (no tracking weight on that axis): refused.
  mpc::PlannerConfig<double> blind;
  blind.tracking_weight.x() = 0.0;
  auto untracked = std::make_unique<mpc::Planner<20>>(blind);
  mpc::State<double> fast = mpc::State<double>::Zero();
  fast(3) = 1e308;
  CHECK(untracked->step(fast, Eigen::Matrix<double, 3, 20>::Zero()) ==
        mpc::PlannerStatus::InvalidState);
  checkCommand(*untracked);
  CHECK(untracked->result().predicted_states.allFinite());
}

TEMPLATE_TEST_CASE("planner flight: a vehicle inside a huge sphere is inside, not infinitely clear",
                   "[planner][flight][overflow]", float, double) {
  using Scalar = TestType;
  const int e = std::is_same<Scalar, float>::value ? 70 : 600;
  mpc::Obstacle<Scalar> sphere;
  sphere.centre << std::ldexp(Scalar(1), e), Scalar(0), Scalar(0);
  sphere.radius = std::ldexp(Scalar(1), e + 1);
  auto planner = std::make_unique<mpc::Planner<10, Scalar>>();
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<Scalar>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  const mpc::State<Scalar> x = mpc::State<Scalar>::Zero();
  const Eigen::Matrix<Scalar, 3, 10> ref = Eigen::Matrix<Scalar, 3, 10>::Zero();
  const mpc::PlannerStatus s = planner->step(x, ref);
  CAPTURE(mpc::toString(s));
  CHECK_FALSE(mpc::succeeded(s));
  CHECK(std::isfinite(planner->result().min_clearance));
  CHECK(planner->result().min_clearance < Scalar(0));
  checkCommand(*planner);
}

TEST_CASE("planner flight: when rows run out, the earliest samples keep theirs",
          "[planner][flight][rows]") {
  // Flying along +x at 1 m/s: the unforced prediction meets a far sphere
  // (listed first) at samples 8–12 and a near one at samples 3–5.
  mpc::Obstacle<double> far, near;
  far.centre = Eigen::Vector3d(2.0, 0.0, 0.0);
  far.radius = 0.5;
  near.centre = Eigen::Vector3d(0.8, 0.0, 0.0);
  near.radius = 0.25;
  auto planner = std::make_unique<mpc::Planner<20, double, 16, 4>>();
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{far, near}) ==
          mpc::PlannerSetupStatus::Success);
  mpc::State<double> x = mpc::State<double>::Zero();
  x(3) = 1.0;
  Eigen::Matrix<double, 3, 20> ref;
  for (int j = 0; j < 20; ++j) ref.col(j) = Eigen::Vector3d(0.2 * (j + 1), 0.0, 0.0);
  const mpc::PlannerStatus s = planner->step(x, ref);
  const auto& r = planner->result();
  REQUIRE(r.num_rows == 4);
  std::set<std::pair<int, int>> kept;
  for (int k = 0; k < 4; ++k)
    kept.insert(
        {r.rows[static_cast<std::size_t>(k)].sample, r.rows[static_cast<std::size_t>(k)].obstacle});
  CHECK(kept == std::set<std::pair<int, int>>{{3, 1}, {4, 1}, {5, 1}, {8, 0}});
  CHECK_FALSE(mpc::succeeded(s));
  checkCommand(*planner);
}

TEST_CASE("planner flight: any Eigen shape of reference, fixed 3N vectors included",
          "[planner][flight][api]") {
  auto a = std::make_unique<mpc::Planner<10>>();
  auto b = std::make_unique<mpc::Planner<10>>();
  auto c = std::make_unique<mpc::Planner<10>>();
  Eigen::Matrix<double, 3, 10> columns;
  for (int j = 0; j < 10; ++j) columns.col(j) = Eigen::Vector3d(0.1 * j, -0.05 * j, 0.7);
  const Eigen::Matrix<double, 30, 1> stacked =
      Eigen::Map<const Eigen::Matrix<double, 30, 1>>(columns.data());
  const Eigen::VectorXd dynamic = stacked;
  const mpc::State<double> x = mpc::State<double>::Zero();
  REQUIRE(a->step(x, columns) == mpc::PlannerStatus::Success);
  REQUIRE(b->step(x, stacked) == mpc::PlannerStatus::Success);
  REQUIRE(c->step(x, dynamic) == mpc::PlannerStatus::Success);
  CHECK(a->result().planned_inputs == b->result().planned_inputs);
  CHECK(a->result().planned_inputs == c->result().planned_inputs);
  // A wrong fixed shape is refused at run time.
  CHECK(a->step(x, Eigen::Matrix<double, 10, 3>::Zero()) == mpc::PlannerStatus::InvalidReference);
}

TEMPLATE_TEST_CASE("planner flight: the attitude map refuses settings whose squares overflow",
                   "[planner][flight][attitude]", float, double) {
  using Scalar = TestType;
  const int e = std::is_same<Scalar, float>::value ? 100 : 1000;
  mpc::AttitudeThrustMapSettings<Scalar> s;
  s.mass = std::ldexp(s.mass, e);
  s.min_thrust = std::ldexp(s.min_thrust, e);
  s.max_thrust = std::ldexp(s.max_thrust, e);
  s.max_tilt = Scalar(1.2);
  CHECK(mpc::validate(s) == mpc::AttitudeMapStatus::InvalidSettings);
  const mpc::AttitudeThrustMap<Scalar> map(s);
  typename mpc::AttitudeThrustMap<Scalar>::Command out;
  map.exact(Eigen::Matrix<Scalar, 3, 1>(Scalar(3), Scalar(-2), Scalar(1)), out);
  CHECK(std::isfinite(out.thrust));
  // One binade less: the squares exist, and the cap holds.
  mpc::AttitudeThrustMapSettings<Scalar> t = s;
  const int back = std::is_same<Scalar, float>::value ? 50 : 500;
  t.mass = std::ldexp(t.mass, -back);
  t.min_thrust = std::ldexp(t.min_thrust, -back);
  t.max_thrust = std::ldexp(t.max_thrust, -back);
  REQUIRE(mpc::validate(t) == mpc::AttitudeMapStatus::Success);
  const mpc::AttitudeThrustMap<Scalar> valid(t);
  valid.exact(Eigen::Matrix<Scalar, 3, 1>(Scalar(30), Scalar(-20), Scalar(10)), out);
  CHECK(out.thrust <= t.max_thrust);
}

TEST_CASE("planner flight: a near-DBL_MAX horizontal request still respects max_tilt",
          "[planner][flight][attitude]") {
  mpc::AttitudeThrustMapSettings<double> s;
  s.max_tilt = 0.1;
  s.mass = 0.5;
  s.max_thrust = 100.0;
  REQUIRE(mpc::validate(s) == mpc::AttitudeMapStatus::Success);
  const mpc::AttitudeThrustMap<double> map(s);
  mpc::AttitudeThrustMap<double>::Command out;
  const double huge = 0.9 * std::numeric_limits<double>::max();
  for (double yaw : {0.0, 0.7, -2.1}) {
    map.exact(Eigen::Vector3d(huge, -huge, 0.0), out, yaw);
    const double tilt = std::acos(std::cos(out.roll) * std::cos(out.pitch));
    CHECK(tilt <= s.max_tilt + 1e-12);
    CHECK(out.thrust <= s.max_thrust);
  }
}

TEST_CASE("planner flight: every step QP of the paper's scenarios passes an independent KKT check",
          "[planner][flight][kkt]") {
  for (const char* name : {"obstacle", "aps-vs-cps", "full"}) {
    const auto scenario = mpc::sim::makeScenario(name);
    REQUIRE(scenario);
    for (auto policy :
         {mpc::ObstacleRowPolicy::EveryCollision, mpc::ObstacleRowPolicy::FirstCollision}) {
      mpc::PlannerConfig<double> config;
      config.row_policy = policy;
      auto planner = std::make_unique<mpc::Planner<20>>(config);
      REQUIRE(planner->setObstacles(scenario->obstacles) == mpc::PlannerSetupStatus::Success);
      mpc::State<double> x = scenario->start;
      const mpc::Lemniscate<double> path;
      Eigen::Matrix<double, 3, 20> ref;
      int checked = 0, with_rows = 0;
      for (int k = 0; k < scenario->steps; ++k) {
        CAPTURE(name, mpc::toString(policy), k);
        mpc::sampleHorizon(path, 0.2 * k, 0.2, ref);
        planner->step(x, ref);
        const auto& r = planner->result();
        if (r.fallback == mpc::Fallback::None) {
          const plantest::StepKkt kkt = plantest::stepKkt(*planner, 1e-8);
          CHECK(kkt.primal <= 1e-8);
          CHECK(kkt.stationarity <= 1e-8);
          ++checked;
          with_rows += r.num_rows > 0;
        }
        mpc::Input<double> u = r.command;
        for (const auto& d : scenario->disturbances) {
          if (d.step == k) u += d.acceleration;
        }
        x = mpc::stepModel<double>(x, u, 0.2);
      }
      CHECK(checked >= 90);
      CHECK(with_rows >= 20);
    }
  }
}
