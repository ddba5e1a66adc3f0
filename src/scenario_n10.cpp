// The closed-loop runner instantiated for N = 10 (see scenario_run.hpp).
#include "scenario_run.hpp"

namespace mpc::sim {
template RunResult runWithHorizon<10>(const Scenario&, const RunOptions&, SmoothingMode);
}  // namespace mpc::sim
