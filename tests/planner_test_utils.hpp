// Helpers shared by the planner-side tests (prediction, cost, obstacles, APS,
// planner, scenarios, Monte Carlo): an independent roll-out of the paper's
// model, the paper's cost J written from eq. 11 (not from the library's
// matrices), seeded random draws and finiteness/bounds checks.
#pragma once

#include <mpc/model.hpp>
#include <mpc/planner.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace plantest {

using MatrixX = Eigen::MatrixXd;
using VectorX = Eigen::VectorXd;
using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;

/// The sanitizer build is 10–30× slower: scale loop counts down there.
#if defined(__SANITIZE_ADDRESS__)
constexpr int kSlowBuild = 1;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr int kSlowBuild = 1;
#else
constexpr int kSlowBuild = 0;
#endif
#else
constexpr int kSlowBuild = 0;
#endif

/// Picks `fast` in ordinary builds, `slow` under the address sanitizer.
constexpr int scaled(int fast, int slow) { return kSlowBuild ? slow : fast; }

/// One step of the double integrator written from its physics (p += hv + ½h²u,
/// v += hu), deliberately not through mpc::stepModel or A, B.
template <typename Scalar>
Eigen::Matrix<Scalar, 6, 1> integrate(const Eigen::Matrix<Scalar, 6, 1>& x,
                                      const Eigen::Matrix<Scalar, 3, 1>& u, Scalar h) {
  Eigen::Matrix<Scalar, 6, 1> next;
  for (int a = 0; a < 3; ++a) {
    next(a) = x(a) + h * x(3 + a) + Scalar(0.5) * h * h * u(a);
    next(3 + a) = x(3 + a) + h * u(a);
  }
  return next;
}

/// States x̂₁ … x̂_N (6×N) from x₀ under the stacked inputs U (3N).
inline MatrixX rollStates(const Vector6& x0, const VectorX& inputs, double h) {
  const Eigen::Index n = inputs.size() / 3;
  MatrixX states(6, n);
  Vector6 x = x0;
  for (Eigen::Index i = 0; i < n; ++i) {
    x = integrate<double>(x, inputs.segment<3>(3 * i), h);
    // Element-wise: GCC 12 misreads a 6-vector copy into a dynamic column as
    // an out-of-bounds 512-bit load (-Warray-bounds) under -march=native.
    for (int a = 0; a < 6; ++a) states(a, i) = x(a);
  }
  return states;
}

/// The paper's cost (eq. 11) with full 3N×3N weights, by rolling the model:
///     J = (Ŷ−Y_d)ᵀQ(Ŷ−Y_d) + ÛᵀRÛ + ΔÛᵀSΔÛ,  Δû₀ = û₀ − u_prev, Δûᵢ = ûᵢ − ûᵢ₋₁.
/// `reference` is the stacked Y_d (3N).
inline double paperCost(const Vector6& x0, const VectorX& inputs, const VectorX& reference,
                        const Vector3& previous_input, const MatrixX& q, const MatrixX& r,
                        const MatrixX& s, double h) {
  const Eigen::Index n = inputs.size();
  const MatrixX states = rollStates(x0, inputs, h);
  VectorX tracking(n), change(n);
  for (Eigen::Index i = 0; i < n / 3; ++i) {
    tracking.segment<3>(3 * i) = states.col(i).head<3>() - reference.segment<3>(3 * i);
    const Vector3 before = i == 0 ? previous_input : Vector3(inputs.segment<3>(3 * (i - 1)));
    change.segment<3>(3 * i) = inputs.segment<3>(3 * i) - before;
  }
  return tracking.dot(q * tracking) + inputs.dot(r * inputs) + change.dot(s * change);
}

/// The same cost as Σᵢ ‖ŷᵢ − y_d,ᵢ‖²_Q + ‖ûᵢ‖²_R + ‖ûᵢ − ûᵢ₋₁‖²_S with
/// per-axis diagonal weights (the planner's configuration), as a plain sum.
inline double paperCostDiagonal(const Vector6& x0, const VectorX& inputs,
                                const VectorX& reference, const Vector3& previous_input,
                                const Vector3& q, const Vector3& r, const Vector3& s,
                                double h) {
  Vector6 x = x0;
  Vector3 before = previous_input;
  double j = 0.0;
  for (Eigen::Index i = 0; i < inputs.size() / 3; ++i) {
    const Vector3 u = inputs.segment<3>(3 * i);
    x = integrate<double>(x, u, h);
    for (int a = 0; a < 3; ++a) {
      const double e = x(a) - reference(3 * i + a);
      const double du = u(a) - before(a);
      j += q(a) * e * e + r(a) * u(a) * u(a) + s(a) * du * du;
    }
    before = u;
  }
  return j;
}

/// Uniform in [lo, hi).
inline double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline VectorX randomVector(std::mt19937& rng, Eigen::Index n, double scale) {
  VectorX v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = uniform(rng, -scale, scale);
  return v;
}

/// Random symmetric positive definite n×n matrix with eigenvalues in [lo, hi].
inline MatrixX randomSpd(std::mt19937& rng, Eigen::Index n, double lo, double hi) {
  MatrixX m(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) m(i, j) = uniform(rng, -1, 1);
  // Orthonormal basis from a QR-free Gram–Schmidt on the random columns.
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index k = 0; k < j; ++k) m.col(j) -= m.col(k).dot(m.col(j)) * m.col(k);
    m.col(j).normalize();
  }
  VectorX eig(n);
  for (Eigen::Index i = 0; i < n; ++i) eig(i) = uniform(rng, lo, hi);
  MatrixX out = m * eig.asDiagonal() * m.transpose();
  return 0.5 * (out + out.transpose());
}

/// Every coefficient finite.
template <typename Derived>
bool finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

/// u within [lo, hi] per axis, to tol. With inverted bounds (an invalid
/// config) the interval is [min, max].
template <typename Scalar>
bool withinBounds(const Eigen::Matrix<Scalar, 3, 1>& u, const Eigen::Matrix<Scalar, 3, 1>& lo,
                  const Eigen::Matrix<Scalar, 3, 1>& hi, double tol = 1e-9) {
  for (int a = 0; a < 3; ++a) {
    const double l = std::min(double(lo(a)), double(hi(a)));
    const double h = std::max(double(lo(a)), double(hi(a)));
    if (!std::isfinite(double(u(a))) || double(u(a)) < l - tol || double(u(a)) > h + tol) {
      return false;
    }
  }
  return true;
}

/// Every column of a 3×N plan within the bounds.
template <typename Derived, typename Scalar>
bool planWithinBounds(const Eigen::MatrixBase<Derived>& plan,
                      const Eigen::Matrix<Scalar, 3, 1>& lo,
                      const Eigen::Matrix<Scalar, 3, 1>& hi, double tol = 1e-9) {
  for (Eigen::Index j = 0; j < plan.cols(); ++j) {
    const Eigen::Matrix<Scalar, 3, 1> u = plan.col(j);
    if (!withinBounds<Scalar>(u, lo, hi, tol)) return false;
  }
  return true;
}

/// A 3×N matrix with the straight-line reference p0 + v·t at t = (j+1)h.
template <int N>
Eigen::Matrix<double, 3, N> straightReference(const Vector3& p0, const Vector3& v, double h,
                                              double t0 = 0.0) {
  Eigen::Matrix<double, 3, N> ref;
  for (int j = 0; j < N; ++j) ref.col(j) = p0 + (t0 + (j + 1) * h) * v;
  return ref;
}

/// Stacks a 3×N reference into a 3N vector (column j → entries 3j … 3j+2).
template <typename Derived>
VectorX stack(const Eigen::MatrixBase<Derived>& ref) {
  VectorX v(ref.size());
  for (Eigen::Index j = 0; j < ref.cols(); ++j) v.segment<3>(3 * j) = ref.col(j);
  return v;
}

}  // namespace plantest
