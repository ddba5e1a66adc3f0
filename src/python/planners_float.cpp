// The float planners (one translation unit per scalar: they compile in parallel).
#include "planner_bindings.hpp"

void mpc::python::bindPlannersFloat(py::module_& m) { bindPlanners<float>(m, "Float"); }
