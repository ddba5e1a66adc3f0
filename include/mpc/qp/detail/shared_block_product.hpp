// out_r = B g_r for one to three vectors g_r that share one square block B:
// the H⁻¹ blocks of the MPC's x, y and z axes are equal when the weights are,
// and x₀ = −H⁻¹f then multiplies one block by three vectors.
#pragma once

#include <mpc/qp/detail/vector_kernels.hpp>

#include <Eigen/Core>

namespace mpc::detail {

#ifdef EIGEN_VECTORIZE
// Rows [first_row, …) of every product in panels of `Rows`: each panel of B
// is loaded once for all `Count` vectors, which is what makes this faster than
// `Count` mat-vecs (those are bound by loading B). Returns the first row left.
template <int Rows, int Count, typename Scalar>
Eigen::Index sharedPanels(const Scalar* block, Eigen::Index stride, Eigen::Index size,
                          Eigen::Index cols, Eigen::Index first_row, const Scalar* const* rhs,
                          Scalar* const* out, Eigen::Index step) {
  using Panel = Eigen::Matrix<Scalar, Rows, 1>;
  Eigen::Index p = first_row;
  for (; p + Rows <= size; p += Rows) {
    Panel sum[Count];
    for (int r = 0; r < Count; ++r) sum[r].setZero();
    for (Eigen::Index j = 0; j < cols; ++j) {
      const Panel column = Eigen::Map<const Panel>(block + j * stride + p);
      for (int r = 0; r < Count; ++r) sum[r] += column * rhs[r][j * step];
    }
    for (int r = 0; r < Count; ++r) {
      Eigen::Map<Panel, 0, Eigen::InnerStride<>>(out[r] + p * step, Eigen::InnerStride<>(step)) =
          sum[r];
    }
  }
  return p;
}
#else
// Without SIMD registers (a Cortex-M's FPU): panels of `Rows` rows whose
// Rows·Count sums stay in floating-point registers (16 of the FPU's 32 at
// most), where Eigen's wider panels spill every sum to memory at every column.
template <int Rows, int Count, typename Scalar>
Eigen::Index sharedPanels(const Scalar* block, Eigen::Index stride, Eigen::Index size,
                          Eigen::Index cols, Eigen::Index first_row, const Scalar* const* rhs,
                          Scalar* const* out, Eigen::Index step) {
  Eigen::Index p = first_row;
  for (; p + Rows <= size; p += Rows) {
    Scalar sum[Count][Rows] = {};
    const Scalar* column = block + p;
    for (Eigen::Index j = 0; j < cols; ++j, column += stride) {
      Scalar b[Rows];
#pragma GCC unroll 8
      for (int i = 0; i < Rows; ++i) b[i] = column[i];
#pragma GCC unroll 3
      for (int r = 0; r < Count; ++r) {
        const Scalar g = rhs[r][j * step];
#pragma GCC unroll 8
        for (int i = 0; i < Rows; ++i) sum[r][i] = mulAdd(b[i], g, sum[r][i]);
      }
    }
#pragma GCC unroll 3
    for (int r = 0; r < Count; ++r) {
#pragma GCC unroll 8
      for (int i = 0; i < Rows; ++i) out[r][(p + i) * step] = sum[r][i];
    }
  }
  return p;
}
#endif

/// out[r][i·step] = Σ_j B(i, j) · rhs[r][j·step] for i < size, r < Count (1
/// to 3): B the size×size block at `block` with column stride `stride`, each
/// vector's entries `step` apart (1: contiguous; the MPC's x, y and z inputs
/// interleaved: 3), rhs[r][j·step] = 0 for j ≥ cols (only B's first `cols`
/// columns are read). No aliasing.
template <int Count, typename Scalar>
void sharedBlockProduct(const Scalar* block, Eigen::Index stride, Eigen::Index size,
                        Eigen::Index cols, const Scalar* const* rhs, Scalar* const* out,
                        Eigen::Index step = 1) {
#ifdef EIGEN_VECTORIZE
  if constexpr (Count == 1) {
    using BlockView = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>, 0,
                                 Eigen::OuterStride<>>;
    using Strided = Eigen::InnerStride<>;
    Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>, 0, Strided> result(out[0], size,
                                                                            Strided(step));
    if (cols == 0) {
      result.setZero();  // Eigen is not given empty products (see the tests' UBSan note)
    } else {
      result.noalias() = BlockView(block, size, cols, Eigen::OuterStride<>(stride)) *
                         Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>, 0, Strided>(
                             rhs[0], cols, Strided(step));
    }
    return;
  }
  // Panels of 32, 8 and 4 rows: the MPC's blocks (N rows) leave at most
  // three rows to the scalar loop.
  Eigen::Index p = sharedPanels<32, Count>(block, stride, size, cols, 0, rhs, out, step);
  p = sharedPanels<8, Count>(block, stride, size, cols, p, rhs, out, step);
  p = sharedPanels<4, Count>(block, stride, size, cols, p, rhs, out, step);
#else
  // Three vectors: panels of five rows (15 sums) when they tile the block,
  // else of four; fewer vectors: eight.
  Eigen::Index p = 0;
  if (Count == 3 && size % 5 == 0) {
    p = sharedPanels<5, Count>(block, stride, size, cols, 0, rhs, out, step);
  } else {
    p = sharedPanels<(Count == 3 ? 4 : 8), Count>(block, stride, size, cols, 0, rhs, out, step);
  }
  p = sharedPanels<2, Count>(block, stride, size, cols, p, rhs, out, step);
#endif
  for (; p < size; ++p) {
    Scalar sum[Count] = {};
    for (Eigen::Index j = 0; j < cols; ++j) {
#ifdef EIGEN_VECTORIZE
      for (int r = 0; r < Count; ++r) sum[r] += block[j * stride + p] * rhs[r][j * step];
#else
      for (int r = 0; r < Count; ++r) {
        sum[r] = mulAdd(block[j * stride + p], rhs[r][j * step], sum[r]);
      }
#endif
    }
    for (int r = 0; r < Count; ++r) out[r][p * step] = sum[r];
  }
}

}  // namespace mpc::detail
