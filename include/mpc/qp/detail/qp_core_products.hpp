// QpCore products: H⁻¹v and Hx block by block, and the row kernels.
// Member definitions of mpc::detail::QpCore, included at the end of
// <mpc/qp/detail/qp_core.hpp>.
#pragma once

#include <mpc/qp/detail/qp_core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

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
  // Interleaved blocks are read and written where they are; any other
  // layout is gathered into block order and scattered back.
  if (state_.block_step > 0) {
    productOverBlocks(v, out, inverse, state_.block_step,
                      [&](int block) { return order_[blockStart(block)]; });
    return;
  }
  for (int p = 0; p < n_; ++p) gathered_[p] = v[order_[p]];
  productOverBlocks(gathered_, product_, inverse, 1, [&](int block) { return blockStart(block); });
  for (int p = 0; p < n_; ++p) out[order_[p]] = product_[p];
}

// The block products of multiplyByBlocks on vectors whose block b starts at
// index first(b) and steps `step` from one variable to the next.
template <typename Scalar>
template <typename First>
void QpCore<Scalar>::productOverBlocks(const Scalar* v, Scalar* out, bool inverse,
                                       Eigen::Index step, First first) {
  for (int b = 0; b < state_.num_blocks; ++b) {
    if (has_earlier_twin_[b]) continue;  // done with the first of its group
    const int size = block_end_[b] - blockStart(b);
    const Scalar* shared = inverse ? hinv_ + inverse_block_[b] : hessian_ + hessian_block_[b];
    if (size == 1) {
      for (int member = b; member >= 0; member = next_twin_[member]) {
        const int j = first(member);
        out[j] = shared[0] * v[j];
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
        const int at = first(member);
        rhs[count] = v + at;
        result[count] = out + at;
        int length = size;  // trailing zeros of this block's part of v
        while (length > used && v[at + (length - 1) * step] == Scalar(0)) --length;
        used = std::max(used, length);
      }
      if (count == 1) {
        sharedBlockProduct<1>(shared, size, size, used, rhs, result, step);
      } else if (count == 2) {
        sharedBlockProduct<2>(shared, size, size, used, rhs, result, step);
      } else {
        sharedBlockProduct<3>(shared, size, size, used, rhs, result, step);
      }
    }
  }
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
  for (int p = blockStart(b); p < block_end_[b]; ++p)
    sum += std::abs(hessianEntry(pi, p) * x[order_[p]]);
  return sum;
}

// The row kernels read row k up to its last non-zero (row_end_): an
// obstacle row at sample i touches only the inputs before i.
template <typename Scalar>
Scalar QpCore<Scalar>::rowDot(int k, const Scalar* v) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  const int end = row_end_[k];
  if (rows_.col_stride == 1) return dotProduct(row, v, end);
  Scalar sum = Scalar(0);
  for (int j = 0; j < end; ++j) sum += row[j * rows_.col_stride] * v[j];
  return sum;
}

// Copies of one hyperplane, as duplicated or rescaled rows and rows along a
// bound are: |cos| of their normals' angle within √ε of 1. Entries are
// divided by the norms first, so that no product overflows.
template <typename Scalar>
bool QpCore<Scalar>::parallel(int a, int b) const {
  if (a < n_ && b < n_) return false;  // two bounds are on two variables
  const auto entry = [&](int k, int j) {
    return rows_.data[k * rows_.row_stride + j * rows_.col_stride];
  };
  Scalar cosine = Scalar(0);
  if (a < n_ || b < n_) {
    const int bound = a < n_ ? a : b;
    const int k = (a < n_ ? b : a) - n_;
    if (bound < row_end_[k]) cosine = entry(k, bound) / row_norm_[k];
  } else {
    const int k = a - n_;
    const int l = b - n_;
    const int end = std::min(row_end_[k], row_end_[l]);
    for (int j = 0; j < end; ++j)
      cosine += (entry(k, j) / row_norm_[k]) * (entry(l, j) / row_norm_[l]);
  }
  return std::abs(cosine) >= Scalar(1) - std::sqrt(std::numeric_limits<Scalar>::epsilon());
}

template <typename Scalar>
Scalar QpCore<Scalar>::rowMagnitude(int k, const Scalar* v) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  Scalar sum = Scalar(0);
  for (int j = 0; j < row_end_[k]; ++j) sum += std::abs(row[j * rows_.col_stride] * v[j]);
  return sum;
}

template <typename Scalar>
void QpCore<Scalar>::rowAxpy(int k, Scalar weight, Scalar* out) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  const int end = row_end_[k];
  if (rows_.col_stride == 1) {
    addScaled<false>(weight, row, end, out);
    return;
  }
  for (int j = 0; j < end; ++j) out[j] += weight * row[j * rows_.col_stride];
}

template <typename Scalar>
void QpCore<Scalar>::rowMagnitudeAxpy(int k, Scalar weight, Scalar* out) const {
  const Scalar* row = rows_.data + k * rows_.row_stride;
  const int end = row_end_[k];
  if (rows_.col_stride == 1) {
    addScaled<true>(weight, row, end, out);
    return;
  }
  for (int j = 0; j < end; ++j) out[j] += weight * std::abs(row[j * rows_.col_stride]);
}

// out = A v for all m rows: each row over its non-zeros when the rows are
// contiguous, one matrix-vector product on the caller's storage when A is
// column-major (a row is then strided; the product reads A's columns).
template <typename Scalar>
void QpCore<Scalar>::rowsTimes(const Scalar* v, Scalar* out) const {
  if (m_ > 0 && rows_.row_stride == 1 && rows_.col_stride != 1) {
    using View = Eigen::Map<const MatrixX, 0, Eigen::OuterStride<>>;
    VectorMap(out, m_).noalias() =
        View(rows_.data, m_, n_, Eigen::OuterStride<>(rows_.col_stride)) * ConstVectorMap(v, n_);
    return;
  }
  for (int k = 0; k < m_; ++k) out[k] = rowDot(k, v);
}

}  // namespace mpc::detail
