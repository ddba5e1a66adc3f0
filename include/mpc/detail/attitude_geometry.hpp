// Internal geometry for the acceleration -> attitude/thrust map (paper eq. 22-23):
// ZYX Euler angles, the rigid-body thrust force model and small scalar helpers.
// Not part of the public API: include <mpc/attitude_thrust_map.hpp> instead.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

/// pi in the requested precision.
template <typename Scalar>
constexpr Scalar pi() {
  return static_cast<Scalar>(3.141592653589793238462643383279502884L);
}

/// x limited to [lo, hi]; assumes lo <= hi.
template <typename Scalar>
Scalar clampScalar(Scalar x, Scalar lo, Scalar hi) {
  return std::min(std::max(x, lo), hi);
}

/// True when every argument is finite (neither NaN nor +-Inf).
template <typename... Scalars>
bool allFiniteScalars(Scalars... values) {
  return (std::isfinite(values) && ...);
}

/// The tilt the map's limits aim at for a limit of max_tilt: 16 units of rounding below it. A
/// tilt reached at the cap is computed through a tangent, a product and an arctangent (roll
/// and pitch through two), each rounding by about one unit, so the returned angles' tilt stays
/// at or below max_tilt.
template <typename Scalar>
Scalar tiltCap(Scalar max_tilt) {
  return max_tilt - Scalar(16) * std::numeric_limits<Scalar>::epsilon() * max_tilt;
}

/// The plane vector (a, b), finite, scaled along its own direction to length `cap` when it
/// is longer (true then). Direction first, then length: cap / |(a, b)| could underflow for a
/// huge vector and lose the cap's digits, and |(a, b)| itself overflows when both components
/// are near the largest finite number, where the components are divided by the larger first.
template <typename Scalar>
bool shrinkToLength(Scalar& a, Scalar& b, Scalar cap) {
  Scalar length = std::hypot(a, b);
  if (!(length > cap)) return false;
  if (!(length < std::numeric_limits<Scalar>::infinity())) {
    const Scalar larger = std::max(std::abs(a), std::abs(b));
    a /= larger;
    b /= larger;
    length = std::hypot(a, b);
  }
  a = cap * (a / length);  // length > cap >= 0, so no division by zero
  b = cap * (b / length);
  return true;
}

/// Angle wrapped to (-pi, pi]; finite input gives finite output. atan2 returns -pi (rounded)
/// for a sine of -0 or a cosine of -1 at a tiny negative sine: that heading is given as +pi,
/// so that each one has a single value.
template <typename Scalar>
Scalar wrapAngle(Scalar angle) {
  const Scalar wrapped = std::atan2(std::sin(angle), std::cos(angle));
  return wrapped <= -pi<Scalar>() ? pi<Scalar>() : wrapped;
}

/// Body z axis (the thrust direction) in world coordinates for R = Rz(yaw) Ry(pitch) Rx(roll),
/// i.e. the third column of R:
///   (cos r sin p cos y + sin r sin y,  cos r sin p sin y - sin r cos y,  cos r cos p).
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> bodyZInWorld(Scalar roll, Scalar pitch, Scalar yaw) {
  const Scalar cr = std::cos(roll), sr = std::sin(roll);
  const Scalar cp = std::cos(pitch), sp = std::sin(pitch);
  const Scalar cy = std::cos(yaw), sy = std::sin(yaw);
  return Eigen::Matrix<Scalar, 3, 1>(cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp);
}

/// The rigid-body force model shared by the map's inverse and the simulated plant:
/// a = (T / m) R(roll, pitch, yaw) e_z - g e_z (thrust along body z, gravity along world -z).
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> rigidBodyAcceleration(Scalar roll, Scalar pitch, Scalar yaw,
                                                  Scalar thrust, Scalar mass, Scalar gravity) {
  Eigen::Matrix<Scalar, 3, 1> a = (thrust / mass) * bodyZInWorld(roll, pitch, yaw);
  a.z() -= gravity;
  return a;
}

/// Unit quaternion of R = Rz(yaw) Ry(pitch) Rx(roll) (q = q_z * q_y * q_x, Hamilton convention,
/// maps body vectors to world vectors), written out with half angles.
template <typename Scalar>
Eigen::Quaternion<Scalar> quaternionFromZyx(Scalar roll, Scalar pitch, Scalar yaw) {
  const Scalar half = static_cast<Scalar>(0.5);
  const Scalar cr = std::cos(half * roll), sr = std::sin(half * roll);
  const Scalar cp = std::cos(half * pitch), sp = std::sin(half * pitch);
  const Scalar cy = std::cos(half * yaw), sy = std::sin(half * yaw);
  Eigen::Quaternion<Scalar> q(cr * cp * cy + sr * sp * sy,   // w
                              sr * cp * cy - cr * sp * sy,   // x
                              cr * sp * cy + sr * cp * sy,   // y
                              cr * cp * sy - sr * sp * cy);  // z
  q.normalize();
  return q;
}

/// Continuous piecewise-linear function through (xs[j], ys[j]), j < count, with xs strictly
/// increasing, count >= 2; outside [xs[0], xs[count-1]] the end segments are extended linearly.
/// With ys also strictly increasing, swapping xs and ys evaluates the inverse function.
/// O(count), no allocation.
template <typename DerivedX, typename DerivedY>
typename DerivedX::Scalar piecewiseLinear(const Eigen::MatrixBase<DerivedX>& xs,
                                          const Eigen::MatrixBase<DerivedY>& ys, int count,
                                          typename DerivedX::Scalar x) {
  // Segment j spans [xs[j], xs[j+1]]; the first and last segments also cover the extrapolation.
  int j = 0;
  while (j + 2 < count && x > xs(j + 1)) {
    ++j;
  }
  const auto w = (x - xs(j)) / (xs(j + 1) - xs(j));
  return ys(j) + w * (ys(j + 1) - ys(j));
}

}  // namespace mpc::detail
