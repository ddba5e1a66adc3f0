// QpCore working set: the Gram factor of the active constraints grown,
// shrunk and rebuilt, and the primal point from the multipliers.
// Member definitions of mpc::detail::QpCore, included at the end of
// <mpc/qp/detail/qp_core.hpp>.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

// H⁻¹N_c for constraint c, in the variables' order: a column of H⁻¹ for a
// bound, the caller's direction or one product for a row. Kept until the
// scratch is needed for something else (candidate_of_).
template <typename Scalar>
const Scalar* QpCore<Scalar>::candidateDirection(int c) {
  if (c >= n_ && directions_ != nullptr) return directions_ + (c - n_) * direction_stride_;
  if (c >= n_ && c - n_ < cached_) {
    const int k = c - n_;
    Scalar* d = directions_cache_ + static_cast<long>(k) * n_;
    if (!have_direction_[k]) {
      std::fill(scratch_b_, scratch_b_ + n_, Scalar(0));
      rowAxpy(k, Scalar(1), scratch_b_);
      multiplyByBlocks(scratch_b_, d);
      have_direction_[k] = 1;
    }
    return d;
  }
  if (candidate_of_ == c) return candidate_;
  if (c < n_) {
    std::fill(candidate_, candidate_ + n_, Scalar(0));
    const int b = block_of_[c];
    const int start = blockStart(b);
    const Scalar* column = inverseColumn(position_[c]);
    for (int p = start; p < block_end_[b]; ++p) candidate_[order_[p]] = column[p - start];
  } else {
    std::fill(scratch_b_, scratch_b_ + n_, Scalar(0));
    rowAxpy(c - n_, Scalar(1), scratch_b_);
    multiplyByBlocks(scratch_b_, candidate_);
  }
  candidate_of_ = c;
  return candidate_;
}

// Gram column of c (side `sign`) against working-set positions 0 … count−1,
// into column_, and its diagonal N_cᵀH⁻¹N_c.
template <typename Scalar>
void QpCore<Scalar>::gramColumn(int c, int sign, int count, Scalar& diagonal) {
  bool rows_in_set = c >= n_;
  for (int i = 0; i < count && !rows_in_set; ++i) rows_in_set = ws_constraint_[i] >= n_;
  if (!rows_in_set) {  // bounds only: entries of H⁻¹
    for (int i = 0; i < count; ++i) {
      column_[i] = Scalar(sign * ws_sign_[i]) * inverse(position_[ws_constraint_[i]], position_[c]);
    }
    diagonal = inverse(position_[c], position_[c]);
    return;
  }
  const Scalar* d = candidateDirection(c);
  for (int i = 0; i < count; ++i) {
    const int w = ws_constraint_[i];
    column_[i] = Scalar(sign * ws_sign_[i]) * (w < n_ ? d[w] : rowDot(w - n_, d));
  }
  diagonal = normalValue(c, d);
}

// Appends c with side `sign` to the working set if it is linearly independent
// of it; returns false (and changes nothing) when it is not.
// `relaxed` accepts any pivot above rounding level (n·ε of the diagonal):
// for a constraint whose dependence could not be proven either.
template <typename Scalar>
bool QpCore<Scalar>::tryAdd(int c, int sign, Scalar multiplier, bool relaxed) {
  const int q = ldl_.size();
  if (q >= n_) return false;  // n independent constraints already span everything
  Scalar diagonal;
  gramColumn(c, sign, q, diagonal);
  if (!(diagonal > Scalar(0)) || !std::isfinite(diagonal)) return false;
  const Scalar pivot = ldl_.tryAppend(column_, diagonal);
  const Scalar threshold =
      relaxed ? Scalar(n_) * std::numeric_limits<Scalar>::epsilon() : settings_.pivot_tolerance;
  if (!(pivot > threshold * diagonal) || !std::isfinite(pivot)) return false;  // rejects NaN
  ldl_.commit();
  ++updates_since_rebuild_;
  ws_constraint_[q] = c;
  ws_sign_[q] = static_cast<signed char>(sign);
  lambda_star_[q] = multiplier;
  active_[c] = static_cast<signed char>(sign);
  // Step 1 of iterate() needs a row's value at x₀ only while it is a member.
  if (c >= n_) row_unc_[c - n_] = rowDot(c - n_, x_unc_);
  return true;
}

template <typename Scalar>
void QpCore<Scalar>::removeAt(int position) {
  const int q = ldl_.size();
  active_[ws_constraint_[position]] = 0;
  for (int i = position + 1; i < q; ++i) {
    ws_constraint_[i - 1] = ws_constraint_[i];
    ws_sign_[i - 1] = ws_sign_[i];
    lambda_star_[i - 1] = lambda_star_[i];
  }
  ldl_.remove(position);
  ++updates_since_rebuild_;
}

// Rebuilds the LDLᵀ factor of the working set from fresh Gram entries; a
// member whose pivot is no longer above the tolerance (rounding had hidden
// its dependence) leaves the set. RebuildLimit when the budget is spent.
template <typename Scalar>
QpStatus QpCore<Scalar>::rebuild() {
  if (info_.rebuilds >= rebuild_limit_) return QpStatus::RebuildLimit;
  ++info_.rebuilds;
  const int q = ldl_.size();
  ldl_.clear();
  int kept = 0;
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const int sign = ws_sign_[i];
    const Scalar multiplier = lambda_star_[i];
    Scalar diagonal;
    gramColumn(c, sign, kept, diagonal);
    const Scalar pivot = diagonal > Scalar(0) ? ldl_.tryAppend(column_, diagonal) : Scalar(0);
    if (pivot > settings_.pivot_tolerance * diagonal && std::isfinite(pivot)) {
      ldl_.commit();
      ws_constraint_[kept] = c;
      ws_sign_[kept] = static_cast<signed char>(sign);
      lambda_star_[kept] = multiplier;
      ++kept;
    } else {
      active_[c] = 0;
    }
  }
  updates_since_rebuild_ = 0;
  return QpStatus::Optimal;
}

// x = x₀ − H⁻¹ Σ λ*_i s_i N_i: the primal point of the current multipliers.
// Bounds use their columns of H⁻¹ (non-zero on their own block), rows their
// directions when the caller gave them or they are cached; the other rows'
// part is one product with H⁻¹.
template <typename Scalar>
void QpCore<Scalar>::primalFromMultipliers() {
  const int q = ldl_.size();
  row_values_current_ = false;
  bounds_inside_ = false;
  std::copy(x_unc_, x_unc_ + n_, x_);
  bool rows_need_product = false;
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const Scalar weight = lambda_star_[i] * Scalar(ws_sign_[i]);
    if (c < n_) {
      const int b = block_of_[c];
      const int start = blockStart(b);
      const Scalar* column = inverseColumn(position_[c]);
      const int size = block_end_[b] - start;
      if (state_.block_step > 0) {  // interleaved blocks: the block's variables step evenly
        const int step = state_.block_step;
        Scalar* out = x_ + order_[start];
        for (int p = 0; p < size; ++p) out[p * step] -= weight * column[p];
      } else {
        for (int p = 0; p < size; ++p) x_[order_[start + p]] -= weight * column[p];
      }
    } else if (directions_ != nullptr) {
      addScaled<false>(-weight, directions_ + (c - n_) * direction_stride_, n_, x_);
    } else if (c - n_ < cached_ && have_direction_[c - n_]) {
      addScaled<false>(-weight, directions_cache_ + static_cast<long>(c - n_) * n_, n_, x_);
    } else {
      if (!rows_need_product) std::fill(scratch_a_, scratch_a_ + n_, Scalar(0));
      rows_need_product = true;
      rowAxpy(c - n_, weight, scratch_a_);
    }
  }
  if (rows_need_product) {
    multiplyByBlocks(scratch_a_, scratch_b_);
    VectorMap(x_, n_) -= ConstVectorMap(scratch_b_, n_);
  }
}

}  // namespace mpc::detail
