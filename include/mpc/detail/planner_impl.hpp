// Member definitions of mpc::Planner; included at the end of
// <mpc/planner.hpp>, which holds the interface and the documentation.
#pragma once

#include <mpc/planner.hpp>

namespace mpc {

namespace detail {
/// How far inside a sphere a sample may be and still count as on its
/// surface, per metre of radius: rows are exact tangent planes, so a
/// constrained sample misses r only by the QP's tolerance (1e-9 relative in
/// double, 1e-4 in float) carried through the rollout.
template <typename Scalar>
constexpr Scalar surfaceTolerancePerMetre() {
  return byPrecision<Scalar>(1e-7, 1e-3);
}
}  // namespace detail

// ---------------------------------------------------------------- setup

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Planner<N, Scalar, MaxObstacles, MaxRows>::Planner(const Config& config) : config_(config) {
  detail::allocate(phi_, N, 1);
  detail::allocate(axis_hinv_phi_t_, N, 3 * N);
  detail::allocate(lower_, qp_vars, 1);
  detail::allocate(upper_, qp_vars, 1);
  detail::allocate(plan_inputs_, num_inputs, 1);
  detail::allocate(plan_states_, state_size, N);
  detail::allocate(reference_, position_size * N, 1);
  detail::allocate(gradient_, qp_vars, 1);
  detail::allocate(inputs_, qp_vars, 1);
  detail::allocate(points_, position_size, N);
  detail::allocate(rows_t_, qp_vars, max_rows);
  detail::allocate(hard_directions_, qp_vars, max_rows);
  detail::allocate(row_lower_, max_rows, 1);
  detail::allocate(row_upper_, max_rows, 1);
  row_upper_.setConstant(std::numeric_limits<Scalar>::infinity());
  detail::allocate(warm_, qp_vars + max_rows, 1);
  detail::allocate(result_.planned_inputs, input_size, N);
  detail::allocate(result_.predicted_states, state_size, N);

  config_issue_ = validate(config_);
  if (config_issue_ != ConfigIssue::None) return;
  budget_ = config_.active_set_budget > 0 ? config_.active_set_budget : 10 * qp_vars;
  const Scalar h = config_.sampling_time;
  for (int d = 0; d < N; ++d) phi_(d) = h * h * (Scalar(d) + Scalar(0.5));
  buildBounds();
  if (config_.continuous_clearance) {
    const Position<Scalar> largest =
        config_.input_lower.cwiseAbs().cwiseMax(config_.input_upper.cwiseAbs());
    deviation_ = chordDeviation(detail::safeNorm(largest), h);
  }
  config_issue_ = factor();
  smoother_ = PathSmoother<Scalar>(config_.aps_threshold, config_.smoothing);
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
ConfigIssue Planner<N, Scalar, MaxObstacles, MaxRows>::validate(const Config& c) const {
  const auto finite_nonnegative = [](const auto& v) {
    return v.allFinite() && (v.array() >= Scalar(0)).all();
  };
  const auto positive = [](Scalar v) { return std::isfinite(v) && v > Scalar(0); };
  if (!positive(c.sampling_time)) return ConfigIssue::SamplingTime;
  if (!finite_nonnegative(c.tracking_weight)) return ConfigIssue::TrackingWeight;
  if (!c.input_weight.allFinite() || !(c.input_weight.array() > Scalar(0)).all()) {
    return ConfigIssue::InputWeight;
  }
  if (!finite_nonnegative(c.input_change_weight)) return ConfigIssue::InputChangeWeight;
  // The horizon's reach, (Nh)² for a position and Nh for a velocity, must
  // not overflow, nor must it times the largest input: the plan's states
  // are finite for every input within the bounds.
  const Scalar reach = Scalar(N) * c.sampling_time;
  if (!std::isfinite(reach * reach)) return ConfigIssue::SamplingTime;
  if (!c.input_lower.allFinite() || !c.input_upper.allFinite() ||
      !(c.input_lower.array() <= c.input_upper.array()).all() ||
      !std::isfinite(reach * reach *
                     std::max(c.input_lower.cwiseAbs().maxCoeff(), c.input_upper.cwiseAbs().maxCoeff()))) {
    return ConfigIssue::InputBounds;
  }
  if (!std::isfinite(c.aps_threshold) || !(c.aps_threshold >= Scalar(0))) {
    return ConfigIssue::ApsThreshold;
  }
  if (!std::isfinite(c.activation_margin) || !(c.activation_margin >= Scalar(0))) {
    return ConfigIssue::ActivationMargin;
  }
  if (!positive(c.slack_penalty) || !positive(c.slack_weight) || !positive(c.braking_time) ||
      c.max_refinements < 0 || c.max_plan_reuse < 0) {
    return ConfigIssue::Fallbacks;
  }
  const QpSettings<Scalar>& qp = c.qp;
  if (c.active_set_budget < 0 || qp.max_iterations < 0 || qp.max_rebuilds < 0 ||
      qp.refinement_steps < 0 || !positive(qp.primal_tolerance) ||
      !positive(qp.dual_tolerance) || !positive(qp.inaccurate_ratio) ||
      !positive(qp.pivot_tolerance) || !positive(qp.max_condition)) {
    return ConfigIssue::Budget;
  }
  return ConfigIssue::None;
}

// H = 2(ΦᵀQΦ + R + DᵀSD) (cost.hpp). With per-axis weights it is zero
// between axes, and on axis a, between inputs j and k, Φ's Toeplitz
// entries φ give (ΦᵀΦ)_jk = Σ_{i ≥ max(j,k)} φ_{i−j} φ_{i−k}, and DᵀD is
// tridiagonal (2 on the diagonal, 1 at the last input, −1 beside it).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::axisHessianEntry(int axis, int j, int k) const {
  Scalar tracking = Scalar(0);
  for (int i = std::max(j, k); i < N; ++i) tracking += phi(i - j) * phi(i - k);
  const int gap = j > k ? j - k : k - j;
  const Scalar difference = gap == 0 ? Scalar(j + 1 < N ? 2 : 1) : gap == 1 ? Scalar(-1) : Scalar(0);
  const Scalar input = gap == 0 ? config_.input_weight(axis) : Scalar(0);
  return Scalar(2) * (config_.tracking_weight(axis) * tracking + input +
                      config_.input_change_weight(axis) * difference);
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::hessianEntry(int i, int j) const {
  if (full_) return full_->hessian(i, j);
  if (i % input_size != j % input_size) return Scalar(0);
  return axisHessianEntry(i % input_size, i / input_size, j / input_size);
}

// Factors blockdiag(H, slack_weight), read entry by entry (no 3N×3N copy),
// then forms H⁻¹Φᵀ, per axis unless the weights are full.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
ConfigIssue Planner<N, Scalar, MaxObstacles, MaxRows>::factor() {
  const auto entry = [this](Eigen::Index i, Eigen::Index j) {
    if (i == slack || j == slack) return i == j ? config_.slack_weight : Scalar(0);
    return hessianEntry(static_cast<int>(i), static_cast<int>(j));
  };
  using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  if (!succeeded(qp_.setHessian(Dense::NullaryExpr(qp_vars, qp_vars, entry)))) {
    return ConfigIssue::Hessian;
  }
  // Row 3c + a of Φ (sample c + 1, axis a) is φ_{c−j} at inputs 3j + a, j ≤ c.
  QpVector& row = inputs_;
  QpVector& image = gradient_;
  for (int c = 0; c < N; ++c) {
    for (int a = 0; a < input_size; ++a) {
      row.setZero();
      for (int j = 0; j <= c; ++j) row(input_size * j + a) = phi(c - j);
      qp_.multiplyByHessianInverse(row, image);
      if (full_) {
        full_->hinv_phi_t.col(input_size * c + a) = image.head(num_inputs);
      } else {
        for (int j = 0; j < N; ++j) axis_hinv_phi_t_(j, a * N + c) = image(input_size * j + a);
      }
    }
  }
  inputs_.setZero();
  gradient_.setZero();
  return ConfigIssue::None;
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::buildBounds() {
  for (int i = 0; i < num_inputs; ++i) {
    lower_(i) = config_.input_lower(i % 3);
    upper_(i) = config_.input_upper(i % 3);
  }
  lower_(slack) = Scalar(0);
  upper_(slack) = std::numeric_limits<Scalar>::infinity();
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename DerivedQ, typename DerivedR, typename DerivedS>
PlannerSetupStatus Planner<N, Scalar, MaxObstacles, MaxRows>::setWeightMatrices(
    const Eigen::MatrixBase<DerivedQ>& q, const Eigen::MatrixBase<DerivedR>& r,
    const Eigen::MatrixBase<DerivedS>& s) {
  if (config_issue_ != ConfigIssue::None && config_issue_ != ConfigIssue::Hessian) {
    return PlannerSetupStatus::InvalidConfig;
  }
  using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  // Definiteness by Cholesky: M > 0 if M factors; M ≥ 0 if M + δI factors
  // for a δ of rounding size relative to M's scale.
  const auto check = [](const auto& m, bool strictly) {
    if (m.rows() != num_inputs || m.cols() != num_inputs || !m.allFinite()) return false;
    Dense dense = m;
    const Scalar scale = std::max(Scalar(1), dense.cwiseAbs().maxCoeff());
    if ((dense - dense.transpose()).cwiseAbs().maxCoeff() > Scalar(1e-9) * scale) return false;
    if (!strictly) {
      dense.diagonal().array() += Scalar(1e3) * std::numeric_limits<Scalar>::epsilon() * scale;
    }
    return detail::choleskyInPlace(dense);
  };
  const ConfigIssue issue = !check(q, false)  ? ConfigIssue::TrackingWeight
                            : !check(r, true) ? ConfigIssue::InputWeight
                            : !check(s, false) ? ConfigIssue::InputChangeWeight
                                               : ConfigIssue::None;
  if (issue != ConfigIssue::None) return PlannerSetupStatus::InvalidConfig;
  // Φ = C'B' and C'A' from the closed form, then the cost maps of eq. 11.
  Dense phi_full = Dense::Zero(num_inputs, num_inputs);
  Dense free_positions = Dense::Zero(num_inputs, state_size);
  for (int c = 0; c < N; ++c) {
    for (int a = 0; a < input_size; ++a) {
      for (int j = 0; j <= c; ++j) phi_full(input_size * c + a, input_size * j + a) = phi(c - j);
      free_positions(input_size * c + a, a) = Scalar(1);
      free_positions(input_size * c + a, 3 + a) = Scalar(c + 1) * config_.sampling_time;
    }
  }
  FullCost full;
  full.hessian.resize(num_inputs, num_inputs);
  full.from_state.resize(num_inputs, state_size);
  full.from_reference.resize(num_inputs, num_inputs);
  full.from_previous_input.resize(num_inputs, input_size);
  full.hinv_phi_t.resize(num_inputs, num_inputs);
  detail::condensedCost<Scalar>(phi_full, free_positions, q, r, s, full.hessian, full.from_state,
                                full.from_reference, full.from_previous_input);
  full_ = std::move(full);
  config_issue_ = factor();
  return setupStatus();
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Container>
PlannerSetupStatus Planner<N, Scalar, MaxObstacles, MaxRows>::setObstacles(
    const Container& obstacles) {
  int count = 0;
  for (const auto& o : obstacles) {
    if (!isValid(o) || ++count > MaxObstacles) return PlannerSetupStatus::InvalidObstacle;
  }
  num_obstacles_ = 0;
  for (const auto& o : obstacles) obstacles_[static_cast<std::size_t>(num_obstacles_++)] = o;
  return PlannerSetupStatus::Success;
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::reset() {
  smoother_.reset();
  previous_input_.setZero();
  has_plan_ = false;
  plan_reuses_ = 0;
  result_ = Result{};
  detail::allocate(result_.planned_inputs, input_size, N);
  detail::allocate(result_.predicted_states, state_size, N);
}

// ---------------------------------------------------------------- step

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
      const Scalar rounding = Scalar(4) * std::numeric_limits<Scalar>::epsilon() *
                              std::max(std::abs(time), h) / h;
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
template <typename DerivedRef>
PlannerStatus Planner<N, Scalar, MaxObstacles, MaxRows>::step(
    Scalar time, const StateVector& measured, const Eigen::MatrixBase<DerivedRef>& reference) {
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
  } else if (!loadReference(reference)) {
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
      inside = inside || distance < ob.radius - surfaceTolerance(o);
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
    StateVector substitute = measured;
    if (!substitute.allFinite()) {
      substitute = has_plan_ ? StateVector(plan_states_.col(0)) : StateVector::Zero();
    }
    result_.smoothing = SmoothingDecision<Scalar>{};
    result_.smoothing.fed_state = substitute;
    brake(substitute);
    result_.status = refused;
    if (refused != PlannerStatus::InvalidConfig && refused != PlannerStatus::InvalidTime) {
      finishStep(substitute);
    } else {
      // No model to roll out with, or no time to plan at: the braking command alone.
      result_.command = inputs_.template head<3>();
      for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = result_.command;
      for (int i = 0; i < N; ++i) result_.predicted_states.col(i) = substitute;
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
  const auto solveStep = [&](bool warm) {
    QpStatus qp = solve(soft, warm);
    if (!soft && qp == QpStatus::Infeasible && result_.num_rows > 0) {
      if (config_.infeasible_rows == InfeasibleRows::Drop) {
        rows_dropped_ = true;
      } else {
        soft = true;
      }
      qp = solve(soft, false);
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
      status = inside ? PlannerStatus::InsideObstacle : PlannerStatus::ObstaclesSoftened;
    }
  } else {
    plan_clearance_.reset();
    const bool budget = qp == QpStatus::IterationLimit && remaining_ <= 0;
    if (has_plan_ && plan_reuses_ < config_.max_plan_reuse) {
      usePreviousPlan();
      ++plan_reuses_;
      status = budget ? PlannerStatus::BudgetExhausted : PlannerStatus::PreviousPlanUsed;
    } else {
      brake(x0);
      plan_reuses_ = 0;  // the braking plan is fresh
      status = budget ? PlannerStatus::BudgetExhausted : PlannerStatus::Braking;
    }
  }
  if (status == PlannerStatus::Success && row_overflow_) status = PlannerStatus::RowCapacityExceeded;
  result_.status = status;
  finishStep(x0);
  return status;
}

// Element-wise copy: compiles for any shape (3×N, 3N×1, fixed or dynamic);
// the shape is checked at run time.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename DerivedRef>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::loadReference(
    const Eigen::MatrixBase<DerivedRef>& ref) {
  if (ref.rows() == position_size && ref.cols() == N) {
    for (int j = 0; j < N; ++j) {
      for (int a = 0; a < position_size; ++a) reference_(position_size * j + a) = ref(a, j);
    }
  } else if (ref.rows() == position_size * N && ref.cols() == 1) {
    for (int i = 0; i < position_size * N; ++i) reference_(i) = ref(i, 0);
  } else {
    return false;
  }
  return detail::allFinite(reference_);
}

// f = F_x x̄₀ + F_r Y_d + F_u u_prev (eq. 11 differentiated; see cost.hpp).
// Per axis: f_j = 2q Σ_{i ≥ j} φ_{i−j} (p + (i+1)h v − y_i), less 2s·u_prev at
// j = 0. False when it overflows.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::fillGradient(const StateVector& x0) {
  if (full_) {
    gradient_.head(num_inputs).noalias() = full_->from_state * x0;
    gradient_.head(num_inputs).noalias() += full_->from_reference * reference_;
    gradient_.head(num_inputs).noalias() += full_->from_previous_input * previous_input_;
  } else {
    const Scalar h = config_.sampling_time;
    Eigen::Matrix<Scalar, N, 1> error;  // free response minus reference, one axis
    for (int a = 0; a < input_size; ++a) {
      for (int i = 0; i < N; ++i) {
        error(i) = x0(a) + Scalar(i + 1) * h * x0(3 + a) - reference_(position_size * i + a);
      }
      const Scalar weight = Scalar(2) * config_.tracking_weight(a);
      for (int j = 0; j < N; ++j) {
        gradient_(input_size * j + a) = weight * phi_.head(N - j).dot(error.tail(N - j));
      }
      gradient_(a) -= Scalar(2) * config_.input_change_weight(a) * previous_input_(a);
    }
  }
  gradient_(slack) = Scalar(0);
  return detail::allFinite(gradient_);
}

// The point at which each current sample's row is linearised: the previous
// plan at the same absolute time (ŷ[i|k] ↔ ŷ[i+1|k−1] when called h apart);
// beyond the previous horizon, its last state extrapolated at constant
// velocity; before any plan, the unforced prediction C A^i x̄₀.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::linearisationPoints(const StateVector& x0) {
  const Scalar h = config_.sampling_time;
  for (int i = 1; i <= N; ++i) {
    if (!has_plan_) {
      points_.col(i - 1) = x0.template head<3>() + Scalar(i) * h * x0.template tail<3>();
    } else {
      points_.col(i - 1) = planAt(elapsed_stages_ + i, elapsed_fraction_).template head<3>();
    }
  }
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Position<Scalar> Planner<N, Scalar, MaxObstacles, MaxRows>::centreAt(int obstacle,
                                                                     int sample) const {
  const auto& ob = obstacles_[static_cast<std::size_t>(obstacle)];
  const Scalar since = ob.time ? now_ - *ob.time : Scalar(0);
  return ob.centre + (since + Scalar(sample) * config_.sampling_time) * ob.velocity;
}

// For one obstacle (−1: the largest), scaled by its radius of at least 1 m.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::surfaceTolerance(int obstacle) const {
  Scalar radius = Scalar(1);
  if (obstacle >= 0) {
    radius = std::max(radius, obstacles_[static_cast<std::size_t>(obstacle)].radius);
  } else {
    for (int o = 0; o < num_obstacles_; ++o) {
      radius = std::max(radius, obstacles_[static_cast<std::size_t>(o)].radius);
    }
  }
  return detail::surfaceTolerancePerMetre<Scalar>() * radius;
}

// The radius a row of this obstacle enforces for a sample whose steps have
// chords up to `chord` long: r, or with continuous clearance the inflated R.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::rowRadius(int obstacle, Scalar chord) const {
  const Scalar radius = obstacles_[static_cast<std::size_t>(obstacle)].radius;
  return config_.continuous_clearance ? inflatedRadius(radius, deviation_, chord) : radius;
}

// The longer of the two chords next to sample i of a trajectory (position(j):
// its sample j, 0 the start), relative to the obstacle's motion.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Positions>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::neighbourChord(int obstacle, int sample,
                                                                 const Positions& position) const {
  const Position<Scalar> drift =
      config_.sampling_time * obstacles_[static_cast<std::size_t>(obstacle)].velocity;
  Scalar chord = detail::safeNorm(position(sample) - position(sample - 1) - drift);
  if (sample < N) {
    chord = std::max(chord, detail::safeNorm(position(sample + 1) - position(sample) - drift));
  }
  return chord;
}

// Where to linearise the row of a sample the plan puts too close: the point
// of its two chords (relative to the moving centre) nearest the centre, at the
// sample's time. A pass through a sphere then gets rows that all push the
// same way, sideways, where its own samples' offsets would push the samples
// before the centre back and those after it forward (often infeasible).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Positions>
Position<Scalar> Planner<N, Scalar, MaxObstacles, MaxRows>::passPoint(
    int obstacle, int sample, const Positions& position) const {
  const auto relative = [&](int j) -> Position<Scalar> {
    return position(j) - centreAt(obstacle, j);
  };
  Position<Scalar> nearest = detail::closestToOrigin(relative(sample - 1), relative(sample));
  if (sample < N) {
    const Position<Scalar> after = detail::closestToOrigin(relative(sample), relative(sample + 1));
    if (detail::safeNorm(after) < detail::safeNorm(nearest)) nearest = after;
  }
  return centreAt(obstacle, sample) + nearest;
}

// Lower bound on the plan's distance to the obstacle over the step that ends
// at sample i, minus its radius (NaN, from overflow, counts as −∞).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::segmentClearance(int obstacle, int sample,
                                                                   const StateVector& x0) const {
  const Position<Scalar> start =
      sample == 1 ? Position<Scalar>(x0.template head<3>())
                  : Position<Scalar>(result_.predicted_states.col(sample - 2).template head<3>());
  const Position<Scalar> end = result_.predicted_states.col(sample - 1).template head<3>();
  const Scalar deviation = chordDeviation(
      detail::safeNorm(inputs_.template segment<input_size>(input_size * (sample - 1))),
      config_.sampling_time);
  const Scalar bound = pathClearanceBound<Scalar>(start - centreAt(obstacle, sample - 1),
                                                  end - centreAt(obstacle, sample), deviation);
  const Scalar clearance = bound - obstacles_[static_cast<std::size_t>(obstacle)].radius;
  return clearance == clearance ? clearance : -std::numeric_limits<Scalar>::infinity();
}

// Appends the row nᵀ(ŷ[i|k] − Oᵢ) ≥ R with ŷ[i|k] = C A^i x̄₀ + Φᵢ Û (eq. 14;
// R = r, or rowRadius): a = nᵀΦᵢ, entry φ_{i−1−j}·n at input j < i, and
// lA = R + nᵀ(Oᵢ − C A^i x̄₀); its direction H⁻¹aᵀ from the stored H⁻¹Φᵀ.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::addRow(int obstacle, int sample,
                                                       const Position<Scalar>& point,
                                                       Scalar radius, const StateVector& x0) {
  if (result_.num_rows >= max_rows) {
    row_overflow_ = true;
    return false;
  }
  const int k = result_.num_rows;
  const Position<Scalar> centre = centreAt(obstacle, sample);
  // No direction at the centre: push away along the fed position's offset.
  const Position<Scalar> fallback = x0.template head<3>() - centre;
  Position<Scalar> normal;
  tangentNormal(point, centre, fallback, normal);
  rows_t_.col(k).setZero();
  for (int j = 0; j < sample; ++j) {
    rows_t_.col(k).template segment<input_size>(input_size * j) = phi(sample - 1 - j) * normal;
  }
  const Position<Scalar> free_position =
      x0.template head<3>() + (Scalar(sample) * config_.sampling_time) * x0.template tail<3>();
  row_lower_(k) = radius + normal.dot(centre - free_position);
  if (full_) {
    hard_directions_.col(k).head(num_inputs).noalias() =
        full_->hinv_phi_t.middleCols(input_size * (sample - 1), input_size) * normal;
  } else {
    for (int j = 0; j < N; ++j) {
      for (int a = 0; a < input_size; ++a) {
        hard_directions_(input_size * j + a, k) =
            normal(a) * axis_hinv_phi_t_(j, a * N + sample - 1);
      }
    }
  }
  result_.rows[static_cast<std::size_t>(k)] = ObstacleRowInfo{obstacle, sample};
  ++result_.num_rows;
  return true;
}

// Rows from the previous plan (eq. 12): a sample within radius + margin of a
// centre gets one; the first-collision policy keeps only each sphere's
// earliest. Sample by sample, so that when the capacity runs out the rows
// kept are the earliest samples', whichever sphere they belong to.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::collectRows(const StateVector& x0) {
  if (!has_plan_ && !config_.rows_at_first_step) return;
  const int last = has_plan_ && !config_.extrapolate_last_sample ? N - 1 : N;
  const auto position = [&](int j) -> Position<Scalar> {
    return j == 0 ? Position<Scalar>(x0.template head<3>()) : Position<Scalar>(points_.col(j - 1));
  };
  // The longest step of the trajectory bounds every chord (plus an
  // obstacle's drift): far samples are ruled out before R is computed.
  Scalar longest = Scalar(0);
  if (config_.continuous_clearance) {
    for (int i = 1; i <= N; ++i) {
      longest = std::max(longest, detail::safeNorm(position(i) - position(i - 1)));
    }
  }
  std::array<Scalar, static_cast<std::size_t>(MaxObstacles)> reach{};
  for (int o = 0; o < num_obstacles_; ++o) {
    const auto& ob = obstacles_[static_cast<std::size_t>(o)];
    reach[static_cast<std::size_t>(o)] =
        longest + detail::safeNorm(Position<Scalar>(config_.sampling_time * ob.velocity));
  }
  std::array<bool, static_cast<std::size_t>(MaxObstacles)> has_row{};
  for (int i = 1; i <= last; ++i) {
    const Position<Scalar> point = points_.col(i - 1);
    for (int o = 0; o < num_obstacles_; ++o) {
      if (config_.row_policy == ObstacleRowPolicy::FirstCollision &&
          has_row[static_cast<std::size_t>(o)]) {
        continue;
      }
      const auto& ob = obstacles_[static_cast<std::size_t>(o)];
      const Scalar distance = detail::safeNorm(point - centreAt(o, i));
      if (!(distance < ob.radius + deviation_ + reach[static_cast<std::size_t>(o)] / Scalar(2) +
                           config_.activation_margin)) {
        continue;  // beyond R + margin for any chord (R ≤ r + deviation + chord/2)
      }
      const Scalar radius = rowRadius(o, neighbourChord(o, i, position));
      if (distance >= radius + config_.activation_margin) continue;
      if (addRow(o, i, point, radius, x0)) has_row[static_cast<std::size_t>(o)] = true;
    }
  }
}

// Rows for the current plan where it enters a sphere, linearised there,
// earliest first: at each sample inside; with continuous clearance, for each
// step whose path may enter, at those of its samples closer than the radius
// their rows enforce (one of them is, or the chord bound would hold; sample
// 0, the start, is fixed). Returns how many were added.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
int Planner<N, Scalar, MaxObstacles, MaxRows>::addRowsForIntrusions(const StateVector& x0) {
  const auto position = [&](int j) -> Position<Scalar> {
    return j == 0 ? Position<Scalar>(x0.template head<3>())
                  : Position<Scalar>(result_.predicted_states.col(j - 1).template head<3>());
  };
  std::array<int, static_cast<std::size_t>(MaxObstacles)> last_row{};  // sample; 0: none
  int added = 0;
  for (int i = 1; i <= N; ++i) {
    for (int o = 0; o < num_obstacles_; ++o) {
      const Scalar tolerance = surfaceTolerance(o);
      const bool enters =
          config_.continuous_clearance
              ? segmentClearance(o, i, x0) < -tolerance
              : obstacles_[static_cast<std::size_t>(o)].radius -
                        detail::safeNorm(position(i) - centreAt(o, i)) > tolerance;
      if (!enters) continue;
      const int first = config_.continuous_clearance ? std::max(i - 1, 1) : i;
      for (int j = std::max(first, last_row[static_cast<std::size_t>(o)] + 1); j <= i; ++j) {
        const Scalar radius = rowRadius(o, neighbourChord(o, j, position));
        if (config_.continuous_clearance &&
            detail::safeNorm(position(j) - centreAt(o, j)) >= radius) {
          continue;
        }
        const Position<Scalar> point =
            config_.continuous_clearance ? passPoint(o, j, position) : position(j);
        if (!addRow(o, j, point, radius, x0)) return added;
        last_row[static_cast<std::size_t>(o)] = j;
        ++added;
      }
    }
  }
  return added;
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::clearance(const StateVector& x0) const {
  // Per step of the plan, with continuous clearance: half its chord plus its
  // chord deviation, the most by which the path can come closer than the
  // nearer sample (the chord's nearest point is within half its length of an
  // end). Steps whose samples are far enough then need no exact bound.
  std::array<Scalar, static_cast<std::size_t>(N)> slack{};
  if (config_.continuous_clearance) {
    Position<Scalar> from = x0.template head<3>();
    for (int i = 1; i <= N; ++i) {
      const Position<Scalar> to = result_.predicted_states.col(i - 1).template head<3>();
      slack[static_cast<std::size_t>(i - 1)] =
          detail::safeNorm(to - from) / Scalar(2) +
          chordDeviation(
              detail::safeNorm(inputs_.template segment<input_size>(input_size * (i - 1))),
              config_.sampling_time);
      from = to;
    }
  }
  Scalar least = std::numeric_limits<Scalar>::infinity();
  for (int o = 0; o < num_obstacles_; ++o) {
    const auto& ob = obstacles_[static_cast<std::size_t>(o)];
    const Scalar drift =
        detail::safeNorm(Position<Scalar>(config_.sampling_time * ob.velocity)) / Scalar(2);
    Scalar from_distance = detail::safeNorm(x0.template head<3>() - centreAt(o, 0));
    for (int i = 1; i <= N; ++i) {
      const Scalar to_distance =
          detail::safeNorm(result_.predicted_states.col(i - 1).template head<3>() - centreAt(o, i));
      Scalar d = to_distance - ob.radius;
      if (config_.continuous_clearance) {
        d = std::min(from_distance, to_distance) - slack[static_cast<std::size_t>(i - 1)] - drift -
            ob.radius;
        if (!(d >= least)) d = segmentClearance(o, i, x0);  // else no lower than least
      }
      if (d != d) d = -std::numeric_limits<Scalar>::infinity();
      least = std::min(least, d);
      from_distance = to_distance;
    }
  }
  return least;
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

// The step QP (eq. 19) over (Û, s). Hard: s has no price and no part in
// the rows, so s = 0. Soft: min ½ÛᵀHÛ + fᵀÛ + ½ w s² + ρ s with every row
// relaxed to aÛ + s ≥ lA; with ρ above the rows' multipliers the penalty is
// exact, so a feasible hard QP gives s = 0 and the same Û. H is
// blockdiag(H, w), so the directions are (H⁻¹aᵀ, 1/w). Each solve may use
// what is left of the step's budget.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
QpStatus Planner<N, Scalar, MaxObstacles, MaxRows>::solve(bool soft, bool warm) {
  const int m = rows_dropped_ ? 0 : result_.num_rows;
  gradient_(slack) = soft ? config_.slack_penalty : Scalar(0);
  rows_t_.row(slack).head(m).setConstant(soft ? Scalar(1) : Scalar(0));
  hard_directions_.row(slack).head(m).setConstant(soft ? Scalar(1) / config_.slack_weight
                                                       : Scalar(0));
  QpStatus status = QpStatus::IterationLimit;
  if (remaining_ > 0) {
    if (warm) setWarmStart(result_.qp_solves > 0);
    qp_.settings = config_.qp;
    if (qp_.settings.max_iterations == 0 || qp_.settings.max_iterations > remaining_) {
      qp_.settings.max_iterations = remaining_;
    }
    status = qp_.solveWithDirections(gradient_, lower_, upper_, rows_t_.leftCols(m).transpose(),
                                     row_lower_.head(m), row_upper_.head(m),
                                     hard_directions_.leftCols(m));
    remaining_ -= qp_.info().iterations;
    result_.active_set_changes += qp_.info().iterations;
    ++result_.qp_solves;
    result_.qp = qp_.info();
  }
  (soft ? result_.soft_qp : result_.hard_qp) = status;
  if (status == QpStatus::Optimal) inputs_ = qp_.solution();
  return status;
}

// A refinement keeps the rows' sides so far, new rows start active. A new
// step moves the bounds one stage forward (the receding horizon; the last
// stage repeats) and gives a row the side its predecessor at the same
// absolute time had.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::setWarmStart(bool same_step) {
  const auto& last = qp_.activeSet();
  const int m = result_.num_rows;
  if (same_step) {
    warm_.head(qp_vars) = last.head(qp_vars);
    for (int k = 0; k < max_rows; ++k) {
      const bool known = k < qp_.numRows();
      warm_(qp_vars + k) = k >= m ? static_cast<signed char>(0)
                           : known ? last(qp_vars + k)
                                   : static_cast<signed char>(QpSide::Lower);
    }
  } else {
    const int shift = input_size * elapsed_stages_;
    for (int i = 0; i < num_inputs; ++i) {
      warm_(i) = last(i + shift < num_inputs ? i + shift : num_inputs - input_size + i % input_size);
    }
    warm_(slack) = 0;
    for (int k = 0; k < max_rows; ++k) warm_(qp_vars + k) = 0;
    for (int k = 0; k < m; ++k) {
      const ObstacleRowInfo& row = result_.rows[static_cast<std::size_t>(k)];
      for (int j = 0; j < last_num_rows_; ++j) {
        const ObstacleRowInfo& before = last_rows_[static_cast<std::size_t>(j)];
        if (before.obstacle == row.obstacle && before.sample == row.sample + elapsed_stages_) {
          warm_(qp_vars + k) = last_row_sides_[static_cast<std::size_t>(j)];
        }
      }
    }
  }
  qp_.setWarmStart(warm_);
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::usePreviousPlan() {
  result_.fallback = Fallback::PreviousPlan;
  for (int j = 0; j < N; ++j) {
    const int from = std::min(j + elapsed_stages_, N - 1);
    inputs_.template segment<input_size>(input_size * j) =
        plan_inputs_.template segment<input_size>(input_size * from);
  }
}

// Braking: u = clamp(−v / braking_time) held over the horizon.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::brake(const StateVector& state) {
  result_.fallback = Fallback::Braking;
  const InputVector u = clampInput(-state.template tail<3>() / config_.braking_time);
  for (int i = 0; i < N; ++i) inputs_.template segment<3>(3 * i) = u;
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
typename Planner<N, Scalar, MaxObstacles, MaxRows>::InputVector
Planner<N, Scalar, MaxObstacles, MaxRows>::clampInput(const InputVector& u) const {
  InputVector out;
  for (int a = 0; a < 3; ++a) {
    const Scalar lo = std::isfinite(config_.input_lower(a)) ? config_.input_lower(a) : Scalar(0);
    const Scalar hi = std::isfinite(config_.input_upper(a)) ? config_.input_upper(a) : Scalar(0);
    const Scalar v = std::isfinite(u(a)) ? u(a) : Scalar(0);
    out(a) = std::min(std::max(v, std::min(lo, hi)), std::max(lo, hi));
  }
  return out;
}

// Publishes the plan and remembers what the next step needs.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::finishStep(const StateVector& x0) {
  // Clamp every input into the bounds: a QP answer is already inside up to
  // its tolerance; a fallback plan is made so here.
  bool clamped = false;
  for (int i = 0; i < N; ++i) {
    const InputVector u = clampInput(inputs_.template segment<3>(3 * i));
    clamped = clamped || u != inputs_.template segment<3>(3 * i);
    inputs_.template segment<3>(3 * i) = u;
  }
  // The refinement loop rolled out and measured these very inputs already.
  if (clamped) plan_clearance_.reset();
  if (!plan_clearance_) rollOut(x0, inputs_);
  // A finite state so large that the roll-out overflows (step() refuses
  // those whose free motion does): publish it held, never an infinite plan.
  if (!detail::allFinite(result_.predicted_states)) {
    plan_clearance_.reset();
    for (int i = 0; i < N; ++i) result_.predicted_states.col(i) = x0;
  }
  for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = inputs_.template segment<3>(3 * i);
  result_.command = inputs_.template head<3>();
  result_.min_clearance = plan_clearance_ ? *plan_clearance_ : clearance(x0);
  previous_input_ = result_.command;
  last_num_rows_ = result_.num_rows;
  for (int k = 0; k < result_.num_rows; ++k) {
    last_rows_[static_cast<std::size_t>(k)] = result_.rows[static_cast<std::size_t>(k)];
    last_row_sides_[static_cast<std::size_t>(k)] =
        result_.fallback == Fallback::None ? qp_.activeSet()(qp_vars + k)
                                           : static_cast<signed char>(0);
  }
  plan_inputs_ = inputs_.head(num_inputs);
  plan_states_ = result_.predicted_states;
  plan_start_ = x0;
  plan_time_ = now_;
  has_plan_ = true;
}

}  // namespace mpc
