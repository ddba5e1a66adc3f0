// <mpc/cost.hpp>: H and the gradient maps of eq. 11 against finite differences
// of the paper's cost J, written here from its definition by rolling the model
// (planner_test_utils.hpp), not from the library's matrices.
//
// J is quadratic in Û, so central differences with a unit step are exact up to
// rounding: ∂J/∂Uᵢ = (J(U+eᵢ) − J(U−eᵢ))/2 and
// ∂²J/∂Uᵢ∂Uⱼ = (J(U+eᵢ+eⱼ) − J(U+eᵢ−eⱼ) − J(U−eᵢ+eⱼ) + J(U−eᵢ−eⱼ))/4.

#include <mpc/cost.hpp>
#include <mpc/planner.hpp>
#include <mpc/prediction.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <Eigen/Cholesky>

#include <memory>
#include <random>

using plantest::MatrixX;
using plantest::Vector3;
using plantest::Vector6;
using plantest::VectorX;

namespace {

template <int N>
struct CostCase {
  static constexpr int n = 3 * N;
  double h = 0.2;
  Vector3 q, r, s;  // per-axis diagonal weights
  Vector6 x0;
  VectorX reference;
  Vector3 previous_input;
  std::unique_ptr<mpc::PredictionMatrices<double, N>> prediction =
      std::make_unique<mpc::PredictionMatrices<double, N>>();
  std::unique_ptr<mpc::QuadraticCost<double, N>> cost =
      std::make_unique<mpc::QuadraticCost<double, N>>();

  explicit CostCase(std::mt19937& rng) {
    for (int a = 0; a < 3; ++a) {
      q(a) = plantest::uniform(rng, 0.2, 2.0);
      r(a) = plantest::uniform(rng, 0.01, 0.2);
      s(a) = plantest::uniform(rng, 0.001, 0.05);
    }
    x0 = plantest::randomVector(rng, 6, 1.0);
    reference = plantest::randomVector(rng, n, 1.0);
    previous_input = plantest::randomVector(rng, 3, 1.0);
    mpc::predictionMatrices<double, N>(h, *prediction);
    MatrixX qm = MatrixX::Zero(n, n), rm = qm, sm = qm;
    for (int i = 0; i < n; ++i) {
      qm(i, i) = q(i % 3);
      rm(i, i) = r(i % 3);
      sm(i, i) = s(i % 3);
    }
    mpc::buildCost(*prediction, qm, rm, sm, *cost);
  }

  double j(const VectorX& u) const {
    return plantest::paperCostDiagonal(x0, u, reference, previous_input, q, r, s, h);
  }
  VectorX gradient() const {
    return MatrixX(cost->gradient_from_state) * x0 +
           MatrixX(cost->gradient_from_reference) * reference +
           MatrixX(cost->gradient_from_previous_input) * previous_input;
  }
};

template <int N>
void checkCostDerivatives(unsigned seed) {
  constexpr int n = 3 * N;
  std::mt19937 rng(seed);
  const CostCase<N> c(rng);
  const MatrixX hessian = c.cost->hessian;
  const VectorX f = c.gradient();
  CAPTURE(N, seed);

  SECTION("H is symmetric positive definite") {
    CHECK((hessian - hessian.transpose()).cwiseAbs().maxCoeff() == 0.0);
    CHECK(Eigen::LLT<MatrixX>(hessian).info() == Eigen::Success);
  }

  SECTION("H is the finite-difference Hessian of J") {
    const VectorX zero = VectorX::Zero(n);
    // All entries up to N = 20; a seeded sample of 4000 above (N = 100 has 90 000).
    const bool all = N <= 20;
    const int samples = all ? n * n : plantest::scaled(4000, 800);
    double worst = 0.0;
    const double scale = hessian.cwiseAbs().maxCoeff();
    for (int k = 0; k < samples; ++k) {
      const int i = all ? k / n : static_cast<int>(rng() % n);
      const int jj = all ? k % n : static_cast<int>(rng() % n);
      VectorX ei = zero, ej = zero;
      ei(i) = 1.0;
      ej(jj) = 1.0;
      const double fd = (c.j(ei + ej) - c.j(ei - ej) - c.j(-ei + ej) + c.j(-ei - ej)) / 4.0;
      worst = std::max(worst, std::abs(fd - hessian(i, jj)));
    }
    CAPTURE(worst, scale);
    CHECK(worst <= 1e-9 * (1.0 + scale));
  }

  SECTION("f is the finite-difference gradient of J at 0, and HU + f at random U") {
    for (int trial = 0; trial < 3; ++trial) {
      const VectorX u = trial == 0 ? VectorX::Zero(n) : plantest::randomVector(rng, n, 0.5);
      const VectorX analytic = hessian * u + f;
      double worst = 0.0;
      for (int i = 0; i < n; ++i) {
        VectorX e = VectorX::Zero(n);
        e(i) = 1.0;
        worst = std::max(worst, std::abs((c.j(u + e) - c.j(u - e)) / 2.0 - analytic(i)));
      }
      CAPTURE(trial, worst);
      CHECK(worst <= 1e-9 * (1.0 + std::abs(c.j(u))));
    }
  }

  SECTION("½UᵀHU + fᵀU + J(0) = J(U)") {
    const double constant = c.j(VectorX::Zero(n));
    for (int trial = 0; trial < 10; ++trial) {
      const VectorX u = plantest::randomVector(rng, n, 1.0);
      const double quadratic = 0.5 * u.dot(hessian * u) + f.dot(u) + constant;
      const double exact = c.j(u);
      CAPTURE(trial, quadratic, exact);
      CHECK(std::abs(quadratic - exact) <= 1e-10 * (1.0 + std::abs(exact)));
    }
  }

  SECTION("the Δu term compares û₀ with the previously applied input") {
    // f(u_prev) − f(0) = −2 DᵀS d₀ = (−2 S₀ u_prev, 0, …, 0): only the first stage sees it.
    const VectorX from_previous = MatrixX(c.cost->gradient_from_previous_input) * c.previous_input;
    for (int a = 0; a < 3; ++a) {
      CHECK(from_previous(a) == Approx(-2.0 * c.s(a) * c.previous_input(a)).margin(1e-15));
    }
    if (n > 3) CHECK(from_previous.tail(n - 3).cwiseAbs().maxCoeff() == 0.0);
    // And through J: with u_prev set to zero the finite-difference gradient
    // drops exactly that term.
    CostCase<N> no_previous(rng);
    no_previous.x0 = c.x0;
    no_previous.reference = c.reference;
    no_previous.q = c.q;
    no_previous.r = c.r;
    no_previous.s = c.s;
    no_previous.previous_input.setZero();
    VectorX e = VectorX::Zero(n);
    e(0) = 1.0;
    const double with = (c.j(e) - c.j(-e)) / 2.0;
    const double without = (no_previous.j(e) - no_previous.j(-e)) / 2.0;
    CHECK(with - without == Approx(-2.0 * c.s(0) * c.previous_input(0)).margin(1e-9));
  }
}

}  // namespace

TEMPLATE_TEST_CASE_SIG("cost: H and f are the derivatives of the paper's J", "[cost]", ((int N), N),
                       1, 2, 7, 20, 100) {
  checkCostDerivatives<N>(2000u + static_cast<unsigned>(N));
}

TEMPLATE_TEST_CASE_SIG("cost: full (non-diagonal) Q, R, S", "[cost]", ((int N), N), 1, 2, 7) {
  constexpr int n = 3 * N;
  std::mt19937 rng(3000u + N);
  const double h = 0.2;
  auto prediction = std::make_unique<mpc::PredictionMatrices<double, N>>();
  mpc::predictionMatrices<double, N>(h, *prediction);
  const MatrixX q = plantest::randomSpd(rng, n, 0.0, 2.0);  // Q ≥ 0
  const MatrixX r = plantest::randomSpd(rng, n, 0.01, 0.5);
  const MatrixX s = plantest::randomSpd(rng, n, 0.0, 0.1);
  auto cost = std::make_unique<mpc::QuadraticCost<double, N>>();
  mpc::buildCost(*prediction, q, r, s, *cost);
  const Vector6 x0 = plantest::randomVector(rng, 6, 1.0);
  const VectorX ref = plantest::randomVector(rng, n, 1.0);
  const Vector3 up = plantest::randomVector(rng, 3, 1.0);
  const auto j = [&](const VectorX& u) { return plantest::paperCost(x0, u, ref, up, q, r, s, h); };
  const MatrixX hessian = cost->hessian;
  const VectorX f = MatrixX(cost->gradient_from_state) * x0 +
                    MatrixX(cost->gradient_from_reference) * ref +
                    MatrixX(cost->gradient_from_previous_input) * up;
  double worst_h = 0.0, worst_f = 0.0;
  for (int i = 0; i < n; ++i) {
    VectorX ei = VectorX::Zero(n);
    ei(i) = 1.0;
    worst_f = std::max(worst_f, std::abs((j(ei) - j(-ei)) / 2.0 - f(i)));
    for (int k = 0; k < n; ++k) {
      VectorX ek = VectorX::Zero(n);
      ek(k) = 1.0;
      const double fd = (j(ei + ek) - j(ei - ek) - j(-ei + ek) + j(-ei - ek)) / 4.0;
      worst_h = std::max(worst_h, std::abs(fd - hessian(i, k)));
    }
  }
  CAPTURE(N, worst_h, worst_f);
  CHECK(worst_h <= 1e-9 * (1.0 + hessian.cwiseAbs().maxCoeff()));
  CHECK(worst_f <= 1e-9 * (1.0 + f.cwiseAbs().maxCoeff()));
  const VectorX u = plantest::randomVector(rng, n, 1.0);
  CHECK(0.5 * u.dot(hessian * u) + f.dot(u) + j(VectorX::Zero(n)) == Approx(j(u)).epsilon(1e-10));
}

TEST_CASE("cost: the planner minimises J with the Δu term against its last command",
          "[cost][planner]") {
  // Loose bounds and no obstacles: the step QP is unconstrained, so the plan
  // must zero the gradient of the paper's J built with u_prev = the command
  // the planner returned on the previous step (and u_prev = 0 after reset()).
  constexpr int N = 7;
  mpc::PlannerConfig<double> config;
  config.smoothing = mpc::SmoothingMode::Continuous;  // plan from the measured state
  config.input_lower = Vector3::Constant(-100.0);
  config.input_upper = Vector3::Constant(100.0);
  config.tracking_weight = Vector3(1.0, 0.7, 1.3);
  config.input_weight = Vector3(0.04, 0.05, 0.03);
  config.input_change_weight = Vector3(0.5, 0.3, 0.8);  // large S: the Δu term matters
  mpc::Planner<N> planner(config);
  REQUIRE(planner.setupStatus() == mpc::PlannerSetupStatus::Success);
  std::mt19937 rng(4242);

  const auto gradient_norm = [&](const Vector6& x0, const VectorX& ref, const Vector3& up) {
    VectorX u(3 * N);
    for (int i = 0; i < N; ++i) u.segment<3>(3 * i) = planner.result().planned_inputs.col(i);
    double worst = 0.0;
    for (int i = 0; i < 3 * N; ++i) {
      VectorX e = VectorX::Zero(3 * N);
      e(i) = 1.0;
      const double gp = plantest::paperCostDiagonal(x0, u + e, ref, up, config.tracking_weight,
                                                    config.input_weight, config.input_change_weight,
                                                    config.sampling_time);
      const double gm = plantest::paperCostDiagonal(x0, u - e, ref, up, config.tracking_weight,
                                                    config.input_weight, config.input_change_weight,
                                                    config.sampling_time);
      worst = std::max(worst, std::abs(gp - gm) / 2.0);
    }
    return worst;
  };

  Eigen::Matrix<double, 3, N> ref;
  for (int k = 0; k < 4; ++k) {
    const Vector6 x = plantest::randomVector(rng, 6, 1.0);
    ref = plantest::randomVector(rng, 3 * N, 1.0).reshaped(3, N);
    const Vector3 previous = planner.previousInput();
    if (k == 0) CHECK(previous.isZero(0.0));
    REQUIRE(planner.step(x, ref) == mpc::PlannerStatus::Success);
    const VectorX stacked = plantest::stack(ref);
    const double g = gradient_norm(x, stacked, previous);
    const double g_ignoring = gradient_norm(x, stacked, Vector3::Zero());
    CAPTURE(k, g, g_ignoring);
    CHECK(g <= 1e-8);
    if (k > 0) CHECK(g_ignoring > 1e-3);  // the test sees the Δu term
    CHECK((planner.previousInput() - planner.result().command).isZero(0.0));
  }
  planner.reset();
  CHECK(planner.previousInput().isZero(0.0));
  const Vector6 x = plantest::randomVector(rng, 6, 1.0);
  REQUIRE(planner.step(x, ref) == mpc::PlannerStatus::Success);
  CHECK(gradient_norm(x, plantest::stack(ref), Vector3::Zero()) <= 1e-8);
}
