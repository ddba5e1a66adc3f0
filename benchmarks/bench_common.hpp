// Shared pieces of the Google Benchmark suite: the paper's obstacle run as a
// source of realistic step QPs and planner inputs, and percentile counters.
#pragma once

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <vector>

namespace mpc::bench {

/// One step QP, copied out of the planner (dense, run-time sized).
struct RecordedQp {
  Eigen::VectorXd gradient;
  Eigen::MatrixXd rows;
  Eigen::VectorXd row_lower, row_upper;
  Eigen::MatrixXd row_directions;            ///< H⁻¹ rowsᵀ, as the planner passes them
  std::vector<ObstacleRowInfo> row_origins;  ///< which sphere and sample made each row
};

/// The QPs of the paper's obstacle run (docs/design.md §5) with horizon N, and its H.
struct RecordedRun {
  Eigen::MatrixXd hessian;
  Eigen::VectorXd lower, upper;
  std::vector<RecordedQp> qps;
};

/// The paper's obstacle at (0, 0, 0.75) plus `count − 1` smaller spheres
/// placed on the lemniscate (so that each is met once a loop).
inline std::vector<Obstacle<double>> obstacleSet(int count) {
  std::vector<Obstacle<double>> set;
  const Lemniscate<double> path;
  for (int i = 0; i < count; ++i) {
    Obstacle<double> o;
    if (i == 0) {
      o.centre = Position<double>(0.0, 0.0, 0.75);
    } else {
      o.centre = path(20.0 * (i + 0.5) / count);
      o.radius = 0.15;
    }
    set.push_back(o);
  }
  return set;
}

/// Runs the paper's obstacle run (linear plant, 100 steps by default) with
/// Planner<horizon> (10, 20, 40 or 80) and `obstacles` spheres, and records
/// every step's hard QP. Defined in record_run.cpp, compiled once at -O1:
/// four planner instantiations at -O3 only to record data cost a minute of
/// build time.
RecordedRun recordRun(int horizon, int obstacles, int steps = 100);

/// Sets median, p99 and max counters (µs) from per-call samples.
inline void reportPercentiles(benchmark::State& state, std::vector<double> samples_us) {
  if (samples_us.empty()) return;
  std::sort(samples_us.begin(), samples_us.end());
  const auto at = [&](double q) {
    const std::size_t i = std::min(samples_us.size() - 1,
                                   static_cast<std::size_t>(q * (samples_us.size() - 1) + 0.5));
    return samples_us[i];
  };
  state.counters["median_us"] = at(0.5);
  state.counters["p99_us"] = at(0.99);
  state.counters["max_us"] = samples_us.back();
}

}  // namespace mpc::bench
