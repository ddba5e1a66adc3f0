// Seeded Monte-Carlo runs of the planner: random obstacles (1–4, radius
// 0.1–0.5 m, some moving), start states, references (shifted/scaled
// lemniscates and random smooth curves), disturbances and measurement noise,
// ~30 steps each, on the linear plant. Planner<20> objects are reused through
// reset(). Asserts: no NaN anywhere, every command and planned input within
// its bounds, the plan consistent with the model, and every clean (Success)
// plan outside every safety sphere by the exact distance at every sample.
// Prints the collision, fallback, budget-exhausted and per-status counts.

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using plantest::Vector3;
using plantest::Vector6;

namespace {

constexpr int kN = 20;
using Planner20 = mpc::Planner<kN>;
constexpr double kH = 0.2;

// A reference trajectory: a lemniscate with random size, place and phase, or
// a sum of three random sinusoids per axis.
struct RandomReference {
  bool lemniscate = true;
  mpc::Lemniscate<double> curve;
  double phase = 0.0;  // s, time offset into the curve
  Vector3 base = Vector3::Zero();
  std::array<Vector3, 3> amplitude{}, frequency{}, offset{};

  Vector3 operator()(double t) const {
    if (lemniscate) return curve(t + phase);
    Vector3 p = base;
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) {
        p(a) += amplitude[k](a) * std::sin(frequency[k](a) * t + offset[k](a));
      }
    }
    return p;
  }
};

RandomReference drawReference(std::mt19937& rng) {
  RandomReference ref;
  ref.lemniscate = plantest::uniform(rng, 0, 1) < 0.5;
  ref.curve.focus_distance = plantest::uniform(rng, 0.4, 1.6);
  ref.curve.period = plantest::uniform(rng, 8.0, 30.0);
  ref.curve.height = plantest::uniform(rng, 0.4, 1.6);
  ref.curve.centre = plantest::randomVector(rng, 3, 0.5);
  ref.phase = plantest::uniform(rng, 0.0, 30.0);
  ref.base = Vector3(plantest::uniform(rng, -1, 1), plantest::uniform(rng, -1, 1),
                     plantest::uniform(rng, 0.5, 1.5));
  for (int k = 0; k < 3; ++k) {
    for (int a = 0; a < 3; ++a) {
      ref.amplitude[k](a) = plantest::uniform(rng, 0.0, a == 2 ? 0.2 : 0.5);
      ref.frequency[k](a) = plantest::uniform(rng, 0.1, 1.2);
      ref.offset[k](a) = plantest::uniform(rng, 0.0, 6.3);
    }
  }
  return ref;
}

struct Counts {
  int runs = 0;
  int steps = 0;
  int clean_steps = 0;
  int collisions = 0;  // true state inside a sphere after a step
  int collision_runs = 0;
  int fallbacks = 0;         // result().fallback != None
  int budget_exhausted = 0;  // RefinementBudgetExhausted
  int starts_inside = 0;     // runs whose first state is already inside
  int moving_obstacles = 0;
  std::array<int, 3> collisions_by_config{};  // APS/every, CPS/every, APS/first
  int collisions_after_kick = 0;              // collision steps within 5 steps after a kick
  // Steps planned from the true state (no noise, measured fed) without a kick:
  // the next true position is the plan's ŷ₁ exactly (linear plant).
  int exact_clean_steps = 0;
  int exact_clean_collisions = 0;  // must stay 0
  std::map<std::string, int> statuses;
  std::map<std::string, int> fallback_kinds;
  // Failures (must stay 0), with the first one described.
  int non_finite = 0, out_of_bounds = 0, inconsistent_plan = 0, clean_intrusions = 0,
      centre_mismatch = 0, clearance_mismatch = 0, kkt_failures = 0, kkt_checked = 0;
  std::string first_failure;
  void fail(int& counter, const std::string& what) {
    if (counter++ == 0 && first_failure.empty()) first_failure = what;
  }
};

std::string where(unsigned seed, int step) {
  std::ostringstream out;
  out << "seed " << seed << " step " << step;
  return out.str();
}

// What a batch randomises besides references, starts and static obstacles.
struct Harshness {
  bool noise = true;   // measurement noise on some runs
  bool kicks = true;   // occasional disturbance kicks
  bool moving = true;  // some obstacles move
};

void runOnce(Planner20& planner, int config_index, unsigned seed, const Harshness& harsh,
             Counts& counts) {
  std::mt19937 rng(seed);
  const mpc::PlannerConfig<double>& config = planner.config();
  planner.reset();
  const RandomReference reference = drawReference(rng);
  const double t0 = 0.0;

  // Start near the reference, with some velocity.
  Vector6 x;
  x.head<3>() = reference(t0) + plantest::randomVector(rng, 3, 0.3);
  x.tail<3>() = plantest::randomVector(rng, 3, 0.5);

  // Obstacles near the path a few seconds ahead; re-drawn (a few times) when
  // the start is inside one, so that starting inside stays rare but possible.
  std::vector<mpc::Obstacle<double>> obstacles(
      static_cast<std::size_t>(std::uniform_int_distribution<int>(1, 4)(rng)));
  for (auto& o : obstacles) {
    for (int attempt = 0; attempt < 5; ++attempt) {
      o.radius = plantest::uniform(rng, 0.1, 0.5);
      const double when = plantest::uniform(rng, 0.5, 5.0);
      const bool moving = plantest::uniform(rng, 0, 1) < 0.3;
      const Vector3 velocity = plantest::randomVector(rng, 3, 0.3);
      o.velocity = moving && harsh.moving ? velocity : Vector3::Zero();
      // Centre at the step-0 time such that it meets the path near `when`.
      o.centre = reference(when) + Vector3(plantest::randomVector(rng, 3, 0.2)) - when * o.velocity;
      if ((x.head<3>() - o.centre).norm() > o.radius + 0.05) break;
    }
    if (!o.velocity.isZero()) ++counts.moving_obstacles;
  }
  REQUIRE(planner.setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  for (const auto& o : obstacles) {
    if ((x.head<3>() - o.centre).norm() < o.radius) {
      ++counts.starts_inside;
      break;
    }
  }

  const bool noiseless = plantest::uniform(rng, 0, 1) < 0.3 || !harsh.noise;
  const double position_noise = noiseless ? 0.0 : plantest::uniform(rng, 0, 0.03);
  const double velocity_noise = noiseless ? 0.0 : plantest::uniform(rng, 0, 0.03);
  std::normal_distribution<double> gauss(0.0, 1.0);

  Eigen::Matrix<double, 3, kN> ref;
  bool collided = false;
  int last_kick = -100;
  for (int k = 0; k < 30; ++k) {
    const std::string at = where(seed, k);
    const double t = t0 + k * kH;
    mpc::sampleHorizon(reference, t, kH, ref);
    Vector6 measured = x;
    for (int a = 0; a < 3; ++a) {
      measured(a) += position_noise * gauss(rng);
      measured(3 + a) += velocity_noise * gauss(rng);
    }
    // Centres at the last step's time, from our own copy (the planner
    // documents that it places them at absolute time: check that it did).
    for (std::size_t o = 0; o < obstacles.size() && k > 0; ++o) {
      const Vector3 copy = obstacles[o].centre - kH * obstacles[o].velocity;
      if ((planner.obstacleCentre(static_cast<int>(o)) - copy).norm() > 1e-9) {
        counts.fail(counts.centre_mismatch, at + ": planner's obstacle centre differs");
      }
    }

    const auto status = planner.step(measured, ref);
    const auto& res = planner.result();
    ++counts.steps;
    ++counts.statuses[mpc::toString(status)];
    if (res.fallback != mpc::Fallback::None) {
      ++counts.fallbacks;
      ++counts.fallback_kinds[mpc::toString(res.fallback)];
    }
    if (status == mpc::PlannerStatus::RefinementBudgetExhausted) ++counts.budget_exhausted;

    if (!res.command.allFinite() || !res.planned_inputs.allFinite() ||
        !res.predicted_states.allFinite() || !res.smoothing.fed_state.allFinite() ||
        !std::isfinite(res.smoothing.error) || std::isnan(res.min_clearance) ||
        !std::isfinite(res.qp.objective)) {
      counts.fail(counts.non_finite, at + ": non-finite value in result()");
    }
    if (!plantest::withinBounds<double>(res.command, config.input_lower, config.input_upper) ||
        !plantest::planWithinBounds(res.planned_inputs, config.input_lower, config.input_upper)) {
      counts.fail(counts.out_of_bounds, at + ": input outside its bounds");
    }
    // The published plan is the model rolled from the fed state.
    {
      Eigen::VectorXd u(3 * kN);
      for (int i = 0; i < kN; ++i) u.segment<3>(3 * i) = res.planned_inputs.col(i);
      const Eigen::MatrixXd states = plantest::rollStates(res.smoothing.fed_state, u, kH);
      if ((states - Eigen::MatrixXd(res.predicted_states)).cwiseAbs().maxCoeff() > 1e-9) {
        counts.fail(counts.inconsistent_plan, at + ": predicted states are not the rolled plan");
      }
    }
    // The plan's clearance against the spheres, recomputed: per step, the
    // chord of the positions relative to the moving centre at its closest,
    // less ‖u‖h²/8 (continuous clearance: obstacles.hpp); and a clean plan's
    // path sampled densely, which must keep r itself.
    double least = std::numeric_limits<double>::infinity();
    for (int i = 1; i <= kN; ++i) {
      const Vector6 before =
          i == 1 ? Vector6(res.smoothing.fed_state) : Vector6(res.predicted_states.col(i - 2));
      const Vector3 u = res.planned_inputs.col(i - 1);
      for (const auto& o : obstacles) {
        const auto centreAt = [&](double t) -> Vector3 { return o.centre + t * o.velocity; };
        const Vector3 end = res.predicted_states.col(i - 1).head<3>();
        const double d = (end - centreAt(i * kH)).norm();
        const Vector3 a = before.head<3>() - centreAt((i - 1) * kH);
        const Vector3 b = end - centreAt(i * kH);
        const double t = (b - a).squaredNorm() > 0.0
                             ? std::clamp(-a.dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0)
                             : 0.0;
        const double bound = (a + t * (b - a)).norm() - u.norm() * kH * kH / 8.0;
        least = std::min(least, (config.continuous_clearance ? bound : d) - o.radius);
        if (mpc::succeeded(status) && d < o.radius - 1e-6) {
          std::ostringstream msg;
          msg << at << ": clean plan sample " << i << " at distance " << d << " < r " << o.radius;
          counts.fail(counts.clean_intrusions, msg.str());
        }
        if (mpc::succeeded(status) && config.continuous_clearance) {
          for (int j = 1; j < 20; ++j) {
            const double tau = kH * j / 20.0;
            const Vector3 p = before.head<3>() + tau * before.tail<3>() + 0.5 * tau * tau * u;
            const double dp = (p - centreAt((i - 1) * kH + tau)).norm();
            if (dp < o.radius - 1e-6) {
              std::ostringstream msg;
              msg << at << ": clean plan's path after sample " << i - 1 << " at distance " << dp
                  << " < r " << o.radius;
              counts.fail(counts.clean_intrusions, msg.str());
            }
          }
        }
      }
    }
    if (std::abs(least - res.min_clearance) > 1e-9) {
      counts.fail(counts.clearance_mismatch, at + ": result().min_clearance differs");
    }
    if (mpc::succeeded(status)) ++counts.clean_steps;
    // Every third QP answer, judged independently (long-double NNLS on the
    // active set at the published plan).
    if (res.fallback == mpc::Fallback::None && k % 3 == 0) {
      const plantest::StepKkt kkt = plantest::stepKkt(planner, 1e-8);
      ++counts.kkt_checked;
      if (kkt.primal > 1e-8 || kkt.stationarity > 1e-8) {
        std::ostringstream msg;
        msg << at << ": step QP fails the KKT check (primal " << kkt.primal << ", stationarity "
            << kkt.stationarity << ", " << kkt.active << " active)";
        counts.fail(counts.kkt_failures, msg.str());
      }
    }

    // Plant: the model plus an occasional kick.
    Vector3 kick = Vector3::Zero();
    if (plantest::uniform(rng, 0, 1) < 0.05 && harsh.kicks) {
      kick = plantest::randomVector(rng, 3, 3.0);
      last_kick = k;
    }
    const bool exact = mpc::succeeded(status) && kick.isZero(0.0) && res.smoothing.fed_state == x;
    x = plantest::integrate<double>(x, res.command + kick, kH);
    for (auto& o : obstacles) o.centre += kH * o.velocity;
    if (exact) ++counts.exact_clean_steps;
    for (const auto& o : obstacles) {
      const double d = (x.head<3>() - o.centre).norm();
      if (d < o.radius) {
        ++counts.collisions;
        ++counts.collisions_by_config[static_cast<std::size_t>(config_index)];
        if (k - last_kick <= 5) ++counts.collisions_after_kick;
        collided = true;
      }
      if (exact && d < o.radius - 1e-6) {
        std::ostringstream msg;
        msg << at << ": clean step from the true state ended " << o.radius - d
            << " m inside a sphere";
        counts.fail(counts.exact_clean_collisions, msg.str());
      }
    }
  }
  ++counts.runs;
  if (collided) ++counts.collision_runs;
}

Counts runBatch(int runs, unsigned first_seed, const Harshness& harsh) {
  // Planners are reused across runs through reset(); three configurations.
  mpc::PlannerConfig<double> aps_every, cps_every, aps_first;
  cps_every.smoothing = mpc::SmoothingMode::Continuous;
  aps_first.row_policy = mpc::ObstacleRowPolicy::FirstCollision;
  std::array<std::unique_ptr<Planner20>, 3> planners{std::make_unique<Planner20>(aps_every),
                                                     std::make_unique<Planner20>(cps_every),
                                                     std::make_unique<Planner20>(aps_first)};
  for (const auto& p : planners) REQUIRE(p->setupStatus() == mpc::PlannerSetupStatus::Success);
  Counts counts;
  for (int run = 0; run < runs; ++run) {
    const unsigned seed = first_seed + static_cast<unsigned>(run);
    runOnce(*planners[static_cast<std::size_t>(run % 3)], run % 3, seed, harsh, counts);
  }
  return counts;
}

std::string summary(const Counts& counts) {
  std::ostringstream statuses, fallbacks, out;
  for (const auto& [name, n] : counts.statuses) statuses << name << ": " << n << "; ";
  for (const auto& [name, n] : counts.fallback_kinds) fallbacks << name << ": " << n << "; ";
  out << counts.runs << " runs, " << counts.steps << " steps, " << counts.clean_steps
      << " clean; collisions (true state inside a sphere) " << counts.collisions << " steps in "
      << counts.collision_runs << " runs; starts inside " << counts.starts_inside << "; fallbacks "
      << counts.fallbacks << " {" << fallbacks.str() << "}; budget exhausted "
      << counts.budget_exhausted << "; moving obstacles " << counts.moving_obstacles
      << "; statuses {" << statuses.str() << "}; collision steps by config APS/every "
      << counts.collisions_by_config[0] << ", CPS/every " << counts.collisions_by_config[1]
      << ", APS/first " << counts.collisions_by_config[2] << "; within 5 steps of a kick "
      << counts.collisions_after_kick << "; clean steps planned from the true state without a "
      << "kick " << counts.exact_clean_steps;
  return out.str();
}

void checkCounts(const Counts& counts, int runs) {
  INFO("first failure: " << counts.first_failure);
  CHECK(counts.runs == runs);
  CHECK(counts.non_finite == 0);
  CHECK(counts.out_of_bounds == 0);
  CHECK(counts.inconsistent_plan == 0);
  CHECK(counts.clean_intrusions == 0);
  CHECK(counts.centre_mismatch == 0);
  CHECK(counts.clearance_mismatch == 0);
  CHECK(counts.exact_clean_collisions == 0);
  CHECK(counts.kkt_failures == 0);
  CHECK(counts.kkt_checked > counts.steps / 10);
  // Most steps must be clean: a planner that always fell back would pass the rest.
  CHECK(counts.clean_steps > counts.steps / 2);
}

}  // namespace

TEST_CASE("monte carlo: random obstacles, references, disturbances and noise",
          "[planner][monte-carlo]") {
  // The same 300 seeds in every build: even under ASan/UBSan this takes ~10 s.
  const int runs = 300;
  const Counts counts = runBatch(runs, 50000u, Harshness{});
  WARN("monte carlo (noise, kicks, moving obstacles): " << summary(counts));
  checkCounts(counts, runs);
  CHECK(counts.exact_clean_steps > 100);
}

TEST_CASE("monte carlo: static obstacles, no noise, no kicks", "[planner][monte-carlo]") {
  // Every collision here comes from a sphere that the vehicle cannot leave or
  // avoid any more when it is first seen (placed 0.5–5 s ahead on the path,
  // radius up to 0.5 m, |u| ≤ 1 m/s²): the count measures late detection only.
  const int runs = 150;
  const Counts counts = runBatch(runs, 70000u, Harshness{false, false, false});
  WARN("monte carlo (static, noiseless, no kicks): " << summary(counts));
  checkCounts(counts, runs);
  // Noiseless CPS steps and APS steps fed the measurement plan from the true state.
  CHECK(counts.exact_clean_steps > counts.clean_steps / 3);
}
