// The closed-loop runner instantiated for N = 10, 20 and 40 (see
// scenario_run.hpp). One translation unit: the planners share the compiled QP
// solver (detail::QpCore), so three horizons here cost less compile time than
// three separate files.
#include "scenario_run.hpp"

namespace mpc::sim {
template RunResult runWithHorizon<10>(const Scenario&, const RunOptions&, SmoothingMode);
template RunResult runWithHorizon<20>(const Scenario&, const RunOptions&, SmoothingMode);
template RunResult runWithHorizon<40>(const Scenario&, const RunOptions&, SmoothingMode);
}  // namespace mpc::sim
