// Shared pieces of the Python module `mpc` (src/python/): NumPy views that
// keep their owner alive, and the per-scalar binders defined in the other
// translation units of the module.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mpc::python {

namespace py = pybind11;

/// A read-only NumPy view of `rows`×`cols` scalars stored column-major at
/// `data` (Eigen's default), alive as long as `owner`.
template <typename Scalar>
py::array readOnlyView(const Scalar* data, py::ssize_t rows, py::ssize_t cols, py::handle owner) {
  const auto size = static_cast<py::ssize_t>(sizeof(Scalar));
  py::array view(py::dtype::of<Scalar>(), {rows, cols}, {size, size * rows}, data, owner);
  py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

/// The same for a vector of `size` scalars.
template <typename Scalar>
py::array readOnlyView(const Scalar* data, py::ssize_t size, py::handle owner) {
  py::array view(py::dtype::of<Scalar>(), {size}, {static_cast<py::ssize_t>(sizeof(Scalar))}, data,
                 owner);
  py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

/// An array argument as C-ordered Scalars: NumPy's own when it is one, else a copy
/// (another dtype, Fortran order, negative strides, or a broadcast view's zero
/// strides, which Eigen would read as "the default"). TypeError when it is not
/// numbers.
template <typename Scalar>
using Numbers = py::array_t<Scalar, py::array::c_style | py::array::forcecast>;

/// Whether an array holds a vector: shape (n,), or one row or one column.
inline bool isVector(const py::array& a) {
  return a.ndim() == 1 || (a.ndim() == 2 && (a.shape(0) == 1 || a.shape(1) == 1));
}

/// A vector argument of exactly Size numbers; ValueError otherwise.
template <int Size, typename Scalar = double>
Eigen::Matrix<Scalar, Size, 1> fixedVector(const Numbers<Scalar>& a, const char* name) {
  if (!isVector(a) || a.size() != Size) {
    throw py::value_error(std::string(name) + " must have " + std::to_string(Size) + " entries");
  }
  return Eigen::Map<const Eigen::Matrix<Scalar, Size, 1>>(a.data());
}

/// Binds the planners of one scalar type (planner_bindings.hpp: bindPlanners).
void bindPlannersDouble(py::module_& m);
void bindPlannersFloat(py::module_& m);

}  // namespace mpc::python
