// Inputs the solver must refuse, and how: NaN/Inf, crossed limits, wrong
// sizes, asymmetric or non-positive-definite H, solve before setHessian.
// qp_solver.hpp: setHessian returns InvalidInput (size, NaN/Inf, asymmetry)
// or NotPositiveDefinite (not PD, or condition > settings.max_condition);
// solve returns InvalidInput until setHessian succeeds and for bad vectors,
// with a zero (finite) solution.
#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Cholesky>

#include <limits>
#include <string>

namespace {

using mpc::QpSetupStatus;
using mpc::QpStatus;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A valid problem (n = 3, m = 2) that the tests spoil one entry at a time:
/// min ½xᵀHx + fᵀx with −1 ≤ x ≤ 1 and rows −1 ≤ x₁ + x₂ ≤ 1, x₂ − x₃ ≥ −2.
struct GoodProblem {
  Mat H = (Mat(3, 3) << 4, 1, 0, 1, 3, 1, 0, 1, 2).finished();
  Vec f = (Vec(3) << 1, -2, 0.5).finished();
  Vec lb = Vec::Constant(3, -1);
  Vec ub = Vec::Constant(3, 1);
  Mat A = (Mat(2, 3) << 1, 1, 0, 0, 1, -1).finished();
  Vec lA = (Vec(2) << -1, -2).finished();
  Vec uA = (Vec(2) << 1, kInf).finished();
};

/// The solution is finite, zero, multipliers zero, and info agrees.
template <typename Solver>
void checkRefused(const Solver& solver, QpStatus status, QpStatus expected) {
  CHECK(status == expected);
  CHECK(solver.info().status == status);
  CHECK(solver.solution().allFinite());
  CHECK(solver.solution().isZero(0));
  CHECK(solver.boundMultipliers().isZero(0));
  CHECK(solver.rowMultipliers().allFinite());
}

template <typename Solver>
QpStatus solveGood(Solver& solver, const GoodProblem& p) {
  return solver.solve(p.f, p.lb, p.ub, p.A, p.lA, p.uA);
}

}  // namespace

TEST_CASE("QP bad input: the unspoilt problem solves", "[qp][bad-input]") {
  // The baseline of every case below: with nothing spoilt, Optimal.
  const GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
  qptest::QpData<double> qp{p.H, p.f, p.lb, p.ub, p.A, p.lA, p.uA};
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(solver, QpStatus::Optimal, 2)),
                   1e-12);
}

TEST_CASE("QP bad input: solve before setHessian", "[qp][bad-input]") {
  // Expected InvalidInput because the doc says so until setHessian succeeds.
  const GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  CHECK(solver.info().status == QpStatus::NotRun);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
  checkRefused(solver, solver.solve(p.f, p.lb, p.ub), QpStatus::InvalidInput);

  mpc::QpSolver<double, 3, 2> fixed;
  checkRefused(fixed, solveGood(fixed, p), QpStatus::InvalidInput);
}

TEST_CASE("QP bad input: NaN or Inf in H", "[qp][bad-input]") {
  const GoodProblem p;
  const double bad = GENERATE(as<double>{}, kNaN, kInf, -kInf);
  const std::string entry =
      GENERATE(as<std::string>{}, "diagonal", "off-diagonal pair", "one off-diagonal");
  CAPTURE(bad, entry);
  Mat H = p.H;
  if (entry == "diagonal") H(1, 1) = bad;
  if (entry == "off-diagonal pair") H(1, 2) = H(2, 1) = bad;
  if (entry == "one off-diagonal") H(2, 0) = bad;
  mpc::QpSolver<double> solver(3, 2);
  CHECK(solver.setHessian(H) == QpSetupStatus::InvalidInput);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
}

TEST_CASE("QP bad input: H not symmetric", "[qp][bad-input]") {
  const GoodProblem p;
  Mat H = p.H;
  H(0, 1) += 0.5;  // positive definite still, but H ≠ Hᵀ
  mpc::QpSolver<double> solver(3, 2);
  CHECK(solver.setHessian(H) == QpSetupStatus::InvalidInput);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
  // Rounding-level asymmetry is accepted.
  H = p.H;
  H(0, 1) += 1e-15;
  CHECK(solver.setHessian(H) == QpSetupStatus::Success);
}

TEST_CASE("QP bad input: H not positive definite", "[qp][bad-input]") {
  const GoodProblem p;
  Mat H;
  const std::string kind = GENERATE(as<std::string>{}, "indefinite", "negative definite",
                                    "singular", "zero", "nearly singular", "rank one");
  CAPTURE(kind);
  if (kind == "indefinite") {
    H = (Mat(3, 3) << 1, 2, 0, 2, 1, 0, 0, 0, 1).finished();  // eigenvalues 3, −1, 1
  } else if (kind == "negative definite") {
    H = -p.H;
  } else if (kind == "singular") {
    H = (Mat(3, 3) << 1, 1, 0, 1, 1, 0, 0, 0, 1).finished();  // eigenvalue 0
  } else if (kind == "zero") {
    H = Mat::Zero(3, 3);
  } else if (kind == "nearly singular") {
    // Condition 1e13 > max_condition = 1e12: Cholesky succeeds, the answer
    // would not, so the solver must refuse.
    H = Vec((Vec(3) << 1, 1, 1e-13).finished()).asDiagonal();
  } else {
    const Vec v = (Vec(3) << 1, 2, 3).finished();
    H = v * v.transpose();
  }
  mpc::QpSolver<double> solver(3, 2);
  CHECK(solver.setHessian(H) == QpSetupStatus::NotPositiveDefinite);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);

  // A refused H also withdraws a previously accepted one: never a stale answer.
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
  CHECK(solver.setHessian(H) == QpSetupStatus::NotPositiveDefinite);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
}

TEST_CASE("QP bad input: conditioning limit follows the settings", "[qp][bad-input]") {
  // diag(1, 1e-8): condition 1e8. Expected Optimal at the default limit
  // (1e12), NotPositiveDefinite when the limit is lowered to 1e6.
  const Mat H = Vec((Vec(2) << 1, 1e-8).finished()).asDiagonal();
  mpc::QpSolver<double> solver(2, 0);
  CHECK(solver.setHessian(H) == QpSetupStatus::Success);
  solver.settings.max_condition = 1e6;
  CHECK(solver.setHessian(H) == QpSetupStatus::NotPositiveDefinite);

  // float: the default limit is 1e6, so diag(1, 1e-7) is refused.
  mpc::QpSolver<float> single(2, 0);
  const Eigen::MatrixXf Hf = Eigen::Vector2f(1.0f, 1e-7f).asDiagonal();
  CHECK(single.setHessian(Hf) == QpSetupStatus::NotPositiveDefinite);
  const Eigen::VectorXf zero = Eigen::VectorXf::Zero(2);
  CHECK(single.solve(zero, zero, zero) == QpStatus::InvalidInput);
  CHECK(single.solution().allFinite());
}

TEST_CASE("QP bad input: NaN or Inf in f, A", "[qp][bad-input]") {
  GoodProblem p;
  const double bad = GENERATE(as<double>{}, kNaN, kInf, -kInf);
  const std::string where = GENERATE(as<std::string>{}, "f", "A");
  CAPTURE(bad, where);
  if (where == "f") {
    p.f(1) = bad;
  } else {
    p.A(1, 2) = bad;
  }
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
  // The solver is not poisoned: the good problem solves next.
  REQUIRE(solveGood(solver, GoodProblem{}) == QpStatus::Optimal);
}

TEST_CASE("QP bad input: limits", "[qp][bad-input]") {
  // −inf lower and +inf upper sides are legal (a missing side); NaN anywhere,
  // +inf as a lower or −inf as an upper side, and crossed limits are not.
  GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);

  SECTION("legal infinities") {
    p.lb(0) = -kInf;
    p.ub(1) = kInf;
    p.lA(0) = -kInf;
    p.uA(0) = kInf;
    CHECK(solveGood(solver, p) == QpStatus::Optimal);
    CHECK(solver.solution().allFinite());
  }
  SECTION("equal limits are equalities, not errors") {
    p.lb(2) = p.ub(2) = 0.25;
    p.lA(0) = p.uA(0) = 0.5;
    REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
    CHECK(solver.solution()(2) == 0.25);
    CHECK(solver.solution()(0) + solver.solution()(1) == Approx(0.5).epsilon(1e-12));
  }
  SECTION("refused") {
    const std::string spoil =
        GENERATE(as<std::string>{}, "lb NaN", "ub NaN", "lb +inf", "ub -inf", "lb > ub", "lA NaN",
                 "uA NaN", "lA +inf", "uA -inf", "lA > uA", "lb = ub = +inf", "lA = uA = -inf");
    CAPTURE(spoil);
    if (spoil == "lb NaN") p.lb(1) = kNaN;
    if (spoil == "ub NaN") p.ub(1) = kNaN;
    if (spoil == "lb +inf") p.lb(1) = kInf;
    if (spoil == "ub -inf") p.ub(1) = -kInf;
    if (spoil == "lb > ub") p.lb(1) = 1.5;
    if (spoil == "lA NaN") p.lA(1) = kNaN;
    if (spoil == "uA NaN") p.uA(1) = kNaN;
    if (spoil == "lA +inf") p.lA(1) = kInf;
    if (spoil == "uA -inf") p.uA(1) = -kInf;
    if (spoil == "lA > uA") p.lA(0) = 1.0 + 1e-12;
    if (spoil == "lb = ub = +inf") p.lb(0) = p.ub(0) = kInf;
    if (spoil == "lA = uA = -inf") p.lA(0) = p.uA(0) = -kInf;
    // First a good solve, so that a stale solution would show.
    REQUIRE(solveGood(solver, GoodProblem{}) == QpStatus::Optimal);
    checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
  }
}

TEST_CASE("QP bad input: wrong sizes", "[qp][bad-input]") {
  const GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  const Vec v2 = Vec::Zero(2);
  const Vec v4 = Vec::Zero(4);
  const Vec r1 = Vec::Zero(1);
  const Vec r3 = Vec::Zero(3);

  SECTION("H of the wrong size") {
    CHECK(solver.setHessian(Mat::Identity(2, 2)) == QpSetupStatus::InvalidInput);
    checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
    CHECK(solver.setHessian(Mat::Identity(3, 4)) == QpSetupStatus::InvalidInput);
    CHECK(solver.setHessian(Mat::Identity(4, 4)) == QpSetupStatus::InvalidInput);
  }
  SECTION("vectors of the wrong size") {
    const std::string which = GENERATE(as<std::string>{}, "f short", "f long", "lb short",
                                       "ub long", "A columns", "lA short", "uA long");
    const Mat wide = Mat::Zero(2, 4);
    CAPTURE(which);
    QpStatus status = QpStatus::NotRun;
    if (which == "f short") status = solver.solve(v2, p.lb, p.ub, p.A, p.lA, p.uA);
    if (which == "f long") status = solver.solve(v4, p.lb, p.ub, p.A, p.lA, p.uA);
    if (which == "lb short") status = solver.solve(p.f, v2, p.ub, p.A, p.lA, p.uA);
    if (which == "ub long") status = solver.solve(p.f, p.lb, v4, p.A, p.lA, p.uA);
    if (which == "A columns") status = solver.solve(p.f, p.lb, p.ub, wide, p.lA, p.uA);
    if (which == "lA short") status = solver.solve(p.f, p.lb, p.ub, p.A, r1, p.uA);
    if (which == "uA long") status = solver.solve(p.f, p.lb, p.ub, p.A, p.lA, r3);
    checkRefused(solver, status, QpStatus::InvalidInput);
    // Bounds-only overload with a wrong size too.
    checkRefused(solver, solver.solve(v2, p.lb, p.ub), QpStatus::InvalidInput);
  }
  SECTION("more rows than max_rows") {
    const Mat A3 = Mat::Identity(3, 3);
    const Vec lo = Vec::Constant(3, -1);
    const Vec hi = Vec::Constant(3, 1);
    checkRefused(solver, solver.solve(p.f, p.lb, p.ub, A3, lo, hi), QpStatus::InvalidInput);
    // A fixed-size solver with run-time sized arguments checks the same.
    mpc::QpSolver<double, 3, 2> fixed;
    REQUIRE(fixed.setHessian(p.H) == QpSetupStatus::Success);
    checkRefused(fixed, fixed.solve(p.f, p.lb, p.ub, A3, lo, hi), QpStatus::InvalidInput);
    checkRefused(fixed, fixed.solve(v4, p.lb, p.ub, p.A, p.lA, p.uA), QpStatus::InvalidInput);
    // Fewer rows than the capacity are fine.
    CHECK(fixed.solve(p.f, p.lb, p.ub, p.A.topRows(1), p.lA.head(1), p.uA.head(1)) ==
          QpStatus::Optimal);
  }
  SECTION("a warm start of the wrong size is ignored") {
    mpc::QpSolver<double>::ActiveSet wrong = mpc::QpSolver<double>::ActiveSet::Ones(7);
    solver.setWarmStart(wrong);
    REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
    CHECK_FALSE(solver.info().warm_started);
  }
}

TEST_CASE("QP bad input: caller-supplied row directions", "[qp][bad-input][directions]") {
  // The directions overload takes H⁻¹Aᵀ (n×m); a wrong size or a NaN/Inf
  // entry is InvalidInput like any other bad input.
  GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  Mat directions = p.H.llt().solve(p.A.transpose());
  REQUIRE(solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, directions) ==
          QpStatus::Optimal);
  const Mat wrong_rows = Mat::Zero(2, 2);
  const Mat wrong_cols = Mat::Zero(3, 1);
  checkRefused(solver, solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, wrong_rows),
               QpStatus::InvalidInput);
  checkRefused(solver, solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, wrong_cols),
               QpStatus::InvalidInput);
  directions(1, 1) = kNaN;
  checkRefused(solver, solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, directions),
               QpStatus::InvalidInput);
  directions(1, 1) = kInf;
  checkRefused(solver, solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, directions),
               QpStatus::InvalidInput);
}

TEST_CASE("QP bad input: settings it cannot honour are refused", "[qp][bad-input]") {
  // A negative tolerance made every allowance negative, so that any violation passed the
  // acceptance tests (found by a review); the planner checked its own, the solver did not.
  GoodProblem p;
  mpc::QpSolver<double> solver(3, 2);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
  const mpc::QpSettings<double> good;
  const auto refused = [&](const auto& spoil) {
    solver.settings = good;
    spoil(solver.settings);
    checkRefused(solver, solveGood(solver, p), QpStatus::InvalidInput);
  };
  refused([](auto& s) { s.primal_tolerance = -1.0; });
  refused([](auto& s) { s.dual_tolerance = kNaN; });
  refused([](auto& s) { s.inaccurate_ratio = 0.0; });
  refused([](auto& s) { s.pivot_tolerance = kInf; });
  refused([](auto& s) { s.max_condition = -1.0; });
  refused([](auto& s) { s.max_iterations = -1; });
  refused([](auto& s) { s.max_rebuilds = -2; });
  refused([](auto& s) { s.refinement_steps = -1; });
  solver.settings = good;
  CHECK(solveGood(solver, p) == QpStatus::Optimal);
}

TEST_CASE("QP bad input: warm starts read sides by sign, and a refused one cancels",
          "[qp][bad-input]") {
  // A floating-point warm start was cast to signed char: NaN or 10¹⁰ is undefined
  // behaviour. A wrong length left an earlier warm start pending.
  GoodProblem p;
  mpc::QpSolver<double> reference(3, 2), solver(3, 2);
  REQUIRE(reference.setHessian(p.H) == QpSetupStatus::Success);
  REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
  REQUIRE(solveGood(reference, p) == QpStatus::Optimal);
  const Eigen::Matrix<signed char, Eigen::Dynamic, 1> sides = reference.activeSet();
  Vec junk(5);
  for (int c = 0; c < 5; ++c) {
    junk(c) = sides(c) > 0 ? 1e10 : (sides(c) < 0 ? -0.25 : kNaN);
  }
  REQUIRE(reference.setWarmStart(sides) == QpSetupStatus::Success);
  REQUIRE(solver.setWarmStart(junk) == QpSetupStatus::Success);
  REQUIRE(solveGood(reference, p) == QpStatus::Optimal);
  REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
  CHECK(solver.info().warm_started);
  CHECK(solver.info().iterations == reference.info().iterations);
  CHECK(solver.solution() == reference.solution());

  REQUIRE(solver.setWarmStart(sides) == QpSetupStatus::Success);
  CHECK(solver.setWarmStart(Vec::Zero(4)) == QpSetupStatus::InvalidInput);
  REQUIRE(solveGood(solver, p) == QpStatus::Optimal);
  CHECK_FALSE(solver.info().warm_started);
}

TEST_CASE("QP bad input: one variable's directions in any storage order", "[qp][bad-input]") {
  // For n = 1 a 1×m matrix is stored row-major by Eigen: its columns, one entry each,
  // are contiguous, and were refused as if they were not.
  mpc::QpSolver<double> solver(1, 2);
  REQUIRE(solver.setHessian(Mat::Constant(1, 1, 2.0)) == QpSetupStatus::Success);
  const Vec f = Vec::Constant(1, -4.0), lb = Vec::Constant(1, -10), ub = Vec::Constant(1, 10);
  const Mat a = (Mat(2, 1) << 1.0, -1.0).finished();
  const Vec la = (Vec(2) << -kInf, -0.5).finished(), ua = (Vec(2) << 0.5, kInf).finished();
  const Eigen::RowVector2d directions(0.5, -0.5);  // H⁻¹Aᵀ
  REQUIRE(solver.solveWithDirections(f, lb, ub, a, la, ua, directions) == QpStatus::Optimal);
  CHECK(solver.solution()(0) == Approx(0.5));
}

TEST_CASE("QP bad input: an H that grows the workspace keeps the last answer and warm start",
          "[qp][bad-input]") {
  // Beyond MaxBlock setHessian moves to a workspace for any H; the answer and a pending
  // warm start stayed in the old one (solution() read zero, the warm start was dropped).
  mpc::QpSolver<double, 4, 0, 2> solver;
  const Eigen::Vector4d f(-1, -2, -3, -4), lb = Eigen::Vector4d::Constant(-1),
                                           ub = Eigen::Vector4d::Constant(1);
  REQUIRE(solver.setHessian(Eigen::Matrix4d::Identity()) == QpSetupStatus::Success);
  REQUIRE(solver.solve(f, lb, ub) == QpStatus::Optimal);
  const Eigen::Vector4d x = solver.solution();
  const Eigen::Matrix<signed char, 4, 1> sides = solver.activeSet();
  REQUIRE(solver.setWarmStart(sides) == QpSetupStatus::Success);
  const Eigen::Matrix4d dense = Eigen::Matrix4d::Constant(0.5) + Eigen::Matrix4d::Identity();
  REQUIRE(solver.setHessian(dense) == QpSetupStatus::Success);
  REQUIRE(solver.maxBlock() == 4);
  CHECK(solver.solution() == x);
  CHECK(solver.activeSet() == sides);
  REQUIRE(solver.solve(f, lb, ub) == QpStatus::Optimal);
  CHECK(solver.info().warm_started);
}

TEST_CASE("QP bad input: float solver refuses the same inputs", "[qp][bad-input][float]") {
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const GoodProblem p;
  const Eigen::MatrixXf H = p.H.cast<float>();
  Eigen::VectorXf f = p.f.cast<float>();
  Eigen::VectorXf lb = p.lb.cast<float>();
  Eigen::VectorXf ub = p.ub.cast<float>();
  mpc::QpSolver<float, 3, 1> solver;
  REQUIRE(solver.setHessian(H) == QpSetupStatus::Success);
  REQUIRE(solver.solve(f, lb, ub) == QpStatus::Optimal);
  f(0) = nan;
  checkRefused(solver, solver.solve(f, lb, ub), QpStatus::InvalidInput);
  f = p.f.cast<float>();
  lb(0) = inf;
  checkRefused(solver, solver.solve(f, lb, ub), QpStatus::InvalidInput);
  lb = p.lb.cast<float>();
  ub(2) = -2.0f;
  checkRefused(solver, solver.solve(f, lb, ub), QpStatus::InvalidInput);
  Eigen::MatrixXf bad_h = H;
  bad_h(1, 1) = -1.0f;
  CHECK(solver.setHessian(bad_h) == QpSetupStatus::NotPositiveDefinite);
  checkRefused(solver, solver.solve(f, lb, p.ub.cast<float>()), QpStatus::InvalidInput);
}
