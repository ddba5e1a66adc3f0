// The paper's experiments (docs/design.md §5) in closed loop through the shared
// harness (mpc::sim::runScenario, the same runs the example makes): tracking,
// obstacle, aps-vs-cps, full and noise on the linear plant; tracking and
// obstacle on the rigid-body plant; and Planner<20, float> against double.
// Measured values are printed with WARN so the README can quote them.

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"
#include "scenario.hpp"

#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using plantest::Vector3;
using plantest::Vector6;

namespace {

using mpc::sim::RunOptions;
using mpc::sim::RunResult;

constexpr double kThreshold = 0.3;  // ē
constexpr double kRadius = 0.25;    // r_min

std::vector<RunResult> runAll(const std::string& name, const RunOptions& options = RunOptions{}) {
  const auto scenario = mpc::sim::makeScenario(name);
  REQUIRE(scenario.has_value());
  auto runs = mpc::sim::runScenario(*scenario, options);
  REQUIRE(!runs.empty());
  for (const auto& run : runs) {
    INFO(run.label << ": " << run.error);
    REQUIRE(run.error.empty());
    REQUIRE(run.steps.size() == static_cast<std::size_t>(scenario->steps));
  }
  return runs;
}

RunResult runOne(const std::string& name, const RunOptions& options = RunOptions{}) {
  auto runs = runAll(name, options);
  REQUIRE(runs.size() == 1);
  return runs.front();
}

// No NaN anywhere in the records, commands within ±1 m/s² (the paper's bounds).
void checkSane(const RunResult& run) {
  INFO(run.label);
  for (const auto& s : run.steps) {
    CAPTURE(s.step);
    REQUIRE(s.true_state.allFinite());
    REQUIRE(s.measured.allFinite());
    REQUIRE(s.fed.allFinite());
    REQUIRE(s.command.allFinite());
    REQUIRE(std::isfinite(s.error));
    REQUIRE(std::isfinite(s.aps_error));
    REQUIRE(s.command.cwiseAbs().maxCoeff() <= 1.0 + 1e-9);
  }
  CHECK(std::isfinite(run.metrics.rmse));
  CHECK(run.metrics.max_abs_u <= 1.0 + 1e-9);
}

std::string statusCounts(const RunResult& run) {
  std::map<std::string, int> counts;
  for (const auto& s : run.steps) ++counts[mpc::toString(s.status)];
  std::ostringstream out;
  for (const auto& [name, count] : counts) out << name << ": " << count << "; ";
  return out.str();
}

std::string describe(const RunResult& run) {
  const auto& m = run.metrics;
  std::ostringstream out;
  out << run.label << " [" << mpc::toString(run.smoothing) << "] rmse " << m.rmse
      << " m, rmse after take-off " << m.rmse_after_takeoff << " m, max error " << m.max_error
      << " m, max |u| " << m.max_abs_u << ", jerk sum " << m.jerk_sum << ", max du " << m.max_du
      << ", APS resets " << m.aps_resets << " (";
  for (int k : m.aps_reset_steps) out << k << ' ';
  out << "), obstacle steps " << m.obstacle_steps << ", fallbacks " << m.fallbacks << ", not clean "
      << m.not_clean << ", max QP iterations " << m.qp_iterations_max;
  for (std::size_t o = 0; o < m.min_obstacle_distance.size(); ++o) {
    out << ", min distance at samples " << m.min_obstacle_distance[o] << " m, between samples "
        << m.min_obstacle_distance_between_samples[o] << " m";
  }
  // docs/design.md §6 (APS only delays): steps whose true position is inside the
  // sphere while the planner plans from its own prediction (outside it).
  int inside_on_prediction = 0;
  for (const auto& s : run.steps) {
    if (s.status == mpc::PlannerStatus::InsideObstacle && !s.fed_measured) ++inside_on_prediction;
  }
  out << ", statuses {" << statusCounts(run) << "}, inside-obstacle steps planned from the "
      << "APS prediction " << inside_on_prediction;
  return out.str();
}

// APS resets exactly where the recorded error reaches ē (never on step 0),
// CPS never resets and always plans from the measurement. Near a sphere APS
// feeds the measurement without a reset (aps_measured_near_obstacles).
void checkResets(const RunResult& run) {
  INFO(run.label);
  int resets = 0;
  for (const auto& s : run.steps) {
    CAPTURE(s.step, s.aps_error);
    if (run.smoothing == mpc::SmoothingMode::Asynchronous) {
      CHECK(s.aps_reset == (s.aps_error >= kThreshold && s.step > 0));
      // Measured exactly when reset or on the first step; else the prediction.
      CHECK(s.fed_measured == (s.aps_reset || s.step == 0 || s.fed_near_obstacle));
      CHECK_FALSE((s.aps_reset && s.fed_near_obstacle));
    } else {
      CHECK_FALSE(s.aps_reset);
      CHECK(s.fed_measured);
      CHECK(s.fed == s.measured);
    }
    resets += s.aps_reset ? 1 : 0;
  }
  CHECK(resets == run.metrics.aps_resets);
}

}  // namespace

TEST_CASE("scenario tracking: settles on the lemniscate", "[scenario]") {
  const auto run = runOne("tracking");
  WARN(describe(run));
  checkSane(run);
  CHECK(run.metrics.rmse_after_takeoff < 0.03);
  CHECK(run.metrics.not_clean == 0);
  CHECK(run.metrics.fallbacks == 0);
}

TEST_CASE("scenario obstacle: avoids the sphere in x/y and holds altitude", "[scenario]") {
  const auto run = runOne("obstacle");
  WARN(describe(run));
  checkSane(run);
  REQUIRE(run.metrics.min_obstacle_distance.size() == 1);
  // Default policy (every collision, activation margin): no sample inside.
  CHECK(run.metrics.min_obstacle_distance[0] >= kRadius - 1e-9);
  CHECK(run.metrics.obstacle_steps > 0);
  double worst_altitude = 0.0, min_horizontal = 1e9;
  for (const auto& s : run.steps) {
    if (s.step < 10) continue;
    worst_altitude = std::max(worst_altitude, std::abs(s.true_state(2) - 0.75));
    min_horizontal = std::min(min_horizontal, s.true_state.head<2>().norm());
  }
  WARN("obstacle: worst |z − 0.75| after take-off "
       << worst_altitude << " m, min horizontal distance to the axis " << min_horizontal << " m");
  CHECK(worst_altitude < 0.10);
  // Avoidance happens in x/y: with |Δz| < 0.1 m, a distance ≥ r needs
  // a horizontal offset of at least √(0.25² − 0.1²) ≈ 0.229 m.
  CHECK(min_horizontal >= std::sqrt(kRadius * kRadius - 0.01) - 1e-9);
}

TEST_CASE("scenario obstacle: policies and horizons (reported)", "[scenario]") {
  SECTION("the paper's first-collision policy") {
    RunOptions options;
    options.policy = mpc::ObstacleRowPolicy::FirstCollision;
    const auto run = runOne("obstacle", options);
    WARN("first-collision policy: " << describe(run));
    checkSane(run);
  }
  SECTION("every-collision without activation margin (chatter-prone)") {
    RunOptions options;
    options.activation_margin = 0.0;
    const auto run = runOne("obstacle", options);
    WARN("every-collision, margin 0: " << describe(run));
    checkSane(run);
  }
  SECTION("horizons 10 and 40") {
    for (int horizon : {10, 40}) {
      RunOptions options;
      options.horizon = horizon;
      const auto run = runOne("obstacle", options);
      WARN("N = " << horizon << ": " << describe(run));
      checkSane(run);
      CHECK(run.metrics.min_obstacle_distance[0] >= kRadius - 1e-9);
    }
  }
}

TEST_CASE("scenario aps-vs-cps: APS resets exactly where e ≥ ē; CPS never", "[scenario][aps]") {
  const auto runs = runAll("aps-vs-cps");
  REQUIRE(runs.size() == 2);
  const auto& cps = runs[0];
  const auto& aps = runs[1];
  REQUIRE(cps.smoothing == mpc::SmoothingMode::Continuous);
  REQUIRE(aps.smoothing == mpc::SmoothingMode::Asynchronous);
  WARN(describe(cps));
  WARN(describe(aps));
  for (const auto* run : {&cps, &aps}) {
    checkSane(*run);
    checkResets(*run);
  }
  CHECK(cps.metrics.aps_resets == 0);
  CHECK(aps.metrics.aps_resets > 0);
  // docs/design.md §6: on the paper's disturbance pattern APS does not lower
  // Σ‖Δu‖² against CPS (it delays the reaction). The scenario has no noise,
  // so seeds change nothing; the relation was checked instead across
  // horizons, kick sizes and without the obstacle (next test case).
  WARN("aps-vs-cps jerk sum: CPS " << cps.metrics.jerk_sum << ", APS " << aps.metrics.jerk_sum
                                   << " (ratio APS/CPS "
                                   << aps.metrics.jerk_sum / cps.metrics.jerk_sum << ")");
  CHECK_FALSE(aps.metrics.jerk_sum < cps.metrics.jerk_sum);
}

TEST_CASE("scenario aps-vs-cps: APS does not lower the jerk sum (robustness of the relation)",
          "[scenario][aps]") {
  // Default policy and activation margin. Measured when written: APS above
  // CPS for N = 10, 20, 40, kicks ×0.5 … ×1.5 and without the obstacle. With
  // margin 0 or the first-collision policy row chatter dominates both and the
  // order flips on some settings (N = 20, margin 0: CPS 28.7, APS 18.5), so
  // those are not asserted.
  const auto base = mpc::sim::makeScenario("aps-vs-cps");
  REQUIRE(base.has_value());
  const auto compare = [](const mpc::sim::Scenario& scenario, const RunOptions& options,
                          const std::string& what) {
    const auto runs = mpc::sim::runScenario(scenario, options);
    REQUIRE(runs.size() == 2);
    REQUIRE(runs[0].error.empty());
    REQUIRE(runs[1].error.empty());
    const double cps = runs[0].metrics.jerk_sum, aps = runs[1].metrics.jerk_sum;
    WARN("aps-vs-cps " << what << ": jerk sum CPS " << cps << ", APS " << aps);
    INFO(what);
    CHECK(aps >= cps);
  };
  for (int horizon : {10, 40}) {
    RunOptions options;
    options.horizon = horizon;
    compare(*base, options, "N = " + std::to_string(horizon));
  }
  for (double scale : {0.5, 1.5}) {
    auto scenario = *base;
    for (auto& d : scenario.disturbances) d.acceleration *= scale;
    compare(scenario, RunOptions{}, "kicks x" + std::to_string(scale));
  }
  auto free = *base;
  free.obstacles.clear();
  compare(free, RunOptions{}, "without the obstacle");
}

TEST_CASE("scenario full: APS resets only after the step-65 kick", "[scenario][aps]") {
  const auto run = runOne("full");
  WARN(describe(run));
  checkSane(run);
  checkResets(run);
  REQUIRE(run.smoothing == mpc::SmoothingMode::Asynchronous);
  CHECK(run.metrics.aps_resets >= 1);
  for (int k : run.metrics.aps_reset_steps) {
    CAPTURE(k);
    CHECK(k >= 65);
  }
  // The small kicks at 20 and 50 stay below ē.
  double before = 0.0;
  for (const auto& s : run.steps) {
    if (s.step < 65) before = std::max(before, s.aps_error);
  }
  WARN("full: largest APS error before step 65 " << before << " m");
  CHECK(before < kThreshold);
}

TEST_CASE("scenario noise: APS removes noise-driven input jitter", "[scenario][aps]") {
  // Zero-mean measurement noise below ē: CPS feeds it into the plan every
  // step, APS keeps planning from its own prediction. Robust across seeds.
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) {
    RunOptions options;
    options.seed = seed;
    const auto runs = runAll("noise", options);
    REQUIRE(runs.size() == 2);
    const auto& cps = runs[0];
    const auto& aps = runs[1];
    REQUIRE(cps.smoothing == mpc::SmoothingMode::Continuous);
    CAPTURE(seed);
    checkSane(cps);
    checkSane(aps);
    checkResets(cps);
    checkResets(aps);
    WARN("noise seed " << seed << ": jerk sum CPS " << cps.metrics.jerk_sum << ", APS "
                       << aps.metrics.jerk_sum << "; rmse after take-off CPS "
                       << cps.metrics.rmse_after_takeoff << ", APS "
                       << aps.metrics.rmse_after_takeoff << "; APS resets "
                       << aps.metrics.aps_resets);
    CHECK(aps.metrics.jerk_sum < cps.metrics.jerk_sum);
  }
}

TEST_CASE("scenario rigid body: tracking and obstacle behind the exact attitude map",
          "[scenario][rigid-body]") {
  RunOptions options;
  options.plant = mpc::sim::PlantKind::RigidBody;
  options.smoothing = mpc::SmoothingMode::Continuous;
  REQUIRE(options.rigid_body.attitude_time_constant == 0.1);
  SECTION("tracking") {
    const auto run = runOne("tracking", options);
    WARN("rigid body: " << describe(run));
    checkSane(run);
    CHECK(run.metrics.rmse_after_takeoff < 0.10);
  }
  SECTION("obstacle") {
    const auto run = runOne("obstacle", options);
    WARN("rigid body: " << describe(run));
    checkSane(run);
    CHECK(run.metrics.min_obstacle_distance[0] > kRadius - 0.05);
    CHECK(run.metrics.min_obstacle_distance_between_samples[0] > kRadius - 0.05);
  }
}

namespace {

// The tracking scenario written out here (same start, reference, plant) for
// a planner of any scalar: returns the commands and the RMSE after take-off.
template <typename Scalar>
std::vector<Vector3> trackingLoop(double& rmse_after_takeoff) {
  constexpr int N = 20;
  const double h = 0.2;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>();
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  const mpc::Lemniscate<double> lemniscate;
  Vector6 x = (Vector6() << 0, 0, 0.2, 0, 0, 0).finished();
  Eigen::Matrix<double, 3, N> ref;
  std::vector<Vector3> commands;
  double sse = 0.0;
  int count = 0;
  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(lemniscate, k * h, h, ref);
    const mpc::State<Scalar> measured = x.cast<Scalar>();
    const Eigen::Matrix<Scalar, 3, N> ref_s = ref.cast<Scalar>();
    const auto status = planner->step(measured, ref_s);
    CAPTURE(k);
    REQUIRE(status == mpc::PlannerStatus::Success);
    const Vector3 u = planner->result().command.template cast<double>();
    REQUIRE(u.allFinite());
    commands.push_back(u);
    x = mpc::stepModel<double>(x, u, h);
    if (k >= 10) {
      sse += (x.head<3>() - ref.col(0)).squaredNorm();
      ++count;
    }
  }
  rmse_after_takeoff = std::sqrt(sse / count);
  return commands;
}

}  // namespace

TEST_CASE("scenario tracking: Planner<20, float> follows Planner<20, double>",
          "[scenario][float]") {
  double rmse_double = 0.0, rmse_float = 0.0;
  const auto doubles = trackingLoop<double>(rmse_double);
  const auto floats = trackingLoop<float>(rmse_float);
  double worst_first_20 = 0.0, worst_all = 0.0;
  for (std::size_t k = 0; k < doubles.size(); ++k) {
    const double d = (doubles[k] - floats[k]).cwiseAbs().maxCoeff();
    if (k < 20) worst_first_20 = std::max(worst_first_20, d);
    worst_all = std::max(worst_all, d);
  }
  WARN("float vs double tracking: max command difference first 20 steps "
       << worst_first_20 << " m/s², all 100 steps " << worst_all << "; rmse after take-off double "
       << rmse_double << " m, float " << rmse_float << " m");
  CHECK(worst_first_20 < 1e-3);
  CHECK(std::abs(rmse_float - rmse_double) < 0.005);

  // The loop above is the harness's tracking scenario: same commands.
  const auto run = runOne("tracking");
  double worst_harness = 0.0;
  for (std::size_t k = 0; k < doubles.size(); ++k) {
    worst_harness = std::max(worst_harness, (doubles[k] - run.steps[k].command).norm());
  }
  CHECK(worst_harness < 1e-12);
  CHECK(rmse_double == Approx(run.metrics.rmse_after_takeoff).epsilon(1e-9));
}

TEST_CASE("scenarios: the flown path keeps r_min between samples, not only at them",
          "[scenario][continuous]") {
  const std::string name = GENERATE(from_range(mpc::sim::scenarioNames()));
  const auto scenario = mpc::sim::makeScenario(name);
  for (const auto& run : runAll(name)) {
    INFO(describe(run));
    checkSane(run);
    for (std::size_t o = 0; o < scenario->obstacles.size(); ++o) {
      CHECK(run.metrics.min_obstacle_distance_continuous[o] >=
            scenario->obstacles[o].radius - 1e-6);
      CHECK(run.metrics.min_obstacle_distance_continuous[o] <=
            run.metrics.min_obstacle_distance[o] + 1e-12);  // the samples are on the path
    }
    // What it costs: the same run keeping only the samples out.
    RunOptions sampled;
    sampled.continuous_clearance = false;
    for (const auto& before : runAll(name, sampled)) {
      if (before.label != run.label) continue;
      std::ostringstream report;
      report << run.label << ": rmse after take-off " << before.metrics.rmse_after_takeoff
             << " m (samples) -> " << run.metrics.rmse_after_takeoff << " m (continuous)";
      for (std::size_t o = 0; o < scenario->obstacles.size(); ++o) {
        report << "; path clearance " << before.metrics.min_obstacle_distance_continuous[o]
               << " -> " << run.metrics.min_obstacle_distance_continuous[o] << " m";
      }
      WARN(report.str());
    }
  }
}
