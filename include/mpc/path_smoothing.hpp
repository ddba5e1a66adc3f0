// Asynchronous Path Smoothing (paper eq. 20–21): feed the MPC its own
// one-step prediction until the measured position drifts ē away from it.
#pragma once

#include <mpc/detail/safe_norm.hpp>
#include <mpc/model.hpp>

#include <cmath>
#include <limits>

namespace mpc {

/// APS, or CPS (Continuous Path Smoothing: always the measured state).
enum class SmoothingMode { Asynchronous, Continuous };

constexpr const char* toString(SmoothingMode mode) {
  switch (mode) {
    case SmoothingMode::Asynchronous: return "aps";
    case SmoothingMode::Continuous: return "cps";
  }
  return "unknown";
}

/// What the smoother decided for one step.
template <typename Scalar>
struct SmoothingDecision {
  State<Scalar> fed_state = State<Scalar>::Zero();  ///< x̄[0|k], the state the MPC plans from
  Scalar error = Scalar(0);  ///< e[k] = ‖ȳ[k] − ŷ[1|k−1]‖ (eq. 20), 0 on the first step, finite
  bool fed_measured = true;  ///< x̄[0|k] is the measurement (else the prediction)
  bool reset = false;        ///< APS switched to the measurement because e[k] ≥ ē
  /// APS fed the measurement although e[k] < ē, because the vehicle is near a
  /// safety sphere (the planner's PlannerConfig::aps_measured_near_obstacles).
  bool near_obstacle = false;
};

/// Chooses the state given to the MPC (eq. 21):
///
///     x̄[0|k] = x̄[k]        if e[k] ≥ ē, on the first step, or in CPS mode
///              x̂[1|k−1]    otherwise.
///
/// Note what this does to a real disturbance: while APS feeds its own
/// prediction the error grows each step until it crosses ē, so the reaction
/// comes later, not smaller. Against zero-mean measurement noise below ē it
/// removes the input jitter CPS would show.
template <typename Scalar>
class PathSmoother {
 public:
  PathSmoother() = default;
  PathSmoother(Scalar threshold, SmoothingMode mode) : threshold_(threshold), mode_(mode) {}

  /// Decides for this step. `measured` must be finite (the planner checks).
  /// `near_obstacle`: feed the measurement even when e[k] < ē (beyond the
  /// paper: near a sphere the plan must start where the vehicle is).
  SmoothingDecision<Scalar> select(const State<Scalar>& measured,
                                   bool near_obstacle = false) const {
    SmoothingDecision<Scalar> decision;
    decision.fed_state = measured;
    if (!has_prediction_) return decision;  // first step: nothing to compare with
    // The plain norm, unless its square overflowed; a difference beyond the
    // range (positions near ±max) reports the largest finite error.
    constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
    const auto difference = measured.template head<3>() - prediction_.template head<3>();
    Scalar error = difference.norm();
    if (!(error < inf)) error = detail::safeNorm(difference);
    decision.error = error < inf ? error : std::numeric_limits<Scalar>::max();
    if (mode_ == SmoothingMode::Continuous) return decision;
    if (decision.error >= threshold_) {
      decision.reset = true;
    } else if (near_obstacle) {
      decision.near_obstacle = true;
    } else {
      decision.fed_state = prediction_;
      decision.fed_measured = false;
    }
    return decision;
  }

  /// Remembers x̂[1|k], the plan's first predicted state, for the next step.
  void remember(const State<Scalar>& next_predicted) {
    prediction_ = next_predicted;
    has_prediction_ = true;
  }

  /// Forgets the prediction: the next step uses the measurement.
  void reset() { has_prediction_ = false; }

  Scalar threshold() const { return threshold_; }
  SmoothingMode mode() const { return mode_; }

 private:
  State<Scalar> prediction_ = State<Scalar>::Zero();
  Scalar threshold_ = Scalar(0.3);
  SmoothingMode mode_ = SmoothingMode::Asynchronous;
  bool has_prediction_ = false;
};

}  // namespace mpc
