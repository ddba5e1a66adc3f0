// Seeded random QPs (ProxSuite-style: a feasible point first, constraints
// around it): every answer is checked by its KKT conditions, small ones
// against brute-force enumeration of active sets, warm starts against cold
// ones, and the fixed-size solver against the dynamic one.
#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

namespace {

using mpc::QpSetupStatus;
using mpc::QpStatus;
using qptest::QpData;
using qptest::Rng;

/// Sizes and conditioning drawn from the seed; seeds ≡ 0 and 1 (mod 100) are
/// the extremes (one variable, no rows; 40 variables, 30 rows).
qptest::RandomQpOptions drawOptions(Rng& rng, int seed, int max_n, int max_rows,
                                    double max_log_condition) {
  qptest::RandomQpOptions o;
  o.n = rng.integer(1, max_n);
  o.m_eq = rng.integer(0, std::min(o.n, max_rows / 5));
  o.m_ineq = rng.integer(0, max_rows - o.m_eq);
  o.condition = std::pow(10.0, rng.uniform(0.0, max_log_condition));
  if (seed % 100 == 0) {
    o.n = 1;
    o.m_eq = 0;
    o.m_ineq = 0;
  } else if (seed % 100 == 1) {
    o.n = max_n;
    o.m_eq = max_rows / 5;
    o.m_ineq = max_rows - o.m_eq;
  }
  return o;
}

template <typename Scalar>
qptest::SolverOutput solveOnce(const QpData<Scalar>& qp, int extra_rows = 0,
                               mpc::QpInfo<Scalar>* info = nullptr) {
  mpc::QpSolver<Scalar> solver(qp.n(), qp.m() + extra_rows);
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  const QpStatus status = qptest::solveWith(solver, qp);
  CHECK(solver.info().status == status);
  if (info != nullptr) *info = solver.info();
  return qptest::readOutput(solver, status, qp.m());
}

double relativeDistance(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / (1.0 + b.cwiseAbs().maxCoeff());
}

}  // namespace

TEST_CASE("QP random: feasible problems satisfy KKT (double)", "[qp][random]") {
  const int seed = GENERATE(range(0, 400));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed));
  qptest::RandomQpOptions o = drawOptions(rng, seed, 40, 30, 4.0);
  // One seed in three: H block diagonal up to a permutation, which the solver
  // exploits in its H⁻¹ products (the planner's per-axis H is of this kind).
  if (seed % 3 == 2) o.blocks = rng.integer(2, 6);
  CAPTURE(o.n, o.m_ineq, o.m_eq, o.condition, o.blocks);
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);

  mpc::QpInfo<double> info;
  const qptest::SolverOutput out = solveOnce(qp, rng.integer(0, 3), &info);
  REQUIRE(out.status == QpStatus::Optimal);
  REQUIRE(out.x.allFinite());
  const qptest::KktResiduals r = qptest::kktResiduals(qp, out);
  qptest::checkKkt(r, 1e-8);

  // The info struct reports the same answer.
  const double objective = qptest::objective(qp, out.x);
  CHECK(info.objective == Approx(objective).epsilon(1e-10).margin(1e-10));
  CHECK(info.primal_residual <= 1e-8 * (1.0 + out.x.cwiseAbs().maxCoeff()));
  CHECK(info.dual_residual <= 1e-8 * (1.0 + qp.f.cwiseAbs().maxCoeff() +
                                      qp.H.cwiseAbs().maxCoeff() * out.x.cwiseAbs().maxCoeff()));
  int active = 0;
  for (int side : out.sides) active += side != 0 ? 1 : 0;
  CHECK(info.active_constraints == active);
  CHECK(active <= o.n);
}

TEST_CASE("QP random: feasible problems satisfy KKT (float)", "[qp][random][float]") {
  const int seed = GENERATE(range(0, 200));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 100000u);
  qptest::RandomQpOptions o = drawOptions(rng, seed, 12, 10, 2.0);
  // No inequality passes exactly through the feasible point: rounding to float
  // can make such a vertex empty by far more than float's tolerances (two
  // nearly parallel rows meeting at a point move that point a lot).
  o.p_tight = 0.0;
  CAPTURE(o.n, o.m_ineq, o.m_eq, o.condition);
  // Round the problem to float once; the float solver and the checker see
  // that one. (Rounding can make constraints that meet at the feasible point
  // inconsistent by ~1e-7, which float's tolerances absorb and double's do not.)
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  const QpData<float> qpf = qp.cast<float>();
  const qptest::SolverOutput out = solveOnce(qpf);
  REQUIRE(out.status == QpStatus::Optimal);
  REQUIRE(out.x.allFinite());
  qptest::checkKkt(qptest::kktResiduals(qpf, out), 1e-3);

  // The double solver on the unrounded data finds (nearly) the same point.
  const qptest::SolverOutput reference = solveOnce(qp);
  REQUIRE(reference.status == QpStatus::Optimal);
  CHECK(relativeDistance(out.x, reference.x) <= 1e-3);
}

TEST_CASE("QP random: agrees with brute-force enumeration of active sets",
          "[qp][random][brute-force]") {
  const int seed = GENERATE(range(0, 150));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 200000u);
  qptest::RandomQpOptions o;
  o.n = rng.integer(1, 4);
  o.m_eq = rng.integer(0, 3) == 0 ? 1 : 0;
  o.m_ineq = rng.integer(0, 4 - o.m_eq);
  o.condition = std::pow(10.0, rng.uniform(0.0, 3.0));
  o.p_tight = 0.3;  // more constraints through the feasible point: degenerate vertices
  if (seed % 2 == 1) o.blocks = 2;  // block-diagonal H (see the KKT case above)
  CAPTURE(o.n, o.m_ineq, o.m_eq, o.condition, o.blocks);
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);

  const qptest::BruteForceResult best = qptest::bruteForce(qp);
  REQUIRE(best.feasible);  // the generator builds feasible problems
  const qptest::SolverOutput out = solveOnce(qp);
  REQUIRE(out.status == QpStatus::Optimal);
  CHECK(qptest::objective(qp, out.x) == Approx(best.objective).epsilon(1e-9).margin(1e-9));
  CHECK(relativeDistance(out.x, best.x) <= 1e-7);
  qptest::checkKkt(qptest::kktResiduals(qp, out), 1e-8);
}

TEST_CASE("QP random: infeasible problems are reported Infeasible",
          "[qp][random][brute-force][infeasible]") {
  const int seed = GENERATE(range(0, 90));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 300000u);
  qptest::RandomQpOptions o;
  o.n = rng.integer(1, 4);
  o.m_eq = 0;
  o.m_ineq = rng.integer(0, 2);
  const QpData<double> feasible = qptest::randomFeasibleQp(rng, o);
  QpData<double> qp = feasible;
  const std::string how = qptest::makeInfeasible(rng, qp, seed % 6);
  CAPTURE(how, qp.n(), qp.m());

  REQUIRE_FALSE(qptest::bruteForce(qp).feasible);
  const qptest::SolverOutput out = solveOnce(qp, 1);
  CHECK(out.status == QpStatus::Infeasible);
  CHECK(out.x.allFinite());
  CHECK(out.y_bounds.allFinite());
  CHECK(out.y_rows.allFinite());

  // Warm starts must not turn the verdict: from random sides of the
  // constraints (sides that exist), then from any side, ±infinity included.
  mpc::QpSolver<double> solver(qp.n(), qp.m());
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  typename mpc::QpSolver<double>::ActiveSet guess = solver.activeSet();
  const int n = qp.n();
  for (int c = 0; c < n + qp.m(); ++c) {
    const double lo = c < n ? qp.lb(c) : qp.lA(c - n);
    const double hi = c < n ? qp.ub(c) : qp.uA(c - n);
    const int side = rng.integer(-1, 1);
    guess(c) = static_cast<signed char>(
        (side > 0 && std::isfinite(hi)) || (side < 0 && std::isfinite(lo)) ? side : 0);
  }
  solver.setWarmStart(guess);
  CHECK(qptest::solveWith(solver, qp) == QpStatus::Infeasible);
  CHECK(solver.info().warm_started);
  CHECK(solver.solution().allFinite());

  for (int c = 0; c < n + qp.m(); ++c) guess(c) = static_cast<signed char>(rng.integer(-1, 1));
  solver.setWarmStart(guess);
  {
    INFO("warm start naming sides at infinity");
    CHECK(qptest::solveWith(solver, qp) == QpStatus::Infeasible);
    CHECK(solver.solution().allFinite());
  }
}

TEST_CASE("QP random: warm start gives the cold answer", "[qp][random][warm-start]") {
  const int seed = GENERATE(range(0, 80));
  const std::string start =
      GENERATE(as<std::string>{}, "cold", "cold solution", "wrong guess", "random", "all active",
               "random, infinite sides too", "all upper, infinite sides too");
  CAPTURE(seed, start);
  Rng rng(static_cast<std::uint64_t>(seed) + 400000u);
  const qptest::RandomQpOptions o = drawOptions(rng, seed, 25, 20, 3.0);
  CAPTURE(o.n, o.m_ineq, o.m_eq, o.condition);
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);

  mpc::QpSolver<double> cold(qp.n(), qp.m());
  REQUIRE(cold.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(cold, qp) == QpStatus::Optimal);

  mpc::QpSolver<double> warm(qp.n(), qp.m());
  REQUIRE(warm.setHessian(qp.H) == QpSetupStatus::Success);
  typename mpc::QpSolver<double>::ActiveSet guess = cold.activeSet();
  const int n = qp.n();
  // The side `preferred` if that side of c is finite, else its other side if
  // that one is, else inactive.
  auto finiteSide = [&](Eigen::Index c, int preferred) {
    if (c >= n + qp.m()) return 0;
    const double lo = c < n ? qp.lb(c) : qp.lA(c - n);
    const double hi = c < n ? qp.ub(c) : qp.uA(c - n);
    if (preferred > 0 ? std::isfinite(hi) : std::isfinite(lo)) return preferred;
    if (std::isfinite(hi)) return 1;
    if (std::isfinite(lo)) return -1;
    return 0;
  };
  auto randomSide = [&]() { return rng.chance(0.5) ? 1 : -1; };
  if (start == "wrong guess") {
    // Every active side flipped (where the other side exists), and a third of
    // the inactive ones switched on.
    for (Eigen::Index c = 0; c < guess.size(); ++c) {
      if (guess(c) != 0) {
        guess(c) = static_cast<signed char>(finiteSide(c, -guess(c)));
      } else if (rng.chance(1.0 / 3.0)) {
        guess(c) = static_cast<signed char>(finiteSide(c, randomSide()));
      }
    }
  } else if (start == "random") {
    for (Eigen::Index c = 0; c < guess.size(); ++c) {
      guess(c) = static_cast<signed char>(rng.chance(1.0 / 3.0) ? 0 : finiteSide(c, randomSide()));
    }
  } else if (start == "all active") {
    for (Eigen::Index c = 0; c < guess.size(); ++c) {
      guess(c) = static_cast<signed char>(finiteSide(c, randomSide()));
    }
  } else if (start == "random, infinite sides too") {
    // A guess may name a side the constraint does not have (±infinity):
    // qp_solver.hpp promises that a wrong guess never costs correctness.
    for (Eigen::Index c = 0; c < guess.size(); ++c) {
      guess(c) = static_cast<signed char>(rng.integer(-1, 1));
    }
  } else if (start == "all upper, infinite sides too") {
    guess.setConstant(1);
  }
  if (start != "cold") warm.setWarmStart(guess);
  REQUIRE(qptest::solveWith(warm, qp) == QpStatus::Optimal);
  CHECK(warm.info().warm_started == (start != "cold"));
  CHECK(relativeDistance(warm.solution(), cold.solution()) <= 1e-9);
  const qptest::SolverOutput out = qptest::readOutput(warm, QpStatus::Optimal, qp.m());
  qptest::checkKkt(qptest::kktResiduals(qp, out), 1e-8);
  if (start == "cold solution") {
    // Starting from the answer, nothing needs to change.
    CHECK(warm.info().iterations == 0);
  }
  // The warm start is consumed: the next solve is cold again.
  REQUIRE(qptest::solveWith(warm, qp) == QpStatus::Optimal);
  CHECK_FALSE(warm.info().warm_started);
  CHECK(relativeDistance(warm.solution(), cold.solution()) <= 1e-12);
}

TEST_CASE("QP random: fixed-size and dynamic solvers agree", "[qp][random][fixed-size]") {
  const int seed = GENERATE(range(0, 60));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 500000u);
  qptest::RandomQpOptions o;
  o.n = 6;
  o.m_eq = rng.integer(0, 1);
  o.m_ineq = rng.integer(0, 5 - o.m_eq);
  o.condition = std::pow(10.0, rng.uniform(0.0, 3.0));
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  CAPTURE(qp.m());

  mpc::QpSolver<double, 6, 5> fixed;
  mpc::QpSolver<double> dynamic(6, 5);
  REQUIRE(fixed.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(dynamic.setHessian(qp.H) == QpSetupStatus::Success);
  const QpStatus a = qptest::solveWith(fixed, qp);
  const QpStatus b = qptest::solveWith(dynamic, qp);
  REQUIRE(a == QpStatus::Optimal);
  CHECK(b == a);
  CHECK(relativeDistance(fixed.solution(), dynamic.solution()) <= 1e-12);
  CHECK(fixed.info().iterations == dynamic.info().iterations);
  for (int c = 0; c < 6 + qp.m(); ++c) CHECK(fixed.activeSet()(c) == dynamic.activeSet()(c));

  // The fixed-size float solver on the rounded data, against the double answer.
  const QpData<float> qpf = qp.cast<float>();
  mpc::QpSolver<float, 6, 5> single;
  if (o.condition <= 100.0) {
    REQUIRE(single.setHessian(qpf.H) == QpSetupStatus::Success);
    REQUIRE(qptest::solveWith(single, qpf) == QpStatus::Optimal);
    CHECK(relativeDistance(single.solution().cast<double>(), fixed.solution()) <= 1e-3);
  }
}

TEST_CASE("QP random: a copied solver is independent of its source", "[qp][random][copy]") {
  // The solver's algorithm works on views of its storage (detail::QpCore);
  // a copy must view its own storage, not the source's.
  const int seed = GENERATE(range(0, 20));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 700000u);
  const qptest::RandomQpOptions o = drawOptions(rng, seed, 12, 8, 2.0);
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  const QpData<double> other = qptest::randomFeasibleQp(rng, o);  // same sizes, other data
  CAPTURE(qp.n(), qp.m());

  auto source =
      std::make_unique<mpc::QpSolver<double, Eigen::Dynamic, Eigen::Dynamic>>(qp.n(), qp.m());
  REQUIRE(source->setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(*source, qp) == QpStatus::Optimal);
  const qptest::SolverOutput expected = qptest::readOutput(*source, QpStatus::Optimal, qp.m());
  source->setWarmStart(source->activeSet());

  mpc::QpSolver<double> constructed(*source);
  mpc::QpSolver<double> assigned(1, 0);
  assigned = *source;
  // Re-factor the source on other data, then destroy it: neither copy may notice.
  REQUIRE(source->setHessian(other.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(*source, other) == QpStatus::Optimal);
  source.reset();

  for (mpc::QpSolver<double>* copy : {&constructed, &assigned}) {
    CHECK(copy->numVars() == qp.n());
    CHECK(copy->solution() == expected.x);
    REQUIRE(qptest::solveWith(*copy, qp) == QpStatus::Optimal);
    CHECK(copy->info().warm_started);  // the pending warm start came along
    CHECK(relativeDistance(copy->solution(), expected.x) <= 1e-10);
    CHECK(qptest::readOutput(*copy, QpStatus::Optimal, qp.m()).sides == expected.sides);
  }
}

// H⁻¹Aᵀ, the caller-supplied row directions. Eigen's triangular solve binds a
// null reference on an empty right-hand side (UBSan), so a problem without
// rows gets an empty n×0 matrix.
namespace {
Eigen::MatrixXd rowDirections(const QpData<double>& qp) {
  if (qp.m() == 0) return Eigen::MatrixXd(qp.n(), 0);
  return qp.H.llt().solve(qp.A.transpose());
}
}  // namespace

TEST_CASE("QP random: caller-supplied row directions give the same answer",
          "[qp][random][directions]") {
  // qp_solver.hpp: solve(..., row_directions = H⁻¹Aᵀ) returns "the same result
  // either way".
  const int seed = GENERATE(range(0, 60));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 600000u);
  qptest::RandomQpOptions o = drawOptions(rng, seed, 30, 20, 3.0);
  if (seed % 2 == 1) o.blocks = 3;
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  CAPTURE(qp.n(), qp.m());
  const Eigen::MatrixXd directions = rowDirections(qp);

  mpc::QpSolver<double> plain(qp.n(), qp.m());
  mpc::QpSolver<double> given(qp.n(), qp.m());
  REQUIRE(plain.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(given.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(plain, qp) == QpStatus::Optimal);
  REQUIRE(given.solveWithDirections(qp.f, qp.lb, qp.ub, qp.A, qp.lA, qp.uA, directions) ==
          QpStatus::Optimal);
  CHECK(relativeDistance(given.solution(), plain.solution()) <= 1e-10);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(given, QpStatus::Optimal, qp.m())),
                   1e-8);
}

TEST_CASE("QP random: rows read in place or copied give the same answer", "[qp][random][layout]") {
  // The solver reads every stored A in place: contiguous rows (a row-major A,
  // or the transpose of column-major rows, the planner's storage) by rows, a
  // column-major A by columns. The contiguous layouts run the same arithmetic,
  // so they agree to the last bit; the column-major one sums in another order
  // and agrees to rounding. The caller's matrices must come back unchanged.
  const int seed = GENERATE(range(0, 24));
  CAPTURE(seed);
  Rng rng(static_cast<std::uint64_t>(seed) + 700000u);
  qptest::RandomQpOptions o = drawOptions(rng, seed, 24, 12, 3.0);
  o.blocks = 1 + seed % 3;
  const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  CAPTURE(qp.n(), qp.m());
  const Eigen::MatrixXd directions = rowDirections(qp);
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMajor a_row_major = qp.A;
  const Eigen::MatrixXd a_transposed = qp.A.transpose();
  // Rows inside a larger buffer, as the planner keeps them (capacity > m).
  Eigen::MatrixXd a_store = Eigen::MatrixXd::Constant(qp.n(), qp.m() + 3, 7.0);
  a_store.leftCols(qp.m()) = a_transposed;
  Eigen::MatrixXd d_store = Eigen::MatrixXd::Constant(qp.n(), qp.m() + 3, -5.0);
  d_store.leftCols(qp.m()) = directions;

  mpc::QpSolver<double> solver(qp.n(), qp.m());
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(solver, qp) == QpStatus::Optimal);  // column-major, by columns
  const Eigen::VectorXd by_columns = solver.solution();
  REQUIRE(solver.solve(qp.f, qp.lb, qp.ub, a_row_major, qp.lA, qp.uA) == QpStatus::Optimal);
  const Eigen::VectorXd reference = solver.solution();
  CHECK(relativeDistance(by_columns, reference) <= 1e-10);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(solver, QpStatus::Optimal, qp.m())),
                   1e-8);
  auto agrees = [&](QpStatus status) {
    REQUIRE(status == QpStatus::Optimal);
    CHECK(solver.solution() == reference);
  };
  agrees(solver.solve(qp.f, qp.lb, qp.ub, a_row_major, qp.lA, qp.uA));
  agrees(solver.solve(qp.f, qp.lb, qp.ub, a_transposed.transpose(), qp.lA, qp.uA));
  agrees(solver.solve(qp.f, qp.lb, qp.ub, a_store.leftCols(qp.m()).transpose(), qp.lA, qp.uA));
  // Directions: in place, and in a larger buffer.
  const QpStatus given =
      solver.solveWithDirections(qp.f, qp.lb, qp.ub, a_row_major, qp.lA, qp.uA, directions);
  REQUIRE(given == QpStatus::Optimal);
  const Eigen::VectorXd with_directions = solver.solution();
  CHECK(relativeDistance(with_directions, reference) <= 1e-10);
  auto agrees_given = [&](QpStatus status) {
    REQUIRE(status == QpStatus::Optimal);
    CHECK(solver.solution() == with_directions);
  };
  agrees_given(solver.solveWithDirections(qp.f, qp.lb, qp.ub, a_store.leftCols(qp.m()).transpose(),
                                          qp.lA, qp.uA, d_store.leftCols(qp.m())));
  CHECK(a_store.rightCols(3).isConstant(7.0));
  CHECK(d_store.rightCols(3).isConstant(-5.0));
  CHECK(a_store.leftCols(qp.m()) == a_transposed);
}

TEST_CASE("QP random: equal diagonal blocks of H share one inverse block", "[qp][random][blocks]") {
  // H = blockdiag(B, …, B, C) with the variables interleaved as the MPC's
  // (stage-major: x, y, z of a stage together). The solver multiplies the
  // equal blocks' parts together, in panels of 32 and 8 rows and a scalar
  // tail, and three at a time: sizes and counts are chosen to hit every
  // branch. x₀ must match an independent solve, and a bounded problem its KKT
  // conditions.
  const int size = GENERATE(2, 7, 8, 9, 31, 32, 33, 41, 70);
  const int twins = GENERATE(2, 3, 4, 5);
  CAPTURE(size, twins);
  Rng rng(static_cast<std::uint64_t>(size * 10 + twins) + 800000u);
  const Eigen::MatrixXd shared = qptest::randomSpd(rng, size, 1e3);
  const Eigen::MatrixXd other = qptest::randomSpd(rng, size, 1e2);
  const int blocks = twins + 1;
  const int n = blocks * size;
  QpData<double> qp = qptest::emptyQp(n, 0);
  qp.H.setZero();
  for (int b = 0; b < blocks; ++b) {
    const Eigen::MatrixXd& block = b == 1 ? other : shared;  // the different one inside the run
    for (int i = 0; i < size; ++i) {
      for (int j = 0; j < size; ++j) qp.H(i * blocks + b, j * blocks + b) = block(i, j);
    }
  }
  qp.f = rng.normalVector(n);
  mpc::QpSolver<double> solver(n, 0);
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(solver, qp) == QpStatus::Optimal);
  const Eigen::VectorXd x0 = qp.H.llt().solve(-qp.f);
  CHECK(relativeDistance(solver.solution(), x0) <= 1e-12 * 1e3);

  qp.lb = (x0.array().abs() * 0.5).matrix() * -1.0;
  qp.ub = x0.cwiseAbs() * 0.5;
  REQUIRE(qptest::solveWith(solver, qp) == QpStatus::Optimal);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(solver, QpStatus::Optimal, 0)),
                   1e-8);
  // The reported objective and dual residual use Hx, also formed block by
  // block (from H reordered like H⁻¹): against the dense product.
  {
    const Eigen::VectorXd& x = solver.solution();
    const Eigen::VectorXd hx = qp.H * x;
    const double objective = 0.5 * x.dot(hx) + qp.f.dot(x);
    const double residual = (hx + qp.f + solver.boundMultipliers()).cwiseAbs().maxCoeff();
    const double scale = 1.0 + qp.f.cwiseAbs().maxCoeff() + hx.cwiseAbs().maxCoeff();
    CHECK(solver.info().objective == Approx(objective).epsilon(1e-12).margin(1e-12));
    CHECK(solver.info().dual_residual <= 1e-10 * scale);
    CHECK(std::abs(solver.info().dual_residual - residual) <= 1e-10 * scale);
  }

  // Rows shaped like obstacle rows: row r touches the first k_r stages only
  // (H⁻¹a then skips the trailing zeros of every block), one of them none.
  // The solver's own H⁻¹a must give what an independent solve gives.
  const int m = 4;
  qp.A = Eigen::MatrixXd::Zero(m, n);
  for (int r = 0; r < m; ++r) {
    const int stages = r == 0 ? 0 : rng.integer(1, size);
    qp.A.row(r).head(stages * blocks) = rng.normalVector(stages * blocks).transpose();
  }
  qp.lA = Eigen::VectorXd::Constant(m, -qptest::kInf);
  qp.uA = Eigen::VectorXd::Constant(m, 0.01);  // x = 0 is feasible; most rows bind
  const Eigen::MatrixXd directions = qp.H.llt().solve(qp.A.transpose());
  mpc::QpSolver<double> with_rows(n, m);
  REQUIRE(with_rows.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(with_rows.solveWithDirections(qp.f, qp.lb, qp.ub, qp.A, qp.lA, qp.uA, directions) ==
          QpStatus::Optimal);
  const Eigen::VectorXd given = with_rows.solution();
  REQUIRE(qptest::solveWith(with_rows, qp) == QpStatus::Optimal);
  CHECK(relativeDistance(with_rows.solution(), given) <= 1e-10);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(with_rows, QpStatus::Optimal, m)),
                   1e-8);
}
