// mpc.Planner in float for the compiled horizons.
#include "planner_bindings.hpp"

namespace mpc::python {

void bindPlannersFloat(py::module_& m) {
  bindPlanner<10, float>(m, "Planner10Float");
  bindPlanner<20, float>(m, "Planner20Float");
  bindPlanner<40, float>(m, "Planner40Float");
}

}  // namespace mpc::python
