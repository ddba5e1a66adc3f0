// LDLᵀ factor of the active set's Gram matrix G = N_W H⁻¹ N_Wᵀ, grown by one
// row when a constraint joins the active set and downdated when one leaves.
#pragma once

#include <mpc/qp/detail/vector_kernels.hpp>

#include <cmath>

namespace mpc::detail {

/// Number of scalars the strictly lower part of a q×q unit lower factor
/// takes when packed by rows: row i holds L(i, 0 … i−1) at offset i(i−1)/2.
constexpr long packedLowerSize(long q) { return q * (q - 1) / 2; }

/// G = L D Lᵀ with L unit lower triangular, for q ≤ capacity constraints, on
/// storage its owner provides: L packed by rows (packedLowerSize(capacity)),
/// D and a scratch vector (capacity each); the size lives with the owner too,
/// so that the owner's state copies as plain data. Appending costs O(q²),
/// removing position k costs O((q−k)²), solving costs O(q²); nothing
/// allocates.
template <typename Scalar>
class GramLdl {
 public:
  GramLdl(Scalar* lower, Scalar* pivots, Scalar* work, int& size, Scalar& pending)
      : l_(lower), d_(pivots), work_(work), size_(size), pending_(pending) {}

  int size() const { return size_; }
  void clear() { size_ = 0; }
  Scalar pivot(int i) const { return d_[i]; }

  /// Tentatively appends a constraint with Gram column `g` (its products with
  /// the q current ones, in order) and diagonal `g_cc`. Returns the new pivot
  /// d = g_cc − gᵀG⁻¹g, the squared distance of the constraint from the span of
  /// the current ones. The row is kept only if `commit()` follows.
  Scalar tryAppend(const Scalar* g, Scalar g_cc) {
    const int q = size_;
    // Forward substitution L y = g by rows; then l = D⁻¹ y and d = g_cc − lᵀ y.
    for (int i = 0; i < q; ++i) work_[i] = minusRowTimes(g[i], i, work_);
    Scalar* new_row = l_ + packedLowerSize(q);
    Scalar pivot = g_cc;
    for (int i = 0; i < q; ++i) {
      const Scalar li = work_[i] / d_[i];
      new_row[i] = li;
      pivot -= li * work_[i];
    }
    pending_ = pivot;
    return pivot;
  }

  /// Keeps the row prepared by the last `tryAppend()`.
  void commit() {
    d_[size_] = pending_;
    ++size_;
  }

  /// Removes position k, keeping L D Lᵀ equal to G with row and column k
  /// deleted: rows below k move up and the trailing block absorbs the rank-one
  /// term d_k l lᵀ that column k carried (a positive LDLᵀ update, stable).
  void remove(int k) {
    const int q = size_;
    Scalar alpha = d_[k];
    // Row i > k moves to i − 1 without its entry k. Its new place ends where
    // its old one starts, so moving in ascending order overwrites nothing
    // still to be read.
    for (int i = k + 1; i < q; ++i) {
      const Scalar* from = l_ + packedLowerSize(i);
      Scalar* to = l_ + packedLowerSize(i - 1);
      work_[i - 1] = from[k];
      for (int j = 0; j < k; ++j) to[j] = from[j];
      for (int j = k + 1; j < i; ++j) to[j - 1] = from[j];
      d_[i - 1] = d_[i];
    }
    --size_;
    // Rank-one update of the trailing block (rows/cols k … q−2).
    for (int j = k; j < size_; ++j) {
      const Scalar p = work_[j];
      const Scalar d_new = d_[j] + alpha * p * p;
      const Scalar beta = p * alpha / d_new;
      alpha = d_[j] * alpha / d_new;
      d_[j] = d_new;
      for (int r = j + 1; r < size_; ++r) {
        Scalar& l_rj = l_[packedLowerSize(r) + j];
        work_[r] -= p * l_rj;
        l_rj += beta * work_[r];
      }
    }
  }

  /// Solves G x = b for the first q entries (b and x may alias).
  void solve(const Scalar* b, Scalar* x) const {
    const int q = size_;
    // Forward by rows (contiguous), backward by rows as updates.
    for (int i = 0; i < q; ++i) x[i] = minusRowTimes(b[i], i, x);
    for (int i = 0; i < q; ++i) x[i] /= d_[i];
    for (int i = q - 1; i > 0; --i) {
      const Scalar* row = l_ + packedLowerSize(i);
      const Scalar xi = x[i];
      for (int j = 0; j < i; ++j) x[j] -= row[j] * xi;  // independent: vectorised as it is
    }
  }

 private:
  // y − Σ_j L(i, j) v_j over j < i. With SIMD, a row of 16 or more is one
  // dot product: it sums independent products, where a running difference
  // waits on each subtraction in turn (at q ≈ 100, most of a solve). Shorter
  // rows, and every row without SIMD (a Cortex-M, whose working sets are
  // short), stay a plain loop, which a call would not beat.
  Scalar minusRowTimes(Scalar y, int i, const Scalar* v) const {
    const Scalar* row = l_ + packedLowerSize(i);
#ifdef EIGEN_VECTORIZE
    if (i >= 16) return y - dotProduct(row, v, i);
#endif
    for (int j = 0; j < i; ++j) y -= row[j] * v[j];
    return y;
  }

  Scalar* l_;
  Scalar* d_;
  Scalar* work_;
  int& size_;
  Scalar& pending_;
};

}  // namespace mpc::detail
