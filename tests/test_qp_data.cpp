// The solver on stored QPs (tests/data/README.md): the paper's closed-loop QP
// sequences against their trusted solutions, cold and warm started, and the
// Maros–Meszaros dense subset against its reference objectives.
#include <mpc/qp/qp_solver.hpp>

#include "qp_test_utils.hpp"
#include "qpseq.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using mpc::QpSetupStatus;
using mpc::QpStatus;
using mpc::sim::QpProblem;

std::string dataPath(const std::string& relative) {
  return std::string(MPC_TEST_DATA_DIR) + "/" + relative;
}

using qptest::toQpData;

/// Replays a closed-loop sequence with `solver`: cold, or warm from the
/// previous problem's active set shifted one MPC stage (3 bound entries).
template <typename Solver>
void replaySequence(Solver& solver, const std::vector<QpProblem>& problems, bool warm) {
  typename Solver::ActiveSet guess = solver.activeSet();
  Eigen::MatrixXd current_h;
  const int n = solver.numVars();
  for (const QpProblem& p : problems) {
    CAPTURE(p.index);
    REQUIRE(p.H.rows() == n);
    REQUIRE(p.x.has_value());
    if (current_h.size() == 0 || current_h != p.H) {
      REQUIRE(solver.setHessian(p.H) == QpSetupStatus::Success);
      current_h = p.H;
    }
    if (warm && p.index > 0) solver.setWarmStart(guess);
    const QpStatus status = solver.solve(p.f, p.lb, p.ub, p.A, p.lA, p.uA);
    REQUIRE(status == QpStatus::Optimal);
    CHECK(solver.info().warm_started == (warm && p.index > 0));
    const double error = (solver.solution() - *p.x).cwiseAbs().maxCoeff();
    CHECK(error <= 1e-6);
    if (p.objective.has_value()) {
      CHECK(solver.info().objective + p.c == Approx(*p.objective).epsilon(1e-8).margin(1e-8));
    }
    const qptest::SolverOutput out =
        qptest::readOutput(solver, status, static_cast<int>(p.A.rows()));
    qptest::checkKkt(qptest::kktResiduals(toQpData(p), out), 1e-8);

    // Shift: stage k+1's bounds become stage k's; the last stage repeats.
    guess = solver.activeSet();
    for (int i = 0; i < n - 3; ++i) guess(i) = solver.activeSet()(i + 3);
  }
}

// ---------------------------------------------------------------- Maros–Meszaros

const std::vector<std::string>& positiveDefiniteNames() {
  static const std::vector<std::string> names = {
      "DUAL1",    "DUAL2",    "DUAL3",    "DUAL4",    "DUALC1",  "DUALC5",
      "HS118",    "HS21",     "HS268",    "HS35",     "HS35MOD", "HS76",
      "QPCBLEND", "QPCBOEI1", "QPCBOEI2", "QPCSTAIR", "QPTEST",  "S268"};
  return names;
}

struct IndexRow {
  std::string name;
  bool positive_definite = false;
};

/// The rows of tests/data/maros-meszaros/index.tsv (name and pd columns).
std::vector<IndexRow> readIndex() {
  std::vector<IndexRow> rows;
  std::ifstream in(dataPath("maros-meszaros/index.tsv"));
  std::string line;
  std::getline(in, line);  // header
  std::istringstream header(line);
  std::vector<std::string> columns;
  for (std::string word; std::getline(header, word, '\t');) columns.push_back(word);
  std::size_t pd_column = columns.size();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == "pd") pd_column = i;
  }
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::vector<std::string> values;
    for (std::string word; std::getline(fields, word, '\t');) values.push_back(word);
    if (values.size() <= pd_column) continue;
    rows.push_back({values[0], values[pd_column] == "True"});
  }
  return rows;
}

/// HS268 and S268 (optimum 0 up to the table's rounding) and HS51 (0) are
/// compared absolutely, everything else relatively, both at 1e-6.
bool objectiveMatches(const std::string& name, double objective, double reference) {
  const bool absolute = name == "HS268" || name == "S268" || name == "HS51" || reference == 0.0;
  const double tolerance = absolute ? 1e-6 : 1e-6 * std::abs(reference);
  return std::abs(objective - reference) <= tolerance;
}

struct MarosMeszarosRun {
  QpSetupStatus setup = QpSetupStatus::InvalidInput;
  QpStatus status = QpStatus::NotRun;
  double objective = 0;  ///< ½xᵀHx + fᵀx + c
  double reference = 0;
  qptest::KktResiduals kkt;
  bool solution_finite = false;
  double seconds = 0;
};

MarosMeszarosRun solveMarosMeszaros(const std::string& name) {
  const mpc::sim::QpSequence seq =
      mpc::sim::readQpSequence(dataPath("maros-meszaros/" + name + ".qpseq"));
  INFO(seq.error);
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 1);
  const QpProblem& p = seq.problems.front();
  REQUIRE(p.objective.has_value());
  MarosMeszarosRun run;
  run.reference = *p.objective;
  const auto start = std::chrono::steady_clock::now();
  mpc::QpSolver<double> solver(static_cast<int>(p.H.rows()), static_cast<int>(p.A.rows()));
  run.setup = solver.setHessian(p.H);
  run.status = solver.solve(p.f, p.lb, p.ub, p.A, p.lA, p.uA);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.solution_finite = solver.solution().allFinite();
  run.objective = qptest::objective(toQpData(p), solver.solution()) + p.c;
  if (run.status == QpStatus::Optimal) {
    run.kkt = qptest::kktResiduals(
        toQpData(p), qptest::readOutput(solver, run.status, static_cast<int>(p.A.rows())));
  }
  return run;
}

}  // namespace

TEST_CASE("QP data: lemniscate sequences match their stored solutions", "[qp][data]") {
  const std::string file =
      GENERATE(as<std::string>{}, "lemniscate-tracking.qpseq", "lemniscate-obstacle.qpseq");
  const bool warm = GENERATE(false, true);
  const std::string solver_kind = GENERATE(as<std::string>{}, "dynamic", "fixed 60x4");
  CAPTURE(file, warm, solver_kind);
  const mpc::sim::QpSequence seq = mpc::sim::readQpSequence(dataPath("qp/" + file));
  INFO(seq.error);
  REQUIRE(seq.error.empty());
  REQUIRE(seq.problems.size() == 100);
  int max_rows = 0;
  for (const QpProblem& p : seq.problems)
    max_rows = std::max(max_rows, static_cast<int>(p.A.rows()));
  if (file == "lemniscate-obstacle.qpseq") CHECK(max_rows >= 1);
  REQUIRE(max_rows <= 4);
  if (solver_kind == "dynamic") {
    mpc::QpSolver<double> solver(60, max_rows);
    replaySequence(solver, seq.problems, warm);
  } else {
    mpc::QpSolver<double, 60, 4> solver;
    replaySequence(solver, seq.problems, warm);
  }
}

TEST_CASE("QP data: index.tsv marks exactly the 18 positive definite problems", "[qp][data][mm]") {
  const std::vector<IndexRow> rows = readIndex();
  REQUIRE(rows.size() == 62);
  std::set<std::string> pd;
  for (const IndexRow& row : rows) {
    if (row.positive_definite) pd.insert(row.name);
  }
  const std::set<std::string> expected(positiveDefiniteNames().begin(),
                                       positiveDefiniteNames().end());
  CHECK(pd == expected);
}

TEST_CASE("QP data: Maros-Meszaros positive definite problems reach the reference objective",
          "[qp][data][mm]") {
  const std::string name = GENERATE(from_range(positiveDefiniteNames()));
  CAPTURE(name);
  DYNAMIC_SECTION(name) {
    const MarosMeszarosRun run = solveMarosMeszaros(name);
    CAPTURE(run.objective, run.reference, run.seconds);
    REQUIRE(run.setup == QpSetupStatus::Success);
    REQUIRE(run.status == QpStatus::Optimal);
    CHECK(run.solution_finite);
    CHECK(objectiveMatches(name, run.objective, run.reference));
    // Scaled KKT residuals (the data span many orders of magnitude).
    INFO("worst KKT residual: " << run.kkt.worst);
    CHECK(run.kkt.max() <= 1e-6);
  }
}

TEST_CASE("QP data: Maros-Meszaros singular problems never claim a wrong optimum",
          "[qp][data][mm]") {
  // H singular (or, for VALUES, slightly indefinite): the solver is for strictly
  // convex QPs, so NotPositiveDefinite is the honest answer; an Optimal status
  // is acceptable only with the reference objective.
  int count = 0;
  int solved = 0;
  int refused = 0;  // setHessian said NotPositiveDefinite
  std::string solved_names;
  double seconds = 0;
  for (const IndexRow& row : readIndex()) {
    if (row.positive_definite) continue;
    ++count;
    INFO("problem " << row.name);
    const MarosMeszarosRun run = solveMarosMeszaros(row.name);
    seconds += run.seconds;
    CAPTURE(toString(run.setup), toString(run.status), run.objective, run.reference);
    CHECK(run.solution_finite);
    if (run.setup != QpSetupStatus::Success) {
      // setHessian failed: every solve must refuse.
      ++refused;
      CHECK(run.setup == QpSetupStatus::NotPositiveDefinite);
      CHECK(run.status == QpStatus::InvalidInput);
    } else if (run.status == QpStatus::Optimal) {
      CHECK(objectiveMatches(row.name, run.objective, run.reference));
      if (objectiveMatches(row.name, run.objective, run.reference)) {
        ++solved;
        solved_names += " " + row.name;
      }
    }
  }
  CHECK(count == 44);
  std::printf("Maros-Meszaros singular problems: %d of %d solved to the reference objective%s%s; "
              "%d refused as not positive definite (%.2f s)\n",
              solved, count, solved > 0 ? ":" : "", solved_names.c_str(), refused, seconds);
  WARN("Maros-Meszaros singular problems solved correctly: " << solved << " of " << count);
}
