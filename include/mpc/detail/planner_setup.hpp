// Planner set-up (member definitions, included at the end of <mpc/planner.hpp>):
// the configuration's checks, H (eq. 19) entry by entry and its factor, the
// input bounds (eq. 16), full weight matrices and the obstacle set.
#pragma once

#include <mpc/detail/dense.hpp>
#include <mpc/planner.hpp>
#include <mpc/qp/detail/precision.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc {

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
      !std::isfinite(
          reach * reach *
          std::max(c.input_lower.cwiseAbs().maxCoeff(), c.input_upper.cwiseAbs().maxCoeff()))) {
    return ConfigIssue::InputBounds;
  }
  if (!std::isfinite(c.aps_threshold) || !(c.aps_threshold >= Scalar(0))) {
    return ConfigIssue::ApsThreshold;
  }
  if (!std::isfinite(c.activation_margin) || !(c.activation_margin >= Scalar(0))) {
    return ConfigIssue::ActivationMargin;
  }
  // An enum field cast from an out-of-range integer (a config read from a file, say).
  if ((c.row_policy != ObstacleRowPolicy::FirstCollision &&
       c.row_policy != ObstacleRowPolicy::EveryCollision) ||
      (c.infeasible_rows != InfeasibleRows::Soften && c.infeasible_rows != InfeasibleRows::Drop) ||
      (c.smoothing != SmoothingMode::Asynchronous && c.smoothing != SmoothingMode::Continuous)) {
    return ConfigIssue::Option;
  }
  if (!positive(c.slack_penalty) || !positive(c.slack_weight) || !positive(c.braking_time) ||
      c.max_refinements < 0 || c.max_plan_reuse < 0) {
    return ConfigIssue::Fallbacks;
  }
  const QpSettings<Scalar>& qp = c.qp;
  if (c.active_set_budget < 0 || qp.max_iterations < 0 || qp.max_rebuilds < 0 ||
      qp.refinement_steps < 0 || !positive(qp.primal_tolerance) || !positive(qp.dual_tolerance) ||
      !positive(qp.inaccurate_ratio) || !positive(qp.pivot_tolerance) ||
      !positive(qp.max_condition)) {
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
  const Scalar difference = gap == 0   ? Scalar(j + 1 < N ? 2 : 1)
                            : gap == 1 ? Scalar(-1)
                                       : Scalar(0);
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
// then forms H⁻¹Φᵀ, per axis unless the weights are full. qp.max_condition
// judges H alone: the slack's block, of the size its weight gives, would
// otherwise refuse weights that are only scaled (H's condition number is
// scale-free). Set-up: the scratch vectors may allocate (N > 52 in double).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
ConfigIssue Planner<N, Scalar, MaxObstacles, MaxRows>::factor() {
  const auto entry = [this](Eigen::Index i, Eigen::Index j) {
    if (i == slack || j == slack) return i == j ? config_.slack_weight : Scalar(0);
    return hessianEntry(static_cast<int>(i), static_cast<int>(j));
  };
  using Dense = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  qp_.settings = config_.qp;
  qp_.settings.max_condition = std::numeric_limits<Scalar>::infinity();
  if (!succeeded(qp_.setHessian(Dense::NullaryExpr(qp_vars, qp_vars, entry)))) {
    return ConfigIssue::Hessian;
  }
  QpVector row, image;
  detail::allocate(row, qp_vars, 1);
  detail::allocate(image, qp_vars, 1);
  // cond₁(H) = ‖H‖₁‖H⁻¹‖₁, the columns of H⁻¹ one product each.
  Scalar norm_h = Scalar(0);
  Scalar norm_hinv = Scalar(0);
  for (int j = 0; j < num_inputs; ++j) {
    Scalar column = Scalar(0);
    for (int i = 0; i < num_inputs; ++i) column += std::abs(hessianEntry(i, j));
    norm_h = std::max(norm_h, column);
    row.setZero();
    row(j) = Scalar(1);
    qp_.multiplyByHessianInverse(row, image);
    norm_hinv = std::max(norm_hinv, image.head(num_inputs).cwiseAbs().sum());
  }
  if (!(norm_h * norm_hinv <= config_.qp.max_condition)) return ConfigIssue::Hessian;
  // Row 3c + a of Φ (sample c + 1, axis a) is φ_{c−j} at inputs 3j + a, j ≤ c.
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
  // Symmetric to rounding, relative to M's largest entry (any scale: scaling Q,
  // R and S together only scales H); then its symmetric part, which the cost
  // uses throughout. Definiteness by Cholesky: M > 0 if M factors; M ≥ 0 if
  // M + δI factors for a δ of rounding size relative to M's scale (the zero
  // matrix is ≥ 0).
  const auto check = [](const auto& m, bool strictly, Dense& symmetric) {
    if (m.rows() != num_inputs || m.cols() != num_inputs || !m.allFinite()) return false;
    const Dense dense = m;
    const Scalar scale = dense.cwiseAbs().maxCoeff();
    if (!(scale > Scalar(0))) {
      symmetric = dense;
      return !strictly;
    }
    const Scalar asymmetry = detail::byPrecision<Scalar>(1e-9, 1e-5) * scale;
    if ((dense - dense.transpose()).cwiseAbs().maxCoeff() > asymmetry) return false;
    symmetric = Scalar(0.5) * (dense + dense.transpose());
    Dense factor = symmetric;
    if (!strictly) {
      factor.diagonal().array() += Scalar(1e3) * std::numeric_limits<Scalar>::epsilon() * scale;
    }
    return detail::choleskyInPlace(factor);
  };
  Dense q_symmetric, r_symmetric, s_symmetric;
  const ConfigIssue issue = !check(q, false, q_symmetric)   ? ConfigIssue::TrackingWeight
                            : !check(r, true, r_symmetric)  ? ConfigIssue::InputWeight
                            : !check(s, false, s_symmetric) ? ConfigIssue::InputChangeWeight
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
  detail::condensedCost<Scalar>(phi_full, free_positions, q_symmetric, r_symmetric, s_symmetric,
                                full.hessian, full.from_state, full.from_reference,
                                full.from_previous_input);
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
  for (const auto& o : obstacles) {
    moving_[static_cast<std::size_t>(num_obstacles_)] = !(o.velocity.array() == Scalar(0)).all();
    obstacles_[static_cast<std::size_t>(num_obstacles_++)] = o;
  }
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

}  // namespace mpc
