// Reference trajectories: the lemniscate of Bernoulli of the paper's
// experiments (docs/design.md §5), and filling an MPC horizon from any of them.
#pragma once

#include <mpc/model.hpp>

#include <cmath>

namespace mpc {

/// Lemniscate of Bernoulli in a horizontal plane:
///     x = c√2 cos s / (1 + sin²s),  y = c√2 sin s cos s / (1 + sin²s),  z = height,
/// with s = 2π t / period. Paper: c = 1 m, period 20 s, height 0.75 m.
template <typename Scalar>
struct Lemniscate {
  Scalar focus_distance = Scalar(1);                   ///< c, centre-to-focus distance, m
  Scalar period = Scalar(20);                          ///< one loop, s
  Scalar height = Scalar(0.75);                        ///< z of the whole path, m
  Position<Scalar> centre = Position<Scalar>::Zero();  ///< added to every point

  /// Position at time t (s).
  Position<Scalar> operator()(Scalar t) const {
    constexpr Scalar two_pi = Scalar(6.283185307179586476925);
    const Scalar s = two_pi * t / period;
    const Scalar sin_s = std::sin(s);
    const Scalar cos_s = std::cos(s);
    const Scalar scale = focus_distance * std::sqrt(Scalar(2)) / (Scalar(1) + sin_s * sin_s);
    return centre + Position<Scalar>(scale * cos_s, scale * sin_s * cos_s, height);
  }
};

/// Writes the desired positions for the step at time t into the columns of
/// `horizon` (3×N): column j is the reference at t + (j+1)h, matching ŷ[j+1|k].
template <typename Scalar, typename Trajectory, typename Derived>
void sampleHorizon(const Trajectory& trajectory, Scalar t, Scalar h,
                   Eigen::MatrixBase<Derived>& horizon) {
  for (Eigen::Index j = 0; j < horizon.cols(); ++j) {
    horizon.col(j) = trajectory(t + Scalar(j + 1) * h);
  }
}

}  // namespace mpc
