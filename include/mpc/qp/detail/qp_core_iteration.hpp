// QpCore solve: input checks, then the dual active-set iteration (most
// violated constraint, dependent candidates; their proofs are in
// qp_core_verification.hpp).
// Member definitions of mpc::detail::QpCore, included at the end of
// <mpc/qp/detail/qp_core.hpp>.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace mpc::detail {

// ---------------------------------------------------------------- solve

template <typename Scalar>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedLA,
          typename DerivedUA>
bool QpCore<Scalar>::loadVectors(const Eigen::MatrixBase<DerivedF>& f,
                                 const Eigen::MatrixBase<DerivedL>& lb,
                                 const Eigen::MatrixBase<DerivedU>& ub,
                                 const Eigen::MatrixBase<DerivedLA>& lA,
                                 const Eigen::MatrixBase<DerivedUA>& uA) {
  const Eigen::Index m = lA.size();
  if (f.size() != n_ || lb.size() != n_ || ub.size() != n_ || m > max_m_ || uA.size() != m) {
    return false;
  }
  VectorMap(f_, n_) = f;
  VectorMap(lb_, n_) = lb;
  VectorMap(ub_, n_) = ub;
  VectorMap(la_, m) = lA;
  VectorMap(ua_, m) = uA;
  return true;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::refuse(QpStatus status) {
  state_.warm_pending = false;
  state_.m = 0;
  m_ = 0;
  ldl_.clear();
  std::fill(x_, x_ + n_, Scalar(0));
  std::fill(bound_mult_, bound_mult_ + n_, Scalar(0));
  std::fill(row_mult_, row_mult_ + max_m_, Scalar(0));
  std::fill(active_, active_ + n_ + max_m_, static_cast<signed char>(0));
  const bool warm = info_.warm_started;
  const int iterations = info_.iterations;
  info_ = QpInfo<Scalar>{};
  info_.warm_started = warm;
  info_.iterations = iterations;
  info_.status = status;
  return status;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::solve(int m, RowsAccess<Scalar> rows, const Scalar* directions,
                               Eigen::Index direction_stride) {
  m_ = m;
  state_.m = m;
  rows_ = rows;
  directions_ = directions;
  direction_stride_ = direction_stride;
  constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
  // NaN fails every comparison, so each test is written to reject it.
  for (int i = 0; i < n_; ++i) {
    if (!(lb_[i] <= ub_[i]) || !(lb_[i] < inf) || !(ub_[i] > -inf))
      return refuse(QpStatus::InvalidInput);
  }
  for (int k = 0; k < m_; ++k) {
    if (!(la_[k] <= ua_[k]) || !(la_[k] < inf) || !(ua_[k] > -inf))
      return refuse(QpStatus::InvalidInput);
  }
  if (!allFiniteEntries(f_, n_)) return refuse(QpStatus::InvalidInput);
  // A NaN or Inf in a row makes its norm NaN or Inf; so does a row whose norm
  // overflows, which the violation scaling could not use either. The plain
  // sum of squares serves unless it overflowed or lost entries to underflow.
  constexpr Scalar safe_low =
      std::numeric_limits<Scalar>::min() / std::numeric_limits<Scalar>::epsilon();
  for (int k = 0; k < m_; ++k) {
    const Scalar* row = rows_.data + k * rows_.row_stride;
    int end = n_;
    if (rows_.col_stride == 1) {
      end = nonZeroEnd(row, n_);
    } else {
      while (end > 0 && row[(end - 1) * rows_.col_stride] == Scalar(0)) --end;
    }
    row_end_[k] = end;
    Scalar sum = Scalar(0);
    if (rows_.col_stride == 1) {
      sum = dotProduct(row, row, end);
    } else {
      for (int j = 0; j < end; ++j) sum += row[j * rows_.col_stride] * row[j * rows_.col_stride];
    }
    if (sum > safe_low && sum < inf) {
      row_norm_[k] = std::sqrt(sum);
      continue;
    }
    Scalar big = Scalar(0);
    for (int j = 0; j < end; ++j) big = std::max(big, std::abs(row[j * rows_.col_stride]));
    if (!(big < inf)) return refuse(QpStatus::InvalidInput);
    sum = Scalar(0);
    if (big > Scalar(0)) {
      for (int j = 0; j < end; ++j) {
        const Scalar a = row[j * rows_.col_stride] / big;
        sum += a * a;
      }
    }
    row_norm_[k] = big * std::sqrt(sum);
    if (!(row_norm_[k] < inf)) return refuse(QpStatus::InvalidInput);
  }
  if (directions_ != nullptr) {
    for (int k = 0; k < m_; ++k) {
      if (!allFiniteEntries(directions_ + k * direction_stride_, n_)) {
        return refuse(QpStatus::InvalidInput);
      }
    }
  }
  iteration_limit_ =
      settings_.max_iterations > 0 ? settings_.max_iterations : std::max(100, 5 * (n_ + max_m_));
  rebuild_limit_ = settings_.max_rebuilds > 0 ? settings_.max_rebuilds : std::max(10, n_);
  return finish(iterate());
}

// The constraint outside the working set (and not set aside) with the
// largest violation over its normal's length, past the primal allowance
// τp·(‖N‖ + |N|ᵀ|x|); under the smallest-index rule, the first one. Records
// A x of every row when none is violated (row_values_current_).
template <typename Scalar>
bool QpCore<Scalar>::mostViolated(int& constraint, int& sign) {
  const Scalar tol = settings_.primal_tolerance;
  Scalar worst = Scalar(0);
  constraint = -1;
  auto consider = [&](int c, Scalar value, Scalar lower, Scalar upper) {
    if (active_[c] != 0 || aside_[c] > 0) return;
    if (smallest_index_rule_ && constraint >= 0) return;
    const Scalar norm = normalNorm(c);
    const Scalar below = lower - value;
    const Scalar above = value - upper;
    const Scalar excess = std::max(below, above);
    // |N|ᵀ|x| ≥ |Nᵀx|: the cheap test first, the exact one for what passes it.
    if (!(excess > tol * (norm + std::abs(value)))) return;
    if (!(excess > tol * (norm + normalMagnitude(c, x_)))) return;
    const Scalar score = excess / std::max(norm, std::numeric_limits<Scalar>::min());
    if (constraint < 0 || score > worst) {
      worst = score;
      constraint = c;
      sign = below > above ? -1 : 1;
    }
  };
  // A bound can be violated only where x is outside [lb, ub]: one
  // predictable test rules out most variables.
  bounds_inside_ = true;
  for (int i = 0; i < n_; ++i) {
    if (x_[i] >= lb_[i] && x_[i] <= ub_[i]) continue;
    if (active_[i] == 0) bounds_inside_ = false;
    consider(i, x_[i], lb_[i], ub_[i]);
  }
  if (m_ == 0) return constraint >= 0;
  // Rows that cannot be chosen (held or set aside) are not priced: the
  // verification needs their values only once none is violated.
  for (int k = 0; k < m_; ++k) {
    if (active_[n_ + k] != 0 || aside_[n_ + k] > 0) continue;
    row_value_[k] = rowDot(k, x_);
    consider(n_ + k, row_value_[k], la_[k], ua_[k]);
  }
  row_values_current_ = constraint < 0;
  if (row_values_current_) {
    for (int k = 0; k < m_; ++k) {
      if (active_[n_ + k] != 0 || aside_[n_ + k] > 0) row_value_[k] = rowDot(k, x_);
    }
  }
  return constraint >= 0;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::iterate() {
  multiplyByBlocks(f_, x_unc_);
  for (int i = 0; i < n_; ++i) x_unc_[i] = -x_unc_[i];
  f_scale_ = ConstVectorMap(f_, n_).cwiseAbs().maxCoeff();
  ldl_.clear();
  candidate_of_ = -1;
  updates_since_rebuild_ = 0;
  degenerate_steps_ = 0;
  smallest_index_rule_ = false;
  fine_signs_ = false;
  swapped_out_ = 0;
  std::fill(active_, active_ + n_ + max_m_, static_cast<signed char>(0));
  std::fill(aside_, aside_ + n_ + max_m_, static_cast<signed char>(0));
  std::fill(have_direction_, have_direction_ + cached_, static_cast<signed char>(0));

  if (state_.warm_pending) {
    state_.warm_pending = false;
    for (int c = 0; c < n_ + m_; ++c) {
      const int sign = warm_[c] > 0 ? 1 : (warm_[c] < 0 ? -1 : 0);
      // A side at ±infinity cannot be held: that part of the guess is void.
      if (sign != 0 && std::isfinite(activeValue(c, sign))) tryAdd(c, sign, Scalar(0));
    }
  }

  const Scalar dual_tol = settings_.dual_tolerance;
  bool multipliers_current = false;  // λ* and x already belong to the working set
  int joined = -1;                   // the constraint the last change added, if that was all
  int verifications = 0;
  // The working set of the last verification that failed on a fresh factor
  // (an order-free print of its members and sides; 0: none yet).
  std::uint64_t failed_set = 0;
  for (;;) {
    const int q = ldl_.size();
    if (!multipliers_current) {
      // 1. Multipliers that make every working constraint active:
      //    G λ = N_W x₀ − b_W, the stationary point of the restricted dual.
      for (int i = 0; i < q; ++i) {
        const int c = ws_constraint_[i];
        const int s = ws_sign_[i];
        const Scalar free_value = c < n_ ? x_unc_[c] : row_unc_[c - n_];
        lambda_[i] = Scalar(s) * (free_value - activeValue(c, s));
      }
      ldl_.solve(lambda_, lambda_);
      if (!allFiniteEntries(lambda_, q)) {  // answer with the last dual iterate, λ*
        primalFromMultipliers();
        verify(false);
        return QpStatus::NumericalError;
      }

      // 2. Dual feasibility, relative to the multipliers' scale. A negative
      //    inequality multiplier: step from λ* towards λ until the first one
      //    reaches zero, and drop it. One scale for all is what large row
      //    multipliers (an exact penalty's, of order ρ) set, and a bound's
      //    wrong sign far beyond its own entry's terms can hide below it;
      //    once a verification has found one, a bound is judged as the
      //    verification judges it, against its entry's size.
      Scalar scale = f_scale_;
      for (int i = 0; i < q; ++i) {
        scale = std::max(scale, std::abs(lambda_[i]) * normalNorm(ws_constraint_[i]));
      }
      int blocking = -1;
      Scalar step = Scalar(1);
      for (int i = 0; i < q; ++i) {
        if (!(lambda_[i] < Scalar(0))) continue;  // most are not: the allowance is not needed
        const int c = ws_constraint_[i];
        const Scalar allowance =
            fine_signs_ && c < n_
                ? std::max(dual_tol * sign_size_[c], std::numeric_limits<Scalar>::min())
                : dual_tol * scale;
        if (isEquality(c) || !(lambda_[i] * normalNorm(c) < -allowance)) continue;
        const Scalar r = std::max(Scalar(0), lambda_star_[i] / (lambda_star_[i] - lambda_[i]));
        if (blocking < 0 || r < step ||
            (smallest_index_rule_ && r == step && c < ws_constraint_[blocking])) {
          step = r;
          blocking = i;
        }
      }
      if (blocking >= 0) {
        endSwapRun();
        if (!countIteration()) return QpStatus::IterationLimit;
        noteStep(step);
        for (int i = 0; i < q; ++i) lambda_star_[i] += step * (lambda_[i] - lambda_star_[i]);
        // Leaving at once, a zero step after it joined: its multiplier's
        // sign is rounding (a violated constraint's grows as it joins), and
        // it would be violated and join again for ever. It is set aside.
        const int leaving = ws_constraint_[blocking];
        if (!(step > Scalar(0)) && leaving == joined) aside_[leaving] = 1;
        joined = -1;
        removeAt(blocking);
        continue;
      }
      // λ is dual feasible: take it. x is now the minimiser with W active.
      std::copy(lambda_, lambda_ + q, lambda_star_);
      primalFromMultipliers();
    }
    multipliers_current = false;

    // 3. Primal feasibility. None violated: a candidate optimum, verified at
    //    x (and refined) before it is called Optimal. A failed verification
    //    looks at the refined point again: x₀ − H⁻¹Nᵀλ may have cancelled.
    int c = -1;
    int sign = 0;
    if (!mostViolated(c, sign)) {
      const Scalar accuracy = verify(true);
      if (accuracy <= Scalar(1)) return QpStatus::Optimal;
      if (multipliersProveInfeasible()) return QpStatus::Infeasible;
      const auto unverified = [&] {
        return accuracy <= settings_.inaccurate_ratio ? QpStatus::Inaccurate
                                                      : QpStatus::NumericalError;
      };
      if (++verifications > 2 * n_ + 2) return unverified();
      // The same working set failing again on a fresh factor, with every
      // multiplier's sign right, gives the same x and the same failure: the
      // iteration has gone round (a problem infeasible, or feasible, by
      // less than the tests can tell apart, as at a crease of two rows with
      // a bound at its limit) and would again.
      if (updates_since_rebuild_ == 0 && wrong_sign_ < 0) {
        const std::uint64_t set = workingSetPrint();
        if (set == failed_set) return unverified();
        failed_set = set;
      }
      // A factor built by many updates carries rounding into entries that
      // are exactly zero afresh (constraints H does not couple): rebuild it
      // and take the multipliers again.
      if (updates_since_rebuild_ > 0) {
        const QpStatus rebuilt = rebuild();
        if (rebuilt != QpStatus::Optimal) return rebuilt;
        continue;
      }
      // A multiplier of the wrong sign that the iteration's coarser test (one
      // scale for all) let through: its constraint leaves, the iteration goes on.
      if (wrong_sign_ >= 0) {
        endSwapRun();
        if (!countIteration()) return QpStatus::IterationLimit;
        removeAt(wrong_sign_);
        continue;
      }
      // What fails may be a constraint set aside: every one is looked at again.
      std::fill(aside_, aside_ + n_ + m_, static_cast<signed char>(0));
      swapped_out_ = 0;
      if (!mostViolated(c, sign)) return unverified();
    }
    if (!countIteration()) return QpStatus::IterationLimit;
    joined = -1;
    if (tryAdd(c, sign, Scalar(0))) {
      endSwapRun();
      joined = c;
      continue;
    }
    // A pivot that looks dependent may be rounding accumulated over many
    // updates of the factor. Unless the constraints themselves confirm the
    // dependence, the factor is rebuilt from the Gram entries and c retried.
    bool weights_current = false;  // column_ and direction_ belong to c and this factor
    if (updates_since_rebuild_ > 0) {
      weights_current = dependenceConfirmed(c, sign);
      if (!weights_current) {
        const QpStatus rebuilt = rebuild();
        if (rebuilt != QpStatus::Optimal) return rebuilt;
        if (tryAdd(c, sign, Scalar(0))) continue;
      }
    }

    // 4. c depends on W: g_c = Σ p_i g_i. Raising λ_c by t while lowering λ_W
    //    by t·p keeps x and improves the dual by t times c's violation, so
    //    either a member of W reaches zero and leaves, or the dual is
    //    unbounded: a ray that proves the primal infeasible, if it checks out.
    for (int attempt = 0; attempt <= n_; ++attempt) {
      const int qq = ldl_.size();
      if (attempt > 0 || !weights_current) {
        Scalar diagonal;
        gramColumn(c, sign, qq, diagonal);
        ldl_.solve(column_, direction_);
      }
      // A share p_i‖N_i‖ of g_c within √ε of the largest is the Gram
      // solve's rounding (the factor's pivots may be as small as τ_pivot of
      // their diagonals), not a share: it is zero. A member left to give
      // way by one would step by λ/p_i, of order 10¹² and more, and the
      // multipliers so wrecked send the iteration round a nearly full
      // vertex. With those zeroed, a ray has μ = (1, −p) ≥ 0 exactly.
      Scalar heaviest = Scalar(0);
      for (int i = 0; i < qq; ++i) {
        heaviest = std::max(heaviest, std::abs(direction_[i]) * normalNorm(ws_constraint_[i]));
      }
      const Scalar rounding = std::sqrt(std::numeric_limits<Scalar>::epsilon()) * heaviest;
      for (int i = 0; i < qq; ++i) {
        if (direction_[i] > Scalar(0) &&
            !(direction_[i] * normalNorm(ws_constraint_[i]) > rounding)) {
          direction_[i] = Scalar(0);
        }
      }
      int leaving = -1;
      Scalar t = Scalar(0);
      for (int i = 0; i < qq; ++i) {
        const int w = ws_constraint_[i];
        if (isEquality(w) || !(direction_[i] > Scalar(0))) continue;
        const Scalar r = lambda_star_[i] / direction_[i];
        if (leaving < 0 || r < t ||
            (smallest_index_rule_ && r == t && w < ws_constraint_[leaving])) {
          t = r;
          leaving = i;
        }
      }
      if (leaving < 0) {
        if (provesInfeasible(c, sign)) return QpStatus::Infeasible;
        // Not proven: c may be independent after all, only nearly parallel
        // (in the H⁻¹ metric) to the working set. A stale factor is rebuilt
        // and the iteration repeated, but not twice in a row for the same c:
        // its unproven ray again after a rebuild goes round (x too rounded to
        // prove anything, as for near-dependent rows in float). Otherwise c
        // joins with any pivot above rounding, or is set aside for this solve
        // (the verification still judges it) while the other constraints are
        // looked at.
        if (updates_since_rebuild_ > 0 && c != unproven_) {
          unproven_ = c;
          const QpStatus rebuilt = rebuild();
          if (rebuilt != QpStatus::Optimal) return rebuilt;
        } else if (!tryAdd(c, sign, Scalar(0), true)) {
          aside_[c] = 1;
        }
        break;
      }
      // A run of dependent swaps that would bring back a constraint it
      // removed, for a copy of its hyperplane (a duplicated or rescaled row,
      // a row along a bound), or for the second time, is going round: the
      // two violate each other only by the rounding of x. c is set aside
      // (the verification still judges it, and a failed one brings it back)
      // rather than swapped in. Marks: −1 removed once in the run, −2 twice.
      if (aside_[c] < 0 && (aside_[c] < -1 || parallel(c, ws_constraint_[leaving]))) {
        aside_[c] = 1;
        break;
      }
      t = std::max(t, Scalar(0));
      noteStep(t);
      for (int i = 0; i < qq; ++i) lambda_star_[i] -= t * direction_[i];
      signed char& mark = aside_[ws_constraint_[leaving]];
      mark = mark < 0 ? -2 : -1;
      ++swapped_out_;
      removeAt(leaving);
      if (!countIteration()) return QpStatus::IterationLimit;
      if (tryAdd(c, sign, t)) break;
    }
  }
}

}  // namespace mpc::detail
