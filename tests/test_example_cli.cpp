// The lemniscate example from the outside: it writes the files it promises,
// its JSON holds the numbers the harness computes for the same options, and
// it refuses bad options with a message.
//
// Needs MPC_LEMNISCATE_BINARY (the example's path, set by examples/CMakeLists.txt
// when the example is built) and nlohmann_json; without either the cases are
// skipped with a warning.

#include <catch2/catch.hpp>

#if defined(MPC_LEMNISCATE_BINARY) && __has_include(<nlohmann/json.hpp>)

#include "scenario.hpp"

#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// A fresh directory under the system's temporary directory, removed at the end.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "mpc_example_cli_XXXXXX").string();
    if (mkdtemp(pattern.data()) != nullptr) path = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string readFile(const fs::path& p) {
  std::ifstream f(p);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

struct Outcome {
  int exit_code = -1;
  std::string out, err;
};

/// Runs the example with `args` (already shell-quoted), capturing its output.
Outcome runExample(const std::string& args, const fs::path& scratch) {
  const fs::path out = scratch / "stdout.txt";
  const fs::path err = scratch / "stderr.txt";
  const std::string command = quote(MPC_LEMNISCATE_BINARY) + ' ' + args + " >" +
                              quote(out.string()) + " 2>" + quote(err.string());
  const int status = std::system(command.c_str());
  Outcome o;
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = readFile(out);
  o.err = readFile(err);
  return o;
}

std::string stem(std::string label) {
  for (char& c : label) {
    if (c == '/') c = '-';
  }
  return label;
}

const std::vector<std::string> metric_keys{"rmse",
                                           "rmse_after_takeoff",
                                           "max_error",
                                           "min_obstacle_distance",
                                           "min_obstacle_distance_between_samples",
                                           "min_obstacle_distance_continuous",
                                           "max_abs_u",
                                           "jerk_sum",
                                           "max_du",
                                           "aps_resets",
                                           "aps_reset_steps",
                                           "obstacle_steps",
                                           "fallbacks",
                                           "qp_iterations_max",
                                           "solve_us_median",
                                           "solve_us_max"};
const std::set<std::string> optional_keys{"label",   "scenario", "preset", "plant",    "policy",
                                          "horizon", "rate_hz",  "seed",   "smoothing"};

/// Equal to 1e-9 relative (and exactly, for zero).
void checkNumber(const json& value, double expected, const std::string& key) {
  CAPTURE(key, value.dump(), expected);
  REQUIRE(value.is_number());
  CHECK(value.get<double>() ==
        Approx(expected).epsilon(1e-9).margin(1e-12 * (1.0 + std::abs(expected))));
}

void checkDistances(const json& value, const std::vector<double>& expected,
                    const std::string& key) {
  CAPTURE(key, value.dump());
  REQUIRE(value.is_array());
  REQUIRE(value.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) checkNumber(value[i], expected[i], key);
}

/// The example's JSON against the harness's own run.
void checkJson(const json& j, const mpc::sim::RunResult& run, const mpc::sim::RunOptions& options) {
  for (const auto& key : metric_keys) {
    CAPTURE(key);
    CHECK(j.contains(key));
  }
  for (const auto& item : j.items()) {
    CAPTURE(item.key());
    const bool known =
        optional_keys.count(item.key()) > 0 ||
        std::find(metric_keys.begin(), metric_keys.end(), item.key()) != metric_keys.end();
    CHECK(known);
  }
  const auto& m = run.metrics;
  CHECK(j.at("label") == run.label);
  CHECK(j.at("horizon") == options.horizon);
  CHECK(j.at("seed") == options.seed);
  CHECK(j.at("plant") == mpc::sim::toString(options.plant));
  CHECK(j.at("preset") == mpc::sim::toString(options.preset));
  const auto preset = options.preset == mpc::sim::Preset::Paper
                          ? mpc::PlannerConfig<double>::paper()
                          : mpc::PlannerConfig<double>{};
  CHECK(j.at("policy") == mpc::toString(options.policy.value_or(preset.row_policy)));
  CHECK(j.at("smoothing") == mpc::toString(run.smoothing));
  checkNumber(j.at("rmse"), m.rmse, "rmse");
  checkNumber(j.at("rmse_after_takeoff"), m.rmse_after_takeoff, "rmse_after_takeoff");
  checkNumber(j.at("max_error"), m.max_error, "max_error");
  checkDistances(j.at("min_obstacle_distance"), m.min_obstacle_distance, "min_obstacle_distance");
  checkDistances(j.at("min_obstacle_distance_between_samples"),
                 m.min_obstacle_distance_between_samples, "min_obstacle_distance_between_samples");
  checkDistances(j.at("min_obstacle_distance_continuous"), m.min_obstacle_distance_continuous,
                 "min_obstacle_distance_continuous");
  checkNumber(j.at("max_abs_u"), m.max_abs_u, "max_abs_u");
  checkNumber(j.at("jerk_sum"), m.jerk_sum, "jerk_sum");
  checkNumber(j.at("max_du"), m.max_du, "max_du");
  CHECK(j.at("aps_resets") == m.aps_resets);
  CHECK(j.at("aps_reset_steps").get<std::vector<int>>() == m.aps_reset_steps);
  CHECK(j.at("obstacle_steps") == m.obstacle_steps);
  CHECK(j.at("fallbacks") == m.fallbacks);
  CHECK(j.at("qp_iterations_max") == m.qp_iterations_max);
  // Solve times differ from run to run: only their presence and sign.
  for (const char* key : {"solve_us_median", "solve_us_max"}) {
    CAPTURE(key);
    REQUIRE(j.at(key).is_number());
    CHECK(j.at(key).get<double>() >= 0.0);
  }
}

/// The CSV: a header with the documented columns and one row per step.
void checkCsv(const fs::path& path, const mpc::sim::RunResult& run) {
  std::ifstream f(path);
  std::string header;
  REQUIRE(std::getline(f, header));
  CHECK(header.rfind("step,time,true_x,", 0) == 0);
  for (const char* column :
       {"measured_vz", "fed_x", "reference_z", "command_x", "disturbance_y", "aps_error",
        "aps_reset", "fed_measured", "obstacle_rows", "obstacle_distance", "qp_iterations",
        "qp_solves", "solve_us", "status", "fallback", "error"}) {
    CAPTURE(column);
    CHECK(header.find(column) != std::string::npos);
  }
  const auto columns = std::count(header.begin(), header.end(), ',') + 1;
  CHECK(columns == 2 + 18 + 9 + 11);
  std::size_t rows = 0;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    ++rows;
    CHECK(std::count(line.begin(), line.end(), ',') + 1 == columns);
  }
  CHECK(rows == run.steps.size());
}

/// Runs one scenario through the example and through the harness, and compares.
void checkScenario(const std::string& name, const std::string& extra_args,
                   const mpc::sim::RunOptions& options,
                   const std::function<void(mpc::sim::Scenario&)>& edit = {}) {
  CAPTURE(name, extra_args);
  TempDir dir;
  REQUIRE(!dir.path.empty());
  const fs::path out = dir.path / "out";
  const Outcome o = runExample(
      "--scenario " + quote(name) + " --out " + quote(out.string()) + " --no-plots " + extra_args,
      dir.path);
  CAPTURE(o.out, o.err);
  REQUIRE(o.exit_code == 0);

  auto scenario = mpc::sim::makeScenario(name);
  REQUIRE(scenario);
  if (edit) edit(*scenario);
  const auto runs = mpc::sim::runScenario(*scenario, options);
  REQUIRE(!runs.empty());
  for (const auto& run : runs) {
    CAPTURE(run.label);
    REQUIRE(run.error.empty());
    CHECK(o.out.find(run.label) != std::string::npos);  // its progress line
    const fs::path csv = out / (stem(run.label) + ".csv");
    const fs::path json_path = out / (stem(run.label) + ".json");
    REQUIRE(fs::is_regular_file(csv));
    REQUIRE(fs::is_regular_file(json_path));
    CHECK_FALSE(fs::exists(out / (stem(run.label) + "-path.png")));  // --no-plots
    checkCsv(csv, run);
    const std::string text = readFile(json_path);
    CHECK(text.find("NaN") == std::string::npos);
    CHECK(text.find("nan") == std::string::npos);
    CHECK(text.find("inf") == std::string::npos);
    const json j = json::parse(text, nullptr, false);
    REQUIRE_FALSE(j.is_discarded());
    REQUIRE(j.is_object());
    CHECK(j.at("scenario") == name);
    checkJson(j, run, options);
  }
}

}  // namespace

TEST_CASE("lemniscate example: every scenario with the default options", "[example]") {
  const std::string name = GENERATE(from_range(mpc::sim::scenarioNames()));
  checkScenario(name, "", mpc::sim::RunOptions{});
}

TEST_CASE("lemniscate example: the options reach the harness", "[example]") {
  SECTION("rigid body, N = 10, first-collision, margin 0.1") {
    mpc::sim::RunOptions options;
    options.plant = mpc::sim::PlantKind::RigidBody;
    options.horizon = 10;
    options.policy = mpc::ObstacleRowPolicy::FirstCollision;
    options.activation_margin = 0.1;
    checkScenario("obstacle",
                  "--plant rigid-body --horizon 10 --policy first-collision --margin 0.1", options);
  }
  SECTION("the paper preset") {
    mpc::sim::RunOptions options;
    options.preset = mpc::sim::Preset::Paper;
    checkScenario("obstacle", "--preset paper", options);
  }
  SECTION("five times the rate") {
    mpc::sim::RunOptions options;
    options.rate_hz = 25.0;
    checkScenario("obstacle", "--rate 25", options);
  }
  SECTION("sampled clearance") {
    mpc::sim::RunOptions options;
    options.continuous_clearance = false;
    checkScenario("obstacle", "--clearance samples", options);
  }
  SECTION("kicks replace the scenario's disturbances; steps") {
    checkScenario("full", "--kick 5:0,1.5,0 --kick 7:0.5,0,-1 --kick 7:0,0,0.25 --steps 30",
                  mpc::sim::RunOptions{}, [](mpc::sim::Scenario& s) {
                    s.steps = 30;
                    s.disturbances = {{5, {0, 1.5, 0}}, {7, {0.5, 0, -1}}, {7, {0, 0, 0.25}}};
                  });
  }
  SECTION("noise with another seed") {
    mpc::sim::RunOptions options;
    options.seed = 7;
    checkScenario("noise", "--seed 7", options);
  }
}

TEST_CASE("lemniscate example: --help lists the options", "[example]") {
  TempDir dir;
  REQUIRE(!dir.path.empty());
  const Outcome o = runExample("--help", dir.path);
  CHECK(o.exit_code == 0);
  for (const char* option :
       {"--scenario", "--out", "--preset", "--plant", "--policy", "--kick", "--steps", "--rate",
        "--clearance", "--horizon", "--seed", "--margin", "--no-plots"}) {
    CAPTURE(option);
    CHECK(o.out.find(option) != std::string::npos);
  }
}

TEST_CASE("lemniscate example: bad options fail with a message", "[example]") {
  const std::string args = GENERATE(
      as<std::string>{}, "--no-such-option", "--horizon 13", "--horizon ten", "--plant foo",
      "--policy sometimes", "--scenario nope", "--margin -1", "--preset nope", "--kick 3:1,2",
      "--kick x:1,2,3", "--kick 3:1,2,3,4", "--kick -1:0,0,0", "--kick 3:nan,0,0", "--steps 0",
      "--clearance sometimes", "--rate 0", "--rate -5", "extra-argument");
  CAPTURE(args);
  TempDir dir;
  REQUIRE(!dir.path.empty());
  const Outcome o =
      runExample(args + " --no-plots --out " + quote((dir.path / "out").string()), dir.path);
  CAPTURE(o.out, o.err);
  CHECK(o.exit_code != 0);
  CHECK_FALSE(o.err.empty());
  CHECK_FALSE(fs::exists(dir.path / "out"));  // refused before doing anything
}

#else

TEST_CASE("lemniscate example: not built", "[example][!mayfail]") {
  WARN("the lemniscate example or nlohmann_json is not available: its CLI test is skipped");
}

#endif
