// The planner's statuses (paper-independent): what a step reports, what a
// set-up call reports, which fallback made the command and why a
// configuration was refused. Every enum has a toString() for logs.
#pragma once

namespace mpc {

/// Outcome of a planner step. succeeded() tells a fully trusted plan from the
/// rest; every status still comes with a finite command within the bounds.
enum class PlannerStatus {
  NotRun,                     ///< no step yet
  Success,                    ///< QP optimal; the plan outside every sphere (its samples,
                              ///< or its whole path with continuous_clearance). With
                              ///< InfeasibleRows::Soften a hard solve with rows that
                              ///< ended unverified, or at its iteration cap with budget
                              ///< left (hard_qp), is answered by the soft QP (soft_qp)
                              ///< when that meets every row within tolerance
  RefinementBudgetExhausted,  ///< QP optimal, but a predicted sample is still inside a
                              ///< sphere after config.max_refinements extra rows
  RowCapacityExceeded,        ///< more rows were wanted than MaxRows: the earliest
                              ///< samples' rows were kept
  ObstaclesSoftened,          ///< the rows made the hard QP infeasible (or its solve
                              ///< ended unverified or at its iteration cap, and the soft
                              ///< answer needs the slack): solved with an exactly
                              ///< penalised slack
  ObstacleRowsDropped,        ///< the rows made the hard QP infeasible: solved without
                              ///< them (InfeasibleRows::Drop, the paper's rule)
  InsideObstacle,             ///< the vehicle is inside a safety sphere: QP optimal, rows
                              ///< softened (InfeasibleRows::Soften) or as the rule says
                              ///< (see fallback)
  PreviousPlanUsed,           ///< no QP answer (see hard_qp, soft_qp): the previous plan
                              ///< moved on by the stages elapsed since it was made
  Braking,                    ///< no QP answer and no usable previous plan: braking
  BudgetExhausted,            ///< the step's active-set budget ran out: previous plan
                              ///< moved on, else braking (see fallback)
  InvalidState,               ///< NaN/Inf in the measured state, or a state so large that
                              ///< the QP's gradient f overflows: braking command
  InvalidReference,           ///< NaN/Inf, wrong size, or so large that the QP's gradient
                              ///< f overflows (the cost's value may overflow first: a
                              ///< finite f is solved): braking command
  InvalidTime,                ///< the step's time is not finite or not after the last
                              ///< step's: braking command, the clock and plan kept
  InvalidConfig,              ///< the planner's configuration was refused (see
                              ///< Planner::configIssue()): braking command
};

constexpr const char* toString(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::NotRun: return "not run";
    case PlannerStatus::Success: return "success";
    case PlannerStatus::RefinementBudgetExhausted: return "refinement budget exhausted";
    case PlannerStatus::RowCapacityExceeded: return "row capacity exceeded";
    case PlannerStatus::ObstaclesSoftened: return "obstacles softened";
    case PlannerStatus::ObstacleRowsDropped: return "obstacle rows dropped";
    case PlannerStatus::InsideObstacle: return "inside obstacle";
    case PlannerStatus::PreviousPlanUsed: return "previous plan used";
    case PlannerStatus::Braking: return "braking";
    case PlannerStatus::BudgetExhausted: return "budget exhausted";
    case PlannerStatus::InvalidState: return "invalid state";
    case PlannerStatus::InvalidReference: return "invalid reference";
    case PlannerStatus::InvalidTime: return "invalid time";
    case PlannerStatus::InvalidConfig: return "invalid config";
  }
  return "unknown";
}

/// The plan is the QP optimum and keeps the plan outside every sphere.
constexpr bool succeeded(PlannerStatus status) { return status == PlannerStatus::Success; }

/// Outcome of a planner set-up call (construction, setWeightMatrices,
/// setObstacles).
enum class PlannerSetupStatus {
  Success,          ///< accepted
  InvalidConfig,    ///< the configuration or weights were refused: see configIssue()
  InvalidObstacle,  ///< setObstacles() refused the set (the old set is kept)
};

constexpr const char* toString(PlannerSetupStatus status) {
  switch (status) {
    case PlannerSetupStatus::Success: return "success";
    case PlannerSetupStatus::InvalidConfig: return "invalid config";
    case PlannerSetupStatus::InvalidObstacle: return "invalid obstacle";
  }
  return "unknown";
}

constexpr bool succeeded(PlannerSetupStatus status) {
  return status == PlannerSetupStatus::Success;
}

/// Which safety net produced the command.
enum class Fallback {
  None,          ///< the hard QP's optimum
  SoftRows,      ///< the QP with one slack on all obstacle rows, penalised exactly
  DroppedRows,   ///< the QP without its obstacle rows (InfeasibleRows::Drop)
  PreviousPlan,  ///< the previous plan, moved on by the stages elapsed
  Braking,       ///< decelerate: u = clamp(−v / braking_time)
};

constexpr const char* toString(Fallback fallback) {
  switch (fallback) {
    case Fallback::None: return "none";
    case Fallback::SoftRows: return "soft rows";
    case Fallback::DroppedRows: return "dropped rows";
    case Fallback::PreviousPlan: return "previous plan";
    case Fallback::Braking: return "braking";
  }
  return "unknown";
}

/// What a refused configuration got wrong.
enum class ConfigIssue {
  None,
  SamplingTime,       ///< h must be finite and > 0, with (N·h)² finite
  TrackingWeight,     ///< Q must be finite, symmetric, ≥ 0
  InputWeight,        ///< R must be finite, symmetric, > 0
  InputChangeWeight,  ///< S must be finite, symmetric, ≥ 0
  InputBounds,        ///< bounds finite with lower ≤ upper and (N·h)²·|bound| finite
  ApsThreshold,       ///< ē finite and ≥ 0
  ActivationMargin,   ///< finite and ≥ 0
  Fallbacks,          ///< slack_penalty, slack_weight, braking_time finite and > 0;
                      ///< max_refinements, max_plan_reuse ≥ 0
  Budget,             ///< active_set_budget ≥ 0; qp tolerances finite and > 0,
                      ///< its counts ≥ 0
  Hessian,            ///< the resulting H is not positive definite enough to factor, or
                      ///< its condition number exceeds qp.max_condition
  Option,             ///< row_policy, infeasible_rows, smoothing: one of their enumerators
};

constexpr const char* toString(ConfigIssue issue) {
  switch (issue) {
    case ConfigIssue::None: return "none";
    case ConfigIssue::SamplingTime: return "sampling time must be finite and positive";
    case ConfigIssue::TrackingWeight: return "tracking weight Q must be finite, symmetric, >= 0";
    case ConfigIssue::InputWeight: return "input weight R must be finite, symmetric, > 0";
    case ConfigIssue::InputChangeWeight:
      return "input-change weight S must be finite, symmetric, >= 0";
    case ConfigIssue::InputBounds: return "input bounds must be finite with lower <= upper";
    case ConfigIssue::ApsThreshold: return "APS threshold must be finite and >= 0";
    case ConfigIssue::ActivationMargin: return "activation margin must be finite and >= 0";
    case ConfigIssue::Fallbacks:
      return "slack penalty/weight and braking time must be > 0, max_refinements and "
             "max_plan_reuse >= 0";
    case ConfigIssue::Budget:
      return "active-set budget and QP counts must be >= 0, QP tolerances finite and > 0";
    case ConfigIssue::Hessian:
      return "the QP Hessian is not positive definite or too ill-conditioned";
    case ConfigIssue::Option:
      return "row policy, infeasible-rows rule and smoothing must be one of their values";
  }
  return "unknown";
}

}  // namespace mpc
