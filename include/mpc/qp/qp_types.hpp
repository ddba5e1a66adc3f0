// Settings, status and info of the bundled dense active-set QP solver.
// The problem, its sign conventions and the algorithm are described in
// <mpc/qp/qp_solver.hpp>; this header holds the plain types around it.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <limits>

namespace mpc {

/// Outcome of a QP setup or solve. Success is `QpStatus::Optimal`; every other
/// value except `NotRun` is a failure whose meaning is documented below.
enum class QpStatus {
  NotRun,               ///< no solve has been attempted yet
  Optimal,              ///< KKT conditions hold to the settings' tolerances
  Infeasible,           ///< the constraints admit no point (primal infeasible)
  IterationLimit,       ///< settings.max_iterations reached before optimality
  NotPositiveDefinite,  ///< H is not (numerically) positive definite
  InvalidInput,         ///< wrong sizes, NaN/Inf, lb > ub, lA > uA, no Hessian
};

/// Human-readable name of a status, for logs.
constexpr const char* toString(QpStatus status) {
  switch (status) {
    case QpStatus::NotRun: return "not run";
    case QpStatus::Optimal: return "optimal";
    case QpStatus::Infeasible: return "infeasible";
    case QpStatus::IterationLimit: return "iteration limit";
    case QpStatus::NotPositiveDefinite: return "not positive definite";
    case QpStatus::InvalidInput: return "invalid input";
  }
  return "unknown";
}

/// Which side of a constraint is active. Constraints are numbered bounds first
/// (0 … n−1, one per variable), then general rows (n … n+m−1).
enum class QpSide : signed char {
  Inactive = 0,  ///< not in the active set
  Lower = -1,    ///< held at its lower value (lb or lA)
  Upper = 1,     ///< held at its upper value (ub or uA); equalities report Upper
};

namespace detail {
/// Picks a tolerance by the scalar's precision: `double`-like or `float`-like.
template <typename Scalar>
constexpr Scalar byPrecision(double for_double, double for_float) {
  return std::numeric_limits<Scalar>::epsilon() < Scalar(1e-10) ? Scalar(for_double)
                                                                : Scalar(for_float);
}
}  // namespace detail

/// Solver settings. Defaults depend on the scalar's precision so that the same
/// struct serves `double` and `float`.
template <typename Scalar>
struct QpSettings {
  // -- limits
  /// Cap on active-set changes (adds plus removals) in one solve; 0 picks
  /// max(100, 5·(n + m_capacity)), ample for a method that rarely revisits a set.
  int max_iterations = 0;

  // -- tolerances
  /// A constraint counts as satisfied when its violation is at most
  /// primal_tolerance · (1 + |bound|).
  Scalar primal_tolerance = detail::byPrecision<Scalar>(1e-9, 1e-4);
  /// A multiplier above −dual_tolerance counts as non-negative.
  Scalar dual_tolerance = detail::byPrecision<Scalar>(1e-12, 1e-6);
  /// A constraint is linearly dependent on the active ones when its pivot in
  /// the Gram factor is below pivot_tolerance times its own squared norm
  /// (the squared sine of its angle to their span, in the H⁻¹ metric).
  Scalar pivot_tolerance = detail::byPrecision<Scalar>(1e-11, 1e-5);
  /// setHessian() reports NotPositiveDefinite when the 1-norm condition number
  /// of H exceeds this: the answer would carry too few correct digits.
  Scalar max_condition = detail::byPrecision<Scalar>(1e12, 1e6);

  // -- output
  /// Compute the stationarity residual ‖Hx + f + yb + Aᵀyr‖∞ and the exact
  /// objective after each solve (costs one n×n mat-vec).
  bool compute_residuals = true;
};

/// What one solve did and how good its answer is.
template <typename Scalar>
struct QpInfo {
  QpStatus status = QpStatus::NotRun;  ///< same value solve() returned
  int iterations = 0;                  ///< active-set changes (adds + removals)
  int active_constraints = 0;          ///< size of the final active set
  Scalar objective = 0;                ///< ½xᵀHx + fᵀx at the returned x
  Scalar primal_residual = 0;          ///< largest constraint violation at x
  Scalar dual_residual = 0;            ///< ‖Hx + f + yb + Aᵀyr‖∞ (0 when not computed)
  bool warm_started = false;           ///< the solve began from a given active set
};

}  // namespace mpc
