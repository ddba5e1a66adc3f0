// The double planners (one translation unit per scalar: they compile in parallel).
#include "planner_bindings.hpp"

void mpc::python::bindPlannersDouble(py::module_& m) { bindPlanners<double>(m, "Double"); }
