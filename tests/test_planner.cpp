// <mpc/planner.hpp>: statuses and commands on bad input (NaN/Inf state,
// reference, obstacles, wrong sizes, invalid configs), full weight matrices,
// the infeasibility fallbacks (soft rows, previous plan, braking) and the
// horizon extremes N = 1 and N = 100. Every refused or degraded step must
// still return a finite command within the input bounds.

// GCC 12 under -march=native on AVX-512 reports a false -Warray-bounds
// (a 512-bit load "partly outside" a 6-vector) inside Planner<100>::rollOut,
// the same family of GCC bug 105593 that cmake/warnings.cmake works around
// for -Wuninitialized. Only Planner<100> triggers it; silence it for this TU.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif

#include <mpc/obstacles.hpp>
#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

using plantest::MatrixX;
using plantest::Vector3;
using plantest::Vector6;
using plantest::VectorX;

namespace {

constexpr int kN = 20;
using Planner20 = mpc::Planner<kN>;
using Config = mpc::PlannerConfig<double>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

mpc::Obstacle<double> paperObstacle() {
  mpc::Obstacle<double> o;
  o.centre = Vector3(0, 0, 0.75);
  o.radius = 0.25;
  return o;
}

Eigen::Matrix<double, 3, kN> lemniscateReference(int step, double h = 0.2) {
  Eigen::Matrix<double, 3, kN> ref;
  mpc::sampleHorizon(mpc::Lemniscate<double>{}, step * h, h, ref);
  return ref;
}

Vector6 start() { return (Vector6() << 0, 0, 0.2, 0.3, -0.2, 0.1).finished(); }

/// The per-axis weights of `c` as the full 3N×3N matrices of setWeightMatrices.
struct FullWeights {
  MatrixX q, r, s;
};
FullWeights fullWeights(const Config& c) {
  constexpr int n = 3 * kN;
  FullWeights w{MatrixX::Zero(n, n), MatrixX::Zero(n, n), MatrixX::Zero(n, n)};
  for (int i = 0; i < n; ++i) {
    w.q(i, i) = c.tracking_weight(i % 3);
    w.r(i, i) = c.input_weight(i % 3);
    w.s(i, i) = c.input_change_weight(i % 3);
  }
  return w;
}

// The checks every step must pass, whatever its status.
template <typename PlannerType>
void checkCommandSane(const PlannerType& planner, const Config& config) {
  const auto& res = planner.result();
  INFO("status " << mpc::toString(res.status) << ", fallback " << mpc::toString(res.fallback));
  CHECK(res.command.allFinite());
  CHECK(plantest::withinBounds<double>(res.command, config.input_lower, config.input_upper));
}

// Braking, as documented: u = clamp(−v / braking_time) per axis.
Vector3 brakingCommand(const Vector6& state, const Config& c) {
  Vector3 u;
  for (int a = 0; a < 3; ++a) {
    const double lo = std::min(c.input_lower(a), c.input_upper(a));
    const double hi = std::max(c.input_lower(a), c.input_upper(a));
    u(a) = std::min(std::max(-state(3 + a) / c.braking_time, lo), hi);
  }
  return u;
}

}  // namespace

TEST_CASE("planner: default config is the paper's and valid", "[planner]") {
  auto planner = std::make_unique<Planner20>();
  CHECK(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  CHECK(planner->configIssue() == mpc::ConfigIssue::None);
  CHECK(planner->result().status == mpc::PlannerStatus::NotRun);
  const Config& c = planner->config();
  CHECK(c.sampling_time == 0.2);
  CHECK(c.tracking_weight == Vector3::Constant(1.0));
  CHECK(c.input_weight == Vector3::Constant(0.04));
  CHECK(c.input_change_weight == Vector3::Constant(0.005));
  CHECK(c.input_lower == Vector3::Constant(-1.0));
  CHECK(c.input_upper == Vector3::Constant(1.0));
  CHECK(c.aps_threshold == 0.3);
  CHECK(c.row_policy == mpc::ObstacleRowPolicy::EveryCollision);
}

TEST_CASE("planner: NaN/Inf in the measured state", "[planner][bad-input]") {
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  const auto ref = lemniscateReference(0);
  const int component = GENERATE(0, 2, 3, 5);
  const double bad = GENERATE(as<double>{}, kNaN, kInf, -kInf);
  CAPTURE(component, bad);
  Vector6 x = start();

  SECTION("before any plan: braking from a zero substitute") {
    x(component) = bad;
    CHECK(planner->step(x, ref) == mpc::PlannerStatus::InvalidState);
    CHECK(planner->result().status == mpc::PlannerStatus::InvalidState);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    checkCommandSane(*planner, config);
    CHECK(planner->result().planned_inputs.allFinite());
    CHECK(planner->result().predicted_states.allFinite());
  }
  SECTION("before any plan: nothing is kept, the next step plans from its measurement") {
    // The zero substitute is no plan: APS must not feed the next step a
    // prediction made from it (0.2 m off here, under ē = 0.3 m).
    x(component) = bad;
    REQUIRE(planner->step(x, ref) == mpc::PlannerStatus::InvalidState);
    auto fresh = std::make_unique<Planner20>();
    REQUIRE(fresh->step(start(), lemniscateReference(1)) == mpc::PlannerStatus::Success);
    CHECK(planner->step(start(), lemniscateReference(1)) == mpc::PlannerStatus::Success);
    CHECK(planner->result().smoothing.fed_measured);
    CHECK(planner->result().smoothing.fed_state == start());
    CHECK((planner->result().command - fresh->result().command).norm() < 1e-12);
  }
  SECTION("after a plan: braking from the predicted state, then recovery") {
    REQUIRE(planner->step(x, ref) == mpc::PlannerStatus::Success);
    const Vector6 predicted = planner->result().predicted_states.col(0);
    x = predicted;
    x(component) = bad;
    CHECK(planner->step(x, lemniscateReference(1)) == mpc::PlannerStatus::InvalidState);
    checkCommandSane(*planner, config);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    CHECK((planner->result().command - brakingCommand(predicted, config)).norm() < 1e-12);
    // A valid measurement afterwards plans normally again.
    CHECK(planner->step(predicted, lemniscateReference(2)) == mpc::PlannerStatus::Success);
    checkCommandSane(*planner, config);
  }
}

TEST_CASE("planner: NaN/Inf or wrong size in the reference", "[planner][bad-input]") {
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
          mpc::PlannerSetupStatus::Success);
  const Vector6 x = start();

  SECTION("NaN or Inf in one entry") {
    const double bad = GENERATE(as<double>{}, kNaN, kInf, -kInf);
    const int column = GENERATE(0, kN / 2, kN - 1);
    CAPTURE(bad, column);
    auto ref = lemniscateReference(0);
    ref(1, column) = bad;
    CHECK(planner->step(x, ref) == mpc::PlannerStatus::InvalidReference);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    checkCommandSane(*planner, config);
  }
  SECTION("dynamic 3×(N−1) matrix") {
    const Eigen::MatrixXd ref = lemniscateReference(0).leftCols(kN - 1);
    CHECK(planner->step(x, ref) == mpc::PlannerStatus::InvalidReference);
    checkCommandSane(*planner, config);
  }
  SECTION("dynamic 3×(N+1) and 6×N matrices") {
    const Eigen::MatrixXd wide = Eigen::MatrixXd::Zero(3, kN + 1);
    CHECK(planner->step(x, wide) == mpc::PlannerStatus::InvalidReference);
    const Eigen::MatrixXd tall = Eigen::MatrixXd::Zero(6, kN);
    CHECK(planner->step(x, tall) == mpc::PlannerStatus::InvalidReference);
    checkCommandSane(*planner, config);
  }
  SECTION("stacked vector of 3N+1 and of 3N−1") {
    const Eigen::VectorXd longer = Eigen::VectorXd::Zero(3 * kN + 1);
    CHECK(planner->step(x, longer) == mpc::PlannerStatus::InvalidReference);
    checkCommandSane(*planner, config);
    const Eigen::VectorXd shorter = Eigen::VectorXd::Zero(3 * kN - 1);
    CHECK(planner->step(x, shorter) == mpc::PlannerStatus::InvalidReference);
    checkCommandSane(*planner, config);
  }
  SECTION("empty dynamic reference") {
    const Eigen::MatrixXd empty;
    CHECK(planner->step(x, empty) == mpc::PlannerStatus::InvalidReference);
    checkCommandSane(*planner, config);
  }
  SECTION("valid layouts agree: fixed 3×N, dynamic 3×N, stacked 3N") {
    auto a = std::make_unique<Planner20>();
    auto b = std::make_unique<Planner20>();
    auto c = std::make_unique<Planner20>();
    for (auto* p : {a.get(), b.get(), c.get()}) {
      REQUIRE(p->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
              mpc::PlannerSetupStatus::Success);
    }
    Vector6 state = x;
    for (int k = 0; k < 30; ++k) {
      const auto ref = lemniscateReference(k);
      const Eigen::MatrixXd dynamic = ref;
      const Eigen::VectorXd stacked = plantest::stack(ref);
      const auto sa = a->step(state, ref);
      const auto sb = b->step(state, dynamic);
      const auto sc = c->step(state, stacked);
      CAPTURE(k);
      CHECK(sa == sb);
      CHECK(sa == sc);
      CHECK((a->result().command - b->result().command).norm() == 0.0);
      CHECK((a->result().command - c->result().command).norm() == 0.0);
      state = plantest::integrate<double>(state, a->result().command, 0.2);
    }
  }
}

TEST_CASE("planner: setObstacles refuses bad sets and keeps the old one", "[planner][bad-input]") {
  auto planner = std::make_unique<Planner20>();
  const std::vector<mpc::Obstacle<double>> good{paperObstacle()};
  REQUIRE(planner->setObstacles(good) == mpc::PlannerSetupStatus::Success);
  REQUIRE(planner->numObstacles() == 1);

  const auto refuse = [&](std::vector<mpc::Obstacle<double>> set, const char* what) {
    INFO(what);
    CHECK(planner->setObstacles(set) == mpc::PlannerSetupStatus::InvalidObstacle);
    CHECK(planner->numObstacles() == 1);
    CHECK(planner->obstacle(0).centre == good[0].centre);
    CHECK(planner->obstacle(0).radius == good[0].radius);
  };
  auto nan_centre = paperObstacle();
  nan_centre.centre(0) = kNaN;
  refuse({paperObstacle(), nan_centre}, "NaN centre (second of two)");
  auto inf_velocity = paperObstacle();
  inf_velocity.velocity(2) = kInf;
  refuse({inf_velocity}, "Inf velocity");
  auto zero_radius = paperObstacle();
  zero_radius.radius = 0.0;
  refuse({zero_radius}, "zero radius");
  auto nan_radius = paperObstacle();
  nan_radius.radius = kNaN;
  refuse({nan_radius}, "NaN radius");
  refuse(std::vector<mpc::Obstacle<double>>(Planner20::max_obstacles + 1, paperObstacle()),
         "more than MaxObstacles");

  // The refused sets changed nothing: the planner still holds the old obstacle.
  REQUIRE(planner->numObstacles() == 1);
  CHECK(planner->obstacle(0).radius == paperObstacle().radius);
  CHECK(planner->step(start(), lemniscateReference(0)) == mpc::PlannerStatus::Success);

  // Accepted: exactly MaxObstacles, a std::array, and the empty set.
  CHECK(planner->setObstacles(std::vector<mpc::Obstacle<double>>(
            Planner20::max_obstacles, paperObstacle())) == mpc::PlannerSetupStatus::Success);
  CHECK(planner->numObstacles() == Planner20::max_obstacles);
  std::array<mpc::Obstacle<double>, 2> two{paperObstacle(), paperObstacle()};
  two[1].centre = Vector3(1, 1, 1);
  CHECK(planner->setObstacles(two) == mpc::PlannerSetupStatus::Success);
  CHECK(planner->numObstacles() == 2);
  CHECK(planner->setObstacles(std::vector<mpc::Obstacle<double>>{}) ==
        mpc::PlannerSetupStatus::Success);
  CHECK(planner->numObstacles() == 0);
}

TEST_CASE("planner: the vehicle inside an obstacle", "[planner][bad-input]") {
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
          mpc::PlannerSetupStatus::Success);
  const Vector6 x =
      GENERATE(Vector6((Vector6() << 0, 0, 0.75, 0, 0, 0).finished()),  // at the centre, at rest
               Vector6((Vector6() << 0.1, -0.1, 0.7, 0.5, 0.5, 0).finished()),  // inside, moving
               Vector6((Vector6() << 0.0, 0.0, 0.55, 0, 0, 1.0).finished()));   // inside, climbing
  CAPTURE(x.transpose());
  for (int k = 0; k < 3; ++k) {
    const auto status = planner->step(x, lemniscateReference(k));
    CAPTURE(k);
    CHECK(status == mpc::PlannerStatus::InsideObstacle);
    CHECK(planner->result().fallback == mpc::Fallback::SoftRows);
    checkCommandSane(*planner, config);
    CHECK(plantest::planWithinBounds(planner->result().planned_inputs, config.input_lower,
                                     config.input_upper));
    CHECK(planner->result().predicted_states.allFinite());
  }
}

TEST_CASE("planner: invalid configurations", "[planner][config]") {
  struct Bad {
    const char* what;
    std::function<void(Config&)> change;
    mpc::ConfigIssue issue;
  };
  const std::vector<Bad> cases{
      {"h = 0", [](Config& c) { c.sampling_time = 0.0; }, mpc::ConfigIssue::SamplingTime},
      {"h = NaN", [](Config& c) { c.sampling_time = kNaN; }, mpc::ConfigIssue::SamplingTime},
      {"h < 0", [](Config& c) { c.sampling_time = -0.2; }, mpc::ConfigIssue::SamplingTime},
      {"h = Inf", [](Config& c) { c.sampling_time = kInf; }, mpc::ConfigIssue::SamplingTime},
      {"Q < 0", [](Config& c) { c.tracking_weight(1) = -1.0; }, mpc::ConfigIssue::TrackingWeight},
      {"Q NaN", [](Config& c) { c.tracking_weight(0) = kNaN; }, mpc::ConfigIssue::TrackingWeight},
      {"R = 0", [](Config& c) { c.input_weight.setZero(); }, mpc::ConfigIssue::InputWeight},
      {"R < 0", [](Config& c) { c.input_weight(2) = -0.04; }, mpc::ConfigIssue::InputWeight},
      {"R Inf", [](Config& c) { c.input_weight(2) = kInf; }, mpc::ConfigIssue::InputWeight},
      {"S < 0", [](Config& c) { c.input_change_weight(0) = -0.005; },
       mpc::ConfigIssue::InputChangeWeight},
      {"inverted bounds",
       [](Config& c) {
         c.input_lower(0) = 1.0;
         c.input_upper(0) = -1.0;
       },
       mpc::ConfigIssue::InputBounds},
      {"NaN bound", [](Config& c) { c.input_upper(1) = kNaN; }, mpc::ConfigIssue::InputBounds},
      {"infinite bound", [](Config& c) { c.input_lower(2) = -kInf; },
       mpc::ConfigIssue::InputBounds},
      {"APS threshold NaN", [](Config& c) { c.aps_threshold = kNaN; },
       mpc::ConfigIssue::ApsThreshold},
      {"APS threshold < 0", [](Config& c) { c.aps_threshold = -0.3; },
       mpc::ConfigIssue::ApsThreshold},
      {"margin < 0", [](Config& c) { c.activation_margin = -0.01; },
       mpc::ConfigIssue::ActivationMargin},
      {"slack penalty 0", [](Config& c) { c.slack_penalty = 0.0; }, mpc::ConfigIssue::Fallbacks},
      {"slack weight < 0", [](Config& c) { c.slack_weight = -1.0; }, mpc::ConfigIssue::Fallbacks},
      {"braking time 0", [](Config& c) { c.braking_time = 0.0; }, mpc::ConfigIssue::Fallbacks},
      {"braking time < 0", [](Config& c) { c.braking_time = -0.5; }, mpc::ConfigIssue::Fallbacks},
      {"max_refinements < 0", [](Config& c) { c.max_refinements = -1; },
       mpc::ConfigIssue::Fallbacks},
      // Q = S = 0 leaves H = 2R = diag(2e-13, 2, 2): condition 1e13, above the
      // solver's 1e12 limit, though every weight is individually valid.
      {"H ill-conditioned",
       [](Config& c) {
         c.tracking_weight.setZero();
         c.input_change_weight.setZero();
         c.input_weight = Vector3(1e-13, 1.0, 1.0);
       },
       mpc::ConfigIssue::Hessian},
      // The solver's condition limit judges the planner's H too.
      {"max_condition 1", [](Config& c) { c.qp.max_condition = 1.0; }, mpc::ConfigIssue::Hessian},
  };
  for (const auto& bad : cases) {
    INFO(bad.what);
    Config config;
    bad.change(config);
    auto planner = std::make_unique<Planner20>(config);
    CHECK(planner->setupStatus() == mpc::PlannerSetupStatus::InvalidConfig);
    CHECK(planner->configIssue() == bad.issue);
    CHECK(std::string(mpc::toString(planner->configIssue())).size() > 5);
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
            mpc::PlannerSetupStatus::Success);
    for (int k = 0; k < 2; ++k) {
      CHECK(planner->step(start(), lemniscateReference(k)) == mpc::PlannerStatus::InvalidConfig);
      CHECK(planner->result().status == mpc::PlannerStatus::InvalidConfig);
      CHECK(planner->result().command.allFinite());
      // Bounds with NaN/Inf have no meaning; for the others the command is inside.
      if (config.input_lower.allFinite() && config.input_upper.allFinite()) {
        CHECK(plantest::withinBounds<double>(planner->result().command, config.input_lower,
                                             config.input_upper));
      }
      // Braking decelerates, whatever braking time the refused config holds.
      for (int a = 0; a < 3; ++a) CHECK(planner->result().command(a) * start()(3 + a) <= 0.0);
    }
  }
}

TEST_CASE("planner: invalid config whose bounds exclude zero still returns a bounded command",
          "[planner][config]") {
  // Regression: on InvalidConfig, step() once computed the braking command
  // but returned before publishing it, so result().command kept its previous
  // value (zero on a fresh planner) — outside bounds that exclude 0, and not
  // the braking command that result().fallback claims.
  Config config;
  config.sampling_time = 0.0;  // → InvalidConfig (SamplingTime)
  config.input_lower = Vector3(0.2, -1.0, 0.5);
  config.input_upper = Vector3(1.0, -0.1, 2.0);
  auto planner = std::make_unique<Planner20>(config);
  REQUIRE(planner->configIssue() == mpc::ConfigIssue::SamplingTime);
  const Vector6 x = start();
  CHECK(planner->step(x, lemniscateReference(0)) == mpc::PlannerStatus::InvalidConfig);
  INFO("command " << planner->result().command.transpose() << ", fallback "
                  << mpc::toString(planner->result().fallback));
  CHECK(plantest::withinBounds<double>(planner->result().command, config.input_lower,
                                       config.input_upper));
  if (planner->result().fallback == mpc::Fallback::Braking) {
    CHECK((planner->result().command - brakingCommand(x, config)).norm() < 1e-12);
  }
}

TEST_CASE("planner: setWeightMatrices with the diagonal weights gives the same plan",
          "[planner][weights]") {
  auto diagonal = std::make_unique<Planner20>();
  auto full = std::make_unique<Planner20>();
  const FullWeights w = fullWeights(diagonal->config());
  const MatrixX &q = w.q, &r = w.r, &s = w.s;
  REQUIRE(full->setWeightMatrices(q, r, s) == mpc::PlannerSetupStatus::Success);
  CHECK((MatrixX(full->hessian()) - MatrixX(diagonal->hessian())).cwiseAbs().maxCoeff() < 1e-12);
  for (auto* p : {diagonal.get(), full.get()}) {
    REQUIRE(p->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
            mpc::PlannerSetupStatus::Success);
  }
  Vector6 x = start();
  double worst = 0.0;
  int rows = 0;
  for (int k = 0; k < 60; ++k) {
    const auto ref = lemniscateReference(k);
    const auto sd = diagonal->step(x, ref);
    const auto sf = full->step(x, ref);
    CAPTURE(k);
    CHECK(sd == sf);
    worst = std::max(worst, (diagonal->result().command - full->result().command).norm());
    rows += diagonal->result().num_rows;
    x = plantest::integrate<double>(x, diagonal->result().command, 0.2);
  }
  CAPTURE(rows);
  CHECK(rows > 0);  // the comparison covered steps with obstacle rows
  CHECK(worst < 1e-9);

  SECTION("a different full R changes the plan (the matrices are used)") {
    auto heavier = std::make_unique<Planner20>();
    REQUIRE(heavier->setWeightMatrices(q, 10.0 * r, s) == mpc::PlannerSetupStatus::Success);
    auto plain = std::make_unique<Planner20>();
    plain->step(start(), lemniscateReference(0));
    heavier->step(start(), lemniscateReference(0));
    CHECK((plain->result().command - heavier->result().command).norm() > 1e-3);
  }
}

TEST_CASE("planner: setWeightMatrices refuses bad matrices and keeps the old weights",
          "[planner][weights]") {
  constexpr int n = 3 * kN;
  const MatrixX identity = MatrixX::Identity(n, n);
  const MatrixX q = identity, r = 0.04 * identity, s = 0.005 * identity;
  struct Bad {
    const char* what;
    MatrixX q, r, s;
  };
  MatrixX indefinite_r = r;
  indefinite_r(5, 5) = -0.01;
  MatrixX singular_r = r;
  singular_r(7, 7) = 0.0;
  MatrixX indefinite_q = q;
  indefinite_q(0, 1) = indefinite_q(1, 0) = 2.0;  // eigenvalues 1 ± 2
  MatrixX asymmetric_q = q;
  asymmetric_q(0, 3) = 0.5;
  MatrixX nan_s = s;
  nan_s(2, 2) = kNaN;
  MatrixX negative_s = -s;
  const std::vector<Bad> cases{
      {"indefinite R", q, indefinite_r, s},
      {"singular R", q, singular_r, s},
      {"indefinite Q", indefinite_q, r, s},
      {"asymmetric Q", asymmetric_q, r, s},
      {"NaN in S", q, r, nan_s},
      {"negative S", q, r, negative_s},
      {"wrong size R", q, MatrixX::Identity(n - 1, n - 1), s},
  };
  auto reference_planner = std::make_unique<Planner20>();
  reference_planner->step(start(), lemniscateReference(0));
  for (const auto& bad : cases) {
    INFO(bad.what);
    auto planner = std::make_unique<Planner20>();
    CHECK(planner->setWeightMatrices(bad.q, bad.r, bad.s) ==
          mpc::PlannerSetupStatus::InvalidConfig);
    CHECK(planner->setupStatus() == mpc::PlannerSetupStatus::Success);  // old weights kept
    CHECK(planner->step(start(), lemniscateReference(0)) == mpc::PlannerStatus::Success);
    CHECK((planner->result().command - reference_planner->result().command).norm() < 1e-12);
  }
}

TEST_CASE("planner: an enum option out of range refuses the configuration", "[planner][config]") {
  // Cast from an integer (a configuration read from a file) such a field acted as one of
  // the other choices, unreported (found by a review of the Python module).
  const auto refused = [](const Config& c) {
    auto planner = std::make_unique<Planner20>(c);
    CHECK(planner->setupStatus() == mpc::PlannerSetupStatus::InvalidConfig);
    CHECK(planner->configIssue() == mpc::ConfigIssue::Option);
    CHECK(planner->step(start(), lemniscateReference(0)) == mpc::PlannerStatus::InvalidConfig);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
  };
  Config c;
  c.row_policy = static_cast<mpc::ObstacleRowPolicy>(7);
  refused(c);
  c = Config();
  c.infeasible_rows = static_cast<mpc::InfeasibleRows>(-1);
  refused(c);
  c = Config();
  c.smoothing = static_cast<mpc::SmoothingMode>(2);
  refused(c);
  CHECK(std::string(mpc::toString(mpc::ConfigIssue::Option)).find("row policy") !=
        std::string::npos);
  CHECK(std::string(mpc::toString(static_cast<mpc::SmoothingMode>(2))) == "unknown");
  CHECK(std::string(mpc::toString(static_cast<mpc::InfeasibleRows>(-1))) == "unknown");
  CHECK(std::string(mpc::toString(static_cast<mpc::ObstacleRowPolicy>(7))) == "unknown");
}

TEST_CASE("planner: setWeightMatrices judges symmetry and definiteness at any scale",
          "[planner][weights]") {
  // Found by a review: the tolerances were absolute below entries of 1, so a negative
  // definite Q or S of small entries passed (and then H failed to factor and refused the
  // planner), as did an asymmetry, while f was built from the asymmetric Q itself.
  constexpr int n = 3 * kN;
  const MatrixX identity = MatrixX::Identity(n, n);
  auto planner = std::make_unique<Planner20>();
  auto reference = std::make_unique<Planner20>();
  const Vector6 x = start();
  const auto keeps_old_weights = [&](const MatrixX& q, const MatrixX& r, const MatrixX& s) {
    CHECK(planner->setWeightMatrices(q, r, s) == mpc::PlannerSetupStatus::InvalidConfig);
    REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
    REQUIRE(planner->step(x, lemniscateReference(0)) == mpc::PlannerStatus::Success);
    reference->step(x, lemniscateReference(0));
    CHECK((planner->result().command - reference->result().command).norm() < 1e-12);
    planner->reset();
    reference->reset();
  };
  keeps_old_weights(-1e-13 * identity, 0.04 * identity, 0.005 * identity);
  keeps_old_weights(1e-13 * identity, 0.04 * identity, -1e-13 * identity);
  keeps_old_weights(-1e-13 * identity, 1e-16 * identity, MatrixX::Zero(n, n));
  MatrixX lopsided = 1e-8 * identity;
  lopsided(0, 1) = 9e-10;  // the upper triangle only: 9 % of the entries' scale
  keeps_old_weights(lopsided, 4e-10 * identity, 5e-11 * identity);

  SECTION("within rounding the symmetric part is used, for H and f alike") {
    MatrixX q = identity;
    q(0, 3) = 1e-12;  // asymmetric by rounding: accepted
    auto symmetric = std::make_unique<Planner20>();
    const MatrixX q_symmetric = 0.5 * (q + q.transpose());
    REQUIRE(planner->setWeightMatrices(q, 0.04 * identity, 0.005 * identity) ==
            mpc::PlannerSetupStatus::Success);
    REQUIRE(symmetric->setWeightMatrices(q_symmetric, 0.04 * identity, 0.005 * identity) ==
            mpc::PlannerSetupStatus::Success);
    planner->step(x, lemniscateReference(0));
    symmetric->step(x, lemniscateReference(0));
    CHECK((planner->lastQp().gradient - symmetric->lastQp().gradient).norm() == 0.0);
  }
}

TEST_CASE("planner: setWeightMatrices leaves the last step's QP as it was", "[planner][weights]") {
  // The factor's scratch was the step's f and Û: lastQp().gradient read zero afterwards.
  auto planner = std::make_unique<Planner20>();
  REQUIRE(planner->step(start(), lemniscateReference(0)) == mpc::PlannerStatus::Success);
  const VectorX gradient = planner->lastQp().gradient;
  const Eigen::Vector3d command = planner->result().command;
  REQUIRE(gradient.norm() > 0.0);
  const FullWeights w = fullWeights(planner->config());
  REQUIRE(planner->setWeightMatrices(w.q, w.r, w.s) == mpc::PlannerSetupStatus::Success);
  CHECK(planner->lastQp().gradient == gradient);
  CHECK(planner->result().command == command);
}

template <typename Scalar>
void weightsScaledTogether(Scalar factor) {
  constexpr int n = 10;
  using PlannerType = mpc::Planner<n, Scalar>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  mpc::PlannerConfig<Scalar> base;
  mpc::PlannerConfig<Scalar> scaled = base;
  scaled.tracking_weight *= factor;
  scaled.input_weight *= factor;
  scaled.input_change_weight *= factor;
  auto plain = std::make_unique<PlannerType>(base);
  auto heavy = std::make_unique<PlannerType>(scaled);
  auto full = std::make_unique<PlannerType>(base);
  CAPTURE(factor);
  REQUIRE(heavy->setupStatus() == mpc::PlannerSetupStatus::Success);
  Matrix q = Matrix::Zero(3 * n, 3 * n), r = q, s = q;
  for (int i = 0; i < 3 * n; ++i) {
    q(i, i) = scaled.tracking_weight(i % 3);
    r(i, i) = scaled.input_weight(i % 3);
    s(i, i) = scaled.input_change_weight(i % 3);
  }
  REQUIRE(full->setWeightMatrices(q, r, s) == mpc::PlannerSetupStatus::Success);
  mpc::State<Scalar> x;
  x << Scalar(0), Scalar(0), Scalar(0.2), Scalar(0.3), Scalar(-0.2), Scalar(0.1);
  const mpc::Lemniscate<Scalar> path;
  Eigen::Matrix<Scalar, 3, n> reference;
  const double tolerance = std::is_same<Scalar, float>::value ? 1e-3 : 1e-9;
  for (int k = 0; k < 20; ++k) {
    mpc::sampleHorizon(path, Scalar(0.2) * Scalar(k), Scalar(0.2), reference);
    REQUIRE(plain->step(x, reference) == mpc::PlannerStatus::Success);
    REQUIRE(heavy->step(x, reference) == mpc::PlannerStatus::Success);
    REQUIRE(full->step(x, reference) == mpc::PlannerStatus::Success);
    CAPTURE(k);
    CHECK((plain->result().command - heavy->result().command).norm() < tolerance);
    CHECK((plain->result().command - full->result().command).norm() < tolerance);
    x = plantest::integrate<Scalar>(x, plain->result().command, Scalar(0.2));
  }
}

TEST_CASE("planner: weights scaled together are accepted and give the same plan",
          "[planner][weights]") {
  // H's condition number is scale-free; the slack's block of weight 1 beside it made the
  // factor's condition test refuse Q, R and S scaled by 10¹² in double (10⁶ in float).
  for (const double factor : {1e-12, 1e12}) weightsScaledTogether<double>(factor);
  for (const float factor : {1e-6f, 1e6f}) weightsScaledTogether<float>(factor);
}

TEST_CASE("planner: inside a sphere under InfeasibleRows::Drop is InsideObstacle",
          "[planner][fallback]") {
  // The paper's rule solves the hard QP (its rows may well be feasible, the
  // plan leading out) or drops the rows; either way the vehicle is inside.
  Config config = Config::paper();
  config.rows_at_first_step = true;
  auto planner = std::make_unique<Planner20>(config);
  mpc::Obstacle<double> around = paperObstacle();
  around.centre = start().head<3>() + Vector3(0.1, 0, 0);
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{around}) ==
          mpc::PlannerSetupStatus::Success);
  for (int k = 0; k < 3; ++k) {
    INFO("step " << k);
    CHECK(planner->step(start(), lemniscateReference(k)) == mpc::PlannerStatus::InsideObstacle);
    CHECK(planner->result().fallback != mpc::Fallback::SoftRows);
    checkCommandSane(*planner, config);
  }
}

TEST_CASE("planner: Success is never a plan that the clamp into the bounds moved into a sphere",
          "[planner][status]") {
  // QP tolerances of the bounds' own scale are valid (finite, > 0) but let
  // the answer out of its bounds; the clamp then moves the plan. Found by an
  // adversarial search: Success with min_clearance −0.16 before the fix.
  for (const double tolerance : {1.0, 1e30}) {
    CAPTURE(tolerance);
    Config config;
    config.qp.primal_tolerance = tolerance;
    config.qp.dual_tolerance = tolerance;
    auto planner = std::make_unique<mpc::Planner<10>>(config);
    REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
    mpc::Obstacle<double> a;
    a.centre = Vector3(0.3, 0, 0.2);
    a.radius = 0.25;
    mpc::Obstacle<double> b;
    b.centre = Vector3(0.6, 0.2, 0.3);
    b.radius = 0.2;
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{a, b}) ==
            mpc::PlannerSetupStatus::Success);
    Vector6 x = (Vector6() << 0, 0, 0.2, 0, 0, 0).finished();
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 3, 10> ref;
      mpc::sampleHorizon(mpc::Lemniscate<double>{}, 0.2 * k, 0.2, ref);
      planner->step(0.2 * k, x, ref);
      const auto& res = planner->result();
      INFO("step " << k << ": " << mpc::toString(res.status) << ", min clearance "
                   << res.min_clearance);
      if (res.status == mpc::PlannerStatus::Success) CHECK(res.min_clearance >= -1e-7);
      checkCommandSane(*planner, config);
      x = mpc::stepModel<double>(x, res.command, 0.2);
    }
  }
}

TEST_CASE("planner: without extrapolation no row comes from beyond the previous plan",
          "[planner][rows]") {
  // Steps 2h apart: samples N − 1 and N of the second step lie past the
  // first plan's last sample. A sphere on the extrapolated sample N − 1 gets
  // a row only when extrapolation is allowed.
  for (const bool extrapolate : {false, true}) {
    CAPTURE(extrapolate);
    Config config = Config::paper();
    config.extrapolate_last_sample = extrapolate;
    auto planner = std::make_unique<Planner20>(config);
    const Vector6 x = (Vector6() << 0, 0, 1, 1, 0, 0).finished();
    const Vector3 p0 = x.head<3>();
    const Vector3 v = x.tail<3>();
    REQUIRE(planner->step(0.0, x, plantest::straightReference<kN>(p0, v, 0.2)) ==
            mpc::PlannerStatus::Success);
    const Vector6 last = planner->result().predicted_states.col(kN - 1);
    mpc::Obstacle<double> beyond;
    beyond.centre = last.head<3>() + 0.2 * last.tail<3>();  // the extrapolated sample N − 1
    beyond.radius = 0.05;
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{beyond}) ==
            mpc::PlannerSetupStatus::Success);
    const Vector6 later = (Vector6() << 0.4, 0, 1, 1, 0, 0).finished();
    planner->step(0.4, later, plantest::straightReference<kN>(p0, v, 0.2, 0.4));
    const auto& res = planner->result();
    int beyond_rows = 0;
    for (int k = 0; k < res.num_rows; ++k)
      beyond_rows += res.rows[static_cast<std::size_t>(k)].sample > kN - 2;
    CHECK(beyond_rows == (extrapolate ? 1 : 0));
  }
}

TEST_CASE("planner: a collision seen one sample ahead at speed falls back to soft rows",
          "[planner][fallback]") {
  // 3 m/s straight at a sphere: x̂₁ lands 0.6 m ahead, and with |u| ≤ 1 the
  // first sample can move by at most ½h² = 0.02 m, so a sphere of r = 0.25
  // centred 0.65 m ahead contains every reachable x̂₁: the hard QP is infeasible.
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  const Vector6 x = (Vector6() << 0, 0, 1, 3, 0, 0).finished();
  mpc::Obstacle<double> wall;
  wall.centre = Vector3(0.65, 0, 1);
  wall.radius = 0.25;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{wall}) ==
          mpc::PlannerSetupStatus::Success);
  const auto ref = plantest::straightReference<kN>(Vector3(0, 0, 1), Vector3(3, 0, 0), 0.2);
  const auto status = planner->step(x, ref);
  const auto& res = planner->result();
  INFO("status " << mpc::toString(status) << ", qp solves " << res.qp_solves << ", rows "
                 << res.num_rows << ", min clearance " << res.min_clearance);
  CHECK(status == mpc::PlannerStatus::ObstaclesSoftened);
  CHECK(res.fallback == mpc::Fallback::SoftRows);
  CHECK(res.num_rows >= 1);
  CHECK(res.rows[0].sample == 1);
  checkCommandSane(*planner, config);
  CHECK(plantest::planWithinBounds(res.planned_inputs, config.input_lower, config.input_upper));
  CHECK(res.predicted_states.allFinite());
  CHECK(res.min_clearance < 0.0);  // the soft plan admits the intrusion it could not avoid
  // The soft plan still does its best: it brakes along x on the first input.
  CHECK(res.command(0) < 0.0);
  WARN("late-collision soft fallback: command " << res.command.transpose() << ", min clearance "
                                                << res.min_clearance << " m");

  // Closed loop through it: every step reports a status and a sane command.
  Vector6 state = x;
  for (int k = 0; k < 15; ++k) {
    state = plantest::integrate<double>(state, planner->result().command, 0.2);
    const auto s = planner->step(
        state,
        plantest::straightReference<kN>(Vector3(0, 0, 1), Vector3(3, 0, 0), 0.2, 0.2 * (k + 1)));
    INFO("k " << k << " status " << mpc::toString(s));
    checkCommandSane(*planner, config);
    CHECK(planner->result().predicted_states.allFinite());
  }
}

namespace {

// The unit normal of row k of the last hard QP: its entries on the first
// input are n·φ with φ > 0 (a sample-i row, i ≥ 1, reaches input 0).
Vector3 rowNormal(const Planner20& planner, int k) {
  const auto qp = planner.lastQp();
  return Vector3(qp.rows(k, 0), qp.rows(k, 1), qp.rows(k, 2)).normalized();
}

// Rows of `obstacle` in the last hard QP whose normals point against each other.
int opposedRowPairs(const Planner20& planner, int obstacle) {
  const auto& res = planner.result();
  int opposed = 0;
  for (int a = 0; a < res.num_rows; ++a) {
    for (int b = a + 1; b < res.num_rows; ++b) {
      if (res.rows[static_cast<std::size_t>(a)].obstacle != obstacle ||
          res.rows[static_cast<std::size_t>(b)].obstacle != obstacle) {
        continue;
      }
      opposed += rowNormal(planner, a).dot(rowNormal(planner, b)) < 0.0;
    }
  }
  return opposed;
}

// The step's hard QP alone gave a plan outside every sphere.
void checkHardAndClean(const Planner20& planner, mpc::PlannerStatus status) {
  const auto& res = planner.result();
  INFO("status " << mpc::toString(status) << ", rows " << res.num_rows << ", solves "
                 << res.qp_solves << ", min clearance " << res.min_clearance);
  CHECK(status == mpc::PlannerStatus::Success);
  CHECK(res.hard_qp == mpc::QpStatus::Optimal);
  CHECK(res.soft_qp == mpc::QpStatus::NotRun);
  CHECK(res.min_clearance >= -1e-6);
}

}  // namespace

TEST_CASE("planner: a pass through a sphere goes round it on one side", "[planner][obstacles]") {
  // From rest, the reference runs straight through a sphere's centre, and the
  // first plan follows it. Rows linearised at each sample's own nearest point
  // turn with the path: those before the centre push back, those after it
  // forward, which |u| ≤ 1 cannot meet (softened, or refinements that end
  // with the plan through the centre). A pass's rows share one side; through
  // the centre itself, sideways. Also 2 cm off the centre, with samples-only
  // clearance (the flown path is then checked at the samples), and in closed
  // loop.
  for (const bool continuous : {true, false}) {
    for (const double offset : {0.0, 0.02}) {
      for (const double speed : {0.5, 0.8, 1.2}) {
        CAPTURE(continuous, offset, speed);
        Config config;
        config.continuous_clearance = continuous;
        auto planner = std::make_unique<Planner20>(config);
        mpc::Obstacle<double> sphere;
        sphere.centre = Vector3(1.6, offset, 1);
        sphere.radius = 0.25;
        REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
                mpc::PlannerSetupStatus::Success);
        const Vector3 start(0, 0, 1);
        const Vector3 velocity(speed, 0, 0);
        Vector6 x = (Vector6() << start, Vector3::Zero()).finished();
        const auto status = planner->step(x, plantest::straightReference<kN>(start, velocity, 0.2));
        const auto& res = planner->result();
        checkHardAndClean(*planner, status);
        CHECK(res.num_rows >= 1);
        CHECK(opposedRowPairs(*planner, 0) == 0);
        double closest = std::numeric_limits<double>::infinity();
        for (int k = 1; k <= 30; ++k) {
          for (int s = continuous ? 1 : 10; s <= 10; ++s) {
            const Vector6 between = plantest::integrate<double>(x, res.command, 0.02 * s);
            closest = std::min(closest, (between.head<3>() - sphere.centre).norm());
          }
          x = plantest::integrate<double>(x, res.command, 0.2);
          planner->step(x, plantest::straightReference<kN>(start, velocity, 0.2, 0.2 * k));
          checkCommandSane(*planner, config);
        }
        CHECK(closest >= sphere.radius);
        CHECK(x(0) > sphere.centre(0) + sphere.radius);  // past it, not stopped before it
      }
    }
  }
}

TEST_CASE("planner: a pass through two overlapping spheres goes round both on one side",
          "[planner][obstacles]") {
  // Two spheres overlap across the reference, which runs through their
  // overlap. Each pass alone would push away from its own sphere's centre,
  // towards the other sphere: no point is beyond both tangent planes. The
  // second pass takes the first one's side.
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  mpc::Obstacle<double> left, right;
  left.centre = Vector3(1.6, 0.13, 1);
  right.centre = Vector3(1.6, -0.13, 1);
  left.radius = right.radius = 0.2;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{left, right}) ==
          mpc::PlannerSetupStatus::Success);
  const Vector6 x = (Vector6() << 0, 0.01, 1, 0, 0, 0).finished();
  const auto status = planner->step(
      x, plantest::straightReference<kN>(Vector3(0, 0.01, 1), Vector3(0.8, 0, 0), 0.2));
  const auto& res = planner->result();
  checkHardAndClean(*planner, status);
  int rows_of[2] = {0, 0};
  for (int k = 0; k < res.num_rows; ++k) ++rows_of[res.rows[static_cast<std::size_t>(k)].obstacle];
  REQUIRE(rows_of[0] >= 1);
  REQUIRE(rows_of[1] >= 1);
  for (int a = 0; a < res.num_rows; ++a) {
    for (int b = a + 1; b < res.num_rows; ++b)
      CHECK(rowNormal(*planner, a).dot(rowNormal(*planner, b)) > 0.0);
  }
  checkCommandSane(*planner, config);
}

TEST_CASE("planner: a reference along the inside of a sphere is flown along its surface",
          "[planner][obstacles]") {
  // A circle of radius 2 m inside a sphere of radius 2.2 m, at 2 m/s, from
  // rest outside it: every pass only grazes the sphere, and each row at its
  // own sample's point lets the plan follow the surface. One plane for a
  // whole pass would push the plan off it: softened steps, and the flown path
  // 0.2 m inside.
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  mpc::Obstacle<double> sphere;
  sphere.centre = Vector3(0, 0, 1);
  sphere.radius = 2.2;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  Vector6 x = (Vector6() << 3, 0, 1, 0, 0, 0).finished();
  int clean = 0;
  double closest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 100; ++k) {
    Eigen::Matrix<double, 3, kN> reference;
    for (int j = 0; j < kN; ++j) {
      const double t = 0.2 * (k + j + 1);
      reference.col(j) = Vector3(2 * std::cos(t), 2 * std::sin(t), 1);
    }
    clean += planner->step(x, reference) == mpc::PlannerStatus::Success;
    checkCommandSane(*planner, config);
    const Vector3 u = planner->result().command;
    for (int s = 1; s <= 10; ++s) {
      const Vector6 between = plantest::integrate<double>(x, u, 0.02 * s);
      closest = std::min(closest, (between.head<3>() - sphere.centre).norm());
    }
    x = plantest::integrate<double>(x, u, 0.2);
  }
  CHECK(clean >= 95);
  CHECK(closest >= sphere.radius - 1e-3);
}

namespace {

// At rest at the centre of a 0.5 m sphere, the reference leaving at 2 m/s:
// steps until the vehicle is outside, and how many of them fell back.
template <int N>
std::pair<int, int> escapeFromCentre() {
  auto planner = std::make_unique<mpc::Planner<N, float>>();
  mpc::Obstacle<float> sphere;
  sphere.centre = Eigen::Vector3f(0, 0, 1);
  sphere.radius = 0.5f;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<float>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  Eigen::Matrix<float, 6, 1> x;
  x << 0, 0, 1, 0, 0, 0;
  int fallbacks = 0;
  int outside_at = -1;
  for (int k = 0; k < 20; ++k) {
    Eigen::Matrix<float, 3, N> reference;
    for (int j = 0; j < N; ++j) reference.col(j) << 0.4f * static_cast<float>(k + j + 1), 0, 1;
    planner->step(x, reference);
    const auto fallback = planner->result().fallback;
    fallbacks += fallback == mpc::Fallback::PreviousPlan || fallback == mpc::Fallback::Braking;
    x = plantest::integrate<float>(x, planner->result().command, 0.2f);
    if (outside_at < 0 && (x.head<3>() - sphere.centre).norm() > sphere.radius) outside_at = k;
  }
  return {outside_at, fallbacks};
}

}  // namespace

TEST_CASE("planner: from a sphere's centre a float planner escapes the way it goes",
          "[planner][obstacles]") {
  // The pass starts inside, and each sample's own point pushes the plan out
  // ahead. One side for the whole pass (sideways, the start having no
  // direction) asked the first samples to be 0.5 m sideways at once: the
  // soft QP failed in float and N = 10 fell back for 14 steps. At N = 20 the
  // soft QP (20 rows on one plane, all sharing the slack) ended NumericalError
  // at every step, and braking held the vehicle at the centre for good.
  const auto [outside10, fallbacks10] = escapeFromCentre<10>();
  const auto [outside20, fallbacks20] = escapeFromCentre<20>();
  CHECK(fallbacks10 <= 2);
  CHECK(outside10 >= 0);
  CHECK(outside10 <= 8);
  CHECK(fallbacks20 <= 2);
  CHECK(outside20 >= 0);
  CHECK(outside20 <= 8);
}

namespace {

// A vehicle at rest 3.8 m inside a sphere of 25 m and 7.1 m inside one of
// 44 m that overlaps it (their normals there at cos −0.8), the reference
// held where it starts: the steps until it is outside both, and until then
// the commands' flips (an entry whose product with the last one is below
// −0.25: a swing from ±0.5 to ∓0.5 or wider) and the active-set changes of
// every step after the first.
struct LensEscape {
  int outside_at = -1;
  int flips = 0;
  int later_changes = 0;
};

template <int N, typename Scalar>
LensEscape escapeFromLens() {
  using Vector = Eigen::Matrix<Scalar, 3, 1>;
  auto planner = std::make_unique<mpc::Planner<N, Scalar>>();
  std::vector<mpc::Obstacle<Scalar>> spheres(2);
  spheres[0].centre = Vector(Scalar(-7.185), Scalar(12.207), Scalar(3.019));
  spheres[0].radius = Scalar(25.263);
  spheres[1].centre = Vector(Scalar(26.642), Scalar(-25.982), Scalar(-19.442));
  spheres[1].radius = Scalar(43.990);
  REQUIRE(planner->setObstacles(spheres) == mpc::PlannerSetupStatus::Success);
  Eigen::Matrix<Scalar, 6, 1> x;
  x << Scalar(10.303), 0, 1, 0, 0, 0;
  Eigen::Matrix<Scalar, 3, N> reference;
  for (int j = 0; j < N; ++j) reference.col(j) = x.template head<3>();
  Vector last = Vector::Zero();
  LensEscape run;
  for (int k = 0; k < 40; ++k) {
    planner->step(x, reference);
    if (k > 0) run.later_changes += planner->result().active_set_changes;
    const Vector command = planner->result().command;
    for (int a = 0; a < 3; ++a) run.flips += command(a) * last(a) < Scalar(-0.25);
    last = command;
    x = plantest::integrate<Scalar>(x, command, Scalar(0.2));
    bool outside = true;
    for (const auto& sphere : spheres) {
      outside = outside && (x.template head<3>() - sphere.centre).norm() >= sphere.radius;
    }
    if (outside) {
      run.outside_at = k;
      return run;
    }
  }
  return run;
}

}  // namespace

TEST_CASE("planner: inside two overlapping spheres the soft rows lead out of both",
          "[planner][obstacles]") {
  // One slack shared equally by every row priced the worst violation, set
  // by the first samples, which barely move: the plan pushed against
  // whichever sphere was worst at the time, the commands flipped between
  // the two ways out (26–170 flips) and the vehicle was out after 50–54
  // steps, in float at N = 20 not in 150. With the row of sample i relaxed
  // by s/min(i, 10) it leaves sideways, out of both, in about 20.
  // Each step warm-starts from the last one's active set, rows included:
  // when a soft step's row sides were not carried, the bounds they had held
  // came back alone and left one by one, and the steps after the first took
  // 1,420–1,780 changes in all at N = 10 and 3,540–3,710 at N = 20
  // (260–370 and 800–1,540 with them).
  const auto check = [](LensEscape run, int changes) {
    CHECK(run.outside_at >= 0);
    CHECK(run.outside_at <= 25);
    CHECK(run.flips <= 20);
    CHECK(run.later_changes <= changes);
  };
  check(escapeFromLens<10, double>(), 700);
  check(escapeFromLens<20, double>(), 2200);
  check(escapeFromLens<10, float>(), 700);
  check(escapeFromLens<20, float>(), 2200);
}

TEST_CASE("planner: the soft solve starts from the working set that proved the hard QP infeasible",
          "[planner][obstacles]") {
  // At 2 or 4 m/s towards a reference 50 m ahead (the forward inputs at
  // their bound), a sphere of 2 or 10 m appears 0.3 m ahead: the hard QP is
  // infeasible, the soft one is solved next. Started cold, it added back
  // the bounds the plan holds, one change each; the four steps took 112
  // changes in all at N = 10 (66 from the hard solve's working set).
  int changes = 0;
  for (const double radius : {2.0, 10.0}) {
    for (const double speed : {2.0, 4.0}) {
      auto planner = std::make_unique<mpc::Planner<10>>();
      const Vector6 x = (Vector6() << 0, 0, 1, speed, 0, 0).finished();
      Eigen::Matrix<double, 3, 10> reference;
      reference.colwise() = Vector3(50, 0, 1);
      REQUIRE(planner->step(x, reference) == mpc::PlannerStatus::Success);
      mpc::Obstacle<double> sphere;
      sphere.centre = Vector3(radius + 0.3, 0, 1);
      sphere.radius = radius;
      REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere}) ==
              mpc::PlannerSetupStatus::Success);
      CHECK(planner->step(x, reference) == mpc::PlannerStatus::ObstaclesSoftened);
      CHECK(planner->result().hard_qp == mpc::QpStatus::Infeasible);
      CHECK(planner->result().soft_qp == mpc::QpStatus::Optimal);
      changes += planner->result().active_set_changes;
    }
  }
  CHECK(changes <= 85);
}

TEST_CASE("planner: previous-plan and braking fallbacks when the soft QP fails",
          "[planner][fallback]") {
  // The soft QP cannot fail on a sane problem. A vehicle inside a 1 km sphere
  // with an absurd (but finite, so valid) slack price of 1e300 and a budget
  // of 20 changes (the obstacle-free first step takes 10) drives the soft
  // solve into its half of the budget and the relaxed solve that takes over
  // into the other; then the planner must fall back to the previous plan
  // shifted by one step, or, with no plan yet, brake, and say which failure
  // it was (Braking / PreviousPlanUsed, or BudgetExhausted).
  Config config;
  config.slack_penalty = 1e300;
  config.active_set_budget = 20;
  auto planner = std::make_unique<Planner20>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  mpc::Obstacle<double> huge;
  huge.centre = Vector3(0, 0, 0.75);
  huge.radius = 1e3;
  const Vector6 x = (Vector6() << 0, 0, 0.2, 0.3, 0, 0).finished();
  const auto ref = lemniscateReference(0);

  SECTION("no previous plan: braking") {
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{huge}) ==
            mpc::PlannerSetupStatus::Success);
    const auto status = planner->step(x, ref);
    INFO("qp " << mpc::toString(planner->result().qp.status));
    CHECK((status == mpc::PlannerStatus::Braking || status == mpc::PlannerStatus::BudgetExhausted));
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    checkCommandSane(*planner, config);
    CHECK((planner->result().command - brakingCommand(x, config)).norm() < 1e-12);
    CHECK(planner->result().predicted_states.allFinite());
  }
  SECTION("with a previous plan: the plan shifted by one step, last input held") {
    REQUIRE(planner->step(x, ref) == mpc::PlannerStatus::Success);  // no obstacles yet
    const Eigen::Matrix<double, 3, kN> previous = planner->result().planned_inputs;
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{huge}) ==
            mpc::PlannerSetupStatus::Success);
    const Vector6 next = planner->result().predicted_states.col(0);
    const auto status = planner->step(next, lemniscateReference(1));
    INFO("qp " << mpc::toString(planner->result().qp.status));
    CHECK((status == mpc::PlannerStatus::PreviousPlanUsed ||
           status == mpc::PlannerStatus::BudgetExhausted));
    CHECK(planner->result().fallback == mpc::Fallback::PreviousPlan);
    checkCommandSane(*planner, config);
    for (int i = 0; i + 1 < kN; ++i) {
      CHECK((planner->result().planned_inputs.col(i) - previous.col(i + 1)).norm() < 1e-12);
    }
    CHECK((planner->result().planned_inputs.col(kN - 1) - previous.col(kN - 1)).norm() < 1e-12);
    // The published states are that plan rolled out from the fed state.
    Eigen::VectorXd u(3 * kN);
    for (int i = 0; i < kN; ++i) u.segment<3>(3 * i) = planner->result().planned_inputs.col(i);
    const Eigen::MatrixXd rolled =
        plantest::rollStates(planner->result().smoothing.fed_state, u, 0.2);
    CHECK((rolled - Eigen::MatrixXd(planner->result().predicted_states)).cwiseAbs().maxCoeff() <
          1e-12);
    // And again: a second failure shifts the shifted plan.
    const auto again =
        planner->step(planner->result().predicted_states.col(0), lemniscateReference(2));
    CHECK((again == mpc::PlannerStatus::PreviousPlanUsed ||
           again == mpc::PlannerStatus::BudgetExhausted));
    CHECK(planner->result().fallback == mpc::Fallback::PreviousPlan);
    checkCommandSane(*planner, config);
  }
  SECTION("braking under APS: from the measured velocity, not the fed one") {
    // APS feeds its prediction (0.1 m off, under ē); the measured velocity
    // differs by 1 m/s. Braking is for the vehicle as it is.
    Config aps = config;
    aps.aps_measured_near_obstacles = false;
    aps.max_plan_reuse = 0;
    auto braking = std::make_unique<Planner20>(aps);
    REQUIRE(braking->step(x, ref) == mpc::PlannerStatus::Success);
    REQUIRE(braking->setObstacles(std::vector<mpc::Obstacle<double>>{huge}) ==
            mpc::PlannerSetupStatus::Success);
    Vector6 measured = braking->result().predicted_states.col(0);
    measured(0) += 0.1;
    measured(3) += 1.0;
    const auto status = braking->step(measured, lemniscateReference(1));
    INFO("qp " << mpc::toString(braking->result().qp.status));
    REQUIRE(!braking->result().smoothing.fed_measured);
    CHECK((status == mpc::PlannerStatus::Braking || status == mpc::PlannerStatus::BudgetExhausted));
    CHECK(braking->result().fallback == mpc::Fallback::Braking);
    CHECK((braking->result().command - brakingCommand(measured, aps)).norm() < 1e-12);
  }
  SECTION("braking via invalid input (always reachable)") {
    Vector6 bad = x;
    bad(0) = kNaN;
    CHECK(planner->step(bad, ref) == mpc::PlannerStatus::InvalidState);
    CHECK(planner->result().fallback == mpc::Fallback::Braking);
    checkCommandSane(*planner, config);
  }
}

namespace {
// One step deep inside a sphere (radius 1 km or 30 m) with a slack price so
// large (1e300 in double, 1e30 in float) that the soft solve never verifies:
// it spends its half of the default budget, and the relaxed solve, started
// from its last iterate and working set, plans within the other half.
template <typename Scalar>
void checkSoftSolveHandsOver(bool with_previous_plan, Scalar radius, Scalar centre_z) {
  mpc::PlannerConfig<Scalar> config;
  config.slack_penalty = std::is_same<Scalar, float>::value ? Scalar(1e30) : Scalar(1e300);
  auto planner = std::make_unique<mpc::Planner<kN, Scalar>>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  mpc::State<Scalar> x;
  x << 0, 0, Scalar(0.2), Scalar(0.3), 0, 0;
  const mpc::Lemniscate<Scalar> path;
  Eigen::Matrix<Scalar, 3, kN> ref;
  mpc::sampleHorizon(path, Scalar(0), Scalar(0.2), ref);
  if (with_previous_plan) {
    REQUIRE(planner->step(x, ref) == mpc::PlannerStatus::Success);
    x = planner->result().predicted_states.col(0);
    mpc::sampleHorizon(path, Scalar(0.2), Scalar(0.2), ref);
  }
  mpc::Obstacle<Scalar> sphere;
  sphere.centre = mpc::Position<Scalar>(0, 0, centre_z);
  sphere.radius = radius;
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<Scalar>>{sphere}) ==
          mpc::PlannerSetupStatus::Success);
  const auto status = planner->step(x, ref);
  const auto& res = planner->result();
  INFO("status " << mpc::toString(status) << ", soft " << mpc::toString(res.soft_qp) << ", changes "
                 << res.active_set_changes);
  CHECK(status == mpc::PlannerStatus::InsideObstacle);
  CHECK(res.fallback == mpc::Fallback::SoftRows);
  CHECK(res.soft_qp == mpc::QpStatus::Optimal);
  CHECK(res.qp_solves >= 2);
  CHECK(res.active_set_changes <= 10 * (3 * kN + 1));
  CHECK(res.command.allFinite());
  CHECK(plantest::withinBounds<Scalar>(res.command, config.input_lower, config.input_upper));
}
}  // namespace

TEST_CASE("planner: a soft solve that runs out of its half of the budget hands over to the "
          "relaxed solve",
          "[planner][fallback][budget]") {
  // A soft solve can go on without verifying for as long as it is let (so can
  // float's deep inside a large sphere, where ρ's scale drowns the cost's
  // multipliers); the relaxed solve must still get its turn within the step.
  for (const bool previous : {false, true}) {
    INFO("previous plan " << previous);
    checkSoftSolveHandsOver<double>(previous, 1e3, 0.75);
    checkSoftSolveHandsOver<double>(previous, 30, 5);
    checkSoftSolveHandsOver<float>(previous, 1e3F, 0.75F);
    checkSoftSolveHandsOver<float>(previous, 30, 5);
  }
}

TEST_CASE("planner: an absurd but valid obstacle radius leaves no NaN in the result",
          "[planner][bad-input]") {
  // Regression: isValid() accepts any finite radius; with r = 1e200 around
  // the vehicle the soft QP once reported QpStatus::Optimal with an inf/NaN
  // objective. The solver now reports overflow as InvalidInput (and zeroes
  // its info), so the planner falls back and no NaN reaches the result.
  auto planner = std::make_unique<Planner20>();
  const Config config = planner->config();
  const Vector6 x = (Vector6() << 0, 0, 0.2, 0.3, 0, 0).finished();
  REQUIRE(planner->step(x, lemniscateReference(0)) == mpc::PlannerStatus::Success);
  mpc::Obstacle<double> huge;
  huge.centre = Vector3(0, 0, 0.75);
  huge.radius = GENERATE(1e200, 1e300);
  INFO("radius " << huge.radius);
  REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{huge}) ==
          mpc::PlannerSetupStatus::Success);
  for (int k = 1; k <= 2; ++k) {
    const auto status = planner->step(x, lemniscateReference(k));
    const auto& res = planner->result();
    INFO("k " << k << " status " << mpc::toString(status) << ", qp " << mpc::toString(res.qp.status)
              << ", objective " << res.qp.objective);
    checkCommandSane(*planner, config);
    CHECK(res.planned_inputs.allFinite());
    CHECK(res.predicted_states.allFinite());
    CHECK(!std::isnan(res.min_clearance));
    if (res.qp.status == mpc::QpStatus::Optimal) CHECK(std::isfinite(res.qp.objective));
  }
}

TEST_CASE("planner: the horizon extremes N = 1 and N = 100", "[planner]") {
  SECTION("N = 1") {
    mpc::Planner<1> planner;
    REQUIRE(planner.setupStatus() == mpc::PlannerSetupStatus::Success);
    Vector6 x = start();
    for (int k = 0; k < 50; ++k) {
      Eigen::Matrix<double, 3, 1> ref;
      mpc::sampleHorizon(mpc::Lemniscate<double>{}, 0.2 * k, 0.2, ref);
      CHECK(planner.step(x, ref) == mpc::PlannerStatus::Success);
      checkCommandSane(planner, planner.config());
      x = plantest::integrate<double>(x, planner.result().command, 0.2);
    }
  }
  SECTION("N = 100 (heap)") {
    auto planner = std::make_unique<mpc::Planner<100>>();
    REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
    REQUIRE(planner->setObstacles(std::vector<mpc::Obstacle<double>>{paperObstacle()}) ==
            mpc::PlannerSetupStatus::Success);
    Vector6 x = (Vector6() << 0, 0, 0.2, 0, 0, 0).finished();
    double min_distance = kInf;
    for (int k = 0; k < 60; ++k) {
      Eigen::Matrix<double, 3, 100> ref;
      mpc::sampleHorizon(mpc::Lemniscate<double>{}, 0.2 * k, 0.2, ref);
      const auto status = planner->step(x, ref);
      INFO("k " << k << " status " << mpc::toString(status));
      CHECK(status != mpc::PlannerStatus::InvalidConfig);
      checkCommandSane(*planner, planner->config());
      x = plantest::integrate<double>(x, planner->result().command, 0.2);
      min_distance = std::min(min_distance, (x.head<3>() - Vector3(0, 0, 0.75)).norm());
    }
    WARN("N = 100, 60 steps of the obstacle scenario: min distance " << min_distance << " m");
    CHECK(min_distance >= 0.25 - 1e-6);
  }
}
