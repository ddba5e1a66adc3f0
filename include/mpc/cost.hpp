// The three-term cost of the paper (eq. 11) in the condensed variables:
// J = (Ŷ−Y_d)ᵀQ(Ŷ−Y_d) + ÛᵀRÛ + ΔÛᵀSΔÛ = ½ÛᵀHÛ + fᵀÛ + const.
#pragma once

#include <mpc/detail/dense.hpp>
#include <mpc/detail/storage.hpp>
#include <mpc/prediction.hpp>

namespace mpc {

/// H and the linear maps that give f from what changes each step:
///
///     H = 2 (ΦᵀQΦ + R + DᵀSD)                        (Φ = C'B', constant)
///     f = F_x x̄₀ + F_r Y_d + F_u u_prev
///       = 2ΦᵀQ(C'A'x̄₀ − Y_d) − 2DᵀS d₀,   d₀ = (u_prev, 0, …, 0)
///
/// with D the block first difference (ΔÛ = DÛ − d₀: Δû₀ = û₀ − u_prev,
/// Δûᵢ = ûᵢ − ûᵢ₋₁). docs/design.md §2 derives it.
template <typename Scalar, int N>
struct QuadraticCost {
  static constexpr int num_inputs = input_size * N;
  detail::Matrix<Scalar, num_inputs, num_inputs> hessian;                       ///< H, 3N×3N
  detail::Matrix<Scalar, num_inputs, state_size> gradient_from_state;           ///< F_x, 3N×6
  detail::Matrix<Scalar, num_inputs, num_inputs> gradient_from_reference;       ///< F_r, 3N×3N
  detail::Matrix<Scalar, num_inputs, input_size> gradient_from_previous_input;  ///< F_u, 3N×3

  void allocate() {
    detail::allocate(hessian, num_inputs, num_inputs);
    detail::allocate(gradient_from_state, num_inputs, state_size);
    detail::allocate(gradient_from_reference, num_inputs, num_inputs);
    detail::allocate(gradient_from_previous_input, num_inputs, input_size);
  }
};

namespace detail {
/// The cost maps of eq. 11 from Φ = C'B' (3N×3N) and C'A' (3N×6) and full
/// weights, into outputs already sized: H, F_x, F_r, F_u (QuadraticCost).
/// Set-up code: allocates temporaries.
template <typename Scalar, typename Phi, typename Free, typename DerivedQ, typename DerivedR,
          typename DerivedS, typename H, typename Fx, typename Fr, typename Fu>
void condensedCost(const Phi& phi, const Free& free_positions, const Eigen::MatrixBase<DerivedQ>& q,
                   const Eigen::MatrixBase<DerivedR>& r, const Eigen::MatrixBase<DerivedS>& s,
                   H& hessian, Fx& from_state, Fr& from_reference, Fu& from_previous_input) {
  using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Index n = phi.cols();
  // D: identity on the diagonal blocks, −I below them.
  Dense d = Dense::Identity(n, n);
  for (Eigen::Index i = input_size; i < n; ++i) d(i, i - input_size) = Scalar(-1);
  const Dense phi_t = phi.transpose();
  const Dense d_t = d.transpose();
  Dense phi_t_q(n, n), tracking(n, n), s_d(n, n), smoothing(n, n);
  multiply(phi_t, q, phi_t_q);
  multiply(phi_t_q, phi, tracking);
  multiply(s, d, s_d);
  multiply(d_t, s_d, smoothing);
  hessian = Scalar(2) * (tracking + r + smoothing);
  // Exact symmetry: the solver checks it, and rounding in the products breaks it.
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = j + 1; i < n; ++i) {
      const Scalar mean = Scalar(0.5) * (hessian(i, j) + hessian(j, i));
      hessian(i, j) = mean;
      hessian(j, i) = mean;
    }
  }
  multiply(Scalar(2) * phi_t_q, free_positions, from_state);
  from_reference = Scalar(-2) * phi_t_q;
  // −2DᵀS d₀ with d₀ = E u_prev, E = [I; 0; …]: the first three columns of −2DᵀS,
  // i.e. −2 (S D)ᵀ's first columns since S is symmetric.
  const Dense s_t = s.transpose();
  Dense d_t_s(n, n);
  multiply(d_t, s_t, d_t_s);
  from_previous_input = Scalar(-2) * d_t_s.leftCols(input_size);
}
}  // namespace detail

/// Builds the cost from the prediction matrices and full 3N×3N weights
/// (Q ≥ 0 on positions, R > 0 on inputs, S ≥ 0 on input changes). Setup code:
/// it may allocate temporaries for large N.
template <typename Scalar, int N, typename DerivedQ, typename DerivedR, typename DerivedS>
void buildCost(const PredictionMatrices<Scalar, N>& prediction,
               const Eigen::MatrixBase<DerivedQ>& q, const Eigen::MatrixBase<DerivedR>& r,
               const Eigen::MatrixBase<DerivedS>& s, QuadraticCost<Scalar, N>& out) {
  out.allocate();
  detail::condensedCost<Scalar>(prediction.position_from_input, prediction.position_from_state, q,
                                r, s, out.hessian, out.gradient_from_state,
                                out.gradient_from_reference, out.gradient_from_previous_input);
}

}  // namespace mpc
