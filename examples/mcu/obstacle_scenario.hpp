// The paper's "obstacle" run (src/scenario.cpp, src/scenario_run.hpp) as a
// small self-contained closed loop, templated on Scalar: no heap, no
// containers, no I/O. The MCU image (main.cpp) and the host trace generator
// (host/obstacle_trace.cpp) both drive the planner through this class, so the
// two run the same float code and their commands can be compared step by step.
//
//   reference  the lemniscate (c = 1 m, 20 s per loop, z = 0.75 m), sampled
//              at (k+1)h … (k+N)h: mpc::Lemniscate's formula, with the sine
//              and cosine below instead of libm's (see Lemniscate)
//   obstacle   one sphere, centre (0, 0, 0.75), radius 0.25 m
//   start      (0, 0, 0.2) at rest; h = 0.2 s; 100 steps
//   plant      the planner's own point-mass model (mpc::stepModel), plus any
//              kick, an extra acceleration held for one period
//   planner    the paper's defaults: APS, every-collision rows
//
// src/scenario.cpp gives the obstacle run no kicks; `kicks` is where its
// disturbed relatives (aps-vs-cps, full) would list theirs.
//
// The comparison is exact only if both sides do the same float operations:
// compile both with -ffp-contract=off (no fused multiply-adds) and the host
// with EIGEN_DONT_VECTORIZE (Eigen's scalar paths, as on a Cortex-M).
#pragma once

#include <mpc/model.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include <Eigen/Core>

#include <array>
#include <cmath>

namespace mcu {

/// sin x and cos x from + − × alone (|x| < 1000): newlib's and glibc's
/// sinf/cosf differ in the last bit for some of the run's arguments, and one
/// such bit can decide a step's status (README.md). Reduction by π/2 in
/// three parts (the first two short enough that q·part is exact), then
/// Taylor polynomials on |r| ≤ π/4, good to about one float ulp.
template <typename Scalar>
void sinCos(Scalar x, Scalar& sine, Scalar& cosine) {
  const Scalar two_over_pi = Scalar(0x1.45f306p-1);
  const Scalar half_pi_1 = Scalar(0x1.92p+0);
  const Scalar half_pi_2 = Scalar(0x1.fb4p-12);
  const Scalar half_pi_3 = Scalar(0x1.4442d2p-24);
  const Scalar scaled = x * two_over_pi;
  const int q = static_cast<int>(scaled + (scaled < Scalar(0) ? Scalar(-0.5) : Scalar(0.5)));
  const Scalar qs = static_cast<Scalar>(q);
  const Scalar r = ((x - qs * half_pi_1) - qs * half_pi_2) - qs * half_pi_3;
  const Scalar r2 = r * r;
  const Scalar s =
      r + r * r2 *
              (Scalar(-1.0 / 6) +
               r2 * (Scalar(1.0 / 120) + r2 * (Scalar(-1.0 / 5040) + r2 * Scalar(1.0 / 362880))));
  const Scalar c =
      Scalar(1) +
      r2 * (Scalar(-0.5) + r2 * (Scalar(1.0 / 24) +
                                 r2 * (Scalar(-1.0 / 720) +
                                       r2 * (Scalar(1.0 / 40320) + r2 * Scalar(-1.0 / 3628800)))));
  // clang-format off
  switch (q & 3) {
    case 0: sine = s; cosine = c; break;
    case 1: sine = c; cosine = -s; break;
    case 2: sine = -s; cosine = -c; break;
    default: sine = -c; cosine = s; break;
  }
  // clang-format on
}

/// mpc::Lemniscate (include/mpc/trajectory.hpp) with sinCos: the same
/// formula, the same operations in the same order, other sine and cosine.
template <typename Scalar>
struct Lemniscate {
  mpc::Lemniscate<Scalar> shape{};  ///< c, period, height, centre

  mpc::Position<Scalar> operator()(Scalar t) const {
    constexpr Scalar two_pi = Scalar(6.283185307179586476925);
    const Scalar s = two_pi * t / shape.period;
    Scalar sin_s, cos_s;
    sinCos(s, sin_s, cos_s);
    const Scalar scale = shape.focus_distance * std::sqrt(Scalar(2)) / (Scalar(1) + sin_s * sin_s);
    return shape.centre + mpc::Position<Scalar>(scale * cos_s, scale * sin_s * cos_s, shape.height);
  }
};

/// An extra plant acceleration (m/s², world frame) over the period of `step`.
template <typename Scalar>
struct Kick {
  int step;
  Scalar x, y, z;
};

template <typename Scalar, int N>
class ObstacleScenario {
 public:
  using PlannerType = mpc::Planner<N, Scalar>;
  using Reference = Eigen::Matrix<Scalar, 3, N>;  ///< column j: desired position at (k+j+1)h
  using State = mpc::State<Scalar>;
  using Input = mpc::Input<Scalar>;

  static constexpr int steps = 100;
  static constexpr Scalar sampling_time = Scalar(0.2);
  static constexpr std::array<Kick<Scalar>, 0> kicks{};

  /// The planner configuration of the run: the library defaults with this h.
  static mpc::PlannerConfig<Scalar> config() {
    mpc::PlannerConfig<Scalar> c;
    c.sampling_time = sampling_time;
    c.smoothing = mpc::SmoothingMode::Asynchronous;
    c.row_policy = mpc::ObstacleRowPolicy::EveryCollision;
    return c;
  }

  static mpc::Obstacle<Scalar> obstacle() {
    mpc::Obstacle<Scalar> o;
    o.centre = mpc::Position<Scalar>(Scalar(0), Scalar(0), Scalar(0.75));
    o.radius = Scalar(0.25);
    return o;
  }

  ObstacleScenario() {
    state_ << Scalar(0), Scalar(0), Scalar(0.2), Scalar(0), Scalar(0), Scalar(0);
  }

  /// Gives a freshly built planner the obstacle; false if it refuses either.
  bool setUp(PlannerType& planner) const {
    const std::array<mpc::Obstacle<Scalar>, 1> obstacles{obstacle()};
    return planner.setupStatus() == mpc::PlannerSetupStatus::Success &&
           planner.setObstacles(obstacles) == mpc::PlannerSetupStatus::Success;
  }

  /// The plant state at step k (measured exactly: no noise in this run).
  const State& state() const { return state_; }

  /// The desired positions for the planner's horizon at step k.
  const Lemniscate<Scalar>& lemniscate() const { return lemniscate_; }

  void reference(int k, Reference& out) const {
    mpc::sampleHorizon(lemniscate_, Scalar(k) * sampling_time, sampling_time, out);
  }

  /// Applies `command` (and step k's kicks) for one period.
  void advance(int k, const Input& command) {
    Input u = command;
    for (const Kick<Scalar>& kick : kicks) {
      if (kick.step == k) u += Input(kick.x, kick.y, kick.z);
    }
    state_ = mpc::stepModel<Scalar>(state_, u, sampling_time);
  }

 private:
  Lemniscate<Scalar> lemniscate_{};
  State state_;
};

}  // namespace mcu
