// Member definitions of mpc::QpSolver: argument checks and the hand-over to
// the algorithm in detail::QpCore. Included at the end of
// <mpc/qp/qp_solver.hpp>, which holds the interface and the documentation.
#pragma once

#include <mpc/qp/qp_solver.hpp>

#include <algorithm>
#include <limits>
#include <type_traits>

namespace mpc {

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::QpSolver() : QpSolver(NumVars, MaxRows) {
  static_assert(fixed_sizes,
                "QpSolver(): give the sizes at run time when a template size is Dynamic");
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::QpSolver(int num_vars, int max_rows)
    : workspace_(detail::QpLayout(num_vars, max_rows, block_capacity).size()) {
  eigen_assert(num_vars > 0 && max_rows >= 0 && "QpSolver: sizes must be positive");
  eigen_assert((NumVars == Eigen::Dynamic || NumVars == num_vars) &&
               "QpSolver: num_vars disagrees with the template");
  eigen_assert((MaxRows == Eigen::Dynamic || MaxRows == max_rows) &&
               "QpSolver: max_rows disagrees with the template");
  state_.n = num_vars;
  state_.max_m = max_rows;
  state_.max_block = block_capacity == Eigen::Dynamic ? num_vars : block_capacity;
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedH>
QpSetupStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::setHessian(
    const Eigen::MatrixBase<DerivedH>& hessian) {
  const QpSetupStatus status = core().setHessian(hessian);
  if (state_.largest_block <= maxBlock()) return status;
  // A block beyond the workspace's: move, once, to one for any H (set-up),
  // carrying the last solve's answer and a pending warm start.
  const detail::QpLayout from = layout();
  const detail::QpLayout to(numVars(), maxRows(), numVars());
  grown_.emplace(to.size());
  const auto carry = [](long at, long to_at, long count, const auto* in, auto* out) {
    std::copy(in + at, in + at + count, out + to_at);
  };
  for (const detail::QpVector v : {detail::kX, detail::kBoundMultipliers}) {
    carry(from.vector(v), to.vector(v), numVars(), workspace_.scalar, grown_->scalar);
  }
  carry(from.rowVector(detail::kRowMultipliers), to.rowVector(detail::kRowMultipliers), maxRows(),
        workspace_.scalar, grown_->scalar);
  const long sides = numVars() + maxRows();
  carry(from.activeSigns(), to.activeSigns(), sides, workspace_.sign, grown_->sign);
  carry(from.warmSigns(), to.warmSigns(), sides, workspace_.sign, grown_->sign);
  state_.max_block = numVars();
  return core().setHessian(hessian);
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedA>
detail::RowsAccess<Scalar> QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::rowsOf(
    const Eigen::MatrixBase<DerivedA>& A) {
  static_assert((DerivedA::Flags & Eigen::DirectAccessBit) != 0,
                "QpSolver::solve reads A in place: pass a matrix, map, block or transpose of "
                "one (evaluate an expression into storage first)");
  return {A.derived().data(), A.rowStride(), A.colStride()};
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA>
QpStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::solveImpl(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
    const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
    const Scalar* directions, Eigen::Index direction_stride, bool directions_ok) {
  detail::QpCore<Scalar> solver = core();
  state_.info = QpInfo<Scalar>{};
  state_.info.warm_started = state_.warm_pending;
  const Eigen::Index m = A.rows();
  const bool shapes_ok =
      m <= maxRows() && (m == 0 || A.cols() == numVars()) && lA.size() == m && uA.size() == m;
  // Without branches (a fixed cost of every solve); a NaN fails both comparisons.
  constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
  const QpSettings<Scalar>& s = settings;
  const Scalar limits[] = {s.primal_tolerance, s.dual_tolerance, s.inaccurate_ratio,
                           s.pivot_tolerance, s.max_condition};
  bool settings_ok = (s.max_iterations >= 0) & (s.max_rebuilds >= 0) & (s.refinement_steps >= 0);
  for (const Scalar v : limits) settings_ok &= (v > Scalar(0)) & (v < inf);
  if (!state_.hessian_ready || !shapes_ok || !directions_ok || !settings_ok ||
      !solver.loadVectors(f, lb, ub, lA, uA)) {
    return solver.refuse(QpStatus::InvalidInput);
  }
  return solver.solve(static_cast<int>(m), rowsOf(A), directions, direction_stride);
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedF, typename DerivedL, typename DerivedU>
QpStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::solve(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub) {
  const Eigen::Matrix<Scalar, 0, 1> none;
  const Eigen::Matrix<Scalar, 0, 0> no_rows;
  return solveImpl(f, lb, ub, no_rows, none, none, nullptr, 0, true);
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA>
QpStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::solve(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
    const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA) {
  return solveImpl(f, lb, ub, A, lA, uA, nullptr, 0, true);
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA, typename DerivedD>
QpStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::solveWithDirections(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
    const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
    const Eigen::MatrixBase<DerivedD>& row_directions) {
  static_assert((DerivedD::Flags & Eigen::DirectAccessBit) != 0,
                "QpSolver::solveWithDirections reads the directions in place: pass stored columns");
  // Columns of one entry (n = 1) are contiguous in any storage order.
  const bool ok = row_directions.rows() == numVars() && row_directions.cols() == A.rows() &&
                  (A.rows() == 0 || numVars() == 1 || row_directions.rowStride() == 1);
  return solveImpl(f, lb, ub, A, lA, uA, row_directions.derived().data(),
                   row_directions.colStride(), ok);
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedS>
QpSetupStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::setWarmStart(
    const Eigen::MatrixBase<DerivedS>& active) {
  if (active.size() != numVars() + maxRows()) {
    state_.warm_pending = false;
    return QpSetupStatus::InvalidInput;
  }
  // Read by sign, whatever the type: 5 is Upper, −7 Lower, NaN Inactive. Signed chars
  // (activeSet()'s type) are copied as they are: the solve reads them by sign.
  signed char* warm = signData() + layout().warmSigns();
  if constexpr (std::is_same_v<typename DerivedS::Scalar, signed char>) {
    for (Eigen::Index c = 0; c < active.size(); ++c) warm[c] = active(c);
  } else {
    for (Eigen::Index c = 0; c < active.size(); ++c) {
      const auto side = active(c);
      warm[c] = static_cast<signed char>(side > 0 ? 1 : (side < 0 ? -1 : 0));
    }
  }
  state_.warm_pending = true;
  return QpSetupStatus::Success;
}

template <typename Scalar, int NumVars, int MaxRows, int MaxBlock>
template <typename DerivedV, typename DerivedOut>
QpSetupStatus QpSolver<Scalar, NumVars, MaxRows, MaxBlock>::multiplyByHessianInverse(
    const Eigen::MatrixBase<DerivedV>& v, const Eigen::MatrixBase<DerivedOut>& out_) {
  auto& out = const_cast<Eigen::MatrixBase<DerivedOut>&>(out_);  // Eigen's idiom for blocks
  if (!state_.hessian_ready || v.size() != numVars() || out.size() != numVars()) {
    return QpSetupStatus::InvalidInput;
  }
  Scalar* in = scalarData() + layout().vector(detail::kScratchA);
  Scalar* result = scalarData() + layout().vector(detail::kScratchB);
  for (int i = 0; i < numVars(); ++i) in[i] = v(i);
  core().multiplyByInverse(in, result);
  for (int i = 0; i < numVars(); ++i) out(i) = result[i];
  return QpSetupStatus::Success;
}

}  // namespace mpc
