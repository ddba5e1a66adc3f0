// recordRun() of bench_common.hpp: the obstacle run's step QPs, recorded with
// the planner itself (compiled here once, at -O1; see CMakeLists.txt).
#include "bench_common.hpp"

namespace mpc::bench {
namespace {

template <int N>
RecordedRun recordWith(int obstacles, int steps) {
  auto planner = std::make_unique<Planner<N>>();
  planner->setObstacles(obstacleSet(obstacles));
  RecordedRun run;
  State<double> x;
  x << 0, 0, 0.2, 0, 0, 0;
  Eigen::Matrix<double, 3, N> reference;
  const Lemniscate<double> path;
  for (int k = 0; k < steps; ++k) {
    sampleHorizon(path, 0.2 * k, 0.2, reference);
    planner->step(x, reference);
    const QpView<double> qp = planner->lastQp();
    if (k == 0) {
      run.hessian = planner->hessian();
      run.lower = qp.lower;
      run.upper = qp.upper;
    }
    const auto& rows = planner->result().rows;
    run.qps.push_back(RecordedQp{qp.gradient,
                                 qp.rows,
                                 qp.row_lower,
                                 qp.row_upper,
                                 qp.row_directions,
                                 {rows.begin(), rows.begin() + qp.rows.rows()}});
    x = stepModel<double>(x, planner->result().command, 0.2);
  }
  return run;
}

}  // namespace

RecordedRun recordRun(int horizon, int obstacles, int steps) {
  switch (horizon) {
    case 10: return recordWith<10>(obstacles, steps);
    case 20: return recordWith<20>(obstacles, steps);
    case 40: return recordWith<40>(obstacles, steps);
    case 80: return recordWith<80>(obstacles, steps);
    default: return RecordedRun{};
  }
}

}  // namespace mpc::bench
