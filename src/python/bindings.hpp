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

/// Binds the planners of one scalar type (planner_bindings.hpp: bindPlanners).
void bindPlannersDouble(py::module_& m);
void bindPlannersFloat(py::module_& m);

}  // namespace mpc::python
