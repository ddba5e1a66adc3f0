// The algorithm of mpc::QpSolver (see <mpc/qp/qp_solver.hpp> for the method
// and the contract), written once per scalar type. A QpCore is a short-lived
// view: each call of the solver forms one over its workspace and its state
// (qp_workspace.hpp), so every size of solver runs the same compiled code
// and the solver itself copies as plain data.
#pragma once

#include <mpc/qp/detail/gram_ldl.hpp>
#include <mpc/qp/detail/qp_workspace.hpp>
#include <mpc/qp/detail/shared_block_product.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

/// True when every entry is finite: x − x is 0 for finite x and NaN for ±Inf
/// and NaN, so the sum is exactly 0 only then (and cannot overflow). A sum
/// vectorises; an entry-by-entry test does not.
template <typename Derived>
bool allFiniteSum(const Eigen::MatrixBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  if (m.size() == 0) return true;
  return (m - m).sum() == Scalar(0);
}

/// How the general rows are read: row k of A, entry j, is at
/// data[k·row_stride + j·col_stride] (the caller's matrix, valid for one call).
template <typename Scalar>
struct RowsAccess {
  const Scalar* data = nullptr;
  Eigen::Index row_stride = 0;
  Eigen::Index col_stride = 1;
};

template <typename Scalar>
class QpCore {
 public:
  using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorMap = Eigen::Map<VectorX>;
  using ConstVectorMap = Eigen::Map<const VectorX>;
  using MatrixMap = Eigen::Map<MatrixX>;

  QpCore(QpState<Scalar>& state, const QpSettings<Scalar>& settings, Scalar* scalars, int* indices,
         signed char* signs);
  static QpLayout layoutOf(const QpState<Scalar>& state) {
    return QpLayout(state.n, state.max_m, state.max_block);
  }

  template <typename DerivedH>
  QpSetupStatus setHessian(const Eigen::MatrixBase<DerivedH>& hessian);

  /// Solves with the problem data already copied into the workspace (f, lb,
  /// ub, lA, uA: loadVectors) and the rows read through `rows`;
  /// `directions` (column k = H⁻¹a_k, column stride `direction_stride`) or
  /// null.
  QpStatus solve(int m, RowsAccess<Scalar> rows, const Scalar* directions,
                 Eigen::Index direction_stride);
  /// Copies the vectors of a problem into the workspace; false on a size error.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedLA,
            typename DerivedUA>
  bool loadVectors(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                   const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedLA>& lA,
                   const Eigen::MatrixBase<DerivedUA>& uA);
  /// Refuses a solve before it starts (sizes, no Hessian): zero answer.
  QpStatus refuse(QpStatus status);

  /// out = H⁻¹v (length n each, no aliasing).
  void multiplyByInverse(const Scalar* v, Scalar* out);

 private:
  // ---- set-up
  template <typename Entry>
  void findBlocks(const Entry& h);
  template <typename Entry>
  void findTwins(const Entry& h);
  bool invertBlock(int b, Scalar& norm_h, Scalar& norm_hinv);
  int blockStart(int b) const { return b == 0 ? 0 : block_end_[b - 1]; }
  long packedColumn(int j) const { return static_cast<long>(j) * n_ - static_cast<long>(j) * (j - 1) / 2; }
  Scalar hessianEntry(int i, int j) const {  // block order, either triangle
    if (state_.hessian_in_blocks) {
      const int b = block_of_[order_[i]];
      if (b != block_of_[order_[j]]) return Scalar(0);
      const int start = blockStart(b);
      return hessian_[hessian_block_[b] + (i - start) + static_cast<long>(j - start) * (block_end_[b] - start)];
    }
    return i >= j ? hessian_[packedColumn(j) + (i - j)] : hessian_[packedColumn(i) + (j - i)];
  }
  /// Column of H⁻¹ at block-order position r, over r's block: entry p of
  /// that block is column[p − blockStart].
  const Scalar* inverseColumn(int r) const {
    const int b = block_of_[order_[r]];
    const int start = blockStart(b);
    return hinv_ + inverse_block_[b] + static_cast<long>(r - start) * (block_end_[b] - start);
  }
  Scalar inverse(int p, int r) const {  // block-order positions, any two
    const int b = block_of_[order_[r]];
    return block_of_[order_[p]] == b ? inverseColumn(r)[p - blockStart(b)] : Scalar(0);
  }

  // ---- products
  void multiplyByBlocks(const Scalar* v, Scalar* out, bool inverse = true);
  void multiplyByHessian(const Scalar* x, Scalar* hx);
  Scalar hessianMagnitude(int i, const Scalar* x) const;  // (|H||x|)_i
  Scalar rowDot(int k, const Scalar* v) const;
  Scalar rowMagnitude(int k, const Scalar* v) const;  // Σ_j |a_kj v_j|
  void rowAxpy(int k, Scalar weight, Scalar* out) const;
  void rowMagnitudeAxpy(int k, Scalar weight, Scalar* out) const;  // out += weight·|a_k|
  void rowsTimes(const Scalar* v, Scalar* out) const;

  // ---- the active-set method
  bool isEquality(int c) const {
    return c < n_ ? lb_[c] == ub_[c] : la_[c - n_] == ua_[c - n_];
  }
  Scalar activeValue(int c, int sign) const {
    if (c < n_) return sign > 0 ? ub_[c] : lb_[c];
    return sign > 0 ? ua_[c - n_] : la_[c - n_];
  }
  Scalar normalNorm(int c) const { return c < n_ ? Scalar(1) : row_norm_[c - n_]; }
  Scalar normalValue(int c, const Scalar* x) const { return c < n_ ? x[c] : rowDot(c - n_, x); }
  Scalar normalMagnitude(int c, const Scalar* x) const {
    return c < n_ ? std::abs(x[c]) : rowMagnitude(c - n_, x);
  }
  const Scalar* candidateDirection(int c);  // H⁻¹N_c in the variables' order
  void gramColumn(int c, int sign, int count, Scalar& diagonal);  // against positions < count
  bool tryAdd(int c, int sign, Scalar multiplier, bool relaxed = false);
  void removeAt(int position);
  QpStatus rebuild();  // the factor afresh; Optimal when done
  void primalFromMultipliers();
  bool mostViolated(int& constraint, int& sign);
  bool provesInfeasible(int c, int sign);
  Scalar verify(bool may_refine);  // sets wrong_sign_ (−1: none)
  void refine();
  void setMultipliers();
  QpStatus iterate();
  QpStatus finish(QpStatus status);
  bool countIteration() {  // info_.iterations counts the changes made, never more
    if (info_.iterations >= iteration_limit_) return false;
    ++info_.iterations;
    return true;
  }
  void noteStep(Scalar length) {
    if (length > Scalar(0)) return;
    if (++degenerate_steps_ > n_ + m_) smallest_index_rule_ = true;
  }
  static Scalar ratio(Scalar measured, Scalar allowance) {
    if (measured != measured) return std::numeric_limits<Scalar>::max();  // NaN fails
    if (!(measured > Scalar(0))) return Scalar(0);
    const Scalar r = measured / allowance;
    return r < std::numeric_limits<Scalar>::max() ? r : std::numeric_limits<Scalar>::max();
  }

  QpState<Scalar>& state_;
  const QpSettings<Scalar>& settings_;
  QpInfo<Scalar>& info_;
  GramLdl<Scalar> ldl_;
  const int n_;
  const int max_m_;
  int m_;

  // Scalars (QpLayout): H⁻¹ and H in block order, then the vectors.
  Scalar* hinv_;
  Scalar* hessian_;
  Scalar *f_, *lb_, *ub_, *x_unc_, *x_, *bound_mult_, *gathered_, *product_;
  Scalar *lambda_star_, *lambda_, *column_, *direction_, *candidate_, *scratch_a_, *scratch_b_;
  Scalar *la_, *ua_, *row_norm_, *row_value_, *row_unc_, *row_mult_;
  // Indices.
  int *order_, *block_end_, *position_, *block_of_, *next_twin_, *ws_constraint_, *group_;
  int* hessian_block_;  ///< per block: offset of its dense H block (hessian_in_blocks)
  int* inverse_block_;  ///< per block: offset of its dense H⁻¹ block
  // Signs.
  signed char *has_earlier_twin_, *ws_sign_, *active_, *warm_, *aside_, *have_direction_;
  Scalar* directions_cache_;  ///< H⁻¹a_k for k < cached_, valid where have_direction_
  int cached_ = 0;

  // Per solve.
  RowsAccess<Scalar> rows_;
  const Scalar* directions_ = nullptr;
  Eigen::Index direction_stride_ = 0;
  int candidate_of_ = -1;  ///< constraint whose H⁻¹N is in candidate_, −1: none
  int iteration_limit_ = 0;
  int rebuild_limit_ = 0;
  int updates_since_rebuild_ = 0;
  int degenerate_steps_ = 0;
  bool smallest_index_rule_ = false;  ///< Bland's rule against cycling
  int wrong_sign_ = -1;  ///< working-set position of the worst wrong-signed multiplier
  Scalar f_scale_ = Scalar(0);        ///< ‖f‖∞
};

// ---------------------------------------------------------------- views

template <typename Scalar>
QpCore<Scalar>::QpCore(QpState<Scalar>& state, const QpSettings<Scalar>& settings,
                       Scalar* scalars, int* indices, signed char* signs)
    : state_(state),
      settings_(settings),
      info_(state.info),
      ldl_(scalars + layoutOf(state).ldl, scalars + layoutOf(state).vector(kPivots),
           scalars + layoutOf(state).vector(kFactorWork), state.ldl_size, state.ldl_pending),
      n_(state.n),
      max_m_(state.max_m),
      m_(state.m) {
  const QpLayout at = layoutOf(state);
  hinv_ = scalars + at.hinv;
  hessian_ = scalars + at.hessian;
  f_ = scalars + at.vector(kF);
  lb_ = scalars + at.vector(kLowerBounds);
  ub_ = scalars + at.vector(kUpperBounds);
  x_unc_ = scalars + at.vector(kUnconstrained);
  x_ = scalars + at.vector(kX);
  bound_mult_ = scalars + at.vector(kBoundMultipliers);
  gathered_ = scalars + at.vector(kGathered);
  product_ = scalars + at.vector(kProduct);
  lambda_star_ = scalars + at.vector(kLambdaStar);
  lambda_ = scalars + at.vector(kLambda);
  column_ = scalars + at.vector(kColumn);
  direction_ = scalars + at.vector(kDirection);
  candidate_ = scalars + at.vector(kCandidate);
  scratch_a_ = scalars + at.vector(kScratchA);
  scratch_b_ = scalars + at.vector(kScratchB);
  la_ = scalars + at.rowVector(kRowLower);
  ua_ = scalars + at.rowVector(kRowUpper);
  row_norm_ = scalars + at.rowVector(kRowNorm);
  row_value_ = scalars + at.rowVector(kRowValue);
  row_unc_ = scalars + at.rowVector(kRowUnconstrained);
  row_mult_ = scalars + at.rowVector(kRowMultipliers);
  order_ = indices + at.indexVector(kOrder);
  block_end_ = indices + at.indexVector(kBlockEnd);
  position_ = indices + at.indexVector(kPosition);
  block_of_ = indices + at.indexVector(kBlockOf);
  next_twin_ = indices + at.indexVector(kNextTwin);
  ws_constraint_ = indices + at.indexVector(kWorkingConstraint);
  group_ = indices + at.indexVector(kBlockGroup);
  hessian_block_ = indices + at.indexVector(kHessianBlock);
  inverse_block_ = indices + at.indexVector(kInverseBlock);
  has_earlier_twin_ = signs + at.twinSigns();
  ws_sign_ = signs + at.workingSigns();
  active_ = signs + at.activeSigns();
  warm_ = signs + at.warmSigns();
  aside_ = signs + at.asideSigns();
  have_direction_ = signs + at.directionSigns();
  directions_cache_ = scalars + at.directions;
  cached_ = static_cast<int>(at.cached);
}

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
      if (std::abs(given.coeff(i, j) - given.coeff(j, i)) > allowed) return QpSetupStatus::InvalidInput;
    }
  }
  if (!(scale > Scalar(0))) return QpSetupStatus::NotPositiveDefinite;
  const auto h = [&given](int i, int j) { return i >= j ? given.coeff(i, j) : given.coeff(j, i); };
  findBlocks(h);
  findTwins(h);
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
          hessian_[offset + ii + static_cast<long>(jj) * size] = h(order_[start + ii], order_[start + jj]);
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

// ---------------------------------------------------------------- products

// out = Mv for M = H⁻¹ (inverse) or M = H stored in blocks, block by block
// when H has more than one block; the blocks of a group of twins
// (findTwins), equal in H and so in H⁻¹, are multiplied together, three at a
// time. Trailing zeros of v (of each block's part of v) are skipped: an
// obstacle row at sample i touches only the inputs before i, the first i of
// each axis. out must not alias v, gathered_ or product_.
template <typename Scalar>
void QpCore<Scalar>::multiplyByBlocks(const Scalar* v, Scalar* out, bool inverse) {
  auto support = [](const Scalar* values, int length) {
    while (length > 0 && values[length - 1] == Scalar(0)) --length;
    return length;
  };
  using BlockView = Eigen::Map<const MatrixX, 0, Eigen::OuterStride<>>;
  if (inverse && state_.num_blocks == 1) {  // one block: the order is the identity
    const int used = support(v, n_);
    VectorMap result(out, n_);
    if (used == 0) {
      result.setZero();  // Eigen is not given empty products (see the tests' UBSan note)
    } else {
      result.noalias() = MatrixMap(hinv_, n_, n_).leftCols(used) * ConstVectorMap(v, used);
    }
    return;
  }
  for (int p = 0; p < n_; ++p) gathered_[p] = v[order_[p]];
  for (int b = 0; b < state_.num_blocks; ++b) {
    if (has_earlier_twin_[b]) continue;  // done with the first of its group
    const int start = blockStart(b);
    const int size = block_end_[b] - start;
    const Scalar* shared = inverse ? hinv_ + inverse_block_[b] : hessian_ + hessian_block_[b];
    const Eigen::Index stride = size;
    if (size == 1) {
      for (int member = b; member >= 0; member = next_twin_[member]) {
        product_[block_end_[member] - 1] = shared[0] * gathered_[block_end_[member] - 1];
      }
      continue;
    }
    // The group's blocks, up to three at a time, against the first one's block.
    for (int member = b; member >= 0;) {
      const Scalar* rhs[3];
      Scalar* result[3];
      int count = 0;
      int used = 0;
      for (; member >= 0 && count < 3; member = next_twin_[member], ++count) {
        const int at = block_end_[member] - size;
        rhs[count] = gathered_ + at;
        result[count] = product_ + at;
        used = std::max(used, support(gathered_ + at, size));
      }
      if (count == 1) {
        VectorMap segment(result[0], size);
        if (used == 0) {
          segment.setZero();
        } else {
          segment.noalias() = BlockView(shared, size, used, Eigen::OuterStride<>(stride)) *
                              ConstVectorMap(rhs[0], used);
        }
      } else if (count == 2) {
        sharedBlockProduct<2>(shared, stride, size, used, rhs, result);
      } else {
        sharedBlockProduct<3>(shared, stride, size, used, rhs, result);
      }
    }
  }
  for (int p = 0; p < n_; ++p) out[order_[p]] = product_[p];
}

template <typename Scalar>
void QpCore<Scalar>::multiplyByInverse(const Scalar* v, Scalar* out) {
  multiplyByBlocks(v, out);
}

// hx = Hx: by multiplyByBlocks when H is stored in blocks; otherwise from
// the packed lower triangle, block by block; the blocks of a
// group of twins share their columns, read once for the whole group. Column
// j of a block gives the entries below the diagonal (an update) and, by
// symmetry, row j (a sum, kept in four partial sums that vectorise). hx must
// not alias x, gathered_ or product_.
template <typename Scalar>
void QpCore<Scalar>::multiplyByHessian(const Scalar* x, Scalar* hx) {
  if (state_.hessian_in_blocks) {
    multiplyByBlocks(x, hx, false);
    return;
  }
  for (int p = 0; p < n_; ++p) {
    gathered_[p] = x[order_[p]];
    product_[p] = Scalar(0);
  }
  for (int b = 0; b < state_.num_blocks; ++b) {
    if (has_earlier_twin_[b]) continue;
    const int start = blockStart(b);
    const int size = block_end_[b] - start;
    for (int member = b; member >= 0; member = next_twin_[member]) {
      const Scalar* v = gathered_ + (block_end_[member] - size);
      Scalar* out = product_ + (block_end_[member] - size);
      for (int j = 0; j < size; ++j) {
        const Scalar* column = hessian_ + packedColumn(start + j) - j;  // column[i] = H(i, j)
        const Scalar vj = v[j];
        Scalar partial[4] = {column[j] * vj, Scalar(0), Scalar(0), Scalar(0)};
        int i = j + 1;
        for (; i + 4 <= size; i += 4) {
          for (int k = 0; k < 4; ++k) {
            partial[k] += column[i + k] * v[i + k];
            out[i + k] += column[i + k] * vj;
          }
        }
        for (; i < size; ++i) {
          partial[0] += column[i] * v[i];
          out[i] += column[i] * vj;
        }
        out[j] += (partial[0] + partial[1]) + (partial[2] + partial[3]);
      }
    }
  }
  for (int p = 0; p < n_; ++p) hx[order_[p]] = product_[p];
}

// (|H||x|)_i for one variable i: its row of H over its block.
template <typename Scalar>
Scalar QpCore<Scalar>::hessianMagnitude(int i, const Scalar* x) const {
  const int b = block_of_[i];
  const int pi = position_[i];
  Scalar sum = Scalar(0);
  for (int p = blockStart(b); p < block_end_[b]; ++p) sum += std::abs(hessianEntry(pi, p) * x[order_[p]]);
  return sum;
}

template <typename Scalar>
Scalar QpCore<Scalar>::rowDot(int k, const Scalar* v) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  if (rows_.col_stride == 1) return ConstVectorMap(row, n_).dot(ConstVectorMap(v, n_));
  Scalar sum = Scalar(0);
  for (int j = 0; j < n_; ++j) sum += row[j * rows_.col_stride] * v[j];
  return sum;
}

template <typename Scalar>
Scalar QpCore<Scalar>::rowMagnitude(int k, const Scalar* v) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  Scalar sum = Scalar(0);
  for (int j = 0; j < n_; ++j) sum += std::abs(row[j * rows_.col_stride] * v[j]);
  return sum;
}

template <typename Scalar>
void QpCore<Scalar>::rowAxpy(int k, Scalar weight, Scalar* out) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  if (rows_.col_stride == 1) {
    VectorMap(out, n_) += weight * ConstVectorMap(row, n_);
    return;
  }
  for (int j = 0; j < n_; ++j) out[j] += weight * row[j * rows_.col_stride];
}

template <typename Scalar>
void QpCore<Scalar>::rowMagnitudeAxpy(int k, Scalar weight, Scalar* out) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  for (int j = 0; j < n_; ++j) out[j] += weight * std::abs(row[j * rows_.col_stride]);
}

// out = A v for all m rows, as one matrix-vector product on the caller's
// storage: Aᵀ column-major when the rows are contiguous, A itself otherwise.
template <typename Scalar>
void QpCore<Scalar>::rowsTimes(const Scalar* v, Scalar* out) const {
  if (m_ == 0) return;
  using View = Eigen::Map<const MatrixX, 0, Eigen::OuterStride<>>;
  if (rows_.col_stride == 1) {
    VectorMap(out, m_).noalias() =
        View(rows_.data, n_, m_, Eigen::OuterStride<>(rows_.row_stride)).transpose() *
        ConstVectorMap(v, n_);
  } else if (rows_.row_stride == 1) {
    VectorMap(out, m_).noalias() =
        View(rows_.data, m_, n_, Eigen::OuterStride<>(rows_.col_stride)) * ConstVectorMap(v, n_);
  } else {
    for (int k = 0; k < m_; ++k) out[k] = rowDot(k, v);
  }
}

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
    if (!(lb_[i] <= ub_[i]) || !(lb_[i] < inf) || !(ub_[i] > -inf)) return refuse(QpStatus::InvalidInput);
  }
  for (int k = 0; k < m_; ++k) {
    if (!(la_[k] <= ua_[k]) || !(la_[k] < inf) || !(ua_[k] > -inf)) return refuse(QpStatus::InvalidInput);
  }
  if (!allFiniteSum(ConstVectorMap(f_, n_))) return refuse(QpStatus::InvalidInput);
  // A NaN or Inf in a row makes its norm NaN or Inf; so does a row whose norm
  // overflows, which the violation scaling could not use either.
  for (int k = 0; k < m_; ++k) {
    Scalar sum = Scalar(0);
    Scalar big = Scalar(0);
    const Scalar* row = rows_.data + k * rows_.row_stride;
    for (int j = 0; j < n_; ++j) big = std::max(big, std::abs(row[j * rows_.col_stride]));
    if (!(big < inf)) return refuse(QpStatus::InvalidInput);
    if (big > Scalar(0)) {
      for (int j = 0; j < n_; ++j) {
        const Scalar a = row[j * rows_.col_stride] / big;
        sum += a * a;
      }
    }
    row_norm_[k] = big * std::sqrt(sum);
    if (!(row_norm_[k] < inf)) return refuse(QpStatus::InvalidInput);
  }
  if (directions_ != nullptr) {
    for (int k = 0; k < m_; ++k) {
      if (!allFiniteSum(ConstVectorMap(directions_ + k * direction_stride_, n_))) {
        return refuse(QpStatus::InvalidInput);
      }
    }
  }
  iteration_limit_ = settings_.max_iterations > 0 ? settings_.max_iterations
                                                  : std::max(100, 5 * (n_ + max_m_));
  rebuild_limit_ = settings_.max_rebuilds > 0 ? settings_.max_rebuilds : std::max(10, n_);
  return finish(iterate());
}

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
  std::copy(x_unc_, x_unc_ + n_, x_);
  bool rows_need_product = false;
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    const Scalar weight = lambda_star_[i] * Scalar(ws_sign_[i]);
    if (c < n_) {
      const int b = block_of_[c];
      const int start = blockStart(b);
      const Scalar* column = inverseColumn(position_[c]);
      for (int p = start; p < block_end_[b]; ++p) x_[order_[p]] -= weight * column[p - start];
    } else if (directions_ != nullptr) {
      VectorMap(x_, n_) -= weight * ConstVectorMap(directions_ + (c - n_) * direction_stride_, n_);
    } else if (c - n_ < cached_ && have_direction_[c - n_]) {
      VectorMap(x_, n_) -= weight * ConstVectorMap(directions_cache_ + static_cast<long>(c - n_) * n_, n_);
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

// The constraint outside the working set (and not set aside) with the
// largest violation over its normal's length, past the primal allowance
// τp·(‖N‖ + |N|ᵀ|x|); under the smallest-index rule, the first one. Records A x.
template <typename Scalar>
bool QpCore<Scalar>::mostViolated(int& constraint, int& sign) {
  const Scalar tol = settings_.primal_tolerance;
  Scalar worst = Scalar(0);
  constraint = -1;
  auto consider = [&](int c, Scalar value, Scalar lower, Scalar upper) {
    if (active_[c] != 0 || aside_[c] != 0) return;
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
  for (int i = 0; i < n_; ++i) {
    if (!(x_[i] >= lb_[i] && x_[i] <= ub_[i])) consider(i, x_[i], lb_[i], ub_[i]);
  }
  if (m_ == 0) return constraint >= 0;
  rowsTimes(x_, row_value_);
  for (int k = 0; k < m_; ++k) consider(n_ + k, row_value_[k], la_[k], ua_[k]);
  return constraint >= 0;
}

// c (side `sign`) is dependent on the working set with weights p = direction_
// (g_c ≈ Σ p_i g_i, g = side·N) and no inequality can give way (every p_i ≤ 0).
// Then μ = (1, −p) is a dual ray: any feasible x has eᵀx ≤ Σμh for
// e = Σμ_i g_i, so the problem is infeasible when even the smallest eᵀx over
// the box lb ≤ x ≤ ub exceeds Σμh by more than the constraints' combined
// tolerance (QpStatus::Infeasible). Entries of e at rounding level
// (τd against Σ|μ_i||N_i|) count as zero; any other entry on a variable
// unbounded in that direction leaves nothing proven.
template <typename Scalar>
bool QpCore<Scalar>::provesInfeasible(int c, int sign) {
  const int q = ldl_.size();
  const Scalar tol = settings_.primal_tolerance;
  Scalar* residual = scratch_a_;  // e = Σ μ_i g_i
  Scalar* size = scratch_b_;      // Σ |μ_i||N_i|
  std::fill(residual, residual + n_, Scalar(0));
  std::fill(size, size + n_, Scalar(0));
  auto add = [&](int constraint, Scalar weight) {
    if (constraint < n_) {
      residual[constraint] += weight;
      size[constraint] += std::abs(weight);
    } else {
      rowAxpy(constraint - n_, weight, residual);
      rowMagnitudeAxpy(constraint - n_, std::abs(weight), size);
    }
  };
  add(c, Scalar(sign));
  Scalar gap = -Scalar(sign) * activeValue(c, sign);  // −Σμh
  Scalar allowance = tol * (normalNorm(c) + normalMagnitude(c, x_));
  for (int i = 0; i < q; ++i) {
    const int w = ws_constraint_[i];
    const Scalar mu = -direction_[i];
    add(w, mu * Scalar(ws_sign_[i]));
    gap -= mu * Scalar(ws_sign_[i]) * activeValue(w, ws_sign_[i]);
    allowance += std::abs(mu) * tol * (normalNorm(w) + normalMagnitude(w, x_));
  }
  // −min over the box of eᵀx = Σ_j max(−e_j lb_j, −e_j ub_j).
  for (int j = 0; j < n_; ++j) {
    const Scalar e = residual[j];
    if (!(std::abs(e) > settings_.dual_tolerance * size[j])) continue;
    const Scalar reach = e > Scalar(0) ? -e * lb_[j] : -e * ub_[j];
    allowance += reach;
  }
  return gap > allowance && std::isfinite(gap) && std::isfinite(allowance);
}

template <typename Scalar>
QpStatus QpCore<Scalar>::iterate() {
  multiplyByBlocks(f_, x_unc_);
  for (int i = 0; i < n_; ++i) x_unc_[i] = -x_unc_[i];
  f_scale_ = ConstVectorMap(f_, n_).cwiseAbs().maxCoeff();
  rowsTimes(x_unc_, row_unc_);
  ldl_.clear();
  candidate_of_ = -1;
  updates_since_rebuild_ = 0;
  degenerate_steps_ = 0;
  smallest_index_rule_ = false;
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
  int verifications = 0;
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
      if (!allFiniteSum(ConstVectorMap(lambda_, q))) return QpStatus::NumericalError;

      // 2. Dual feasibility, relative to the multipliers' scale. A negative
      //    inequality multiplier: step from λ* towards λ until the first one
      //    reaches zero, and drop it.
      Scalar scale = f_scale_;
      for (int i = 0; i < q; ++i) {
        scale = std::max(scale, std::abs(lambda_[i]) * normalNorm(ws_constraint_[i]));
      }
      int blocking = -1;
      Scalar step = Scalar(1);
      for (int i = 0; i < q; ++i) {
        const int c = ws_constraint_[i];
        if (isEquality(c) || !(lambda_[i] * normalNorm(c) < -dual_tol * scale)) continue;
        const Scalar r = std::max(Scalar(0), lambda_star_[i] / (lambda_star_[i] - lambda_[i]));
        if (blocking < 0 || r < step ||
            (smallest_index_rule_ && r == step && c < ws_constraint_[blocking])) {
          step = r;
          blocking = i;
        }
      }
      if (blocking >= 0) {
        if (!countIteration()) return QpStatus::IterationLimit;
        noteStep(step);
        for (int i = 0; i < q; ++i) lambda_star_[i] += step * (lambda_[i] - lambda_star_[i]);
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
      if (++verifications > 2 * n_ + 2) {
        return accuracy <= settings_.inaccurate_ratio ? QpStatus::Inaccurate
                                                      : QpStatus::NumericalError;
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
        if (!countIteration()) return QpStatus::IterationLimit;
        removeAt(wrong_sign_);
        continue;
      }
      if (!mostViolated(c, sign)) {
        return accuracy <= settings_.inaccurate_ratio ? QpStatus::Inaccurate
                                                      : QpStatus::NumericalError;
      }
    }
    if (!countIteration()) return QpStatus::IterationLimit;
    if (tryAdd(c, sign, Scalar(0))) continue;
    // A pivot that looks dependent may be rounding accumulated over many
    // updates of the factor: rebuild it from the Gram entries and retry.
    if (updates_since_rebuild_ > 0) {
      const QpStatus rebuilt = rebuild();
      if (rebuilt != QpStatus::Optimal) return rebuilt;
      if (tryAdd(c, sign, Scalar(0))) continue;
    }

    // 4. c depends on W: g_c = Σ p_i g_i. Raising λ_c by t while lowering λ_W
    //    by t·p keeps x and improves the dual by t times c's violation, so
    //    either a member of W reaches zero and leaves, or the dual is
    //    unbounded: a ray that proves the primal infeasible, if it checks out.
    for (int attempt = 0; attempt <= n_; ++attempt) {
      const int qq = ldl_.size();
      Scalar diagonal;
      gramColumn(c, sign, qq, diagonal);
      ldl_.solve(column_, direction_);
      int leaving = -1;
      Scalar t = Scalar(0);
      for (int i = 0; i < qq; ++i) {
        const int w = ws_constraint_[i];
        if (isEquality(w) || !(direction_[i] > Scalar(0))) continue;
        const Scalar r = lambda_star_[i] / direction_[i];
        if (leaving < 0 || r < t || (smallest_index_rule_ && r == t && w < ws_constraint_[leaving])) {
          t = r;
          leaving = i;
        }
      }
      if (leaving < 0) {
        if (provesInfeasible(c, sign)) return QpStatus::Infeasible;
        // Not proven: c may be independent after all, only nearly parallel
        // (in the H⁻¹ metric) to the working set. A stale factor is rebuilt
        // and the iteration repeated; otherwise c joins with any pivot above
        // rounding, or is set aside for this solve (the verification still
        // judges it) while the other constraints are looked at.
        if (updates_since_rebuild_ > 0) {
          const QpStatus rebuilt = rebuild();
          if (rebuilt != QpStatus::Optimal) return rebuilt;
        } else if (!tryAdd(c, sign, Scalar(0), true)) {
          aside_[c] = 1;
        }
        break;
      }
      t = std::max(t, Scalar(0));
      noteStep(t);
      for (int i = 0; i < qq; ++i) lambda_star_[i] -= t * direction_[i];
      removeAt(leaving);
      if (!countIteration()) return QpStatus::IterationLimit;
      if (tryAdd(c, sign, t)) break;
    }
  }
}

// y from λ* (y = side·λ*), and every bound of the working set exactly at its
// side. A multiplier within n·ε·Y of zero is zero, Y the largest |y_c|‖N_c‖∞
// among the constraints coupled to it: that is the rounding level of the
// Gram solve, which mixes the multipliers of constraints that share a block
// of H, directly or through a chain (group_: union-find over the blocks).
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
  // (−1: none), its blocks joined into one group.
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_[i];
    int first = -1;
    Scalar height = Scalar(1);
    if (c < n_) {
      first = block_of_[c];
    } else {
      height = Scalar(0);
      const Scalar* row = rows_.data + (c - n_) * rows_.row_stride;
      for (int j = 0; j < n_; ++j) {
        const Scalar a = std::abs(row[j * rows_.col_stride]);
        if (a == Scalar(0)) continue;
        height = std::max(height, a);
        const int b = root(block_of_[j]);
        if (first < 0) {
          first = b;
        } else if (b != root(first)) {
          group_[b] = root(first);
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
      x_[c] = activeValue(c, ws_sign_[i]);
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
    for (int i = 0; i < n_; ++i) size[i] = candidate_[i] = std::abs(r[i]);
    info_.objective = Scalar(0.5) * ConstVectorMap(x_, n_).dot(ConstVectorMap(r, n_)) +
                      ConstVectorMap(f_, n_).dot(ConstVectorMap(x_, n_));
    for (int i = 0; i < n_; ++i) {
      r[i] += f_[i] + bound_mult_[i];
      size[i] += std::abs(f_[i]) + std::abs(bound_mult_[i]);
    }
    for (int k = 0; k < m_; ++k) {
      if (row_mult_[k] == Scalar(0)) continue;
      rowAxpy(k, row_mult_[k], r);
      rowMagnitudeAxpy(k, std::abs(row_mult_[k]), size);
    }
    // Stationarity entry by entry against its own terms' magnitude (the
    // componentwise backward error); a wrong-signed multiplier against the
    // entries its normal touches.
    const Scalar dual_tol = settings_.dual_tolerance;
    for (int i = 0; i < n_; ++i) {
      if (std::abs(r[i]) > dual_tol * size[i]) size[i] += hessianMagnitude(i, x_) - candidate_[i];
    }
    Scalar worst = Scalar(0);
    for (int i = 0; i < n_; ++i) worst = std::max(worst, ratio(std::abs(r[i]), dual_tol * size[i]));
    info_.dual_residual = ConstVectorMap(r, n_).cwiseAbs().maxCoeff();
    wrong_sign_ = -1;
    Scalar worst_sign = Scalar(0);
    for (int i = 0; i < q; ++i) {
      const int c = ws_constraint_[i];
      if (isEquality(c) || !(lambda_star_[i] < Scalar(0))) continue;
      const Scalar wrong = -lambda_star_[i];
      Scalar measured = Scalar(0);
      if (c < n_) {
        measured = ratio(wrong, dual_tol * size[c]);
      } else {
        const Scalar* row = rows_.data + (c - n_) * rows_.row_stride;
        for (int j = 0; j < n_; ++j) {
          const Scalar a = std::abs(row[j * rows_.col_stride]);
          if (a > Scalar(0)) measured = std::max(measured, ratio(wrong * a, dual_tol * size[j]));
        }
      }
      if (measured > worst_sign) {
        worst_sign = measured;
        if (measured > Scalar(1)) wrong_sign_ = i;
      }
    }
    worst = std::max(worst, worst_sign);
    // Primal: violation, or for a held side the distance to it.
    const Scalar tol = settings_.primal_tolerance;
    Scalar violation = Scalar(0);
    auto check = [&](int c, Scalar value, Scalar lower, Scalar upper) {
      const int held = active_[c];
      Scalar excess = std::max({lower - value, value - upper, Scalar(0)});
      if (held != 0) excess = std::abs(value - activeValue(c, held));
      if (!(excess == Scalar(0))) {  // NaN continues too
        violation = std::max(violation, excess);
        worst = std::max(worst, ratio(excess, tol * (normalNorm(c) + normalMagnitude(c, x_))));
      }
    };
    for (int i = 0; i < n_; ++i) check(i, x_[i], lb_[i], ub_[i]);
    rowsTimes(x_, row_value_);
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
  const bool finite_answer = allFiniteSum(ConstVectorMap(x_, n_)) &&
                             allFiniteSum(ConstVectorMap(bound_mult_, n_)) &&
                             allFiniteSum(ConstVectorMap(row_mult_, max_m_));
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

}  // namespace mpc::detail
