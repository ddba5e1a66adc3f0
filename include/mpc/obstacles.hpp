// Spherical obstacles and their on-demand, Taylor-linearised avoidance rows
// (paper eq. 12–15): ‖y − O‖ ≥ r becomes the tangent half-space nᵀ(y − O) ≥ r.
#pragma once

#include <mpc/model.hpp>

#include <cmath>
#include <limits>

namespace mpc {

/// A sphere to stay out of. Its centre moves with constant velocity: at
/// horizon sample i of the current step it is centre + i·h·velocity, and the
/// planner advances `centre` by h·velocity after every step.
template <typename Scalar>
struct Obstacle {
  Position<Scalar> centre = Position<Scalar>::Zero();    ///< at the current step, m
  Position<Scalar> velocity = Position<Scalar>::Zero();  ///< m/s, world frame
  Scalar radius = Scalar(0.25);                          ///< safety radius r_min, m
};

/// Which predicted samples get a row (DESIGN.md §2, §6).
enum class ObstacleRowPolicy {
  /// The paper's: only the first sample of the previous plan within the
  /// activation distance. Neighbouring samples can cut into the sphere.
  FirstCollision,
  /// Every sample of the previous plan within the activation distance.
  EveryCollision,
};

constexpr const char* toString(ObstacleRowPolicy policy) {
  return policy == ObstacleRowPolicy::FirstCollision ? "first-collision" : "every-collision";
}

namespace detail {
/// ‖v‖ without overflow or underflow in the squares (a sphere 2⁶⁰⁰ m away
/// is 2⁶⁰⁰ m away, not infinitely far): the plain norm when its square is
/// comfortably normal and finite, else ‖v‖∞·‖v/‖v‖∞‖.
template <typename Derived>
typename Derived::Scalar safeNorm(const Eigen::MatrixBase<Derived>& v) {
  using Scalar = typename Derived::Scalar;
  const Scalar squared = v.squaredNorm();
  if (squared < std::numeric_limits<Scalar>::max() / Scalar(4) &&
      squared > std::numeric_limits<Scalar>::min() * Scalar(4)) {
    return std::sqrt(squared);
  }
  const Scalar scale = v.cwiseAbs().maxCoeff();
  if (!(scale > Scalar(0)) || !std::isfinite(scale)) return scale;
  return scale * (v / scale).norm();
}
}  // namespace detail

/// True when the obstacle is usable: finite, radius > 0.
template <typename Scalar>
bool isValid(const Obstacle<Scalar>& obstacle) {
  return obstacle.centre.allFinite() && obstacle.velocity.allFinite() &&
         std::isfinite(obstacle.radius) && obstacle.radius > Scalar(0);
}

/// Outward unit normal of the tangent plane through the point of the sphere
/// nearest to `point` (eq. 15: v = ŷ − O, normalised). The row nᵀ(y − O) ≥ r
/// equals the paper's vᵀy ≥ r·d − d² + vᵀŷ divided by d, and since ‖y − O‖ ≥
/// nᵀ(y − O) it is conservative: any y that meets it is at least r from O.
/// When the point is at the centre there is no direction; `fallback` (any
/// non-zero vector, normalised here) is used instead. Returns ‖point − O‖.
template <typename Scalar>
Scalar tangentNormal(const Position<Scalar>& point, const Position<Scalar>& centre,
                     const Position<Scalar>& fallback, Position<Scalar>& normal) {
  const Position<Scalar> offset = point - centre;
  const Scalar distance = detail::safeNorm(offset);
  // Below this the direction is noise: 1e-9 of the scale of the problem.
  const Scalar tiny = Scalar(1e-9) * (Scalar(1) + detail::safeNorm(centre));
  if (distance > tiny) {
    normal = offset / distance;
  } else {
    const Scalar fallback_norm = detail::safeNorm(fallback);
    normal = fallback_norm > tiny ? Position<Scalar>(fallback / fallback_norm)
                                  : Position<Scalar>::UnitZ();
  }
  return distance;
}

}  // namespace mpc
