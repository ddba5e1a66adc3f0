// Tolerances that follow the scalar's precision: the solver's defaults, and
// the planner's decisions made on the solver's answers.
#pragma once

#include <limits>

namespace mpc::detail {

/// Picks a tolerance by the scalar's precision: `double`-like or `float`-like.
template <typename Scalar>
constexpr Scalar byPrecision(double for_double, double for_float) {
  return std::numeric_limits<Scalar>::epsilon() < Scalar(1e-10) ? Scalar(for_double)
                                                                : Scalar(for_float);
}

}  // namespace mpc::detail
