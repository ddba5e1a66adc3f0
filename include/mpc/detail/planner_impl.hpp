// Member definitions of mpc::Planner; included at the end of
// <mpc/planner.hpp>, which holds the interface and the documentation.
#pragma once

#include <mpc/planner.hpp>

namespace mpc {

namespace detail {
/// Tolerance for "a plan sample is inside a sphere": rows are exact tangent
/// planes, so a constrained sample misses r only by the QP's tolerance.
template <typename Scalar>
constexpr Scalar intrusionTolerance() {
  return byPrecision<Scalar>(1e-7, 1e-3);
}
}  // namespace detail

// ---------------------------------------------------------------- setup

template <int N, typename Scalar, int MaxObstacles>
Planner<N, Scalar, MaxObstacles>::Planner(const Config& config)
    : config_(config), hard_(num_inputs, max_rows), soft_(num_inputs + 1, max_rows) {
  detail::allocate(lower_, num_inputs, 1);
  detail::allocate(upper_, num_inputs, 1);
  detail::allocate(plan_inputs_, num_inputs, 1);
  detail::allocate(plan_states_, state_size, N);
  detail::allocate(reference_, position_size * N, 1);
  detail::allocate(gradient_, num_inputs, 1);
  detail::allocate(inputs_, num_inputs, 1);
  detail::allocate(points_, position_size, N);
  detail::allocate(rows_t_, num_inputs, max_rows);
  detail::allocate(row_lower_, max_rows, 1);
  detail::allocate(row_upper_, max_rows, 1);
  row_upper_.setConstant(std::numeric_limits<Scalar>::infinity());
  detail::allocate(soft_rows_t_, num_inputs + 1, max_rows);
  detail::allocate(row_directions_, num_inputs, max_rows);
  detail::allocate(soft_directions_, num_inputs + 1, max_rows);
  detail::allocate(hinv_phi_t_, num_inputs, num_inputs);
  detail::allocate(soft_gradient_, num_inputs + 1, 1);
  detail::allocate(soft_lower_, num_inputs + 1, 1);
  detail::allocate(soft_upper_, num_inputs + 1, 1);
  detail::allocate(warm_, num_inputs + max_rows, 1);
  detail::allocate(result_.planned_inputs, input_size, N);
  detail::allocate(result_.predicted_states, state_size, N);
  prediction_.allocate();
  cost_.allocate();

  config_issue_ = validate(config_);
  if (config_issue_ != ConfigIssue::None) return;
  buildBounds();
  predictionMatrices(config_.sampling_time, prediction_);
  // Per-axis diagonal weights, repeated over the horizon (stage-major).
  using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  Dense q = Dense::Zero(num_inputs, num_inputs);
  Dense r = q;
  Dense s = q;
  for (int i = 0; i < num_inputs; ++i) {
    q(i, i) = config_.tracking_weight(i % 3);
    r(i, i) = config_.input_weight(i % 3);
    s(i, i) = config_.input_change_weight(i % 3);
  }
  buildCost(prediction_, q, r, s, cost_);
  config_issue_ = factor();
  config_status_ = config_issue_ == ConfigIssue::None ? PlannerStatus::Success
                                                      : PlannerStatus::InvalidConfig;
  smoother_ = PathSmoother<Scalar>(config_.aps_threshold, config_.smoothing);
}

template <int N, typename Scalar, int MaxObstacles>
ConfigIssue Planner<N, Scalar, MaxObstacles>::validate(const Config& c) const {
  const auto finite_nonnegative = [](const auto& v) {
    return v.allFinite() && (v.array() >= Scalar(0)).all();
  };
  if (!std::isfinite(c.sampling_time) || !(c.sampling_time > Scalar(0))) {
    return ConfigIssue::SamplingTime;
  }
  if (!finite_nonnegative(c.tracking_weight)) return ConfigIssue::TrackingWeight;
  if (!c.input_weight.allFinite() || !(c.input_weight.array() > Scalar(0)).all()) {
    return ConfigIssue::InputWeight;
  }
  if (!finite_nonnegative(c.input_change_weight)) return ConfigIssue::InputChangeWeight;
  if (!c.input_lower.allFinite() || !c.input_upper.allFinite() ||
      !(c.input_lower.array() <= c.input_upper.array()).all()) {
    return ConfigIssue::InputBounds;
  }
  if (!std::isfinite(c.aps_threshold) || !(c.aps_threshold >= Scalar(0))) {
    return ConfigIssue::ApsThreshold;
  }
  if (!std::isfinite(c.activation_margin) || !(c.activation_margin >= Scalar(0))) {
    return ConfigIssue::ActivationMargin;
  }
  const auto positive = [](Scalar v) { return std::isfinite(v) && v > Scalar(0); };
  if (!positive(c.slack_penalty) || !positive(c.slack_weight) || !positive(c.braking_time) ||
      c.max_refinements < 0) {
    return ConfigIssue::Fallbacks;
  }
  return ConfigIssue::None;
}

// Factors H for the hard QP and blockdiag(H, slack_weight) for the soft one.
template <int N, typename Scalar, int MaxObstacles>
ConfigIssue Planner<N, Scalar, MaxObstacles>::factor() {
  if (hard_.setHessian(cost_.hessian) != QpStatus::Optimal) return ConfigIssue::Hessian;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> soft_hessian =
      Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>::Zero(num_inputs + 1,
                                                                  num_inputs + 1);
  soft_hessian.topLeftCorner(num_inputs, num_inputs) = cost_.hessian;
  soft_hessian(num_inputs, num_inputs) = config_.slack_weight;
  if (soft_.setHessian(soft_hessian) != QpStatus::Optimal) return ConfigIssue::Hessian;
  for (Eigen::Index j = 0; j < prediction_.position_from_input.rows(); ++j) {
    hard_.multiplyByHessianInverse(prediction_.position_from_input.row(j).transpose(),
                                   hinv_phi_t_.col(j));
  }
  return ConfigIssue::None;
}

template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::buildBounds() {
  for (int i = 0; i < num_inputs; ++i) {
    lower_(i) = config_.input_lower(i % 3);
    upper_(i) = config_.input_upper(i % 3);
  }
  soft_lower_.head(num_inputs) = lower_;
  soft_upper_.head(num_inputs) = upper_;
  soft_lower_(num_inputs) = Scalar(0);
  soft_upper_(num_inputs) = std::numeric_limits<Scalar>::infinity();
}

template <int N, typename Scalar, int MaxObstacles>
template <typename DerivedQ, typename DerivedR, typename DerivedS>
PlannerStatus Planner<N, Scalar, MaxObstacles>::setWeightMatrices(
    const Eigen::MatrixBase<DerivedQ>& q, const Eigen::MatrixBase<DerivedR>& r,
    const Eigen::MatrixBase<DerivedS>& s) {
  if (config_issue_ != ConfigIssue::None && config_issue_ != ConfigIssue::Hessian) {
    return PlannerStatus::InvalidConfig;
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
  if (issue != ConfigIssue::None) return PlannerStatus::InvalidConfig;
  buildCost(prediction_, q, r, s, cost_);
  config_issue_ = factor();
  config_status_ = config_issue_ == ConfigIssue::None ? PlannerStatus::Success
                                                      : PlannerStatus::InvalidConfig;
  return config_status_;
}

template <int N, typename Scalar, int MaxObstacles>
template <typename Container>
PlannerStatus Planner<N, Scalar, MaxObstacles>::setObstacles(const Container& obstacles) {
  int count = 0;
  for (const auto& o : obstacles) {
    if (!isValid(o) || ++count > MaxObstacles) return PlannerStatus::InvalidObstacle;
  }
  num_obstacles_ = 0;
  for (const auto& o : obstacles) obstacles_[static_cast<std::size_t>(num_obstacles_++)] = o;
  return PlannerStatus::Success;
}

template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::reset() {
  smoother_.reset();
  previous_input_.setZero();
  has_plan_ = false;
  result_ = Result{};
  detail::allocate(result_.planned_inputs, input_size, N);
  detail::allocate(result_.predicted_states, state_size, N);
}

// ---------------------------------------------------------------- step

template <int N, typename Scalar, int MaxObstacles>
template <typename DerivedRef>
PlannerStatus Planner<N, Scalar, MaxObstacles>::step(
    const StateVector& measured, const Eigen::MatrixBase<DerivedRef>& reference) {
  const auto start = config_.measure_time ? std::chrono::steady_clock::now()
                                           : std::chrono::steady_clock::time_point{};
  result_.fallback = Fallback::None;
  result_.num_rows = 0;
  result_.qp_solves = 0;
  result_.qp = QpInfo<Scalar>{};
  row_overflow_ = false;

  // Refused inputs: brake from the best state we have, never plan from NaN.
  PlannerStatus refused = PlannerStatus::Success;
  if (config_issue_ != ConfigIssue::None) {
    refused = PlannerStatus::InvalidConfig;
  } else if (!measured.allFinite()) {
    refused = PlannerStatus::InvalidState;
  } else if (!loadReference(reference)) {
    refused = PlannerStatus::InvalidReference;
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
    if (config_issue_ == ConfigIssue::None) {
      finishStep(substitute);
    } else {
      // No model to roll out with: publish the braking command alone.
      result_.command = inputs_.template head<3>();
      for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = result_.command;
      result_.predicted_states.setZero();
      for (int i = 0; i < N; ++i) result_.predicted_states.col(i) = substitute;
    }
    return refused;
  }

  // Near a sphere: within the activation distance, or one step's travel of it.
  bool inside = false;
  bool near = false;
  const Scalar reach = config_.activation_margin +
                       measured.template tail<3>().norm() * config_.sampling_time;
  for (int o = 0; o < num_obstacles_; ++o) {
    const auto& ob = obstacles_[static_cast<std::size_t>(o)];
    const Scalar distance = (measured.template head<3>() - ob.centre).norm();
    inside = inside || distance < ob.radius;
    near = near || distance < ob.radius + reach;
  }

  // APS (eq. 20–21) picks the state to plan from; near a sphere, the truth.
  result_.smoothing = smoother_.select(measured, near && config_.aps_measured_near_obstacles);
  const StateVector x0 = result_.smoothing.fed_state;
  fillGradient(x0);

  linearisationPoints(x0);
  collectRows(x0);

  PlannerStatus status = PlannerStatus::Success;
  bool solved = !inside && solveHard(has_plan_);
  if (solved) {
    // Rows for samples that the plan still puts inside a sphere (exact
    // distance), each solved again from the last active set, within budget.
    for (int refinement = 0;; ++refinement) {
      rollOut(x0, inputs_);
      if (clearance() >= -detail::intrusionTolerance<Scalar>()) break;
      if (refinement == config_.max_refinements) {
        status = PlannerStatus::RefinementBudgetExhausted;
        break;
      }
      if (addRowsForIntrusions(x0) == 0) {
        status = PlannerStatus::RowCapacityExceeded;
        break;
      }
      if (!solveHard(true)) {
        solved = false;
        break;
      }
    }
  }
  if (!solved) {
    if (solveSoft()) {
      result_.fallback = Fallback::SoftRows;
      status = inside ? PlannerStatus::InsideObstacle : PlannerStatus::ObstaclesSoftened;
    } else if (has_plan_) {
      usePreviousPlan();
      status = PlannerStatus::PreviousPlanUsed;
    } else {
      brake(x0);
      status = PlannerStatus::Braking;
    }
  }
  if (status == PlannerStatus::Success && row_overflow_) status = PlannerStatus::RowCapacityExceeded;
  result_.status = status;
  finishStep(x0);
  if (config_.measure_time) {
    result_.solve_time_us = std::chrono::duration<Scalar, std::micro>(
                                std::chrono::steady_clock::now() - start)
                                .count();
  }
  return status;
}

template <int N, typename Scalar, int MaxObstacles>
template <typename DerivedRef>
bool Planner<N, Scalar, MaxObstacles>::loadReference(const Eigen::MatrixBase<DerivedRef>& ref) {
  if (ref.rows() == position_size && ref.cols() == N) {
    for (int j = 0; j < N; ++j) reference_.template segment<3>(3 * j) = ref.col(j);
  } else if (ref.rows() == position_size * N && ref.cols() == 1) {
    for (int i = 0; i < position_size * N; ++i) reference_(i) = ref(i, 0);
  } else {
    return false;
  }
  return detail::allFinite(reference_);
}

// f = F_x x̄₀ + F_r Y_d + F_u u_prev (eq. 11 differentiated; see cost.hpp).
template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::fillGradient(const StateVector& x0) {
  gradient_.noalias() = cost_.gradient_from_state * x0;
  gradient_.noalias() += cost_.gradient_from_reference * reference_;
  gradient_.noalias() += cost_.gradient_from_previous_input * previous_input_;
}

// The point at which each current sample's row is linearised: the previous
// plan at the same absolute time (ŷ[i|k] ↔ ŷ[i+1|k−1]); beyond the previous
// horizon, its last state extrapolated one step at constant velocity; before
// any plan, the unforced prediction C A^i x̄₀.
template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::linearisationPoints(const StateVector& x0) {
  const Scalar h = config_.sampling_time;
  for (int i = 1; i <= N; ++i) {
    if (!has_plan_) {
      points_.col(i - 1) = x0.template head<3>() + Scalar(i) * h * x0.template tail<3>();
    } else if (i < N) {
      points_.col(i - 1) = plan_states_.col(i).template head<3>();
    } else {
      points_.col(i - 1) = plan_states_.col(N - 1).template head<3>() +
                           h * plan_states_.col(N - 1).template tail<3>();
    }
  }
}

template <int N, typename Scalar, int MaxObstacles>
Position<Scalar> Planner<N, Scalar, MaxObstacles>::centreAt(int obstacle, int sample) const {
  const auto& ob = obstacles_[static_cast<std::size_t>(obstacle)];
  return ob.centre + (Scalar(sample) * config_.sampling_time) * ob.velocity;
}

// Appends the row nᵀ(ŷ[i|k] − Oᵢ) ≥ r with ŷ[i|k] = C A^i x̄₀ + Φᵢ Û (eq. 14):
// a = nᵀΦᵢ (only the first 3i inputs reach sample i), lA = r + nᵀ(Oᵢ − C A^i x̄₀).
template <int N, typename Scalar, int MaxObstacles>
bool Planner<N, Scalar, MaxObstacles>::addRow(int obstacle, int sample,
                                              const Position<Scalar>& point,
                                              const StateVector& x0) {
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
  const int first_row = position_size * (sample - 1);
  rows_t_.col(k).setZero();
  for (int c = 0; c < input_size * sample; ++c) {
    rows_t_(c, k) = normal.dot(prediction_.position_from_input.template block<position_size, 1>(
        first_row, c));
  }
  const Position<Scalar> free_position =
      prediction_.position_from_state.template middleRows<position_size>(first_row) * x0;
  row_lower_(k) = obstacles_[static_cast<std::size_t>(obstacle)].radius +
                  normal.dot(centre - free_position);
  row_directions_.col(k).noalias() =
      hinv_phi_t_.middleCols(first_row, position_size) * normal;
  result_.rows[static_cast<std::size_t>(k)] = ObstacleRowInfo{obstacle, sample};
  ++result_.num_rows;
  return true;
}

// Rows from the previous plan (eq. 12): a sample within radius + margin of a
// centre gets one; the first-collision policy keeps only the earliest.
template <int N, typename Scalar, int MaxObstacles>
int Planner<N, Scalar, MaxObstacles>::collectRows(const StateVector& x0) {
  const Scalar reach = config_.activation_margin;
  for (int o = 0; o < num_obstacles_; ++o) {
    const Scalar radius = obstacles_[static_cast<std::size_t>(o)].radius;
    for (int i = 1; i <= N; ++i) {
      const Position<Scalar> point = points_.col(i - 1);
      if ((point - centreAt(o, i)).norm() >= radius + reach) continue;
      addRow(o, i, point, x0);
      if (config_.row_policy == ObstacleRowPolicy::FirstCollision) break;
    }
  }
  return result_.num_rows;
}

// Rows for samples of the current plan that are inside a sphere, linearised
// at those samples. Returns how many were added.
template <int N, typename Scalar, int MaxObstacles>
int Planner<N, Scalar, MaxObstacles>::addRowsForIntrusions(const StateVector& x0) {
  int added = 0;
  for (int o = 0; o < num_obstacles_; ++o) {
    const Scalar radius = obstacles_[static_cast<std::size_t>(o)].radius;
    for (int i = 1; i <= N; ++i) {
      const Position<Scalar> point = result_.predicted_states.col(i - 1).template head<3>();
      if ((point - centreAt(o, i)).norm() - radius >= -detail::intrusionTolerance<Scalar>()) {
        continue;
      }
      if (!addRow(o, i, point, x0)) return added;
      ++added;
    }
  }
  return added;
}

template <int N, typename Scalar, int MaxObstacles>
Scalar Planner<N, Scalar, MaxObstacles>::clearance() const {
  Scalar least = std::numeric_limits<Scalar>::infinity();
  for (int o = 0; o < num_obstacles_; ++o) {
    const Scalar radius = obstacles_[static_cast<std::size_t>(o)].radius;
    for (int i = 1; i <= N; ++i) {
      const Scalar d =
          (result_.predicted_states.col(i - 1).template head<3>() - centreAt(o, i)).norm();
      least = std::min(least, d - radius);
    }
  }
  return least;
}

// x̂ᵢ₊₁ = A x̂ᵢ + B ûᵢ from x̄₀: the plan's states, O(N) rather than B'Û.
template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::rollOut(const StateVector& x0,
                                               const InputsVector& inputs) {
  StateVector x = x0;
  for (int i = 0; i < N; ++i) {
    x = stepModel<Scalar>(x, inputs.template segment<3>(3 * i), config_.sampling_time);
    result_.predicted_states.col(i) = x;
  }
}

// The step QP (eq. 19) with hard rows. With `warm`, starts from the last
// active set moved one stage forward (the receding horizon), rows assumed active.
template <int N, typename Scalar, int MaxObstacles>
bool Planner<N, Scalar, MaxObstacles>::solveHard(bool warm) {
  const int m = result_.num_rows;
  if (warm) {
    const auto& last = hard_.activeSet();
    const bool same_step = result_.qp_solves > 0;
    if (same_step) {
      // A refinement: the rows so far keep their sides, new ones start active.
      warm_.head(num_inputs) = last.head(num_inputs);
      for (int k = 0; k < max_rows; ++k) {
        const bool known = k < hard_.numRows();
        warm_(num_inputs + k) = k >= m ? static_cast<signed char>(0)
                                : known ? last(num_inputs + k)
                                        : static_cast<signed char>(QpSide::Lower);
      }
    } else {
      // A new step: bounds move one stage forward (the last stage repeats);
      // a row takes the side its predecessor at the same absolute time had.
      for (int i = 0; i < num_inputs; ++i) {
        warm_(i) = last(i < num_inputs - input_size ? i + input_size : i);
      }
      for (int k = 0; k < max_rows; ++k) warm_(num_inputs + k) = 0;
      for (int k = 0; k < m; ++k) {
        const ObstacleRowInfo& row = result_.rows[static_cast<std::size_t>(k)];
        for (int j = 0; j < last_num_rows_; ++j) {
          const ObstacleRowInfo& before = last_rows_[static_cast<std::size_t>(j)];
          if (before.obstacle == row.obstacle && before.sample == row.sample + 1) {
            warm_(num_inputs + k) = last_row_sides_[static_cast<std::size_t>(j)];
          }
        }
      }
    }
    hard_.setWarmStart(warm_);
  }
  const QpStatus status =
      hard_.solveWithDirections(gradient_, lower_, upper_, rows_t_.leftCols(m).transpose(),
                                row_lower_.head(m), row_upper_.head(m), row_directions_.leftCols(m));
  ++result_.qp_solves;
  result_.qp = hard_.info();
  if (status != QpStatus::Optimal) return false;
  inputs_ = hard_.solution();
  return true;
}

// The soft QP over (Û, s): min ½ÛᵀHÛ + fᵀÛ + ½ w s² + ρ s with every row
// relaxed to aÛ + s ≥ lA and s ≥ 0. With ρ above the rows' multipliers the
// penalty is exact: a feasible hard QP gives s = 0 and the same Û.
template <int N, typename Scalar, int MaxObstacles>
bool Planner<N, Scalar, MaxObstacles>::solveSoft() {
  const int m = result_.num_rows;
  soft_gradient_.head(num_inputs) = gradient_;
  soft_gradient_(num_inputs) = config_.slack_penalty;
  soft_rows_t_.topLeftCorner(num_inputs, m) = rows_t_.leftCols(m);
  soft_rows_t_.row(num_inputs).head(m).setConstant(Scalar(1));
  // H_soft = blockdiag(H, w), so H_soft⁻¹[a 1]ᵀ = (H⁻¹aᵀ, 1/w).
  soft_directions_.topLeftCorner(num_inputs, m) = row_directions_.leftCols(m);
  soft_directions_.row(num_inputs).head(m).setConstant(Scalar(1) / config_.slack_weight);
  const QpStatus status =
      soft_.solveWithDirections(soft_gradient_, soft_lower_, soft_upper_,
                                soft_rows_t_.leftCols(m).transpose(), row_lower_.head(m),
                                row_upper_.head(m), soft_directions_.leftCols(m));
  ++result_.qp_solves;
  result_.qp = soft_.info();
  if (status != QpStatus::Optimal) return false;
  inputs_ = soft_.solution().head(num_inputs);
  return true;
}

template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::usePreviousPlan() {
  result_.fallback = Fallback::PreviousPlan;
  inputs_.head(num_inputs - input_size) = plan_inputs_.tail(num_inputs - input_size);
  inputs_.template tail<input_size>() = plan_inputs_.template tail<input_size>();
}

// Braking: u = clamp(−v / braking_time) held over the horizon.
template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::brake(const StateVector& state) {
  result_.fallback = Fallback::Braking;
  const InputVector u = clampInput(-state.template tail<3>() / config_.braking_time);
  for (int i = 0; i < N; ++i) inputs_.template segment<3>(3 * i) = u;
}

template <int N, typename Scalar, int MaxObstacles>
typename Planner<N, Scalar, MaxObstacles>::InputVector
Planner<N, Scalar, MaxObstacles>::clampInput(const InputVector& u) const {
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
template <int N, typename Scalar, int MaxObstacles>
void Planner<N, Scalar, MaxObstacles>::finishStep(const StateVector& x0) {
  // Clamp every input into the bounds: a QP answer is already inside up to
  // its tolerance; a fallback plan is made so here.
  for (int i = 0; i < N; ++i) {
    inputs_.template segment<3>(3 * i) = clampInput(inputs_.template segment<3>(3 * i));
  }
  rollOut(x0, inputs_);
  for (int i = 0; i < N; ++i) result_.planned_inputs.col(i) = inputs_.template segment<3>(3 * i);
  result_.command = inputs_.template head<3>();
  result_.min_clearance = clearance();
  previous_input_ = result_.command;
  last_num_rows_ = result_.num_rows;
  for (int k = 0; k < result_.num_rows; ++k) {
    last_rows_[static_cast<std::size_t>(k)] = result_.rows[static_cast<std::size_t>(k)];
    last_row_sides_[static_cast<std::size_t>(k)] =
        result_.fallback == Fallback::None ? hard_.activeSet()(num_inputs + k)
                                           : static_cast<signed char>(0);
  }
  plan_inputs_ = inputs_;
  plan_states_ = result_.predicted_states;
  has_plan_ = true;
  smoother_.remember(result_.predicted_states.col(0));
  // Constant-velocity obstacles move on to the next step's time.
  for (int o = 0; o < num_obstacles_; ++o) {
    auto& ob = obstacles_[static_cast<std::size_t>(o)];
    ob.centre += config_.sampling_time * ob.velocity;
  }
}

}  // namespace mpc
