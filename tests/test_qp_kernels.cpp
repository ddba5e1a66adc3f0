// The solver's inner kernels against plain loops in long double, and random
// QPs whose rows end early (row supports), checked by their KKT conditions.
// This file is built twice: into mpc_tests (Eigen's SIMD paths on this
// machine) and into mpc_scalar_tests with EIGEN_DONT_VECTORIZE, the paths a
// Cortex-M runs (tests/CMakeLists.txt).
#include <mpc/qp/detail/shared_block_product.hpp>
#include <mpc/qp/detail/vector_kernels.hpp>
#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

namespace {

using qptest::Rng;

// With `step` > 1 the vectors are interleaved: entry j of vector r at
// j·step + r (the MPC's x, y and z inputs); with 1 they follow each other.
// Entries the product must not write stay NaN, and are checked to.
template <typename Scalar>
void checkSharedProduct(Rng& rng, int size, int cols, int stride, int step = 1) {
  std::vector<Scalar> block(static_cast<std::size_t>(stride * size));
  for (Scalar& b : block) b = static_cast<Scalar>(rng.uniform(-1.0, 1.0));
  constexpr int count = 3;
  const auto at = [&](int r, int j) {
    return static_cast<std::size_t>(step == 1 ? r * size + j : j * step + r);
  };
  const std::size_t length = static_cast<std::size_t>(step == 1 ? count * size : size * step);
  std::vector<Scalar> rhs_data(length, Scalar(0));
  for (int r = 0; r < count; ++r) {
    for (int j = 0; j < cols; ++j) rhs_data[at(r, j)] = static_cast<Scalar>(rng.uniform(-2.0, 2.0));
  }
  // Reference: B·g in long double, and Σ|B||g| for the rounding allowance.
  std::vector<long double> exact(static_cast<std::size_t>(count * size)), size_of(exact);
  for (int r = 0; r < count; ++r) {
    for (int p = 0; p < size; ++p) {
      long double sum = 0, magnitude = 0;
      for (int j = 0; j < size; ++j) {
        const long double term =
            static_cast<long double>(block[static_cast<std::size_t>(j * stride + p)]) *
            rhs_data[at(r, j)];
        sum += term;
        magnitude += std::fabs(term);
      }
      exact[static_cast<std::size_t>(r * size + p)] = sum;
      size_of[static_cast<std::size_t>(r * size + p)] = magnitude;
    }
  }
  const long double eps = std::numeric_limits<Scalar>::epsilon();
  auto run = [&](auto count_tag) {
    constexpr int used = decltype(count_tag)::value;
    std::vector<Scalar> out_data(length, std::numeric_limits<Scalar>::quiet_NaN());
    const Scalar* rhs[3];
    Scalar* out[3];
    for (int r = 0; r < used; ++r) {
      rhs[r] = rhs_data.data() + at(r, 0);
      out[r] = out_data.data() + at(r, 0);
    }
    mpc::detail::sharedBlockProduct<used>(block.data(), stride, size, cols, rhs, out, step);
    for (int r = 0; r < count; ++r) {
      for (int p = 0; p < size; ++p) {
        const Scalar value = out_data[at(r, p)];
        if (r >= used) {
          REQUIRE(std::isnan(value));  // not one of this product's vectors
          continue;
        }
        const std::size_t k = static_cast<std::size_t>(r * size + p);
        const long double error = std::fabs(value - exact[k]);
        REQUIRE(error <= (size + 2) * eps * size_of[k] + std::numeric_limits<Scalar>::min());
      }
    }
  };
  run(std::integral_constant<int, 1>{});
  run(std::integral_constant<int, 2>{});
  run(std::integral_constant<int, 3>{});
}

}  // namespace

TEST_CASE("QP kernels: shared block products equal the plain product", "[qp][kernels]") {
  Rng rng(41);
  for (int size = 1; size <= 37; ++size) {
    for (int cols : {0, 1, size / 2, size}) {
      CAPTURE(size, cols);
      checkSharedProduct<double>(rng, size, cols, size);
      checkSharedProduct<float>(rng, size, cols, size + 3);
      checkSharedProduct<double>(rng, size, cols, size, 3);  // interleaved x, y, z
      checkSharedProduct<float>(rng, size, cols, size, 4);
    }
  }
}

TEST_CASE("QP kernels: dot products and finiteness tests", "[qp][kernels]") {
  Rng rng(42);
  for (int n = 0; n <= 23; ++n) {
    CAPTURE(n);
    std::vector<float> a(static_cast<std::size_t>(n)), b(a);
    long double exact = 0, magnitude = 0;
    for (int j = 0; j < n; ++j) {
      a[static_cast<std::size_t>(j)] = static_cast<float>(rng.uniform(-1.0, 1.0));
      b[static_cast<std::size_t>(j)] = static_cast<float>(rng.uniform(-1.0, 1.0));
      exact +=
          static_cast<long double>(a[static_cast<std::size_t>(j)]) * b[static_cast<std::size_t>(j)];
      magnitude += std::fabs(static_cast<long double>(a[static_cast<std::size_t>(j)]) *
                             b[static_cast<std::size_t>(j)]);
    }
    const float dot = mpc::detail::dotProduct(a.data(), b.data(), n);
    CHECK(std::fabs(dot - exact) <= (n + 1) * 1.2e-7L * magnitude);
    CHECK(mpc::detail::allFiniteEntries(a.data(), n));
    // Any one entry non-finite, wherever it sits among the partial sums.
    for (int j = 0; j < n; ++j) {
      for (float bad :
           {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
            std::numeric_limits<float>::quiet_NaN()}) {
        std::vector<float> c = a;
        c[static_cast<std::size_t>(j)] = bad;
        CHECK_FALSE(mpc::detail::allFiniteEntries(c.data(), n));
      }
    }
    // The largest finite values do not overflow the test (x − x is exact).
    std::vector<float> huge(static_cast<std::size_t>(n), std::numeric_limits<float>::max());
    CHECK(mpc::detail::allFiniteEntries(huge.data(), n));
  }
}

// nonZeroEnd reads bits: −0 must count as zero, and a subnormal, NaN or
// infinity (the sign bit aside, none is all zeros) as non-zero.
template <typename Scalar>
void checkNonZeroEnd() {
  using limits = std::numeric_limits<Scalar>;
  const Scalar values[] = {
      Scalar(1),          -Scalar(2),          limits::denorm_min(), -limits::denorm_min(),
      limits::infinity(), -limits::infinity(), limits::quiet_NaN(),  limits::max(),
      limits::min()};
  for (int n = 0; n <= 13; ++n) {
    for (int last = -1; last < n; ++last) {  // −1: all zero
      for (const Scalar value : values) {
        CAPTURE(n, last, value);
        // Zeros of both signs after `last`, the value at `last`, ones before.
        std::vector<Scalar> a(static_cast<std::size_t>(n) + 1, Scalar(7));  // a guard past n
        for (int j = 0; j < n; ++j) {
          a[static_cast<std::size_t>(j)] =
              j < last ? Scalar(1) : (j == last ? value : (j % 2 == 0 ? Scalar(0) : -Scalar(0)));
        }
        CHECK(mpc::detail::nonZeroEnd(a.data(), n) == last + 1);
      }
    }
  }
}

TEST_CASE("QP kernels: a row's end is found past zeros of either sign", "[qp][kernels]") {
  checkNonZeroEnd<float>();
  checkNonZeroEnd<double>();
}

TEST_CASE("QP kernels: rows that end early are solved to KKT", "[qp][kernels][random]") {
  const int seed = GENERATE(range(0, 150));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 7000u);
  qptest::RandomQpOptions o;
  o.n = rng.integer(2, 30);
  o.m_eq = rng.integer(0, 2);
  o.m_ineq = rng.integer(1, 16);
  o.p_short = 0.8;
  o.p_tight = seed % 2 == 0 ? 0.2 : 0.0;
  if (seed % 3 != 0) o.blocks = rng.integer(2, 4);
  CAPTURE(o.n, o.m_eq, o.m_ineq, o.blocks);
  const qptest::QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  mpc::QpSolver<double> solver(qp.n(), qp.m());
  REQUIRE(solver.setHessian(qp.H) == mpc::QpSetupStatus::Success);
  const mpc::QpStatus status = qptest::solveWith(solver, qp);
  REQUIRE(status == mpc::QpStatus::Optimal);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(solver, status, qp.m())), 1e-8);

  if (o.p_tight == 0.0 && o.n <= 12) {
    const qptest::QpData<float> qpf = qp.cast<float>();
    mpc::QpSolver<float> single(qpf.n(), qpf.m());
    REQUIRE(single.setHessian(qpf.H) == mpc::QpSetupStatus::Success);
    const mpc::QpStatus fs = qptest::solveWith(single, qpf);
    REQUIRE(fs == mpc::QpStatus::Optimal);
    qptest::checkKkt(qptest::kktResiduals(qpf, qptest::readOutput(single, fs, qpf.m())), 1e-3);
  }
}
