// Planner obstacle rows (member definitions, included at the end of
// <mpc/planner.hpp>): linearisation points, the rows of eq. 12–15 and the
// refinements' rows, and the plan's clearance (continuous or at samples).
#pragma once

#include <mpc/detail/receding_horizon.hpp>
#include <mpc/planner.hpp>
#include <mpc/qp/detail/precision.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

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

// The point at which each current sample's row is linearised: the previous
// plan at the same absolute time (ŷ[i|k] ↔ ŷ[i+1|k−1] when called h apart);
// beyond the previous horizon, its last state extrapolated at constant
// velocity; before any plan, the unforced prediction C A^i x̄₀.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
void Planner<N, Scalar, MaxObstacles, MaxRows>::linearisationPoints(const StateVector& x0) {
  const Scalar h = config_.sampling_time;
  for (int i = 1; i <= N; ++i) {
    const int stages = elapsed_stages_ + i;
    if (!has_plan_) {
      points_.col(i - 1) = x0.template head<3>() + Scalar(i) * h * x0.template tail<3>();
    } else if (stages <= N && !(elapsed_fraction_ > Scalar(0))) {
      points_.col(i - 1) = plan_states_.col(stages - 1).template head<3>();  // a sample of it
    } else {
      points_.col(i - 1) = planAt(stages, elapsed_fraction_).template head<3>();
    }
  }
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Position<Scalar> Planner<N, Scalar, MaxObstacles, MaxRows>::centreAt(int obstacle,
                                                                     int sample) const {
  const auto& ob = obstacles_[static_cast<std::size_t>(obstacle)];
  if (!moving_[static_cast<std::size_t>(obstacle)]) return ob.centre;  // whatever the time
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

// A sample's own nearest point to the centre: with continuous clearance
// the nearest point of its two chords (relative to the moving centre, at the
// sample's time), else the sample itself.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Positions>
Position<Scalar> Planner<N, Scalar, MaxObstacles, MaxRows>::samplePoint(
    int obstacle, int sample, const Positions& position) const {
  if (!config_.continuous_clearance) return position(sample);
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

// Where to linearise the rows of a deep pass (deepPass), the steps first …
// last of the plan that enter one sphere: the point of its chords nearest
// the centre (with samples only, the pass's samples are inside, and the
// chord out of the last one counts too), relative to the moving centre.
// Every row of the pass takes it, so all push the same way, sideways. A
// pass through the centre itself has no side: it goes round horizontally
// across its chord there (across x for a vertical chord).
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Positions>
Position<Scalar> Planner<N, Scalar, MaxObstacles, MaxRows>::passOffset(
    int obstacle, int first, int last, const Positions& position) const {
  const auto relative = [&](int j) -> Position<Scalar> {
    return position(j) - centreAt(obstacle, j);
  };
  if (!config_.continuous_clearance && last < N) ++last;
  Position<Scalar> nearest = detail::closestToOrigin(relative(first - 1), relative(first));
  Position<Scalar> chord = relative(first) - relative(first - 1);
  for (int i = first + 1; i <= last; ++i) {
    const Position<Scalar> point = detail::closestToOrigin(relative(i - 1), relative(i));
    if (detail::safeNorm(point) < detail::safeNorm(nearest)) {
      nearest = point;
      chord = relative(i) - relative(i - 1);
    }
  }
  const Position<Scalar> centre = centreAt(obstacle, first);
  if (!detail::directionless(detail::safeNorm(nearest), centre)) return nearest;
  Position<Scalar> side(-chord(1), chord(0), Scalar(0));  // ẑ × chord
  if (detail::directionless(detail::safeNorm(side), centre)) {
    side = Position<Scalar>(Scalar(0), -chord(2), chord(1));  // x̂ × chord
  }
  const Scalar length = detail::safeNorm(side);
  if (detail::directionless(length, centre)) return nearest;  // no chord: addRow's fallback
  return side * ((Scalar(1) + detail::safeNorm(centre)) / length);
}

// Whether a pass, over its samples first … last, goes deeper than the
// outer quarter of the sphere (a sample's own point within 0.75 r of the
// centre): through or near the centre, where rows at the samples' own
// points push those before the centre back and those after it forward. A
// shallower pass grazes the surface (an arc along it, say), and a row at
// each sample's own point keeps it following the surface where one plane
// for the whole pass would push it off.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
template <typename Positions>
bool Planner<N, Scalar, MaxObstacles, MaxRows>::deepPass(int obstacle, int first, int last,
                                                         const Positions& position) const {
  const Scalar depth = Scalar(0.75) * obstacles_[static_cast<std::size_t>(obstacle)].radius;
  for (int j = first; j <= last; ++j) {
    const Position<Scalar> offset = samplePoint(obstacle, j, position) - centreAt(obstacle, j);
    if (!(detail::safeNorm(offset) >= depth)) return true;  // NaN too
  }
  return false;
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
                                                       const Position<Scalar>& point, Scalar radius,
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
  rows_t_(slack, k) = Scalar(0);
  slack_share_(k) = inside_[static_cast<std::size_t>(obstacle)]
                        ? Scalar(1) / Scalar(std::min(sample, max_slack_divisor))
                        : Scalar(1);
  row_lower_(k) = detail::obstacleRow(phi_, sample, normal, centre, radius, x0,
                                      config_.sampling_time, rows_t_.col(k).head(num_inputs));
  if (full_) {
    hard_directions_.col(k).head(num_inputs).noalias() =
        full_->hinv_phi_t.middleCols(input_size * (sample - 1), input_size) * normal;
  } else {
    // Stage by stage, its three entries next to each other (the normal's
    // components held, one store after another).
    const Scalar* x = axis_hinv_phi_t_.col(sample - 1).data();
    const Scalar* y = axis_hinv_phi_t_.col(N + sample - 1).data();
    const Scalar* z = axis_hinv_phi_t_.col(2 * N + sample - 1).data();
    const Scalar nx = normal(0), ny = normal(1), nz = normal(2);
    Scalar* direction = hard_directions_.col(k).data();
    for (int j = 0; j < N; ++j, direction += input_size) {
      direction[0] = nx * x[j];
      direction[1] = ny * y[j];
      direction[2] = nz * z[j];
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
  if (num_obstacles_ == 0 || (!has_plan_ && !config_.rows_at_first_step)) return;
  // Without extrapolation, only samples the previous plan covers (the last
  // one N − 1 when steps come h apart).
  const int covered = N - elapsed_stages_ - (elapsed_fraction_ > Scalar(0) ? 1 : 0);
  const int last = has_plan_ && !config_.extrapolate_last_sample ? covered : N;
  const auto position = [&](int j) -> Position<Scalar> {
    return j == 0 ? Position<Scalar>(x0.template head<3>()) : Position<Scalar>(points_.col(j - 1));
  };
  // The longest step of the trajectory bounds every chord (plus an
  // obstacle's drift): far samples are ruled out before R is computed. The
  // root of the largest square is the largest root (a rounded root is
  // monotonic), unless a square left the range where safeNorm takes it.
  Scalar longest = Scalar(0);
  if (config_.continuous_clearance) {
    Scalar square = Scalar(0);
    for (int i = 1; i <= N; ++i) {
      square = std::max(square, (position(i) - position(i - 1)).squaredNorm());
    }
    longest = std::sqrt(square);
    if (!(square < std::numeric_limits<Scalar>::max() / Scalar(4))) {
      longest = Scalar(0);
      for (int i = 1; i <= N; ++i) {
        longest = std::max(longest, detail::safeNorm(position(i) - position(i - 1)));
      }
    }
  }
  // Per obstacle, the distance beyond which no sample can get a row: R +
  // margin for any chord (R ≤ r + deviation + chord/2), and its square with
  // room for rounding (infinite when the square is not finite).
  constexpr auto count = static_cast<std::size_t>(MaxObstacles);
  std::array<Scalar, count> limit{};
  std::array<Scalar, count> far{};
  for (int o = 0; o < num_obstacles_; ++o) {
    const auto slot = static_cast<std::size_t>(o);
    const auto& ob = obstacles_[slot];
    const Scalar reach =
        longest + detail::safeNorm(Position<Scalar>(config_.sampling_time * ob.velocity));
    limit[slot] = ob.radius + deviation_ + reach / Scalar(2) + config_.activation_margin;
    far[slot] = Scalar(1.001) * limit[slot] * limit[slot];
  }
  std::array<bool, count> has_row{};
  for (int i = 1; i <= last; ++i) {
    const Position<Scalar> point = points_.col(i - 1);
    for (int o = 0; o < num_obstacles_; ++o) {
      const auto slot = static_cast<std::size_t>(o);
      if (config_.row_policy == ObstacleRowPolicy::FirstCollision && has_row[slot]) continue;
      const Position<Scalar> offset = point - centreAt(o, i);
      // By the squares first, exactly for what passes.
      if (far[slot] < std::numeric_limits<Scalar>::infinity() && offset.squaredNorm() > far[slot]) {
        continue;
      }
      const Scalar distance = detail::safeNorm(offset);
      if (!(distance < limit[slot])) continue;
      const Scalar radius = rowRadius(o, neighbourChord(o, i, position));
      if (distance >= radius + config_.activation_margin) continue;
      if (addRow(o, i, point, radius, x0)) has_row[slot] = true;
    }
  }
}

// Rows for the current plan where it enters a sphere, earliest first, for
// each pass (consecutive steps whose sample is inside, or with continuous
// clearance whose path may enter): at its samples inside, and with
// continuous clearance the one before, those closer than the radius their
// rows enforce (one of them is, or the chord bound would hold; sample 0, the
// start, is fixed). A shallow pass linearises each row at its sample's own
// point (samplePoint), a deep one (deepPass) all at the pass's nearest point
// (passOffset) or on the side of an overlapping sphere's pass still under
// way. Returns how many were added.
template <int N, typename Scalar, int MaxObstacles, int MaxRows>
int Planner<N, Scalar, MaxObstacles, MaxRows>::addRowsForIntrusions(const StateVector& x0) {
  const auto position = [&](int j) -> Position<Scalar> {
    return j == 0 ? Position<Scalar>(x0.template head<3>())
                  : Position<Scalar>(result_.predicted_states.col(j - 1).template head<3>());
  };
  const auto enters = [&](int o, int i) {
    const Scalar tolerance = surfaceTolerance(o);
    return config_.continuous_clearance ? segmentClearance(o, i, x0) < -tolerance
                                        : obstacles_[static_cast<std::size_t>(o)].radius -
                                                  detail::safeNorm(position(i) - centreAt(o, i)) >
                                              tolerance;
  };
  constexpr auto count = static_cast<std::size_t>(MaxObstacles);
  std::array<int, count> last_row{};  // sample; 0: none
  std::array<int, count> pass_end{};  // the last step of the current pass; 0: none
  std::array<Position<Scalar>, count> pass_offset{};
  std::array<bool, count> pass_deep{};  // one side for the pass, else each sample's own point
  int added = 0;
  for (int i = 1; i <= N; ++i) {
    for (int o = 0; o < num_obstacles_; ++o) {
      const auto slot = static_cast<std::size_t>(o);
      const int first = config_.continuous_clearance ? std::max(i - 1, 1) : i;
      if (i > pass_end[slot]) {
        if (!enters(o, i)) continue;
        int end = i;
        while (end < N && enters(o, end + 1)) ++end;
        pass_end[slot] = end;
        // From inside a sphere a pass is an escape: each sample's own point
        // pushes the plan out the way it goes.
        const bool escape =
            i == 1 && detail::safeNorm(position(0) - centreAt(o, 0)) < obstacles_[slot].radius;
        pass_deep[slot] = !escape && deepPass(o, first, end, position);
        pass_offset[slot] = passOffset(o, i, end, position);
        // Spheres that overlap as their rows enforce them leave no way
        // between them: a deep pass whose side points against that of an
        // overlapping sphere's pass still under way takes its side (rows
        // pushing towards each other would make the QP infeasible).
        const Scalar radius = rowRadius(o, neighbourChord(o, i, position));
        for (int other = 0; other < num_obstacles_ && pass_deep[slot]; ++other) {
          const auto at = static_cast<std::size_t>(other);
          if (other == o || pass_end[at] == 0 || pass_end[at] < i - 1) continue;
          const Scalar reach = radius + rowRadius(other, neighbourChord(other, i, position));
          if (detail::safeNorm(centreAt(o, i) - centreAt(other, i)) < reach &&
              pass_offset[slot].dot(pass_offset[at]) < Scalar(0)) {
            pass_offset[slot] = pass_offset[at];
            break;
          }
        }
      }
      for (int j = std::max(first, last_row[slot] + 1); j <= i; ++j) {
        const Scalar radius = rowRadius(o, neighbourChord(o, j, position));
        if (config_.continuous_clearance &&
            detail::safeNorm(position(j) - centreAt(o, j)) >= radius) {
          continue;
        }
        const Position<Scalar> point = pass_deep[slot]
                                           ? Position<Scalar>(centreAt(o, j) + pass_offset[slot])
                                           : samplePoint(o, j, position);
        if (!addRow(o, j, point, radius, x0)) return added;
        last_row[slot] = j;
        ++added;
      }
    }
  }
  return added;
}

template <int N, typename Scalar, int MaxObstacles, int MaxRows>
Scalar Planner<N, Scalar, MaxObstacles, MaxRows>::clearance(const StateVector& x0) const {
  if (num_obstacles_ == 0) return std::numeric_limits<Scalar>::infinity();
  // Per step of the plan, with continuous clearance: half its chord plus its
  // chord deviation, the most by which the path can come closer than the
  // nearer sample (the chord's nearest point is within half its length of an
  // end). Steps whose samples are far enough then need no exact bound.
  std::array<Scalar, static_cast<std::size_t>(N)> allowance{};
  if (config_.continuous_clearance) {
    Position<Scalar> from = x0.template head<3>();
    for (int i = 1; i <= N; ++i) {
      const Position<Scalar> to = result_.predicted_states.col(i - 1).template head<3>();
      allowance[static_cast<std::size_t>(i - 1)] =
          detail::safeNorm(to - from) / Scalar(2) +
          chordDeviation(
              detail::safeNorm(inputs_.template segment<input_size>(input_size * (i - 1))),
              config_.sampling_time);
      from = to;
    }
  }
  // With continuous clearance each step's quick bound (the nearer sample less
  // its slack) is at most its exact bound: the step with the smallest quick
  // bound is measured exactly first, and then only steps whose quick bound
  // falls below the least so far (NaN counts as −∞ throughout).
  constexpr Scalar lowest = -std::numeric_limits<Scalar>::infinity();
  Scalar least = std::numeric_limits<Scalar>::infinity();
  std::array<Scalar, static_cast<std::size_t>(N)> quick{};
  for (int o = 0; o < num_obstacles_; ++o) {
    const auto& ob = obstacles_[static_cast<std::size_t>(o)];
    const Scalar drift =
        detail::safeNorm(Position<Scalar>(config_.sampling_time * ob.velocity)) / Scalar(2);
    Scalar from_distance = detail::safeNorm(x0.template head<3>() - centreAt(o, 0));
    int nearest = 0;
    for (int i = 1; i <= N; ++i) {
      const Scalar to_distance =
          detail::safeNorm(result_.predicted_states.col(i - 1).template head<3>() - centreAt(o, i));
      Scalar d = to_distance - ob.radius;
      if (config_.continuous_clearance) {
        d = std::min(from_distance, to_distance) - allowance[static_cast<std::size_t>(i - 1)] -
            drift - ob.radius;
      }
      if (d != d) d = lowest;
      quick[static_cast<std::size_t>(i - 1)] = d;
      if (nearest == 0 || d < quick[static_cast<std::size_t>(nearest - 1)]) nearest = i;
      from_distance = to_distance;
    }
    if (!config_.continuous_clearance) {  // the samples' distances are exact
      for (int i = 1; i <= N; ++i) least = std::min(least, quick[static_cast<std::size_t>(i - 1)]);
      continue;
    }
    const auto exact = [&](int i) {
      const Scalar d = segmentClearance(o, i, x0);
      return d == d ? d : lowest;
    };
    least = std::min(least, exact(nearest));
    for (int i = 1; i <= N; ++i) {
      if (i != nearest && quick[static_cast<std::size_t>(i - 1)] < least) {
        least = std::min(least, exact(i));
      }
    }
  }
  return least;
}

}  // namespace mpc
