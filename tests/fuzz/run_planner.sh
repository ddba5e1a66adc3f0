#!/usr/bin/env bash
# Builds the libFuzzer target of the planner (clang, ASan + UBSan) and runs
# it for SECONDS (default 60) from the committed seed corpus
# tests/fuzz/planner_corpus/. Compiles under `nice` (one translation unit).
#
#   bash tests/fuzz/run_planner.sh [SECONDS]      # a long run: 1800
#   MPC_FUZZ_SEED=1 bash tests/fuzz/run_planner.sh 60   # CI: a fixed seed, so
#                                                       # a run repeats what was checked
#   MPC_FUZZ_RSS_MB=2048 ...                      # RSS limit (default 4096)
#   MPC_PLANNER_FUZZ_SKIP=nonfinite-plan ...      # look past a known finding
#   MPC_PLANNER_FUZZ_TRACE=1 ...                  # one stderr line per step (coverage)
#
# A failing input lands in build/fuzz-planner/artifacts/; copy it into
# tests/fuzz/planner_regressions/ (replay: build/fuzz-planner/fuzz_planner FILE,
# or plannerfuzz::runPlannerCase() from a Catch test). Skipped, with a message, without clang.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/../.."
seconds=${1:-60}
seed_option=()
if [ -n "${MPC_FUZZ_SEED:-}" ]; then seed_option=(-seed="$MPC_FUZZ_SEED"); fi
cxx=${MPC_FUZZ_CXX:-clang++}

if ! command -v "$cxx" >/dev/null 2>&1; then
  echo "fuzz: $cxx not found; skipped (install clang and libclang-rt-dev)"
  exit 0
fi
out=build/fuzz-planner
mkdir -p "$out/corpus" "$out/artifacts"
probe="$out/probe.cpp"
printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' >"$probe"
if ! "$cxx" -fsanitize=fuzzer "$probe" -o "$out/probe" >/dev/null 2>&1; then
  echo "fuzz: $cxx cannot link libFuzzer; skipped (install libclang-rt-dev)"
  exit 0
fi

eigen_include=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo "-I/usr/include/eigen3")
echo "fuzz: building fuzz_planner"
nice -n 10 "$cxx" -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
  -Iinclude -Itests ${eigen_include//-I/-isystem } tests/fuzz/fuzz_planner.cpp -o "$out/fuzz_planner"

echo "fuzz: running fuzz_planner for $seconds s"
set +e
"$out/fuzz_planner" "${seed_option[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb="${MPC_FUZZ_RSS_MB:-4096}" -print_final_stats=1 \
  -artifact_prefix="$out/artifacts/" "$out/corpus" tests/fuzz/planner_corpus >"$out/log.txt" 2>&1
status=$?
set -e
grep -v -e ' NEW ' -e ' REDUCE ' -e ' pulse ' "$out/log.txt" | tail -40
if [ "$status" -ne 0 ]; then
  echo "fuzz: fuzz_planner FAILED (exit $status); inputs in $out/artifacts/"
  exit 1
fi
echo "fuzz: fuzz_planner passed ($seconds s)"
