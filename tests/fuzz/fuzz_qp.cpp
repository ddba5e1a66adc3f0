// libFuzzer target: every input is a QP case (qp_fuzz_case.hpp); a wrong
// answer aborts, as do the sanitizers on any crash, overflow or leak.
#include "fuzz/qp_fuzz_case.hpp"

#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string failure = qpfuzz::runCase(data, size);
  if (!failure.empty()) {
    std::fprintf(stderr, "fuzz_qp: %s\n", failure.c_str());
    std::abort();
  }
  return 0;
}
