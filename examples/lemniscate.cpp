// The paper's experiments (docs/design.md §5) from the command line: runs the
// scenarios of src/scenario.hpp through their closed-loop runner, prints the
// metrics, and writes for every run a CSV of each step, a JSON of the metrics
// and, when gnuplot is installed, PNG figures drawn by examples/plot.gp.
//
//   x = (p, v)  state: position and velocity, world frame (z up), m and m/s
//   u           command: acceleration, world frame, m/s², |u_i| ≤ 1
//
// Run `lemniscate --help` for the options; examples/README.md lists the files.

#include "scenario.hpp"

#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

namespace fs = std::filesystem;
using mpc::sim::RunResult;
using mpc::sim::Scenario;

namespace {

/// What the command line asked for.
struct Options {
  std::string scenario;  ///< empty: every scenario
  std::string out = "out/";
  std::string plant = "linear";
  std::string preset = "default";
  std::string policy;              ///< empty: the preset's
  std::string clearance;           ///< samples, continuous; empty: the preset's
  std::vector<std::string> kicks;  ///< --kick STEP:AX,AY,AZ, each
  int steps = 0;                   ///< 0: the scenario's
  double rate = 0.0;               ///< planner calls per second; 0: one per h
  std::string record_qp;           ///< --record-qp FILE
  int horizon = 20;
  unsigned seed = 1;
  double margin = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the planner's default
  bool no_plots = false;
  std::string plot_script;
};

/// One run, with the scenario it came from.
struct Run {
  Scenario scenario;
  RunResult result;
  std::string stem;  ///< file name without extension: the label with '/' → '-'
};

std::string fileStem(const std::string& label) {
  std::string stem = label;
  std::replace(stem.begin(), stem.end(), '/', '-');
  return stem;
}

std::string shellQuote(const std::string& s) {
  std::string quoted = "'";
  for (char c : s) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// ---- Files ------------------------------------------------------------------

bool writeCsv(const fs::path& path, const RunResult& run) {
  std::ofstream f(path);
  if (!f) return false;
  f << "step,time";
  for (const char* group : {"true", "measured", "fed"}) {
    for (const char* axis : {"x", "y", "z", "vx", "vy", "vz"}) f << ',' << group << '_' << axis;
  }
  for (const char* group : {"reference", "command", "disturbance"}) {
    for (const char* axis : {"x", "y", "z"}) f << ',' << group << '_' << axis;
  }
  f << ",aps_error,aps_reset,fed_measured,obstacle_rows,obstacle_distance,qp_iterations,"
       "qp_solves,solve_us,status,fallback,error\n";
  f << std::setprecision(12);
  for (const auto& s : run.steps) {
    f << s.step << ',' << s.time;
    for (const auto* v : {&s.true_state, &s.measured, &s.fed}) {
      for (int i = 0; i < 6; ++i) f << ',' << (*v)(i);
    }
    for (const auto* v : {&s.reference, &s.command, &s.disturbance}) {
      for (int i = 0; i < 3; ++i) f << ',' << (*v)(i);
    }
    // obstacle_distance is written as "inf" when the scenario has no obstacle.
    f << ',' << s.aps_error << ',' << int(s.aps_reset) << ',' << int(s.fed_measured) << ','
      << s.obstacle_rows << ',' << s.obstacle_distance << ',' << s.qp_iterations << ','
      << s.qp_solves << ',' << s.solve_us << ',' << mpc::toString(s.status) << ','
      << mpc::toString(s.fallback) << ',' << s.error << '\n';
  }
  return bool(f);
}

/// A finite number, or null: JSON has no NaN or infinity.
nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json numbers(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(number(x));
  return a;
}

/// The metrics of one run. Distances to obstacles are arrays with one entry
/// per obstacle of the scenario: empty arrays when it has none.
nlohmann::json metricsJson(const Run& run, const Options& options) {
  const auto& m = run.result.metrics;
  nlohmann::json j;
  j["label"] = run.result.label;
  j["scenario"] = run.scenario.name;
  j["plant"] = options.plant;
  j["preset"] = options.preset;
  j["policy"] = options.policy;
  j["horizon"] = options.horizon;
  if (options.rate > 0.0) j["rate_hz"] = options.rate;
  j["seed"] = options.seed;
  j["smoothing"] = mpc::toString(run.result.smoothing);
  j["rmse"] = number(m.rmse);
  j["rmse_after_takeoff"] = number(m.rmse_after_takeoff);
  j["max_error"] = number(m.max_error);
  j["min_obstacle_distance"] = numbers(m.min_obstacle_distance);
  j["min_obstacle_distance_between_samples"] = numbers(m.min_obstacle_distance_between_samples);
  j["min_obstacle_distance_continuous"] = numbers(m.min_obstacle_distance_continuous);
  j["max_abs_u"] = number(m.max_abs_u);
  j["jerk_sum"] = number(m.jerk_sum);
  j["max_du"] = number(m.max_du);
  j["aps_resets"] = m.aps_resets;
  j["aps_reset_steps"] = m.aps_reset_steps;
  j["obstacle_steps"] = m.obstacle_steps;
  j["fallbacks"] = m.fallbacks;
  j["qp_iterations_max"] = m.qp_iterations_max;
  j["solve_us_median"] = number(m.solve_us_median);
  j["solve_us_max"] = number(m.solve_us_max);
  return j;
}

bool writeJson(const fs::path& path, const nlohmann::json& j) {
  std::ofstream f(path);
  if (!f) return false;
  f << j.dump(2) << '\n';
  return bool(f);
}

// ---- Printing ---------------------------------------------------------------

std::string fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string distances(const std::vector<double>& d) {
  if (d.empty()) return "-";
  std::string s;
  for (double x : d) s += (s.empty() ? "" : " ") + fixed(x, 3);
  return s;
}

void printRunLine(const RunResult& run) {
  const auto& m = run.metrics;
  std::cout << std::left << std::setw(16) << run.label << std::right << "  rmse_after_takeoff "
            << fixed(m.rmse_after_takeoff, 4) << " m"
            << "  min_obstacle_distance " << distances(m.min_obstacle_distance) << " m"
            << "  aps_resets " << m.aps_resets;
  if (!m.aps_reset_steps.empty()) {
    std::cout << " (steps";
    for (int k : m.aps_reset_steps) std::cout << ' ' << k;
    std::cout << ')';
  }
  std::cout << "  fallbacks " << m.fallbacks << '\n';
}

/// One row per metric, one column per run. ASCII only, so widths line up.
void printTable(const std::vector<Run>& runs) {
  std::size_t num_obstacles = 0;
  for (const auto& r : runs) num_obstacles = std::max(num_obstacles, r.scenario.obstacles.size());

  std::vector<std::pair<std::string, std::vector<std::string>>> rows;
  auto add = [&](const std::string& name, auto cell) {
    std::vector<std::string> values;
    for (const auto& r : runs) values.push_back(cell(r.result.metrics));
    rows.emplace_back(name, values);
  };
  auto entry = [](const std::vector<double>& v, std::size_t i) {
    return i < v.size() ? fixed(v[i], 4) : std::string("-");
  };
  add("position RMSE, all [m]", [](const auto& m) { return fixed(m.rmse, 4); });
  add("position RMSE, k >= 10 [m]", [](const auto& m) { return fixed(m.rmse_after_takeoff, 4); });
  add("max position error [m]", [](const auto& m) { return fixed(m.max_error, 4); });
  for (std::size_t o = 0; o < num_obstacles; ++o) {
    const std::string n = std::to_string(o + 1);
    add("min distance to obstacle " + n + ", samples [m]",
        [&](const auto& m) { return entry(m.min_obstacle_distance, o); });
    add("min distance to obstacle " + n + ", chords [m]",
        [&](const auto& m) { return entry(m.min_obstacle_distance_between_samples, o); });
    add("min distance to obstacle " + n + ", path [m]",
        [&](const auto& m) { return entry(m.min_obstacle_distance_continuous, o); });
  }
  add("max |u| [m/s^2]", [](const auto& m) { return fixed(m.max_abs_u, 4); });
  add("sum |du|^2 [m^2/s^4]", [](const auto& m) { return fixed(m.jerk_sum, 4); });
  add("max |du| [m/s^2]", [](const auto& m) { return fixed(m.max_du, 4); });
  add("APS resets", [](const auto& m) { return std::to_string(m.aps_resets); });
  add("steps with obstacle rows", [](const auto& m) { return std::to_string(m.obstacle_steps); });
  add("fallbacks", [](const auto& m) { return std::to_string(m.fallbacks); });
  add("steps not clean", [](const auto& m) { return std::to_string(m.not_clean); });
  add("QP iterations max", [](const auto& m) { return std::to_string(m.qp_iterations_max); });
  add("solve time median [us]", [](const auto& m) { return fixed(m.solve_us_median, 1); });
  add("solve time max [us]", [](const auto& m) { return fixed(m.solve_us_max, 1); });

  std::size_t name_width = 6;
  for (const auto& row : rows) name_width = std::max(name_width, row.first.size());
  std::vector<std::size_t> widths;
  for (std::size_t c = 0; c < runs.size(); ++c) {
    std::size_t w = runs[c].result.label.size();
    for (const auto& row : rows) w = std::max(w, row.second[c].size());
    widths.push_back(w);
  }
  std::cout << '\n' << std::left << std::setw(int(name_width)) << "metric" << std::right;
  for (std::size_t c = 0; c < runs.size(); ++c) {
    std::cout << "  " << std::setw(int(widths[c])) << runs[c].result.label;
  }
  std::cout << '\n';
  for (const auto& row : rows) {
    std::cout << std::left << std::setw(int(name_width)) << row.first << std::right;
    for (std::size_t c = 0; c < runs.size(); ++c) {
      std::cout << "  " << std::setw(int(widths[c])) << row.second[c];
    }
    std::cout << '\n';
  }
}

// ---- Figures ----------------------------------------------------------------

/// "cx cy cz r" per obstacle, for the script's sphere.
std::string obstacleWords(const Scenario& s) {
  std::ostringstream w;
  w << std::setprecision(6);
  for (const auto& o : s.obstacles) {
    w << o.centre.x() << ' ' << o.centre.y() << ' ' << o.centre.z() << ' ' << o.radius << ' ';
  }
  return w.str();
}

std::string disturbanceWords(const Scenario& s) {
  std::string w;
  for (const auto& d : s.disturbances) w += std::to_string(d.step) + ' ';
  return w;
}

/// gnuplot command lines for a run (three figures) …
std::string runPlotCommand(const Options& o, const fs::path& dir, const Run& run) {
  return "gnuplot -c " + shellQuote(o.plot_script) + " run " +
         shellQuote((dir / (run.stem + ".csv")).string()) + ' ' +
         shellQuote((dir / run.stem).string()) + ' ' + shellQuote(run.result.label) + ' ' +
         shellQuote(obstacleWords(run.scenario)) + ' ' + shellQuote(disturbanceWords(run.scenario));
}

/// … and for the side-by-side inputs of a CPS/APS pair.
std::string comparePlotCommand(const Options& o, const fs::path& dir, const Run& a, const Run& b) {
  const std::string out = (dir / (fileStem(a.scenario.name) + "-inputs-compare.png")).string();
  auto upper = [](std::string s) {
    for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
    return s;
  };
  return "gnuplot -c " + shellQuote(o.plot_script) + " compare " +
         shellQuote((dir / (a.stem + ".csv")).string()) + ' ' +
         shellQuote((dir / (b.stem + ".csv")).string()) + ' ' + shellQuote(out) + ' ' +
         shellQuote(a.scenario.name) + ' ' + shellQuote(disturbanceWords(a.scenario)) + ' ' +
         shellQuote(upper(mpc::toString(a.result.smoothing))) + ' ' +
         shellQuote(upper(mpc::toString(b.result.smoothing)));
}

/// A finite number ≥ 0 (CLI11's NonNegativeNumber prints DBL_MAX as the range).
const CLI::Validator non_negative(
    [](std::string& value) {
      double v = 0.0;
      if (!CLI::detail::lexical_cast(value, v) || !std::isfinite(v) || v < 0.0) {
        return "must be a finite number >= 0, got " + value;
      }
      return std::string();
    },
    ">= 0");

/// One of the given values, with a message that lists them.
CLI::Validator oneOf(const std::vector<int>& allowed) {
  std::string list;
  for (int a : allowed) list += (list.empty() ? "" : ", ") + std::to_string(a);
  return CLI::Validator(
      [allowed, list](std::string& value) {
        int v = 0;
        if (!CLI::detail::lexical_cast(value, v) ||
            std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
          return "must be one of " + list + ", got " + value;
        }
        return std::string();
      },
      "{" + list + "}");
}

/// "STEP:AX,AY,AZ" as a disturbance, or nullopt when malformed.
std::optional<mpc::sim::Disturbance> parseKick(const std::string& text) {
  mpc::sim::Disturbance kick;
  char colon = 0;
  char comma1 = 0;
  char comma2 = 0;
  std::istringstream in(text);
  in >> kick.step >> colon >> kick.acceleration.x() >> comma1 >> kick.acceleration.y() >> comma2 >>
      kick.acceleration.z();
  if (!in || colon != ':' || comma1 != ',' || comma2 != ',' || kick.step < 0 ||
      !kick.acceleration.allFinite()) {
    return std::nullopt;
  }
  in >> std::ws;
  if (!in.eof()) return std::nullopt;
  return kick;
}

const auto kickFormat = CLI::Validator(
    [](std::string& value) {
      return parseKick(value) ? std::string()
                              : "must be STEP:AX,AY,AZ (step >= 0, finite m/s^2), got " + value;
    },
    "STEP:AX,AY,AZ");

std::string defaultPlotScript() {
  // Beside this source file (CMake compiles it by absolute path).
  return (fs::path(__FILE__).parent_path() / "plot.gp").string();
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  o.plot_script = defaultPlotScript();

  CLI::App app{"The paper's experiments (docs/design.md §5): lemniscate tracking with an obstacle, "
               "disturbances and path smoothing, run in closed loop."};
  app.option_defaults()->always_capture_default();
  std::string footer = "Scenarios:\n";
  for (const auto& name : mpc::sim::scenarioNames()) {
    footer += "  " + name + std::string(12 - std::min<std::size_t>(name.size(), 11), ' ') +
              mpc::sim::makeScenario(name)->description + '\n';
  }
  footer += "Files per run in OUT: NAME.csv (every step), NAME.json (metrics) and, with gnuplot,\n"
            "NAME-path.png, NAME-inputs.png, NAME-positions.png (NAME: run label, '/' -> '-').\n"
            "Exit status: 0 done, 1 a run or a file failed, 2 gnuplot failed, >= 100 bad options.";
  app.footer(footer);

  app.add_option("--scenario", o.scenario, "Run only this scenario (default: all)")
      ->check(CLI::IsMember(mpc::sim::scenarioNames()));
  app.add_option("--out", o.out, "Directory for the CSV, JSON and PNG files");
  app.add_option("--plant", o.plant,
                 "linear: the MPC's own model; rigid-body: quadrotor behind the exact attitude map")
      ->check(CLI::IsMember({"linear", "rigid-body"}));
  app.add_option("--preset", o.preset,
                 "default: the library's planner rules; paper: eq. 12-15 and 20-21 as written")
      ->check(CLI::IsMember({"default", "paper"}));
  app.add_option("--policy", o.policy,
                 "Which predicted samples get an obstacle row (default: the preset's)")
      ->check(CLI::IsMember({"first-collision", "every-collision"}));
  app.add_option("--clearance", o.clearance,
                 "Keep outside the spheres the plan's samples or its continuous path "
                 "(default: the preset's)")
      ->check(CLI::IsMember({"samples", "continuous"}));
  app.add_option("--kick", o.kicks,
                 "STEP:AX,AY,AZ: an extra acceleration (m/s^2) on the plant during step STEP; "
                 "repeatable, replaces the scenario's disturbances")
      ->check(kickFormat);
  app.add_option("--steps", o.steps, "Number of control steps (default: the scenario's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--rate", o.rate,
                 "Planner calls per second through the timed step, the horizon keeping its h "
                 "(default: one per h)")
      ->check(CLI::PositiveNumber)
      ->default_str("");
  app.add_option("--horizon", o.horizon, "MPC horizon N")
      ->check(oneOf(mpc::sim::supportedHorizons()));
  app.add_option("--seed", o.seed, "Seed of the measurement noise");
  std::ostringstream margin_help;
  margin_help << "Obstacle activation margin, m (default: the planner's, "
              << mpc::PlannerConfig<double>{}.activation_margin << ")";
  app.add_option("--margin", o.margin, margin_help.str())->check(non_negative)->default_str("");
  app.add_flag("--no-plots", o.no_plots, "Write CSV and JSON only; do not run gnuplot");
  app.add_option("--record-qp", o.record_qp,
                 "Append every step's hard QP, with its solution, to this .qpseq file");
  app.add_option("--plot-script", o.plot_script, "gnuplot script that draws the figures");
  CLI11_PARSE(app, argc, argv);

  mpc::sim::RunOptions run_options;
  run_options.horizon = o.horizon;
  run_options.plant =
      o.plant == "linear" ? mpc::sim::PlantKind::Linear : mpc::sim::PlantKind::RigidBody;
  run_options.preset = o.preset == "paper" ? mpc::sim::Preset::Paper : mpc::sim::Preset::Default;
  if (!o.policy.empty()) {
    run_options.policy = o.policy == "first-collision" ? mpc::ObstacleRowPolicy::FirstCollision
                                                       : mpc::ObstacleRowPolicy::EveryCollision;
  }
  const mpc::PlannerConfig<double> preset_config = run_options.preset == mpc::sim::Preset::Paper
                                                       ? mpc::PlannerConfig<double>::paper()
                                                       : mpc::PlannerConfig<double>{};
  if (o.policy.empty()) o.policy = mpc::toString(preset_config.row_policy);
  std::vector<mpc::sim::Disturbance> kicks;
  for (const auto& text : o.kicks) kicks.push_back(*parseKick(text));
  run_options.seed = o.seed;
  if (app.count("--margin") > 0) run_options.activation_margin = o.margin;
  if (!o.clearance.empty()) run_options.continuous_clearance = o.clearance == "continuous";
  if (app.count("--rate") > 0) run_options.rate_hz = o.rate;
  run_options.record_qp = o.record_qp;

  const fs::path dir(o.out);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    std::cerr << "lemniscate: cannot create the output directory " << dir << ": " << ec.message()
              << '\n';
    return 1;
  }

  bool plots = !o.no_plots;
  bool have_gnuplot = false;
  if (plots) {
    have_gnuplot = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
    if (have_gnuplot && !fs::is_regular_file(o.plot_script)) {
      std::cerr << "lemniscate: plot script " << o.plot_script
                << " not found (pass --plot-script); writing CSV and JSON only\n";
      plots = false;
    }
  }

  std::vector<std::string> names = mpc::sim::scenarioNames();
  if (!o.scenario.empty()) names = {o.scenario};

  std::cout << "preset " << o.preset << ", plant " << o.plant << ", policy " << o.policy
            << ", horizon " << o.horizon << ", seed " << o.seed;
  if (run_options.activation_margin) std::cout << ", margin " << *run_options.activation_margin;
  std::cout << ", output " << dir.string() << "\n\n";
  std::vector<Run> runs;
  std::vector<std::string> plot_commands;
  for (const auto& name : names) {
    auto scenario = mpc::sim::makeScenario(name);
    if (!scenario) {
      std::cerr << "lemniscate: unknown scenario " << name << '\n';
      return 1;
    }
    if (!o.kicks.empty()) scenario->disturbances = kicks;
    if (o.steps > 0) scenario->steps = o.steps;
    const std::size_t first = runs.size();
    for (auto& result : mpc::sim::runScenario(*scenario, run_options)) {
      if (!result.error.empty()) {
        std::cerr << "lemniscate: " << result.label << ": " << result.error << '\n';
        return 1;
      }
      Run run{*scenario, std::move(result), ""};
      run.stem = fileStem(run.result.label);
      const fs::path csv = dir / (run.stem + ".csv");
      const fs::path json = dir / (run.stem + ".json");
      if (!writeCsv(csv, run.result) || !writeJson(json, metricsJson(run, o))) {
        std::cerr << "lemniscate: cannot write " << csv << " or " << json << '\n';
        return 1;
      }
      printRunLine(run.result);
      plot_commands.push_back(runPlotCommand(o, dir, run));
      runs.push_back(std::move(run));
    }
    if (runs.size() - first == 2) {
      plot_commands.push_back(comparePlotCommand(o, dir, runs[first], runs[first + 1]));
    }
  }
  printTable(runs);

  int status = 0;
  if (plots && have_gnuplot) {
    for (const auto& command : plot_commands) {
      if (std::system(command.c_str()) != 0) {
        std::cerr << "lemniscate: gnuplot failed: " << command << '\n';
        status = 2;
      }
    }
    if (status == 0) std::cout << "\nfigures written to " << dir.string() << '\n';
  } else if (plots) {
    std::cout << "\ngnuplot not found: wrote CSV and JSON only. To get the figures, install it\n"
                 "(sudo apt-get install gnuplot-nox) and re-run, or plot by hand:\n";
    for (const auto& command : plot_commands) std::cout << "  " << command << '\n';
  }
  return status;
}
