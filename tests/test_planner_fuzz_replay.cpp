// The planner fuzzer's corpus and every find it made (tests/fuzz/run.sh
// planner), replayed through the fuzz target's own checks. Not built in the
// sanitizer preset: the fuzz stage replays both folders under ASan + UBSan.

#include "compiled_once.hpp"
#include "fuzz/corpus_files.hpp"
#include "fuzz/planner_fuzz_case.hpp"

#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

TEST_CASE("planner fuzz replay: the corpus and every fuzzing find replay cleanly",
          "[planner][flight][fuzz]") {
  int cases = 0;
  for (const char* folder : {"/fuzz/planner_corpus", "/fuzz/planner_regressions"}) {
    for (const auto& [path, bytes] :
         fuzzing::readFolder(std::string(MPC_TEST_DATA_DIR) + "/.." + folder)) {
      CAPTURE(path);
      CHECK(plannerfuzz::runPlannerCase(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                        bytes.size()) == "");
      ++cases;
    }
  }
  CHECK(cases >= 19);
}
