// One planner step (APS + obstacle rows + QP + result) along the paper's
// obstacle run, for N = 10, 20, 40, 80 and 0, 1, 4, 16 obstacles. One
// benchmark iteration is a whole 100-step run; the counters give the median,
// 99th percentile and maximum of the single steps.
//
// The run is deterministic, so step k does the same work in every repetition;
// `worst_step_us` is the largest over k of step k's fastest repetition. It is
// the worst step's own cost with the interrupts and preemptions of a shared
// machine filtered out (max_us keeps them), which is what a flight computer
// running the planner on an isolated real-time core would see.
#include "bench_common.hpp"

#include <algorithm>
#include <chrono>
#include <limits>

namespace {

template <int N>
void BM_PlannerStep(benchmark::State& state) {
  const int obstacles = static_cast<int>(state.range(0));
  auto planner = std::make_unique<mpc::Planner<N>>();
  const auto set = mpc::bench::obstacleSet(obstacles);
  const mpc::Lemniscate<double> path;
  Eigen::Matrix<double, 3, N> reference;
  std::vector<double> samples;
  std::vector<double> fastest(100, std::numeric_limits<double>::infinity());
  int steps = 0;
  for (auto _ : state) {
    planner->reset();
    planner->setObstacles(set);
    mpc::State<double> x;
    x << 0, 0, 0.2, 0, 0, 0;
    for (int k = 0; k < 100; ++k) {
      mpc::sampleHorizon(path, 0.2 * k, 0.2, reference);
      const auto t0 = std::chrono::steady_clock::now();
      planner->step(x, reference);
      const auto t1 = std::chrono::steady_clock::now();
      const double us = std::chrono::duration<double, std::micro>(t1 - t0).count();
      samples.push_back(us);
      fastest[static_cast<std::size_t>(k)] = std::min(fastest[static_cast<std::size_t>(k)], us);
      x = mpc::stepModel<double>(x, planner->result().command, 0.2);
      benchmark::DoNotOptimize(x.data());
    }
    steps += 100;
  }
  mpc::bench::reportPercentiles(state, samples);
  state.counters["worst_step_us"] = *std::max_element(fastest.begin(), fastest.end());
  state.counters["runs"] = static_cast<double>(steps / 100);  // repetitions behind worst_step_us
  state.SetItemsProcessed(steps);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_PlannerStep, 10)->Name("PlannerStep/N10")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 20)->Name("PlannerStep/N20")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 40)->Name("PlannerStep/N40")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 80)->Name("PlannerStep/N80")->Arg(0)->Arg(1)->Arg(4)->Arg(16);

BENCHMARK_MAIN();
