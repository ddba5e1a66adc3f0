// The planners and QP cores that most test files step, declared here and
// compiled once (compiled_once.cpp) instead of in every file that uses them:
// each copy costs seconds of compile time, several times that under the
// sanitizers. mpc_scalar_tests builds its code without SIMD and so compiles
// its own copies.
#pragma once

#include <mpc/planner.hpp>
#include <mpc/qp/qp_solver.hpp>

#ifndef EIGEN_DONT_VECTORIZE
namespace mpc {
extern template class Planner<10, double>;
extern template class Planner<20, double>;
extern template class Planner<10, float>;
extern template class Planner<20, float>;
namespace detail {
extern template class QpCore<double>;
extern template class QpCore<float>;
}  // namespace detail
}  // namespace mpc
#endif
