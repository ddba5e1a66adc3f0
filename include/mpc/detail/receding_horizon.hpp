// The pieces of a planner step that move a plan along the receding horizon
// and build its rows, as plain functions: the obstacle row of eq. 14, the
// stage shift that the warm start and the previous-plan fallback share, the
// rows' sides carried to the next step, and the braking command.
#pragma once

#include <mpc/model.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace mpc::detail {

/// The horizon index that stage j of a plan made `stages` earlier comes
/// from: j + stages, the last stage repeated beyond the horizon of N.
constexpr int shiftedStage(int j, int stages, int horizon) {
  return j + stages < horizon ? j + stages : horizon - 1;
}

/// out's stage j (Width entries) = in's stage shiftedStage(j, stages, N), for
/// the first N·Width entries; in and out must not alias.
template <int Width, typename In, typename Out>
void shiftStages(const In& in, int stages, int horizon, Out& out) {
  for (int j = 0; j < horizon; ++j) {
    const int from = shiftedStage(j, stages, horizon);
    for (int a = 0; a < Width; ++a) out(Width * j + a) = in(Width * from + a);
  }
}

/// The obstacle row nᵀ(ŷ[i|k] − O) ≥ R of eq. 14 in the inputs Û (3N): with
/// ŷ[i|k] = p + i·h·v + Σ_{j<i} φ_{i−1−j} u_j (C A^i x̄₀ + Φᵢ Û, φ_d =
/// h²(d + ½)), the row is φ_{i−1−j}·n at input j < i and zero after; returns
/// its lower side R + nᵀ(O − p − i·h·v). `row` is a 3N vector.
template <typename Scalar, typename Phi, typename Row>
Scalar obstacleRow(const Phi& phi, int sample, const Position<Scalar>& normal,
                   const Position<Scalar>& centre, Scalar radius, const State<Scalar>& x0, Scalar h,
                   Row&& row) {
  for (int j = 0; j < sample; ++j) {
    row.template segment<input_size>(input_size * j) = phi(sample - 1 - j) * normal;
  }
  row.tail(row.size() - input_size * sample).setZero();
  const Position<Scalar> free_position =
      x0.template head<3>() + (Scalar(sample) * h) * x0.template tail<3>();
  return radius + normal.dot(centre - free_position);
}

/// Warm-start sides for this step's rows: row k takes the final side of the
/// previous step's row of the same obstacle at the same absolute time
/// (sample + stages then), else Inactive (0).
template <typename Rows, typename Sides, typename Out>
void carryRowSides(const Rows& rows, int num_rows, const Rows& last_rows, const Sides& last_sides,
                   int last_num_rows, int stages, Out&& out) {
  for (int k = 0; k < num_rows; ++k) {
    out(k) = 0;
    const auto& row = rows[static_cast<std::size_t>(k)];
    for (int j = last_num_rows - 1; j >= 0; --j) {  // the last such row's side
      const auto& before = last_rows[static_cast<std::size_t>(j)];
      if (before.obstacle == row.obstacle && before.sample == row.sample + stages) {
        out(k) = last_sides[static_cast<std::size_t>(j)];
        break;
      }
    }
  }
}

/// u clamped into [lower, upper] entry by entry; a non-finite entry of u
/// becomes 0 and a non-finite bound 0, so the result is always finite.
template <typename Scalar>
Input<Scalar> clampInput(const Input<Scalar>& u, const Input<Scalar>& lower,
                         const Input<Scalar>& upper) {
  Input<Scalar> out;
  for (int a = 0; a < input_size; ++a) {
    const Scalar lo = std::isfinite(lower(a)) ? lower(a) : Scalar(0);
    const Scalar hi = std::isfinite(upper(a)) ? upper(a) : Scalar(0);
    const Scalar v = std::isfinite(u(a)) ? u(a) : Scalar(0);
    out(a) = std::min(std::max(v, std::min(lo, hi)), std::max(lo, hi));
  }
  return out;
}

/// The braking command clamp(−v / braking_time) within the bounds.
template <typename Scalar>
Input<Scalar> brakingInput(const State<Scalar>& state, Scalar braking_time,
                           const Input<Scalar>& lower, const Input<Scalar>& upper) {
  return clampInput<Scalar>(-state.template tail<3>() / braking_time, lower, upper);
}

}  // namespace mpc::detail
