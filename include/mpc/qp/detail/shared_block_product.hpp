// out_r = B g_r for two or three vectors g_r that share one square block B:
// the H⁻¹ blocks of the MPC's x, y and z axes are equal when the weights are,
// and x₀ = −H⁻¹f then multiplies one block by three vectors.
#pragma once

#include <Eigen/Core>

namespace mpc::detail {

// Rows [first_row, …) of every product in panels of `Rows`: each panel of B
// is loaded once for all `Count` vectors, which is what makes this faster than
// `Count` mat-vecs (those are bound by loading B). Returns the first row left.
template <int Rows, int Count, typename Scalar>
Eigen::Index sharedPanels(const Scalar* block, Eigen::Index stride, Eigen::Index size,
                          Eigen::Index cols, Eigen::Index first_row, const Scalar* const* rhs,
                          Scalar* const* out) {
  using Panel = Eigen::Matrix<Scalar, Rows, 1>;
  Eigen::Index p = first_row;
  for (; p + Rows <= size; p += Rows) {
    Panel sum[Count];
    for (int r = 0; r < Count; ++r) sum[r].setZero();
    for (Eigen::Index j = 0; j < cols; ++j) {
      const Panel column = Eigen::Map<const Panel>(block + j * stride + p);
      for (int r = 0; r < Count; ++r) sum[r] += column * rhs[r][j];
    }
    for (int r = 0; r < Count; ++r) Eigen::Map<Panel>(out[r] + p) = sum[r];
  }
  return p;
}

/// out[r][0 … size) = B · rhs[r][0 … size) for r < Count (2 or 3), B the
/// size×size block at `block` with column stride `stride`, when rhs[r][j] = 0
/// for j ≥ cols (only B's first `cols` columns are read). No aliasing.
template <int Count, typename Scalar>
void sharedBlockProduct(const Scalar* block, Eigen::Index stride, Eigen::Index size,
                        Eigen::Index cols, const Scalar* const* rhs, Scalar* const* out) {
  Eigen::Index p = sharedPanels<32, Count>(block, stride, size, cols, 0, rhs, out);
  p = sharedPanels<8, Count>(block, stride, size, cols, p, rhs, out);
  for (; p < size; ++p) {
    Scalar sum[Count] = {};
    for (Eigen::Index j = 0; j < cols; ++j) {
      for (int r = 0; r < Count; ++r) sum[r] += block[j * stride + p] * rhs[r][j];
    }
    for (int r = 0; r < Count; ++r) out[r][p] = sum[r];
  }
}

}  // namespace mpc::detail
