// Spherical obstacles and their on-demand, Taylor-linearised avoidance rows
// (paper eq. 12–15): ‖y − O‖ ≥ r becomes the tangent half-space nᵀ(y − O) ≥ r.
#pragma once

#include <mpc/detail/safe_norm.hpp>
#include <mpc/model.hpp>
#include <mpc/qp/detail/precision.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace mpc {

/// A sphere to stay out of. Its centre moves with constant velocity: at
/// absolute time t it is centre + (t − time)·velocity, so at horizon sample i
/// of a step at t, centre + (t + i·h − time)·velocity.
template <typename Scalar>
struct Obstacle {
  Position<Scalar> centre = Position<Scalar>::Zero();    ///< at `time`, m
  Position<Scalar> velocity = Position<Scalar>::Zero();  ///< m/s, world frame
  Scalar radius = Scalar(0.25);                          ///< safety radius r_min, m
  /// When `centre` held, s, on the clock of Planner::step (whose untimed call
  /// counts h per call from 0 at the first step; reset() keeps the clock);
  /// empty: at the time of the next step after setObstacles().
  std::optional<Scalar> time;
};

/// Which predicted samples get a row (docs/design.md §2, §6).
enum class ObstacleRowPolicy {
  /// The paper's: only the first sample of the previous plan within the
  /// activation distance. Neighbouring samples can cut into the sphere.
  FirstCollision,
  /// Every sample of the previous plan within the activation distance.
  EveryCollision,
};

constexpr const char* toString(ObstacleRowPolicy policy) {
  switch (policy) {
    case ObstacleRowPolicy::FirstCollision: return "first-collision";
    case ObstacleRowPolicy::EveryCollision: return "every-collision";
  }
  return "unknown";
}

/// True when the obstacle is usable: finite, radius > 0.
template <typename Scalar>
bool isValid(const Obstacle<Scalar>& obstacle) {
  return obstacle.centre.allFinite() && obstacle.velocity.allFinite() &&
         std::isfinite(obstacle.radius) && obstacle.radius > Scalar(0) &&
         (!obstacle.time || std::isfinite(*obstacle.time));
}

namespace detail {
/// Whether a vector of this length, at the scale of `centre`, is too short to
/// have a direction: below about 10⁷ units of rounding in double (10 in
/// float) its direction is rounding noise. True for NaN.
template <typename Scalar>
bool directionless(Scalar length, const Position<Scalar>& centre) {
  return !(length > byPrecision<Scalar>(1e-9, 1e-6) * (Scalar(1) + safeNorm(centre)));
}
}  // namespace detail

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
  if (!detail::directionless(distance, centre)) {
    normal = offset / distance;
  } else {
    const Scalar fallback_norm = detail::safeNorm(fallback);
    normal = !detail::directionless(fallback_norm, centre)
                 ? Position<Scalar>(fallback / fallback_norm)
                 : Position<Scalar>::UnitZ();
  }
  return distance;
}

// Continuous-time clearance (beyond the paper, which keeps only the samples
// outside). Over one step the model flies p(τ) = pᵢ + vᵢτ + ½uᵢτ², τ ∈ [0, h],
// relative to a constant-velocity centre as well. Against the chord
// c(τ) = pᵢ + (pᵢ₊₁ − pᵢ)τ/h it deviates by p(τ) − c(τ) = ½uᵢτ(τ − h), at most
// ‖uᵢ‖h²/8 (at τ = h/2). A chord whose ends a, b (taken from the centre) are
// at least R from it stays at least √(R² − L²/4) away, L = ‖b − a‖:
//     ‖(1−t)a + tb‖² = (1−t)‖a‖² + t‖b‖² − t(1−t)L² ≥ R² − L²/4.
// So the path keeps r from the centre when both samples keep
//     R = √((r + ū h²/8)² + L²/4),   ū ≥ ‖uᵢ‖,
// the radius an obstacle row enforces (inflatedRadius), and a plan is checked
// segment by segment with the exact chord distance minus ‖uᵢ‖h²/8
// (pathClearanceBound).

/// Largest distance between the model's path over one step and the chord of
/// its two samples, for an acceleration of norm `input_norm` over `h`.
template <typename Scalar>
Scalar chordDeviation(Scalar input_norm, Scalar h) {
  return input_norm * h * h / Scalar(8);
}

/// Radius R that keeps both samples of a step of chord length `chord` far
/// enough out for the path between them to keep `radius` (`deviation`:
/// chordDeviation of the largest input).
template <typename Scalar>
Scalar inflatedRadius(Scalar radius, Scalar deviation, Scalar chord) {
  return detail::safeNorm(Eigen::Matrix<Scalar, 2, 1>(radius + deviation, chord / Scalar(2)));
}

namespace detail {
/// The point of the segment [a, b] nearest the origin, computed on a, b
/// scaled by their largest entry so that no square overflows or underflows
/// (NaN when an end is not finite).
template <typename Scalar>
Position<Scalar> closestToOrigin(const Position<Scalar>& a, const Position<Scalar>& b) {
  const Scalar scale = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
  if (!(scale > Scalar(0)) || !std::isfinite(scale)) {
    return scale == Scalar(0)
               ? Position<Scalar>::Zero()
               : Position<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  }
  const Position<Scalar> sa = a / scale;
  const Position<Scalar> chord = b / scale - sa;
  const Scalar length2 = chord.squaredNorm();
  Scalar t = length2 > Scalar(0) ? -sa.dot(chord) / length2 : Scalar(0);
  t = std::min(Scalar(1), std::max(Scalar(0), t));
  return scale * (sa + t * chord);
}

template <typename Scalar>
Scalar segmentDistanceToOrigin(const Position<Scalar>& a, const Position<Scalar>& b) {
  return safeNorm(closestToOrigin(a, b));
}
}  // namespace detail

/// A lower bound on the distance between a moving centre and the model's path
/// over one step: the chord of the relative positions at its start and end
/// (`from`, `to`, each a position minus the centre at that time) at its
/// closest, less the chord deviation of the step's input.
template <typename Scalar>
Scalar pathClearanceBound(const Position<Scalar>& from, const Position<Scalar>& to,
                          Scalar deviation) {
  return detail::segmentDistanceToOrigin(from, to) - deviation;
}

}  // namespace mpc
