// The step QP of the paper (3N variables, ±1 bounds, 0–3 obstacle rows at
// N = 20) as the planner builds it along the obstacle run, solved by the
// bundled solver cold, warm, and fed as the planner feeds it (rows warm-started
// too, H⁻¹aᵀ supplied) for N = 10, 20, 40, 80; the same run without
// the obstacle (TrackingQp: bounds only); and the floor: the unconstrained
// minimiser with the same prefactored H, so the solver's overhead shows as a
// ratio.
#include "bench_common.hpp"

#include <mpc/qp/qp_solver.hpp>

#include <Eigen/Cholesky>

#include <chrono>

namespace {

using mpc::bench::RecordedRun;

template <int N, int Obstacles>
const RecordedRun& run() {
  static const RecordedRun recorded = mpc::bench::recordRun(N, Obstacles);
  return recorded;
}

// How a benchmark hands each recorded QP to the solver.
enum class Feed {
  Cold,     ///< no warm start, the solver forms every row's H⁻¹aᵀ
  Warm,     ///< + the previous bound set moved one stage (3 bounds) forward
  Planner,  ///< as Planner::step does: + rows warm-started from the row of the
            ///< same sphere one sample later last step, and H⁻¹aᵀ supplied
};

// The planner's warm start for the next step (detail/planner_step.hpp, setWarmStart):
// bounds move one stage forward (the last stage repeats); with Feed::Planner a
// row takes the side that the row of the same sphere and absolute time had.
template <int n, typename Last, typename ActiveSet>
void shiftedActiveSet(const Last& last, const mpc::bench::RecordedQp& before,
                      const mpc::bench::RecordedQp& now, bool with_rows, ActiveSet& warm) {
  for (int i = 0; i < n; ++i) warm(i) = last(i < n - 3 ? i + 3 : i);
  for (int r = 0; r < n; ++r) warm(n + r) = 0;
  if (!with_rows) return;
  for (std::size_t k = 0; k < now.row_origins.size(); ++k) {
    for (std::size_t j = 0; j < before.row_origins.size(); ++j) {
      if (before.row_origins[j].obstacle == now.row_origins[k].obstacle &&
          before.row_origins[j].sample == now.row_origins[k].sample + 1) {
        warm(n + static_cast<int>(k)) = last(n + static_cast<int>(j));
      }
    }
  }
}

// Solves the recorded QPs in order, one per iteration. Each QP is first
// written (untimed) into buffers laid out as the planner's, the rows
// transposed into a 3N×capacity matrix and H⁻¹Aᵀ beside them, because the
// planner builds its QP right before it solves it: the solver finds its input
// in cache and reads the rows in place. With the planner's default row policy
// (a row per colliding sample) the obstacle run's row count grows with N:
// mean_rows says how many; mean_active is the final active-set size.
template <int N, Feed How, int Obstacles = 1>
void BM_PaperQp(benchmark::State& state) {
  constexpr int n = 3 * N;
  const RecordedRun& rec = run<N, Obstacles>();
  auto solver = std::make_unique<mpc::QpSolver<double, n, n>>();
  solver->setHessian(rec.hessian);
  typename mpc::QpSolver<double, n, n>::ActiveSet warm;
  warm.setZero(solver->activeSet().size());
  Eigen::MatrixXd rows_t(n, n), directions(n, n);
  Eigen::VectorXd gradient(n), row_lower(n), row_upper(n);
  std::vector<double> samples;
  std::size_t k = 0;
  long iterations = 0;
  long rows = 0;
  long active = 0;
  for (auto _ : state) {
    const auto& qp = rec.qps[k];
    const auto m = qp.rows.rows();
    if (How != Feed::Cold && k > 0) {
      shiftedActiveSet<n>(solver->activeSet(), rec.qps[k - 1], qp, How == Feed::Planner, warm);
      solver->setWarmStart(warm);
    }
    gradient = qp.gradient;
    rows_t.leftCols(m) = qp.rows.transpose();
    directions.leftCols(m) = qp.row_directions;
    row_lower.head(m) = qp.row_lower;
    row_upper.head(m) = qp.row_upper;
    const auto t0 = std::chrono::steady_clock::now();
    if (How == Feed::Planner) {
      solver->solveWithDirections(gradient, rec.lower, rec.upper, rows_t.leftCols(m).transpose(),
                                  row_lower.head(m), row_upper.head(m), directions.leftCols(m));
    } else {
      solver->solve(gradient, rec.lower, rec.upper, rows_t.leftCols(m).transpose(),
                    row_lower.head(m), row_upper.head(m));
    }
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(solver->solution().data());
    samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    iterations += solver->info().iterations;
    rows += m;
    active += solver->info().active_constraints;
    k = (k + 1) % rec.qps.size();
  }
  mpc::bench::reportPercentiles(state, samples);
  state.counters["mean_iter"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.counters["mean_rows"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kAvgIterations);
  state.counters["mean_active"] =
      benchmark::Counter(static_cast<double>(active), benchmark::Counter::kAvgIterations);
}

// The floor: x = −L⁻ᵀ(L⁻¹f) with a stored inverse Cholesky factor.
template <int N>
void BM_UnconstrainedFloor(benchmark::State& state) {
  constexpr int n = 3 * N;
  const RecordedRun& rec = run<N, 1>();
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
  const Matrix l_inv = rec.hessian.llt().matrixL().solve(Matrix::Identity(n, n));
  Eigen::VectorXd y(n), x(n);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& f = rec.qps[k].gradient;
    y.noalias() = l_inv.triangularView<Eigen::Lower>() * f;
    x.noalias() = -(l_inv.transpose().triangularView<Eigen::Upper>() * y);
    benchmark::DoNotOptimize(x.data());
    k = (k + 1) % rec.qps.size();
  }
}

}  // namespace

#define MPC_PAPER_QP(N)                                                              \
  BENCHMARK_TEMPLATE(BM_PaperQp, N, Feed::Cold)->Name("PaperQp/N" #N "/cold");       \
  BENCHMARK_TEMPLATE(BM_PaperQp, N, Feed::Warm)->Name("PaperQp/N" #N "/warm");       \
  BENCHMARK_TEMPLATE(BM_PaperQp, N, Feed::Planner)->Name("PaperQp/N" #N "/planner"); \
  BENCHMARK_TEMPLATE(BM_PaperQp, N, Feed::Cold, 0)->Name("TrackingQp/N" #N "/cold"); \
  BENCHMARK_TEMPLATE(BM_UnconstrainedFloor, N)->Name("UnconstrainedFloor/N" #N)
MPC_PAPER_QP(10);
MPC_PAPER_QP(20);
MPC_PAPER_QP(40);
MPC_PAPER_QP(80);

BENCHMARK_MAIN();
