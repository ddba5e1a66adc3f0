// Helpers shared by the QP solver tests: a seeded generator of feasible (and of
// deliberately infeasible) strictly convex QPs, a KKT checker, and a brute-force
// solver that enumerates active sets for tiny problems (the oracle's).
#pragma once

#include <mpc/qp/qp_solver.hpp>

#include "compiled_once.hpp"

#include "qp_oracle.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace qptest {

constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename Scalar>
using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <typename Scalar>
using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

/// min ½xᵀHx + fᵀx  s.t.  lb ≤ x ≤ ub,  lA ≤ Ax ≤ uA  (A is m×n, m may be 0).
template <typename Scalar>
struct QpData {
  MatrixX<Scalar> H;
  VectorX<Scalar> f, lb, ub;
  MatrixX<Scalar> A;
  VectorX<Scalar> lA, uA;

  int n() const { return static_cast<int>(H.rows()); }
  int m() const { return static_cast<int>(A.rows()); }

  /// Same problem in another scalar type (element-wise rounding).
  template <typename Other>
  QpData<Other> cast() const {
    QpData<Other> out;
    out.H = H.template cast<Other>();
    out.f = f.template cast<Other>();
    out.lb = lb.template cast<Other>();
    out.ub = ub.template cast<Other>();
    out.A = A.template cast<Other>();
    out.lA = lA.template cast<Other>();
    out.uA = uA.template cast<Other>();
    return out;
  }
};

/// An empty problem of n variables and m rows: H = I, f = 0, no bounds, A = 0.
inline QpData<double> emptyQp(int n, int m) {
  QpData<double> qp;
  qp.H = MatrixX<double>::Identity(n, n);
  qp.f = VectorX<double>::Zero(n);
  qp.lb = VectorX<double>::Constant(n, -kInf);
  qp.ub = VectorX<double>::Constant(n, kInf);
  qp.A = MatrixX<double>::Zero(m, n);
  qp.lA = VectorX<double>::Constant(m, -kInf);
  qp.uA = VectorX<double>::Constant(m, kInf);
  return qp;
}

template <typename Scalar>
double objective(const QpData<Scalar>& qp, const VectorX<double>& x) {
  const MatrixX<double> H = qp.H.template cast<double>();
  return 0.5 * x.dot(H * x) + qp.f.template cast<double>().dot(x);
}

// ---------------------------------------------------------------- random numbers

/// A reproducible generator: std::mt19937_64 is specified bit for bit by the
/// standard, the distributions are not, so they are written out here.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed * 0x9E3779B97F4A7C15ULL + 12345u) {}

  /// Uniform on [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi].
  int integer(int lo, int hi) {
    return lo + static_cast<int>(engine_() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool chance(double p) { return uniform() < p; }
  /// Standard normal (Box–Muller).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }
  VectorX<double> normalVector(int n) {
    VectorX<double> v(n);
    for (int i = 0; i < n; ++i) v(i) = normal();
    return v;
  }
  VectorX<double> uniformVector(int n, double lo, double hi) {
    VectorX<double> v(n);
    for (int i = 0; i < n; ++i) v(i) = uniform(lo, hi);
    return v;
  }

 private:
  std::mt19937_64 engine_;
};

/// Random symmetric positive definite n×n matrix Q diag(λ) Qᵀ with Q a random
/// orthogonal matrix and λ log-spaced from 1 down to 1/condition, times `scale`:
/// its 2-norm condition number is `condition`.
inline MatrixX<double> randomSpd(Rng& rng, int n, double condition, double scale = 1.0) {
  MatrixX<double> g(n, n);
  for (int j = 0; j < n; ++j) g.col(j) = rng.normalVector(n);
  const MatrixX<double> q = Eigen::HouseholderQR<MatrixX<double>>(g).householderQ();
  VectorX<double> eig(n);
  for (int i = 0; i < n; ++i) {
    const double t = n > 1 ? double(i) / double(n - 1) : 0.0;
    eig(i) = scale * std::pow(condition, -t);
  }
  MatrixX<double> h = q * eig.asDiagonal() * q.transpose();
  const MatrixX<double> sym = 0.5 * (h + h.transpose());  // exactly symmetric
  return sym;
}

struct RandomQpOptions {
  int n = 5;               ///< variables
  int m_ineq = 3;          ///< inequality rows (one- or two-sided)
  int m_eq = 1;            ///< equality rows (lA = uA)
  double condition = 1e2;  ///< condition number of H
  double p_free = 0.15;    ///< probability a variable has no bound
  double p_fixed = 0.05;   ///< probability a bound is an equality lb = ub (within the budget)
  double p_tight = 0.2;    ///< probability a side passes exactly through the feasible point
  double p_sparse = 0.3;   ///< probability an entry of a row is zero
  /// Probability that a row's entries past a random length are all zero, as
  /// an obstacle row touches only the inputs before its sample.
  double p_short = 0.0;
  /// H is block diagonal up to a permutation with at most this many blocks
  /// (each variable joins a random one), as the MPC's per-axis H is.
  int blocks = 1;
};

/// ProxSuite-style feasible random QP: pick the point x_f first, build bounds
/// and rows that x_f satisfies, then choose f so that the unconstrained
/// minimiser lies elsewhere (constraints become active). Equalities (rows and
/// fixed bounds) number at most n, so they are independent with probability 1.
inline QpData<double> randomFeasibleQp(Rng& rng, const RandomQpOptions& o,
                                       VectorX<double>* feasible_point = nullptr) {
  const int n = o.n;
  const int m = o.m_ineq + o.m_eq;
  QpData<double> qp = emptyQp(n, m);
  qp.H = randomSpd(rng, n, o.condition, rng.uniform(0.5, 5.0));
  if (o.blocks > 1) {
    // Principal submatrices of an SPD matrix are SPD, so dropping the
    // couplings between groups keeps H positive definite.
    std::vector<int> group(static_cast<std::size_t>(n));
    for (int& g : group) g = rng.integer(0, o.blocks - 1);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        if (group[static_cast<std::size_t>(i)] != group[static_cast<std::size_t>(j)]) {
          qp.H(i, j) = 0.0;
        }
      }
    }
  }
  const VectorX<double> xf = rng.uniformVector(n, -1.0, 1.0);
  if (feasible_point != nullptr) *feasible_point = xf;

  auto slack = [&]() { return rng.chance(o.p_tight) ? 0.0 : rng.uniform(0.0, 1.0); };
  int equalities = o.m_eq;
  for (int i = 0; i < n; ++i) {
    const double r = rng.uniform();
    if (r < o.p_free) continue;
    if (r < o.p_free + o.p_fixed && equalities < n) {
      qp.lb(i) = qp.ub(i) = xf(i);
      ++equalities;
      continue;
    }
    const double kind = rng.uniform();
    if (kind < 0.25) {
      qp.lb(i) = xf(i) - slack();
    } else if (kind < 0.5) {
      qp.ub(i) = xf(i) + slack();
    } else {
      qp.lb(i) = xf(i) - slack();
      qp.ub(i) = xf(i) + slack();
    }
  }
  // Row kinds in a random order: equalities and inequalities interleaved.
  std::vector<int> kinds(static_cast<std::size_t>(m), 0);
  for (int k = 0; k < o.m_eq; ++k) kinds[static_cast<std::size_t>(k)] = 1;
  for (int k = m - 1; k > 0; --k)
    std::swap(kinds[static_cast<std::size_t>(k)],
              kinds[static_cast<std::size_t>(rng.integer(0, k))]);
  for (int k = 0; k < m; ++k) {
    VectorX<double> a = rng.normalVector(n);
    for (int j = 0; j < n; ++j) {
      if (rng.chance(o.p_sparse)) a(j) = 0.0;
    }
    if (o.p_short > 0.0 && rng.chance(o.p_short)) a.tail(n - rng.integer(1, n)).setZero();
    if (a.cwiseAbs().maxCoeff() == 0.0) a(rng.integer(0, n - 1)) = 1.0;
    qp.A.row(k) = a.transpose();
    const double v = a.dot(xf);
    const double scale = a.norm();
    if (kinds[static_cast<std::size_t>(k)] == 1) {
      qp.lA(k) = qp.uA(k) = v;
      continue;
    }
    const double kind = rng.uniform();
    if (kind < 0.35) {
      qp.lA(k) = v - scale * slack();
    } else if (kind < 0.7) {
      qp.uA(k) = v + scale * slack();
    } else {
      qp.lA(k) = v - scale * slack();
      qp.uA(k) = v + scale * slack();
    }
  }
  // f: either the gradient that pulls towards a far target, or plain noise.
  if (rng.chance(0.7)) {
    const VectorX<double> target = xf + 2.0 * rng.normalVector(n);
    qp.f = -(qp.H * target);
  } else {
    qp.f = 3.0 * rng.normalVector(n);
  }
  return qp;
}

/// Makes a feasible problem infeasible in one of several ways (kind 0…5),
/// each with a margin of at least 0.5 so the verdict is not a rounding matter.
/// Returns a short description of what was done.
inline std::string makeInfeasible(Rng& rng, QpData<double>& qp, int kind) {
  const int n = qp.n();
  auto addRow = [&](const VectorX<double>& a, double lo, double hi) {
    const int m = qp.m();
    qp.A.conservativeResize(m + 1, n);
    qp.lA.conservativeResize(m + 1);
    qp.uA.conservativeResize(m + 1);
    qp.A.row(m) = a.transpose();
    qp.lA(m) = lo;
    qp.uA(m) = hi;
  };
  const VectorX<double> a = rng.normalVector(n);
  const double t = rng.uniform(-1.0, 1.0);
  switch (kind) {
    case 0:  // a x ≥ t + 1 and 2a x ≤ 2t: parallel rows, disjoint ranges
      addRow(a, t + 1.0, kInf);
      addRow(2.0 * a, -kInf, 2.0 * t);
      return "parallel rows with disjoint ranges";
    case 1: {  // a box, then a x ≥ max over the box + 1
      qp.lb.setConstant(-1.0);
      qp.ub.setConstant(1.0);
      addRow(a, a.lpNorm<1>() + 1.0, kInf);
      return "row beyond the reach of the box";
    }
    case 2: {  // a₁x ≥ 1, a₂x ≥ 1, (a₁ + a₂)x ≤ 1: the sum contradicts
      const VectorX<double> b = rng.normalVector(n);
      addRow(a, 1.0, kInf);
      addRow(b, 1.0, kInf);
      addRow(a + b, -kInf, 1.0);
      return "sum of two rows contradicts a third";
    }
    case 3:  // a x = t and a x = t + 1: contradictory equalities
      addRow(a, t, t);
      addRow(-a, -t - 1.0, -t - 1.0);
      return "contradictory equalities";
    case 4: {  // x_i fixed by its bounds, row x_i ≥ value + 1
      const int i = rng.integer(0, n - 1);
      qp.lb(i) = qp.ub(i) = t;
      VectorX<double> e = VectorX<double>::Zero(n);
      e(i) = 1.0;
      addRow(e, t + 1.0, kInf);
      return "row parallel to a fixed bound, beyond it";
    }
    default: {  // 0 ≤ x ≤ 1 and Σx ≥ n + 1
      qp.lb.setZero();
      qp.ub.setOnes();
      addRow(VectorX<double>::Ones(n), double(n) + 0.5, kInf);
      return "sum of bounded variables beyond its range";
    }
  }
}

// ---------------------------------------------------------------- solving

/// Copies the solver's output into double vectors.
struct SolverOutput {
  mpc::QpStatus status = mpc::QpStatus::NotRun;
  VectorX<double> x, y_bounds, y_rows;
  std::vector<int> sides;  ///< QpSide per constraint, bounds first, first n + m
};

template <typename Solver>
SolverOutput readOutput(const Solver& solver, mpc::QpStatus status, int m) {
  SolverOutput out;
  out.status = status;
  out.x = solver.solution().template cast<double>();
  out.y_bounds = solver.boundMultipliers().template cast<double>();
  out.y_rows = solver.rowMultipliers().head(m).template cast<double>();
  const int n = solver.numVars();
  out.sides.resize(static_cast<std::size_t>(n + m));
  for (int c = 0; c < n + m; ++c) out.sides[static_cast<std::size_t>(c)] = solver.activeSet()(c);
  return out;
}

/// Solves qp with `solver` (whose Hessian must already be set), rows included
/// even when m = 0.
template <typename Solver, typename Scalar>
mpc::QpStatus solveWith(Solver& solver, const QpData<Scalar>& qp) {
  return solver.solve(qp.f, qp.lb, qp.ub, qp.A, qp.lA, qp.uA);
}

// ---------------------------------------------------------------- KKT

/// Relative KKT residuals of (x, y_b, y_r, sides) for qp, evaluated in double.
struct KktResiduals {
  double stationarity = 0;     ///< ‖Hx + f + y_b + Aᵀy_r‖∞ / (1 + max of the terms' norms)
  double primal = 0;           ///< max violation / (1 + |limit| + |a|ᵀ|x|)
  double dual = 0;             ///< max wrong-signed multiplier / (1 + ‖y‖∞)
  double complementarity = 0;  ///< max |y_i|·slack_i / ((1 + ‖y‖∞)(1 + |limit| + |a|ᵀ|x|))
  double activity = 0;         ///< max |a x − limit| over reported-active sides, scaled as primal
  std::string worst;           ///< which constraint gave the largest residual, for messages

  double max() const { return std::max({stationarity, primal, dual, complementarity, activity}); }
};

template <typename Scalar>
KktResiduals kktResiduals(const QpData<Scalar>& qp_in, const SolverOutput& out) {
  const QpData<double> qp = qp_in.template cast<double>();
  const int n = qp.n();
  const int m = qp.m();
  const VectorX<double>& x = out.x;
  KktResiduals r;
  const VectorX<double> hx = qp.H * x;
  const VectorX<double> aty =
      m > 0 ? VectorX<double>(qp.A.transpose() * out.y_rows) : VectorX<double>::Zero(n);
  const VectorX<double> grad = hx + qp.f + out.y_bounds + aty;
  const double term_scale =
      std::max({hx.cwiseAbs().maxCoeff(), qp.f.cwiseAbs().maxCoeff(),
                out.y_bounds.cwiseAbs().maxCoeff(), m > 0 ? aty.cwiseAbs().maxCoeff() : 0.0});
  r.stationarity = grad.cwiseAbs().maxCoeff() / (1.0 + term_scale);

  double y_scale = out.y_bounds.cwiseAbs().maxCoeff();
  if (m > 0) y_scale = std::max(y_scale, out.y_rows.cwiseAbs().maxCoeff());
  double worst = 0;
  auto note = [&](double value, double& field, const std::string& what) {
    if (value > field) field = value;
    if (value > worst) {
      worst = value;
      r.worst = what;
    }
  };
  for (int c = 0; c < n + m; ++c) {
    const bool is_bound = c < n;
    const int k = c - n;
    const double v = is_bound ? x(c) : qp.A.row(k).dot(x);
    const double lo = is_bound ? qp.lb(c) : qp.lA(k);
    const double hi = is_bound ? qp.ub(c) : qp.uA(k);
    const double y = is_bound ? out.y_bounds(c) : out.y_rows(k);
    const double ax = is_bound ? std::abs(x(c)) : qp.A.row(k).cwiseAbs().dot(x.cwiseAbs());
    double limit = 0;
    if (std::isfinite(lo)) limit = std::max(limit, std::abs(lo));
    if (std::isfinite(hi)) limit = std::max(limit, std::abs(hi));
    const double scale = 1.0 + limit + ax;
    const std::string name = (is_bound ? "bound " + std::to_string(c) : "row " + std::to_string(k));
    const int side = out.sides.empty() ? 0 : out.sides[static_cast<std::size_t>(c)];
    const bool equality = lo == hi;

    note(std::max({0.0, lo - v, v - hi}) / scale, r.primal, name + " violated");
    // Dual feasibility: the sign must match the side; no multiplier on an
    // inactive constraint; a multiplier may push only against a finite side.
    double wrong = 0;
    if (side == 0) {
      wrong = std::abs(y);
    } else if (!equality && side > 0) {
      wrong = std::max(0.0, -y);
    } else if (!equality && side < 0) {
      wrong = std::max(0.0, y);
    }
    if ((y > 0 && !std::isfinite(hi)) || (y < 0 && !std::isfinite(lo))) wrong = kInf;
    note(wrong / (1.0 + y_scale), r.dual, name + " multiplier sign");
    // Complementarity: a multiplier that pushes needs its side held.
    double gap = 0;
    if (y > 0 && std::isfinite(hi)) gap = y * std::abs(hi - v);
    if (y < 0 && std::isfinite(lo)) gap = -y * std::abs(v - lo);
    note(gap / ((1.0 + y_scale) * scale), r.complementarity, name + " complementarity");
    // A side reported active must hold.
    if (side != 0) {
      const double held = side > 0 ? hi : lo;
      const double miss = std::isfinite(held) ? std::abs(v - held) : kInf;
      note(miss / scale, r.activity, name + " reported active but not held");
    }
  }
  if (r.stationarity > worst) r.worst = "stationarity";
  return r;
}

/// CHECKs every residual against `tol`, naming the worst constraint on failure.
inline void checkKkt(const KktResiduals& r, double tol) {
  INFO("worst: " << r.worst);
  CHECK(r.stationarity <= tol);
  CHECK(r.primal <= tol);
  CHECK(r.dual <= tol);
  CHECK(r.complementarity <= tol);
  CHECK(r.activity <= tol);
}

// ---------------------------------------------------------------- brute force

/// Result of enumerating every active set.
struct BruteForceResult {
  bool feasible = false;  ///< some KKT point was found (⇔ the QP is feasible)
  VectorX<double> x;
  double objective = kInf;
};

/// Solves a tiny QP (n ≤ ~6, n + m ≤ ~12) exactly by enumerating its active
/// sets in long double (qporacle::enumerate, tolerances `tol`). By
/// Carathéodory's theorem some independent set certifies the (unique)
/// optimum whenever the QP is feasible, so "no candidate" means "infeasible".
inline BruteForceResult bruteForce(const QpData<double>& qp, double tol = 1e-9) {
  const qporacle::Problem p = qporacle::makeProblem(qp.H, qp.f, qp.lb, qp.ub, qp.A, qp.lA, qp.uA);
  const qporacle::Enumeration e = qporacle::enumerate(p, tol, tol, 0x1p-52);
  BruteForceResult best;
  best.feasible = e.feasible;
  if (e.feasible) {
    best.x = e.x.cast<double>();
    best.objective = static_cast<double>(e.objective);
  }
  return best;
}

/// The solver's test data as a problem of these tests (any type with the
/// fields H, f, lb, ub, A, lA, uA, such as mpc::sim::QpProblem).
template <typename Problem>
QpData<double> toQpData(const Problem& p) {
  QpData<double> qp;
  qp.H = p.H;
  qp.f = p.f;
  qp.lb = p.lb;
  qp.ub = p.ub;
  qp.A = p.A;
  qp.lA = p.lA;
  qp.uA = p.uA;
  return qp;
}

}  // namespace qptest
