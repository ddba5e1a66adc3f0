// Member definitions of mpc::QpSolver: storage and forwarding to the
// algorithm in detail::QpCore. Included at the end of <mpc/qp/qp_solver.hpp>,
// which holds the interface and the documentation.
#pragma once

#include <mpc/qp/qp_solver.hpp>

namespace mpc {

template <typename Scalar, int NumVars, int MaxRows>
QpSolver<Scalar, NumVars, MaxRows>::QpSolver() : QpSolver(NumVars, MaxRows) {
  static_assert(NumVars != Eigen::Dynamic && MaxRows != Eigen::Dynamic,
                "QpSolver(): give the sizes at run time when a template size is Dynamic");
}

template <typename Scalar, int NumVars, int MaxRows>
QpSolver<Scalar, NumVars, MaxRows>::QpSolver(int num_vars, int max_rows) {
  eigen_assert(num_vars > 0 && max_rows >= 0 && "QpSolver: sizes must be positive");
  eigen_assert((NumVars == Eigen::Dynamic || NumVars == num_vars) &&
               "QpSolver: num_vars disagrees with the template");
  eigen_assert((MaxRows == Eigen::Dynamic || MaxRows == max_rows) &&
               "QpSolver: max_rows disagrees with the template");
  const int n = num_vars;
  const int m = std::max(max_rows, 1);  // storage for at least one row keeps Eigen's vector shapes
  Storage& s = store_;
  for (auto* a : {&s.hessian, &s.hinv, &s.hessian_by_block, &s.inverse_by_block, &s.ldl_factor}) {
    detail::allocate(*a, n, n);
  }
  for (auto* v : {&s.order, &s.block_end, &s.position, &s.block_of, &s.next_twin,
                  &s.ws_constraint}) {
    detail::allocate(*v, n, 1);
  }
  for (auto* v : {&s.has_earlier_twin, &s.ws_sign}) detail::allocate(*v, n, 1);
  for (auto* v : {&s.f, &s.lb, &s.ub, &s.x_unc, &s.gathered, &s.product, &s.x, &s.bound_mult,
                  &s.lambda_star, &s.lambda, &s.column, &s.direction, &s.ldl_pivots,
                  &s.ldl_work}) {
    detail::allocate(*v, n, 1);
  }
  detail::allocate(s.at, n, m);
  detail::allocate(s.hinv_at, n, m);
  for (auto* v : {&s.la, &s.ua, &s.row_norm, &s.row_value, &s.row_unc, &s.row_mult}) {
    detail::allocate(*v, m, 1);
  }
  detail::allocate(s.have_direction, m, 1);
  detail::allocate(s.active, n + m, 1);
  detail::allocate(s.warm, n + m, 1);
  core_.bind(store_, settings, n, max_rows);
}

template <typename Scalar, int NumVars, int MaxRows>
QpSolver<Scalar, NumVars, MaxRows>::QpSolver(const QpSolver& other)
    : settings(other.settings), store_(other.store_), core_(other.core_) {
  core_.bind(store_, settings, other.numVars(), other.maxRows());
}

template <typename Scalar, int NumVars, int MaxRows>
QpSolver<Scalar, NumVars, MaxRows>& QpSolver<Scalar, NumVars, MaxRows>::operator=(
    const QpSolver& other) {
  if (this == &other) return *this;
  settings = other.settings;
  store_ = other.store_;  // dynamic members may reallocate: bind again
  core_.assign(other.core_);
  core_.bind(store_, settings, other.numVars(), other.maxRows());
  return *this;
}

template <typename Scalar, int NumVars, int MaxRows>
template <typename DerivedH>
QpStatus QpSolver<Scalar, NumVars, MaxRows>::setHessian(
    const Eigen::MatrixBase<DerivedH>& hessian) {
  return core_.setHessian(hessian);
}

template <typename Scalar, int NumVars, int MaxRows>
template <typename DerivedF, typename DerivedL, typename DerivedU>
QpStatus QpSolver<Scalar, NumVars, MaxRows>::solve(const Eigen::MatrixBase<DerivedF>& f,
                                                    const Eigen::MatrixBase<DerivedL>& lb,
                                                    const Eigen::MatrixBase<DerivedU>& ub) {
  return core_.solve(f, lb, ub);
}

template <typename Scalar, int NumVars, int MaxRows>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA>
QpStatus QpSolver<Scalar, NumVars, MaxRows>::solve(const Eigen::MatrixBase<DerivedF>& f,
                                                    const Eigen::MatrixBase<DerivedL>& lb,
                                                    const Eigen::MatrixBase<DerivedU>& ub,
                                                    const Eigen::MatrixBase<DerivedA>& A,
                                                    const Eigen::MatrixBase<DerivedLA>& lA,
                                                    const Eigen::MatrixBase<DerivedUA>& uA) {
  return core_.solve(f, lb, ub, A, lA, uA);
}

template <typename Scalar, int NumVars, int MaxRows>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA, typename DerivedD>
QpStatus QpSolver<Scalar, NumVars, MaxRows>::solve(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
    const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
    const Eigen::MatrixBase<DerivedD>& row_directions) {
  return core_.solve(f, lb, ub, A, lA, uA, row_directions);
}

template <typename Scalar, int NumVars, int MaxRows>
void QpSolver<Scalar, NumVars, MaxRows>::setWarmStart(const ActiveSet& active) {
  if (active.size() != store_.warm.size()) return;
  store_.warm = active;
  core_.armWarmStart();
}

}  // namespace mpc
