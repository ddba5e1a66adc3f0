// Helpers shared by the planner-side tests (prediction, cost, obstacles, APS,
// planner, scenarios, Monte Carlo): an independent roll-out of the paper's
// model, the paper's cost J written from eq. 11 (not from the library's
// matrices), seeded random draws and finiteness/bounds checks.
#pragma once

#include <mpc/model.hpp>
#include <mpc/planner.hpp>

#include "compiled_once.hpp"

#include <Eigen/Core>
#include <Eigen/QR>

#include <algorithm>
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
inline double paperCostDiagonal(const Vector6& x0, const VectorX& inputs, const VectorX& reference,
                                const Vector3& previous_input, const Vector3& q, const Vector3& r,
                                const Vector3& s, double h) {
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
bool planWithinBounds(const Eigen::MatrixBase<Derived>& plan, const Eigen::Matrix<Scalar, 3, 1>& lo,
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

/// An independent KKT check of a step's hard QP at the published plan, in
/// long double: the QP rebuilt from Planner::lastQp() and hessian(); the
/// constraints within `active_tolerance` of a side taken as active; and
/// sign-correct multipliers for them sought by non-negative least squares
/// (Lawson–Hanson), so a plan passes exactly when such multipliers make
/// Hx + f vanish. Relative measures: primal violation over (1 + |a|ᵀ|x| +
/// |limit|), stationarity residual over (1 + ‖|H||x|‖∞ + ‖f‖∞).
struct StepKkt {
  double primal = 0.0;
  double stationarity = 0.0;
  int active = 0;
};

/// The same check for any QP min ½xᵀHx + fᵀx, lower ≤ x ≤ upper,
/// row_lower ≤ rows·x ≤ row_upper, at x.
inline StepKkt kktCheck(const MatrixX& hessian, const VectorX& gradient, const VectorX& lower,
                        const VectorX& upper, const MatrixX& rows, const VectorX& row_lower,
                        const VectorX& row_upper, const VectorX& point, double active_tolerance) {
  using Real = long double;
  using MatrixR = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorR = Eigen::Matrix<Real, Eigen::Dynamic, 1>;
  const int n = static_cast<int>(gradient.size());
  const int m = static_cast<int>(rows.rows());
  const MatrixR h = hessian.cast<Real>();
  const VectorR f = gradient.cast<Real>();
  const VectorR x = point.cast<Real>();
  StepKkt out;
  // Active sides, as columns σ·normal (σ = +1 upper, −1 lower).
  MatrixR e(n, n + m);
  int k = 0;
  const auto consider = [&](const VectorR& normal, Real value, Real low_side, Real high_side) {
    const Real scale = 1 + (normal.cwiseAbs().array() * x.cwiseAbs().array()).sum();
    const Real low = std::isfinite(static_cast<double>(low_side))
                         ? (low_side - value) / (scale + std::abs(low_side))
                         : Real(-1);
    const Real high = std::isfinite(static_cast<double>(high_side))
                          ? (value - high_side) / (scale + std::abs(high_side))
                          : Real(-1);
    out.primal = std::max(out.primal, static_cast<double>(std::max({low, high, Real(0)})));
    if (low >= -active_tolerance)
      e.col(k++) = -normal;
    else if (high >= -active_tolerance)
      e.col(k++) = normal;
  };
  for (int i = 0; i < n; ++i) {
    consider(VectorR::Unit(n, i), x(i), static_cast<Real>(lower(i)), static_cast<Real>(upper(i)));
  }
  for (int r = 0; r < m; ++r) {
    const VectorR a = rows.row(r).transpose().template cast<Real>();
    consider(a, a.dot(x), static_cast<Real>(row_lower(r)), static_cast<Real>(row_upper(r)));
  }
  out.active = k;
  // NNLS: min ‖E z − b‖ over z ≥ 0 with b = −(Hx + f).
  const VectorR b = -(h * x + f);
  const MatrixR cols = e.leftCols(k);
  VectorR z = VectorR::Zero(k);
  std::vector<bool> passive(static_cast<std::size_t>(k), false);
  const auto solvePassive = [&](VectorR& s) {
    std::vector<int> idx;
    for (int j = 0; j < k; ++j)
      if (passive[static_cast<std::size_t>(j)]) idx.push_back(j);
    s = VectorR::Zero(k);
    if (idx.empty()) return;
    MatrixR ep(n, static_cast<Eigen::Index>(idx.size()));
    for (std::size_t j = 0; j < idx.size(); ++j)
      ep.col(static_cast<Eigen::Index>(j)) = cols.col(idx[j]);
    const VectorR sp = ep.colPivHouseholderQr().solve(b);
    for (std::size_t j = 0; j < idx.size(); ++j) s(idx[j]) = sp(static_cast<Eigen::Index>(j));
  };
  const Real scale =
      1 + (h.cwiseAbs() * x.cwiseAbs()).cwiseAbs().maxCoeff() + f.cwiseAbs().maxCoeff();
  for (int outer = 0; outer < 3 * k + 3; ++outer) {
    const VectorR w = cols.transpose() * (b - cols * z);
    int best = -1;
    for (int j = 0; j < k; ++j) {
      if (!passive[static_cast<std::size_t>(j)] && w(j) > Real(1e-14) * scale &&
          (best < 0 || w(j) > w(best))) {
        best = j;
      }
    }
    if (best < 0) break;
    passive[static_cast<std::size_t>(best)] = true;
    for (int inner = 0; inner < 3 * k + 3; ++inner) {
      VectorR s;
      solvePassive(s);
      bool positive = true;
      Real alpha = 1;
      for (int j = 0; j < k; ++j) {
        if (!passive[static_cast<std::size_t>(j)] || s(j) > 0) continue;
        positive = false;
        alpha = std::min(alpha, z(j) / (z(j) - s(j)));
      }
      if (positive) {
        z = s;
        break;
      }
      z += alpha * (s - z);
      for (int j = 0; j < k; ++j) {
        if (passive[static_cast<std::size_t>(j)] && z(j) <= 0) {
          passive[static_cast<std::size_t>(j)] = false;
          z(j) = 0;
        }
      }
    }
  }
  out.stationarity = static_cast<double>((cols * z - b).cwiseAbs().maxCoeff() / scale);
  return out;
}

template <typename PlannerType>
StepKkt stepKkt(const PlannerType& planner, double active_tolerance) {
  const auto qp = planner.lastQp();
  const auto& plan = planner.result().planned_inputs;
  VectorX x(plan.size());
  for (Eigen::Index i = 0; i < plan.size(); ++i) x(i) = static_cast<double>(plan(i % 3, i / 3));
  return kktCheck(planner.hessian().template cast<double>(), qp.gradient.template cast<double>(),
                  qp.lower.template cast<double>(), qp.upper.template cast<double>(),
                  qp.rows.template cast<double>(), qp.row_lower.template cast<double>(),
                  qp.row_upper.template cast<double>(), x, active_tolerance);
}

}  // namespace plantest
