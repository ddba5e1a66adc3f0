// mpc::Planner<N>: the paper's MPC step (eq. 1–21) — condensed prediction,
// three-term cost, input bounds, on-demand obstacle rows and APS — solved by
// the bundled active-set QP with fallbacks that never return garbage.
#pragma once

#include <mpc/cost.hpp>
#include <mpc/detail/storage.hpp>
#include <mpc/model.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner_config.hpp>
#include <mpc/planner_status.hpp>
#include <mpc/qp/qp_solver.hpp>
#include <mpc/step_result.hpp>

#include <array>
#include <cmath>
#include <limits>
#include <optional>

namespace mpc {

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

  /// Builds everything that depends on the configuration. Check setupStatus().
  explicit Planner(const Config& config = Config());

  /// Replaces the per-axis diagonal weights by full 3N×3N matrices Q, R, S
  /// (acting on Ŷ, Û and ΔÛ of eq. 11). Set-up: allocates the full
  /// matrices (about 3·(3N)² scalars) and, when the weights couple the
  /// axes, the QP workspace for a dense H. Matrices that are not finite,
  /// symmetric and 3N×3N with Q, S ≥ 0 and R > 0 are refused (InvalidConfig)
  /// and the previous weights kept (symmetry and definiteness are judged
  /// relative to each matrix's largest entry; within rounding the symmetric
  /// part is used); an H that then fails to factor, or whose condition number
  /// exceeds qp.max_condition, refuses the planner (configIssue() Hessian)
  /// until weights that factor are set. result() and lastQp() stay those of
  /// the last step, whose H was the old one: hessian() gives the new.
  template <typename DerivedQ, typename DerivedR, typename DerivedS>
  PlannerSetupStatus setWeightMatrices(const Eigen::MatrixBase<DerivedQ>& q,
                                       const Eigen::MatrixBase<DerivedR>& r,
                                       const Eigen::MatrixBase<DerivedS>& s);

  /// Replaces the obstacle set (at most MaxObstacles, each isValid()).
  /// Refused sets return InvalidObstacle and leave the old set in place.
  template <typename Container>
  PlannerSetupStatus setObstacles(const Container& obstacles);
  void clearObstacles() { num_obstacles_ = 0; }

  /// One MPC step at `time` (s, monotonic, any rate): `measured` is the state
  /// then and `reference` is 3×N (column j: desired position at time +
  /// (j+1)h) or a stacked 3N vector, of any Eigen type. The previous plan is
  /// read at the elapsed time by the model's own solution between samples
  /// (APS compares with it, rows are linearised on it, the warm start and the
  /// fallback shift by the elapsed whole stages); obstacles are placed at
  /// absolute times. A plan older than its horizon is forgotten. Elapsed
  /// times are resolved to the scalar's precision at `time`: keep the clock
  /// near zero (in float at 10⁶ s, time resolves to 0.06 s and a step
  /// shorter than h counts as whole stages). Returns result().status.
  template <typename DerivedRef>
  PlannerStatus step(Scalar time, const StateVector& measured,
                     const Eigen::MatrixBase<DerivedRef>& reference) {
    const bool loaded = loadReference(reference);
    return stepLoaded(time, measured, loaded);
  }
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

  /// The last step's result; result().status is the step's status.
  const Result& result() const { return result_; }
  /// Whether the configuration (and weights) were accepted; steps brake otherwise.
  PlannerSetupStatus setupStatus() const {
    return config_issue_ == ConfigIssue::None ? PlannerSetupStatus::Success
                                              : PlannerSetupStatus::InvalidConfig;
  }
  /// What a refused configuration got wrong (None when accepted).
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
  // the soft one prices it and relaxes every row by it, the row of sample i
  // of a sphere the vehicle is inside by s/min(i, 10). One solver, one H.
  static constexpr int qp_vars = num_inputs + 1;
  static constexpr int slack = num_inputs;  ///< index of s
  /// Inside a sphere its row of sample i takes s/min(i, 10) (slack_share_):
  /// beyond ten the shares span more than a decade, and float's soft solves
  /// at N = 20 fell back more often (docs/performance.md, adversarial
  /// closed-loop runs).
  static constexpr int max_slack_divisor = 10;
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
  /// step() once the reference is in reference_ (`reference_loaded` false:
  /// it had the wrong shape or a non-finite entry). Not a template, so that
  /// one compiled copy serves every reference type.
  PlannerStatus stepLoaded(Scalar time, const StateVector& measured, bool reference_loaded);
  void linearisationPoints(const StateVector& x0);
  inline Position<Scalar> centreAt(int obstacle, int sample) const;
  Scalar surfaceTolerance(int obstacle) const;
  Scalar rowRadius(int obstacle, Scalar chord) const;
  template <typename Positions>
  Scalar neighbourChord(int obstacle, int sample, const Positions& position) const;
  Scalar segmentClearance(int obstacle, int sample, const StateVector& x0) const;
  template <typename Positions>
  Position<Scalar> samplePoint(int obstacle, int sample, const Positions& position) const;
  template <typename Positions>
  bool deepPass(int obstacle, int first, int last, const Positions& position) const;
  template <typename Positions>
  Position<Scalar> passOffset(int obstacle, int first, int last, const Positions& position) const;
  bool addRow(int obstacle, int sample, const Position<Scalar>& point, Scalar radius,
              const StateVector& x0);
  void collectRows(const StateVector& x0);
  int addRowsForIntrusions(const StateVector& x0);
  Scalar clearance(const StateVector& x0) const;
  void rollOut(const StateVector& x0, const QpVector& inputs);
  QpStatus solve(bool soft, bool warm, Scalar relaxation = Scalar(0));
  QpStatus solveRelaxed(Scalar& relaxation);
  bool rowsHold() const;
  void setWarmStart(bool same_step);
  bool advanceClock(Scalar time);
  StateVector planAt(int stages, Scalar fraction) const;
  void usePreviousPlan();
  void brake(const StateVector& state);
  void finishStep(const StateVector& x0);

  Config config_;
  ConfigIssue config_issue_ = ConfigIssue::None;

  // Cache: depends on the configuration only.
  detail::Vector<Scalar, N> phi_;  ///< φ_d = h²(d + ½): sample i's position from input i−1−d
  /// H_a⁻¹Φᵀ per axis a (N×N each, side by side): column i−1 maps a
  /// sample-i row's normal component to H⁻¹aᵀ on that axis, so a row costs
  /// the solver O(N) instead of an O(N²) product.
  detail::Matrix<Scalar, N, 3 * N> axis_hinv_phi_t_;
  std::optional<FullCost> full_;  ///< after setWeightMatrices()
  QpVector lower_, upper_;        ///< input bounds (eq. 16), then s ∈ [0, ∞)
  Solver qp_;
  int budget_ = 0;  ///< active-set changes per step

  // Between steps.
  std::array<ObstacleType, static_cast<std::size_t>(MaxObstacles)> obstacles_{};
  std::array<bool, static_cast<std::size_t>(MaxObstacles)> moving_{};  ///< velocity ≠ 0
  int num_obstacles_ = 0;
  PathSmoother<Scalar> smoother_;
  InputVector previous_input_ = InputVector::Zero();
  bool has_plan_ = false;
  int plan_reuses_ = 0;                                 ///< consecutive steps on the previous plan
  std::array<ObstacleRowInfo, max_rows> last_rows_{};   ///< the previous step's rows …
  std::array<signed char, max_rows> last_row_sides_{};  ///< … and their final QP sides
  int last_num_rows_ = 0;
  detail::Vector<Scalar, num_inputs> plan_inputs_;     ///< the last plan's inputs
  detail::Matrix<Scalar, state_size, N> plan_states_;  ///< 6×N, the last plan x̂₁ … x̂_N

  // Workspace of a step.
  detail::Vector<Scalar, position_size * N> reference_;  ///< 3N, Y_d
  QpVector gradient_;  ///< f, then the slack's price (0 in the hard QP)
  QpVector inputs_;    ///< Û being evaluated, then s
  detail::Matrix<Scalar, position_size, N> points_;  ///< 3×N, linearisation point per sample
  RowsTransposed rows_t_;                    ///< obstacle rows aᵀ, then the slack's coefficient
  RowsTransposed hard_directions_;           ///< H⁻¹aᵀ per row, slack entry 0
  RowBounds row_lower_, row_upper_;          ///< r + nᵀ(O − C A^i x₀) and +inf
  RowBounds slack_share_;                    ///< each row's part of s: 1, or 1/min(i, 10) inside
  std::array<bool, MaxObstacles> inside_{};  ///< the measured position is inside sphere o
  typename Solver::ActiveSet warm_;          ///< shifted active set for the next solve
  int remaining_ = 0;                        ///< active-set changes left this step
  bool row_overflow_ = false;
  bool rows_dropped_ = false;  ///< this step's hard QP was solved without its rows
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

#include <mpc/detail/planner_rows.hpp>
#include <mpc/detail/planner_setup.hpp>
#include <mpc/detail/planner_solve.hpp>
#include <mpc/detail/planner_step.hpp>
