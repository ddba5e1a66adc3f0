// mpc::Planner<N>: the paper's MPC step (eq. 1–21) — condensed prediction,
// three-term cost, input bounds, on-demand obstacle rows and APS — solved by
// the bundled active-set QP with fallbacks that never return garbage.
#pragma once

#include <mpc/cost.hpp>
#include <mpc/detail/storage.hpp>
#include <mpc/model.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/qp/qp_solver.hpp>

#include <array>
#include <cmath>
#include <limits>
#include <optional>

namespace mpc {

/// Outcome of a planner call. `isClean()` tells a fully trusted plan from the
/// rest; every status still comes with a finite command within the bounds.
enum class PlannerStatus {
  NotRun,                     ///< no step yet
  Success,                    ///< QP optimal; the plan outside every sphere (its samples,
                              ///< or its whole path with continuous_clearance)
  RefinementBudgetExhausted,  ///< QP optimal, but a predicted sample is still inside a
                              ///< sphere after config.max_refinements extra rows
  RowCapacityExceeded,        ///< more rows were wanted than MaxRows: the earliest
                              ///< samples' rows were kept
  ObstaclesSoftened,          ///< the rows made the hard QP infeasible: solved with an
                              ///< exactly penalised slack
  ObstacleRowsDropped,        ///< the rows made the hard QP infeasible: solved without
                              ///< them (InfeasibleRows::Drop, the paper's rule)
  InsideObstacle,             ///< the vehicle is inside a safety sphere; rows were softened
  PreviousPlanUsed,           ///< no QP answer (see hard_qp, soft_qp): the previous plan
                              ///< shifted by one step
  Braking,                    ///< no QP answer and no usable previous plan: braking
  BudgetExhausted,            ///< the step's active-set budget ran out: previous plan
                              ///< shifted, else braking (see fallback)
  InvalidState,               ///< NaN/Inf in the measured state, or a state so large that
                              ///< the cost overflows: braking command
  InvalidReference,           ///< NaN/Inf, wrong size, or so large that the cost
                              ///< overflows: braking command
  InvalidTime,                ///< the step's time is not finite or not after the last
                              ///< step's: braking command, the clock and plan kept
  InvalidObstacle,            ///< setObstacles() refused the set (the old set is kept)
  InvalidConfig,              ///< the configuration was refused: see configIssue()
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
    case PlannerStatus::InvalidObstacle: return "invalid obstacle";
    case PlannerStatus::InvalidConfig: return "invalid config";
  }
  return "unknown";
}

/// The plan is the QP optimum and keeps every predicted sample outside every sphere.
constexpr bool isClean(PlannerStatus status) { return status == PlannerStatus::Success; }

/// Which safety net produced the command.
enum class Fallback {
  None,          ///< the hard QP's optimum
  SoftRows,      ///< the QP with one slack on all obstacle rows, penalised exactly
  DroppedRows,   ///< the QP without its obstacle rows (InfeasibleRows::Drop)
  PreviousPlan,  ///< the previous plan, shifted one step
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

/// What a step does when its obstacle rows make the hard QP infeasible.
enum class InfeasibleRows {
  Soften,  ///< solve again with one exactly penalised slack on all rows
  Drop,    ///< solve again without the rows (the paper: the plan may enter a sphere)
};

constexpr const char* toString(InfeasibleRows rule) {
  return rule == InfeasibleRows::Soften ? "soften" : "drop";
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
  Hessian,            ///< the resulting H is not positive definite enough to factor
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
    case ConfigIssue::Hessian: return "the QP Hessian is not positive definite";
  }
  return "unknown";
}

/// Planner configuration. The numbers default to the paper's values (§4);
/// the row and smoothing rules default to the library's safer versions of
/// the paper's, and paper() switches every one of them back (README: the
/// paper preset and the default).
template <typename Scalar>
struct PlannerConfig {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  // -- model and cost (eq. 1, 11)
  Scalar sampling_time = Scalar(0.2);                            ///< h, s
  Vector3 tracking_weight = Vector3::Constant(Scalar(1));        ///< diag of Q per axis
  Vector3 input_weight = Vector3::Constant(Scalar(0.04));        ///< diag of R per axis
  Vector3 input_change_weight = Vector3::Constant(Scalar(0.005));  ///< diag of S per axis
  // -- input bounds (eq. 16), per axis, m/s²
  Vector3 input_lower = Vector3::Constant(Scalar(-1));
  Vector3 input_upper = Vector3::Constant(Scalar(1));
  // -- obstacles (eq. 12–15)
  ObstacleRowPolicy row_policy = ObstacleRowPolicy::EveryCollision;
  /// A previous-plan sample gets a row when within radius + margin of the
  /// centre. A margin > 0 keeps the row for a sample the last plan left on the
  /// tangent plane (d = r ± 1e-9), which would otherwise chatter.
  Scalar activation_margin = Scalar(0.05);
  /// Extra solves allowed per step to add rows for plan samples that the
  /// first solve leaves inside a sphere (exact distance, not the linearisation).
  int max_refinements = 3;
  /// The first step has no previous plan: true linearises its rows at the
  /// unforced prediction; false (the paper) gives it no rows.
  bool rows_at_first_step = true;
  /// Sample N has no previous-plan sample at the same time: true linearises
  /// its row at the previous plan's last state extrapolated one step; false
  /// (the paper) gives it no row.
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
  Scalar slack_penalty = Scalar(1e4);  ///< linear price of the obstacle slack (exact penalty)
  Scalar slack_weight = Scalar(1);     ///< quadratic price of the slack (keeps H definite)
  Scalar braking_time = Scalar(0.5);   ///< braking command u = clamp(−v / braking_time)
  /// Consecutive steps the previous plan may stand in for a failed QP; the
  /// next failure brakes. Each reuse shifts the plan by one step, so beyond
  /// a few steps it holds its last input.
  int max_plan_reuse = 5;
  // -- work per step
  /// Settings of the step's QP solves. max_iterations caps each solve; the
  /// budget below caps them together.
  QpSettings<Scalar> qp{};
  /// Active-set changes allowed in one step, shared by the hard solve, its
  /// refinements and the soft solve (qp.max_rebuilds bounds the QP's factor
  /// rebuilds, which it does not count). When it runs out the step returns
  /// BudgetExhausted with the previous plan or braking. 0 picks
  /// 10·(3N + 1), which the paper's scenarios stay below.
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

/// One obstacle row of a step: which obstacle, which horizon sample.
struct ObstacleRowInfo {
  int obstacle = -1;  ///< index into the obstacle set
  int sample = 0;     ///< i of ŷ[i|k], 1 … N
};

/// Everything one step produced. Sizes are fixed by N; nothing allocates.
template <typename Scalar, int N, int MaxRows>
struct StepResult {
  PlannerStatus status = PlannerStatus::NotRun;
  Fallback fallback = Fallback::None;
  QpStatus hard_qp = QpStatus::NotRun;  ///< the last hard solve (NotRun: none this step)
  QpStatus soft_qp = QpStatus::NotRun;  ///< the last soft solve (NotRun: none this step)
  Input<Scalar> command = Input<Scalar>::Zero();  ///< û₀: the acceleration to apply, m/s²
  detail::Matrix<Scalar, input_size, N> planned_inputs;    ///< 3×N, û₀ … û_{N−1}
  detail::Matrix<Scalar, state_size, N> predicted_states;  ///< 6×N, x̂₁ … x̂_N
  SmoothingDecision<Scalar> smoothing;  ///< fed state, APS error, reset
  int num_rows = 0;                     ///< obstacle rows built (in the final QP unless dropped)
  std::array<ObstacleRowInfo, MaxRows> rows{};  ///< the first num_rows are used
  int qp_solves = 0;                    ///< QP solves this step (1 + refinements + soft)
  int active_set_changes = 0;           ///< summed over this step's solves (the budget's unit)
  QpInfo<Scalar> qp;                    ///< info of the last QP solve
  /// min over spheres of the plan's distance minus r (negative: inside), m: with
  /// continuous_clearance a lower bound over its whole path from the fed
  /// state on (pathClearanceBound), else over its samples ‖ŷᵢ − Oᵢ‖
  Scalar min_clearance = std::numeric_limits<Scalar>::infinity();
};

/// The hard QP of a planner step, for logging and replay (the `.qpseq` files
/// are such logs): minimise ½ÛᵀHÛ + fᵀÛ s.t. lower ≤ Û ≤ upper and
/// row_lower ≤ rows·Û ≤ row_upper, with H = Planner::hessian(). Views into
/// the planner: valid until the next step().
template <typename Scalar>
struct QpView {
  using MatrixRef = Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using RowsRef =
      Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
  using VectorRef = Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  VectorRef gradient;   ///< f, 3N
  VectorRef lower;      ///< 3N
  VectorRef upper;      ///< 3N
  RowsRef rows;         ///< m×3N obstacle rows
  VectorRef row_lower;  ///< m
  VectorRef row_upper;  ///< m (+inf)
  /// 3N×m: H⁻¹ times each row (transposed), which the planner forms from a
  /// precomputed H⁻¹Φᵀ and passes to the solver so that it need not.
  MatrixRef row_directions;
};

/// Obstacle rows a planner holds by default: one per horizon sample for a
/// sphere the previous plan meets along its whole length, as many again for
/// the refinements' rows and for a second sphere; at least 8.
constexpr int defaultMaxRows(int horizon) { return 2 * horizon < 8 ? 8 : 2 * horizon; }

/// Model predictive planner for a point-mass quadcopter (paper §3).
///
/// Each step() takes the measured state x̄[k] = (p, v) (world frame, z up,
/// m and m/s) and the desired positions for the next N samples (times
/// (k+1)h … (k+N)h), and returns the acceleration û₀ to apply, with the whole
/// plan. Between calls it keeps: the previous plan (for APS, the obstacle
/// linearisation points and the fallback), the previously applied input (the
/// Δu term), the obstacle set, and the QP's active set (warm start).
///
/// Memory. With the per-axis weights of the configuration, x, y and z are
/// decoupled copies of one N-input problem: the planner keeps H⁻¹ and H per
/// axis inside its QP solver, H⁻¹Φᵀ per axis (3N² scalars) and forms Φ, f and
/// the rows from the closed form of the double integrator; sizeof(Planner)
/// is the whole footprint, with no heap (README: memory table).
/// setWeightMatrices() switches to full 3N×3N matrices, allocated then.
/// step() allocates nothing and throws nothing.
///
/// \tparam N             horizon length, ≥ 1.
/// \tparam Scalar        float or double.
/// \tparam MaxObstacles  capacity of the obstacle set.
/// \tparam MaxRows       capacity for obstacle rows in one step (defaultMaxRows(N)).
template <int N, typename Scalar = double, int MaxObstacles = 16, int MaxRows = defaultMaxRows(N)>
class Planner {
 public:
  static_assert(N >= 1, "Planner: the horizon needs at least one step");
  static_assert(MaxRows >= 1, "Planner: room for at least one obstacle row");
  static constexpr int horizon = N;
  static constexpr int num_inputs = input_size * N;  ///< QP variables Û, 3N
  static constexpr int max_rows = MaxRows;           ///< obstacle-row capacity
  static constexpr int max_obstacles = MaxObstacles;

  using Config = PlannerConfig<Scalar>;
  using Result = StepResult<Scalar, N, max_rows>;
  using StateVector = State<Scalar>;
  using InputVector = Input<Scalar>;
  using ObstacleType = Obstacle<Scalar>;

  /// Entry (i, j) of the step QP's H (3N×3N), for Planner::hessian().
  struct HessianEntry {
    const Planner* planner;
    Scalar operator()(Eigen::Index i, Eigen::Index j) const {
      return planner->hessianEntry(static_cast<int>(i), static_cast<int>(j));
    }
  };
  using HessianExpression =
      Eigen::CwiseNullaryOp<HessianEntry, Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;

  /// Builds everything that depends on the configuration. Check status().
  explicit Planner(const Config& config = Config());

  /// Replaces the per-axis diagonal weights by full 3N×3N matrices Q, R, S
  /// (acting on Ŷ, Û and ΔÛ of eq. 11). Set-up: allocates the full
  /// matrices (about 3·(3N)² scalars) and, when the weights couple the
  /// axes, the QP workspace for a dense H.
  template <typename DerivedQ, typename DerivedR, typename DerivedS>
  PlannerStatus setWeightMatrices(const Eigen::MatrixBase<DerivedQ>& q,
                                  const Eigen::MatrixBase<DerivedR>& r,
                                  const Eigen::MatrixBase<DerivedS>& s);

  /// Replaces the obstacle set (at most MaxObstacles, each isValid()).
  /// Refused sets return InvalidObstacle and leave the old set in place.
  template <typename Container>
  PlannerStatus setObstacles(const Container& obstacles);
  void clearObstacles() { num_obstacles_ = 0; }

  /// One MPC step at `time` (s, monotonic, any rate): `measured` is the state
  /// then and `reference` is 3×N (column j: desired position at time +
  /// (j+1)h) or a stacked 3N vector, of any Eigen type. The previous plan is
  /// read at the elapsed time by the model's own solution between samples
  /// (APS compares with it, rows are linearised on it, the warm start and the
  /// fallback shift by the elapsed whole stages); obstacles are placed at
  /// absolute times. A plan older than its horizon is forgotten. Returns
  /// result().status.
  template <typename DerivedRef>
  PlannerStatus step(Scalar time, const StateVector& measured,
                     const Eigen::MatrixBase<DerivedRef>& reference);
  /// One MPC step h after the last one (at time 0 for the first).
  template <typename DerivedRef>
  PlannerStatus step(const StateVector& measured, const Eigen::MatrixBase<DerivedRef>& reference) {
    return step(has_time_ ? plan_time_ + config_.sampling_time : Scalar(0), measured, reference);
  }
  /// The time of the last step (0 before any).
  Scalar time() const { return plan_time_; }

  /// Forgets the previous plan, applied input and APS prediction; the clock
  /// runs on (obstacles stay where their time stamps put them).
  void reset();

  const Result& result() const { return result_; }
  PlannerStatus status() const { return config_status_; }
  ConfigIssue configIssue() const { return config_issue_; }
  const Config& config() const { return config_; }
  int numObstacles() const { return num_obstacles_; }
  /// Obstacle i as given, its time stamped by the step that first used it.
  const ObstacleType& obstacle(int i) const { return obstacles_[static_cast<std::size_t>(i)]; }
  /// Centre of obstacle i at the last step's time.
  Position<Scalar> obstacleCentre(int i) const { return centreAt(i, 0); }
  /// H of the step QP (eq. 19), 3N×3N, as an expression: `MatrixXd h = hessian();`.
  HessianExpression hessian() const {
    return HessianExpression(num_inputs, num_inputs, HessianEntry{this});
  }
  /// The hard QP of the last step (before any soft fallback).
  QpView<Scalar> lastQp() const {
    const int m = result_.num_rows;
    return QpView<Scalar>{gradient_.head(num_inputs),
                          lower_.head(num_inputs),
                          upper_.head(num_inputs),
                          rows_t_.topLeftCorner(num_inputs, m).transpose(),
                          row_lower_.head(m),
                          row_upper_.head(m),
                          hard_directions_.topLeftCorner(num_inputs, m)};
  }
  /// The input the Δu term compares against (the last command; zero at first).
  const InputVector& previousInput() const { return previous_input_; }

 private:
  // The QP has the 3N inputs and one slack s ≥ 0 for the obstacle rows.
  // The hard problem gives s no price and no part in the rows, so s = 0;
  // the soft one prices it and relaxes every row by it. One solver, one H.
  static constexpr int qp_vars = num_inputs + 1;
  static constexpr int slack = num_inputs;  ///< index of s
  using Solver = QpSolver<Scalar, qp_vars, max_rows, N>;
  using QpVector = detail::Vector<Scalar, qp_vars>;
  // Rows are stored transposed, one per column: built contiguously, and
  // handed to the solver as (…).transpose(), a row-major A that it reads in place.
  using RowsTransposed = detail::Matrix<Scalar, qp_vars, max_rows>;
  using RowBounds = detail::Vector<Scalar, max_rows>;
  /// Full weights (setWeightMatrices): f = F_x x̄₀ + F_r Y_d + F_u u_prev.
  struct FullCost {
    using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
    Dense hessian, from_state, from_reference, from_previous_input, hinv_phi_t;
  };

  ConfigIssue validate(const Config& config) const;
  Scalar hessianEntry(int i, int j) const;
  Scalar axisHessianEntry(int axis, int j, int k) const;
  Scalar phi(int lag) const { return phi_(lag); }
  ConfigIssue factor();
  void buildBounds();
  bool fillGradient(const StateVector& x0);
  template <typename DerivedRef>
  bool loadReference(const Eigen::MatrixBase<DerivedRef>& reference);
  void linearisationPoints(const StateVector& x0);
  Position<Scalar> centreAt(int obstacle, int sample) const;
  Scalar surfaceTolerance(int obstacle) const;
  Scalar rowRadius(int obstacle, Scalar chord) const;
  template <typename Positions>
  Scalar neighbourChord(int obstacle, int sample, const Positions& position) const;
  Scalar segmentClearance(int obstacle, int sample, const StateVector& x0) const;
  template <typename Positions>
  Position<Scalar> passPoint(int obstacle, int sample, const Positions& position) const;
  bool addRow(int obstacle, int sample, const Position<Scalar>& point, Scalar radius,
              const StateVector& x0);
  void collectRows(const StateVector& x0);
  int addRowsForIntrusions(const StateVector& x0);
  Scalar clearance(const StateVector& x0) const;
  void rollOut(const StateVector& x0, const QpVector& inputs);
  QpStatus solve(bool soft, bool warm);
  void setWarmStart(bool same_step);
  bool advanceClock(Scalar time);
  StateVector planAt(int stages, Scalar fraction) const;
  void usePreviousPlan();
  void brake(const StateVector& state);
  void finishStep(const StateVector& x0);
  InputVector clampInput(const InputVector& u) const;

  Config config_;
  ConfigIssue config_issue_ = ConfigIssue::None;
  PlannerStatus config_status_ = PlannerStatus::InvalidConfig;

  // Cache: depends on the configuration only.
  detail::Vector<Scalar, N> phi_;  ///< φ_d = h²(d + ½): sample i's position from input i−1−d
  /// H_a⁻¹Φᵀ per axis a (N×N each, side by side): column i−1 maps a
  /// sample-i row's normal component to H⁻¹aᵀ on that axis, so a row costs
  /// the solver O(N) instead of an O(N²) product.
  detail::Matrix<Scalar, N, 3 * N> axis_hinv_phi_t_;
  std::optional<FullCost> full_;  ///< after setWeightMatrices()
  QpVector lower_, upper_;        ///< input bounds (eq. 16), then s ∈ [0, ∞)
  Solver qp_;
  int budget_ = 0;                ///< active-set changes per step

  // Between steps.
  std::array<ObstacleType, static_cast<std::size_t>(MaxObstacles)> obstacles_{};
  int num_obstacles_ = 0;
  PathSmoother<Scalar> smoother_;
  InputVector previous_input_ = InputVector::Zero();
  bool has_plan_ = false;
  int plan_reuses_ = 0;  ///< consecutive steps on the previous plan
  std::array<ObstacleRowInfo, max_rows> last_rows_{};  ///< the previous step's rows …
  std::array<signed char, max_rows> last_row_sides_{};  ///< … and their final QP sides
  int last_num_rows_ = 0;
  detail::Vector<Scalar, num_inputs> plan_inputs_;      ///< the last plan's inputs
  detail::Matrix<Scalar, state_size, N> plan_states_;  ///< 6×N, the last plan x̂₁ … x̂_N

  // Workspace of a step.
  detail::Vector<Scalar, position_size * N> reference_;  ///< 3N, Y_d
  QpVector gradient_;  ///< f, then the slack's price (0 in the hard QP)
  QpVector inputs_;    ///< Û being evaluated, then s
  detail::Matrix<Scalar, position_size, N> points_;  ///< 3×N, linearisation point per sample
  RowsTransposed rows_t_;           ///< obstacle rows aᵀ, then the slack's coefficient
  RowsTransposed hard_directions_;  ///< H⁻¹aᵀ per row, slack entry 0
  RowBounds row_lower_, row_upper_;  ///< r + nᵀ(O − C A^i x₀) and +inf
  typename Solver::ActiveSet warm_;  ///< shifted active set for the next solve
  int remaining_ = 0;                ///< active-set changes left this step
  bool row_overflow_ = false;
  bool rows_dropped_ = false;     ///< this step's hard QP was solved without its rows
  // The clock: the last step's time (the previous plan starts there) and how
  // far this step is from it, in whole stages plus a fraction of h.
  Scalar plan_time_ = Scalar(0);
  Scalar now_ = Scalar(0);
  bool has_time_ = false;
  int elapsed_stages_ = 1;
  Scalar elapsed_fraction_ = Scalar(0);
  StateVector plan_start_ = StateVector::Zero();  ///< x̂[0] of the previous plan
  /// clearance() of predicted_states as rolled from inputs_ this step, if known
  std::optional<Scalar> plan_clearance_;
  Scalar deviation_ = Scalar(0);  ///< chordDeviation of the largest input (continuous clearance)

  Result result_;
};

}  // namespace mpc

#include <mpc/detail/planner_impl.hpp>
