// The point-mass kinematic model of the paper (eq. 1–4): state x = (p, v),
// input u = acceleration, exact zero-order-hold discretisation with step h.
#pragma once

#include <mpc/qp/detail/ieee_guard.hpp>

#include <Eigen/Core>

namespace mpc {

/// Sizes of the point-mass model, shared by every header.
inline constexpr int state_size = 6;     ///< x = (p, v): position then velocity, world frame
inline constexpr int input_size = 3;     ///< u = acceleration, world frame, m/s²
inline constexpr int position_size = 3;  ///< y = C x = p

template <typename Scalar>
using State = Eigen::Matrix<Scalar, state_size, 1>;  ///< (p, v) in m and m/s
template <typename Scalar>
using Input = Eigen::Matrix<Scalar, input_size, 1>;  ///< acceleration in m/s²
template <typename Scalar>
using Position = Eigen::Matrix<Scalar, position_size, 1>;  ///< m
template <typename Scalar>
using StateMatrix = Eigen::Matrix<Scalar, state_size, state_size>;
template <typename Scalar>
using InputMatrix = Eigen::Matrix<Scalar, state_size, input_size>;

/// A = [I hI; 0 I] (eq. 2).
template <typename Scalar>
StateMatrix<Scalar> stateMatrix(Scalar h) {
  StateMatrix<Scalar> a = StateMatrix<Scalar>::Identity();
  a.template topRightCorner<3, 3>().diagonal().setConstant(h);
  return a;
}

/// B = [½h² I; h I] (eq. 2 as corrected in docs/design.md: the exact double
/// integrator under a zero-order hold).
template <typename Scalar>
InputMatrix<Scalar> inputMatrix(Scalar h) {
  InputMatrix<Scalar> b = InputMatrix<Scalar>::Zero();
  b.template topRows<3>().diagonal().setConstant(Scalar(0.5) * h * h);
  b.template bottomRows<3>().diagonal().setConstant(h);
  return b;
}

/// x[k+1] = A x[k] + B u[k] (eq. 1), without forming A or B.
template <typename Scalar>
State<Scalar> stepModel(const State<Scalar>& x, const Input<Scalar>& u, Scalar h) {
  State<Scalar> next;
  next.template head<3>() =
      x.template head<3>() + h * x.template tail<3>() + (Scalar(0.5) * h * h) * u;
  next.template tail<3>() = x.template tail<3>() + h * u;
  return next;
}

}  // namespace mpc
