// An independent judge of QP answers, in long double: the acceptance tests
// documented at mpc::QpStatus recomputed from the problem data, and a
// brute-force solver that enumerates active sets for tiny problems. Used by
// the Catch tests and by the fuzz targets (no test framework here).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace qporacle {

using Real = long double;
using MatrixR = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic>;
using VectorR = Eigen::Matrix<Real, Eigen::Dynamic, 1>;

/// min ½xᵀHx + fᵀx s.t. lb ≤ x ≤ ub, lA ≤ Ax ≤ uA, exactly as the solver saw it.
struct Problem {
  MatrixR H, A;
  VectorR f, lb, ub, lA, uA;
  int n() const { return static_cast<int>(H.rows()); }
  int m() const { return static_cast<int>(A.rows()); }
  Real lower(int c) const { return c < n() ? lb(c) : lA(c - n()); }
  Real upper(int c) const { return c < n() ? ub(c) : uA(c - n()); }
  VectorR normal(int c) const {
    if (c < n()) return VectorR::Unit(n(), c);
    return A.row(c - n()).transpose();
  }
};

template <typename DH, typename Df, typename Dl, typename Du, typename DA, typename DlA,
          typename DuA>
Problem makeProblem(const DH& H, const Df& f, const Dl& lb, const Du& ub, const DA& A,
                    const DlA& lA, const DuA& uA) {
  Problem p;
  p.H = H.template cast<Real>();
  p.f = f.template cast<Real>();
  p.lb = lb.template cast<Real>();
  p.ub = ub.template cast<Real>();
  p.A = A.template cast<Real>();
  p.lA = lA.template cast<Real>();
  p.uA = uA.template cast<Real>();
  // H as the solver reads it: the lower triangle, mirrored.
  for (int j = 0; j < p.n(); ++j) {
    for (int i = 0; i < j; ++i) p.H(i, j) = p.H(j, i);
  }
  return p;
}

/// An answer: x, multipliers in the solver's sign convention
/// (Hx + f + y_b + Aᵀy_r = 0), and the side each constraint holds.
struct Answer {
  VectorR x, y_bounds, y_rows;
  std::vector<int> sides;  ///< n + m entries: −1, 0, +1
};

template <typename Solver>
Answer readAnswer(const Solver& solver, int m) {
  Answer a;
  const int n = solver.numVars();
  a.x = solver.solution().template cast<Real>();
  a.y_bounds = solver.boundMultipliers().template cast<Real>();
  a.y_rows = solver.rowMultipliers().head(m).template cast<Real>();
  a.sides.resize(static_cast<std::size_t>(n + m));
  for (int c = 0; c < n + m; ++c) a.sides[static_cast<std::size_t>(c)] = solver.activeSet()(c);
  return a;
}

/// The measured values of the documented tests over their allowances.
struct Verdict {
  Real primal = 0;  ///< worst violation (or distance to a held side) / τp(‖N‖ + |N|ᵀ|x|)
  Real stationarity = 0;  ///< max_i |Hx + f + Σ y N|_i / τd·s_i
  Real sign = 0;          ///< worst wrong-signed |y||N_i| / τd·s_i
  int worst_constraint = -1;
  Real worst() const { return std::max({primal, stationarity, sign}); }
};

inline Real ratioOf(Real measured, Real allowance) {
  if (!(measured > 0)) return 0;
  if (!(allowance > 0)) return std::numeric_limits<Real>::infinity();
  return measured / allowance;
}

/// The acceptance tests of mpc::QpStatus, in long double, for tolerances
/// (tp, td) and the solver's machine epsilon. Complementarity: a constraint with y ≠ 0 must sit at
/// the side its multiplier's sign names.
inline Verdict judge(const Problem& p, const Answer& a, Real tp, Real td, Real epsilon) {
  Verdict v;
  const int n = p.n();
  const int m = p.m();
  if (!a.x.allFinite() || !a.y_bounds.allFinite() || !a.y_rows.allFinite()) {
    v.primal = std::numeric_limits<Real>::infinity();
    return v;
  }
  VectorR y(n + m);
  y << a.y_bounds, a.y_rows;
  // Multipliers at the rounding level of the solver's Gram solve are zero:
  // within n·ε of the largest |y|‖N‖∞ among the constraints coupled to them
  // (variables joined by H's non-zeros and by the normals of the active
  // constraints). A bound's, which the solver takes from its own
  // stationarity entry, only when of the wrong sign.
  std::vector<int> group(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) group[static_cast<std::size_t>(i)] = i;
  auto root = [&](int i) {
    while (group[static_cast<std::size_t>(i)] != i) i = group[static_cast<std::size_t>(i)];
    return i;
  };
  auto join = [&](int i, int j) { group[static_cast<std::size_t>(root(i))] = root(j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (p.H(i, j) != 0) join(i, j);
    }
  }
  auto support = [&](int c) {
    std::vector<int> s;
    const VectorR nc = p.normal(c);
    for (int j = 0; j < n; ++j) {
      if (nc(j) != 0) s.push_back(j);
    }
    return s;
  };
  for (int c = 0; c < n + m; ++c) {
    if (y(c) == 0 && a.sides[static_cast<std::size_t>(c)] == 0) continue;
    const std::vector<int> s = support(c);
    for (int j : s) join(j, s.front());
  }
  VectorR largest = VectorR::Zero(n);
  for (int c = 0; c < n + m; ++c) {
    const std::vector<int> s = support(c);
    if (y(c) == 0 || s.empty()) continue;
    Real& level = largest(root(s.front()));
    level = std::max(level, std::abs(y(c)) * p.normal(c).cwiseAbs().maxCoeff());
  }
  for (int c = 0; c < n + m; ++c) {
    const std::vector<int> s = support(c);
    const int side = a.sides[static_cast<std::size_t>(c)];
    const bool wrong_signed =
        p.lower(c) != p.upper(c) && ((side > 0 && y(c) < 0) || (side < 0 && y(c) > 0));
    if (y(c) == 0 || (c < n && !wrong_signed) || s.empty()) continue;
    if (std::abs(y(c)) * p.normal(c).cwiseAbs().maxCoeff() <=
        n * epsilon * largest(root(s.front()))) {
      y(c) = 0;
    }
  }
  VectorR r = p.H * a.x + p.f;
  VectorR s = p.H.cwiseAbs() * a.x.cwiseAbs() + p.f.cwiseAbs();
  for (int c = 0; c < n + m; ++c) {
    if (y(c) == 0) continue;
    const VectorR nc = p.normal(c);
    r += y(c) * nc;
    s += std::abs(y(c)) * nc.cwiseAbs();
  }
  for (int i = 0; i < n; ++i) {
    v.stationarity = std::max(v.stationarity, ratioOf(std::abs(r(i)), td * s(i)));
  }
  for (int c = 0; c < n + m; ++c) {
    const VectorR nc = p.normal(c);
    const Real value = nc.dot(a.x);
    const Real lo = p.lower(c);
    const Real hi = p.upper(c);
    const Real allowance = tp * (nc.norm() + nc.cwiseAbs().dot(a.x.cwiseAbs()));
    Real excess = std::max({lo - value, value - hi, Real(0)});
    // The side held: as reported, or as a stray multiplier's sign names it.
    int held = a.sides[static_cast<std::size_t>(c)];
    if (held == 0 && y(c) != 0) held = y(c) > 0 ? 1 : -1;
    if (held != 0) {
      const Real side = lo == hi ? lo : (held > 0 ? hi : lo);
      excess = std::isfinite(static_cast<double>(side)) ? std::max(excess, std::abs(value - side))
                                                        : std::numeric_limits<Real>::infinity();
    }
    const Real pr = ratioOf(excess, allowance);
    if (pr > v.primal) {
      v.primal = pr;
      v.worst_constraint = c;
    }
    if (lo != hi && held != 0) {
      const Real wrong = held > 0 ? std::max(Real(0), -y(c)) : std::max(Real(0), y(c));
      for (int i = 0; i < n; ++i) {
        if (nc(i) != 0) v.sign = std::max(v.sign, ratioOf(wrong * std::abs(nc(i)), td * s(i)));
      }
    }
  }
  return v;
}

/// ½xᵀHx + fᵀx in long double.
inline Real objective(const Problem& p, const VectorR& x) {
  return Real(0.5) * x.dot(p.H * x) + p.f.dot(x);
}

/// Result of enumerating the active sets of a tiny problem.
struct Enumeration {
  bool feasible = false;  ///< a KKT point passed the tests at the given tolerances
  VectorR x;
  Real objective = std::numeric_limits<Real>::infinity();
  Real best_ratio = std::numeric_limits<Real>::infinity();  ///< judge() of the best point
};

/// Number of sets W that enumerate() would solve: choices of at most n
/// constraints, each at one of its finite sides.
inline double enumerationSize(const Problem& p) {
  const int n = p.n();
  std::vector<double> ways(static_cast<std::size_t>(n + 1), 0.0);  // by set size
  ways[0] = 1.0;
  for (int c = 0; c < n + p.m(); ++c) {
    const Real lo = p.lower(c);
    const Real hi = p.upper(c);
    const double sides = lo == hi ? 1.0
                                  : (lo > -std::numeric_limits<Real>::infinity() ? 1.0 : 0.0) +
                                        (hi < std::numeric_limits<Real>::infinity() ? 1.0 : 0.0);
    for (int k = n; k >= 1; --k)
      ways[static_cast<std::size_t>(k)] += sides * ways[static_cast<std::size_t>(k - 1)];
  }
  double total = 0.0;
  for (double w : ways) total += w;
  return total;
}

/// Every set W of at most n constraint sides, its KKT system solved in long
/// double, each candidate judged with judge(tp, td); the feasible candidate
/// of least objective is the minimiser (strict convexity makes it unique).
/// Costs enumerationSize(p) small LU factorisations.
inline Enumeration enumerate(const Problem& p, Real tp, Real td, Real epsilon) {
  const int n = p.n();
  const int nc = n + p.m();
  Enumeration best;
  std::vector<int> choice(static_cast<std::size_t>(nc), 0);
  auto evaluate = [&]() {
    std::vector<int> members;
    for (int c = 0; c < nc; ++c) {
      if (choice[static_cast<std::size_t>(c)] != 0) members.push_back(c);
    }
    const int q = static_cast<int>(members.size());
    MatrixR kkt = MatrixR::Zero(n + q, n + q);
    VectorR rhs(n + q);
    kkt.topLeftCorner(n, n) = p.H;
    rhs.head(n) = -p.f;
    for (int i = 0; i < q; ++i) {
      const int c = members[static_cast<std::size_t>(i)];
      const VectorR nc_i = p.normal(c);
      kkt.block(n + i, 0, 1, n) = nc_i.transpose();
      kkt.block(0, n + i, n, 1) = nc_i;
      rhs(n + i) = choice[static_cast<std::size_t>(c)] > 0 ? p.upper(c) : p.lower(c);
    }
    Eigen::FullPivLU<MatrixR> lu(kkt);
    if (!lu.isInvertible()) return;
    const VectorR sol = lu.solve(rhs);
    if (!sol.allFinite()) return;
    Answer a;
    a.x = sol.head(n);
    a.y_bounds = VectorR::Zero(n);
    a.y_rows = VectorR::Zero(p.m());
    a.sides.assign(static_cast<std::size_t>(nc), 0);
    for (int i = 0; i < q; ++i) {
      const int c = members[static_cast<std::size_t>(i)];
      (c < n ? a.y_bounds(c) : a.y_rows(c - n)) = sol(n + i);
      a.sides[static_cast<std::size_t>(c)] = choice[static_cast<std::size_t>(c)];
    }
    const Verdict v = judge(p, a, tp, td, epsilon);
    if (!(v.worst() <= 1)) return;
    const Real obj = objective(p, a.x);
    if (!best.feasible || obj < best.objective) {
      best.feasible = true;
      best.objective = obj;
      best.x = a.x;
      best.best_ratio = v.worst();
    }
  };
  auto recurse = [&](auto& self, int c, int count) -> void {
    if (c == nc) {
      evaluate();
      return;
    }
    choice[static_cast<std::size_t>(c)] = 0;
    self(self, c + 1, count);
    if (count < n) {
      const Real lo = p.lower(c);
      const Real hi = p.upper(c);
      if (lo == hi) {
        choice[static_cast<std::size_t>(c)] = 1;
        self(self, c + 1, count + 1);
      } else {
        if (lo > -std::numeric_limits<Real>::infinity()) {
          choice[static_cast<std::size_t>(c)] = -1;
          self(self, c + 1, count + 1);
        }
        if (hi < std::numeric_limits<Real>::infinity()) {
          choice[static_cast<std::size_t>(c)] = 1;
          self(self, c + 1, count + 1);
        }
      }
    }
    choice[static_cast<std::size_t>(c)] = 0;
  };
  recurse(recurse, 0, 0);
  return best;
}

}  // namespace qporacle
