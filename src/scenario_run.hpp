// The closed loop of one scenario for a compile-time horizon N, instantiated
// once for N = 10, 20, 40 in scenario_run.cpp; scenario.cpp dispatches on the
// run-time N.
#pragma once

#include "qpseq.hpp"
#include "scenario.hpp"

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/model.hpp>
#include <mpc/trajectory.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>

namespace mpc::sim {

/// Distance from o to the segment [a, b].
double segmentDistance(const Vector3& a, const Vector3& b, const Vector3& o);

/// Least distance to the obstacle's centre along the path from state `from`
/// to state `to` over h with constant acceleration, sampled at h/50; the
/// obstacle moves on from its position at `start_time`.
double continuousDistance(const Vector6& from, const Vector6& to, double h,
                          const Obstacle<double>& obstacle, double start_time);

template <int N>
RunResult runWithHorizon(const Scenario& scenario, const RunOptions& options,
                         SmoothingMode smoothing) {
  RunResult run;
  run.label = scenario.name;
  run.smoothing = smoothing;
  PlannerConfig<double> config =
      options.preset == Preset::Paper ? PlannerConfig<double>::paper() : PlannerConfig<double>{};
  config.sampling_time = scenario.sampling_time;
  if (options.policy) config.row_policy = *options.policy;
  config.smoothing = smoothing;
  if (options.activation_margin) config.activation_margin = *options.activation_margin;
  if (options.continuous_clearance) config.continuous_clearance = *options.continuous_clearance;
  if (options.edit_config) options.edit_config(config);
  // The planner is large for big N: keep it off the stack.
  auto planner = std::make_unique<Planner<N>>(config);
  if (planner->setupStatus() != PlannerSetupStatus::Success) {
    run.error = std::string("planner config: ") + toString(planner->configIssue());
    return run;
  }
  if (planner->setObstacles(scenario.obstacles) != PlannerSetupStatus::Success) {
    run.error = "obstacles refused";
    return run;
  }

  const double h = scenario.sampling_time;
  const Lemniscate<double> lemniscate;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);

  // The calls: one per h, or at options.rate_hz, each period within
  // ±options.jitter of 1/rate.
  const double period = options.rate_hz ? 1.0 / *options.rate_hz : h;
  if (!(period > 0.0) || !std::isfinite(period) || !(options.jitter >= 0.0) ||
      !(options.jitter < 1.0) || (options.jitter > 0.0 && options.plant != PlantKind::Linear)) {
    run.error = "rate must be > 0, jitter in [0, 1) and only with the linear plant";
    return run;
  }
  std::uniform_real_distribution<double> jitter(-options.jitter, options.jitter);
  const double duration = scenario.steps * h;

  RigidBodyPlantSettings rigid = options.rigid_body;
  rigid.control_period = period;
  RigidBodyPlant rigid_plant(rigid);
  AttitudeThrustMapSettings<double> map_settings;
  map_settings.mass = rigid.mass;
  map_settings.gravity = rigid.gravity;
  map_settings.max_thrust = 4.0 * rigid.mass * rigid.gravity;
  const AttitudeThrustMap<double> map(map_settings);
  Vector6 x = scenario.start;
  if (options.plant == PlantKind::RigidBody) {
    rigid_plant.reset(x.head<3>(), x.tail<3>());
    if (rigid_plant.status() != PlantStatus::Success) {
      run.error = "rigid-body plant settings refused";
      return run;
    }
  }

  std::ofstream record;
  int recorded = 0;
  if (!options.record_qp.empty()) {
    // Problems are numbered by their place in the file.
    std::ifstream existing(options.record_qp);
    for (std::string line; std::getline(existing, line);) {
      if (line.rfind("problem ", 0) == 0) ++recorded;
    }
    record.open(options.record_qp, std::ios::app);
    if (!record) {
      run.error = "cannot write " + options.record_qp;
      return run;
    }
    if (record.tellp() == 0) record << "qpseq 1\n";
    record << "# " << scenario.name << ", N = " << N
           << ", the hard QP of every step without fallback\n";
  }

  Eigen::Matrix<double, 3, N> reference;
  const bool timed = options.rate_hz.has_value();
  double t = 0.0;
  for (int k = 0; timed ? t < duration - 1e-9 : k < scenario.steps; ++k) {
    if (!timed) t = k * h;
    const double dt = options.jitter > 0.0 ? period * (1.0 + jitter(rng)) : period;
    StepRecord rec;
    rec.step = k;
    rec.time = t;
    rec.true_state = x;
    rec.measured = x;
    for (int i = 0; i < 3; ++i) {
      if (scenario.position_noise > 0) rec.measured(i) += scenario.position_noise * gauss(rng);
      if (scenario.velocity_noise > 0) rec.measured(3 + i) += scenario.velocity_noise * gauss(rng);
    }
    sampleHorizon(lemniscate, t, h, reference);
    rec.reference = timed ? lemniscate(t + dt) : Vector3(reference.col(0));
    const auto started = std::chrono::steady_clock::now();
    rec.status =
        timed ? planner->step(t, rec.measured, reference) : planner->step(rec.measured, reference);
    rec.solve_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - started)
            .count();
    const auto& result = planner->result();
    if (record.is_open() && result.fallback == Fallback::None) {
      const QpView<double> qp = planner->lastQp();
      QpProblem p;
      p.index = recorded++;
      p.H = planner->hessian();
      p.f = qp.gradient;
      p.A = qp.rows;
      p.lA = qp.row_lower;
      p.uA = qp.row_upper;
      p.lb = qp.lower;
      p.ub = qp.upper;
      p.x = Eigen::Map<const Eigen::VectorXd>(result.planned_inputs.data(), 3 * N);
      writeQpProblem(record, p);
    }
    rec.command = result.command;
    rec.fed = result.smoothing.fed_state;
    rec.aps_error = result.smoothing.error;
    rec.aps_reset = result.smoothing.reset;
    rec.fed_measured = result.smoothing.fed_measured;
    rec.fed_near_obstacle = result.smoothing.near_obstacle;
    rec.obstacle_rows = result.num_rows;
    rec.qp_iterations = result.active_set_changes;
    rec.qp_solves = result.qp_solves;
    rec.fallback = result.fallback;
    rec.obstacle_distance = std::numeric_limits<double>::infinity();
    for (const auto& o : scenario.obstacles) {
      rec.obstacle_distance = std::min(rec.obstacle_distance, (x.head<3>() - o.centre).norm());
    }
    const int control_step = timed ? static_cast<int>(std::floor(t / h + 1e-9)) : k;
    for (const auto& d : scenario.disturbances) {
      if (d.step == control_step) rec.disturbance += d.acceleration;
    }
    // Plant: the model itself, or the rigid body behind the exact map.
    if (options.plant == PlantKind::Linear) {
      x = stepModel<double>(x, rec.command + rec.disturbance, timed ? dt : h);
    } else {
      AttitudeCommand<double> cmd;
      map.exact(rec.command, cmd);
      rigid_plant.step(cmd, rec.disturbance);
      x = rigid_plant.state();
    }
    rec.error = (x.head<3>() - rec.reference).norm();
    run.steps.push_back(rec);
    if (timed) t += dt;
  }
  run.metrics = computeMetrics(scenario, run.steps);
  // The final state's distance counts too: append it to the per-sample minimum.
  for (std::size_t o = 0; o < scenario.obstacles.size(); ++o) {
    run.metrics.min_obstacle_distance[o] = std::min(
        run.metrics.min_obstacle_distance[o], (x.head<3>() - scenario.obstacles[o].centre).norm());
    const Vector3 last = run.steps.empty() ? x.head<3>() : run.steps.back().true_state.head<3>();
    run.metrics.min_obstacle_distance_between_samples[o] =
        std::min(run.metrics.min_obstacle_distance_between_samples[o],
                 segmentDistance(last, x.head<3>(), scenario.obstacles[o].centre));
    if (!run.steps.empty()) {
      const double last_period = (timed ? t : scenario.steps * h) - run.steps.back().time;
      run.metrics.min_obstacle_distance_continuous[o] =
          std::min(run.metrics.min_obstacle_distance_continuous[o],
                   continuousDistance(run.steps.back().true_state, x, last_period,
                                      scenario.obstacles[o], run.steps.back().time));
    }
  }
  return run;
}

extern template RunResult runWithHorizon<10>(const Scenario&, const RunOptions&, SmoothingMode);
extern template RunResult runWithHorizon<20>(const Scenario&, const RunOptions&, SmoothingMode);
extern template RunResult runWithHorizon<40>(const Scenario&, const RunOptions&, SmoothingMode);

}  // namespace mpc::sim
