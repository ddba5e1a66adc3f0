// The bundled dense QP solver: a dual active-set method on the Gram matrix of
// the active constraints in the H⁻¹ metric, with H factored once and reused.
// DESIGN.md §3; the MPC uses it for the step QP of paper eq. 19.
#pragma once

#include <mpc/detail/storage.hpp>
#include <mpc/qp/detail/qp_core.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

namespace mpc {

/// Solves the strictly convex quadratic program
///
///     minimise    ½ xᵀ H x + fᵀ x
///     subject to  lb ≤ x ≤ ub          (bounds, one per variable)
///                 lA ≤ A x ≤ uA        (m general rows)
///
/// with H symmetric positive definite. lb = ub or lA = uA makes an equality;
/// ±infinity marks a missing side. Multipliers follow the sign convention
///
///     H x + f + y_bounds + Aᵀ y_rows = 0,
///
/// so a multiplier is positive at an active upper side and negative at an
/// active lower side.
///
/// Method. The dual of the problem restricted to a working set W is a linear
/// system in the Gram matrix G = N_W H⁻¹ N_Wᵀ (N_W: the outward normals of the
/// constraints in W). The solver starts from the unconstrained minimiser
/// x₀ = −H⁻¹f with W empty (or a given warm start) and keeps the multipliers λ
/// dual feasible while it
///   - solves G λ = N_W x₀ − b_W, the multipliers that make W active;
///   - if an inequality multiplier went negative, steps towards that λ until
///     the first one reaches zero and drops its constraint (dual step);
///   - otherwise takes λ, forms x = x₀ − H⁻¹N_Wᵀλ and adds the most violated
///     constraint; a constraint linearly dependent on W instead shifts
///     multiplier weight onto itself until some member of W leaves, and when
///     none can leave the problem is primal infeasible.
/// The dual objective never decreases, so no phase one is needed. This is the
/// scheme of Goldfarb–Idnani and of DAQP (Arnström et al., 2022), written for
/// what the MPC hands over: H fixed over many solves, bounds handled as bounds
/// (their Gram entries are entries of H⁻¹, precomputed), few general rows, and
/// an unconstrained minimiser that is usually feasible (then a solve costs
/// one n×n mat-vec and a pass over the constraints).
///
/// Cost per solve: O(n²) for x₀, O(n²) for each general row that enters W,
/// O(q·n + m·n + q²) per active-set change with q active constraints. When H
/// is block diagonal up to a reordering of the variables (the MPC's H with
/// per-axis weights splits into x, y and z), the two O(n²) products cost
/// Σ (block size)² instead: a third of n² for three blocks; blocks that are
/// equal (the same weights on every axis) share one H⁻¹ block, which is then
/// read once for all of them.
/// After construction nothing allocates and nothing throws.
///
/// \tparam Scalar    float or double.
/// \tparam NumVars   number of variables n, or Eigen::Dynamic.
/// \tparam MaxRows   capacity for general rows m, or Eigen::Dynamic.
/// Matrices too large for Eigen's fixed-size limit are stored dynamically and
/// allocated once in the constructor. The solver owns its storage and runs
/// detail::QpCore<Scalar> on views of it, so all sizes share one compiled
/// algorithm; copies are deep and independent.
template <typename Scalar = double, int NumVars = Eigen::Dynamic, int MaxRows = Eigen::Dynamic>
class QpSolver {
 public:
  /// Capacity of the constraint numbering: n bounds then MaxRows rows.
  static constexpr int max_constraints =
      (NumVars == Eigen::Dynamic || MaxRows == Eigen::Dynamic) ? Eigen::Dynamic
                                                               : NumVars + (MaxRows == 0 ? 1 : MaxRows);

  using Vector = detail::Vector<Scalar, NumVars>;                     ///< n
  using HessianMatrix = detail::Matrix<Scalar, NumVars, NumVars>;     ///< n×n
  using RowVector = detail::Vector<Scalar, (MaxRows == 0 ? 1 : MaxRows)>;  ///< m (≥ 1 stored)
  /// Side of each constraint (a QpSide value), bounds first then rows.
  using ActiveSet = detail::Vector<signed char, max_constraints>;

  /// Fixed sizes: n = NumVars and room for MaxRows rows.
  QpSolver();
  /// Run-time sizes (required when a template size is Dynamic; allowed, and
  /// checked against the template, when it is not).
  QpSolver(int num_vars, int max_rows);

  QpSettings<Scalar> settings;  ///< read by every solve; change freely between solves

  /// Factors H (Cholesky, once) and stores H⁻¹. Returns Optimal on success,
  /// InvalidInput for a wrong size, NaN/Inf or an asymmetric H, and
  /// NotPositiveDefinite when H is not positive definite or its condition
  /// number exceeds settings.max_condition. Until it succeeds, solve()
  /// returns InvalidInput.
  template <typename DerivedH>
  QpStatus setHessian(const Eigen::MatrixBase<DerivedH>& hessian);

  /// Solves with bounds only.
  template <typename DerivedF, typename DerivedL, typename DerivedU>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub);

  /// Solves with bounds and m = A.rows() ≤ maxRows() general rows.
  ///
  /// A row-major A (or the transpose of column-major storage that holds the
  /// rows as columns, as the planner keeps them) is read in place during the
  /// call; any other A is copied first. Either way the result is the same.
  ///
  /// On Optimal, solution() is the minimiser. On Infeasible or IterationLimit
  /// it is the last (finite) iterate, which may violate constraints. On
  /// InvalidInput or NotPositiveDefinite it is zero. A pending warm start is
  /// consumed.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                 const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA);

  /// As above, with the caller's H⁻¹Aᵀ (n×m) for the rows. A row entering the
  /// active set then costs O(n) instead of an O(n²) product with H⁻¹ — worth
  /// it when rows come from a structure whose H⁻¹-image is precomputed, as
  /// the planner's obstacle rows are. The result is the same either way.
  /// Column-major directions are read in place during the call.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA, typename DerivedD>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                 const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
                 const Eigen::MatrixBase<DerivedD>& row_directions);

  /// Starts the next solve from `active` (for example the previous solve's
  /// activeSet(), shifted one MPC stage). Constraints that are dependent or
  /// out of range for the next problem are skipped; a wrong guess costs
  /// iterations, never correctness.
  void setWarmStart(const ActiveSet& active);

  const Vector& solution() const { return store_.x; }                   ///< x of the last solve
  const Vector& boundMultipliers() const { return store_.bound_mult; }  ///< y_bounds (n)
  const RowVector& rowMultipliers() const { return store_.row_mult; }   ///< y_rows (first m)
  /// Side of every constraint, n bounds then the row capacity (at least one
  /// slot); rows beyond the last solve's m are Inactive.
  const ActiveSet& activeSet() const { return store_.active; }
  QpSide side(int constraint) const { return static_cast<QpSide>(store_.active(constraint)); }
  const QpInfo<Scalar>& info() const { return core_.info(); }
  const HessianMatrix& hessianInverse() const { return store_.hinv; }  ///< H⁻¹ (after setHessian)

  int numVars() const { return core_.numVars(); }
  int maxRows() const { return core_.maxRows(); }
  int numRows() const { return core_.numRows(); }  ///< m of the last solve

  QpSolver(const QpSolver& other);
  QpSolver& operator=(const QpSolver& other);

 private:
  static constexpr int row_storage = MaxRows == 0 ? 1 : MaxRows;  // Eigen dislikes n×0
  using IndexVector = detail::Vector<int, NumVars>;
  using SignVector = detail::Vector<signed char, NumVars>;
  using RowFlags = detail::Vector<signed char, row_storage>;
  using RowMatrix = detail::Matrix<Scalar, NumVars, row_storage>;  // n×m

  // What the algorithm (detail::QpCore) works on; each member is described
  // at the view of the same name there.
  struct Storage {
    HessianMatrix hessian, hinv, hessian_by_block, inverse_by_block;
    IndexVector order, block_end, position, block_of, next_twin;
    SignVector has_earlier_twin;
    Vector f, lb, ub, x_unc, gathered, product, x, bound_mult;
    RowMatrix at, hinv_at;
    RowVector la, ua, row_norm, row_value, row_unc, row_mult;
    RowFlags have_direction;
    Vector lambda_star, lambda, column, direction;
    IndexVector ws_constraint;
    SignVector ws_sign;
    HessianMatrix ldl_factor;
    Vector ldl_pivots, ldl_work;
    ActiveSet active, warm;
  };

  Storage store_;
  detail::QpCore<Scalar> core_;
};

}  // namespace mpc

#include <mpc/qp/detail/qp_solver_impl.hpp>
