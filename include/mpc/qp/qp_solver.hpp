// The bundled dense QP solver: a dual active-set method on the Gram matrix of
// the active constraints in the H⁻¹ metric, with H factored once and reused.
// DESIGN.md §3; the MPC uses it for the step QP of paper eq. 19.
#pragma once

#include <mpc/detail/storage.hpp>
#include <mpc/qp/detail/gram_ldl.hpp>
#include <mpc/qp/detail/shared_block_product.hpp>
#include <mpc/qp/qp_types.hpp>

#include <mpc/detail/dense.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>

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
/// allocated once in the constructor.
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

  const Vector& solution() const { return x_; }                   ///< x of the last solve
  const Vector& boundMultipliers() const { return bound_mult_; }  ///< y_bounds (n)
  const RowVector& rowMultipliers() const { return row_mult_; }   ///< y_rows (first m)
  /// Side of every constraint, n bounds then the row capacity (at least one
  /// slot); rows beyond the last solve's m are Inactive.
  const ActiveSet& activeSet() const { return active_; }
  QpSide side(int constraint) const { return static_cast<QpSide>(active_(constraint)); }
  const QpInfo<Scalar>& info() const { return info_; }
  const HessianMatrix& hessianInverse() const { return hinv_; }   ///< H⁻¹ (after setHessian)

  int numVars() const { return n_; }
  int maxRows() const { return max_m_; }
  int numRows() const { return m_; }  ///< m of the last solve

 private:
  using WorkVector = detail::Vector<Scalar, NumVars>;  // working-set sized (q ≤ n)
  using IndexVector = detail::Vector<int, NumVars>;
  using SignVector = detail::Vector<signed char, NumVars>;
  static constexpr int row_storage = MaxRows == 0 ? 1 : MaxRows;  // Eigen dislikes n×0
  using RowFlags = detail::Vector<signed char, row_storage>;

  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  bool loadProblem(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                   const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                   const Eigen::MatrixBase<DerivedLA>& lA,
                   const Eigen::MatrixBase<DerivedUA>& uA);
  QpStatus fail(QpStatus status);
  QpStatus run(bool directions_given);
  QpStatus finish(QpStatus status);

  bool isEquality(int c) const;
  Scalar activeValue(int c, int sign) const;  // b: the bound held by side `sign`
  void findBlocks();  // the block-diagonal structure of H
  void findTwins();   // blocks of H that are equal
  template <typename DerivedV, typename DerivedOut>
  void multiplyInverse(const Eigen::MatrixBase<DerivedV>& v,
                       const Eigen::MatrixBase<DerivedOut>& out) const;  // out = H⁻¹v
  void ensureDirection(int c);                // H⁻¹a for a general row, once per solve
  Scalar gram(int c1, int c2) const;          // a₁ᵀ H⁻¹ a₂ without signs
  Scalar normalValue(int c, const Vector& x) const;  // aᵀx
  void gramColumn(int c, int sign, WorkVector& column, Scalar& diagonal) const;
  void gramColumnAt(int position, WorkVector& column, Scalar& diagonal) const;
  bool tryAdd(int c, int sign, Scalar multiplier);
  void refactor();
  bool refactorIfStale();
  void removeAt(int position);
  void primalFromMultipliers();
  bool mostViolated(int& constraint, int& sign);

  int n_ = 0;
  int max_m_ = 0;
  int m_ = 0;
  bool hessian_ready_ = false;
  bool warm_pending_ = false;
  int iteration_limit_ = 0;  ///< settings.max_iterations, or the automatic cap
  int updates_since_rebuild_ = 0;  ///< factor updates since it was last built afresh

  // Cache: depends on H only.
  HessianMatrix hessian_;  ///< n×n, H as given (lower triangle used)
  HessianMatrix hinv_;     ///< n×n, H⁻¹; bound–bound Gram entries are its entries
  HessianMatrix factor_;   ///< n×n, Cholesky factor L (lower triangle), set-up scratch
  /// n×n: set-up scratch (L⁻¹), then H⁻¹ with the variables reordered block
  /// by block (order_), so that H⁻¹v costs Σ (block size)² instead of n².
  HessianMatrix inverse_by_block_;
  IndexVector order_;      ///< n, variables grouped by block, ascending within each
  IndexVector block_end_;  ///< one past each block's last position in order_
  IndexVector position_;   ///< n, each variable's position in order_
  IndexVector block_of_;   ///< n, each variable's block
  /// Per block: the next later block with the same H entries (−1: none), and
  /// whether an earlier one has them; such a group shares one H⁻¹ block.
  IndexVector next_twin_;
  SignVector has_earlier_twin_;
  int num_blocks_ = 1;

  // Problem data of the current solve.
  Vector f_, lb_, ub_;                           ///< n each
  // The rows are read through two n×m column views, set by each solve: Aᵀ
  // (column k is row k of A) and H⁻¹Aᵀ. A view points into the caller's
  // matrix when its columns lie contiguously in memory (a row-major A, the
  // planner's case; supplied directions), valid for that call; otherwise at
  // the copy in at_ or hinv_at_. Copying 3N×m numbers twice per solve was a
  // fifth of a planner QP at N = 80.
  using ColumnsView =
      Eigen::Map<const Eigen::Matrix<Scalar, NumVars, Eigen::Dynamic>, 0, Eigen::OuterStride<>>;
  template <typename Derived>
  void view(const Eigen::MatrixBase<Derived>& source,
            detail::Matrix<Scalar, NumVars, row_storage>& copy, ColumnsView& columns);
  detail::Matrix<Scalar, NumVars, row_storage> at_;  ///< n×m, Aᵀ when A is not viewed in place
  static constexpr int view_rows = NumVars == Eigen::Dynamic ? 0 : NumVars;  // until set
  ColumnsView rows_t_{nullptr, view_rows, 0, Eigen::OuterStride<>(1)};      ///< n×m, Aᵀ
  ColumnsView directions_{nullptr, view_rows, 0, Eigen::OuterStride<>(1)};  ///< n×m, H⁻¹Aᵀ
  RowVector la_, ua_;                            ///< m each
  RowVector row_norm_;                           ///< m, ‖a_k‖
  detail::Matrix<Scalar, NumVars, row_storage> hinv_at_;  ///< n×m, H⁻¹a_k formed by the solver
  RowFlags have_direction_;                      ///< m, column k of hinv_at_ is valid

  // Workspace.
  Vector x_unc_;               ///< n, unconstrained minimiser −H⁻¹f
  mutable Vector gathered_, product_;  ///< n each, scratch of multiplyInverse()
  Vector x_;                   ///< n, current primal iterate
  RowVector row_value_;        ///< m, A x
  RowVector row_unc_;          ///< m, A x₀ (x₀ the unconstrained minimiser)
  IndexVector ws_constraint_;  ///< q, constraint number at each working-set position
  SignVector ws_sign_;         ///< q, side (+1 upper, −1 lower) at each position
  WorkVector lambda_star_;     ///< q, dual-feasible multipliers of the working set
  WorkVector lambda_;          ///< q, multipliers that make the working set active
  WorkVector column_;          ///< q, Gram column of a candidate constraint
  WorkVector direction_;       ///< q, dependence weights p (G p = column)
  detail::GramLdl<Scalar, NumVars> ldl_;
  ActiveSet active_;  ///< side of each constraint in the working set
  ActiveSet warm_;    ///< pending warm start

  // Solution.
  Vector bound_mult_;     ///< n
  RowVector row_mult_;    ///< m
  QpInfo<Scalar> info_;
};

}  // namespace mpc

#include <mpc/qp/detail/qp_solver_impl.hpp>
