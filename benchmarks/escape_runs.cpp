// Seeded closed-loop runs built to stress the planner's fallbacks, flown in
// float and double at N = 10 and 20 on the point-mass model (the truth kept
// in double): a straight line, a circle or a lemniscate at 0.5–3 m/s, with
// 1–4 spheres across it of 0.1–3 m, or of 2–7 cm and 10–50 m, clustered,
// moving, with the vehicle starting inside one or at its centre; some runs
// 1 or 10 km from the origin, one in ten 600 steps long instead of 100.
// Prints one line per horizon and precision: fallback steps (previous plan
// or braking) and the runs with any, soft-row steps, steps that ran out of
// budget, the active-set changes of all steps, steps that began inside a
// sphere, runs that entered a sphere from outside (checked at 8 points a
// step) and runs that end inside, and the steps whose command was not
// finite or not within the bounds. Exits with 1 if there was any such step.
//
//   escape_runs [FIRST_SEED] [COUNT]     (default 0 400)
#include <mpc/model.hpp>
#include <mpc/planner.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

namespace {

struct Sphere {
  std::array<double, 3> centre{};
  std::array<double, 3> velocity{};
  double radius = 0;
};

struct Scenario {
  int path = 0;  // 0 line, 1 circle, 2 lemniscate
  int steps = 100;
  double speed = 1, circle_radius = 1, lemniscate_size = 1, offset = 0;
  std::vector<Sphere> spheres;

  std::array<double, 3> reference(double t) const {
    std::array<double, 3> y{};
    if (path == 0) {
      y = {speed * t, 0, 1};
    } else if (path == 1) {
      const double w = speed / circle_radius;
      y = {circle_radius * std::cos(w * t), circle_radius * std::sin(w * t), 1};
    } else {
      const double a = lemniscate_size;
      const double theta = speed / a * t;
      const double d = 1 + std::sin(theta) * std::sin(theta);
      y = {a * std::cos(theta) / d, a * std::sin(theta) * std::cos(theta) / d,
           1 + 0.3 * std::sin(0.5 * theta)};
    }
    return {y[0] + offset, y[1] - offset, y[2] + 0.1 * offset};
  }

  // Distance to the nearest sphere's surface at time t (negative inside).
  double clearance(const double* p, double t) const {
    double least = 1e300;
    for (const Sphere& s : spheres) {
      double squared = 0;
      for (std::size_t i = 0; i < 3; ++i) {
        const double d = p[i] - (s.centre[i] + s.velocity[i] * t);
        squared += d * d;
      }
      least = std::min(least, std::sqrt(squared) - s.radius);
    }
    return least;
  }
};

Scenario makeScenario(int seed) {
  std::mt19937_64 random(static_cast<unsigned long long>(seed) * 7919ULL + 13);
  std::uniform_real_distribution<double> unit(0, 1);
  Scenario s;
  s.path = seed % 3;
  s.speed = 0.5 + 2.5 * unit(random);
  s.circle_radius = 3 + 10 * unit(random);
  s.lemniscate_size = 4 + 10 * unit(random);
  s.steps = seed % 10 == 7 ? 600 : 100;
  const int far = (seed / 3) % 8;
  s.offset = far == 5 ? 1e4 : (far == 6 ? 1e3 : 0);
  const std::array<double, 3> start = s.reference(0);
  const int count = 1 + static_cast<int>(unit(random) * 4);
  // 0 across the path, 1 clustered, 2 moving, 3 the start inside,
  // 4 tiny or huge, 5 the start at a centre.
  const int kind = static_cast<int>(unit(random) * 6);
  for (int k = 0; k < count; ++k) {
    Sphere o;
    const double t = 1.5 + unit(random) * std::min(30.0, s.steps * 0.2 - 2);
    const std::array<double, 3> at = s.reference(t);
    const std::array<double, 3> next = s.reference(t + 0.01);
    double r = std::exp(std::log(0.1) + unit(random) * std::log(30.0));
    if (kind == 4) r = unit(random) < 0.5 ? 0.02 + 0.05 * unit(random) : 10 + 40 * unit(random);
    const double across = (2 * unit(random) - 1) * r;
    const double dx = next[0] - at[0], dy = next[1] - at[1];
    const double length = std::hypot(dx, dy) + 1e-12;
    o.centre = {at[0] - dy / length * across, at[1] + dx / length * across,
                at[2] + (unit(random) - 0.5) * r};
    if (kind == 1 && k > 0) {
      const Sphere& first = s.spheres[0];
      for (std::size_t i = 0; i < 3; ++i) {
        o.centre[i] = first.centre[i] + (unit(random) - 0.5) * 1.2 * (first.radius + r);
      }
    }
    if (kind == 2) {
      for (std::size_t i = 0; i < 2; ++i) {
        o.velocity[i] = (unit(random) - 0.5) * 3;
        o.centre[i] -= o.velocity[i] * t;
      }
    }
    if ((kind == 3 || kind == 5) && k == 0) {
      r = 0.3 + unit(random);
      for (std::size_t i = 0; i < 3; ++i) {
        o.centre[i] = start[i] + (kind == 5 ? 0 : (unit(random) - 0.5) * r);
      }
    }
    o.radius = r;
    s.spheres.push_back(o);
  }
  return s;
}

struct Tally {
  long fallback_steps = 0, fallback_runs = 0, soft_steps = 0, budget_steps = 0;
  long changes = 0, inside_steps = 0, entered_runs = 0, inside_at_end = 0, bad_commands = 0;
};

template <int N, typename Scalar>
void fly(const Scenario& sc, Tally& tally) {
  using Planner = mpc::Planner<N, Scalar>;
  auto planner = std::make_unique<Planner>();
  std::vector<mpc::Obstacle<Scalar>> obstacles;
  for (const Sphere& s : sc.spheres) {
    mpc::Obstacle<Scalar> o;
    o.centre << Scalar(s.centre[0]), Scalar(s.centre[1]), Scalar(s.centre[2]);
    o.velocity << Scalar(s.velocity[0]), Scalar(s.velocity[1]), Scalar(s.velocity[2]);
    o.radius = Scalar(s.radius);
    obstacles.push_back(o);
  }
  if (planner->setObstacles(obstacles) != mpc::PlannerSetupStatus::Success) {
    std::fprintf(stderr, "escape_runs: obstacles refused\n");
    std::exit(1);
  }
  const auto& config = planner->config();
  const double h = static_cast<double>(config.sampling_time);
  std::array<double, 6> x{};  // the truth
  const std::array<double, 3> y0 = sc.reference(0), y1 = sc.reference(0.01);
  for (std::size_t i = 0; i < 3; ++i) {
    x[i] = y0[i];
    x[3 + i] = (y1[i] - y0[i]) / 0.01;
  }
  const bool started_outside = sc.clearance(x.data(), 0) >= 0;
  bool entered = false;
  long fallbacks = 0;
  for (int k = 0; k < sc.steps; ++k) {
    Eigen::Matrix<Scalar, 3, N> reference;
    for (int j = 0; j < N; ++j) {
      const std::array<double, 3> y = sc.reference((k + j + 1) * h);
      reference.col(j) << Scalar(y[0]), Scalar(y[1]), Scalar(y[2]);
    }
    mpc::State<Scalar> state;
    for (std::size_t i = 0; i < 6; ++i) state(Eigen::Index(i)) = Scalar(x[i]);
    tally.inside_steps += sc.clearance(x.data(), k * h) < 0;
    const mpc::PlannerStatus status = planner->step(state, reference);
    const auto& result = planner->result();
    std::array<double, 3> u{};
    bool bad = false;
    for (std::size_t i = 0; i < 3; ++i) {
      const auto a = Eigen::Index(i);
      const Scalar c = result.command(a);
      bad = bad || !(c >= config.input_lower(a) && c <= config.input_upper(a));
      u[i] = std::isfinite(double(c)) ? double(c) : 0.0;
    }
    tally.bad_commands += bad;
    fallbacks +=
        result.fallback == mpc::Fallback::PreviousPlan || result.fallback == mpc::Fallback::Braking;
    tally.soft_steps += result.fallback == mpc::Fallback::SoftRows;
    tally.budget_steps += status == mpc::PlannerStatus::BudgetExhausted;
    tally.changes += result.active_set_changes;
    for (int sub = 1; sub <= 8; ++sub) {
      const double tau = h * sub / 8;
      std::array<double, 3> p{};
      for (std::size_t i = 0; i < 3; ++i) p[i] = x[i] + x[3 + i] * tau + 0.5 * u[i] * tau * tau;
      entered = entered || (started_outside && sc.clearance(p.data(), k * h + tau) < 0);
    }
    for (std::size_t i = 0; i < 3; ++i) {
      x[i] += x[3 + i] * h + 0.5 * u[i] * h * h;
      x[3 + i] += u[i] * h;
    }
  }
  tally.fallback_steps += fallbacks;
  tally.fallback_runs += fallbacks > 0;
  tally.entered_runs += entered;
  tally.inside_at_end += sc.clearance(x.data(), sc.steps * h) < 0;
}

template <int N, typename Scalar>
long report(int first, int count) {
  Tally tally;
  for (int seed = first; seed < first + count; ++seed) fly<N, Scalar>(makeScenario(seed), tally);
  std::printf(
      "escape_runs: N=%d scalar=%s runs=%d fallback_steps=%ld fallback_runs=%ld soft_steps=%ld "
      "budget_steps=%ld changes=%ld inside_steps=%ld entered_runs=%ld inside_at_end=%ld "
      "bad_commands=%ld\n",
      N, sizeof(Scalar) == 4 ? "float" : "double", count, tally.fallback_steps, tally.fallback_runs,
      tally.soft_steps, tally.budget_steps, tally.changes, tally.inside_steps, tally.entered_runs,
      tally.inside_at_end, tally.bad_commands);
  std::fflush(stdout);
  return tally.bad_commands;
}

}  // namespace

int main(int argc, char** argv) {
  const int first = argc > 1 ? std::atoi(argv[1]) : 0;
  const int count = argc > 2 ? std::atoi(argv[2]) : 400;
  const long bad = report<10, float>(first, count) + report<10, double>(first, count) +
                   report<20, float>(first, count) + report<20, double>(first, count);
  return bad == 0 ? 0 : 1;
}
