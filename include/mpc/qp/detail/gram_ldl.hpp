// LDLᵀ factor of the active set's Gram matrix G = A_W H⁻¹ A_Wᵀ, grown by one
// row when a constraint joins the active set and downdated when one leaves.
#pragma once

#include <Eigen/Core>

#include <new>

namespace mpc::detail {

/// G = L D Lᵀ with L unit lower triangular, for q ≤ capacity active
/// constraints, on storage its owner provides (QpCore's views). Appending
/// costs O(q²), removing position k costs O((q−k)²), solving costs O(q²);
/// nothing allocates.
template <typename Scalar>
class GramLdl {
 public:
  using Vector = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  using Factor = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;

  GramLdl() = default;
  GramLdl(const GramLdl&) = default;  // views still point at the source: bind() follows
  GramLdl& operator=(const GramLdl&) = delete;  // would copy through the views; see assign()

  /// Points the factor at capacity×capacity storage and the pivots and the
  /// scratch at capacity-long vectors.
  template <typename FactorStorage, typename VectorStorage>
  void bind(FactorStorage& factor, VectorStorage& pivots, VectorStorage& work) {
    new (&l_) Factor(factor.data(), factor.rows(), factor.cols());
    new (&d_) Vector(pivots.data(), pivots.size());
    new (&work_) Vector(work.data(), work.size());
  }
  /// Takes the size and pending pivot of `other`, whose storage the caller copies.
  void assign(const GramLdl& other) {
    pending_pivot_ = other.pending_pivot_;
    size_ = other.size_;
  }

  int size() const { return size_; }
  void clear() { size_ = 0; }

  /// Tentatively appends a constraint with Gram column `g` (its products with
  /// the q current ones, in order) and diagonal `g_cc`. Returns the new pivot
  /// d = g_cc − gᵀG⁻¹g, the squared distance of the constraint from the span of
  /// the current ones. The row is kept only if `commit()` follows.
  Scalar tryAppend(const Vector& g, Scalar g_cc) {
    const int q = size_;
    // Forward substitution L y = g; then l = D⁻¹ y and d = g_cc − lᵀ y.
    Scalar pivot = g_cc;
    for (int i = 0; i < q; ++i) {
      Scalar y = g(i);
      for (int j = 0; j < i; ++j) y -= l_(i, j) * work_(j);
      work_(i) = y;
    }
    for (int i = 0; i < q; ++i) {
      const Scalar li = work_(i) / d_(i);
      l_(q, i) = li;
      pivot -= li * work_(i);
    }
    pending_pivot_ = pivot;
    return pivot;
  }

  /// Keeps the row prepared by the last `tryAppend()`.
  void commit() {
    d_(size_) = pending_pivot_;
    l_(size_, size_) = Scalar(1);
    ++size_;
  }

  /// Removes position k, keeping L D Lᵀ equal to G with row and column k
  /// deleted: rows below k move up and the trailing block absorbs the rank-one
  /// term d_k l lᵀ that column k carried (a positive LDLᵀ update, stable).
  void remove(int k) {
    const int q = size_;
    Scalar alpha = d_(k);
    for (int i = k + 1; i < q; ++i) work_(i) = l_(i, k);
    // Shift rows k+1… up and columns k+1… left.
    for (int i = k + 1; i < q; ++i) {
      for (int j = 0; j < k; ++j) l_(i - 1, j) = l_(i, j);
      for (int j = k + 1; j <= i; ++j) l_(i - 1, j - 1) = l_(i, j);
      d_(i - 1) = d_(i);
      work_(i - 1) = work_(i);
    }
    --size_;
    // Rank-one update of the trailing block (rows/cols k … q−2).
    for (int j = k; j < size_; ++j) {
      const Scalar p = work_(j);
      const Scalar d_new = d_(j) + alpha * p * p;
      const Scalar beta = p * alpha / d_new;
      alpha = d_(j) * alpha / d_new;
      d_(j) = d_new;
      for (int r = j + 1; r < size_; ++r) {
        work_(r) -= p * l_(r, j);
        l_(r, j) += beta * work_(r);
      }
    }
  }

  /// Solves G x = b for the first q entries (b and x may alias).
  void solve(const Vector& b, Vector& x) const {
    const int q = size_;
    // Forward by columns (contiguous in l_), backward by dot products.
    if (&x != &b) x.head(q) = b.head(q);
    for (int j = 0; j < q; ++j) {
      const Scalar xj = x(j);
      for (int i = j + 1; i < q; ++i) x(i) -= l_(i, j) * xj;
    }
    for (int i = 0; i < q; ++i) x(i) /= d_(i);
    for (int i = q - 1; i >= 0; --i) {
      Scalar y = x(i);
      for (int j = i + 1; j < q; ++j) y -= l_(j, i) * x(j);
      x(i) = y;
    }
  }

 private:
  Factor l_{nullptr, 0, 0};  ///< q×q unit lower factor (top-left block)
  Vector d_{nullptr, 0};     ///< q pivots, all positive
  Vector work_{nullptr, 0};  ///< scratch: forward solve, update vector
  Scalar pending_pivot_ = Scalar(0);
  int size_ = 0;
};

}  // namespace mpc::detail
