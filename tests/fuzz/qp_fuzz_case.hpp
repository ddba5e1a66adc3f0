// One fuzz case of the QP solver: bytes decode into a small QP (n ≤ 6,
// m ≤ 6) of any scale and shape — nearly singular or badly scaled H,
// duplicated, zero and parallel rows, equalities, infinite sides, huge and
// tiny magnitudes, NaN and Inf — solved in double or float by a fixed-size
// or a dynamic solver, cold and then warm. The answer is judged by the
// long-double oracle (tests/qp_oracle.hpp): runCase() returns what went
// wrong, or an empty string. Any byte string is a valid case.
#pragma once

#include <mpc/qp/qp_solver.hpp>

#include "fuzz/fuzz_bytes.hpp"
#include "qp_oracle.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

namespace qpfuzz {

using fuzzing::Bytes;

using MatrixD = Eigen::MatrixXd;
using VectorD = Eigen::VectorXd;
using RowMajorD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Case {
  MatrixD H;
  VectorD f, lb, ub, lA, uA;
  RowMajorD A;
  bool use_float = false;
  bool fixed_size = false;
};

constexpr double kInf = std::numeric_limits<double>::infinity();

inline Case decode(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  Case c;
  const unsigned config = in.byte();
  c.use_float = (config & 1u) != 0;
  c.fixed_size = (config & 2u) != 0;
  const int max_exp = c.use_float ? 15 : 150;
  const int n = 1 + in.below(6);
  const int m = in.below(7);
  // H: G Gᵀ + δI of several shapes, times 10^e; or, rarely, raw bytes.
  const int shape = in.below(8);
  MatrixD g(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) g(i, j) = in.unit();
  }
  const int rank = 1 + in.below(n);
  const double delta = std::pow(10.0, -in.below(c.use_float ? 7 : 14));
  switch (shape) {
    case 0:  // raw entries (asymmetric, indefinite, NaN: must be refused)
      c.H = MatrixD(n, n);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) c.H(i, j) = in.number(max_exp);
      }
      break;
    case 1:  // diagonal of wide spread
      c.H = MatrixD::Zero(n, n);
      for (int i = 0; i < n; ++i) c.H(i, i) = std::pow(10.0, in.below(13) - 6);
      break;
    case 2:  // nearly singular: rank-deficient G plus δI
      c.H = g.leftCols(rank) * g.leftCols(rank).transpose() + delta * MatrixD::Identity(n, n);
      break;
    case 3: {  // block diagonal (as the planner's per-axis H)
      c.H = g * g.transpose() + delta * MatrixD::Identity(n, n);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          if ((i % 2) != (j % 2)) c.H(i, j) = 0.0;
        }
      }
      break;
    }
    default: c.H = g * g.transpose() + (0.1 + std::abs(in.unit())) * MatrixD::Identity(n, n); break;
  }
  if (shape != 0) {
    const double scale =
        std::pow(10.0, in.below(2 * (c.use_float ? 8 : 20) + 1) - (c.use_float ? 8 : 20));
    c.H = (scale * c.H).eval();
    c.H = (0.5 * (c.H + c.H.transpose())).eval();
  }
  // f at its own scale.
  c.f = VectorD(n);
  const double f_scale =
      std::pow(10.0, in.below(2 * (c.use_float ? 8 : 20) + 1) - (c.use_float ? 8 : 20));
  for (int i = 0; i < n; ++i) c.f(i) = f_scale * in.number(max_exp);
  // Bounds.
  c.lb = VectorD::Constant(n, -kInf);
  c.ub = VectorD::Constant(n, kInf);
  for (int i = 0; i < n; ++i) {
    const int kind = in.below(6);
    const double v = in.number(max_exp);
    const double w = std::abs(in.number(max_exp));
    // clang-format off
    if (kind == 1) c.lb(i) = v;
    if (kind == 2) c.ub(i) = v;
    if (kind == 3) { c.lb(i) = v; c.ub(i) = v + w; }
    if (kind == 4) { c.lb(i) = v; c.ub(i) = v; }
    if (kind == 5) { c.lb(i) = v; c.ub(i) = v - w; }  // lb > ub unless w = 0: refused
    // clang-format on
  }
  // Rows: random, zero, duplicated, scaled or negated copies, bound-parallel.
  c.A = RowMajorD::Zero(m, n);
  c.lA = VectorD::Constant(m, -kInf);
  c.uA = VectorD::Constant(m, kInf);
  for (int k = 0; k < m; ++k) {
    const int kind = in.below(8);
    const double row_scale =
        std::pow(10.0, in.below(2 * (c.use_float ? 6 : 10) + 1) - (c.use_float ? 6 : 10));
    if (kind == 1) {
      // zero row
    } else if (kind == 2 && k > 0) {
      c.A.row(k) = c.A.row(in.below(k));
    } else if (kind == 3 && k > 0) {
      c.A.row(k) = -row_scale * c.A.row(in.below(k));
    } else if (kind == 4) {
      c.A(k, in.below(n)) = row_scale;
    } else {
      for (int j = 0; j < n; ++j) c.A(k, j) = in.below(4) == 0 ? 0.0 : row_scale * in.unit();
      if (in.below(32) == 0) c.A(k, in.below(n)) = in.number(max_exp);  // NaN, Inf, huge
    }
    const int sides = in.below(5);
    const double v = row_scale * in.number(max_exp);
    const double w = row_scale * std::abs(in.number(max_exp));
    // clang-format off
    if (sides == 0) c.lA(k) = v;
    if (sides == 1) c.uA(k) = v;
    if (sides == 2) { c.lA(k) = v; c.uA(k) = v + w; }
    if (sides == 3) { c.lA(k) = v; c.uA(k) = v; }
    // clang-format on
  }
  return c;
}

template <typename Scalar, typename Solver>
std::string solveAndJudge(Solver& solver, const Case& c) {
  using MatrixS = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using RowMajorS = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using VectorS = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  const MatrixS H = c.H.cast<Scalar>();
  const VectorS f = c.f.cast<Scalar>(), lb = c.lb.cast<Scalar>(), ub = c.ub.cast<Scalar>();
  const VectorS lA = c.lA.cast<Scalar>(), uA = c.uA.cast<Scalar>();
  const RowMajorS A = c.A.cast<Scalar>();
  const int m = static_cast<int>(A.rows());
  const mpc::QpSetupStatus setup = solver.setHessian(H);
  const qporacle::Problem p = qporacle::makeProblem(H, f, lb, ub, A, lA, uA);
  const auto tp = static_cast<qporacle::Real>(solver.settings.primal_tolerance);
  const auto td = static_cast<qporacle::Real>(solver.settings.dual_tolerance);
  const auto eps = static_cast<qporacle::Real>(std::numeric_limits<Scalar>::epsilon());

  // The enumerations, each once per case, when a verdict needs it, and only
  // where they are cheap (≤ 5 000 sets: under the sanitizers one takes up to
  // about 5 s, half the fuzzer's time limit per input).
  const bool can_enumerate = qporacle::enumerationSize(p) <= 5000.0;
  bool have_optimum = false;
  bool have_strict = false;
  qporacle::Enumeration optimum;  // at the solver's tolerances: for an Optimal
  qporacle::Enumeration strict;   // at a hundredth of them: for an Infeasible
  auto enumeration = [&](bool at_margin) -> const qporacle::Enumeration& {
    if (at_margin && !have_strict) {
      strict = qporacle::enumerate(p, tp / 100, td / 100, eps / 100);
      have_strict = true;
    } else if (!at_margin && !have_optimum) {
      optimum = qporacle::enumerate(p, tp, td, eps);
      have_optimum = true;
    }
    return at_margin ? strict : optimum;
  };
  char message[256];
  auto check = [&](mpc::QpStatus status, const char* which) -> std::string {
    const auto& info = solver.info();
    if (info.status != status)
      return std::string(which) + ": info().status differs from the return";
    if (!solver.solution().allFinite() || !solver.boundMultipliers().allFinite() ||
        !solver.rowMultipliers().allFinite()) {
      return std::string(which) + ": a non-finite value left the solver";
    }
    if (!std::isfinite(info.objective) || !std::isfinite(info.primal_residual) ||
        !std::isfinite(info.dual_residual) || !std::isfinite(info.tolerance_ratio)) {
      return std::string(which) + ": non-finite info";
    }
    if (setup != mpc::QpSetupStatus::Success && status != mpc::QpStatus::InvalidInput) {
      return std::string(which) + ": solved without a Hessian";
    }
    const qporacle::Answer a = qporacle::readAnswer(solver, m);
    if (status == mpc::QpStatus::Optimal) {
      const qporacle::Verdict v = qporacle::judge(p, a, tp, td, eps);
      // The solver measured in working precision; the oracle's long double
      // differs from it by rounding only.
      if (!(v.worst() <= 2)) {
        std::snprintf(message, sizeof message,
                      "%s: Optimal rejected by the oracle (primal %.3Lg at %d, stationarity %.3Lg, "
                      "sign %.3Lg)",
                      which, v.primal, v.worst_constraint, v.stationarity, v.sign);
        return message;
      }
      if (can_enumerate && enumeration(false).feasible) {
        const qporacle::Enumeration& e = enumeration(false);
        const qporacle::Real j = qporacle::objective(p, a.x);
        const qporacle::Real size = std::abs(qporacle::Real(0.5) * a.x.dot(p.H * a.x)) +
                                    std::abs(p.f.dot(a.x)) + std::abs(e.objective);
        // Points within the primal allowance τp(1 + |x_i|) of the feasible
        // set differ in objective by up to the gradient times that much.
        const qporacle::VectorR gradient = p.H * a.x + p.f;
        qporacle::Real fuzz = 0;
        for (int i = 0; i < p.n(); ++i) fuzz += std::abs(gradient(i)) * tp * (1 + std::abs(a.x(i)));
        if (j > e.objective + std::sqrt(td) * size + 10 * fuzz) {
          std::snprintf(message, sizeof message,
                        "%s: Optimal objective %.17Lg above the enumerated %.17Lg", which, j,
                        e.objective);
          return message;
        }
      }
    }
    if (status == mpc::QpStatus::Infeasible) {
      // A point that meets every test with a hundredfold margin contradicts it.
      // ... unless it exists only thanks to the normals' last digits: the
      // solver's ray treats normals within τd as equal (QpStatus), so the
      // optimum counts only where a τd-relative change of the normals moves
      // no constraint by more than 100 times its side-scaled tolerance.
      if (can_enumerate && enumeration(true).feasible) {
        bool robust = true;
        for (int c = 0; c < p.n() + p.m() && robust; ++c) {
          const qporacle::VectorR nc = p.normal(c);
          qporacle::Real side = 0;
          for (qporacle::Real v : {p.lower(c), p.upper(c)}) {
            if (std::isfinite(static_cast<double>(v))) side = std::max(side, std::abs(v));
          }
          robust = td * nc.cwiseAbs().dot(strict.x.cwiseAbs()) <= 100 * tp * (nc.norm() + side);
        }
        if (robust)
          return std::string(which) + ": Infeasible, but the enumeration found the optimum";
      }
    }
    return std::string();
  };
  const mpc::QpStatus cold = solver.solve(f, lb, ub, A, lA, uA);
  std::string failure = check(cold, "cold");
  if (!failure.empty()) return failure;
  // Warm: the cold answer's own active set.
  const typename Solver::ActiveSet warm = solver.activeSet();
  solver.setWarmStart(warm);
  const mpc::QpStatus again = solver.solve(f, lb, ub, A, lA, uA);
  failure = check(again, "warm");
  if (!failure.empty()) return failure;
  if ((cold == mpc::QpStatus::Optimal) != (again == mpc::QpStatus::Optimal) &&
      (cold == mpc::QpStatus::Infeasible || again == mpc::QpStatus::Infeasible)) {
    return "cold and warm disagree on feasibility";
  }
  return std::string();
}

template <typename Scalar, int N>
std::string runFixed(const Case& c) {
  if constexpr (N > 6) {
    return std::string();
  } else {
    if (c.H.rows() != N) return runFixed<Scalar, N + 1>(c);
    mpc::QpSolver<Scalar, N, 6> solver;
    return solveAndJudge<Scalar>(solver, c);
  }
}

template <typename Scalar>
std::string runScalar(const Case& c) {
  if (c.fixed_size) return runFixed<Scalar, 1>(c);
  mpc::QpSolver<Scalar> solver(static_cast<int>(c.H.rows()), static_cast<int>(c.A.rows()));
  return solveAndJudge<Scalar>(solver, c);
}

/// Decodes, solves and judges one case: empty when all is well.
inline std::string runCase(const std::uint8_t* data, std::size_t size) {
  const Case c = decode(data, size);
  return c.use_float ? runScalar<float>(c) : runScalar<double>(c);
}

}  // namespace qpfuzz
