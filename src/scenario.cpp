#include "scenario.hpp"
#include "scenario_run.hpp"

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

const char* toString(Preset preset) { return preset == Preset::Paper ? "paper" : "default"; }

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

double segmentDistance(const Vector3& a, const Vector3& b, const Vector3& o) {
  const Vector3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((o - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - o).norm();
}

double continuousDistance(const Vector6& from, const Vector6& to, double h,
                          const Obstacle<double>& obstacle, double start_time) {
  // The constant acceleration that carries `from` to `to` in h (for the
  // linear plant: the command plus the disturbance).
  const Vector3 p0 = from.head<3>();
  const Vector3 v0 = from.tail<3>();
  const Vector3 a = 2.0 * (to.head<3>() - p0 - h * v0) / (h * h);
  double least = std::numeric_limits<double>::infinity();
  for (int j = 0; j <= 50; ++j) {
    const double tau = h * j / 50.0;
    const Vector3 p = p0 + tau * v0 + 0.5 * tau * tau * a;
    const Vector3 centre = obstacle.centre + (start_time + tau) * obstacle.velocity;
    least = std::min(least, (p - centre).norm());
  }
  return least;
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t k = v.size() / 2;
  return v.size() % 2 ? v[k] : 0.5 * (v[k - 1] + v[k]);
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
  m.min_obstacle_distance_continuous = m.min_obstacle_distance;
  double sse = 0.0;
  double sse_after = 0.0;
  int after = 0;
  Vector3 previous_u = Vector3::Zero();
  std::vector<double> times;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const StepRecord& s = steps[k];
    sse += s.error * s.error;
    if (s.time >= 10.0 * scenario.sampling_time - 1e-9) {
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
                     segmentDistance(s.true_state.head<3>(), steps[k + 1].true_state.head<3>(), c));
        m.min_obstacle_distance_continuous[o] =
            std::min(m.min_obstacle_distance_continuous[o],
                     continuousDistance(s.true_state, steps[k + 1].true_state,
                                        steps[k + 1].time - s.time, scenario.obstacles[o], s.time));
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
