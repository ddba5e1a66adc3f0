// Planner solves (member definitions, included at the end of <mpc/planner.hpp>):
// the step QP of eq. 19, hard, soft or relaxed, within the step's budget, and
// the warm start each solve begins from.
#pragma once

#include <mpc/detail/receding_horizon.hpp>
#include <mpc/planner.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc {

// The step QP (eq. 19) over (Û, s). Hard: s has no price and no part in
// the rows, so s = 0. Soft: min ½ÛᵀHÛ + fᵀÛ + ½ w s² + ρ s with each row
// relaxed to aÛ + c s ≥ lA (c: slack_share_); with ρ above the rows'
// multipliers the penalty is exact, so a feasible hard QP gives s = 0 and
// the same Û. One s for every row makes the penalty the worst violation.
// Outside, c = 1: the samples about to be flown count as much as any.
// Inside a sphere, its row of sample i has c = 1/min(i, 10): with c = 1 the
// first samples, which the vehicle can hardly move, would set s and the
// rest of the horizon could stay as deep inside; falling shares ask the
// later samples to be that much less inside, so the plan comes out along
// the horizon, and the rows of overlapping spheres pull out together
// (sideways out of their lens) instead of in turn. H is blockdiag(H, w), so
// the directions are (H⁻¹aᵀ, c/w). A relaxation > 0 solves the soft problem
// as the hard QP with each row moved to aÛ ≥ lA − c·relaxation
// (solveRelaxed). Each solve may use what is left of the step's budget (a
// priced soft solve in coarse precision half of it); with none left it is
// IterationLimit unsolved, and hard_qp and soft_qp keep the solves that ran.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
QpStatus Planner<N, Scalar, MaxObstacles, MaxRows>::solve(bool soft, bool warm, Scalar relaxation) {
  const int m = rows_dropped_ ? 0 : result_.num_rows;
  const bool priced = soft && !(relaxation > Scalar(0));
  gradient_(slack) = priced ? config_.slack_penalty : Scalar(0);
  if (priced) {
    rows_t_.row(slack).head(m) = slack_share_.head(m).transpose();
    hard_directions_.row(slack).head(m) = slack_share_.head(m).transpose() / config_.slack_weight;
  } else {
    rows_t_.row(slack).head(m).setZero();
    hard_directions_.row(slack).head(m).setZero();
  }
  QpStatus status = QpStatus::IterationLimit;
  if (remaining_ > 0) {
    if (warm) setWarmStart(result_.qp_solves > 0);
    qp_.settings = config_.qp;
    // Where ρ's rounding ρε exceeds √ε (float at the default ρ, or any
    // precision at an extreme ρ) the cost's multipliers drown in it and a
    // priced soft solve may fail its verification for long: it gets half of
    // what is left, and the other half is for the relaxed solve that takes
    // over from its last iterate, and for the refinements.
    constexpr Scalar eps = std::numeric_limits<Scalar>::epsilon();
    const bool coarse = priced && config_.slack_penalty * eps > std::sqrt(eps);
    const int allowed = coarse ? remaining_ - remaining_ / 2 : remaining_;
    if (qp_.settings.max_iterations == 0 || qp_.settings.max_iterations > allowed) {
      qp_.settings.max_iterations = allowed;
    }
    status = qp_.solveWithDirections(gradient_, lower_, upper_, rows_t_.leftCols(m).transpose(),
                                     row_lower_.head(m) - relaxation * slack_share_.head(m),
                                     row_upper_.head(m), hard_directions_.leftCols(m));
    remaining_ -= qp_.info().iterations;
    result_.active_set_changes += qp_.info().iterations;
    ++result_.qp_solves;
    result_.qp = qp_.info();
    (soft ? result_.soft_qp : result_.hard_qp) = status;
  }
  if (status == QpStatus::Optimal) inputs_ = qp_.solution();
  if (status == QpStatus::Optimal && relaxation > Scalar(0)) inputs_(slack) = relaxation;
  return status;
}

// The soft problem when its own solve ends unverified or runs out of its half
// of the budget: ρ, far above the cost's multipliers (it must be, to be
// exact), leaves the cost's in its rounding, which in float can exceed the
// tolerances. That solve's last x (in inputs_), clamped to the bounds, still
// violates each row by at most c s̄, for some s̄. With each row relaxed so
// (s̄ plus a margin of √ε on the rows' scale, the total left in
// `relaxation`) the hard QP is feasible at that x and priced by the cost
// alone: the plan that tracks best while violating no row by more than that
// x does, solved from that solve's working set. The last soft status stays
// if x is not finite.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
QpStatus Planner<N, Scalar, MaxObstacles, MaxRows>::solveRelaxed(Scalar& relaxation) {
  const QpStatus unverified = result_.soft_qp;
  const int m = result_.num_rows;
  for (int i = 0; i < num_inputs; ++i) {
    inputs_(i) = std::min(std::max(inputs_(i), lower_(i)), upper_(i));
  }
  Scalar violation = Scalar(0);
  Scalar scale = Scalar(1);
  for (int k = 0; k < m; ++k) {
    const Scalar value = rows_t_.col(k).head(num_inputs).dot(inputs_.head(num_inputs));
    violation = std::max(violation, (row_lower_(k) - value) / slack_share_(k));
    scale = std::max(scale, std::abs(row_lower_(k)));
  }
  if (!std::isfinite(violation) || !inputs_.head(num_inputs).allFinite()) return unverified;
  const Scalar margin = std::sqrt(std::numeric_limits<Scalar>::epsilon()) * (scale + violation);
  relaxation = violation + margin;
  return solve(true, true, relaxation);
}

// Whether the inputs meet every row as the QP's verification asks:
// lA − aÛ ≤ τp(‖a‖ + |a|ᵀ|Û|) (an allowance that overflows proves nothing).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::rowsHold() const {
  const auto u = inputs_.head(num_inputs);
  for (int k = 0; k < result_.num_rows; ++k) {
    const auto a = rows_t_.col(k).head(num_inputs);
    const Scalar allowance =
        config_.qp.primal_tolerance * (a.norm() + a.cwiseAbs().dot(u.cwiseAbs()));
    if (!(allowance < std::numeric_limits<Scalar>::infinity()) ||
        !(row_lower_(k) - a.dot(u) <= allowance)) {
      return false;
    }
  }
  return true;
}

// A refinement keeps the rows' sides so far, new rows start active. A new
// step moves the bounds one stage forward (the receding horizon; the last
// stage repeats) and gives a row the side its predecessor at the same
// absolute time had.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::setWarmStart(bool same_step) {
  const auto& last = qp_.activeSet();
  const int m = result_.num_rows;
  if (same_step) {
    warm_.head(qp_vars) = last.head(qp_vars);
    for (int k = 0; k < max_rows; ++k) {
      const bool known = k < qp_.numRows();
      warm_(qp_vars + k) = k >= m  ? static_cast<signed char>(0)
                           : known ? last(qp_vars + k)
                                   : static_cast<signed char>(QpSide::Lower);
    }
  } else {
    detail::shiftStages<input_size>(last, elapsed_stages_, N, warm_);
    warm_(slack) = 0;
    for (int k = 0; k < max_rows; ++k) warm_(qp_vars + k) = 0;
    detail::carryRowSides(result_.rows, m, last_rows_, last_row_sides_, last_num_rows_,
                          elapsed_stages_, warm_.segment(qp_vars, max_rows));
  }
  qp_.setWarmStart(warm_);
}

}  // namespace mpc
