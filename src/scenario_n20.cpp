// The closed-loop runner instantiated for N = 20 (see scenario_run.hpp).
#include "scenario_run.hpp"

namespace mpc::sim {
template RunResult runWithHorizon<20>(const Scenario&, const RunOptions&, SmoothingMode);
}  // namespace mpc::sim
