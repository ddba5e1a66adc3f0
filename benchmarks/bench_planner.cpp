// One planner step (APS + obstacle rows + QP + result) along the paper's
// obstacle run, for N = 10, 20, 40, 80 and 0, 1, 4, 16 obstacles, in double
// and (N = 10, 20) float. One benchmark iteration is a whole 100-step run;
// the counters give the median, 99th percentile and maximum of the single
// steps, the steps whose active-set budget ran out (`budget_exhausted`),
// the steps that fell back to the previous plan or braking (`fallbacks`),
// and the planner's bytes (`bytes`: sizeof, its whole footprint while its QP
// workspace fits in the object, up to 128 KiB; beyond that, N = 80 here, the
// workspace is on the heap and not counted).
//
// The run is deterministic, so step k does the same work in every repetition;
// `worst_step_us` is the largest over k of step k's fastest repetition. It is
// the worst step's own cost with the interrupts and preemptions of a shared
// machine filtered out (max_us keeps them), which is what a flight computer
// running the planner on an isolated real-time core would see.
//
// PlannerStep/N40/budget60/16 runs N = 40 with 16 spheres under a step
// budget of 60 active-set changes (PlannerConfig::active_set_budget): the
// bounded step, whose cost the budget caps and whose fallbacks it counts.
#include "bench_common.hpp"

#include <algorithm>
#include <chrono>
#include <limits>

namespace {

template <int N, typename Scalar = double, int Budget = 0>
void BM_PlannerStep(benchmark::State& state) {
  const int obstacles = static_cast<int>(state.range(0));
  mpc::PlannerConfig<Scalar> config;
  config.active_set_budget = Budget;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>(config);
  std::vector<mpc::Obstacle<Scalar>> set;
  for (const auto& o : mpc::bench::obstacleSet(obstacles)) {
    mpc::Obstacle<Scalar> cast;
    cast.centre = o.centre.template cast<Scalar>();
    cast.velocity = o.velocity.template cast<Scalar>();
    cast.radius = static_cast<Scalar>(o.radius);
    set.push_back(cast);
  }
  const mpc::Lemniscate<Scalar> path;
  Eigen::Matrix<Scalar, 3, N> reference;
  int budget_exhausted = 0;
  int fallbacks = 0;
  std::vector<double> samples;
  std::vector<double> fastest(100, std::numeric_limits<double>::infinity());
  int steps = 0;
  for (auto _ : state) {
    planner->reset();
    planner->setObstacles(set);
    mpc::State<Scalar> x;
    x << 0, 0, Scalar(0.2), 0, 0, 0;
    for (int k = 0; k < 100; ++k) {
      mpc::sampleHorizon(path, Scalar(0.2) * Scalar(k), Scalar(0.2), reference);
      const auto t0 = std::chrono::steady_clock::now();
      planner->step(x, reference);
      const auto t1 = std::chrono::steady_clock::now();
      const double us = std::chrono::duration<double, std::micro>(t1 - t0).count();
      samples.push_back(us);
      fastest[static_cast<std::size_t>(k)] = std::min(fastest[static_cast<std::size_t>(k)], us);
      const auto& result = planner->result();
      budget_exhausted += result.status == mpc::PlannerStatus::BudgetExhausted;
      fallbacks += result.fallback == mpc::Fallback::PreviousPlan ||
                   result.fallback == mpc::Fallback::Braking;
      x = mpc::stepModel<Scalar>(x, result.command, Scalar(0.2));
      benchmark::DoNotOptimize(x.data());
    }
    steps += 100;
  }
  mpc::bench::reportPercentiles(state, samples);
  state.counters["worst_step_us"] = *std::max_element(fastest.begin(), fastest.end());
  state.counters["runs"] = static_cast<double>(steps / 100);  // repetitions behind worst_step_us
  state.counters["budget_exhausted"] = static_cast<double>(budget_exhausted) * 100.0 / steps;
  state.counters["fallbacks"] = static_cast<double>(fallbacks) * 100.0 / steps;  // per 100 steps
  state.counters["bytes"] = static_cast<double>(sizeof(mpc::Planner<N, Scalar>));
  state.SetItemsProcessed(steps);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_PlannerStep, 10)->Name("PlannerStep/N10")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 20)->Name("PlannerStep/N20")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 40)->Name("PlannerStep/N40")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 80)->Name("PlannerStep/N80")->Arg(0)->Arg(1)->Arg(4)->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 40, double, 60)->Name("PlannerStep/N40/budget60")->Arg(16);
BENCHMARK_TEMPLATE(BM_PlannerStep, 10, float)->Name("PlannerStep/N10/float")->Arg(1);
BENCHMARK_TEMPLATE(BM_PlannerStep, 20, float)->Name("PlannerStep/N20/float")->Arg(1);

BENCHMARK_MAIN();
