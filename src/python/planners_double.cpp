// mpc.Planner in double for the compiled horizons (one translation unit per
// scalar, so the two compile in parallel).
#include "planner_bindings.hpp"

namespace mpc::python {

void bindPlannersDouble(py::module_& m) {
  bindPlanner<10, double>(m, "Planner10Double");
  bindPlanner<20, double>(m, "Planner20Double");
  bindPlanner<40, double>(m, "Planner40Double");
}

}  // namespace mpc::python
