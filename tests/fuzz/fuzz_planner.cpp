// libFuzzer target: every input is a planner case (planner_fuzz_case.hpp);
// a broken promise aborts, as do the sanitizers on any crash, overflow or leak.
#include "fuzz/planner_fuzz_case.hpp"

#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string failure = plannerfuzz::runPlannerCase(data, size);
  if (!failure.empty()) {
    std::fprintf(stderr, "fuzz_planner: %s\n", failure.c_str());
    std::abort();
  }
  return 0;
}
