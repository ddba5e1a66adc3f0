// Eigen storage that is fixed-size when it fits Eigen's stack-object limit and
// dynamic (sized once, at construction) when it does not.
#pragma once

#include <Eigen/Core>

#include <cstddef>

namespace mpc::detail {

/// True when a Rows×Cols matrix of T may be a fixed-size Eigen object:
/// both sizes known and the bytes within EIGEN_STACK_ALLOCATION_LIMIT, which
/// Eigen enforces with a static assertion (a 3N×3N double matrix passes it up
/// to N = 42 only).
constexpr bool fitsFixed(int rows, int cols, std::size_t scalar_bytes) {
  return rows != Eigen::Dynamic && cols != Eigen::Dynamic &&
         static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols) * scalar_bytes <=
             static_cast<std::size_t>(EIGEN_STACK_ALLOCATION_LIMIT);
}

/// A matrix whose capacity is Rows×Cols: fixed-size if that fits, otherwise
/// dynamic. Code that uses it calls `allocate()` once at construction.
template <typename T, int Rows, int Cols>
using Matrix = Eigen::Matrix<T, fitsFixed(Rows, Cols, sizeof(T)) ? Rows : Eigen::Dynamic,
                             fitsFixed(Rows, Cols, sizeof(T)) ? Cols : Eigen::Dynamic>;

/// A column vector of capacity Rows, fixed-size if it fits.
template <typename T, int Rows>
using Vector = Eigen::Matrix<T, fitsFixed(Rows, 1, sizeof(T)) ? Rows : Eigen::Dynamic, 1>;

/// Gives a Matrix/Vector alias its run-time size: a no-op for fixed sizes
/// (their sizes must agree), one allocation for dynamic ones.
template <typename Derived>
void allocate(Eigen::PlainObjectBase<Derived>& object, Eigen::Index rows, Eigen::Index cols) {
  object.resize(rows, cols);
  object.setZero();
}

}  // namespace mpc::detail
