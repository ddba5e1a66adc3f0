// QpCore verification: multipliers, the acceptance tests of QpStatus at the
// returned point, Newton refinement, the final status, and the proofs the
// iteration asks for (infeasibility from a dual ray, a candidate's
// dependence).
// Member definitions of mpc::detail::QpCore, included at the end of
// <mpc/qp/detail/qp_core.hpp>.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

// y from λ* (y = side·λ*), and every bound of the working set exactly at its
// side. A multiplier within n·ε·Y of zero is zero, Y the largest |y_c|‖N_c‖∞
// among the constraints coupled to it: that is the rounding level of the
// Gram solve, which mixes the multipliers of constraints that share a block
// of H, directly or through a chain (group_: union-find over the blocks).
// A bound's may be restored by verify(), from its own entry.
template <typename Scalar>
void QpCore<Scalar>::setMultipliers() {
  const int q = ldl_.size();
  const int blocks = state_.num_blocks;
  auto root = [&](int b) {
    while (group_[b] != b) b = group_[b] = group_[group_[b]];
    return b;
  };
  for (int b = 0; b < blocks; ++b) group_[b] = b;
  // Per member: ‖N‖∞ in column_, the first block it touches in direction_
  // (−1: none), its blocks joined into one group. A row touches a block when
  // one of the block's variables has a non-zero entry: for the MPC's rows the
  // first variable of each axis already does.
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    int first = -1;
    Scalar height = Scalar(1);
    if (c < n_) {
      first = block_of_[c];
    } else {
      const int k = c - n_;
      const Scalar* row = rows_.data + k * rows_.row_stride;
      const Eigen::Index stride = rows_.col_stride;
      const int end = row_end_[k];
      height = stride == 1 ? largestMagnitude(row, end) : Scalar(0);
      for (int j = 0; stride != 1 && j < end; ++j)
        height = std::max(height, std::abs(row[j * stride]));
      for (int b = 0; b < blocks && height > Scalar(0); ++b) {
        bool touched = false;
        for (int p = blockStart(b); p < block_end_[b] && !touched; ++p) {
          const int j = order_[p];
          touched = j < end && row[j * stride] != Scalar(0);
        }
        if (!touched) continue;
        const int joined = root(b);
        if (first < 0) {
          first = joined;
        } else if (joined != root(first)) {
          group_[joined] = first = root(first);
        }
      }
    }
    column_[i] = height;
    direction_[i] = Scalar(first);
  }
  Scalar* largest = scratch_b_;  // per group
  std::fill(largest, largest + blocks, Scalar(0));
  for (int i = 0; i < q; ++i) {
    if (direction_[i] < Scalar(0)) continue;
    Scalar& level = largest[root(static_cast<int>(direction_[i]))];
    level = std::max(level, std::abs(lambda_star_[i]) * column_[i]);
  }
  const Scalar rounding = Scalar(n_) * std::numeric_limits<Scalar>::epsilon();
  for (int i = 0; i < q; ++i) {
    if (direction_[i] < Scalar(0)) continue;
    const Scalar level = rounding * largest[root(static_cast<int>(direction_[i]))];
    if (std::abs(lambda_star_[i]) * column_[i] <= level) lambda_star_[i] = Scalar(0);
  }
  std::fill(bound_mult_, bound_mult_ + n_, Scalar(0));
  std::fill(row_mult_, row_mult_ + max_m_, Scalar(0));
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const Scalar y = lambda_star_[i] * Scalar(ws_sign_[i]);
    if (c < n_) {
      bound_mult_[c] = y;
      const Scalar held = activeValue(c, ws_sign_[i]);
      // A x is recomputed if this moves x: updating it by a·shift would keep
      // the rounding of the old terms, which can dwarf the new value.
      if (!(held == x_[c])) row_values_current_ = false;
      x_[c] = held;
    } else {
      row_mult_[c - n_] = y;
    }
  }
}

// The acceptance tests of QpStatus at the current x and λ*, refined by up to
// settings.refinement_steps Newton steps while they fail (if may_refine). Returns
// tolerance_ratio; leaves r = Hx + f + Σ y N in scratch_a_ and A x in row_value_.
template <typename Scalar>
Scalar QpCore<Scalar>::verify(bool may_refine) {
  for (int step = 0;; ++step) {
    setMultipliers();
    const int q = ldl_.size();
    Scalar* r = scratch_a_;
    Scalar* size = scratch_b_;
    multiplyByHessian(x_, r);
    // |Hx| ≤ |H||x| entry by entry: the tests are made against |Hx| first
    // (kept in candidate_), and an entry that fails is measured again with
    // the exact magnitude.
    candidate_of_ = -1;
    Scalar quadratic = Scalar(0);
    Scalar linear = Scalar(0);
    for (int i = 0; i < n_; ++i) {
      const Scalar hx = r[i];
      quadratic += x_[i] * hx;
      linear += f_[i] * x_[i];
      candidate_[i] = std::abs(hx);
      r[i] = hx + f_[i] + bound_mult_[i];
      size[i] = candidate_[i] + std::abs(f_[i]) + std::abs(bound_mult_[i]);
    }
    info_.objective = Scalar(0.5) * quadratic + linear;
    for (int k = 0; k < m_; ++k) {
      if (row_mult_[k] == Scalar(0)) continue;
      rowAxpy(k, row_mult_[k], r);
      rowMagnitudeAxpy(k, std::abs(row_mult_[k]), size);
    }
    // A held bound's multiplier is the one term it adds, to its own entry:
    // taken as y_c − r_c it balances that entry. It replaces the Gram
    // solve's when both have the side's sign (or the bound is an equality)
    // and the old one is within the entry's new size, so that the
    // subtraction's rounding is within its tolerance: what the rounding
    // level zeroed (an exact penalty's large multipliers set it) or lost is
    // restored; a sign is never changed.
    for (int i = 0; i < q; ++i) {
      const int c = ws_constraint_[i];
      if (c >= n_) continue;
      const Scalar balanced = bound_mult_[c] - r[c];
      const Scalar multiplier = Scalar(ws_sign_[i]) * balanced;
      if (!isEquality(c) && !(lambda_star_[i] >= Scalar(0) && multiplier >= Scalar(0))) continue;
      const Scalar balanced_size = size[c] - std::abs(bound_mult_[c]) + std::abs(balanced);
      if (!(std::abs(bound_mult_[c]) <= balanced_size)) continue;
      size[c] = balanced_size;
      bound_mult_[c] = balanced;
      lambda_star_[i] = multiplier;
      r[c] = Scalar(0);
    }
    // Stationarity entry by entry against its own terms' magnitude (the
    // componentwise backward error), and each bound's violation, or for a
    // held side its distance to it; a wrong-signed multiplier against the
    // entries its normal touches. A ratio is divided out only for an entry
    // that can raise the worst so far (NaN included): the maximum is the same.
    // Below the smallest normal number rounding is absolute (subnormals keep
    // fewer digits, as a plan's input decaying towards zero becomes): that
    // is the least allowance of a dual test.
    const Scalar dual_tol = settings_.dual_tolerance;
    const auto dualAllowance = [&](Scalar size_i) {
      return std::max(dual_tol * size_i, std::numeric_limits<Scalar>::min());
    };
    const Scalar tol = settings_.primal_tolerance;
    Scalar worst = Scalar(0);
    Scalar residual = Scalar(0);
    Scalar violation = Scalar(0);
    auto check = [&](int c, Scalar value, Scalar lower, Scalar upper) {
      const int held = active_[c];
      Scalar excess = std::max({lower - value, value - upper, Scalar(0)});
      if (held != 0) excess = std::abs(value - activeValue(c, held));
      if (!(excess == Scalar(0))) {  // NaN continues too
        violation = std::max(violation, excess);
        // |N|ᵀ|x| ≥ |Nᵀx|: what cannot raise the worst even against the
        // smaller allowance is not measured exactly.
        if (excess <= worst * (tol * (normalNorm(c) + std::abs(value)))) return;
        worst = std::max(worst, ratio(excess, tol * (normalNorm(c) + normalMagnitude(c, x_))));
      }
    };
    const Scalar* x = x_;
    for (int i = 0; i < n_; ++i) {
      const Scalar measured = std::abs(r[i]);
      if (measured > dual_tol * size[i]) size[i] += hessianMagnitude(i, x) - candidate_[i];
      if (!(measured <= worst * (dual_tol * size[i]))) {
        worst = std::max(worst, ratio(measured, dualAllowance(size[i])));
      }
      if (!(measured <= residual)) residual = measured;  // NaN sticks
    }
    // Bounds: nothing to measure when pricing found x within every bound
    // not held (x has not moved since) and the held ones sit exactly on
    // their sides (setMultipliers).
    for (int i = 0; i < n_ && !bounds_inside_; ++i) {
      if (active_[i] != 0 || !(x[i] >= lb_[i] && x[i] <= ub_[i])) check(i, x[i], lb_[i], ub_[i]);
    }
    info_.dual_residual = residual;
    wrong_sign_ = -1;
    Scalar worst_sign = Scalar(0);
    for (int i = 0; i < q; ++i) {
      const int c = ws_constraint_[i];
      if (isEquality(c) || !(lambda_star_[i] < Scalar(0))) continue;
      const Scalar wrong = -lambda_star_[i];
      Scalar measured = Scalar(0);
      if (c < n_) {
        measured = ratio(wrong, dualAllowance(size[c]));
      } else {
        const Scalar* row = rows_.data + (c - n_) * rows_.row_stride;
        for (int j = 0; j < row_end_[c - n_]; ++j) {
          const Scalar a = std::abs(row[j * rows_.col_stride]);
          if (a > Scalar(0))
            measured = std::max(measured, ratio(wrong * a, dualAllowance(size[j])));
        }
      }
      if (measured > worst_sign) {
        worst_sign = measured;
        if (measured > Scalar(1)) wrong_sign_ = i;
      }
    }
    if (wrong_sign_ >= 0) {
      std::copy(size, size + n_, sign_size_);
      fine_signs_ = true;
    }
    worst = std::max(worst, worst_sign);
    if (!row_values_current_) rowsTimes(x_, row_value_);
    row_values_current_ = true;
    for (int k = 0; k < m_; ++k) check(n_ + k, row_value_[k], la_[k], ua_[k]);
    info_.primal_residual = violation;
    info_.tolerance_ratio = worst;
    if (!(worst > Scalar(1)) || !may_refine || step >= settings_.refinement_steps) return worst;
    refine();
    ++info_.refinements;
  }
}

// One Newton step on the working set's KKT system
//     [H  N_Wᵀ] [dx]     [r_d]        r_d = Hx + f + N_Wᵀy
//     [N_W  0 ] [dy] = − [r_p],       r_p = N_W x − b_W,
// through the factor: G dy = r_p − N_W H⁻¹r_d, dx = −H⁻¹(r_d + N_Wᵀdy).
// Recovers the digits that x₀ − H⁻¹N_Wᵀλ loses to cancellation (H tiny or
// huge against f) and that a factor built by many updates has lost.
template <typename Scalar>
void QpCore<Scalar>::refine() {
  const int q = ldl_.size();
  Scalar* rd = scratch_a_;
  multiplyByBlocks(rd, candidate_);  // z = H⁻¹r_d
  candidate_of_ = -1;
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const int s = ws_sign_[i];
    const Scalar rp = (c < n_ ? x_[c] : row_value_[c - n_]) - activeValue(c, s);
    column_[i] = Scalar(s) * (rp - normalValue(c, candidate_));
  }
  ldl_.solve(column_, direction_);  // dλ = side·dy
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const Scalar dy = direction_[i] * Scalar(ws_sign_[i]);
    if (c < n_) {
      rd[c] += dy;
    } else {
      rowAxpy(c - n_, dy, rd);
    }
    lambda_star_[i] += direction_[i];
  }
  multiplyByBlocks(rd, candidate_);
  for (int i = 0; i < n_; ++i) x_[i] -= candidate_[i];
  row_values_current_ = false;
  bounds_inside_ = false;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::finish(QpStatus status) {
  if (status != QpStatus::Optimal && status != QpStatus::Inaccurate &&
      status != QpStatus::NumericalError) {
    // Infeasible and the limits: report the last iterate and its residuals.
    primalFromMultipliers();
    verify(false);
  }
  info_.active_constraints = ldl_.size();
  for (int i = 0; i < ldl_.size(); ++i) {
    const int c = ws_constraint_[i];
    if (isEquality(c)) active_[c] = static_cast<signed char>(QpSide::Upper);  // as documented
  }
  const bool finite_answer = allFiniteEntries(x_, n_) && allFiniteEntries(bound_mult_, n_) &&
                             allFiniteEntries(row_mult_, m_);  // zero beyond m
  // Overflow (data near the floating-point range) leaves no trustworthy
  // answer: report it as bad input rather than let inf or NaN out.
  if (!finite_answer || !std::isfinite(info_.objective) || !std::isfinite(info_.primal_residual) ||
      !std::isfinite(info_.dual_residual) || !std::isfinite(info_.tolerance_ratio)) {
    return refuse(status == QpStatus::Optimal || status == QpStatus::Inaccurate
                      ? QpStatus::InvalidInput
                      : QpStatus::NumericalError);
  }
  info_.status = status;
  return status;
}

// c (side `sign`) is dependent on the working set with weights p = direction_
// (g_c ≈ Σ p_i g_i, g = side·N) and no inequality can give way (every p_i ≤ 0).
// Then μ = (1, −p) is a dual ray: any feasible x has eᵀx ≤ Σμh for
// e = Σμ_i g_i, so the problem is infeasible when even the smallest eᵀx over
// the box lb ≤ x ≤ ub exceeds Σμh by more than the constraints' combined
// tolerance (QpStatus::Infeasible). Each one's, τp(‖N‖ + |N||x|), is taken
// with |h| where the current x gives less: at a point that meets it,
// |N||x| ≥ |Nx| ≈ |h|. An entry of e at rounding level (τd against
// Σ|μ_i||N_i|) on a variable unbounded in its direction counts as zero; any
// other such entry leaves nothing proven. The rounding of e and of Σμh joins
// the allowance: with bounds near 10²¹ an e_j of 10⁻¹⁸ moves eᵀx by
// thousands. With c < 0 the working set alone is tested, μ = −p
// (multipliersProveInfeasible).
template <typename Scalar>
bool QpCore<Scalar>::provesInfeasible(int c, int sign) {
  const int q = ldl_.size();
  const Scalar tol = settings_.primal_tolerance;
  Scalar* residual = scratch_a_;  // e = Σ μ_i g_i
  Scalar* size = scratch_b_;      // Σ |μ_i||N_i|
  std::fill(residual, residual + n_, Scalar(0));
  std::fill(size, size + n_, Scalar(0));
  Scalar gap = Scalar(0);    // −Σμh
  Scalar terms = Scalar(0);  // Σ|μh|
  Scalar allowance = Scalar(0);
  Scalar spread = Scalar(0);  // Σ of the allowance's terms' magnitudes
  const auto allow = [&](Scalar term) {
    allowance += term;
    spread += std::abs(term);
  };
  auto add = [&](int constraint, int side, Scalar mu) {
    const Scalar weight = mu * Scalar(side);
    if (constraint < n_) {
      residual[constraint] += weight;
      size[constraint] += std::abs(weight);
    } else {
      rowAxpy(constraint - n_, weight, residual);
      rowMagnitudeAxpy(constraint - n_, std::abs(weight), size);
    }
    const Scalar value = activeValue(constraint, side);
    gap -= weight * value;
    terms += std::abs(weight * value);
    allow(std::abs(mu) * tol *
          (normalNorm(constraint) + std::max(normalMagnitude(constraint, x_), std::abs(value))));
  };
  if (c >= 0) add(c, sign, Scalar(1));
  for (int i = 0; i < q; ++i) add(ws_constraint_[i], ws_sign_[i], -direction_[i]);
  // −min over the box of ẽᵀx = Σ_j max(−ẽ_j lb_j, −ẽ_j ub_j), for the
  // exact ẽ within d_j = (q + 2)(ε·size_j + the smallest normal number) of
  // the computed e. Where |e_j| > d_j, ẽ_j has e_j's sign and the bound it
  // names is the minimiser; where not, either bound can be, and
  // (|e_j| + d_j)·max(|lb_j|, |ub_j|) covers both.
  // An entry on an unbounded side that is below the dual tolerance counts as
  // zero (a ray within tolerance), and an infinite or NaN one proves nothing.
  // The allowance's own sum, of up to 2n + q + 2 terms of either sign, each
  // itself a rounded product, is off by less than (2(n + q) + 6)ε times the
  // sum of their magnitudes: that joins it too.
  constexpr Scalar eps = std::numeric_limits<Scalar>::epsilon();
  const Scalar rounding = Scalar(q + 2) * eps;
  // Below the smallest normal number rounding is absolute (or, flushed to
  // zero, the whole product): each of e_j's q + 1 products may lose that much.
  const Scalar lost = Scalar(q + 2) * std::numeric_limits<Scalar>::min();
  allow(rounding * terms);
  for (int j = 0; j < n_; ++j) {
    const Scalar e = residual[j];
    if (!std::isfinite(e)) return false;
    const Scalar doubt = rounding * size[j] + lost;
    const bool small = std::abs(e) <= settings_.dual_tolerance * size[j];
    if (!(std::abs(e) > doubt)) {
      if (!small && !(std::isfinite(lb_[j]) && std::isfinite(ub_[j]))) return false;
      Scalar big = Scalar(0);
      if (std::isfinite(lb_[j])) big = std::abs(lb_[j]);
      if (std::isfinite(ub_[j])) big = std::max(big, std::abs(ub_[j]));
      allow((std::abs(e) + doubt) * big);
      continue;
    }
    const Scalar bound = e > Scalar(0) ? lb_[j] : ub_[j];
    if (!std::isfinite(bound)) {
      if (small) continue;
      return false;
    }
    allow(-e * bound);
    allow(doubt * std::abs(bound));
  }
  allowance += Scalar(2 * (n_ + q) + 6) * eps * spread;
  return gap > allowance && std::isfinite(gap) && std::isfinite(allowance);
}

// c (side `sign`) failed to join W: is it dependent in truth, or only by
// the rounding an updated factor gathers? With the weights p = G⁻¹g of this
// factor (direction_), the residual r = g_c − Σ p_i g_i has ‖r‖²_{H⁻¹} at
// least the exact pivot, whatever p is; so a residual below the pivot
// tolerance, after the rounding of r itself (at most (q + 2)ε Σ|p_i|‖N_i‖
// in the 2-norm, times √(trace H⁻¹) ≥ √λmax(H⁻¹) in the H⁻¹ norm), proves
// the dependence at O(q·n) instead of a rebuild's O(q²·n). False: only a
// fresh factor can tell. Leaves column_ and direction_ for c.
template <typename Scalar>
bool QpCore<Scalar>::dependenceConfirmed(int c, int sign) {
  const int q = ldl_.size();
  Scalar diagonal;
  gramColumn(c, sign, q, diagonal);
  if (!(diagonal > Scalar(0)) || !(diagonal < std::numeric_limits<Scalar>::infinity())) {
    return false;
  }
  ldl_.solve(column_, direction_);
  Scalar* residual = scratch_a_;
  std::fill(residual, residual + n_, Scalar(0));
  Scalar size = Scalar(0);  // Σ |weight|·‖N‖ over the terms of r
  auto add = [&](int constraint, Scalar weight) {
    if (constraint < n_) {
      residual[constraint] += weight;
    } else {
      rowAxpy(constraint - n_, weight, residual);
    }
    size += std::abs(weight) * normalNorm(constraint);
  };
  add(c, Scalar(sign));
  for (int i = 0; i < q; ++i) add(ws_constraint_[i], -direction_[i] * Scalar(ws_sign_[i]));
  multiplyByBlocks(residual, scratch_b_);
  const Scalar squared = dotProduct(residual, scratch_b_, n_);
  Scalar trace = Scalar(0);
  for (int p = 0; p < n_; ++p) trace += inverse(p, p);
  const Scalar rounding =
      std::sqrt(trace) * Scalar(q + 2) * std::numeric_limits<Scalar>::epsilon() * size;
  const Scalar distance = std::sqrt(std::max(squared, Scalar(0))) + rounding;
  return distance <= std::sqrt(settings_.pivot_tolerance * diagonal);  // false for NaN
}

// A candidate optimum that fails its verification: on an infeasible
// problem the multipliers grow along a dual ray until the cancellation in
// x₀ − H⁻¹Nᵀλ hides every violation. They are tested as that ray,
// inequalities' clamped at zero (any μ ≥ 0 makes a valid test).
template <typename Scalar>
bool QpCore<Scalar>::multipliersProveInfeasible() {
  for (int i = 0; i < ldl_.size(); ++i) {
    const bool equality = isEquality(ws_constraint_[i]);
    direction_[i] = equality ? -lambda_star_[i] : -std::max(lambda_star_[i], Scalar(0));
  }
  return provesInfeasible(-1, 0);
}

}  // namespace mpc::detail
