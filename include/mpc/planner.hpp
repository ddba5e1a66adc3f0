// mpc::Planner<N>: the paper's MPC step (eq. 1–21) — condensed prediction,
// three-term cost, input bounds, on-demand obstacle rows and APS — solved by
// the bundled active-set QP with fallbacks that never return garbage.
#pragma once

#include <mpc/cost.hpp>
#include <mpc/detail/storage.hpp>
#include <mpc/model.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/prediction.hpp>
#include <mpc/qp/qp_solver.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <limits>

namespace mpc {

/// Outcome of a planner call. `isClean()` tells a fully trusted plan from the
/// rest; every status still comes with a finite command within the bounds.
enum class PlannerStatus {
  NotRun,                     ///< no step yet
  Success,                    ///< QP optimal; every predicted sample outside every sphere
  RefinementBudgetExhausted,  ///< QP optimal, but a predicted sample is still inside a
                              ///< sphere after config.max_refinements extra rows
  RowCapacityExceeded,        ///< more rows were wanted than max_rows: some were left out
  ObstaclesSoftened,          ///< hard rows infeasible: solved with an exactly penalised slack
  InsideObstacle,             ///< the vehicle is inside a safety sphere; rows were softened
  PreviousPlanUsed,           ///< no QP answer: the previous plan shifted by one step
  Braking,                    ///< no QP answer and no previous plan: a braking command
  InvalidState,               ///< NaN/Inf in the measured state: braking command
  InvalidReference,           ///< NaN/Inf or wrong size of the reference: braking command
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
    case PlannerStatus::InsideObstacle: return "inside obstacle";
    case PlannerStatus::PreviousPlanUsed: return "previous plan used";
    case PlannerStatus::Braking: return "braking";
    case PlannerStatus::InvalidState: return "invalid state";
    case PlannerStatus::InvalidReference: return "invalid reference";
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
  PreviousPlan,  ///< the previous plan, shifted one step
  Braking,       ///< decelerate: u = clamp(−v / braking_time)
};

constexpr const char* toString(Fallback fallback) {
  switch (fallback) {
    case Fallback::None: return "none";
    case Fallback::SoftRows: return "soft rows";
    case Fallback::PreviousPlan: return "previous plan";
    case Fallback::Braking: return "braking";
  }
  return "unknown";
}

/// What a refused configuration got wrong.
enum class ConfigIssue {
  None,
  SamplingTime,       ///< h must be finite and > 0
  TrackingWeight,     ///< Q must be finite, symmetric, ≥ 0
  InputWeight,        ///< R must be finite, symmetric, > 0
  InputChangeWeight,  ///< S must be finite, symmetric, ≥ 0
  InputBounds,        ///< bounds finite with lower ≤ upper
  ApsThreshold,       ///< ē finite and ≥ 0
  ActivationMargin,   ///< finite and ≥ 0
  Fallbacks,          ///< slack_penalty, slack_weight, braking_time finite and > 0;
                      ///< max_refinements ≥ 0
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
      return "slack penalty/weight and braking time must be > 0, max_refinements >= 0";
    case ConfigIssue::Hessian: return "the QP Hessian is not positive definite";
  }
  return "unknown";
}

/// Planner configuration. Defaults are the paper's values (§4).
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
  // -- diagnostics
  bool measure_time = false;  ///< fill StepResult::solve_time_us (steady clock)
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
  Input<Scalar> command = Input<Scalar>::Zero();  ///< û₀: the acceleration to apply, m/s²
  detail::Matrix<Scalar, input_size, N> planned_inputs;    ///< 3×N, û₀ … û_{N−1}
  detail::Matrix<Scalar, state_size, N> predicted_states;  ///< 6×N, x̂₁ … x̂_N
  SmoothingDecision<Scalar> smoothing;  ///< fed state, APS error, reset
  int num_rows = 0;                     ///< obstacle rows in the final QP
  std::array<ObstacleRowInfo, MaxRows> rows{};  ///< the first num_rows are used
  int qp_solves = 0;                    ///< QP solves this step (1 + refinements + soft)
  QpInfo<Scalar> qp;                    ///< info of the last QP solve
  /// min over plan samples and spheres of ‖ŷᵢ − Oᵢ‖ − r (negative: inside), m
  Scalar min_clearance = std::numeric_limits<Scalar>::infinity();
  Scalar solve_time_us = Scalar(0);     ///< whole step, when config.measure_time
};

/// The hard QP of a planner step, for logging and replay (the `.qpseq` files
/// are such logs): minimise ½ÛᵀHÛ + fᵀÛ s.t. lower ≤ Û ≤ upper and
/// row_lower ≤ rows·Û ≤ row_upper. Views into the planner: valid until the
/// next step().
template <typename Scalar>
struct QpView {
  using MatrixRef = Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using RowsRef =
      Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
  using VectorRef = Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  MatrixRef hessian;    ///< H, 3N×3N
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

/// Model predictive planner for a point-mass quadcopter (paper §3).
///
/// Each step() takes the measured state x̄[k] = (p, v) (world frame, z up,
/// m and m/s) and the desired positions for the next N samples (times
/// (k+1)h … (k+N)h), and returns the acceleration û₀ to apply, with the whole
/// plan. Between calls it keeps: the previous plan (for APS, the obstacle
/// linearisation points and the fallback), the previously applied input (the
/// Δu term), the obstacle set, and the QP's active set (warm start).
///
/// Everything that depends only on the configuration — A', B', C'A', C'B',
/// H and its factor, the gradient maps — is computed at construction; a step
/// forms f, the bounds and the obstacle rows, and solves. step() allocates
/// nothing and throws nothing. The object is large for big N (its matrices
/// are heap-backed above Eigen's fixed-size limit, allocated at construction):
/// build it once at start-up.
///
/// \tparam N             horizon length, ≥ 1.
/// \tparam Scalar        float or double.
/// \tparam MaxObstacles  capacity of the obstacle set.
template <int N, typename Scalar = double, int MaxObstacles = 16>
class Planner {
 public:
  static_assert(N >= 1, "Planner: the horizon needs at least one step");
  static constexpr int horizon = N;
  static constexpr int num_inputs = input_size * N;                ///< QP variables, 3N
  static constexpr int max_rows = num_inputs < 8 ? 8 : num_inputs;  ///< obstacle-row capacity
  static constexpr int max_obstacles = MaxObstacles;

  using Config = PlannerConfig<Scalar>;
  using Result = StepResult<Scalar, N, max_rows>;
  using StateVector = State<Scalar>;
  using InputVector = Input<Scalar>;
  using ObstacleType = Obstacle<Scalar>;
  using InputsVector = detail::Vector<Scalar, num_inputs>;            ///< 3N
  using WeightMatrix = detail::Matrix<Scalar, num_inputs, num_inputs>;  ///< 3N×3N

  /// Builds everything that depends on the configuration. Check status().
  explicit Planner(const Config& config = Config());

  /// Replaces the per-axis diagonal weights by full 3N×3N matrices Q, R, S
  /// (acting on Ŷ, Û and ΔÛ of eq. 11). Refactors H; may allocate (setup).
  template <typename DerivedQ, typename DerivedR, typename DerivedS>
  PlannerStatus setWeightMatrices(const Eigen::MatrixBase<DerivedQ>& q,
                                  const Eigen::MatrixBase<DerivedR>& r,
                                  const Eigen::MatrixBase<DerivedS>& s);

  /// Replaces the obstacle set (at most MaxObstacles, each isValid()).
  /// Refused sets return InvalidObstacle and leave the old set in place.
  template <typename Container>
  PlannerStatus setObstacles(const Container& obstacles);
  void clearObstacles() { num_obstacles_ = 0; }

  /// One MPC step. `reference` is 3×N (column j: desired position at
  /// (k+j+1)h) or a stacked 3N vector. Returns result().status.
  template <typename DerivedRef>
  PlannerStatus step(const StateVector& measured, const Eigen::MatrixBase<DerivedRef>& reference);

  /// Forgets the previous plan, applied input and APS prediction.
  void reset();

  const Result& result() const { return result_; }
  PlannerStatus status() const { return config_status_; }
  ConfigIssue configIssue() const { return config_issue_; }
  const Config& config() const { return config_; }
  int numObstacles() const { return num_obstacles_; }
  const ObstacleType& obstacle(int i) const { return obstacles_[static_cast<std::size_t>(i)]; }
  const PredictionMatrices<Scalar, N>& prediction() const { return prediction_; }
  const QuadraticCost<Scalar, N>& cost() const { return cost_; }
  /// The hard QP of the last step (before any soft fallback).
  QpView<Scalar> lastQp() const {
    const int m = result_.num_rows;
    return QpView<Scalar>{cost_.hessian,
                          gradient_,
                          lower_,
                          upper_,
                          rows_t_.leftCols(m).transpose(),
                          row_lower_.head(m),
                          row_upper_.head(m),
                          row_directions_.leftCols(m)};
  }
  /// The input the Δu term compares against (the last command; zero at first).
  const InputVector& previousInput() const { return previous_input_; }

 private:
  using HardSolver = QpSolver<Scalar, num_inputs, max_rows>;
  using SoftSolver = QpSolver<Scalar, num_inputs + 1, max_rows>;
  // Rows are stored transposed, one per column: built contiguously, and
  // handed to the solver as (…).transpose(), a row-major A that it reads in place.
  using RowsTransposed = detail::Matrix<Scalar, num_inputs, max_rows>;
  using SoftRowsTransposed = detail::Matrix<Scalar, num_inputs + 1, max_rows>;
  using RowBounds = detail::Vector<Scalar, max_rows>;
  using StackedPositions = detail::Vector<Scalar, position_size * N>;

  ConfigIssue validate(const Config& config) const;
  ConfigIssue factor();
  void buildBounds();
  void fillGradient(const StateVector& x0);
  template <typename DerivedRef>
  bool loadReference(const Eigen::MatrixBase<DerivedRef>& reference);
  void linearisationPoints(const StateVector& x0);
  Position<Scalar> centreAt(int obstacle, int sample) const;
  bool addRow(int obstacle, int sample, const Position<Scalar>& point, const StateVector& x0);
  int collectRows(const StateVector& x0);
  int addRowsForIntrusions(const StateVector& x0);
  Scalar clearance() const;
  void rollOut(const StateVector& x0, const InputsVector& inputs);
  bool solveHard(bool warm);
  bool solveSoft();
  void usePreviousPlan();
  void brake(const StateVector& state);
  void finishStep(const StateVector& x0);
  InputVector clampInput(const InputVector& u) const;

  Config config_;
  ConfigIssue config_issue_ = ConfigIssue::None;
  PlannerStatus config_status_ = PlannerStatus::InvalidConfig;

  // Cache: depends on the configuration only.
  PredictionMatrices<Scalar, N> prediction_;
  QuadraticCost<Scalar, N> cost_;
  InputsVector lower_, upper_;  ///< 3N input bounds (eq. 16)
  HardSolver hard_;             ///< holds H⁻¹ of the step QP
  /// H⁻¹Φᵀ (3N×3N): columns 3(i−1)…3i−1 map a sample-i row's normal n to
  /// H⁻¹aᵀ, so a row costs the solver O(N) instead of an O(N²) product.
  detail::Matrix<Scalar, num_inputs, num_inputs> hinv_phi_t_;
  SoftSolver soft_;             ///< the same QP plus one slack variable

  // Between steps.
  std::array<ObstacleType, static_cast<std::size_t>(MaxObstacles)> obstacles_{};
  int num_obstacles_ = 0;
  PathSmoother<Scalar> smoother_;
  InputVector previous_input_ = InputVector::Zero();
  bool has_plan_ = false;
  std::array<ObstacleRowInfo, max_rows> last_rows_{};  ///< the previous step's rows …
  std::array<signed char, max_rows> last_row_sides_{};  ///< … and their final QP sides
  int last_num_rows_ = 0;
  InputsVector plan_inputs_;  ///< 3N, the last plan's inputs (shift fallback)
  detail::Matrix<Scalar, state_size, N> plan_states_;  ///< 6×N, the last plan x̂₁ … x̂_N

  // Workspace of a step.
  StackedPositions reference_;  ///< 3N, Y_d
  InputsVector gradient_;       ///< 3N, f
  InputsVector inputs_;         ///< 3N, Û being evaluated
  detail::Matrix<Scalar, position_size, N> points_;  ///< 3×N, linearisation point per sample
  RowsTransposed rows_t_;       ///< 3N×max_rows, obstacle rows aᵀ
  detail::Matrix<Scalar, num_inputs, max_rows> row_directions_;  ///< 3N×max_rows, H⁻¹aᵀ per row
  detail::Matrix<Scalar, num_inputs + 1, max_rows> soft_directions_;  ///< the same with slack
  RowBounds row_lower_, row_upper_;  ///< max_rows, r + nᵀ(O − C A^i x₀) and +inf
  SoftRowsTransposed soft_rows_t_;  ///< the same with the slack entry
  detail::Vector<Scalar, num_inputs + 1> soft_gradient_, soft_lower_, soft_upper_;
  typename HardSolver::ActiveSet warm_;  ///< shifted active set for the next solve
  bool row_overflow_ = false;

  Result result_;
};

}  // namespace mpc

#include <mpc/detail/planner_impl.hpp>
