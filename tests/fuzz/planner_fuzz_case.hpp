// One fuzz case of mpc::Planner: bytes decode into a scalar type (float or
// double), a horizon N ∈ {1, 3, 10}, a PlannerConfig with random and invalid
// values (NaN/Inf/negative/zero/huge weights, crossed bounds, tiny and huge
// sampling times, small work budgets, both row policies and smoothing modes),
// 0…5 obstacles (inside the vehicle, moving, overlapping, duplicated, huge,
// invalid) and 1…12 steps with ordinary, huge, NaN and Inf states and
// references, sometimes a reset(). After every step the planner's promises
// are checked (see checkStep); runPlannerCase() returns the first broken one
// or an empty string. Any byte string is a valid case.
#pragma once

#include <mpc/planner.hpp>

#include "fuzz/fuzz_bytes.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace plannerfuzz {

using fuzzing::Bytes;

/// A check named by `tag` is skipped when the environment variable
/// MPC_PLANNER_FUZZ_SKIP lists it (comma-separated), so that a long run can
/// look past a finding already known. Tags: nonfinite-plan.
inline bool skipped(const char* tag) {
  const char* list = std::getenv("MPC_PLANNER_FUZZ_SKIP");
  return list != nullptr && std::strstr(list, tag) != nullptr;
}

template <typename Scalar>
struct Limits {
  static constexpr bool is_float = std::is_same<Scalar, float>::value;
  static Scalar nan() { return std::numeric_limits<Scalar>::quiet_NaN(); }
  static Scalar inf() { return std::numeric_limits<Scalar>::infinity(); }
  /// 1e308 in double, 1e38 in float: finite, but any product overflows.
  static Scalar huge() { return Scalar(is_float ? 1e38 : 1e308); }
  /// 2^600 in double, 2^70 in float: far beyond any squared norm.
  static Scalar far() { return Scalar(is_float ? std::ldexp(1.0, 70) : std::ldexp(1.0, 600)); }
  static Scalar tiny() { return Scalar(is_float ? 1e-38 : 1e-300); }
  static int maxExp() { return is_float ? 37 : 307; }
};

/// A config value: mostly the default, else a special or random one.
template <typename Scalar>
Scalar mutate(Bytes& in, Scalar def) {
  using L = Limits<Scalar>;
  switch (in.below(16)) {
    case 0: return Scalar(0);
    case 1: return L::nan();
    case 2: return L::inf();
    case 3: return -L::inf();
    case 4: return -def;
    case 5: return L::huge();
    case 6: return L::tiny();
    case 7: {
      const int e = in.below(2 * L::maxExp() + 1) - L::maxExp();
      return Scalar(std::abs(in.unit()) * std::pow(10.0, e));
    }
    case 8: return Scalar(double(def) * std::pow(10.0, in.below(13) - 6));
    default: return Scalar(double(def) * (1.0 + 0.9 * in.unit()));
  }
}

/// A vector entry of a state or a reference.
template <typename Scalar>
Scalar special(Bytes& in) {
  using L = Limits<Scalar>;
  switch (in.below(8)) {
    case 0: return L::nan();
    case 1: return in.byte() & 1u ? L::inf() : -L::inf();
    case 2: return in.byte() & 1u ? L::huge() : -L::huge();
    case 3: return in.byte() & 1u ? L::far() : -L::far();
    case 4: {
      const int e = in.below(2 * L::maxExp() + 1) - L::maxExp();
      return Scalar(in.unit() * std::pow(10.0, e));
    }
    default: return Scalar(1e3 * in.unit());
  }
}

template <typename Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;

template <typename Scalar>
mpc::PlannerConfig<Scalar> decodeConfig(Bytes& in) {
  using L = Limits<Scalar>;
  mpc::PlannerConfig<Scalar> c;
  const unsigned flags = in.byte();
  c.row_policy =
      flags & 1u ? mpc::ObstacleRowPolicy::FirstCollision : mpc::ObstacleRowPolicy::EveryCollision;
  c.smoothing = flags & 2u ? mpc::SmoothingMode::Continuous : mpc::SmoothingMode::Asynchronous;
  c.aps_measured_near_obstacles = (flags & 4u) == 0;
  if (flags & 64u) {  // the paper's row rules
    c.rows_at_first_step = false;
    c.extrapolate_last_sample = false;
    c.infeasible_rows = mpc::InfeasibleRows::Drop;
  }
  switch ((flags >> 3) % 8) {  // sampling time: tiny, huge, ordinary, invalid
    case 0: c.sampling_time = L::tiny(); break;
    case 1: c.sampling_time = Scalar(1e-9); break;
    case 2: c.sampling_time = Scalar(L::is_float ? 1e15 : 1e100); break;
    case 3: c.sampling_time = Scalar(1e3); break;
    case 4: c.sampling_time = Scalar(5); break;
    case 5: c.sampling_time = mutate(in, c.sampling_time); break;
    default: break;
  }
  // A few other fields, each mutated (most mutations stay valid).
  const int mutations = (flags >> 6) == 0 ? 0 : in.below(1 + 2 * static_cast<int>(flags >> 6));
  for (int k = 0; k < mutations; ++k) {
    const int field = in.below(17);
    const int a = field % 3;
    // clang-format off
    switch (field) {
      case 0: case 1: case 2: c.tracking_weight(a) = mutate(in, c.tracking_weight(a)); break;
      case 3: case 4: case 5: c.input_weight(a) = mutate(in, c.input_weight(a)); break;
      case 6: case 7: case 8:
        c.input_change_weight(a) = mutate(in, c.input_change_weight(a));
        break;
      case 9: c.activation_margin = mutate(in, c.activation_margin); break;
      case 10: c.aps_threshold = mutate(in, c.aps_threshold); break;
      case 11: c.slack_penalty = mutate(in, c.slack_penalty); break;
      case 12: c.slack_weight = mutate(in, c.slack_weight); break;
      case 13: c.braking_time = mutate(in, c.braking_time); break;
      case 14: c.qp.primal_tolerance = mutate(in, c.qp.primal_tolerance); break;
      case 15: c.qp.dual_tolerance = mutate(in, c.qp.dual_tolerance); break;
      default: c.qp.pivot_tolerance = mutate(in, c.qp.pivot_tolerance); break;
    }
    // clang-format on
  }
  // Bounds, per axis.
  const unsigned bounds = in.byte();
  if (bounds & 1u) {
    for (int a = 0; a < 3; ++a) {
      const double lo = -0.1 - 3.0 * std::abs(in.unit());
      const double hi = 0.1 + 3.0 * std::abs(in.unit());
      // clang-format off
      switch (in.below(12)) {
        case 0: c.input_lower(a) = Scalar(hi); c.input_upper(a) = Scalar(lo); break;  // crossed
        case 1: c.input_lower(a) = c.input_upper(a) = Scalar(lo); break;             // equal
        case 2: c.input_lower(a) = Scalar(0.5); c.input_upper(a) = Scalar(hi + 0.5); break;  // 0 ∉
        case 3: c.input_lower(a) = Scalar(lo - 0.5); c.input_upper(a) = Scalar(-0.5); break;
        case 4:  // huge: a wide box, or both pinned at a huge value
          c.input_upper(a) = L::huge();
          c.input_lower(a) = in.byte() & 1u ? L::huge() : -L::huge();
          break;
        case 5: c.input_lower(a) = L::nan(); break;
        case 6: c.input_upper(a) = L::inf(); break;
        case 7: c.input_lower(a) = Scalar(0); c.input_upper(a) = Scalar(0); break;
        default: c.input_lower(a) = Scalar(lo); c.input_upper(a) = Scalar(hi); break;
      }
      // clang-format on
    }
  }
  // Work.
  const unsigned work = in.byte();
  c.active_set_budget = work & 1u ? in.below(51) : 0;
  c.qp.max_iterations = work & 2u ? in.below(21) : 0;
  if (work & 4u) c.max_refinements = in.below(6);
  if (work & 8u) c.max_plan_reuse = in.below(7);
  if (work & 16u) c.qp.max_rebuilds = in.below(4);
  if (work & 32u) c.qp.refinement_steps = in.below(4);
  if ((work & 0xC0u) == 0xC0u) {  // a negative count: refused
    switch (in.below(5)) {
      case 0: c.active_set_budget = -1; break;
      case 1: c.qp.max_iterations = -1; break;
      case 2: c.max_refinements = -1; break;
      case 3: c.max_plan_reuse = -1; break;
      default: c.qp.refinement_steps = -1; break;
    }
  }
  return c;
}

template <typename Scalar>
mpc::Obstacle<Scalar> decodeObstacle(Bytes& in, const Vec3<Scalar>& base,
                                     const std::vector<mpc::Obstacle<Scalar>>& before) {
  using L = Limits<Scalar>;
  mpc::Obstacle<Scalar> o;
  const unsigned kind = in.byte();
  // Radius.
  switch ((kind >> 4) % 16) {
    case 0: o.radius = L::far(); break;
    case 1: o.radius = Scalar(0); break;
    case 2: o.radius = Scalar(-0.5); break;
    case 3: o.radius = L::nan(); break;
    case 4: o.radius = L::inf(); break;
    case 5: o.radius = L::tiny(); break;
    case 6: o.radius = Scalar(1e3 * (1.0 + in.unit())); break;
    default: o.radius = Scalar(0.1 + 1.5 * (1.0 + in.unit())); break;
  }
  // Centre.
  Vec3<Scalar> offset(Scalar(in.unit()), Scalar(in.unit()), Scalar(in.unit()));
  switch (kind % 10) {
    case 0: o.centre = base + Scalar(0.5) * o.radius * offset; break;  // the vehicle inside
    case 1: o.centre = base + Scalar(4) * offset; break;
    case 2:
      o.centre = base + Vec3<Scalar>(Scalar(2.5 + 2 * offset(0)), Scalar(0.3) * offset(1),
                                     Scalar(0.3) * offset(2));
      break;  // ahead on the path
    case 3:
      if (!before.empty()) return before.back();  // duplicated
      o.centre = base + offset;
      break;
    case 4:  // overlapping the previous one
      o.centre = (before.empty() ? base : before.back().centre) + Scalar(0.5) * offset;
      break;
    case 5:
      for (int a = 0; a < 3; ++a) o.centre(a) = offset(a) < 0 ? -L::far() : L::far();
      break;
    case 6:
      o.centre = base;
      o.centre(in.below(3)) = L::nan();
      break;
    case 7:
      for (int a = 0; a < 3; ++a) o.centre(a) = special<Scalar>(in);
      break;
    default: o.centre = base + Vec3<Scalar>(Scalar(3), Scalar(0), Scalar(0)) + offset; break;
  }
  // Velocity.
  switch (in.below(8)) {
    case 0:
      o.velocity = Vec3<Scalar>(Scalar(in.unit()), Scalar(in.unit()), Scalar(in.unit()));
      break;
    case 1: o.velocity = Vec3<Scalar>(Scalar(-2), Scalar(0), Scalar(0)); break;
    case 2: o.velocity(in.below(3)) = in.byte() & 1u ? L::far() : L::huge(); break;
    case 3: o.velocity(in.below(3)) = L::nan(); break;
    default: break;
  }
  return o;
}

template <typename Derived>
std::string vecString(const Eigen::MatrixBase<Derived>& v) {
  std::ostringstream s;
  s.precision(9);
  s << "(";
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? ", " : "") << double(v(i));
  s << ")";
  return s.str();
}

template <typename Scalar>
std::string describe(const mpc::PlannerConfig<Scalar>& c) {
  std::ostringstream s;
  s.precision(9);
  s << "h=" << double(c.sampling_time) << " Q=" << vecString(c.tracking_weight)
    << " R=" << vecString(c.input_weight) << " S=" << vecString(c.input_change_weight)
    << " lower=" << vecString(c.input_lower) << " upper=" << vecString(c.input_upper)
    << " policy=" << mpc::toString(c.row_policy) << " smoothing=" << mpc::toString(c.smoothing)
    << " aps_near=" << c.aps_measured_near_obstacles << " margin=" << double(c.activation_margin)
    << " first_rows=" << c.rows_at_first_step << " last_row=" << c.extrapolate_last_sample
    << " infeasible=" << mpc::toString(c.infeasible_rows) << " aps=" << double(c.aps_threshold)
    << " slack=" << double(c.slack_penalty) << "/" << double(c.slack_weight)
    << " braking=" << double(c.braking_time) << " refinements=" << c.max_refinements
    << " reuse=" << c.max_plan_reuse << " budget=" << c.active_set_budget
    << " qp.max_iterations=" << c.qp.max_iterations << " qp.max_rebuilds=" << c.qp.max_rebuilds
    << " qp.refinement_steps=" << c.qp.refinement_steps;
  return s.str();
}

template <typename Scalar>
std::string describe(const std::vector<mpc::Obstacle<Scalar>>& obstacles) {
  std::ostringstream s;
  s.precision(9);
  for (const auto& o : obstacles) {
    s << " {c=" << vecString(o.centre) << " v=" << vecString(o.velocity)
      << " r=" << double(o.radius) << "}";
  }
  return s.str();
}

// clang-format off
inline bool knownStatus(mpc::PlannerStatus s) {
  using S = mpc::PlannerStatus;
  switch (s) {
    case S::Success: case S::RefinementBudgetExhausted: case S::RowCapacityExceeded:
    case S::ObstaclesSoftened: case S::ObstacleRowsDropped: case S::InsideObstacle:
    case S::PreviousPlanUsed: case S::Braking: case S::BudgetExhausted: case S::InvalidState:
    case S::InvalidReference: case S::InvalidTime: case S::InvalidConfig:
      return true;
    default: return false;  // NotRun never comes from step()
  }
}
// clang-format on

/// The fallbacks a status allows (planner_status.hpp's documentation).
// clang-format off
inline bool fallbackMatches(mpc::PlannerStatus s, mpc::Fallback f) {
  using S = mpc::PlannerStatus;
  using F = mpc::Fallback;
  switch (s) {
    case S::Success: case S::RefinementBudgetExhausted: case S::RowCapacityExceeded:
      return f == F::None;
    case S::ObstaclesSoftened: return f == F::SoftRows;
    case S::InsideObstacle: return f == F::SoftRows || f == F::None || f == F::DroppedRows;
    case S::ObstacleRowsDropped: return f == F::DroppedRows;
    case S::PreviousPlanUsed: return f == F::PreviousPlan;
    case S::BudgetExhausted: return f == F::PreviousPlan || f == F::Braking;
    case S::Braking: case S::InvalidState: case S::InvalidReference: case S::InvalidTime:
    case S::InvalidConfig:
      return f == F::Braking;
    default: return false;
  }
}
// clang-format on

template <int N, typename Scalar>
std::string runTyped(Bytes& in) {
  using L = Limits<Scalar>;
  using P = mpc::Planner<N, Scalar>;
  using State = typename P::StateVector;
  using Ob = mpc::Obstacle<Scalar>;
  using Dyn = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  const mpc::PlannerConfig<Scalar> config = decodeConfig<Scalar>(in);
  P planner(config);
  const bool accepted = planner.setupStatus() == mpc::PlannerSetupStatus::Success;
  const Scalar h = config.sampling_time;
  const int budget = config.active_set_budget > 0 ? config.active_set_budget : 10 * (3 * N + 1);

  const Vec3<Scalar> base(Scalar(2 * in.unit()), Scalar(2 * in.unit()), Scalar(1 + in.unit()));
  const Vec3<Scalar> goal = base + Vec3<Scalar>(Scalar(5), Scalar(in.unit()), Scalar(in.unit()));

  std::vector<Ob> obstacles;  // the set the planner holds, placed at each step's time below
  std::vector<Ob> wanted;
  const int count = in.below(6);
  for (int i = 0; i < count; ++i) wanted.push_back(decodeObstacle<Scalar>(in, base, wanted));
  bool all_valid = true;
  for (const Ob& o : wanted) all_valid = all_valid && mpc::isValid(o);
  const mpc::PlannerSetupStatus set = planner.setObstacles(wanted);
  std::string context = std::string(L::is_float ? "float" : "double") + " N=" + std::to_string(N) +
                        " config{" + describe(config) + "} accepted=" + std::to_string(accepted) +
                        " configIssue=" + mpc::toString(planner.configIssue()) + " obstacles{" +
                        describe(wanted) + "} setObstacles=" + mpc::toString(set);
  if ((set == mpc::PlannerSetupStatus::Success) != all_valid) {
    return "setObstacles returned " + std::string(mpc::toString(set)) + " for a set that is " +
           (all_valid ? "valid" : "invalid") + "; " + context;
  }
  if (set == mpc::PlannerSetupStatus::Success) obstacles = wanted;
  if (planner.numObstacles() != static_cast<int>(obstacles.size())) {
    return "numObstacles() " + std::to_string(planner.numObstacles()) + " after setObstacles; " +
           context;
  }

  State state;
  state << base, Vec3<Scalar>::Zero();
  // The clock as documented: the first accepted step starts it (and stamps
  // the obstacles); the untimed step is h after the last.
  bool clock_started = false;
  Scalar clock = Scalar(0);
  Scalar stamp = Scalar(0);
  const int steps = 1 + in.below(12);
  std::ostringstream history;
  history.precision(9);
  for (int k = 0; k < steps; ++k) {
    const unsigned op = in.byte();
    // The measured state: the plan's next state plus a disturbance, or wild.
    const unsigned state_kind = (op >> 3) & 15u;
    if (k > 0 && state_kind < 8) {
      const auto next = planner.result().predicted_states.col(0);
      if (next.allFinite()) state = next;
      if (state_kind < 2) {
        for (int a = 0; a < 6; ++a) state(a) += Scalar(0.3 * in.unit());
      }
    } else if (state_kind < 10) {
      state << base, Vec3<Scalar>::Zero();
      for (int a = 0; a < 6; ++a) state(a) += Scalar(2 * in.unit());
    } else if (state_kind < 14) {
      state(in.below(6)) = special<Scalar>(in);
    } else {
      for (int a = 0; a < 6; ++a) state(a) = special<Scalar>(in);
    }
    if ((op & 7u) == 0) {  // after reading the last plan: reset() forgets it
      planner.reset();
      history << " [reset]";
    }
    // The reference: 3×N, a stacked 3N vector, or the wrong size.
    const unsigned ref_kind = in.byte();
    Dyn ref(3, N);
    const Vec3<Scalar> from =
        state.template head<3>().allFinite() ? Vec3<Scalar>(state.template head<3>()) : base;
    for (int j = 0; j < N; ++j) {
      switch (ref_kind % 8) {
        case 0: ref.col(j) = goal; break;
        case 1: ref.col(j) = from + (Scalar(j + 1) / Scalar(N)) * (goal - from); break;
        default: {
          const Scalar t = Scalar(j + 1) * (std::isfinite(double(h)) ? h : Scalar(0.2));
          ref.col(j) = from + Vec3<Scalar>(std::min(t, Scalar(5)), Scalar(0), Scalar(0));
        }
      }
    }
    if ((ref_kind >> 3) % 4 == 0) ref(in.below(3), in.below(N)) = special<Scalar>(in);
    if ((ref_kind >> 3) % 8 == 1) {
      for (int j = 0; j < N; ++j) {
        for (int a = 0; a < 3; ++a) ref(a, j) = special<Scalar>(in);
      }
    }
    bool right_size = true;
    const unsigned shape = ref_kind >> 6;
    if (shape == 1) {
      Dyn stacked = Eigen::Map<Dyn>(ref.data(), 3 * N, 1);
      ref = stacked;
    } else if (shape == 2 && (in.byte() & 3u) == 0) {
      ref.conservativeResize(3, N + 1);
      ref.col(N) = goal;
      right_size = false;
    }

    // Timed steps: later by a fraction or a multiple of h, beyond the
    // horizon, or refused (the same time, earlier, NaN).
    const bool timed = (op & 128u) != 0;
    const Scalar step_h = std::isfinite(double(h)) && h > Scalar(0) ? h : Scalar(0.2);
    Scalar when = clock_started ? clock + h : Scalar(0);
    if (timed) {
      const unsigned time_kind = in.byte();
      switch (time_kind % 8) {
        case 0: when = clock; break;
        case 1: when = clock - step_h; break;
        case 2: when = L::nan(); break;
        case 3: when = clock + Scalar(N + 2) * step_h; break;
        case 4: when = clock + Scalar(0.2) * step_h; break;
        case 5: when = clock + Scalar(3) * step_h; break;
        default: when = clock + step_h * Scalar(1.2 + 0.4 * in.unit()); break;
      }
    }
    const bool time_refused = !(when == when) || (clock_started && !(when > clock));
    const mpc::PlannerStatus status =
        timed ? planner.step(when, state, ref) : planner.step(state, ref);
    const auto& r = planner.result();
    const bool clock_moved =
        status != mpc::PlannerStatus::InvalidConfig && status != mpc::PlannerStatus::InvalidTime;
    if (clock_moved) {
      if (!clock_started) stamp = when;
      clock_started = true;
      clock = when;
    }
    history << " step" << k << "{x=" << vecString(state) << " ref0=" << vecString(ref.col(0))
            << " refshape=" << ref.rows() << "x" << ref.cols() << " t=" << double(when)
            << (timed ? " timed" : "") << " -> " << mpc::toString(r.status) << "/"
            << mpc::toString(r.fallback) << " hard=" << mpc::toString(r.hard_qp)
            << " soft=" << mpc::toString(r.soft_qp) << " rows=" << r.num_rows
            << " solves=" << r.qp_solves << " changes=" << r.active_set_changes
            << " min_clearance=" << double(r.min_clearance) << " u=" << vecString(r.command)
            << " fed=" << vecString(r.smoothing.fed_state) << "}";
    if (std::getenv("MPC_PLANNER_FUZZ_TRACE") != nullptr) {  // coverage of the decoder
      std::fprintf(stderr, "trace: %s N=%d accepted=%d obstacles=%d status=%s rows=%d\n",
                   L::is_float ? "float" : "double", N, int(accepted), int(obstacles.size()),
                   mpc::toString(status), r.num_rows);
    }
    const auto fail = [&](const std::string& what) {
      return "step " + std::to_string(k) + ": " + what + "; " + context + ";" + history.str();
    };

    if (status != r.status) return fail("step() returned a status other than result().status");
    if (!knownStatus(status)) return fail("status is not one step() documents");
    if (!fallbackMatches(status, r.fallback)) {
      return fail("fallback " + std::string(mpc::toString(r.fallback)) + " with status " +
                  mpc::toString(status));
    }
    // Which refusal takes precedence.
    if (!accepted && status != mpc::PlannerStatus::InvalidConfig) {
      return fail("refused config but status is not InvalidConfig");
    }
    if (accepted && status == mpc::PlannerStatus::InvalidConfig) {
      return fail("accepted config but status InvalidConfig");
    }
    if (accepted && time_refused != (status == mpc::PlannerStatus::InvalidTime)) {
      return fail(time_refused ? "time not after the last step's but status is not InvalidTime"
                               : "InvalidTime for a later time");
    }
    if (accepted && clock_moved && planner.time() != when) {
      return fail("time() " + std::to_string(double(planner.time())) + " is not the step's");
    }
    if (accepted && !time_refused && !state.allFinite() &&
        status != mpc::PlannerStatus::InvalidState) {
      return fail("non-finite state but status is not InvalidState");
    }
    if (accepted && !time_refused && state.allFinite() && !right_size &&
        status != mpc::PlannerStatus::InvalidReference) {
      return fail("wrong-size reference but status is not InvalidReference");
    }
    if (accepted && !time_refused && state.allFinite() && right_size && !ref.allFinite() &&
        status != mpc::PlannerStatus::InvalidReference) {
      return fail("non-finite reference but status is not InvalidReference");
    }
    // The command and the plan.
    // Success: the last hard QP optimal (with no soft solve, or an exact
    // penalty that answered an earlier pass's hard solve), or, when that
    // solve with rows ended unverified (or at its iteration cap), its exact
    // penalty's optimum meeting every row.
    const bool unverified_hard =
        r.hard_qp == mpc::QpStatus::Inaccurate || r.hard_qp == mpc::QpStatus::NumericalError ||
        r.hard_qp == mpc::QpStatus::RebuildLimit || r.hard_qp == mpc::QpStatus::IterationLimit;
    const bool soft_none_or_met =
        r.soft_qp == mpc::QpStatus::NotRun || r.soft_qp == mpc::QpStatus::Optimal;
    if (status == mpc::PlannerStatus::Success &&
        !(r.hard_qp == mpc::QpStatus::Optimal && soft_none_or_met) &&
        !(unverified_hard && r.soft_qp == mpc::QpStatus::Optimal && r.num_rows > 0)) {
      return fail("success without an optimal hard QP or a met exact penalty");
    }
    if (!r.command.allFinite()) return fail("command not finite");
    if (!r.planned_inputs.allFinite()) return fail("planned_inputs not finite");
    if (!r.predicted_states.allFinite() && !skipped("nonfinite-plan"))
      return fail("predicted_states not finite");
    if (r.command != r.planned_inputs.col(0)) return fail("command differs from planned_inputs(0)");
    if (accepted) {
      for (int j = 0; j < N; ++j) {
        for (int a = 0; a < 3; ++a) {
          const Scalar u = r.planned_inputs(a, j);
          if (!(u >= config.input_lower(a) && u <= config.input_upper(a))) {
            return fail("planned input " + std::to_string(j) + " axis " + std::to_string(a) +
                        " = " + std::to_string(double(u)) + " outside the bounds");
          }
        }
      }
    }
    if (r.active_set_changes > budget) {
      return fail("active_set_changes " + std::to_string(r.active_set_changes) +
                  " above the budget " + std::to_string(budget));
    }
    // Per solve of the rows (the first and each refinement's) at most four:
    // the solve, its cold retry, the soft or exact-penalty solve and a
    // relaxed one; or, after an earlier relaxed answer (the rows already
    // soft, so no soft or penalty solve follows), a relaxed try first.
    const int refinements = std::max(config.max_refinements, 0);
    if (r.qp_solves > 4 * (1 + refinements)) {
      return fail("qp_solves " + std::to_string(r.qp_solves) + " above 4 * (1 + refinements)");
    }
    // A status in hard_qp or soft_qp is a solve that ran.
    const int reported =
        (r.hard_qp != mpc::QpStatus::NotRun) + (r.soft_qp != mpc::QpStatus::NotRun);
    if (r.qp_solves < reported) {
      return fail("hard_qp or soft_qp reports a solve that did not run (qp_solves " +
                  std::to_string(r.qp_solves) + ")");
    }
    // The clearance promise of a clean step.
    if (mpc::succeeded(status)) {
      Scalar largest = Scalar(1);
      for (const Ob& o : obstacles) largest = std::max(largest, o.radius);
      const long double tol =
          static_cast<long double>(mpc::detail::surfaceTolerancePerMetre<Scalar>()) * largest;
      if (!(static_cast<long double>(r.min_clearance) >= -tol)) {
        return fail("clean step with min_clearance " + std::to_string(double(r.min_clearance)) +
                    " below -" + std::to_string(double(tol)));
      }
      for (std::size_t o = 0; o < obstacles.size(); ++o) {
        for (int i = 1; i <= N; ++i) {
          const Vec3<Scalar> c =
              obstacles[o].centre + ((clock - stamp) + Scalar(i) * h) * obstacles[o].velocity;
          long double sq = 0;
          for (int a = 0; a < 3; ++a) {
            const long double d = static_cast<long double>(r.predicted_states(a, i - 1)) -
                                  static_cast<long double>(c(a));
            sq += d * d;
          }
          const long double gap = std::sqrt(sq) - static_cast<long double>(obstacles[o].radius);
          if (!(gap >= -tol)) {
            std::ostringstream s;
            s.precision(12);
            s << "clean step but sample " << i << " is " << double(-gap) << " inside obstacle " << o
              << " (tolerance " << double(tol) << ", min_clearance " << double(r.min_clearance)
              << ")";
            return fail(s.str());
          }
        }
      }
    }
  }
  return "";
}

inline std::string runPlannerCase(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  const unsigned head = in.byte();
  const bool use_float = (head & 1u) != 0;
  switch ((head >> 1) % 3) {
    case 0: return use_float ? runTyped<1, float>(in) : runTyped<1, double>(in);
    case 1: return use_float ? runTyped<3, float>(in) : runTyped<3, double>(in);
    default: return use_float ? runTyped<10, float>(in) : runTyped<10, double>(in);
  }
}

}  // namespace plannerfuzz
