// Settings, status and info of the bundled dense active-set QP solver.
// The problem, its sign conventions and the algorithm are described in
// <mpc/qp/qp_solver.hpp>; this header holds the plain types around it and
// the exact acceptance tests behind each status.
#pragma once

#include <mpc/qp/detail/ieee_guard.hpp>
#include <mpc/qp/detail/precision.hpp>

#include <limits>

namespace mpc {

/// Outcome of a QP solve. Success is `QpStatus::Optimal` (succeeded()); every
/// other value except `NotRun` is a failure whose meaning is documented below.
/// After any solve, solution() is finite. Set-up calls return QpSetupStatus.
///
/// The acceptance tests. Write every constraint as a normal N_c (e_i for the
/// bound of variable i, row a_k for row k) with its sides, y_c for its
/// multiplier, τp, τd for settings.primal_tolerance and dual_tolerance.
///  - Primal. The violation of c at x, max(l_c − N_cᵀx, N_cᵀx − u_c, 0) — and
///    for a constraint with y_c ≠ 0 the distance |N_cᵀx − b_c| to the side
///    b_c it holds (complementarity) — is at most
///        τp · (‖N_c‖₂ + |N_c|ᵀ|x|),
///    which is τp·(1 + |x_i|) for a bound. The allowance grows with the row
///    and with the magnitudes that meet in its product, never with unrelated
///    variables, so scaling a row and its sides leaves the verdict unchanged.
///  - Dual. A multiplier within n·ε·max_c |y_c|‖N_c‖∞ of zero (ε: the
///    scalar's machine epsilon; the rounding level of a Gram solve, which
///    mixes all multipliers) is reported as exactly zero. With
///    r = Hx + f + Σ y_c N_c and the entry-wise magnitude
///    s = |H||x| + |f| + Σ |y_c||N_c|, every entry has |r_i| ≤ τd·s_i: the
///    componentwise backward error of stationarity, so x and y solve exactly
///    a problem whose H, f and normals differ from the given ones by at most
///    τd relative, entry by entry. A multiplier of the wrong sign (negative
///    at an upper side, positive at a lower side; equalities take either)
///    has |y_c||N_ci| ≤ τd·s_i for every i. Both are invariant to scaling H
///    and f together, and to scaling a row and its sides.
///  - info().tolerance_ratio is the largest of these measured values divided
///    by its allowance: ≤ 1 means every test holds.
enum class QpStatus {
  NotRun,   ///< no solve has been attempted yet
  Optimal,  ///< the returned x passed every acceptance test (tolerance_ratio ≤ 1)
  /// The tests failed even after refinement, but tolerance_ratio ≤
  /// settings.inaccurate_ratio: an answer to use with care (e.g. in a fallback).
  Inaccurate,
  /// A dual ray proves that no point meets the constraints: multipliers
  /// μ ≥ 0 on constraint sides g_iᵀx ≤ h_i (g = ±N, h = ±side) whose
  /// combination e = Σμ_i g_i, bounded over the box lb ≤ x ≤ ub, still
  /// contradicts its sides: −Σμ_i h_i exceeds τp·Σμ_i(‖N_i‖₂ + max(|N_i|ᵀ|x|,
  /// |h_i|)) plus the most −ẽᵀx can be over the box for any ẽ within the
  /// rounding of e (and of Σμ_i h_i). An entry of e on a variable unbounded
  /// in its direction counts as zero within τd of Σμ_i|N_i| (a ray within
  /// tolerance) and otherwise proves nothing: a problem whose only feasible
  /// points lie far out along such a variable, where rows parallel to within
  /// τd part, is Infeasible.
  Infeasible,
  IterationLimit,  ///< settings.max_iterations active-set changes without an answer
  RebuildLimit,    ///< settings.max_rebuilds factor rebuilds did not restore accuracy
  /// Arithmetic broke down (a non-finite multiplier, or the tests fail beyond
  /// inaccurate_ratio after refinement): no usable answer.
  NumericalError,
  InvalidInput,  ///< wrong sizes, NaN/Inf, lb > ub, lA > uA, no Hessian
};

/// Human-readable name of a status, for logs.
constexpr const char* toString(QpStatus status) {
  switch (status) {
    case QpStatus::NotRun: return "not run";
    case QpStatus::Optimal: return "optimal";
    case QpStatus::Inaccurate: return "inaccurate";
    case QpStatus::Infeasible: return "infeasible";
    case QpStatus::IterationLimit: return "iteration limit";
    case QpStatus::RebuildLimit: return "rebuild limit";
    case QpStatus::NumericalError: return "numerical error";
    case QpStatus::InvalidInput: return "invalid input";
  }
  return "unknown";
}

/// The solve's x is the verified minimiser.
constexpr bool succeeded(QpStatus status) { return status == QpStatus::Optimal; }

/// Outcome of a set-up call of the solver (setHessian, setWarmStart,
/// multiplyByHessianInverse).
enum class QpSetupStatus {
  Success,              ///< done
  InvalidInput,         ///< wrong sizes, NaN/Inf, an asymmetric H, or no Hessian yet
  NotPositiveDefinite,  ///< H is not positive definite, or cond₁(H) > settings.max_condition
};

constexpr const char* toString(QpSetupStatus status) {
  switch (status) {
    case QpSetupStatus::Success: return "success";
    case QpSetupStatus::InvalidInput: return "invalid input";
    case QpSetupStatus::NotPositiveDefinite: return "not positive definite";
  }
  return "unknown";
}

constexpr bool succeeded(QpSetupStatus status) { return status == QpSetupStatus::Success; }

/// Which side of a constraint is active. Constraints are numbered bounds first
/// (0 … n−1, one per variable), then general rows (n … n+m−1).
enum class QpSide : signed char {
  Inactive = 0,  ///< not in the active set
  Lower = -1,    ///< held at its lower value (lb or lA)
  Upper = 1,     ///< held at its upper value (ub or uA); equalities report Upper
};

/// Solver settings. Defaults depend on the scalar's precision so that the same
/// struct serves `double` and `float`. The tolerances are relative; the exact
/// tests are documented at QpStatus.
///
/// solve() refuses settings it cannot honour (InvalidInput, zero answer): a
/// negative count, or a tolerance, ratio or condition limit that is not finite
/// and positive (a negative tolerance would pass any violation).
template <typename Scalar>
struct QpSettings {
  // -- work bounds
  /// Cap on active-set changes (adds plus removals) in one solve; 0 picks
  /// max(100, 5·(n + m_capacity)), ample for a method that rarely revisits a set.
  int max_iterations = 0;
  /// Cap on rebuilds of the working set's factor from fresh Gram entries in
  /// one solve (each costs O(q²n) plus one H⁻¹ product per general row in the
  /// set); 0 picks max(10, n).
  int max_rebuilds = 0;
  /// Newton steps on the working set's KKT system when the first answer fails
  /// the acceptance tests (each costs two H⁻¹ products).
  int refinement_steps = 2;

  // -- tolerances
  /// Relative primal tolerance τp (QpStatus: the primal test).
  Scalar primal_tolerance = detail::byPrecision<Scalar>(1e-9, 1e-4);
  /// Relative dual tolerance τd (QpStatus: the dual test).
  Scalar dual_tolerance = detail::byPrecision<Scalar>(1e-9, 1e-4);
  /// A solve whose tests fail after refinement is Inaccurate while
  /// tolerance_ratio stays within this factor, NumericalError beyond it.
  Scalar inaccurate_ratio = detail::byPrecision<Scalar>(1e3, 1e2);
  /// A constraint is linearly dependent on the active ones when its pivot in
  /// the Gram factor is below pivot_tolerance times its own squared norm
  /// (the squared sine of its angle to their span, in the H⁻¹ metric).
  Scalar pivot_tolerance = detail::byPrecision<Scalar>(1e-11, 1e-5);
  /// setHessian() reports NotPositiveDefinite when the 1-norm condition number
  /// of H exceeds this: the answer would carry too few correct digits.
  Scalar max_condition = detail::byPrecision<Scalar>(1e12, 1e6);
};

/// What one solve did and how good its answer is.
template <typename Scalar>
struct QpInfo {
  QpStatus status = QpStatus::NotRun;  ///< same value solve() returned
  int iterations = 0;                  ///< active-set changes (adds + removals)
  int rebuilds = 0;                    ///< factor rebuilds from fresh Gram entries
  int refinements = 0;                 ///< Newton refinement steps taken
  int active_constraints = 0;          ///< size of the final active set
  Scalar objective = 0;                ///< ½xᵀHx + fᵀx at the returned x
  Scalar primal_residual = 0;          ///< largest constraint violation at x (absolute)
  Scalar dual_residual = 0;            ///< ‖Hx + f + yb + Aᵀyr‖∞ (absolute)
  /// Largest measured value over its allowance in the acceptance tests
  /// (QpStatus); ≤ 1 exactly when they all hold.
  Scalar tolerance_ratio = 0;
  bool warm_started = false;  ///< the solve began from a given active set
};

}  // namespace mpc
