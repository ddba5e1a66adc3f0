// <mpc/path_smoothing.hpp>: APS state selection (eq. 20–21) — threshold
// boundary, first step, reset, CPS — through PathSmoother directly and
// through the Planner's result().smoothing.

#include <mpc/path_smoothing.hpp>
#include <mpc/planner.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using plantest::Vector3;
using plantest::Vector6;
using State = mpc::State<double>;

namespace {
State state(double px, double py, double pz, double vx = 0, double vy = 0, double vz = 0) {
  return (State() << px, py, pz, vx, vy, vz).finished();
}
}  // namespace

TEST_CASE("path smoothing: PathSmoother follows eq. 20–21", "[aps]") {
  mpc::PathSmoother<double> aps(0.3, mpc::SmoothingMode::Asynchronous);
  const State predicted = state(0, 0, 0, 0.1, -0.2, 0.3);  // x̂[1|k−1], with a velocity

  SECTION("first step: the measured state, error 0, no reset") {
    const State measured = state(5, 5, 5);
    const auto d = aps.select(measured);
    CHECK(d.fed_measured);
    CHECK_FALSE(d.reset);
    CHECK(d.error == 0.0);
    CHECK(d.fed_state == measured);
  }

  aps.remember(predicted);

  SECTION("e exactly ē: the measurement, and it counts as a reset") {
    // ‖(0.3, 0, 0)‖ rounds to exactly 0.3: sqrt(fl(0.3²)) = 0.3 in binary64.
    const State measured = state(0.3, 0, 0, 1, 1, 1);
    const auto d = aps.select(measured);
    REQUIRE(d.error == 0.3);
    CHECK(d.fed_measured);
    CHECK(d.reset);
    CHECK(d.fed_state == measured);
  }

  SECTION("e one ulp below ē: the prediction, whole state (position and velocity)") {
    const State measured = state(std::nextafter(0.3, 0.0), 0, 0, 1, 1, 1);
    const auto d = aps.select(measured);
    REQUIRE(d.error < 0.3);
    CHECK_FALSE(d.fed_measured);
    CHECK_FALSE(d.reset);
    CHECK(d.fed_state == predicted);
  }

  SECTION("the error is the position distance only (eq. 20), velocity ignored") {
    const auto d = aps.select(state(0.1, 0.2, -0.2, 9, 9, 9));
    CHECK(d.error == Approx(0.3).epsilon(1e-15));
    const auto small = aps.select(state(0.0, 0.0, 0.29, -50, 50, 0));
    CHECK_FALSE(small.fed_measured);
  }

  SECTION("near an obstacle: the measurement below ē, not a reset; above ē a reset") {
    const State measured = state(0.01, 0, 0, 1, 1, 1);
    const auto d = aps.select(measured, true);
    CHECK(d.fed_measured);
    CHECK(d.near_obstacle);
    CHECK_FALSE(d.reset);
    CHECK(d.fed_state == measured);
    const auto far = aps.select(state(0.3, 0, 0), true);
    CHECK(far.reset);
    CHECK_FALSE(far.near_obstacle);
    CHECK_FALSE(aps.select(measured, false).near_obstacle);
  }

  SECTION("reset(): the next selection uses the measurement again") {
    REQUIRE_FALSE(aps.select(state(0.01, 0, 0)).fed_measured);
    aps.reset();
    const auto d = aps.select(state(0.01, 0, 0));
    CHECK(d.fed_measured);
    CHECK_FALSE(d.reset);
    CHECK(d.error == 0.0);
  }

  SECTION("ē = 0: always the measurement") {
    mpc::PathSmoother<double> zero(0.0, mpc::SmoothingMode::Asynchronous);
    zero.remember(predicted);
    const auto d = zero.select(predicted);  // e = 0 ≥ 0
    CHECK(d.fed_measured);
  }
}

namespace {
/// The planner's APS error after one step at the origin and a jump of `jump` metres along x
/// with the reference.
template <typename Scalar>
Scalar errorAfterJump(Scalar jump) {
  mpc::Planner<5, Scalar> planner;
  mpc::State<Scalar> x = mpc::State<Scalar>::Zero();
  Eigen::Matrix<Scalar, 3, 5> reference = Eigen::Matrix<Scalar, 3, 5>::Zero();
  planner.step(Scalar(0), x, reference);
  x(0) = jump;
  reference.row(0).setConstant(jump);
  planner.step(Scalar(0.2), x, reference);
  return planner.result().smoothing.error;
}
}  // namespace

TEST_CASE("path smoothing: the error of a huge position jump is finite", "[aps]") {
  // ‖(1e200, 0, 0)‖ by its square overflowed to inf: a Success step then reported
  // smoothing.error = inf. The distance is 1e200; a difference beyond the range reports the
  // largest finite number.
  mpc::PathSmoother<double> aps(0.3, mpc::SmoothingMode::Asynchronous);
  aps.remember(state(0, 0, 0));
  auto d = aps.select(state(1e200, 0, 0));
  CHECK(d.error == Approx(1e200));
  CHECK(d.reset);
  const double max = std::numeric_limits<double>::max();
  aps.remember(state(-max, 0, 0));
  d = aps.select(state(max, 0, 0));
  CHECK(d.error == max);
  CHECK(d.reset);

  // Through the planner, in both precisions (an adversarial test's find: the step was a
  // Success).
  CHECK(errorAfterJump<double>(1e200) == Approx(1e200).epsilon(1e-6));
  CHECK(errorAfterJump<float>(3e19f) == Approx(3e19f).epsilon(1e-3));
}

TEST_CASE("path smoothing: CPS always feeds the measured state", "[aps]") {
  mpc::PathSmoother<double> cps(0.3, mpc::SmoothingMode::Continuous);
  CHECK(cps.mode() == mpc::SmoothingMode::Continuous);
  cps.remember(state(0, 0, 0));
  for (double e : {0.0, 0.01, 0.299, 0.3, 2.0}) {
    const State measured = state(e, 0, 0);
    const auto d = cps.select(measured);
    CAPTURE(e);
    CHECK(d.fed_measured);
    CHECK_FALSE(d.reset);  // CPS never "resets": it never left the measurement
    CHECK(d.fed_state == measured);
    CHECK(d.error == Approx(e).margin(1e-15));  // still reported
  }
}

namespace {
constexpr int kN = 10;

mpc::PlannerConfig<double> configWith(mpc::SmoothingMode mode) {
  mpc::PlannerConfig<double> config;
  config.smoothing = mode;
  return config;
}
}  // namespace

TEST_CASE("path smoothing: the planner's APS selection (result().smoothing)", "[aps][planner]") {
  // At rest at the origin with the reference there: the plan is exactly zero,
  // so x̂[1|k−1] = 0 and e[k] = ‖ȳ[k]‖ exactly.
  auto planner = std::make_unique<mpc::Planner<kN>>(mpc::PlannerConfig<double>{});
  REQUIRE(planner->config().smoothing == mpc::SmoothingMode::Asynchronous);
  REQUIRE(planner->config().aps_threshold == 0.3);
  const Eigen::Matrix<double, 3, kN> origin = Eigen::Matrix<double, 3, kN>::Zero();

  // First step: the measurement.
  REQUIRE(planner->step(State::Zero(), origin) == mpc::PlannerStatus::Success);
  CHECK(planner->result().smoothing.fed_measured);
  CHECK(planner->result().smoothing.error == 0.0);
  REQUIRE(planner->result().predicted_states.col(0).isZero(0.0));

  SECTION("e = ē exactly → measured (reset)") {
    const State measured = state(0, 0.3, 0);
    planner->step(measured, origin);
    const auto& s = planner->result().smoothing;
    REQUIRE(s.error == 0.3);
    CHECK(s.fed_measured);
    CHECK(s.reset);
    CHECK(s.fed_state == measured);
  }
  SECTION("e just below ē → the prediction") {
    planner->step(state(0, std::nextafter(0.3, 0.0), 0), origin);
    const auto& s = planner->result().smoothing;
    REQUIRE(s.error < 0.3);
    CHECK_FALSE(s.fed_measured);
    CHECK_FALSE(s.reset);
    CHECK(s.fed_state == State::Zero());
  }
  SECTION("reset() → the measurement again, even for a tiny error") {
    planner->reset();
    const State measured = state(0.001, 0, 0);
    planner->step(measured, origin);
    const auto& s = planner->result().smoothing;
    CHECK(s.fed_measured);
    CHECK_FALSE(s.reset);
    CHECK(s.error == 0.0);
    CHECK(s.fed_state == measured);
  }
}

TEST_CASE("path smoothing: the planner's error is ‖ȳ[k] − ŷ[1|k−1]‖ of its own last plan",
          "[aps][planner]") {
  // A moving vehicle: the error is computed here from the previous
  // result's first predicted position and must match bit for bit, and the
  // choice must follow it (≥ ē measured, < ē prediction) on every step.
  const auto mode = GENERATE(mpc::SmoothingMode::Asynchronous, mpc::SmoothingMode::Continuous);
  INFO("mode " << mpc::toString(mode));
  auto planner = std::make_unique<mpc::Planner<kN>>(configWith(mode));
  std::mt19937 rng(99);
  State measured = state(0.1, -0.2, 0.5, 0.3, 0.0, 0.1);
  int fed_prediction = 0, resets = 0;
  for (int k = 0; k < 40; ++k) {
    const auto ref =
        plantest::straightReference<kN>(Vector3(0, 0, 0.5), Vector3(0.5, 0.2, 0), 0.2, 0.2 * k);
    State expected_prediction = State::Zero();
    const bool first = k == 0;
    if (!first) expected_prediction = planner->result().predicted_states.col(0);
    REQUIRE(planner->step(measured, ref) == mpc::PlannerStatus::Success);
    const auto& s = planner->result().smoothing;
    CAPTURE(k);
    if (first) {
      CHECK(s.fed_measured);
      CHECK(s.error == 0.0);
    } else {
      const double e = (measured.head<3>() - expected_prediction.head<3>()).norm();
      CHECK(s.error == e);
      if (mode == mpc::SmoothingMode::Continuous || e >= 0.3) {
        CHECK(s.fed_measured);
        CHECK(s.fed_state == measured);
        CHECK(s.reset == (mode == mpc::SmoothingMode::Asynchronous));
      } else {
        CHECK_FALSE(s.fed_measured);
        CHECK(s.fed_state == expected_prediction);
        ++fed_prediction;
      }
      resets += s.reset ? 1 : 0;
    }
    // Plant: the model plus a random kick now and then, sometimes above ē.
    Vector3 kick = Vector3::Zero();
    if (k % 7 == 3) kick = plantest::randomVector(rng, 3, 6.0);
    measured = plantest::integrate<double>(measured, planner->result().command + kick, 0.2);
  }
  if (mode == mpc::SmoothingMode::Asynchronous) {
    CHECK(fed_prediction > 10);
    CHECK(resets > 0);
  } else {
    CHECK(fed_prediction == 0);
    CHECK(resets == 0);
  }
}

TEST_CASE("path smoothing: near a sphere the planner feeds the measurement",
          "[aps][planner][obstacles]") {
  // At rest at the origin, reference there, a sphere of radius 0.25 whose
  // centre is placed so that the measured position is just inside or just
  // outside radius + activation_margin (0.30 m; at rest no travel is added).
  // The APS error (0.01 m) stays far below ē, so only the override can make
  // the planner feed the measurement.
  const bool override_on = GENERATE(true, false);
  const double gap = GENERATE(-1e-3, 1e-3);  // distance beyond the activation distance
  INFO("override " << override_on << ", gap " << gap);
  mpc::PlannerConfig<double> config;
  config.aps_measured_near_obstacles = override_on;
  auto planner = std::make_unique<mpc::Planner<kN>>(config);
  const Eigen::Matrix<double, 3, kN> origin = Eigen::Matrix<double, 3, kN>::Zero();
  REQUIRE(planner->step(State::Zero(), origin) == mpc::PlannerStatus::Success);
  REQUIRE(planner->result().predicted_states.col(0).isZero(0.0));

  const State measured = state(0.01, 0, 0);
  mpc::Obstacle<double> sphere;
  sphere.radius = 0.25;
  sphere.centre = Vector3(0.01 + sphere.radius + config.activation_margin + gap, 0, 0);
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  planner->step(measured, origin);
  const auto& s = planner->result().smoothing;
  CHECK_FALSE(s.reset);
  CHECK(s.error == Approx(0.01).margin(1e-15));
  const bool expect_measured = override_on && gap < 0;
  CHECK(s.fed_measured == expect_measured);
  CHECK(s.near_obstacle == expect_measured);
  CHECK(s.fed_state == (expect_measured ? measured : State::Zero()));
}
