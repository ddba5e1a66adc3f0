// The step QP of the paper (3N variables, ±1 bounds, 0–3 obstacle rows at
// N = 20) as the planner builds it along the obstacle run, solved by the
// bundled solver cold and warm for N = 10, 20, 40, 80; the same run without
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

// Solves the recorded QPs in order, one per iteration; warm starts from the
// previous bound set moved one stage (3 bounds) forward, as the planner does
// (rows are not guessed: the recording does not say which row is which).
// With the planner's default row policy (a row per colliding sample) the
// obstacle run's row count grows with N: mean_rows says how many.
template <int N, bool Warm, int Obstacles = 1>
void BM_PaperQp(benchmark::State& state) {
  constexpr int n = 3 * N;
  const RecordedRun& rec = run<N, Obstacles>();
  auto solver = std::make_unique<mpc::QpSolver<double, n, n>>();
  solver->settings.compute_residuals = false;
  solver->setHessian(rec.hessian);
  typename mpc::QpSolver<double, n, n>::ActiveSet warm;
  warm.setZero(solver->activeSet().size());
  std::vector<double> samples;
  std::size_t k = 0;
  long iterations = 0;
  long rows = 0;
  for (auto _ : state) {
    const auto& qp = rec.qps[k];
    if (Warm) {
      const auto& last = solver->activeSet();
      for (int i = 0; i < n; ++i) warm(i) = last(i < n - 3 ? i + 3 : i);
      for (int r = 0; r < n; ++r) warm(n + r) = 0;
      solver->setWarmStart(warm);
    }
    const auto t0 = std::chrono::steady_clock::now();
    solver->solve(qp.gradient, rec.lower, rec.upper, qp.rows, qp.row_lower, qp.row_upper);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(solver->solution().data());
    samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    iterations += solver->info().iterations;
    rows += qp.rows.rows();
    k = (k + 1) % rec.qps.size();
  }
  mpc::bench::reportPercentiles(state, samples);
  state.counters["mean_iter"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.counters["mean_rows"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kAvgIterations);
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

BENCHMARK_TEMPLATE(BM_PaperQp, 10, false)->Name("PaperQp/N10/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 10, true)->Name("PaperQp/N10/warm");
BENCHMARK_TEMPLATE(BM_PaperQp, 20, false)->Name("PaperQp/N20/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 20, true)->Name("PaperQp/N20/warm");
BENCHMARK_TEMPLATE(BM_PaperQp, 40, false)->Name("PaperQp/N40/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 40, true)->Name("PaperQp/N40/warm");
BENCHMARK_TEMPLATE(BM_PaperQp, 80, false)->Name("PaperQp/N80/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 80, true)->Name("PaperQp/N80/warm");
BENCHMARK_TEMPLATE(BM_PaperQp, 10, false, 0)->Name("TrackingQp/N10/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 20, false, 0)->Name("TrackingQp/N20/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 40, false, 0)->Name("TrackingQp/N40/cold");
BENCHMARK_TEMPLATE(BM_PaperQp, 80, false, 0)->Name("TrackingQp/N80/cold");
BENCHMARK_TEMPLATE(BM_UnconstrainedFloor, 10)->Name("UnconstrainedFloor/N10");
BENCHMARK_TEMPLATE(BM_UnconstrainedFloor, 20)->Name("UnconstrainedFloor/N20");
BENCHMARK_TEMPLATE(BM_UnconstrainedFloor, 40)->Name("UnconstrainedFloor/N40");
BENCHMARK_TEMPLATE(BM_UnconstrainedFloor, 80)->Name("UnconstrainedFloor/N80");

BENCHMARK_MAIN();
