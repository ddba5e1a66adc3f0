// Condensed prediction over a horizon of N steps (paper eq. 7–10):
// X̂ = A'x̄₀ + B'Û and Ŷ = C'X̂, with Û = (û₀ … û_{N−1}) and X̂ = (x̂₁ … x̂_N).
#pragma once

#include <mpc/detail/storage.hpp>
#include <mpc/model.hpp>

namespace mpc {

/// The condensed matrices of one horizon, stage-major (x̂ᵢ occupies rows
/// 6(i−1) … 6i−1, ûⱼ columns 3j … 3j+2). Large ones are heap-backed when they
/// exceed Eigen's fixed-size limit; `allocate()` sizes them once.
template <typename Scalar, int N>
struct PredictionMatrices {
  detail::Matrix<Scalar, state_size * N, state_size> state_from_state;            ///< A', 6N×6
  detail::Matrix<Scalar, state_size * N, input_size * N> state_from_input;        ///< B', 6N×3N
  detail::Matrix<Scalar, position_size * N, state_size> position_from_state;      ///< C'A', 3N×6
  detail::Matrix<Scalar, position_size * N, input_size * N> position_from_input;  ///< C'B', 3N×3N

  void allocate() {
    detail::allocate(state_from_state, state_size * N, state_size);
    detail::allocate(state_from_input, state_size * N, input_size * N);
    detail::allocate(position_from_state, position_size * N, state_size);
    detail::allocate(position_from_input, position_size * N, input_size * N);
  }
};

/// Fills A', B', C'A' and C'B' for step h: block row i of A' is A^i, block
/// (i, j) of B' is A^{i−j}B for i ≥ j (1-based rows, 0-based inputs: x̂ᵢ
/// depends on û₀ … û_{i−1}), and C' = blockdiag(C) picks the positions.
template <typename Scalar, int N>
void predictionMatrices(Scalar h, PredictionMatrices<Scalar, N>& out) {
  static_assert(N >= 1, "the horizon needs at least one step");
  out.allocate();
  const StateMatrix<Scalar> a = stateMatrix(h);
  const InputMatrix<Scalar> b = inputMatrix(h);
  StateMatrix<Scalar> power = a;  // A^i
  for (int i = 0; i < N; ++i) {
    out.state_from_state.template block<state_size, state_size>(state_size * i, 0) = power;
    power = a * power;
  }
  // A^{i−j}B depends only on i − j: compute each once, place it on its diagonal.
  InputMatrix<Scalar> block = b;  // A^d B
  for (int d = 0; d < N; ++d) {
    for (int j = 0; j + d < N; ++j) {
      out.state_from_input.template block<state_size, input_size>(state_size * (j + d),
                                                                  input_size * j) = block;
    }
    block = a * block;
  }
  for (int i = 0; i < N; ++i) {
    out.position_from_state.template middleRows<position_size>(position_size * i) =
        out.state_from_state.template middleRows<position_size>(state_size * i);
    out.position_from_input.template middleRows<position_size>(position_size * i) =
        out.state_from_input.template middleRows<position_size>(state_size * i);
  }
}

}  // namespace mpc
