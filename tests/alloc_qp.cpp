// No heap allocation inside QpSolver::solve() and setWarmStart() (qpmad's
// preallocation test, STYLE.md §5): built with EIGEN_RUNTIME_NO_MALLOC, the
// calls are bracketed with Eigen::internal::set_is_malloc_allowed(false/true),
// and any Eigen allocation inside the bracket fails an eigen_assert, which
// aborts the test binary. Setup (construction, reading files, building the
// inputs) happens outside the bracket; every input passed to solve() is an
// existing object of the right size, so no temporary is built.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "alloc_*.cpp must be compiled with EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "alloc_*.cpp needs eigen_assert (do not define NDEBUG)"
#endif

#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"
#include "qpseq.hpp"

#include <catch2/catch.hpp>

#include <Eigen/LU>

#include <limits>
#include <string>
#include <vector>

namespace {

using mpc::QpSetupStatus;
using mpc::QpStatus;
using mpc::sim::QpProblem;

/// Allocation is forbidden between construction and destruction.
struct NoMalloc {
  NoMalloc() { Eigen::internal::set_is_malloc_allowed(false); }
  ~NoMalloc() { Eigen::internal::set_is_malloc_allowed(true); }
  NoMalloc(const NoMalloc&) = delete;
  NoMalloc& operator=(const NoMalloc&) = delete;
};

std::vector<QpProblem> readProblems(const std::string& file) {
  const mpc::sim::QpSequence seq =
      mpc::sim::readQpSequence(std::string(MPC_TEST_DATA_DIR) + "/qp/" + file);
  INFO(seq.error);
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 100);
  return seq.problems;
}

struct Outcome {
  QpStatus status = QpStatus::NotRun;
  double error = 0;  ///< ‖x − stored x‖∞
  bool warm_started = false;
};

/// Replays the sequence, cold or warm (previous active set shifted by one
/// stage, 3 bound entries), with only solve() and setWarmStart() inside the
/// no-allocation bracket. The ActiveSet `guess` is sized before the loop.
template <typename Solver>
std::vector<Outcome> replay(Solver& solver, const std::vector<QpProblem>& problems, bool warm) {
  std::vector<Outcome> outcomes(problems.size());
  typename Solver::ActiveSet guess = solver.activeSet();
  const int n = solver.numVars();
  for (std::size_t k = 0; k < problems.size(); ++k) {
    const QpProblem& p = problems[k];
    REQUIRE(p.x.has_value());
    const Eigen::VectorXd& x_ref = *p.x;
    Outcome& o = outcomes[k];
    {
      NoMalloc guard;
      if (warm && k > 0) solver.setWarmStart(guess);
      o.status = solver.solve(p.f, p.lb, p.ub, p.A, p.lA, p.uA);
      o.error = (solver.solution() - x_ref).cwiseAbs().maxCoeff();
      o.warm_started = solver.info().warm_started;
      for (Eigen::Index c = 0; c < guess.size(); ++c) guess(c) = solver.activeSet()(c);
      for (int i = 0; i < n - 3; ++i) guess(i) = solver.activeSet()(i + 3);
    }
  }
  return outcomes;
}

void checkOutcomes(const std::vector<Outcome>& outcomes, bool warm) {
  for (std::size_t k = 0; k < outcomes.size(); ++k) {
    CAPTURE(k);
    CHECK(outcomes[k].status == QpStatus::Optimal);
    CHECK(outcomes[k].error <= 1e-6);
    CHECK(outcomes[k].warm_started == (warm && k > 0));
  }
}

/// The problem with one extra row Σx ≥ n + 1, out of reach of |x| ≤ 1.
QpProblem makeInfeasible(const QpProblem& p) {
  QpProblem q = p;
  const Eigen::Index n = p.H.rows();
  const Eigen::Index m = p.A.rows();
  q.A.resize(m + 1, n);
  q.A.topRows(m) = p.A;
  q.A.row(m).setOnes();
  q.lA.resize(m + 1);
  q.uA.resize(m + 1);
  q.lA.head(m) = p.lA;
  q.uA.head(m) = p.uA;
  q.lA(m) = double(n) + 1.0;
  q.uA(m) = std::numeric_limits<double>::infinity();
  return q;
}

}  // namespace

TEST_CASE("QP alloc: the bracket is armed", "[qp][alloc]") {
  Eigen::internal::set_is_malloc_allowed(false);
  const bool forbidden = !Eigen::internal::is_malloc_allowed();
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(forbidden);
  CHECK(Eigen::internal::is_malloc_allowed());
}

TEST_CASE("QP alloc: fixed-size 60x4 solver (the paper's N = 20)", "[qp][alloc]") {
  const std::vector<QpProblem> obstacle = readProblems("lemniscate-obstacle.qpseq");
  const std::vector<QpProblem> tracking = readProblems("lemniscate-tracking.qpseq");
  const QpProblem infeasible = makeInfeasible(obstacle[40]);
  using Solver = mpc::QpSolver<double, 60, 4>;
  static_assert(Solver::workspaceBytes(60, 4) <= 128 * 1024, "the workspace lives in the object");
  Solver solver;

  // setHessian of the fixed-size type allocates nothing either.
  QpSetupStatus setup = QpSetupStatus::InvalidInput;
  {
    NoMalloc guard;
    setup = solver.setHessian(obstacle.front().H);
  }
  REQUIRE(setup == QpSetupStatus::Success);
  for (const QpProblem& p : obstacle) REQUIRE(p.H == obstacle.front().H);

  const bool warm = GENERATE(false, true);
  CAPTURE(warm);
  checkOutcomes(replay(solver, obstacle, warm), warm);
  checkOutcomes(replay(solver, tracking, warm), warm);

  QpStatus status = QpStatus::NotRun;
  bool finite = false;
  {
    NoMalloc guard;
    status = solver.solve(infeasible.f, infeasible.lb, infeasible.ub, infeasible.A, infeasible.lA,
                          infeasible.uA);
    finite = solver.solution().allFinite();
  }
  CHECK(status == QpStatus::Infeasible);
  CHECK(finite);

  // Caller-supplied row directions H⁻¹Aᵀ (the planner's path), obstacle rows.
  const Eigen::MatrixXd hinv = obstacle.front().H.inverse();
  std::vector<Eigen::MatrixXd> directions;
  for (const QpProblem& p : obstacle) directions.push_back(hinv * p.A.transpose());
  std::vector<Outcome> given(obstacle.size());
  for (std::size_t k = 0; k < obstacle.size(); ++k) {
    const QpProblem& p = obstacle[k];
    const Eigen::VectorXd& x_ref = *p.x;
    NoMalloc guard;
    given[k].status = solver.solveWithDirections(p.f, p.lb, p.ub, p.A, p.lA, p.uA, directions[k]);
    given[k].error = (solver.solution() - x_ref).cwiseAbs().maxCoeff();
  }
  checkOutcomes(given, false);

  // Bounds-only overload.
  const QpProblem& first = tracking.front();
  {
    NoMalloc guard;
    status = solver.solve(first.f, first.lb, first.ub);
  }
  CHECK(status == QpStatus::Optimal);
  CHECK((solver.solution() - *first.x).cwiseAbs().maxCoeff() <= 1e-6);
}

TEST_CASE("QP alloc: dynamic solver allocates only in its constructor", "[qp][alloc]") {
  const std::vector<QpProblem> obstacle = readProblems("lemniscate-obstacle.qpseq");
  const QpProblem infeasible = makeInfeasible(obstacle[40]);
  mpc::QpSolver<double> solver(60, 4);
  REQUIRE(solver.setHessian(obstacle.front().H) == QpSetupStatus::Success);

  const bool warm = GENERATE(false, true);
  CAPTURE(warm);
  checkOutcomes(replay(solver, obstacle, warm), warm);

  QpStatus status = QpStatus::NotRun;
  {
    NoMalloc guard;
    status = solver.solve(infeasible.f, infeasible.lb, infeasible.ub, infeasible.A, infeasible.lA,
                          infeasible.uA);
  }
  CHECK(status == QpStatus::Infeasible);
  CHECK(solver.solution().allFinite());
}

TEST_CASE("QP alloc: 150x4 solver beyond Eigen's fixed-size limit", "[qp][alloc]") {
  using Solver = mpc::QpSolver<double, 150, 4>;
  // Beyond 128 KiB the workspace is allocated once, by the constructor.
  static_assert(Solver::workspaceBytes(150, 4) > 128 * 1024, "the workspace is on the heap");
  qptest::Rng rng(2024);
  qptest::RandomQpOptions o;
  o.n = 150;
  o.m_ineq = 3;
  o.m_eq = 1;
  o.condition = 1e3;
  const qptest::QpData<double> qp = qptest::randomFeasibleQp(rng, o);
  qptest::QpData<double> bad = qp;
  bad.lb.setConstant(-1);
  bad.ub.setConstant(1);
  bad.A.row(0).setOnes();
  bad.lA(0) = 200;  // Σx ≥ 200 with |x| ≤ 1
  bad.uA(0) = std::numeric_limits<double>::infinity();

  Solver solver;
  mpc::QpSolver<double> reference(150, 4);
  REQUIRE(solver.setHessian(qp.H) == QpSetupStatus::Success);
  REQUIRE(reference.setHessian(qp.H) == QpSetupStatus::Success);
  Solver::ActiveSet guess = solver.activeSet();

  QpStatus cold = QpStatus::NotRun;
  QpStatus again = QpStatus::NotRun;
  QpStatus warm = QpStatus::NotRun;
  QpStatus infeasible = QpStatus::NotRun;
  QpStatus dynamic = QpStatus::NotRun;
  double warm_difference = 0;
  int warm_iterations = -1;
  {
    NoMalloc guard;
    cold = qptest::solveWith(solver, qp);
    dynamic = qptest::solveWith(reference, qp);
    for (Eigen::Index c = 0; c < guess.size(); ++c) guess(c) = solver.activeSet()(c);
    solver.setWarmStart(guess);
    warm = qptest::solveWith(solver, qp);
    warm_iterations = solver.info().iterations;
    warm_difference = (solver.solution() - reference.solution()).cwiseAbs().maxCoeff();
    infeasible = qptest::solveWith(solver, bad);
    again = qptest::solveWith(solver, qp);
  }
  REQUIRE(cold == QpStatus::Optimal);
  CHECK(dynamic == QpStatus::Optimal);
  CHECK(warm == QpStatus::Optimal);
  CHECK(warm_iterations == 0);
  CHECK(warm_difference <= 1e-9);
  CHECK(infeasible == QpStatus::Infeasible);
  CHECK(again == QpStatus::Optimal);
  CHECK((solver.solution() - reference.solution()).cwiseAbs().maxCoeff() <= 1e-12);
  qptest::checkKkt(qptest::kktResiduals(qp, qptest::readOutput(solver, again, qp.m())), 1e-8);
}
