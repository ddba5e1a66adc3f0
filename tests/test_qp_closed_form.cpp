// Tiny QPs whose answer is worked out by hand (eiquadprog-style): each case
// states the problem, the expected answer and why, then checks the status,
// objective, solution, multipliers and active sides. Degenerate cases follow
// (duplicate, parallel, zero and dependent rows; over-determined vertices).
#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

namespace {

using mpc::QpSetupStatus;
using mpc::QpSide;
using mpc::QpStatus;
using qptest::kInf;
using qptest::QpData;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

/// One solve and what it returned.
struct Run {
  QpStatus status = QpStatus::NotRun;
  qptest::SolverOutput out;
  mpc::QpInfo<double> info;
};

template <typename Solver>
Run runOn(Solver& solver, const QpData<double>& qp) {
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  Run run;
  run.status = qptest::solveWith(solver, qp);
  run.out = qptest::readOutput(solver, run.status, qp.m());
  run.info = solver.info();
  CHECK(run.info.status == run.status);
  CHECK(run.out.x.allFinite());
  return run;
}

/// Solves with the dynamic solver; for n ≤ 3, m ≤ 3 also with the fixed-size
/// solver, which must agree (eiquadprog compares its two solvers the same way).
Run runQp(const QpData<double>& qp, int max_iterations = 0) {
  mpc::QpSolver<double> solver(qp.n(), qp.m());
  solver.settings.max_iterations = max_iterations;
  const Run run = runOn(solver, qp);
  auto crossCheck = [&](auto& fixed) {
    fixed.settings.max_iterations = max_iterations;
    const Run other = runOn(fixed, qp);
    CHECK(other.status == run.status);
    CHECK((other.out.x - run.out.x).cwiseAbs().maxCoeff() <= 1e-12 * (1 + run.out.x.norm()));
  };
  if (qp.n() == 2 && qp.m() <= 3) {
    mpc::QpSolver<double, 2, 3> fixed;
    crossCheck(fixed);
  } else if (qp.n() == 3 && qp.m() <= 3) {
    mpc::QpSolver<double, 3, 3> fixed;
    crossCheck(fixed);
  }
  return run;
}

bool near(const Vec& a, const Vec& b, double tol = 1e-12) {
  return a.size() == b.size() &&
         (a - b).cwiseAbs().maxCoeff() <= tol * (1.0 + b.cwiseAbs().maxCoeff());
}

/// Checks an Optimal run against the hand-worked answer.
void checkExact(const Run& run, const Vec& x, double objective, const Vec& y_bounds,
                const Vec& y_rows, const std::vector<int>& sides) {
  REQUIRE(run.status == QpStatus::Optimal);
  CHECK(near(run.out.x, x));
  CHECK(run.info.objective == Approx(objective).epsilon(1e-12).margin(1e-12));
  CHECK(near(run.out.y_bounds, y_bounds));
  if (y_rows.size() > 0) CHECK(near(run.out.y_rows, y_rows));
  CHECK(run.out.sides == sides);
  CHECK(run.info.primal_residual <= 1e-12);
  CHECK(run.info.dual_residual <= 1e-12);
}

Vec vec(std::initializer_list<double> values) {
  Vec v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double value : values) v(i++) = value;
  return v;
}

/// A problem with H, f and the given bounds and rows (A as a list of rows).
QpData<double> makeQp(const Mat& H, const Vec& f, const Vec& lb, const Vec& ub, const Mat& A,
                      const Vec& lA, const Vec& uA) {
  QpData<double> qp;
  qp.H = H;
  qp.f = f;
  qp.lb = lb;
  qp.ub = ub;
  qp.A = A;
  qp.lA = lA;
  qp.uA = uA;
  return qp;
}

Mat rows(int n, std::initializer_list<std::initializer_list<double>> values) {
  Mat a(static_cast<Eigen::Index>(values.size()), n);
  Eigen::Index i = 0;
  for (auto row : values) {
    Eigen::Index j = 0;
    for (double value : row) a(i, j++) = value;
    ++i;
  }
  return a;
}

Vec unbounded(int n, double sign) { return Vec::Constant(n, sign * kInf); }

}  // namespace

TEST_CASE("QP closed form: unconstrained", "[qp][closed-form]") {
  // min ½xᵀHx + fᵀx,  H = [4 1; 1 2],  f = (1, 1).
  // Expected x = −H⁻¹f = (−1/7, −3/7) because H⁻¹ = [2 −1; −1 4]/7, and
  // J = −½ fᵀH⁻¹f = −2/7; no constraint is active, every multiplier is 0, and
  // the solve takes no active-set step.
  const Mat H = rows(2, {{4, 1}, {1, 2}});
  const Vec f = vec({1, 1});
  const Vec x = vec({-1.0 / 7, -3.0 / 7});

  SECTION("no bounds, no rows, bounds-only overload") {
    mpc::QpSolver<double> solver(2, 0);
    REQUIRE(solver.setHessian(H) == QpSetupStatus::Success);
    REQUIRE(solver.solve(f, unbounded(2, -1), unbounded(2, 1)) == QpStatus::Optimal);
    CHECK(near(solver.solution(), x));
    CHECK(solver.info().objective == Approx(-2.0 / 7).epsilon(1e-14));
    CHECK(solver.boundMultipliers().isZero(0));
    CHECK(solver.info().iterations == 0);
    CHECK(solver.info().active_constraints == 0);
    CHECK(solver.numRows() == 0);
  }
  SECTION("inactive bounds and an inactive two-sided row") {
    // Expected the same x because −10 ≤ x ≤ 10 and −5 ≤ x₁ + x₂ ≤ 5 hold at it.
    const Run run = runQp(makeQp(H, f, Vec::Constant(2, -10), Vec::Constant(2, 10),
                                 rows(2, {{1, 1}}), vec({-5}), vec({5})));
    checkExact(run, x, -2.0 / 7, Vec::Zero(2), Vec::Zero(1), {0, 0, 0});
    CHECK(run.info.iterations == 0);
  }
}

TEST_CASE("QP closed form: equality constraints only", "[qp][closed-form]") {
  SECTION("one equality row") {
    // min ½(x₁² + x₂²)  s.t.  x₁ + x₂ = 1.
    // Expected x = (½, ½), J = ¼ because the minimum-norm point of the line is
    // its foot from the origin; y = −½ because Hx + Aᵀy = 0 gives ½ + y = 0.
    const Run run = runQp(makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1),
                                 unbounded(2, 1), rows(2, {{1, 1}}), vec({1}), vec({1})));
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({0.5, 0.5})));
    CHECK(run.info.objective == Approx(0.25).epsilon(1e-14));
    CHECK(near(run.out.y_rows, vec({-0.5})));
    CHECK(run.out.y_bounds.isZero(0));
    CHECK(run.out.sides[0] == 0);
    CHECK(run.out.sides[1] == 0);
    // qp_types.hpp: "equalities report Upper".
    CHECK(run.out.sides[2] == static_cast<int>(QpSide::Upper));
  }
  SECTION("weighted sum, and the same with one variable fixed by its bounds") {
    // min ½(x₁² + 2x₂² + 4x₃²)  s.t.  x₁ + x₂ + x₃ = 7.
    // Expected x = (4, 2, 1), J = 14, y = −4 because stationarity gives
    // x_i = −y/h_i, so −y(1 + ½ + ¼) = 7.
    const Mat H = Vec(vec({1, 2, 4})).asDiagonal();
    const Run run = runQp(makeQp(H, Vec::Zero(3), unbounded(3, -1), unbounded(3, 1),
                                 rows(3, {{1, 1, 1}}), vec({7}), vec({7})));
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({4, 2, 1})));
    CHECK(run.info.objective == Approx(14).epsilon(1e-14));
    CHECK(near(run.out.y_rows, vec({-4})));
    CHECK(run.out.sides[3] == static_cast<int>(QpSide::Upper));

    // Same problem written as x₃ = 1 (lb₃ = ub₃) and x₁ + x₂ = 6.
    // Expected the same x and J; y_row = −4 as before, and y_b₃ = −4 because
    // the third stationarity row reads 4·1 + y_b₃ = 0.
    const Run fixed = runQp(makeQp(H, Vec::Zero(3), vec({-kInf, -kInf, 1}), vec({kInf, kInf, 1}),
                                   rows(3, {{1, 1, 0}}), vec({6}), vec({6})));
    REQUIRE(fixed.status == QpStatus::Optimal);
    CHECK(near(fixed.out.x, vec({4, 2, 1})));
    CHECK(fixed.info.objective == Approx(14).epsilon(1e-14));
    CHECK(near(fixed.out.y_rows, vec({-4})));
    CHECK(near(fixed.out.y_bounds, vec({0, 0, -4})));
    CHECK(fixed.out.sides[2] == static_cast<int>(QpSide::Upper));
    CHECK(fixed.out.sides[3] == static_cast<int>(QpSide::Upper));
  }
}

TEST_CASE("QP closed form: one bound active", "[qp][closed-form]") {
  SECTION("upper bound") {
    // min ½‖x‖² − 2x₁ − x₂  s.t.  0 ≤ x ≤ 1.5.
    // Expected x = (1.5, 1): the unconstrained minimiser (2, 1) leaves the box
    // only in x₁, and with H = I the coordinates are independent. J = ½(2.25 + 1)
    // − 3 − 1 = −2.375; y_b = (0.5, 0) because 1.5 − 2 + y₁ = 0 (positive at an
    // upper side).
    const Run run = runQp(makeQp(Mat::Identity(2, 2), vec({-2, -1}), Vec::Zero(2),
                                 Vec::Constant(2, 1.5), Mat(0, 2), Vec(0), Vec(0)));
    checkExact(run, vec({1.5, 1}), -2.375, vec({0.5, 0}), Vec(0), {1, 0});
    CHECK(run.info.iterations == 1);
  }
  SECTION("lower bound") {
    // min ½‖x‖² + 2x₁ − x₂  s.t.  0 ≤ x ≤ 1.5.
    // Expected x = (0, 1) because the unconstrained x₁ = −2 is clipped to 0;
    // J = ½ − 1 = −0.5; y_b = (−2, 0) because 0 + 2 + y₁ = 0 (negative at a
    // lower side).
    const Run run = runQp(makeQp(Mat::Identity(2, 2), vec({2, -1}), Vec::Zero(2),
                                 Vec::Constant(2, 1.5), Mat(0, 2), Vec(0), Vec(0)));
    checkExact(run, vec({0, 1}), -0.5, vec({-2, 0}), Vec(0), {-1, 0});
  }
}

TEST_CASE("QP closed form: all bounds active", "[qp][closed-form]") {
  SECTION("mixed sides, H = I") {
    // min ½‖x‖² − 5x₁ + 5x₂ − 5x₃  s.t.  −1 ≤ x ≤ 1.
    // Expected x = (1, −1, 1) because the unconstrained (5, −5, 5) is clipped
    // per coordinate; J = 3/2 − 15 = −13.5; y_b = (4, −4, 4) from x_i + f_i + y_i = 0.
    const Run run = runQp(makeQp(Mat::Identity(3, 3), vec({-5, 5, -5}), Vec::Constant(3, -1),
                                 Vec::Constant(3, 1), Mat(0, 3), Vec(0), Vec(0)));
    checkExact(run, vec({1, -1, 1}), -13.5, vec({4, -4, 4}), Vec(0), {1, -1, 1});
  }
  SECTION("coupled H") {
    // min ½xᵀ[2 1; 1 2]x − 10x₁ − 10x₂  s.t.  0 ≤ x ≤ 1.
    // Expected x = (1, 1) because the gradient there, H·1 + f = (−7, −7), points
    // out of the box through both upper bounds: y_b = (7, 7) ≥ 0. J = 3 − 20 = −17.
    const Run run = runQp(makeQp(rows(2, {{2, 1}, {1, 2}}), vec({-10, -10}), Vec::Zero(2),
                                 Vec::Ones(2), Mat(0, 2), Vec(0), Vec(0)));
    checkExact(run, vec({1, 1}), -17, vec({7, 7}), Vec(0), {1, 1});
  }
}

TEST_CASE("QP closed form: one general row active", "[qp][closed-form]") {
  SECTION("lower side") {
    // min ½‖x‖²  s.t.  x₁ + x₂ ≥ 2.
    // Expected x = (1, 1), J = 1, y = −1 because x + (1, 1)y = 0 on the line.
    const Run run = runQp(makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1),
                                 unbounded(2, 1), rows(2, {{1, 1}}), vec({2}), vec({kInf})));
    checkExact(run, vec({1, 1}), 1, Vec::Zero(2), vec({-1}), {0, 0, -1});
  }
  SECTION("upper side") {
    // min ½‖x‖²  s.t.  x₁ + x₂ ≤ −2.  Expected x = (−1, −1), J = 1, y = +1.
    const Run run = runQp(makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1),
                                 unbounded(2, 1), rows(2, {{1, 1}}), vec({-kInf}), vec({-2})));
    checkExact(run, vec({-1, -1}), 1, Vec::Zero(2), vec({1}), {0, 0, 1});
  }
  SECTION("two-sided row at its upper side, bounds inactive") {
    // min ½‖x − (3, 0)‖² (f = (−3, 0))  s.t.  −1 ≤ x₁ − x₂ ≤ 1,  0 ≤ x ≤ 5.
    // Expected x = (2, 1): the projection of (3, 0) on x₁ − x₂ = 1 is
    // (3, 0) − t(1, −1) with 3 − 2t = 1. J = ½·5 − 6 = −3.5; y = 1 because
    // x − (3, 0) = (−1, 1) = −(1, −1)y.
    const Run run = runQp(makeQp(Mat::Identity(2, 2), vec({-3, 0}), Vec::Zero(2),
                                 Vec::Constant(2, 5), rows(2, {{1, -1}}), vec({-1}), vec({1})));
    checkExact(run, vec({2, 1}), -3.5, Vec::Zero(2), vec({1}), {0, 0, 1});
  }
}

TEST_CASE("QP closed form: infeasible", "[qp][closed-form]") {
  QpData<double> qp;
  SECTION("row beyond the box") {
    // x₁ + x₂ ≥ 3 with 0 ≤ x ≤ 1. Expected Infeasible because x₁ + x₂ ≤ 2 on the box.
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), Vec::Zero(2), Vec::Ones(2), rows(2, {{1, 1}}),
                vec({3}), vec({kInf}));
  }
  SECTION("contradictory equalities") {
    // x₁ + x₂ = 1 and x₁ + x₂ = 2. Expected Infeasible because the lines are parallel.
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {1, 1}}), vec({1, 2}), vec({1, 2}));
  }
  SECTION("fixed bound against an equality row") {
    // x₁ = 1 by lb = ub, and the row x₁ = 2. Expected Infeasible.
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), vec({1, -kInf}), vec({1, kInf}),
                rows(2, {{1, 0}}), vec({2}), vec({2}));
  }
  SECTION("opposed rows") {
    // x₁ − x₂ ≥ 1 and x₂ − x₁ ≥ 1. Expected Infeasible because their sum reads 0 ≥ 2.
    qp = makeQp(Mat::Identity(2, 2), vec({1, -1}), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, -1}, {-1, 1}}), vec({1, 1}), vec({kInf, kInf}));
  }
  SECTION("three rows, each pair feasible") {
    // x₁ ≥ 1, x₂ ≥ 1, x₁ + x₂ ≤ 1 (n = 2, no bounds). Expected Infeasible
    // because the first two give x₁ + x₂ ≥ 2; any two of the three are compatible.
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 0}, {0, 1}, {1, 1}}), vec({1, 1, -kInf}), vec({kInf, kInf, 1}));
  }
  const Run run = runQp(qp);
  CHECK(run.status == QpStatus::Infeasible);
  CHECK(run.out.x.allFinite());
  CHECK(run.out.y_bounds.allFinite());
  CHECK(run.out.y_rows.allFinite());
  CHECK_FALSE(qptest::bruteForce(qp).feasible);
}

TEST_CASE("QP closed form: iteration limit", "[qp][closed-form]") {
  // min ½‖x‖² − 5x₁ + 5x₂ − 5x₃  s.t.  −1 ≤ x ≤ 1: all three bounds must
  // enter. Expected exactly 3 active-set changes because with H = I adding a
  // bound moves only its own coordinate, so no bound leaves again; a cap of 1
  // or 2 must stop with IterationLimit, a cap of 3 suffices.
  const QpData<double> qp = makeQp(Mat::Identity(3, 3), vec({-5, 5, -5}), Vec::Constant(3, -1),
                                   Vec::Constant(3, 1), Mat(0, 3), Vec(0), Vec(0));
  const int cap = GENERATE(1, 2);
  CAPTURE(cap);
  const Run limited = runQp(qp, cap);
  CHECK(limited.status == QpStatus::IterationLimit);
  CHECK(limited.out.x.allFinite());
  CHECK(limited.info.iterations >= cap);

  const Run enough = runQp(qp, 3);
  CHECK(enough.status == QpStatus::Optimal);
  CHECK(enough.info.iterations == 3);

  // Settings are read by every solve: the same solver recovers with the default cap.
  mpc::QpSolver<double> solver(3, 0);
  solver.settings.max_iterations = cap;
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  CHECK(qptest::solveWith(solver, qp) == QpStatus::IterationLimit);
  solver.settings.max_iterations = 0;
  CHECK(qptest::solveWith(solver, qp) == QpStatus::Optimal);
  CHECK(near(solver.solution(), vec({1, -1, 1})));
}

// ---------------------------------------------------------------- degenerate

TEST_CASE("QP degenerate: duplicate rows", "[qp][degenerate]") {
  // min ½‖x‖² subject to the constraint x₁ + x₂ ≥ 2 written twice in some form.
  // Expected x = (1, 1), J = 1 because the feasible set is the same half-plane;
  // the copies share the multiplier: Σ_k a_k y_k = −(1, 1).
  QpData<double> qp;
  double weight_second = 1.0;  // a₂ = weight_second · (1, 1)
  SECTION("the same row twice") {
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {1, 1}}), vec({2, 2}), vec({kInf, kInf}));
  }
  SECTION("a two-sided row and its one-sided copy") {
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {1, 1}}), vec({2, 2}), vec({5, kInf}));
  }
  SECTION("a row and a scaled copy") {
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {3, 3}}), vec({2, 6}), vec({kInf, kInf}));
    weight_second = 3.0;
  }
  SECTION("an equality written twice") {
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {1, 1}}), vec({2, 2}), vec({2, 2}));
  }
  SECTION("an equality and an inequality copy") {
    qp = makeQp(Mat::Identity(2, 2), Vec::Zero(2), unbounded(2, -1), unbounded(2, 1),
                rows(2, {{1, 1}, {-1, -1}}), vec({2, -kInf}), vec({2, -2}));
    weight_second = -1.0;
  }
  const Run run = runQp(qp);
  REQUIRE(run.status == QpStatus::Optimal);
  CHECK(near(run.out.x, vec({1, 1})));
  CHECK(run.info.objective == Approx(1).epsilon(1e-12));
  CHECK(run.out.y_rows(0) + weight_second * run.out.y_rows(1) == Approx(-1).epsilon(1e-12));
  qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
}

TEST_CASE("QP degenerate: rows parallel to bounds", "[qp][degenerate]") {
  // min ½‖x‖² + f₁x₁  s.t.  0 ≤ x₁ ≤ 1 (x₂ free) and a row a·x₁ within limits.
  QpData<double> qp = makeQp(Mat::Identity(2, 2), vec({-3, 0}), vec({0, -kInf}), vec({1, kInf}),
                             rows(2, {{1, 0}}), vec({-kInf}), vec({kInf}));
  SECTION("row tighter than the bound") {
    // x₁ ≤ 0.5 as a row, f₁ = −3 pulls x₁ to 3. Expected x₁ = 0.5 with the row
    // active, y_row = 2.5 (0.5 − 3 + y = 0), the bound inactive.
    qp.uA << 0.5;
    checkExact(runQp(qp), vec({0.5, 0}), 0.125 - 1.5, Vec::Zero(2), vec({2.5}), {0, 0, 1});
  }
  SECTION("row looser than the bound") {
    // x₁ ≤ 2: expected x₁ = 1 held by the bound (y_b = 2), the row inactive.
    qp.uA << 2;
    checkExact(runQp(qp), vec({1, 0}), 0.5 - 3, vec({2, 0}), vec({0}), {1, 0, 0});
  }
  SECTION("row equal to the bound") {
    // x₁ ≤ 1 twice (bound and row): expected x₁ = 1, and y_b + y_row = 2 with
    // both ≥ 0, however the solver splits it.
    qp.uA << 1;
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 0})));
    CHECK(run.out.y_bounds(0) + run.out.y_rows(0) == Approx(2).epsilon(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("scaled row tighter than the bound") {
    // 4x₁ ≤ 2, i.e. x₁ ≤ 0.5: expected y_row = 2.5 / 4 = 0.625.
    qp.A << 4, 0;
    qp.uA << 2;
    checkExact(runQp(qp), vec({0.5, 0}), 0.125 - 1.5, Vec::Zero(2), vec({0.625}), {0, 0, 1});
  }
  SECTION("lower row tighter than the lower bound") {
    // f₁ = +3 pulls x₁ to −3; the row x₁ ≥ 0.25 is above lb = 0. Expected
    // x₁ = 0.25, y_row = −3.25 (0.25 + 3 + y = 0), J = 0.03125 + 0.75.
    qp.f << 3, 0;
    qp.lA << 0.25;
    checkExact(runQp(qp), vec({0.25, 0}), 0.03125 + 0.75, Vec::Zero(2), vec({-3.25}), {0, 0, -1});
  }
  SECTION("row fixing a bounded variable inside its bounds") {
    // 0.5 ≤ x₁ ≤ 0.5 as a row: expected x₁ = 0.5, y_row = 2.5, bound inactive.
    qp.lA << 0.5;
    qp.uA << 0.5;
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({0.5, 0})));
    CHECK(near(run.out.y_rows, vec({2.5})));
    CHECK(run.out.y_bounds.isZero(0));
  }
}

TEST_CASE("QP degenerate: zero rows", "[qp][degenerate]") {
  // min ½‖x‖² − x₁ − 2x₂ with 0 ≤ x ≤ 10 (inactive) and a row 0·x within limits.
  QpData<double> qp = makeQp(Mat::Identity(2, 2), vec({-1, -2}), Vec::Zero(2), Vec::Constant(2, 10),
                             Mat::Zero(2, 2), vec({0, -1}), vec({0, 1}));
  SECTION("feasible: 0 ≤ 0 ≤ 0 and −1 ≤ 0 ≤ 1") {
    // Expected the unconstrained x = (1, 2), J = −2.5 because 0·x = 0 always
    // lies within both ranges; the zero rows carry no multiplier.
    checkExact(runQp(qp), vec({1, 2}), -2.5, Vec::Zero(2), Vec::Zero(2), {0, 0, 0, 0});
  }
  SECTION("infeasible: 0 ≥ 1") {
    qp.lA << 1, -1;
    qp.uA << kInf, 1;
    const Run run = runQp(qp);
    CHECK(run.status == QpStatus::Infeasible);
    CHECK(run.out.x.allFinite());
  }
  SECTION("infeasible: 0 ≤ −1 after a feasible zero row") {
    qp.lA << 0, -kInf;
    qp.uA << 0, -1;
    const Run run = runQp(qp);
    CHECK(run.status == QpStatus::Infeasible);
    CHECK(run.out.x.allFinite());
  }
}

TEST_CASE("QP degenerate: linearly dependent equality rows", "[qp][degenerate]") {
  // min ½‖x‖² − x₁ (f = (−1, 0)) with equality rows.
  SECTION("consistent: x₁ + x₂ = 2, 2x₁ + 2x₂ = 4, x₁ − x₂ = 0") {
    // Expected x = (1, 1), J = 1 − 1 = 0: the second row repeats the first, the
    // third fixes the point; three equalities on two variables.
    const QpData<double> qp =
        makeQp(Mat::Identity(2, 2), vec({-1, 0}), unbounded(2, -1), unbounded(2, 1),
               rows(2, {{1, 1}, {2, 2}, {1, -1}}), vec({2, 4, 0}), vec({2, 4, 0}));
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 1})));
    CHECK(run.info.objective == Approx(0).margin(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("consistent, with bounds: x₁ = 1 (bounds) and rows x₁ = 1, x₁ + x₂ = 3") {
    // Expected x = (1, 2), J = ½·5 − 1 = 1.5.
    const QpData<double> qp =
        makeQp(Mat::Identity(2, 2), vec({-1, 0}), vec({1, -kInf}), vec({1, kInf}),
               rows(2, {{1, 0}, {1, 1}}), vec({1, 3}), vec({1, 3}));
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 2})));
    CHECK(run.info.objective == Approx(1.5).epsilon(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("inconsistent: x₁ + x₂ = 2, 2x₁ + 2x₂ = 5") {
    // Expected Infeasible because the second row says x₁ + x₂ = 2.5.
    const Run run =
        runQp(makeQp(Mat::Identity(2, 2), vec({-1, 0}), unbounded(2, -1), unbounded(2, 1),
                     rows(2, {{1, 1}, {2, 2}}), vec({2, 5}), vec({2, 5})));
    CHECK(run.status == QpStatus::Infeasible);
    CHECK(run.out.x.allFinite());
  }
  SECTION("inconsistent in three rows: x₁ = 1, x₂ = 1, x₁ + x₂ = 3") {
    const Run run =
        runQp(makeQp(Mat::Identity(2, 2), vec({-1, 0}), unbounded(2, -1), unbounded(2, 1),
                     rows(2, {{1, 0}, {0, 1}, {1, 1}}), vec({1, 1, 3}), vec({1, 1, 3})));
    CHECK(run.status == QpStatus::Infeasible);
    CHECK(run.out.x.allFinite());
  }
}

TEST_CASE("QP degenerate: vertex with more active constraints than variables", "[qp][degenerate]") {
  SECTION("two bounds and a row through (1, 1)") {
    // min ½‖x‖² − 2x₁ − 2x₂  s.t.  x ≤ 1,  x₁ + x₂ ≤ 2.
    // Expected x = (1, 1), J = 1 − 4 = −3 because the unconstrained (2, 2) is
    // cut off and (1, 1) is the nearest feasible point; three constraints are
    // active on two variables, y_b,i + y_row = 1 for i = 1, 2, all ≥ 0.
    const QpData<double> qp = makeQp(Mat::Identity(2, 2), vec({-2, -2}), unbounded(2, -1),
                                     Vec::Ones(2), rows(2, {{1, 1}}), vec({-kInf}), vec({2}));
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 1})));
    CHECK(run.info.objective == Approx(-3).epsilon(1e-12));
    CHECK(run.out.y_bounds(0) + run.out.y_rows(0) == Approx(1).epsilon(1e-12));
    CHECK(run.out.y_bounds(1) + run.out.y_rows(0) == Approx(1).epsilon(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("weakly active: one constraint holds with a zero multiplier") {
    // min ½‖x‖² − 3x₁ − x₂  s.t.  x ≤ 1,  x₁ + x₂ ≤ 2.
    // Expected x = (1, 1), J = 1 − 4 = −3: x₂ = 1 is its unconstrained value,
    // so the gradient (−2, 0) must be balanced by y_b,1 = 2 alone.
    const QpData<double> qp = makeQp(Mat::Identity(2, 2), vec({-3, -1}), unbounded(2, -1),
                                     Vec::Ones(2), rows(2, {{1, 1}}), vec({-kInf}), vec({2}));
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 1})));
    CHECK(run.info.objective == Approx(-3).epsilon(1e-12));
    CHECK(run.out.y_bounds(0) + run.out.y_rows(0) == Approx(2).epsilon(1e-12));
    CHECK(run.out.y_bounds(1) + run.out.y_rows(0) == Approx(0).margin(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("six constraints through (1, 1) on two variables") {
    // min ½‖x‖² − 2x₁ − 3x₂  s.t.  x ≤ 1 (bounds), x₁ ≤ 1, x₂ ≤ 1,
    // x₁ − x₂ = 0 written as two inequalities, x₁ + x₂ ≤ 2.
    // Expected x = (1, 1), J = 1 − 5 = −4 because on x₁ = x₂ = t ≤ 1 the
    // objective t² − 5t decreases up to t = 2.5, so t = 1.
    const QpData<double> qp =
        makeQp(Mat::Identity(2, 2), vec({-2, -3}), unbounded(2, -1), Vec::Ones(2),
               rows(2, {{1, 0}, {0, 1}, {1, -1}, {-1, 1}, {1, 1}}), Vec::Constant(5, -kInf),
               vec({1, 1, 0, 0, 2}));
    mpc::QpSolver<double> solver(2, 5);
    const Run run = runOn(solver, qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 1})));
    CHECK(run.info.objective == Approx(-4).epsilon(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
  SECTION("three variables, five constraints through the vertex (1, 1, 1)") {
    // min ½‖x‖² − 2(x₁ + x₂ + x₃)  s.t.  x ≤ 1, x₁ + x₂ ≤ 2, x₂ + x₃ ≤ 2.
    // Expected x = (1, 1, 1), J = 1.5 − 6 = −4.5 (the box alone gives it; the
    // two rows pass through the same vertex).
    const QpData<double> qp =
        makeQp(Mat::Identity(3, 3), vec({-2, -2, -2}), unbounded(3, -1), Vec::Ones(3),
               rows(3, {{1, 1, 0}, {0, 1, 1}}), vec({-kInf, -kInf}), vec({2, 2}));
    const Run run = runQp(qp);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(near(run.out.x, vec({1, 1, 1})));
    CHECK(run.info.objective == Approx(-4.5).epsilon(1e-12));
    qptest::checkKkt(qptest::kktResiduals(qp, run.out), 1e-12);
  }
}
