// The closed-loop runner instantiated for N = 40 (see scenario_run.hpp).
#include "scenario_run.hpp"

namespace mpc::sim {
template RunResult runWithHorizon<40>(const Scenario&, const RunOptions&, SmoothingMode);
}  // namespace mpc::sim
