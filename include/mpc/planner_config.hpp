// mpc::PlannerConfig: the numbers of the paper's MPC (§4: h, Q, R, S, input
// bounds, ē) and the rules the library adds around its obstacle rows,
// smoothing, fallbacks and work per step.
#pragma once

#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

namespace mpc {

/// What a step does when its obstacle rows make the hard QP infeasible.
enum class InfeasibleRows {
  /// Solve again with one exactly penalised slack s on all rows; inside a
  /// sphere its row of sample i takes s/min(i, 10), so the plan leaves it.
  Soften,
  Drop,  ///< solve again without the rows (the paper: the plan may enter a sphere)
};

constexpr const char* toString(InfeasibleRows rule) {
  switch (rule) {
    case InfeasibleRows::Soften: return "soften";
    case InfeasibleRows::Drop: return "drop";
  }
  return "unknown";
}

/// Planner configuration. The numbers default to the paper's values (§4);
/// the row and smoothing rules default to the library's safer versions of
/// the paper's, and paper() switches every one of them back (docs/paper.md: the
/// paper preset and the default).
template <typename Scalar>
struct PlannerConfig {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  // -- model and cost (eq. 1, 11)
  Scalar sampling_time = Scalar(0.2);                              ///< h, s
  Vector3 tracking_weight = Vector3::Constant(Scalar(1));          ///< diag of Q per axis
  Vector3 input_weight = Vector3::Constant(Scalar(0.04));          ///< diag of R per axis
  Vector3 input_change_weight = Vector3::Constant(Scalar(0.005));  ///< diag of S per axis
  // -- input bounds (eq. 16), per axis, m/s²
  Vector3 input_lower = Vector3::Constant(Scalar(-1));
  Vector3 input_upper = Vector3::Constant(Scalar(1));
  // -- obstacles (eq. 12–15)
  ObstacleRowPolicy row_policy = ObstacleRowPolicy::EveryCollision;
  /// A previous-plan sample gets a row when within radius + margin of the
  /// centre (with continuous_clearance, the inflated radius R of
  /// obstacles.hpp). A margin > 0 keeps the row for a sample the last plan
  /// left on the tangent plane (d = r ± 1e-9), which would otherwise chatter.
  Scalar activation_margin = Scalar(0.05);
  /// Extra solves allowed per step to add rows for plan samples that the
  /// first solve leaves inside a sphere (exact distance, not the linearisation).
  /// A pass deeper than the sphere's outer quarter gets all its rows on one
  /// side, a shallower one a row at each sample's own point (docs/paper.md).
  int max_refinements = 3;
  /// The first step has no previous plan: true linearises its rows at the
  /// unforced prediction; false (the paper) gives it no rows.
  bool rows_at_first_step = true;
  /// Samples past the previous plan's horizon (sample N when steps come h
  /// apart) have no previous-plan sample at the same time: true linearises
  /// their rows at its last state extrapolated; false (the paper) gives them
  /// no row.
  bool extrapolate_last_sample = true;
  /// Hard QP infeasible because of its rows: soften them, or drop them (the paper).
  InfeasibleRows infeasible_rows = InfeasibleRows::Soften;
  /// true: keep the model's continuous path (constant acceleration over each
  /// step) outside every sphere, not only its samples: each row enforces the
  /// inflated radius of obstacles.hpp and the refinements check every step's
  /// chord. false (the paper): the samples only.
  bool continuous_clearance = true;
  // -- path smoothing (eq. 20–21)
  SmoothingMode smoothing = SmoothingMode::Asynchronous;
  Scalar aps_threshold = Scalar(0.3);  ///< ē, m
  /// Beyond the paper: APS plans from the measurement, not its own prediction,
  /// while the measured position is within radius + activation_margin (plus
  /// one step's travel at the measured speed) of a sphere. Eq. 21 alone lets
  /// a disturbance carry the vehicle into a sphere before the error reaches
  /// ē, the plan still starting outside it; near an obstacle the plan must
  /// start where the vehicle is. false: eq. 21 exactly.
  bool aps_measured_near_obstacles = true;
  // -- fallbacks
  /// Linear price of the obstacle slack: exact (a feasible hard QP's plan) while it exceeds
  /// the rows' multipliers, which grow with the weights: scale it with Q, R and S.
  Scalar slack_penalty = Scalar(1e4);
  Scalar slack_weight = Scalar(1);    ///< quadratic price of the slack (keeps H definite)
  Scalar braking_time = Scalar(0.5);  ///< braking command u = clamp(−v / braking_time)
  /// Consecutive steps the previous plan may stand in for a failed QP; the
  /// next failure brakes. Each reuse moves the plan on by the stages elapsed
  /// (one when steps come h apart), so beyond a few steps it holds its last
  /// input.
  int max_plan_reuse = 5;
  // -- work per step
  /// Settings of the step's QP solves. max_iterations caps each solve; the
  /// budget below caps them together.
  QpSettings<Scalar> qp{};
  /// Active-set changes allowed in one step, shared by the hard solve, its
  /// refinements and the soft solve (qp.max_rebuilds bounds the QP's factor
  /// rebuilds, which it does not count). Where slack_penalty·ε > √ε (float
  /// at the default price) a soft solve may take half of what is left, the
  /// rest kept for the relaxed solve; so may the cold retry of a hard solve
  /// with rows (InfeasibleRows::Soften), the rest kept for its exact
  /// penalty. When it runs out the step returns BudgetExhausted with the
  /// previous plan or braking. 0 picks 10·(3N + 1), which the paper's
  /// scenarios stay below.
  int active_set_budget = 0;

  /// The paper's algorithm as written (eq. 12–15, 20–21): rows only from the
  /// previous step's prediction ŷ[j|k−1], j = 2 … N, at horizon index j − 1;
  /// the first sample of each sphere strictly inside r, no activation margin,
  /// no refinement rows, no rows at the first step; APS by eq. 21 alone; a
  /// hard QP made infeasible by its rows is solved without them.
  static PlannerConfig paper() {
    PlannerConfig config;
    config.row_policy = ObstacleRowPolicy::FirstCollision;
    config.activation_margin = Scalar(0);
    config.max_refinements = 0;
    config.rows_at_first_step = false;
    config.extrapolate_last_sample = false;
    config.infeasible_rows = InfeasibleRows::Drop;
    config.aps_measured_near_obstacles = false;
    config.continuous_clearance = false;
    return config;
  }
};

}  // namespace mpc
