// <mpc/model.hpp> and <mpc/prediction.hpp>: the model matrices of eq. 1–4 and
// the condensed prediction of eq. 7–10 against stepping the model N times.

#include <mpc/model.hpp>
#include <mpc/prediction.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <memory>
#include <random>

using plantest::MatrixX;
using plantest::Vector3;
using plantest::Vector6;
using plantest::VectorX;

TEST_CASE("model: A, B are the zero-order-hold double integrator", "[model]") {
  const double h = GENERATE(0.01, 0.2, 1.5);
  CAPTURE(h);
  const auto a = mpc::stateMatrix<double>(h);
  const auto b = mpc::inputMatrix<double>(h);
  // Expected A = [I hI; 0 I], B = [½h² I; h I] (docs/design.md §2) because
  // p' = v, v' = u with u held over the period.
  MatrixX a_expected = MatrixX::Identity(6, 6);
  a_expected.topRightCorner(3, 3) = h * MatrixX::Identity(3, 3);
  MatrixX b_expected = MatrixX::Zero(6, 3);
  b_expected.topRows(3) = 0.5 * h * h * MatrixX::Identity(3, 3);
  b_expected.bottomRows(3) = h * MatrixX::Identity(3, 3);
  CHECK((MatrixX(a) - a_expected).cwiseAbs().maxCoeff() == 0.0);
  CHECK((MatrixX(b) - b_expected).cwiseAbs().maxCoeff() == 0.0);

  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Vector6 x = plantest::randomVector(rng, 6, 3.0);
    const Vector3 u = plantest::randomVector(rng, 3, 2.0);
    const Vector6 stepped = mpc::stepModel<double>(x, u, h);
    CHECK((stepped - (a * x + b * u)).cwiseAbs().maxCoeff() < 1e-13);
    CHECK((stepped - plantest::integrate<double>(x, u, h)).cwiseAbs().maxCoeff() < 1e-13);
  }
}

namespace {

// Checks X̂ = A'x₀ + B'Û and Ŷ = C'A'x₀ + C'B'Û against N explicit steps, for
// random x₀ and Û, and the causal block structure of B'.
template <int N>
void checkPrediction(double h, unsigned seed) {
  auto pm = std::make_unique<mpc::PredictionMatrices<double, N>>();
  mpc::predictionMatrices<double, N>(h, *pm);
  REQUIRE(pm->state_from_state.rows() == 6 * N);
  REQUIRE(pm->state_from_state.cols() == 6);
  REQUIRE(pm->state_from_input.rows() == 6 * N);
  REQUIRE(pm->state_from_input.cols() == 3 * N);
  REQUIRE(pm->position_from_state.rows() == 3 * N);
  REQUIRE(pm->position_from_input.rows() == 3 * N);
  REQUIRE(pm->position_from_input.cols() == 3 * N);

  std::mt19937 rng(seed);
  for (int trial = 0; trial < 5; ++trial) {
    const Vector6 x0 = plantest::randomVector(rng, 6, 2.0);
    const VectorX u = plantest::randomVector(rng, 3 * N, 1.0);
    const MatrixX stepped = plantest::rollStates(x0, u, h);  // 6×N
    const VectorX x_hat = MatrixX(pm->state_from_state) * x0 + MatrixX(pm->state_from_input) * u;
    const VectorX y_hat =
        MatrixX(pm->position_from_state) * x0 + MatrixX(pm->position_from_input) * u;
    // Scale of the numbers: positions grow like (Nh)²·|u| + Nh·|v|.
    const double scale = 1.0 + stepped.cwiseAbs().maxCoeff();
    double worst_state = 0.0, worst_position = 0.0;
    for (int i = 0; i < N; ++i) {
      worst_state =
          std::max(worst_state, (x_hat.segment<6>(6 * i) - stepped.col(i)).cwiseAbs().maxCoeff());
      worst_position =
          std::max(worst_position,
                   (y_hat.segment<3>(3 * i) - stepped.col(i).head<3>()).cwiseAbs().maxCoeff());
    }
    CAPTURE(N, h, seed, trial, scale);
    CHECK(worst_state <= 1e-12 * scale * N);
    CHECK(worst_position <= 1e-12 * scale * N);
  }

  // x̂ᵢ depends on û₀ … û_{i−1} only: blocks above the diagonal are zero, and
  // block (i, j) depends only on i − j (A^{i−j}B).
  const MatrixX b_prime = pm->state_from_input;
  double above = 0.0, toeplitz = 0.0;
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) {
      const MatrixX block = b_prime.block(6 * i, 3 * j, 6, 3);
      if (j > i) {
        above = std::max(above, block.cwiseAbs().maxCoeff());
      } else if (i > 0 && j > 0) {
        toeplitz =
            std::max(toeplitz,
                     (block - b_prime.block(6 * (i - 1), 3 * (j - 1), 6, 3)).cwiseAbs().maxCoeff());
      }
    }
  }
  CHECK(above == 0.0);
  CHECK(toeplitz == 0.0);
  // First block row of A' is A, first block of B' is B.
  CHECK((MatrixX(pm->state_from_state.topRows(6)) - MatrixX(mpc::stateMatrix<double>(h)))
            .cwiseAbs()
            .maxCoeff() == 0.0);
  CHECK((MatrixX(b_prime.block(0, 0, 6, 3)) - MatrixX(mpc::inputMatrix<double>(h)))
            .cwiseAbs()
            .maxCoeff() == 0.0);
}

}  // namespace

TEMPLATE_TEST_CASE_SIG("prediction: condensed matrices equal stepping the model N times",
                       "[prediction]", ((int N), N), 1, 2, 7, 20, 100) {
  const double h = GENERATE(0.05, 0.2, 0.5);
  checkPrediction<N>(h, 1000u + static_cast<unsigned>(N));
}

TEST_CASE("prediction: float matrices agree with double", "[prediction]") {
  constexpr int N = 20;
  auto pd = std::make_unique<mpc::PredictionMatrices<double, N>>();
  auto pf = std::make_unique<mpc::PredictionMatrices<float, N>>();
  mpc::predictionMatrices<double, N>(0.2, *pd);
  mpc::predictionMatrices<float, N>(0.2f, *pf);
  const MatrixX diff =
      MatrixX(pf->position_from_input.template cast<double>()) - MatrixX(pd->position_from_input);
  const double scale = MatrixX(pd->position_from_input).cwiseAbs().maxCoeff();
  CHECK(diff.cwiseAbs().maxCoeff() <= 1e-6 * scale);
}
