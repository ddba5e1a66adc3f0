// An Optimal to trust: the wrong verdicts found by fuzzing (tests/data/qp-bugs)
// as regression tests, every Optimal judged by the long-double oracle, and
// the solver's verdict invariant to the scale of the data (H and f together,
// a row and its sides, unrelated large variables), in double and float.
#include <mpc/qp/qp_solver.hpp>

#include "fuzz/corpus_files.hpp"
#include "fuzz/qp_fuzz_case.hpp"
#include "qp_oracle.hpp"
#include "qp_test_utils.hpp"
#include "qpseq.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using mpc::QpSetupStatus;
using mpc::QpStatus;
using mpc::sim::QpProblem;
using qptest::QpData;
using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::vector<QpProblem> bugFile(const std::string& name) {
  const auto seq = mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) + "/qp-bugs/" + name);
  REQUIRE(seq.error.empty());
  return seq.problems;
}

/// Solves p with a fresh dynamic solver of Scalar; returns the status.
template <typename Scalar = double>
struct Solved {
  QpStatus status = QpStatus::NotRun;
  Eigen::VectorXd x;
  qporacle::Verdict verdict;  ///< the oracle's judgement of the answer
  mpc::QpInfo<Scalar> info;
};

template <typename Scalar = double>
Solved<Scalar> solveProblem(const QpData<double>& qp_in) {
  const QpData<Scalar> qp = qp_in.template cast<Scalar>();
  mpc::QpSolver<Scalar> solver(qp.n(), qp.m());
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> A = qp.A;
  Solved<Scalar> out;
  out.status = solver.solve(qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
  out.x = solver.solution().template cast<double>();
  out.info = solver.info();
  const qporacle::Problem p = qporacle::makeProblem(qp.H, qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
  out.verdict =
      qporacle::judge(p, qporacle::readAnswer(solver, qp.m()), solver.settings.primal_tolerance,
                      solver.settings.dual_tolerance, std::numeric_limits<Scalar>::epsilon());
  return out;
}

using qptest::toQpData;

/// qp with one slack s ≥ 0 on every row (a x + s ≥ lA), priced ρ s + ½ s².
QpData<double> exactPenalty(const QpData<double>& qp, double rho) {
  const int n = qp.n();
  QpData<double> soft = qptest::emptyQp(n + 1, qp.m());
  soft.H.topLeftCorner(n, n) = qp.H;
  soft.H(n, n) = 1.0;
  soft.f.head(n) = qp.f;
  soft.f(n) = rho;
  soft.lb.head(n) = qp.lb;
  soft.ub.head(n) = qp.ub;
  soft.lb(n) = 0.0;
  soft.A.leftCols(n) = qp.A;
  soft.A.col(n).setOnes();
  soft.lA = qp.lA;
  soft.uA = qp.uA;
  return soft;
}

double relativeError(const Eigen::VectorXd& x, const Eigen::VectorXd& reference) {
  return (x - reference).cwiseAbs().maxCoeff() / std::max(1.0, reference.cwiseAbs().maxCoeff());
}

}  // namespace

TEST_CASE("QP trust: every fuzzing find has the right verdict", "[qp][trust][regression]") {
  for (const char* name :
       {"bound-tolerance-scaled-by-x.qpseq", "cancellation-wrong-optimal.qpseq",
        "false-infeasible.qpseq", "objective-scale-changes-optimum.qpseq",
        "optimal-with-huge-dual-residual.qpseq", "zero-row-skips-constraints.qpseq"}) {
    for (const QpProblem& p : bugFile(name)) {
      CAPTURE(name, p.index);
      const Solved<> s = solveProblem(toQpData(p));
      CAPTURE(mpc::toString(s.status), s.info.tolerance_ratio);
      // Never an Optimal the oracle rejects; the known optimum where stored.
      if (s.status == QpStatus::Optimal) CHECK(s.verdict.worst() <= 2);
      if (p.x) {
        CHECK(s.status != QpStatus::Infeasible);
        if (s.status == QpStatus::Optimal) CHECK(relativeError(s.x, *p.x) <= 1e-6);
      }
    }
  }
}

TEST_CASE("QP trust: the bound tolerance ignores unrelated variables", "[qp][trust][regression]") {
  const auto problems = bugFile("bound-tolerance-scaled-by-x.qpseq");
  const Solved<> optimum = solveProblem(toQpData(problems[0]));
  REQUIRE(optimum.status == QpStatus::Optimal);
  CHECK(optimum.x(1) == 0.5);  // held at its bound, not 1e-9·1e9 below it
  CHECK(optimum.x(0) == Approx(1e9).epsilon(1e-12));
  CHECK(solveProblem(toQpData(problems[1])).status == QpStatus::Infeasible);
}

TEST_CASE("QP trust: cancellation in x0 - H^-1 N^T lambda is refined away",
          "[qp][trust][regression]") {
  const auto problems = bugFile("cancellation-wrong-optimal.qpseq");
  const Solved<> optimum = solveProblem(toQpData(problems[0]));
  REQUIRE(optimum.status == QpStatus::Optimal);
  CHECK(optimum.x(0) == Approx(1.0).epsilon(1e-12));
  CHECK(optimum.info.refinements >= 1);
  CHECK(solveProblem(toQpData(problems[1])).status == QpStatus::Infeasible);
}

TEST_CASE("QP trust: a relative dual tolerance keeps the minimiser under scaling",
          "[qp][trust][regression]") {
  const auto problems = bugFile("objective-scale-changes-optimum.qpseq");
  const Solved<> base = solveProblem(toQpData(problems[0]));
  const Solved<> scaled = solveProblem(toQpData(problems[1]));
  REQUIRE(base.status == QpStatus::Optimal);
  REQUIRE(scaled.status == QpStatus::Optimal);
  CHECK(relativeError(scaled.x, base.x) <= 1e-12);
}

TEST_CASE("QP trust: a zero row is infeasible and hides no other constraint",
          "[qp][trust][regression]") {
  CHECK(solveProblem(toQpData(bugFile("zero-row-skips-constraints.qpseq")[0])).status ==
        QpStatus::Infeasible);
  // The same zero row with a side it meets (0 ≥ −1e-8): the bounds decide.
  QpData<double> qp = toQpData(bugFile("zero-row-skips-constraints.qpseq")[0]);
  qp.lA(0) = -1e-8;
  const Solved<> met = solveProblem(qp);
  REQUIRE(met.status == QpStatus::Optimal);
  CHECK(met.x == Eigen::Vector2d(5.0, 5.0));
}

TEST_CASE("QP trust: parallel rows are neither a false infeasibility nor a wrong optimum",
          "[qp][trust][regression]") {
  const QpProblem p = bugFile("false-infeasible.qpseq")[0];
  const Solved<> s = solveProblem(toQpData(p));
  REQUIRE(s.status == QpStatus::Optimal);
  CHECK(relativeError(s.x, *p.x) <= 1e-6);
  const QpProblem q = bugFile("optimal-with-huge-dual-residual.qpseq")[0];
  const Solved<> t = solveProblem(toQpData(q));
  CHECK(t.status != QpStatus::Optimal);
}

TEST_CASE("QP trust: wrong caller-supplied directions never give a wrong Optimal",
          "[qp][trust][directions]") {
  qptest::Rng rng(77);
  int judged = 0;
  for (int trial = 0; trial < 60; ++trial) {
    qptest::RandomQpOptions o;
    o.n = 6;
    o.m_ineq = 5;
    o.m_eq = 1;
    const QpData<double> qp = qptest::randomFeasibleQp(rng, o);
    mpc::QpSolver<double> solver(qp.n(), qp.m());
    REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
    // Right directions, then three kinds of wrong ones.
    Eigen::MatrixXd directions = qp.H.llt().solve(qp.A.transpose());
    if (trial % 4 == 1) directions *= 1.5;
    if (trial % 4 == 2) directions = Eigen::MatrixXd::Random(qp.n(), qp.m());
    if (trial % 4 == 3) directions.col(0).setZero();
    const RowMajor A = qp.A;
    const QpStatus status =
        solver.solveWithDirections(qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA, directions);
    CAPTURE(trial, mpc::toString(status));
    if (trial % 4 == 0) CHECK(status == QpStatus::Optimal);
    if (status == QpStatus::Optimal) {
      const qporacle::Problem p = qporacle::makeProblem(qp.H, qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
      CHECK(qporacle::judge(p, qporacle::readAnswer(solver, qp.m()), 1e-9, 1e-9, 0x1p-52).worst() <=
            2);
      ++judged;
    }
    CHECK(solver.solution().allFinite());
  }
  CHECK(judged >= 15);
}

namespace {

/// Feasible random problems of several shapes for the property tests.
QpData<double> propertyProblem(qptest::Rng& rng, int trial) {
  qptest::RandomQpOptions o;
  o.n = 2 + trial % 6;
  o.m_ineq = trial % 5;
  o.m_eq = trial % 3 == 0 ? 1 : 0;
  o.condition = trial % 2 == 0 ? 1e2 : 1e4;
  o.blocks = trial % 4 == 0 ? 2 : 1;
  return qptest::randomFeasibleQp(rng, o);
}

template <typename Scalar>
double minimiserTolerance() {
  return std::is_same<Scalar, float>::value ? 2e-2 : 1e-6;
}

template <typename Scalar>
void checkScaleInvariance(const std::vector<double>& objective_scales,
                          const std::vector<double>& row_scales, double extra_size) {
  qptest::Rng rng(std::is_same<Scalar, float>::value ? 11 : 12);
  int compared = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const QpData<double> qp = propertyProblem(rng, trial);
    const Solved<Scalar> base = solveProblem<Scalar>(qp);
    CAPTURE(trial, mpc::toString(base.status));
    if (base.status != QpStatus::Optimal) continue;  // float may call a hard one Inaccurate
    CHECK(base.verdict.worst() <= 2);
    ++compared;
    const double tolerance = minimiserTolerance<Scalar>();
    // H and f scaled together: same minimiser.
    for (double c : objective_scales) {
      CAPTURE(c);
      QpData<double> scaled = qp;
      scaled.H *= c;
      scaled.f *= c;
      const Solved<Scalar> s = solveProblem<Scalar>(scaled);
      CHECK(s.status == QpStatus::Optimal);
      if (s.status == QpStatus::Optimal) {
        CHECK(s.verdict.worst() <= 2);
        CHECK(relativeError(s.x, base.x) <= tolerance);
      }
    }
    // One row and its sides scaled: same minimiser.
    for (double d : row_scales) {
      if (qp.m() == 0) break;
      CAPTURE(d);
      QpData<double> scaled = qp;
      const int k = trial % qp.m();
      scaled.A.row(k) *= d;
      scaled.lA(k) *= d;
      scaled.uA(k) *= d;
      const Solved<Scalar> s = solveProblem<Scalar>(scaled);
      CHECK(s.status == QpStatus::Optimal);
      if (s.status == QpStatus::Optimal) {
        CHECK(s.verdict.worst() <= 2);
        CHECK(relativeError(s.x, base.x) <= tolerance);
      }
    }
    // Two unrelated variables, each its own block of H, pulled to ±extra_size
    // and one of them bounded there: the original minimiser is unchanged.
    QpData<double> wide = qptest::emptyQp(qp.n() + 2, qp.m());
    wide.H.topLeftCorner(qp.n(), qp.n()) = qp.H;
    wide.f.head(qp.n()) = qp.f;
    wide.f(qp.n()) = -extra_size;
    wide.f(qp.n() + 1) = 2.0 * extra_size;
    wide.ub(qp.n()) = 0.5 * extra_size;
    wide.lb.head(qp.n()) = qp.lb;
    wide.ub.head(qp.n()) = qp.ub;
    wide.A.leftCols(qp.n()) = qp.A;
    wide.lA = qp.lA;
    wide.uA = qp.uA;
    const Solved<Scalar> s = solveProblem<Scalar>(wide);
    CHECK(s.status == QpStatus::Optimal);
    if (s.status == QpStatus::Optimal) {
      CHECK(s.verdict.worst() <= 2);
      CHECK(relativeError(s.x.head(qp.n()), base.x) <= tolerance);
      CHECK(s.x(qp.n()) == Approx(0.5 * extra_size).epsilon(1e-6));
      CHECK(s.x(qp.n() + 1) == Approx(-2.0 * extra_size).epsilon(1e-5));
    }
  }
  CHECK(compared >= 30);
}

}  // namespace

TEST_CASE("QP trust: scale invariance (double)", "[qp][trust][scale]") {
  checkScaleInvariance<double>({1e-20, 1e-10, 1e10, 1e20}, {1e-10, 1e-5, 1e5, 1e10}, 1e9);
}

TEST_CASE("QP trust: scale invariance (float)", "[qp][trust][scale][float]") {
  checkScaleInvariance<float>({1e-12, 1e-6, 1e6, 1e12}, {1e-10, 1e-5, 1e5, 1e10}, 1e6);
}

TEST_CASE("QP trust: a rescaled copy of an active row is not swapped back and forth",
          "[qp][trust][scale][regression]") {
  // Found by an adversarial scaling search: x₃ pinned at 0.156 by a bound and
  // three rows that are one hyperplane at three scales, beside a row nearly
  // parallel to them. Scaled, the rounding of x (x₀ − H⁻¹Nᵀλ cancels from
  // about 10⁷ down to 0.16) made each copy violate the other by just over
  // τp, and the dependent swap between them ran to the iteration limit.
  constexpr double inf = std::numeric_limits<double>::infinity();
  QpData<double> qp = qptest::emptyQp(3, 4);
  qp.H << 1.4891815757652915, -1.0409362676227756, -0.027860894441376571,  //
      -1.0409362676227756, 0.84428301593981914, 0.18403040062573423,       //
      -0.027860894441376571, 0.18403040062573423, 0.23301003446877927;
  qp.f << -0.72231752126328197, 1.41476542137839, -5946.0622443288185;
  qp.lb << -inf, -0.82276320109734036, 0.15616974663798633;
  qp.A << -9.3466720510418298e-08, 9.1720001635135821e-09, 100.00000007619374,  //
      0, 0, -1,                                                                 //
      0, 0, -10000,                                                             //
      0, 0, 100;
  qp.lA << 15.616974676296614, -0.15616974663798633, -1561.6974663798633, 15.616974663798633;
  const Solved<> base = solveProblem(qp);
  REQUIRE(base.status == QpStatus::Optimal);
  REQUIRE(base.verdict.worst() <= 2);
  struct Scaling {
    double data;  ///< H and f
    int row;      ///< −1: none
    double side;  ///< that row and its sides
  };
  for (const Scaling scaling : {Scaling{1e-20, -1, 1}, Scaling{1e-10, -1, 1}, Scaling{1e10, -1, 1},
                                Scaling{1e20, -1, 1}, Scaling{1, 1, 1e10}, Scaling{1, 1, 1e-10}}) {
    CAPTURE(scaling.data, scaling.row, scaling.side);
    QpData<double> scaled = qp;
    scaled.H *= scaling.data;
    scaled.f *= scaling.data;
    if (scaling.row >= 0) {
      scaled.A.row(scaling.row) *= scaling.side;
      scaled.lA(scaling.row) *= scaling.side;
    }
    const Solved<> s = solveProblem(scaled);
    CHECK(s.status == QpStatus::Optimal);
    CHECK(s.verdict.worst() <= 2);
    CHECK(s.info.iterations <= 10);
    CHECK(relativeError(s.x, base.x) <= 1e-8);
  }
}

TEST_CASE("QP trust: three rescaled copies of a row do not go round either",
          "[qp][trust][regression]") {
  // Rows 1, 2 and 4 are x₀ ≥ c at three scales, with an equality row and
  // x ≈ 10⁸ against H ≈ 10¹⁴: each copy swapped in for the next, round and
  // round, until the iteration limit (before the copies were recognised).
  constexpr double inf = std::numeric_limits<double>::infinity();
  QpData<double> qp = qptest::emptyQp(2, 6);
  qp.H << 0x1.03d94bb6c6cbfp+46, -0x1.36c9ec460c958p+46, -0x1.36c9ec460c958p+46,
      0x1.77092c67b07fp+46;
  qp.A << 0x1.c37278b43a28p-3, -0x1.5878b9f1cdafp-5, 0x1.5fe2928ae05a3p+0, 0x0p+0,
      0x1.e07a8c1efffbfp+22, 0x0p+0, -0x1.a842debfa66f4p-3, -0x0p+0, 0x1.71cddc7cfa664p+6, 0x0p+0,
      0x0p+0, 0x1p+0;
  qp.f << 0x1.37cd56a3799b4p+64, 0x1.476e648f05a3cp+62;
  qp.lb << -0x1.3de22d9400dp+1, -inf;
  qp.ub << 0x1.77b0db9d07db4p+1, inf;
  qp.lA << 0x1.109ddaed6deffp-4, 0x1.97a752814515dp-2, 0x1.16504fe95b242p+21, -0x1.eb80147900a52p-5,
      0x1.ac69a0d79165ep+4, -0x1.086e0a66881e1p-4;
  qp.uA << 0x1.109ddaed6deffp-4, inf, inf, inf, inf, inf;
  const Solved<> s = solveProblem(qp);
  CHECK(s.status == QpStatus::Optimal);
  CHECK(s.verdict.worst() <= 2);
  CHECK(s.info.iterations <= 20);
}

TEST_CASE("QP trust: every exit leaves a finite x and a distinct status", "[qp][trust][limits]") {
  qptest::Rng rng(5);
  qptest::RandomQpOptions o;
  o.n = 8;
  o.m_ineq = 8;
  o.m_eq = 0;
  o.p_tight = 0.8;
  QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  mpc::QpSolver<double> solver(qp.n(), qp.m());
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(qptest::solveWith(solver, qp) == QpStatus::Optimal);
  const int needed = solver.info().iterations;
  REQUIRE(needed >= 2);
  solver.settings.max_iterations = needed - 1;
  CHECK(qptest::solveWith(solver, qp) == QpStatus::IterationLimit);
  CHECK(solver.solution().allFinite());
  CHECK(solver.info().iterations == needed - 1);  // the changes made, never more than the cap
  CHECK(std::string(mpc::toString(QpStatus::RebuildLimit)) !=
        mpc::toString(QpStatus::IterationLimit));
}

TEST_CASE("QP trust: degenerate vertices with many duplicated constraints",
          "[qp][trust][degenerate]") {
  // A vertex at x = 0 through which pass many rows, each repeated and
  // rescaled, with bounds through it too, and f pushing through it: the
  // active set is hugely degenerate. Every answer must be verified and come
  // well within the iteration cap.
  qptest::Rng rng(99);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 3 + trial % 4;
    const int distinct = n + 2;
    const int copies = 3;
    QpData<double> qp = qptest::emptyQp(n, distinct * copies);
    qp.H = qptest::randomSpd(rng, n, 1e3);
    qp.f = 5.0 * rng.normalVector(n);
    for (int k = 0; k < distinct; ++k) {
      Eigen::VectorXd a = rng.normalVector(n);
      for (int c = 0; c < copies; ++c) {
        const double scale = c == 0 ? 1.0 : std::pow(10.0, rng.integer(-3, 3));
        qp.A.row(k * copies + c) = scale * a.transpose();
        qp.lA(k * copies + c) = 0.0;
      }
    }
    for (int i = 0; i < n; i += 2) qp.lb(i) = 0.0;
    const Solved<> s = solveProblem(qp);
    CAPTURE(trial, mpc::toString(s.status), s.info.iterations);
    REQUIRE(s.status == QpStatus::Optimal);
    CHECK(s.verdict.worst() <= 2);
    CHECK(s.info.iterations < 100);
  }
}

TEST_CASE("QP trust: a dependence the constraints confirm needs no factor rebuild",
          "[qp][trust][degenerate]") {
  // A warm start holds k upper bounds with positive multipliers (H is
  // diagonal on them); the most violated constraint is then a row that is a
  // positive combination of exactly those bounds: dependent, its weights
  // exact. The factor has been updated, so the solver doubts its pivot, but
  // the residual of the combination confirms the dependence: weight moves
  // onto the row, a bound leaves, and no rebuild is needed. Looser random
  // rows over all variables keep the rows' path in play.
  qptest::Rng rng(2026);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 4 + trial % 5;
    const int k = 2 + trial % 3;
    const int m = 4;
    QpData<double> qp = qptest::emptyQp(n, m);
    qp.H.setZero();
    for (int i = 0; i < k; ++i) qp.H(i, i) = rng.uniform(0.5, 4.0);
    qp.H.bottomRightCorner(n - k, n - k) = qptest::randomSpd(rng, n - k, 1e2);
    Eigen::VectorXd target = rng.normalVector(n);
    for (int i = 0; i < k; ++i) target(i) = rng.uniform(3.0, 6.0);
    qp.f = -qp.H * target;
    for (int i = 0; i < k; ++i) qp.ub(i) = 1.0;
    double held = 0.0;  // the row's value with the k bounds held
    for (int i = 0; i < k; ++i) {
      qp.A(0, i) = rng.uniform(0.5, 2.0);
      held += qp.A(0, i);
    }
    qp.uA(0) = held - rng.uniform(0.2, 0.8);
    for (int r = 1; r < m; ++r) {
      qp.A.row(r) = rng.normalVector(n).transpose();
      qp.uA(r) = 1e3;
    }
    mpc::QpSolver<double> solver(n, m);
    REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
    Eigen::Matrix<signed char, Eigen::Dynamic, 1> warm =
        Eigen::Matrix<signed char, Eigen::Dynamic, 1>::Zero(n + m);
    for (int i = 0; i < k; ++i) warm(i) = static_cast<signed char>(mpc::QpSide::Upper);
    REQUIRE(solver.setWarmStart(warm) == QpSetupStatus::Success);
    const RowMajor A = qp.A;
    const QpStatus status = solver.solve(qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
    CAPTURE(trial, mpc::toString(status), solver.info().iterations);
    REQUIRE(status == QpStatus::Optimal);
    const qporacle::Problem p = qporacle::makeProblem(qp.H, qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
    const qporacle::Verdict verdict =
        qporacle::judge(p, qporacle::readAnswer(solver, m), solver.settings.primal_tolerance,
                        solver.settings.dual_tolerance, std::numeric_limits<double>::epsilon());
    CHECK(verdict.worst() <= 2);
    CHECK(solver.side(n) == mpc::QpSide::Upper);  // the row holds in the end
    CHECK(solver.info().rebuilds == 0);
  }
}

TEST_CASE("QP trust: multipliers grown along a dual ray prove infeasibility",
          "[qp][trust][regression]") {
  // An infeasible planner QP whose iteration reaches a vertex with 117 of
  // 120 constraints active, the multipliers so large that x0 − H⁻¹Nᵀλ
  // cancels: nothing looks violated, the verification fails, and the
  // multipliers themselves are the proof. With and without the caller's
  // directions H⁻¹Aᵀ.
  const auto seq = mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) +
                                            "/qp/planner-n40-infeasible-degenerate.qpseq");
  REQUIRE(seq.error.empty());
  const QpData<double> qp = toQpData(seq.problems[0]);
  const RowMajor A = qp.A;
  const Eigen::MatrixXd directions = qp.H.ldlt().solve(Eigen::MatrixXd(qp.A.transpose()));
  for (const bool with_directions : {false, true}) {
    mpc::QpSolver<double> solver(qp.n(), qp.m());
    REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
    const QpStatus status = with_directions ? solver.solveWithDirections(qp.f, qp.lb, qp.ub, A,
                                                                         qp.lA, qp.uA, directions)
                                            : solver.solve(qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
    CAPTURE(with_directions, mpc::toString(status), solver.info().iterations);
    CHECK(status == QpStatus::Infeasible);
  }
  // Corroboration: with one slack s ≥ 0 on every row (a x + s ≥ lA) priced
  // ρ s + ½ s², ρ = 10⁶ far above any multiplier a feasible point would need,
  // the optimum still needs s > 0.
  const int n = qp.n();
  const Solved<> relaxed = solveProblem(exactPenalty(qp, 1e6));
  REQUIRE(relaxed.status == QpStatus::Optimal);
  CHECK(relaxed.verdict.worst() <= 2);
  CHECK(relaxed.x(n) > 1e-6);
}

TEST_CASE("QP trust: a dual ray entry of uncertain sign is counted at its larger bound",
          "[qp][trust][regression]") {
  // x, y in [−B, 0], B ≥ 10²¹: a·x − a·y ≥ 0 and 3a·x − βa·y ≤ U with β just
  // below 3 (entries rounded to double). Both rows hold at x = y = −B, where
  // the second is (β − 3)·a·B ≤ U. A ray through the two rows cancels to an
  // e whose entries are at rounding level, and rounding can give them either
  // sign: counted at the bound their computed sign names (0), the far bound
  // −B went missing and the proof called this feasible QP infeasible.
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> below(1, 6);
  std::uniform_real_distribution<double> unit(0.05, 0.99);
  constexpr double inf = std::numeric_limits<double>::infinity();
  int feasible = 0;
  for (int t = 0; t < 20000; ++t) {
    double beta = 3.0;
    for (int i = below(rng); i > 0; --i) beta = std::nextafter(beta, 0.0);
    const double a = t % 3 == 0 ? 1.0 : unit(rng) + 0.5;
    const double bound = 1e21 * (t % 5 + 1);
    const double upper = -(3.0 - beta) * bound * unit(rng) * a;
    Eigen::Vector2d f = Eigen::Vector2d::Zero();
    if (t % 2 == 1) f << 1e3 * unit(rng), -1e3 * unit(rng);
    const Eigen::Matrix2d A = (Eigen::Matrix2d() << a, -a, 3 * a, -beta * a).finished();
    // The witness x = y = −B: the first row is 0 there exactly, the second
    // B·(A₁₁ − A₁₀), the difference exact (Sterbenz), the product in long double.
    const double difference = A(1, 1) - A(1, 0);
    if (!(static_cast<long double>(bound) * difference <= upper)) continue;
    ++feasible;
    mpc::QpSolver<double> solver(2, 2);
    REQUIRE(solver.setHessian(Eigen::Matrix2d::Identity()) == QpSetupStatus::Success);
    const QpStatus status =
        solver.solve(f, Eigen::Vector2d::Constant(-bound), Eigen::Vector2d::Zero(), A,
                     Eigen::Vector2d(0, -inf), Eigen::Vector2d(inf, upper));
    CAPTURE(t, a, beta, bound, upper, mpc::toString(status));
    REQUIRE(status != QpStatus::Infeasible);
  }
  CHECK(feasible > 10000);
}

TEST_CASE("QP trust: a planner's hard QPs at a crease vertex end at once, and honestly",
          "[qp][trust][regression]") {
  // Four hard QPs at nearly full vertices, feasible or infeasible by about
  // the tolerance, on which the iteration went round for 4,000 to 14,000
  // changes, or for ever (the file's comments say how). Each must end
  // within a few hundred changes, with the caller's directions H⁻¹Aᵀ (as
  // the planner solves them) or without, as Optimal (then checked by the
  // oracle), Infeasible or Inaccurate; never at a limit.
  const auto seq =
      mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) + "/qp/planner-crease-vertex.qpseq");
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 4);
  for (const QpProblem& p : seq.problems) {
    const QpData<double> qp = toQpData(p);
    const RowMajor A = qp.A;
    const Eigen::MatrixXd directions = qp.H.ldlt().solve(Eigen::MatrixXd(qp.A.transpose()));
    for (const bool with_directions : {false, true}) {
      mpc::QpSolver<double> solver(qp.n(), qp.m());
      REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
      solver.settings.max_iterations = 100000;
      solver.settings.max_rebuilds = 100000;
      const QpStatus status = with_directions ? solver.solveWithDirections(qp.f, qp.lb, qp.ub, A,
                                                                           qp.lA, qp.uA, directions)
                                              : solver.solve(qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
      CAPTURE(p.index, with_directions, mpc::toString(status), solver.info().iterations,
              solver.info().tolerance_ratio);
      CHECK((status == QpStatus::Optimal || status == QpStatus::Inaccurate ||
             status == QpStatus::Infeasible));
      CHECK(solver.info().iterations <= 400);
      if (status == QpStatus::Optimal) {
        const qporacle::Problem oracle =
            qporacle::makeProblem(qp.H, qp.f, qp.lb, qp.ub, A, qp.lA, qp.uA);
        CHECK(qporacle::judge(oracle, qporacle::readAnswer(solver, qp.m()),
                              solver.settings.primal_tolerance, solver.settings.dual_tolerance,
                              std::numeric_limits<double>::epsilon())
                  .worst() <= 2);
      }
    }
    // What the planner does with an unverified hard QP: its exact penalty
    // (one slack s ≥ 0 on every row, priced 10⁴ s + ½ s², the planner's
    // defaults) is solved, and met within about the tolerance.
    const Solved<> relaxed = solveProblem(exactPenalty(qp, 1e4));
    CAPTURE(p.index, mpc::toString(relaxed.status), relaxed.info.iterations);
    REQUIRE(relaxed.status == QpStatus::Optimal);
    CHECK(relaxed.verdict.worst() <= 2);
    CHECK(relaxed.info.iterations <= 400);
    CHECK(relaxed.x(qp.n()) <= 1e-6);
  }
}

TEST_CASE("QP trust: a float planner's QPs of a pass through a sphere's centre",
          "[qp][trust][regression][float]") {
  // Two infeasible hard QPs on which float went round until the iteration
  // limit (an unproven dual ray with the factor rebuilt each time; a bound
  // and a row swapped for each other), and a soft QP it called Inaccurate
  // (its positive multipliers zeroed at ε times the exact penalty's scale).
  // The file's comments give the scenarios. Double is the cross-check.
  const auto seq =
      mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) + "/qp/planner-float-passes.qpseq");
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 3);
  for (const QpProblem& p : seq.problems) {
    CAPTURE(p.index);
    const Solved<float> in_float = solveProblem<float>(toQpData(p));
    const Solved<double> in_double = solveProblem<double>(toQpData(p));
    CAPTURE(mpc::toString(in_float.status), in_float.info.iterations,
            in_float.info.tolerance_ratio);
    CHECK(in_float.info.iterations <= 100);
    if (!p.x) {
      CHECK(in_double.status == QpStatus::Infeasible);
      CHECK(in_float.status == QpStatus::Infeasible);
      continue;
    }
    REQUIRE(in_float.status == QpStatus::Optimal);
    CHECK(in_float.verdict.worst() <= 2);
    // The optimum is flat along some inputs against ρ: float's answer may
    // lie 1e-2 away from double's (problem 2, some builds) at the same cost.
    REQUIRE(p.objective);
    CHECK(std::abs(double(in_float.info.objective) - *p.objective) <=
          1e-5 * std::abs(*p.objective));
    REQUIRE(in_double.status == QpStatus::Optimal);
    CHECK(relativeError(in_double.x, *p.x) <= 1e-8);
  }
}

TEST_CASE("QP trust: a float planner's soft QPs deep inside overlapping spheres",
          "[qp][trust][regression][float]") {
  // The exact penalty's row multipliers, of order ρ = 1e4, set the one scale
  // of the iteration's sign test, and held bounds whose multipliers had the
  // wrong sign far beyond their own entries' size passed it: each failed
  // verification removed one and the iteration went round, ending
  // NumericalError, RebuildLimit and Inaccurate. The file's comments give
  // the scenario. Double is the cross-check.
  const auto seq = mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) +
                                            "/qp/planner-float-deep-inside.qpseq");
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 3);
  for (const QpProblem& p : seq.problems) {
    CAPTURE(p.index);
    REQUIRE(p.x);
    const Solved<float> in_float = solveProblem<float>(toQpData(p));
    const Solved<double> in_double = solveProblem<double>(toQpData(p));
    CAPTURE(mpc::toString(in_float.status), in_float.info.iterations,
            in_float.info.tolerance_ratio);
    REQUIRE(in_float.status == QpStatus::Optimal);
    CHECK(in_float.info.iterations <= 400);
    CHECK(in_float.verdict.worst() <= 2);
    // The optimum is flat along some inputs against ρ: float's answer may
    // lie 1e-2 away from double's (problem 2, some builds) at the same cost.
    REQUIRE(p.objective);
    CHECK(std::abs(double(in_float.info.objective) - *p.objective) <=
          1e-5 * std::abs(*p.objective));
    REQUIRE(in_double.status == QpStatus::Optimal);
    CHECK(relativeError(in_double.x, *p.x) <= 1e-8);
  }
}

TEMPLATE_TEST_CASE("QP trust: a gradient in the subnormal range is solved",
                   "[qp][trust][regression]", float, double) {
  // One block of H sees only subnormal data, as a plan's input along a
  // straight cruise decays towards zero: its stationarity entries, all
  // subnormal, were tested against τd times their size, which underflows,
  // and every such solve ended NumericalError.
  using Scalar = TestType;
  Eigen::Matrix<Scalar, 4, 4> H;
  H << 2, 1, 0, 0, 1, 2, 0, 0, 0, 0, 3, 1, 0, 0, 1, 3;
  const Eigen::Matrix<Scalar, 4, 1> lb = Eigen::Matrix<Scalar, 4, 1>::Constant(-1);
  for (const Scalar tiny : {std::numeric_limits<Scalar>::denorm_min(),
                            Scalar(1e3) * std::numeric_limits<Scalar>::denorm_min()}) {
    CAPTURE(tiny);
    const Eigen::Matrix<Scalar, 4, 1> f(Scalar(3) * tiny, Scalar(-5) * tiny, Scalar(-0.01),
                                        Scalar(0.02));
    mpc::QpSolver<Scalar> solver(4, 0);
    REQUIRE(solver.setHessian(H) == QpSetupStatus::Success);
    REQUIRE(solver.solve(f, lb, Eigen::Matrix<Scalar, 4, 1>(-lb)) == QpStatus::Optimal);
    // x = −H⁻¹f, worked out by hand: block one gives (−11, 13)·tiny/3.
    CHECK(std::abs(solver.solution()(0) + Scalar(11) * tiny / Scalar(3)) <= Scalar(2) * tiny);
    CHECK(solver.solution()(2) == Approx(0.00625).epsilon(1e-4));  // (0.05, −0.07)/8
  }
}

TEST_CASE("QP trust: the fuzz corpus and every fuzzing find replay cleanly", "[qp][trust][fuzz]") {
  int cases = 0;
  for (const char* folder : {"/fuzz/corpus", "/fuzz/regressions"}) {
    for (const auto& [path, bytes] :
         fuzzing::readFolder(std::string(MPC_TEST_DATA_DIR) + "/.." + folder)) {
      CAPTURE(path);
      CHECK(qpfuzz::runCase(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()) ==
            "");
      ++cases;
    }
  }
  CHECK(cases >= 20);
}

TEST_CASE("QP trust: the workspace fits a flight controller", "[qp][trust][memory]") {
  static_assert(sizeof(mpc::QpSolver<float, 60, 60>) <= 40 * 1024, "float 60x60 within 40 KiB");
  CHECK(mpc::QpSolver<float>::workspaceBytes(60, 60) == 4 * (8640 + 720) + 2400 + 480 + 12);
  // s·(n² + n(n+1)/2 + n(n−1)/2 + 18n + 6m + kn) + 4·(9n + m) + (5n + 3m + k) bytes,
  // k = min(m, 12); with blocks of at most b < n, 2nb replaces n² + n(n+1)/2.
  CHECK(mpc::QpSolver<double>::workspaceBytes(60, 60) == 8 * (8640 + 720) + 2400 + 480 + 12);
  CHECK(mpc::QpSolver<float>::workspaceBytes(61, 40, 20) ==
        4 * (2 * 61 * 20 + 61 * 60 / 2 + 18 * 61 + 6 * 40 + 12 * 61) + 4 * (9 * 61 + 40) + 5 * 61 +
            120 + 12);
  // Copies are plain and independent (the test of qp random checks answers).
  mpc::QpSolver<float, 4, 2> a;
  a.setHessian(Eigen::Matrix4f::Identity());
  mpc::QpSolver<float, 4, 2> b = a;
  a.setHessian(2.0f * Eigen::Matrix4f::Identity());
  Eigen::Vector4f f(1, 2, 3, 4), lb = Eigen::Vector4f::Constant(-10),
                                 ub = Eigen::Vector4f::Constant(10);
  REQUIRE(b.solve(f, lb, ub) == QpStatus::Optimal);
  CHECK(b.solution().isApprox(-f));
}

TEST_CASE(
    "QP trust: a solver for small blocks solves them in place and grows once for a larger one",
    "[qp][trust][memory]") {
  // H = blockdiag(B, B, 3) up to a permutation of the variables: blocks of 2.
  Eigen::Matrix<double, 5, 5> h = Eigen::Matrix<double, 5, 5>::Zero();
  h(0, 0) = h(2, 2) = 4.0;
  h(1, 1) = h(3, 3) = 2.0;
  h(0, 2) = h(2, 0) = h(1, 3) = h(3, 1) = 1.0;
  h(4, 4) = 3.0;
  const Eigen::Matrix<double, 5, 1> f(1.0, -2.0, 0.5, 3.0, -1.0);
  const Eigen::Matrix<double, 5, 1> lb = Eigen::Matrix<double, 5, 1>::Constant(-0.3);
  const Eigen::Matrix<double, 5, 1> ub = Eigen::Matrix<double, 5, 1>::Constant(0.4);
  const Eigen::Matrix<double, 1, 5> a(1.0, 1.0, 1.0, 1.0, 1.0);
  const Eigen::Matrix<double, 1, 1> la(0.2), ua(0.2);
  const auto solveBoth = [&](const Eigen::Matrix<double, 5, 5>& hessian, int expected_block) {
    mpc::QpSolver<double, 5, 1, 2> small;
    mpc::QpSolver<double> any(5, 1);
    REQUIRE(small.setHessian(hessian) == QpSetupStatus::Success);
    REQUIRE(any.setHessian(hessian) == QpSetupStatus::Success);
    CHECK(small.maxBlock() == expected_block);
    REQUIRE(small.solve(f, lb, ub, a, la, ua) == QpStatus::Optimal);
    REQUIRE(any.solve(f, lb, ub, a, la, ua) == QpStatus::Optimal);
    CHECK((small.solution() - any.solution()).cwiseAbs().maxCoeff() <= 1e-12);
    // A copy of a grown solver owns its own workspace.
    mpc::QpSolver<double, 5, 1, 2> copy = small;
    small.setHessian(2.0 * hessian);
    REQUIRE(copy.solve(f, lb, ub, a, la, ua) == QpStatus::Optimal);
    CHECK((copy.solution() - any.solution()).cwiseAbs().maxCoeff() <= 1e-12);
  };
  solveBoth(h, 2);
  Eigen::Matrix<double, 5, 5> dense = h;
  dense(0, 4) = dense(4, 0) = 0.5;  // joins a 2-block and the singleton: a block of 3
  solveBoth(dense, 5);
  // The entries of a nullary expression are read in place.
  mpc::QpSolver<double, 5, 1, 2> lazy;
  const auto entry = [&h](Eigen::Index i, Eigen::Index j) { return h(i, j); };
  REQUIRE(lazy.setHessian(Eigen::Matrix<double, 5, 5>::NullaryExpr(5, 5, entry)) ==
          QpSetupStatus::Success);
  CHECK(lazy.maxBlock() == 2);
}
