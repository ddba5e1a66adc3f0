// The paper's experiments (docs/design.md §5) as data, and a closed-loop runner
// shared by the tests, the lemniscate example and the benchmarks, so that all
// of them run the same experiment.
#pragma once

#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner.hpp>

#include "rigid_body_plant.hpp"

#include <Eigen/Core>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace mpc::sim {

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;

/// An extra acceleration on the plant, held for the whole control period
/// that starts at `step` (the paper's 0.2 s ramp, modelled by its effect
/// over that one period: an impulse of velocity acceleration·h).
struct Disturbance {
  int step = 0;                            ///< control step k at which it acts
  Vector3 acceleration = Vector3::Zero();  ///< m/s², world frame
};

/// One experiment: what the plant starts from, what it must track, what
/// disturbs it. Defaults: the paper's set-up (h = 0.2 s, 100 steps, start at
/// (0, 0, 0.2) at rest, lemniscate c = 1 m, period 20 s, z = 0.75 m).
struct Scenario {
  std::string name;         ///< tracking, obstacle, aps-vs-cps, full, noise
  std::string description;  ///< one line, for listings
  int steps = 100;
  double sampling_time = 0.2;
  Vector6 start = (Vector6() << 0, 0, 0.2, 0, 0, 0).finished();
  std::vector<Obstacle<double>> obstacles;  ///< empty: none
  std::vector<Disturbance> disturbances;
  double position_noise = 0.0;  ///< std of zero-mean Gaussian noise on measured position, m
  double velocity_noise = 0.0;  ///< std of zero-mean Gaussian noise on measured velocity, m/s
  SmoothingMode smoothing = SmoothingMode::Asynchronous;
  /// aps-vs-cps: run the same disturbances twice, CPS then APS.
  bool compare_smoothing = false;
};

/// Names of the scenarios, in the order the example runs them.
const std::vector<std::string>& scenarioNames();

/// The scenario of that name, or nullopt for an unknown name. The magnitudes
/// of the disturbances are defined (and explained) here, in scenario.cpp.
std::optional<Scenario> makeScenario(const std::string& name);

enum class PlantKind { Linear, RigidBody };
const char* toString(PlantKind plant);

/// Which planner rules a run uses: the library's, or the paper's as written
/// (PlannerConfig::paper()).
enum class Preset { Default, Paper };
const char* toString(Preset preset);

/// How to run a scenario.
struct RunOptions {
  int horizon = 20;  ///< N; one of supportedHorizons()
  PlantKind plant = PlantKind::Linear;
  Preset preset = Preset::Default;
  std::optional<ObstacleRowPolicy> policy;   ///< overrides the preset's
  std::optional<SmoothingMode> smoothing;    ///< overrides the scenario's
  std::optional<double> activation_margin;   ///< overrides the planner default
  std::optional<bool> continuous_clearance;  ///< overrides the preset's
  /// Planner calls per second (the timed step); empty: one per h. The horizon
  /// keeps its h; the plant moves between calls, a disturbance acts during
  /// the calls that start within its step [kh, (k+1)h).
  std::optional<double> rate_hz;
  /// Each call period drawn uniformly within ±jitter of 1/rate (linear plant).
  double jitter = 0.0;
  /// Applied to the planner's configuration last (tests: one rule at a time).
  std::function<void(PlannerConfig<double>&)> edit_config;
  unsigned seed = 1;                  ///< measurement noise
  RigidBodyPlantSettings rigid_body;  ///< for PlantKind::RigidBody
  /// Non-empty: append every step's hard QP that the planner solved
  /// (no fallback), with its solution, to this `.qpseq` file.
  std::string record_qp;
};

/// Horizons compiled into the harness.
const std::vector<int>& supportedHorizons();

/// One planner call of a run, as it happened (one per control step h, or
/// per call period with RunOptions::rate_hz).
struct StepRecord {
  int step = 0;                          ///< call index
  double time = 0.0;                     ///< when the call was made, s
  Vector6 true_state = Vector6::Zero();  ///< plant state at kh
  Vector6 measured = Vector6::Zero();    ///< what the planner was given
  Vector6 fed = Vector6::Zero();         ///< what the MPC planned from (APS)
  Vector3 reference = Vector3::Zero();   ///< desired position at the next call's time
  Vector3 command = Vector3::Zero();     ///< acceleration applied until the next call
  Vector3 disturbance = Vector3::Zero();
  double aps_error = 0.0;
  bool aps_reset = false;
  bool fed_measured = true;
  bool fed_near_obstacle = false;  ///< APS overridden: measurement fed near a sphere
  int obstacle_rows = 0;
  double obstacle_distance = 0.0;  ///< min over obstacles of ‖p(kh) − O‖ (inf if none)
  int qp_iterations = 0;  ///< active-set changes of all the step's QP solves (the budget's unit)
  int qp_solves = 0;
  double solve_us = 0.0;
  PlannerStatus status = PlannerStatus::NotRun;
  Fallback fallback = Fallback::None;
  double error = 0.0;  ///< ‖p − reference‖ at the next call's time
};

/// The metrics of docs/design.md §5 (the keys of the example's JSON).
struct RunMetrics {
  double rmse = 0.0;                          ///< over all steps, m
  double rmse_after_takeoff = 0.0;            ///< calls from time 10h on, m
  double max_error = 0.0;                     ///< m
  std::vector<double> min_obstacle_distance;  ///< per obstacle, true path at samples, m
  std::vector<double> min_obstacle_distance_between_samples;  ///< along straight segments, m
  /// along the flown path between samples (constant acceleration over each
  /// step, through the recorded states; exact for the linear plant) at h/50, m
  std::vector<double> min_obstacle_distance_continuous;
  double max_abs_u = 0.0;  ///< max |u| over axes and steps, m/s²
  double jerk_sum = 0.0;   ///< Σ‖u[k] − u[k−1]‖² (u[−1] = 0)
  double max_du = 0.0;     ///< max ‖u[k] − u[k−1]‖
  int aps_resets = 0;
  std::vector<int> aps_reset_steps;
  int obstacle_steps = 0;  ///< steps with at least one obstacle row
  int fallbacks = 0;       ///< steps whose command came from a fallback
  int not_clean = 0;       ///< steps whose status was not Success
  int qp_iterations_max = 0;
  double solve_us_median = 0.0;  ///< whole planner step, µs
  double solve_us_max = 0.0;
};

struct RunResult {
  std::string label;  ///< scenario name, plus "/cps" or "/aps" for aps-vs-cps
  SmoothingMode smoothing = SmoothingMode::Asynchronous;
  std::vector<StepRecord> steps;
  RunMetrics metrics;
  std::string error;  ///< non-empty if the run could not be made (bad horizon …)
};

/// Runs the scenario in closed loop: lemniscate reference, planner, plant
/// (the linear model itself, or the rigid body behind the exact attitude map).
/// aps-vs-cps gives two results (CPS, APS); the others one.
std::vector<RunResult> runScenario(const Scenario& scenario, const RunOptions& options);

/// Computes the metrics of a finished run.
RunMetrics computeMetrics(const Scenario& scenario, const std::vector<StepRecord>& steps);

}  // namespace mpc::sim
