// Reader for the `.qpseq` text format of QP sequences (format: tests/data/README.md):
// one or more problems  min ½xᵀHx + fᵀx + c  s.t. lA ≤ Ax ≤ uA, lb ≤ x ≤ ub.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace mpc::sim {

/// One QP of a sequence, with what is known of its solution.
struct QpProblem {
  int index = 0;                     ///< K in "problem K": position in the file
  Eigen::MatrixXd H;                 ///< n×n, symmetric
  Eigen::VectorXd f;                 ///< n
  double c = 0.0;                    ///< constant term of the objective
  Eigen::MatrixXd A;                 ///< m×n (m may be 0)
  Eigen::VectorXd lA, uA;            ///< m
  Eigen::VectorXd lb, ub;            ///< n
  std::optional<Eigen::VectorXd> x;  ///< trusted solution, if stored
  std::optional<double> objective;   ///< trusted optimal value, if stored
};

/// A whole file; `error` is empty on success and says what and where otherwise.
struct QpSequence {
  std::vector<QpProblem> problems;
  std::string error;
};

/// Reads a `.qpseq` file. Never throws on malformed input: it reports it.
QpSequence readQpSequence(const std::string& path);

/// Appends `p` as problem p.index to a `.qpseq` stream whose header
/// ("qpseq 1") is already written; numbers round-trip (%.17g, inf, -inf).
void writeQpProblem(std::ostream& out, const QpProblem& p);

}  // namespace mpc::sim
