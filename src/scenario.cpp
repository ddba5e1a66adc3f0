#include "scenario.hpp"

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/model.hpp>
#include <mpc/trajectory.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

namespace mpc::sim {

const std::vector<std::string>& scenarioNames() {
  static const std::vector<std::string> names{"tracking", "obstacle", "aps-vs-cps", "full",
                                              "noise"};
  return names;
}

const std::vector<int>& supportedHorizons() {
  static const std::vector<int> horizons{10, 20, 40};
  return horizons;
}

const char* toString(PlantKind plant) {
  return plant == PlantKind::Linear ? "linear" : "rigid-body";
}

std::optional<Scenario> makeScenario(const std::string& name) {
  Scenario s;
  s.name = name;
  Obstacle<double> paper_obstacle;
  paper_obstacle.centre = Vector3(0.0, 0.0, 0.75);
  paper_obstacle.radius = 0.25;
  // Disturbance magnitudes. A kick of a m/s² over one 0.2 s step moves the
  // vehicle ½a h² = 0.02a m and gives it a·h = 0.2a m/s of extra velocity.
  // While APS feeds its own prediction, that velocity opens the error
  // e = ‖ȳ − ŷ[1|k−1]‖ by about 0.2a·0.2 m per step until it reaches ē.
  if (name == "tracking") {
    s.description = "Fig. 3: lemniscate, no obstacle, no disturbance";
  } else if (name == "obstacle") {
    s.description = "Fig. 4: lemniscate through a sphere at (0, 0, 0.75), r = 0.25 m";
    s.obstacles.push_back(paper_obstacle);
  } else if (name == "aps-vs-cps") {
    // Fig. 2: five kicks of 0.8 m/s² (0.16 m/s each), alternating in
    // direction so the drift they leave under APS partly cancels.
    s.description = "Fig. 2: obstacle, kicks at steps 20, 35, 50, 60, 75; CPS and APS";
    s.obstacles.push_back(paper_obstacle);
    s.disturbances = {{20, Vector3(0.8, 0.0, 0.0)},
                      {35, Vector3(0.0, -0.8, 0.0)},
                      {50, Vector3(-0.8, 0.0, 0.0)},
                      {60, Vector3(0.0, 0.8, 0.0)},
                      {75, Vector3(0.8, 0.0, 0.0)}};
    s.compare_smoothing = true;
  } else if (name == "full") {
    // Fig. 5: two small kicks (0.15 m/s², 0.03 m/s: far below ē for the rest
    // of the run) at 20 and 50, and one large (6 m/s² upward-sideways, an
    // immediate 0.12 m offset growing by 1.2 m/s) at 65 that crosses ē.
    s.description = "Fig. 5: obstacle, kicks at steps 20, 50 (small) and 65 (large), APS";
    s.obstacles.push_back(paper_obstacle);
    s.disturbances = {{20, Vector3(0.15, 0.0, 0.0)},
                      {50, Vector3(-0.15, 0.0, 0.0)},
                      {65, Vector3(4.0, 4.0, 2.0)}};
  } else if (name == "noise") {
    s.description = "tracking with zero-mean measurement noise (2 cm, 2 cm/s); CPS and APS";
    s.position_noise = 0.02;
    s.velocity_noise = 0.02;
    s.compare_smoothing = true;
  } else {
    return std::nullopt;
  }
  return s;
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t k = v.size() / 2;
  return v.size() % 2 ? v[k] : 0.5 * (v[k - 1] + v[k]);
}

// Distance from o to the segment [a, b].
double segmentDistance(const Vector3& a, const Vector3& b, const Vector3& o) {
  const Vector3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((o - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - o).norm();
}

template <int N>
RunResult runWithHorizon(const Scenario& scenario, const RunOptions& options,
                         SmoothingMode smoothing) {
  RunResult run;
  run.label = scenario.name;
  run.smoothing = smoothing;
  PlannerConfig<double> config;
  config.sampling_time = scenario.sampling_time;
  config.row_policy = options.policy;
  config.smoothing = smoothing;
  config.measure_time = true;
  if (options.activation_margin) config.activation_margin = *options.activation_margin;
  // The planner is large for big N: keep it off the stack.
  auto planner = std::make_unique<Planner<N>>(config);
  if (planner->status() != PlannerStatus::Success) {
    run.error = std::string("planner config: ") + toString(planner->configIssue());
    return run;
  }
  if (planner->setObstacles(scenario.obstacles) != PlannerStatus::Success) {
    run.error = "obstacles refused";
    return run;
  }

  const double h = scenario.sampling_time;
  const Lemniscate<double> lemniscate;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);

  RigidBodyPlantSettings rigid = options.rigid_body;
  rigid.control_period = h;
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

  Eigen::Matrix<double, 3, N> reference;
  for (int k = 0; k < scenario.steps; ++k) {
    const double t = k * h;
    StepRecord rec;
    rec.step = k;
    rec.time = t;
    rec.true_state = x;
    rec.measured = x;
    for (int i = 0; i < 3; ++i) {
      if (scenario.position_noise > 0) rec.measured(i) += scenario.position_noise * gauss(rng);
      if (scenario.velocity_noise > 0)
        rec.measured(3 + i) += scenario.velocity_noise * gauss(rng);
    }
    sampleHorizon(lemniscate, t, h, reference);
    rec.reference = reference.col(0);
    rec.status = planner->step(rec.measured, reference);
    const auto& result = planner->result();
    rec.command = result.command;
    rec.fed = result.smoothing.fed_state;
    rec.aps_error = result.smoothing.error;
    rec.aps_reset = result.smoothing.reset;
    rec.fed_measured = result.smoothing.fed_measured;
    rec.obstacle_rows = result.num_rows;
    rec.qp_iterations = result.qp.iterations;
    rec.qp_solves = result.qp_solves;
    rec.solve_us = result.solve_time_us;
    rec.fallback = result.fallback;
    rec.obstacle_distance = std::numeric_limits<double>::infinity();
    for (const auto& o : scenario.obstacles) {
      rec.obstacle_distance = std::min(rec.obstacle_distance, (x.head<3>() - o.centre).norm());
    }
    for (const auto& d : scenario.disturbances) {
      if (d.step == k) rec.disturbance += d.acceleration;
    }
    // Plant: the model itself, or the rigid body behind the exact map.
    if (options.plant == PlantKind::Linear) {
      x = stepModel<double>(x, rec.command + rec.disturbance, h);
    } else {
      AttitudeCommand<double> cmd;
      map.exact(rec.command, cmd);
      rigid_plant.step(cmd, rec.disturbance);
      x = rigid_plant.state();
    }
    rec.error = (x.head<3>() - rec.reference).norm();
    run.steps.push_back(rec);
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
  }
  return run;
}

RunResult dispatch(const Scenario& scenario, const RunOptions& options, SmoothingMode mode) {
  switch (options.horizon) {
    case 10: return runWithHorizon<10>(scenario, options, mode);
    case 20: return runWithHorizon<20>(scenario, options, mode);
    case 40: return runWithHorizon<40>(scenario, options, mode);
    default: {
      RunResult r;
      r.label = scenario.name;
      r.error = "unsupported horizon " + std::to_string(options.horizon) + " (use 10, 20 or 40)";
      return r;
    }
  }
}

}  // namespace

RunMetrics computeMetrics(const Scenario& scenario, const std::vector<StepRecord>& steps) {
  RunMetrics m;
  const std::size_t num_obstacles = scenario.obstacles.size();
  m.min_obstacle_distance.assign(num_obstacles, std::numeric_limits<double>::infinity());
  m.min_obstacle_distance_between_samples = m.min_obstacle_distance;
  double sse = 0.0;
  double sse_after = 0.0;
  int after = 0;
  Vector3 previous_u = Vector3::Zero();
  std::vector<double> times;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const StepRecord& s = steps[k];
    sse += s.error * s.error;
    if (s.step >= 10) {
      sse_after += s.error * s.error;
      ++after;
    }
    m.max_error = std::max(m.max_error, s.error);
    m.max_abs_u = std::max(m.max_abs_u, s.command.cwiseAbs().maxCoeff());
    const double du = (s.command - previous_u).norm();
    m.jerk_sum += du * du;
    m.max_du = std::max(m.max_du, du);
    previous_u = s.command;
    if (s.aps_reset) {
      ++m.aps_resets;
      m.aps_reset_steps.push_back(s.step);
    }
    if (s.obstacle_rows > 0) ++m.obstacle_steps;
    if (s.fallback != Fallback::None) ++m.fallbacks;
    if (s.status != PlannerStatus::Success) ++m.not_clean;
    m.qp_iterations_max = std::max(m.qp_iterations_max, s.qp_iterations);
    times.push_back(s.solve_us);
    for (std::size_t o = 0; o < num_obstacles; ++o) {
      const Vector3& c = scenario.obstacles[o].centre;
      m.min_obstacle_distance[o] =
          std::min(m.min_obstacle_distance[o], (s.true_state.head<3>() - c).norm());
      if (k + 1 < steps.size()) {
        m.min_obstacle_distance_between_samples[o] =
            std::min(m.min_obstacle_distance_between_samples[o],
                     segmentDistance(s.true_state.head<3>(),
                                     steps[k + 1].true_state.head<3>(), c));
      }
    }
  }
  if (!steps.empty()) m.rmse = std::sqrt(sse / static_cast<double>(steps.size()));
  if (after > 0) m.rmse_after_takeoff = std::sqrt(sse_after / after);
  m.solve_us_median = median(times);
  m.solve_us_max = times.empty() ? 0.0 : *std::max_element(times.begin(), times.end());
  return m;
}

std::vector<RunResult> runScenario(const Scenario& scenario, const RunOptions& options) {
  std::vector<RunResult> runs;
  if (scenario.compare_smoothing && !options.smoothing) {
    for (SmoothingMode mode : {SmoothingMode::Continuous, SmoothingMode::Asynchronous}) {
      RunResult r = dispatch(scenario, options, mode);
      r.label = scenario.name + "/" + toString(mode);
      runs.push_back(std::move(r));
    }
  } else {
    runs.push_back(dispatch(scenario, options, options.smoothing.value_or(scenario.smoothing)));
  }
  return runs;
}

}  // namespace mpc::sim
