// What a planner step publishes: mpc::StepResult (status, command, plan,
// rows, QP info, clearance) and mpc::QpView (the step's hard QP, for logs).
#pragma once

#include <mpc/detail/storage.hpp>
#include <mpc/model.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner_status.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

#include <array>
#include <limits>

namespace mpc {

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
  /// The last hard solve and the last soft one, an exact penalty's included
  /// (NotRun: none this step). With refinements the two can come from
  /// different passes: an exact penalty that answered the first pass's hard
  /// solve stays in soft_qp after a later pass's hard solve.
  QpStatus hard_qp = QpStatus::NotRun;
  QpStatus soft_qp = QpStatus::NotRun;
  Input<Scalar> command = Input<Scalar>::Zero();  ///< û₀: the acceleration to apply, m/s²
  detail::Matrix<Scalar, input_size, N> planned_inputs;    ///< 3×N, û₀ … û_{N−1}
  detail::Matrix<Scalar, state_size, N> predicted_states;  ///< 6×N, x̂₁ … x̂_N
  SmoothingDecision<Scalar> smoothing;                     ///< fed state, APS error, reset
  int num_rows = 0;  ///< obstacle rows built (in the final QP unless dropped)
  std::array<ObstacleRowInfo, MaxRows> rows{};  ///< the first num_rows are used
  int qp_solves = 0;           ///< QP solves this step, at most 4·(1 + max_refinements)
  int active_set_changes = 0;  ///< summed over this step's solves (the budget's unit)
  QpInfo<Scalar> qp;           ///< info of the last QP solve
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

}  // namespace mpc
