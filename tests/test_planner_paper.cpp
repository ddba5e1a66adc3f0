// The paper preset (PlannerConfig::paper()) runs eq. 12–15 and 20–21 as
// written. Each step is re-derived here from the previous step's published
// prediction, independently of the planner's internals: which rows it must
// have (per sphere, the first j ≥ 2 with ŷ[j|k−1] strictly inside r, at
// horizon index j − 1; none at the first step), which state APS must feed
// (eq. 21), and a KKT check of the whole plan against the QP rebuilt from the
// paper's cost (eq. 11, by rolling the model), the input bounds (eq. 16) and
// the Taylor rows (eq. 14), never from the planner's matrices.
#include "planner_test_utils.hpp"
#include "scenario.hpp"

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include <functional>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {

using plantest::MatrixX;
using plantest::Vector3;
using plantest::Vector6;
using plantest::VectorX;

constexpr int kN = 20;

struct ExpectedRow {
  int obstacle;
  int sample;  // horizon index i of ŷ[i|k]
  Vector3 normal;
};

/// The paper's QP of one step, built from eq. 11 by finite differences of
/// the rolled-out cost (exact for a quadratic) and eq. 14 by rolling the
/// model: min ½UᵀHU + fᵀU, −1 ≤ U ≤ 1, rows·U ≥ row_lower.
struct PaperQp {
  MatrixX h;
  VectorX f;
  MatrixX rows;
  VectorX row_lower;
};

PaperQp paperQp(const Vector6& x0, const VectorX& reference, const Vector3& previous_input,
                const mpc::PlannerConfig<double>& c, const std::vector<ExpectedRow>& rows,
                const std::vector<mpc::Obstacle<double>>& obstacles) {
  const int n = 3 * kN;
  const MatrixX q = c.tracking_weight.replicate(kN, 1).asDiagonal();
  const MatrixX r = c.input_weight.replicate(kN, 1).asDiagonal();
  const MatrixX s = c.input_change_weight.replicate(kN, 1).asDiagonal();
  const double h = c.sampling_time;
  const auto cost = [&](const VectorX& u) {
    return plantest::paperCost(x0, u, reference, previous_input, q, r, s, h);
  };
  PaperQp qp;
  qp.h.resize(n, n);
  qp.f.resize(n);
  const VectorX zero = VectorX::Zero(n);
  const double j0 = cost(zero);
  VectorX single(n);
  for (int i = 0; i < n; ++i) single(i) = cost(VectorX::Unit(n, i));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) {
      const VectorX both = VectorX::Unit(n, i) + VectorX::Unit(n, j);
      qp.h(i, j) = qp.h(j, i) = cost(both) - single(i) - single(j) + j0;
    }
  }
  // J(e_i) − J(0) = ½H_ii + f_i;  J(2e_i) − J(0) = 2H_ii + 2f_i.
  for (int i = 0; i < n; ++i) {
    qp.h(i, i) = (cost(2.0 * VectorX::Unit(n, i)) - j0) - 2.0 * (single(i) - j0);
    qp.f(i) = single(i) - j0 - 0.5 * qp.h(i, i);
  }
  qp.rows.resize(static_cast<Eigen::Index>(rows.size()), n);
  qp.row_lower.resize(static_cast<Eigen::Index>(rows.size()));
  const MatrixX free = plantest::rollStates(x0, zero, h);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto& row = rows[k];
    const Vector3 free_position = free.col(row.sample - 1).head<3>();
    for (int j = 0; j < n; ++j) {
      const MatrixX moved = plantest::rollStates(x0, VectorX::Unit(n, j), h);
      qp.rows(static_cast<Eigen::Index>(k), j) =
          row.normal.dot(Vector3(moved.col(row.sample - 1).head<3>()) - free_position);
    }
    const Vector3 centre = obstacles[static_cast<std::size_t>(row.obstacle)].centre;
    qp.row_lower(static_cast<Eigen::Index>(k)) =
        obstacles[static_cast<std::size_t>(row.obstacle)].radius +
        row.normal.dot(centre - free_position);
  }
  return qp;
}

}  // namespace

TEST_CASE("paper preset: rows, fed state and plan follow eq. 12-15 and 20-21 step by step",
          "[planner][paper]") {
  const auto scenario = mpc::sim::makeScenario("obstacle");
  REQUIRE(scenario);
  const auto config = mpc::PlannerConfig<double>::paper();
  auto planner = std::make_unique<mpc::Planner<kN>>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  REQUIRE(planner->setObstacles(scenario->obstacles) == mpc::PlannerSetupStatus::Success);
  const auto& obstacles = scenario->obstacles;
  const double h = config.sampling_time;
  const mpc::Lemniscate<double> path;
  Eigen::Matrix<double, 3, kN> reference;

  Vector6 x = scenario->start;
  MatrixX previous_plan;  // ŷ[·|k−1], 6×N
  Vector3 previous_input = Vector3::Zero();
  int steps_with_rows = 0;
  int resets = 0;
  int predictions_fed = 0;
  int drops = 0;
  int fallbacks = 0;
  for (int k = 0; k < 40; ++k) {
    // A push towards the sphere at steps 12-14 makes APS choose both ways
    // (eq. 21) and the rows infeasible for a while.
    if (k >= 12 && k < 15) x(4) += 0.3;
    mpc::sampleHorizon(path, h * k, h, reference);
    planner->step(x, reference);
    const auto& result = planner->result();
    INFO("step " << k << ": " << mpc::toString(result.status));

    // Eq. 20-21: the measurement at the first step (no reset), then the
    // prediction unless ‖p − ŷ[1|k−1]‖ ≥ ē.
    Vector6 fed = x;
    if (k == 0) {
      CHECK_FALSE(result.smoothing.reset);
    } else {
      const double e = (x.head<3>() - previous_plan.col(0).head<3>()).norm();
      CHECK(result.smoothing.error == Approx(e).margin(1e-15));
      CHECK(result.smoothing.reset == (e >= config.aps_threshold));
      if (e < config.aps_threshold) fed = previous_plan.col(0);
      resets += e >= config.aps_threshold;
      predictions_fed += e < config.aps_threshold;
    }
    CHECK((result.smoothing.fed_state - fed).cwiseAbs().maxCoeff() == 0.0);
    CHECK_FALSE(result.smoothing.near_obstacle);

    // Eq. 12-13: per sphere, the first j = 2 … N of the previous prediction
    // strictly inside r; linearised there (eq. 14) and placed at index j − 1.
    std::vector<ExpectedRow> expected;
    if (k > 0) {
      for (int o = 0; o < static_cast<int>(obstacles.size()); ++o) {
        const auto& ob = obstacles[static_cast<std::size_t>(o)];
        for (int j = 2; j <= kN; ++j) {
          const Vector3 point = previous_plan.col(j - 1).head<3>();
          if ((point - ob.centre).norm() < ob.radius) {
            expected.push_back({o, j - 1, (point - ob.centre).normalized()});
            break;
          }
        }
      }
    }
    REQUIRE(result.num_rows == static_cast<int>(expected.size()));
    for (std::size_t r = 0; r < expected.size(); ++r) {
      CHECK(result.rows[r].obstacle == expected[r].obstacle);
      CHECK(result.rows[r].sample == expected[r].sample);
    }
    steps_with_rows += result.num_rows > 0;

    // The plan is the optimum of the paper's QP, or of the QP without its
    // rows when they made it infeasible; a failed solve's fallback (the
    // previous plan, braking) is no QP answer to check.
    // Dropped rows say so, unless the vehicle is inside a sphere: that status comes first.
    const bool dropped = result.fallback == mpc::Fallback::DroppedRows;
    CHECK((result.status == mpc::PlannerStatus::ObstacleRowsDropped) ==
          (dropped && result.status != mpc::PlannerStatus::InsideObstacle));
    drops += dropped;
    const bool answer = result.fallback == mpc::Fallback::None || dropped;
    fallbacks += !answer;
    const PaperQp qp = paperQp(fed, plantest::stack(reference), previous_input, config,
                               dropped ? std::vector<ExpectedRow>{} : expected, obstacles);
    VectorX plan(3 * kN);
    for (int i = 0; i < kN; ++i) plan.segment<3>(3 * i) = result.planned_inputs.col(i);
    const VectorX ones = VectorX::Ones(3 * kN);
    const auto kkt = plantest::kktCheck(
        qp.h, qp.f, -ones, ones, qp.rows, qp.row_lower,
        VectorX::Constant(qp.row_lower.size(), std::numeric_limits<double>::infinity()), plan,
        1e-8);
    if (answer) {
      CHECK(kkt.primal < 1e-9);
      CHECK(kkt.stationarity < 1e-9);
    }

    previous_plan = result.predicted_states;
    previous_input = result.command;
    x = mpc::stepModel<double>(x, result.command, h);
  }
  CHECK(steps_with_rows >= 10);
  CHECK(resets >= 1);
  CHECK(predictions_fed >= 10);
  // The push makes the row infeasible for a few steps: dropped, or where the
  // solver could not prove it (rounding differs between builds), the
  // previous plan stands in; rows are dropped by rule in the next test.
  CHECK(drops + fallbacks >= 1);
  CHECK(fallbacks <= 3);
  WARN("paper preset step by step: " << drops << " steps with rows dropped, " << fallbacks
                                     << " fallbacks");
}

TEST_CASE("paper preset: rows that make the hard QP infeasible are dropped, not softened",
          "[planner][paper]") {
  auto planner = std::make_unique<mpc::Planner<kN>>(mpc::PlannerConfig<double>::paper());
  mpc::Obstacle<double> sphere;
  sphere.centre = Vector3(2.5, 0.0, 0.0);
  sphere.radius = 0.5;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  // 3 m/s straight at the sphere, |u| ≤ 1: 4.5 m to stop, 2 m available.
  Vector6 x = Vector6::Zero();
  x(3) = 3.0;
  const Eigen::Matrix<double, 3, kN> reference =
      Vector3(2.5, 0.0, 0.0).replicate(1, kN);  // the centre itself
  REQUIRE(planner->step(x, reference) == mpc::PlannerStatus::RefinementBudgetExhausted);
  CHECK(planner->result().num_rows == 0);  // no rows at the first step
  x = mpc::stepModel<double>(x, planner->result().command, 0.2);

  REQUIRE(planner->step(x, reference) == mpc::PlannerStatus::ObstacleRowsDropped);
  const auto& result = planner->result();
  CHECK(result.fallback == mpc::Fallback::DroppedRows);
  REQUIRE(result.num_rows == 1);
  // The plan is the optimum without the row, which it violates.
  const auto qp = planner->lastQp();
  VectorX plan(3 * kN);
  for (int i = 0; i < kN; ++i) plan.segment<3>(3 * i) = result.planned_inputs.col(i);
  const VectorX none(0);
  const auto kkt = plantest::kktCheck(planner->hessian(), qp.gradient, qp.lower, qp.upper,
                                      MatrixX(0, 3 * kN), none, none, plan, 1e-8);
  CHECK(kkt.primal < 1e-9);
  CHECK(kkt.stationarity < 1e-9);
  CHECK(qp.rows.row(0).dot(plan) < qp.row_lower(0) - 1e-3);
  CHECK(result.command.allFinite());
  CHECK(result.command.cwiseAbs().maxCoeff() <= 1.0);

  // The default preset softens the same rows instead.
  auto soft = std::make_unique<mpc::Planner<kN>>();
  REQUIRE(soft->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  x = Vector6::Zero();
  x(3) = 3.0;
  soft->step(x, reference);
  x = mpc::stepModel<double>(x, soft->result().command, 0.2);
  CHECK(soft->step(x, reference) == mpc::PlannerStatus::ObstaclesSoftened);
}

TEST_CASE("paper preset against the default, one rule at a time (reported)",
          "[planner][paper][scenario]") {
  using Config = mpc::PlannerConfig<double>;
  struct Variant {
    const char* name;
    std::function<void(Config&)> edit;
    mpc::sim::Preset preset = mpc::sim::Preset::Default;
  };
  const std::vector<Variant> variants{
      {"default", [](Config&) {}},
      {"paper preset", [](Config&) {}, mpc::sim::Preset::Paper},
      {"no rows at the first step", [](Config& c) { c.rows_at_first_step = false; }},
      {"no row for the extrapolated sample", [](Config& c) { c.extrapolate_last_sample = false; }},
      {"first collision, no margin",
       [](Config& c) {
         c.row_policy = mpc::ObstacleRowPolicy::FirstCollision;
         c.activation_margin = 0.0;
       }},
      {"no refinement rows", [](Config& c) { c.max_refinements = 0; }},
      {"APS by eq. 21 alone", [](Config& c) { c.aps_measured_near_obstacles = false; }},
      {"rows dropped when infeasible",
       [](Config& c) { c.infeasible_rows = mpc::InfeasibleRows::Drop; }},
      {"samples-only clearance", [](Config& c) { c.continuous_clearance = false; }},
  };
  std::ostringstream table;
  table << "| rule | run | RMSE after take-off [m] | min distance samples / path [m] | "
           "sum du^2 | not clean | fallbacks | QP changes max |\n"
           "|---|---|---|---|---|---|---|---|\n";
  for (const auto& variant : variants) {
    for (const char* name : {"obstacle", "aps-vs-cps", "full"}) {
      const auto scenario = mpc::sim::makeScenario(name);
      mpc::sim::RunOptions options;
      options.edit_config = variant.edit;
      options.preset = variant.preset;
      for (const auto& run : mpc::sim::runScenario(*scenario, options)) {
        REQUIRE(run.error.empty());
        const auto& m = run.metrics;
        table << std::fixed << std::setprecision(4) << "| " << variant.name << " | " << run.label
              << " | " << m.rmse_after_takeoff << " | " << m.min_obstacle_distance[0] << " / "
              << m.min_obstacle_distance_continuous[0] << " | " << std::setprecision(2)
              << m.jerk_sum << " | " << m.not_clean << " | " << m.fallbacks << " | "
              << m.qp_iterations_max << " |\n";
        if (std::string(variant.name) == "default") {
          CHECK(m.min_obstacle_distance_continuous[0] >= scenario->obstacles[0].radius - 1e-6);
          CHECK(m.not_clean == 0);
        }
        if (std::string(variant.name) == "paper preset") {
          // The paper's rules let the path between samples, and here even
          // the samples, come closer than r_min.
          CHECK(m.min_obstacle_distance_continuous[0] < scenario->obstacles[0].radius);
        }
      }
    }
  }
  WARN(table.str());
}
