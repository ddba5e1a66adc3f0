// The bundled dense QP solver: a dual active-set method on the Gram matrix of
// the active constraints in the H⁻¹ metric, with H factored once and reused,
// and every answer verified before it is called Optimal.
// docs/design.md §3; the MPC uses it for the step QP of paper eq. 19.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>
#include <mpc/qp/detail/qp_workspace.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

#include <optional>
#include <type_traits>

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
///     none can leave the shift is a dual ray: the problem is infeasible if
///     the ray passes its test (QpStatus::Infeasible), else the constraint is
///     set aside for the verification to judge.
/// The dual objective never decreases, so no phase one is needed. This is the
/// scheme of Goldfarb–Idnani and of DAQP (Arnström et al., 2022). Where steps
/// of length zero repeat (degenerate vertices), Bland's smallest-index rule
/// picks the entering and leaving constraints, which rules out cycling in
/// exact arithmetic; copies of one hyperplane (rescaled rows, rows along a
/// bound) that rounding makes violate each other are set aside when a run of
/// dependent swaps would bring one back. The iteration limit stops any
/// cycle rounding still makes.
///
/// Verification. A candidate optimum is tested at the returned x with the
/// exact formulas documented at QpStatus (every constraint, the working set's
/// included, multipliers' signs, stationarity with the true H). If a test
/// fails, the multipliers are tested as a dual ray (an infeasible problem's
/// grow along one until x₀ − H⁻¹Nᵀλ cancels: Infeasible if the test holds),
/// Newton steps on the working set's KKT system refine x and y, and a
/// constraint that the refined point violates re-enters the iteration; what
/// still fails is Inaccurate or NumericalError, never Optimal.
///
/// Cost per solve: O(n²) for x₀, O(n²) for each general row that enters W,
/// O(q·n + m·n + q²) per active-set change with q active constraints, plus one
/// O(n²) product with H⁻¹ per change while general rows are in W (none when
/// the caller gives their directions), and O(n² + m·n) for the verification.
/// When H is block diagonal up to a reordering of the variables (the MPC's H
/// with per-axis weights splits into x, y and z), the O(n²) products cost
/// Σ (block size)² instead; blocks that are equal (the same weights on every
/// axis) share one H⁻¹ block, read once for all of them.
///
/// Memory: one workspace of workspaceBytes(n, m, b) bytes (formula at
/// detail::QpWorkspaceSize), inside the object when the sizes are template
/// constants and it takes at most 128 KiB, else allocated once by the
/// constructor. A solver made for blocks of at most b variables (MaxBlock <
/// n: H is block diagonal up to a reordering, as the MPC's per-axis H is)
/// holds H and H⁻¹ in 2nb scalars instead of about 1.5n²; given an H with a
/// larger block, setHessian() allocates a workspace for any H, once. Apart
/// from that, nothing allocates after construction and nothing throws;
/// copies are plain copies of the workspace.
///
/// \tparam Scalar    float or double.
/// \tparam NumVars   number of variables n, or Eigen::Dynamic.
/// \tparam MaxRows   capacity for general rows m, or Eigen::Dynamic.
/// \tparam MaxBlock  largest diagonal block of H held without allocating
///                   (NumVars or Eigen::Dynamic: any H).
template <typename Scalar = double, int NumVars = Eigen::Dynamic, int MaxRows = Eigen::Dynamic,
          int MaxBlock = NumVars>
class QpSolver {
  static constexpr bool fixed_sizes = NumVars != Eigen::Dynamic && MaxRows != Eigen::Dynamic;
  static constexpr int block_capacity = MaxBlock == Eigen::Dynamic ? NumVars : MaxBlock;

 public:
  /// Capacity of the constraint numbering: n bounds then MaxRows rows.
  static constexpr int max_constraints = fixed_sizes ? NumVars + MaxRows : Eigen::Dynamic;

  /// Workspace bytes of a solver with n variables, room for m rows and
  /// diagonal blocks of H of at most b variables (b = n, the default: any H).
  static constexpr long workspaceBytes(long n, long m, long b = 0) {
    return detail::QpLayout(n, m, b).size().bytes(static_cast<long>(sizeof(Scalar)));
  }

  using VectorView = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;  ///< results
  /// Side of each constraint (a QpSide value), bounds first then rows.
  using ActiveSet = Eigen::Matrix<signed char, max_constraints, 1>;
  using ActiveSetView = Eigen::Map<const Eigen::Matrix<signed char, Eigen::Dynamic, 1>>;

  /// Fixed sizes: n = NumVars and room for MaxRows rows.
  QpSolver();
  /// Run-time sizes (required when a template size is Dynamic; allowed, and
  /// checked against the template, when it is not).
  QpSolver(int num_vars, int max_rows);

  QpSettings<Scalar> settings;  ///< read by every solve; change freely between solves

  /// Factors H (Cholesky, once, block by block) and stores H⁻¹. H may be any
  /// expression, a nullary one included: its entries are read in place.
  /// Returns Success, InvalidInput for a wrong size, NaN/Inf or an
  /// asymmetric H, and NotPositiveDefinite when H is not positive definite or
  /// its condition number exceeds settings.max_condition. Until it succeeds,
  /// solve() returns InvalidInput.
  template <typename DerivedH>
  QpSetupStatus setHessian(const Eigen::MatrixBase<DerivedH>& hessian);

  /// Solves with bounds only.
  template <typename DerivedF, typename DerivedL, typename DerivedU>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub);

  /// Solves with bounds and m = A.rows() ≤ maxRows() general rows.
  ///
  /// A is read in place during the call, so it must be stored: a matrix, a
  /// map, a block or a transpose of one (a row-major A, or the transpose of
  /// column-major storage that holds the rows as columns, is read fastest).
  /// f, lb, ub, lA and uA may be any expressions.
  ///
  /// On Optimal, solution() is the verified minimiser; on Inaccurate the best
  /// point found. On Infeasible, the limits or NumericalError it is the last
  /// finite iterate, which may violate constraints; on InvalidInput it is
  /// zero. A pending warm start is consumed.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                 const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA);

  /// Expert call: as solve(), with the caller's H⁻¹Aᵀ (n×m, contiguous
  /// columns, read in place) for the rows. A row entering the active set then
  /// costs O(n) instead of a product with H⁻¹ — worth it when rows come from a
  /// structure whose H⁻¹-image is precomputed, as the planner's obstacle rows
  /// are. The solver trusts these columns for its steps; the verification
  /// uses H itself, so wrong directions give a non-Optimal status, never a
  /// wrong Optimal. InvalidInput when the columns are not contiguous.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA, typename DerivedD>
  QpStatus solveWithDirections(const Eigen::MatrixBase<DerivedF>& f,
                               const Eigen::MatrixBase<DerivedL>& lb,
                               const Eigen::MatrixBase<DerivedU>& ub,
                               const Eigen::MatrixBase<DerivedA>& A,
                               const Eigen::MatrixBase<DerivedLA>& lA,
                               const Eigen::MatrixBase<DerivedUA>& uA,
                               const Eigen::MatrixBase<DerivedD>& row_directions);

  /// Starts the next solve from `active` (n + maxRows() sides, for example
  /// the previous solve's activeSet(), shifted one MPC stage), each entry
  /// read by its sign (NaN: inactive). Constraints that are dependent or out
  /// of range for the next problem are skipped; a wrong guess costs
  /// iterations, never correctness. InvalidInput (and no warm start, an
  /// earlier one cancelled) for a wrong length.
  template <typename DerivedS>
  QpSetupStatus setWarmStart(const Eigen::MatrixBase<DerivedS>& active);

  /// out = H⁻¹v for a vector of n (after setHessian; InvalidInput before, or
  /// for wrong sizes). Costs Σ (block size)².
  template <typename DerivedV, typename DerivedOut>
  QpSetupStatus multiplyByHessianInverse(const Eigen::MatrixBase<DerivedV>& v,
                                         const Eigen::MatrixBase<DerivedOut>& out);

  /// Largest diagonal block the workspace holds (MaxBlock, or n once grown).
  int maxBlock() const { return detail::QpLayout(state_.n, state_.max_m, state_.max_block).block; }
  VectorView solution() const { return scalars(detail::kX, numVars()); }  ///< x of the last solve
  /// y_bounds (n)
  VectorView boundMultipliers() const { return scalars(detail::kBoundMultipliers, numVars()); }
  /// y_rows: maxRows() entries, the last solve's m first, zero beyond.
  VectorView rowMultipliers() const {
    return VectorView(scalarData() + layout().rowVector(detail::kRowMultipliers), maxRows());
  }
  /// Side of every constraint, n bounds then maxRows() rows; rows beyond the
  /// last solve's m are Inactive.
  ActiveSetView activeSet() const {
    return ActiveSetView(signData() + layout().activeSigns(), numVars() + maxRows());
  }
  QpSide side(int constraint) const { return static_cast<QpSide>(activeSet()(constraint)); }
  const QpInfo<Scalar>& info() const { return state_.info; }

  int numVars() const { return state_.n; }
  int maxRows() const { return state_.max_m; }
  int numRows() const { return state_.m; }  ///< m of the last solve

 private:
  static constexpr long fixed_bytes =
      fixed_sizes ? workspaceBytes(NumVars, MaxRows, block_capacity) : 0;
  static constexpr bool inline_workspace = fixed_sizes && fixed_bytes <= 128 * 1024;
  static constexpr detail::QpWorkspaceSize fixed_size =
      detail::QpLayout(fixed_sizes ? NumVars : 0, fixed_sizes ? MaxRows : 0,
                       fixed_sizes ? block_capacity : 0)
          .size();
  using Workspace = std::conditional_t<
      inline_workspace,
      detail::InlineWorkspace<Scalar, fixed_size.scalars, fixed_size.indices, fixed_size.signs>,
      detail::HeapWorkspace<Scalar>>;

  detail::QpLayout layout() const { return detail::QpCore<Scalar>::layoutOf(state_); }
  // The workspace in use: the grown one once setHessian() needed it.
  Scalar* scalarData() { return grown_ ? grown_->scalar : workspace_.scalar; }
  const Scalar* scalarData() const { return grown_ ? grown_->scalar : workspace_.scalar; }
  signed char* signData() { return grown_ ? grown_->sign : workspace_.sign; }
  const signed char* signData() const { return grown_ ? grown_->sign : workspace_.sign; }
  VectorView scalars(detail::QpVector slot, int size) const {
    return VectorView(scalarData() + layout().vector(slot), size);
  }
  detail::QpCore<Scalar> core() {
    return detail::QpCore<Scalar>(state_, settings, scalarData(),
                                  grown_ ? grown_->index : workspace_.index, signData());
  }
  template <typename DerivedA>
  static detail::RowsAccess<Scalar> rowsOf(const Eigen::MatrixBase<DerivedA>& A);
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  QpStatus solveImpl(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                     const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                     const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
                     const Scalar* directions, Eigen::Index direction_stride, bool directions_ok);

  detail::QpState<Scalar> state_;
  Workspace workspace_;
  std::optional<detail::HeapWorkspace<Scalar>> grown_;  ///< for blocks above MaxBlock
};

}  // namespace mpc

#include <mpc/qp/detail/qp_solver_impl.hpp>
