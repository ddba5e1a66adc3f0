// Small dense kernels for set-up code: products, Cholesky, SPD inverse.
// Plain loops on purpose: set-up runs once, and Eigen's blocked GEMM/TRSM
// kernels cost seconds of compile time for every size and storage variant
// they are instantiated for, which the step path never needs.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace mpc::detail {

/// out = a·b. `out` must already have the right size and must not alias a or b.
template <typename DerivedA, typename DerivedB, typename DerivedOut>
void multiply(const Eigen::MatrixBase<DerivedA>& a, const Eigen::MatrixBase<DerivedB>& b,
              const Eigen::MatrixBase<DerivedOut>& out_) {
  auto& out = const_cast<Eigen::MatrixBase<DerivedOut>&>(out_);
  using Scalar = typename DerivedOut::Scalar;
  for (Eigen::Index j = 0; j < b.cols(); ++j) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) out(i, j) = Scalar(0);
    for (Eigen::Index k = 0; k < a.cols(); ++k) {
      const Scalar bkj = b(k, j);
      if (bkj == Scalar(0)) continue;
      for (Eigen::Index i = 0; i < a.rows(); ++i) out(i, j) += a(i, k) * bkj;
    }
  }
}

/// Overwrites the lower triangle of the symmetric matrix `a` with L, a = L Lᵀ
/// (upper triangle left as it was). Returns false at the first pivot that is
/// not positive (or not finite): a is not positive definite.
template <typename Derived>
bool choleskyInPlace(Eigen::MatrixBase<Derived>& a) {
  using Scalar = typename Derived::Scalar;
  const Eigen::Index n = a.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    Scalar d = a(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= a(j, k) * a(j, k);
    if (!(d > Scalar(0)) || !std::isfinite(d)) return false;
    const Scalar l_jj = std::sqrt(d);
    a(j, j) = l_jj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      Scalar s = a(i, j);
      for (Eigen::Index k = 0; k < j; ++k) s -= a(i, k) * a(j, k);
      a(i, j) = s / l_jj;
    }
  }
  return true;
}

/// Given L (lower triangle of `l`) with H = L Lᵀ, writes H⁻¹ = L⁻ᵀL⁻¹ into
/// `out` (full, symmetric). `work` is n×n scratch; none of them may alias.
template <typename DerivedL, typename DerivedOut, typename DerivedWork>
void choleskyInverse(const Eigen::MatrixBase<DerivedL>& l, Eigen::MatrixBase<DerivedOut>& out,
                     Eigen::MatrixBase<DerivedWork>& work) {
  using Scalar = typename DerivedOut::Scalar;
  const Eigen::Index n = l.rows();
  // work = L⁻¹ (lower triangular), column by column by forward substitution.
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < j; ++i) work(i, j) = Scalar(0);
    work(j, j) = Scalar(1) / l(j, j);
    for (Eigen::Index i = j + 1; i < n; ++i) {
      Scalar s = Scalar(0);
      for (Eigen::Index k = j; k < i; ++k) s -= l(i, k) * work(k, j);
      work(i, j) = s / l(i, i);
    }
  }
  // out = (L⁻¹)ᵀ L⁻¹: entry (i, j) sums over k ≥ max(i, j).
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i <= j; ++i) {
      Scalar s = Scalar(0);
      for (Eigen::Index k = j; k < n; ++k) s += work(k, i) * work(k, j);
      out(i, j) = s;
      out(j, i) = s;
    }
  }
}

}  // namespace mpc::detail
