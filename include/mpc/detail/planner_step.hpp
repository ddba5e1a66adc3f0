// Planner step (member definitions, included at the end of <mpc/planner.hpp>):
// the clock, the refusals, APS, the hard/soft/dropped solves of eq. 19 with
// their refinements, the fallbacks, and what the next step keeps.
#pragma once

#include <mpc/detail/receding_horizon.hpp>
#include <mpc/planner.hpp>
#include <mpc/qp/detail/vector_kernels.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc {

// The step's time against the last step's: elapsed whole stages and the
// rest. A multiple of h within the rounding of the two times counts as
// exact, so calls h apart read the previous plan at its samples. False, and
// nothing changed, for a time that is not finite or not later.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::advanceClock(Scalar time) {
  if (!std::isfinite(time)) return false;
  if (has_time_) {
    const Scalar elapsed = time - plan_time_;
    if (!(elapsed > Scalar(0))) return false;
    const Scalar h = config_.sampling_time;
    const Scalar ratio = elapsed / h;
    if (!(ratio <= Scalar(N))) {  // beyond the previous horizon: nothing left to read
      has_plan_ = false;
      smoother_.reset();
      elapsed_stages_ = N;
      elapsed_fraction_ = Scalar(0);
    } else {
      const Scalar nearest = std::round(ratio);
      const Scalar rounding =
          Scalar(4) * std::numeric_limits<Scalar>::epsilon() * std::max(std::abs(time), h) / h;
      const bool whole = std::abs(ratio - nearest) <= rounding;
      const Scalar stages = whole ? nearest : std::floor(ratio);
      elapsed_stages_ = static_cast<int>(stages);
      elapsed_fraction_ = whole ? Scalar(0) : std::max(Scalar(0), elapsed - stages * h);
    }
  }
  now_ = time;
  has_time_ = true;
  for (int o = 0; o < num_obstacles_; ++o) {
    auto& ob = obstacles_[static_cast<std::size_t>(o)];
    if (!ob.time) ob.time = now_;
  }
  return true;
}

// The previous plan's state `stages`·h + `fraction` after its start: its own
// samples, the model between them under the planned input, and beyond its
// last sample that sample moved at constant velocity.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
typename Planner<N, Scalar, MaxObstacles, MaxRows>::StateVector
Planner<N, Scalar, MaxObstacles, MaxRows>::planAt(int stages, Scalar fraction) const {
  const Scalar h = config_.sampling_time;
  if (stages >= N) {
    StateVector x = plan_states_.col(N - 1);
    x.template head<3>() += (Scalar(stages - N) * h + fraction) * x.template tail<3>();
    return x;
  }
  const StateVector x = stages == 0 ? plan_start_ : StateVector(plan_states_.col(stages - 1));
  if (!(fraction > Scalar(0))) return x;
  return stepModel<Scalar>(x, plan_inputs_.template segment<input_size>(input_size * stages),
                           fraction);
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
PlannerStatus Planner<N, Scalar, MaxObstacles, MaxRows>::stepLoaded(Scalar time,
                                                                    const StateVector& measured,
                                                                    bool reference_loaded) {
  result_.fallback = Fallback::None;
  result_.hard_qp = QpStatus::NotRun;
  result_.soft_qp = QpStatus::NotRun;
  result_.num_rows = 0;
  result_.qp_solves = 0;
  result_.active_set_changes = 0;
  result_.qp = QpInfo<Scalar>{};
  row_overflow_ = false;
  plan_clearance_.reset();
  remaining_ = budget_;

  // Refused inputs: brake from the best state we have, never plan from NaN.
  PlannerStatus refused = PlannerStatus::Success;
  if (config_issue_ != ConfigIssue::None) {
    refused = PlannerStatus::InvalidConfig;
  } else if (!advanceClock(time)) {
    refused = PlannerStatus::InvalidTime;
  } else if (!measured.allFinite()) {
    refused = PlannerStatus::InvalidState;
  } else if (!reference_loaded) {
    refused = PlannerStatus::InvalidReference;
  }

  // Near a sphere: within the activation distance, or one step's travel of it.
  bool inside = false;
  bool near = false;
  if (refused == PlannerStatus::Success) {
    const Scalar reach = config_.activation_margin +
                         detail::safeNorm(measured.template tail<3>()) * config_.sampling_time;
    for (int o = 0; o < num_obstacles_; ++o) {
      const auto& ob = obstacles_[static_cast<std::size_t>(o)];
      const Scalar distance = detail::safeNorm(measured.template head<3>() - centreAt(o, 0));
      inside_[static_cast<std::size_t>(o)] = distance < ob.radius - surfaceTolerance(o);
      inside = inside || inside_[static_cast<std::size_t>(o)];
      near = near || distance < ob.radius + reach;
    }
    // APS (eq. 20–21) picks the state to plan from, comparing with the
    // previous plan at this time; near a sphere, the truth.
    if (has_plan_) smoother_.remember(planAt(elapsed_stages_, elapsed_fraction_));
    result_.smoothing = smoother_.select(measured, near && config_.aps_measured_near_obstacles);
    // A finite but huge state or reference can overflow f, or the state
    // the plan's roll-out: refuse it too, blaming whichever is larger.
    const StateVector& fed = result_.smoothing.fed_state;
    const Position<Scalar> reach_end =
        fed.template head<3>() + (Scalar(N) * config_.sampling_time) * fed.template tail<3>();
    if (!reach_end.allFinite()) {
      refused = PlannerStatus::InvalidState;
    } else if (!fillGradient(fed)) {
      refused = reference_.cwiseAbs().maxCoeff() >= measured.cwiseAbs().maxCoeff()
                    ? PlannerStatus::InvalidReference
                    : PlannerStatus::InvalidState;
    }
  }
  if (refused != PlannerStatus::Success) {
    // Without a usable measurement the plan's state at this time stands in
    // (its first state when the clock could not advance); with no plan, the
    // state at rest at the origin, which brakes to zero and is never kept as a
    // plan: the next step's APS must not compare a measurement with it.
    const bool clock_advanced =
        refused != PlannerStatus::InvalidConfig && refused != PlannerStatus::InvalidTime;
    const bool state_known = measured.allFinite() || has_plan_;
    StateVector substitute = measured;
    if (!measured.allFinite()) {
      substitute = has_plan_ ? StateVector(plan_states_.col(0)) : StateVector::Zero();
      if (has_plan_ && clock_advanced) {
        const StateVector now = planAt(elapsed_stages_, elapsed_fraction_);
        if (now.allFinite()) substitute = now;  // a huge plan read on can overflow
      }
    }
    result_.smoothing = SmoothingDecision<Scalar>{};
    result_.smoothing.fed_state = substitute;
    brake(substitute);
    result_.status = refused;
    if (clock_advanced && state_known) {
      finishStep(substitute);
    } else {
      // No model to roll out with, no time to plan at, or no state to plan
      // from: the braking command alone, the state held, no plan kept.
      result_.command = inputs_.template head<3>();
      for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = result_.command;
      for (int i = 0; i < N; ++i) result_.predicted_states.col(i) = substitute;
      result_.min_clearance = clearance(substitute);  // −∞ where NaN (a refused configuration)
      if (clock_advanced) plan_time_ = now_;
    }
    return refused;
  }

  const StateVector x0 = result_.smoothing.fed_state;
  linearisationPoints(x0);
  collectRows(x0);

  // The hard QP, unless the vehicle is already inside: then, or when the
  // rows make the hard QP infeasible, the soft one. Then rows for samples
  // that the plan still puts inside a sphere (exact distance), each solved
  // again from the last active set, within max_refinements.
  PlannerStatus status = PlannerStatus::Success;
  bool soft = inside && config_.infeasible_rows == InfeasibleRows::Soften;
  rows_dropped_ = false;
  // > 0: the soft problem is solved as the hard one with its rows relaxed by
  // this much (solveRelaxed), and so are the rows its refinements add; if
  // they cannot be met so, the soft solve is tried again.
  Scalar relaxation = Scalar(0);
  // `unverified`: a solve that ended without a verified answer; `stopped`:
  // that, or one held at an iteration cap (its share of the budget, or
  // qp.max_iterations) while the step's budget has more.
  const auto unverified = [](QpStatus qp) {
    return qp == QpStatus::Inaccurate || qp == QpStatus::NumericalError ||
           qp == QpStatus::RebuildLimit;
  };
  const auto stopped = [&](QpStatus qp) {
    return unverified(qp) || (qp == QpStatus::IterationLimit && remaining_ > 0);
  };
  const auto solveStep = [&](bool warm) {
    if (relaxation > Scalar(0)) {
      const QpStatus qp = solve(true, warm, relaxation);
      if (qp != QpStatus::Infeasible) return qp;
      relaxation = Scalar(0);
    }
    QpStatus qp = solve(soft, warm);
    // The hard QP's exact penalty (below) can answer for it when rows leave
    // it unverified.
    const bool penalty_answers =
        !soft && result_.num_rows > 0 && config_.infeasible_rows == InfeasibleRows::Soften;
    // A warm start is a guess: a solve that fails numerically from it (a
    // nearly dependent working set carried over) is repeated once from the
    // unconstrained minimiser; with half of what is left where the exact
    // penalty may have to follow it.
    if (warm && unverified(qp)) {
      const int kept = penalty_answers ? remaining_ / 2 : 0;
      remaining_ -= kept;
      qp = solve(soft, false);
      remaining_ += kept;
    }
    if (!soft && qp == QpStatus::Infeasible && result_.num_rows > 0) {
      if (config_.infeasible_rows == InfeasibleRows::Drop) {
        rows_dropped_ = true;
      } else {
        soft = true;
      }
      // The soft QP is the hard one with one more variable: the working set
      // that proved the hard one infeasible is its warm start (from cold it
      // would add back, one change each, the bounds the plan holds).
      qp = solve(soft, soft);
    } else if (penalty_answers && stopped(qp)) {
      // Rows that leave the hard QP feasible, or infeasible, by less than
      // its tests tell apart (a crease of two rows with a bound at its
      // limit) leave it unverified, or going round until its share of the
      // budget (or qp.max_iterations) runs out. Its exact penalty tells:
      // the soft QP, from that working set. An answer that meets every row
      // within tolerance (s = 0 up to it) is the hard QP's optimum;
      // otherwise the rows are softened.
      qp = solve(true, true);
      soft = !(qp == QpStatus::Optimal && rowsHold());
    }
    if (soft && stopped(qp)) {
      inputs_ = qp_.solution();
      qp = solveRelaxed(relaxation);
      if (qp != QpStatus::Optimal) relaxation = Scalar(0);
    }
    return qp;
  };
  QpStatus qp = solveStep(has_plan_);
  for (int refinement = 0; qp == QpStatus::Optimal && num_obstacles_ > 0 && !rows_dropped_;
       ++refinement) {
    rollOut(x0, inputs_);
    plan_clearance_ = clearance(x0);
    if (*plan_clearance_ >= -surfaceTolerance(-1)) break;
    if (refinement == config_.max_refinements) {
      if (!soft) status = PlannerStatus::RefinementBudgetExhausted;
      break;
    }
    if (addRowsForIntrusions(x0) == 0) {  // full, or only the fixed start is too close
      if (!soft) {
        status = row_overflow_ ? PlannerStatus::RowCapacityExceeded
                               : PlannerStatus::RefinementBudgetExhausted;
      }
      break;
    }
    plan_clearance_.reset();
    qp = solveStep(true);
  }
  if (qp == QpStatus::Optimal) {
    plan_reuses_ = 0;
    if (rows_dropped_) {
      result_.fallback = Fallback::DroppedRows;
      status = PlannerStatus::ObstacleRowsDropped;
    } else if (soft) {
      result_.fallback = Fallback::SoftRows;
      status = PlannerStatus::ObstaclesSoftened;
    }
    // Whatever the rows did, a vehicle inside a sphere is the news.
    if (inside) status = PlannerStatus::InsideObstacle;
  } else {
    plan_clearance_.reset();
    const bool budget = qp == QpStatus::IterationLimit && remaining_ <= 0;
    if (has_plan_ && plan_reuses_ < config_.max_plan_reuse) {
      usePreviousPlan();
      ++plan_reuses_;
      status = budget ? PlannerStatus::BudgetExhausted : PlannerStatus::PreviousPlanUsed;
    } else {
      brake(measured);   // the vehicle as it is, whatever APS fed the QP
      plan_reuses_ = 0;  // the braking plan is fresh
      status = budget ? PlannerStatus::BudgetExhausted : PlannerStatus::Braking;
    }
  }
  if (status == PlannerStatus::Success && row_overflow_)
    status = PlannerStatus::RowCapacityExceeded;
  result_.status = status;
  finishStep(x0);
  return result_.status;
}

// Element-wise copy: compiles for any shape (3×N, 3N×1, fixed or dynamic);
// the shape is checked at run time. Finite when Σ (y − y) is 0 (see
// allFiniteEntries), summed during the copy.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename DerivedRef>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::loadReference(
    const Eigen::MatrixBase<DerivedRef>& ref) {
  Scalar check = Scalar(0);
  if (ref.rows() == position_size && ref.cols() == N) {
    for (int j = 0; j < N; ++j) {
      for (int a = 0; a < position_size; ++a) {
        const Scalar y = ref(a, j);
        reference_(position_size * j + a) = y;
        check += y - y;
      }
    }
  } else if (ref.rows() == position_size * N && ref.cols() == 1) {
    for (int i = 0; i < position_size * N; ++i) {
      const Scalar y = ref(i, 0);
      reference_(i) = y;
      check += y - y;
    }
  } else {
    return false;
  }
  return check == Scalar(0);
}

// f = F_x x̄₀ + F_r Y_d + F_u u_prev (eq. 11 differentiated; see cost.hpp).
// Per axis: f_j = 2q Σ_{i ≥ j} φ_{i−j} eᵢ, eᵢ = p + (i+1)h v − yᵢ, less
// 2s·u_prev at j = 0. The double integrator's φ_d = h²(d + ½) is linear in d,
// so G_j = Σ_{i ≥ j} (i − j + ½) eᵢ = G_{j+1} + E_{j+1} + ½e_j with
// E_j = Σ_{i ≥ j} eᵢ: O(N) per axis, not O(N²). False when it overflows.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::fillGradient(const StateVector& x0) {
  if (full_) {
    gradient_.head(num_inputs).noalias() = full_->from_state * x0;
    gradient_.head(num_inputs).noalias() += full_->from_reference * reference_;
    gradient_.head(num_inputs).noalias() += full_->from_previous_input * previous_input_;
  } else {
    const Scalar h = config_.sampling_time;
    Scalar check = Scalar(0);  // Σ (f − f): 0 when finite (see allFiniteEntries)
    for (int a = 0; a < input_size; ++a) {
      const Scalar weight = Scalar(2) * config_.tracking_weight(a) * h * h;
      Scalar moment = Scalar(0);  // G_{j+1}
      Scalar total = Scalar(0);   // E_{j+1}
      for (int j = N - 1; j >= 0; --j) {
        const Scalar error =
            x0(a) + Scalar(j + 1) * h * x0(3 + a) - reference_(position_size * j + a);
        moment += total + Scalar(0.5) * error;
        total += error;
        const Scalar f = weight * moment;
        gradient_(input_size * j + a) = f;
        check += f - f;
      }
      const Scalar first =
          gradient_(a) - Scalar(2) * config_.input_change_weight(a) * previous_input_(a);
      gradient_(a) = first;
      check += first - first;
    }
    gradient_(slack) = Scalar(0);
    return check == Scalar(0);
  }
  gradient_(slack) = Scalar(0);
  return detail::allFiniteSum(gradient_);
}

// x̂ᵢ₊₁ = A x̂ᵢ + B ûᵢ from x̄₀: the plan's states, O(N) rather than B'Û.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::rollOut(const StateVector& x0,
                                                        const QpVector& inputs) {
  StateVector x = x0;
  for (int i = 0; i < N; ++i) {
    x = stepModel<Scalar>(x, inputs.template segment<3>(3 * i), config_.sampling_time);
    result_.predicted_states.col(i) = x;
  }
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::usePreviousPlan() {
  result_.fallback = Fallback::PreviousPlan;
  detail::shiftStages<input_size>(plan_inputs_, elapsed_stages_, N, inputs_);
}

// Braking: u = clamp(−v / braking_time) held over the horizon; with a
// braking time a refused configuration made unusable, the default's.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::brake(const StateVector& state) {
  result_.fallback = Fallback::Braking;
  const Scalar braking_time =
      std::isfinite(config_.braking_time) && config_.braking_time > Scalar(0)
          ? config_.braking_time
          : Config{}.braking_time;
  const InputVector u =
      detail::brakingInput(state, braking_time, config_.input_lower, config_.input_upper);
  for (int i = 0; i < N; ++i) inputs_.template segment<3>(3 * i) = u;
}

// Publishes the plan and remembers what the next step needs.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::finishStep(const StateVector& x0) {
  // Clamp every input into the bounds: a QP answer is already inside up to
  // its tolerance; a fallback plan is made so here.
  // The bounds are finite and ordered here (a valid configuration); NaN,
  // which no plan should hold, would go to the lower bound.
  bool clamped = false;
  for (int i = 0; i < num_inputs; ++i) {
    const Scalar u = inputs_(i);
    const Scalar lo = lower_(i);
    const Scalar hi = upper_(i);
    const Scalar v = u > lo ? (u < hi ? u : hi) : lo;
    clamped = clamped || !(v == u);
    inputs_(i) = v;
  }
  // The refinement loop rolled out and measured these very inputs already.
  if (clamped) plan_clearance_.reset();
  if (!plan_clearance_) rollOut(x0, inputs_);
  const bool remeasured = !plan_clearance_;
  // A finite state so large that the roll-out overflows (step() refuses
  // those whose free motion does): publish it held, never an infinite plan.
  // An overflow persists to the last state (p + hv + ½h²u and v + hu keep
  // ±inf or NaN once they hold it), so the last one tells.
  if (!detail::allFiniteSum(result_.predicted_states.col(N - 1))) {
    plan_clearance_.reset();
    for (int i = 0; i < N; ++i) result_.predicted_states.col(i) = x0;
  }
  for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = inputs_.template segment<3>(3 * i);
  result_.command = inputs_.template head<3>();
  result_.min_clearance = plan_clearance_ ? *plan_clearance_ : clearance(x0);
  // A clean plan that the clamp moved into a sphere (a QP tolerance as loose
  // as the bounds' scale lets the answer out of them) is clean no more.
  if (remeasured && result_.status == PlannerStatus::Success &&
      result_.min_clearance < -surfaceTolerance(-1)) {
    result_.status = PlannerStatus::RefinementBudgetExhausted;
  }
  previous_input_ = result_.command;
  // The rows' final sides seed the next step's warm start with the bounds'.
  // A soft step's count as much as a hard one's: carried without them, the
  // bounds the rows held come back alone, each leaves at a zero step, and
  // the solve rebuilds the working set one change at a time (deep inside a
  // sphere at N = 20, over 100 of its changes).
  const bool solved = result_.fallback == Fallback::None || result_.fallback == Fallback::SoftRows;
  last_num_rows_ = result_.num_rows;
  for (int k = 0; k < result_.num_rows; ++k) {
    last_rows_[static_cast<std::size_t>(k)] = result_.rows[static_cast<std::size_t>(k)];
    last_row_sides_[static_cast<std::size_t>(k)] =
        solved ? qp_.activeSet()(qp_vars + k) : static_cast<signed char>(0);
  }
  plan_inputs_ = inputs_.head(num_inputs);
  plan_states_ = result_.predicted_states;
  plan_start_ = x0;
  plan_time_ = now_;
  has_plan_ = true;
}

}  // namespace mpc
