// QpCore set-up: H checked, split into its diagonal blocks (equal blocks
// found once), factored and inverted block by block.
// Member definitions of mpc::detail::QpCore, included at the end of
// <mpc/qp/detail/qp_core.hpp>.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

// ---------------------------------------------------------------- set-up

template <typename Scalar>
template <typename DerivedH>
QpSetupStatus QpCore<Scalar>::setHessian(const Eigen::MatrixBase<DerivedH>& hessian) {
  state_.hessian_ready = false;
  state_.largest_block = 0;
  if (hessian.rows() != n_ || hessian.cols() != n_) return QpSetupStatus::InvalidInput;
  // Entries are read where they are (a nullary expression costs no storage);
  // the lower triangle is the matrix, the upper one only checks symmetry.
  const Eigen::internal::evaluator<DerivedH> given(hessian.derived());
  Scalar scale = Scalar(0);
  for (int j = 0; j < n_; ++j) {
    for (int i = 0; i < n_; ++i) {
      const Scalar v = given.coeff(i, j);
      if (!std::isfinite(v)) return QpSetupStatus::InvalidInput;
      scale = std::max(scale, std::abs(v));
    }
  }
  const Scalar allowed = std::sqrt(std::numeric_limits<Scalar>::epsilon()) * scale;
  for (int j = 0; j < n_; ++j) {
    for (int i = j + 1; i < n_; ++i) {
      if (std::abs(given.coeff(i, j) - given.coeff(j, i)) > allowed)
        return QpSetupStatus::InvalidInput;
    }
  }
  if (!(scale > Scalar(0))) return QpSetupStatus::NotPositiveDefinite;
  const auto h = [&given](int i, int j) { return i >= j ? given.coeff(i, j) : given.coeff(j, i); };
  findBlocks(h);
  findTwins(h);
  // Whether every block of more than one variable is an arithmetic
  // progression of one common step (QpState::block_step).
  int step = 0;
  bool regular = true;
  for (int b = 0; b < state_.num_blocks && regular; ++b) {
    for (int p = blockStart(b) + 1; p < block_end_[b] && regular; ++p) {
      const int gap = order_[p] - order_[p - 1];
      if (step == 0) step = gap;
      regular = gap > 0 && gap == step;
    }
  }
  state_.block_step = regular ? step : 0;
  long dense = 0;
  for (int b = 0; b < state_.num_blocks; ++b) {
    const int size = block_end_[b] - blockStart(b);
    state_.largest_block = std::max(state_.largest_block, size);
    if (!has_earlier_twin_[b]) dense += static_cast<long>(size) * size;
  }
  // The owner gives a layout with larger blocks and calls again.
  if (state_.largest_block > layoutOf(state_).block) return QpSetupStatus::InvalidInput;
  // The distinct blocks dense when they fit: then Hx runs the same kernel
  // as H⁻¹v (the planner's three equal axis blocks take a ninth of n²).
  state_.hessian_in_blocks = dense <= layoutOf(state_).hessianCapacity();
  long offset = 0;
  for (int b = 0; b < state_.num_blocks; ++b) {
    if (has_earlier_twin_[b]) continue;
    const int start = blockStart(b);
    const int size = block_end_[b] - start;
    for (int member = b; member >= 0; member = next_twin_[member]) {
      hessian_block_[member] = static_cast<int>(offset);
      inverse_block_[member] = static_cast<int>(offset);
    }
    if (state_.hessian_in_blocks) {
      for (int jj = 0; jj < size; ++jj) {
        for (int ii = 0; ii < size; ++ii) {
          hessian_[offset + ii + static_cast<long>(jj) * size] =
              h(order_[start + ii], order_[start + jj]);
        }
      }
    }
    offset += static_cast<long>(size) * size;
  }
  if (!state_.hessian_in_blocks) {
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) hessian_[packedColumn(j) + (i - j)] = h(order_[i], order_[j]);
    }
  }
  // 1-norm condition number ‖H‖₁‖H⁻¹‖₁, block by block: beyond the limit, a
  // Cholesky that "succeeded" on a singular matrix would give answers with
  // no valid digits.
  Scalar norm_h = Scalar(0);
  Scalar norm_hinv = Scalar(0);
  for (int b = 0; b < state_.num_blocks; ++b) {
    if (!has_earlier_twin_[b] && !invertBlock(b, norm_h, norm_hinv)) {
      return QpSetupStatus::NotPositiveDefinite;
    }
  }
  if (!(norm_h * norm_hinv <= settings_.max_condition)) return QpSetupStatus::NotPositiveDefinite;
  state_.hessian_ready = true;
  return QpSetupStatus::Success;
}

// H⁻¹ of block b in its own storage, in place: L (Cholesky), then L⁻¹, then
// L⁻ᵀL⁻¹. Raises the running 1-norms of H and H⁻¹ by the block's.
template <typename Scalar>
bool QpCore<Scalar>::invertBlock(int b, Scalar& norm_h, Scalar& norm_hinv) {
  const int start = blockStart(b);
  const int size = block_end_[b] - start;
  MatrixMap l(hinv_ + inverse_block_[b], size, size);
  for (int j = 0; j < size; ++j) {
    Scalar column = Scalar(0);
    for (int i = 0; i < size; ++i) column += std::abs(hessianEntry(start + i, start + j));
    norm_h = std::max(norm_h, column);
    for (int i = j; i < size; ++i) l(i, j) = hessianEntry(start + i, start + j);
  }
  for (int j = 0; j < size; ++j) {
    Scalar d = l(j, j);
    for (int k = 0; k < j; ++k) d -= l(j, k) * l(j, k);
    if (!(d > Scalar(0)) || !std::isfinite(d)) return false;
    const Scalar l_jj = std::sqrt(d);
    l(j, j) = l_jj;
    for (int i = j + 1; i < size; ++i) {
      Scalar s = l(i, j);
      for (int k = 0; k < j; ++k) s -= l(i, k) * l(j, k);
      l(i, j) = s / l_jj;
    }
  }
  // L⁻¹ column by column: column j needs L's columns ≥ j only, still intact.
  for (int j = 0; j < size; ++j) {
    l(j, j) = Scalar(1) / l(j, j);
    for (int i = j + 1; i < size; ++i) {
      Scalar s = l(i, j) * l(j, j);
      for (int k = j + 1; k < i; ++k) s += l(i, k) * l(k, j);
      l(i, j) = -s / l(i, i);
    }
  }
  // (L⁻ᵀL⁻¹)(i, j) = Σ_{k ≥ i} X(k, i)X(k, j) for i ≥ j reads rows ≥ i only:
  // row by row, ascending, with the diagonal last.
  for (int i = 0; i < size; ++i) {
    for (int j = 0; j <= i; ++j) {
      Scalar s = Scalar(0);
      for (int k = i; k < size; ++k) s += l(k, i) * l(k, j);
      l(i, j) = s;
    }
  }
  for (int j = 1; j < size; ++j) {
    for (int i = 0; i < j; ++i) l(i, j) = l(j, i);
  }
  for (int j = 0; j < size; ++j) norm_hinv = std::max(norm_hinv, l.col(j).cwiseAbs().sum());
  return allFiniteSum(l);
}

// Variables joined by a non-zero of H, directly or through a chain, form a
// block; H, and so H⁻¹, is block diagonal in that grouping (the Cholesky
// factor and its inverse keep the exact zeros between blocks). Found by a
// breadth-first search over the sparsity pattern, with order_ as the queue.
template <typename Scalar>
template <typename Entry>
void QpCore<Scalar>::findBlocks(const Entry& h) {
  std::fill(block_of_, block_of_ + n_, -1);
  int filled = 0;
  int blocks = 0;
  for (int seed = 0; seed < n_; ++seed) {
    if (block_of_[seed] >= 0) continue;
    const int start = filled;
    block_of_[seed] = blocks;
    order_[filled++] = seed;
    for (int head = start; head < filled; ++head) {
      const int i = order_[head];
      for (int j = 0; j < n_; ++j) {
        if (block_of_[j] < 0 && h(i, j) != Scalar(0)) {
          block_of_[j] = blocks;
          order_[filled++] = j;
        }
      }
    }
    std::sort(order_ + start, order_ + filled);
    block_end_[blocks++] = filled;
  }
  state_.num_blocks = blocks;
  for (int p = 0; p < n_; ++p) position_[order_[p]] = p;
}

// Blocks with equal H entries (in their sorted order) have equal inverses:
// the MPC's x, y and z blocks when the weights are the same for every axis.
// Each block is compared with the first block of every earlier group of its
// size; singletons are left alone (nothing to share).
template <typename Scalar>
template <typename Entry>
void QpCore<Scalar>::findTwins(const Entry& h) {
  const int blocks = state_.num_blocks;
  for (int b = 0; b < blocks; ++b) {
    next_twin_[b] = -1;
    has_earlier_twin_[b] = 0;
  }
  for (int b = 1; b < blocks; ++b) {
    const int size = block_end_[b] - blockStart(b);
    if (size < 2) continue;
    for (int lead = 0; lead < b && !has_earlier_twin_[b]; ++lead) {
      if (has_earlier_twin_[lead] || block_end_[lead] - blockStart(lead) != size) continue;
      const int* a = order_ + blockStart(lead);
      const int* c = order_ + blockStart(b);
      bool equal = true;
      for (int j = 0; j < size && equal; ++j) {
        for (int i = j; i < size && equal; ++i) equal = h(a[i], a[j]) == h(c[i], c[j]);
      }
      if (!equal) continue;
      int last = lead;
      while (next_twin_[last] >= 0) last = next_twin_[last];
      next_twin_[last] = b;
      has_earlier_twin_[b] = 1;
    }
  }
}

}  // namespace mpc::detail
