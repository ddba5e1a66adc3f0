#!/usr/bin/env bash
# Builds a libFuzzer target (clang, ASan + UBSan) and runs it for SECONDS
# (default 60) from its committed seed corpus and its earlier finds, which it
# replays first (under the sanitizers: the sanitize preset leaves the planner's
# replay to this stage):
#
#   qp       tests/fuzz/fuzz_qp.cpp, corpus tests/fuzz/corpus/,
#            finds go to tests/fuzz/regressions/ ("QP trust: the fuzz corpus ...")
#   planner  tests/fuzz/fuzz_planner.cpp, corpus tests/fuzz/planner_corpus/,
#            finds go to tests/fuzz/planner_regressions/ ("planner fuzz replay: ...")
#
#   bash tests/fuzz/run.sh [SECONDS] [qp|planner]     # a long run: 1800
#   MPC_FUZZ_SEED=1 bash tests/fuzz/run.sh 60 qp      # CI: a fixed seed, so a run
#                                                     # repeats what was checked
#   MPC_FUZZ_RSS_MB=4096 ...                          # RSS limit (default 8192)
#   MPC_PLANNER_FUZZ_SKIP=nonfinite-plan ...          # planner: look past a known finding
#   MPC_PLANNER_FUZZ_TRACE=1 ...                      # planner: one stderr line per step
#
# A failing input lands in build/fuzz-TARGET/artifacts/; copy it into the
# target's regression folder, where a test replays it on every test run.
# Skipped, with a message, without clang.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/../.."
seconds=${1:-60}
target=${2:-qp}
case "$target" in
  qp) corpus=tests/fuzz/corpus finds=tests/fuzz/regressions ;;
  planner) corpus=tests/fuzz/planner_corpus finds=tests/fuzz/planner_regressions ;;
  *) echo "fuzz: unknown target '$target' (qp or planner)" >&2; exit 2 ;;
esac
seed_option=()
if [ -n "${MPC_FUZZ_SEED:-}" ]; then seed_option=(-seed="$MPC_FUZZ_SEED"); fi
cxx=${MPC_FUZZ_CXX:-clang++}

if ! command -v "$cxx" >/dev/null 2>&1; then
  echo "fuzz: $cxx not found; skipped (install clang and libclang-rt-dev)"
  exit 0
fi
out=build/fuzz-$target
mkdir -p "$out/corpus" "$out/artifacts"
probe="$out/probe.cpp"
printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' >"$probe"
if ! "$cxx" -fsanitize=fuzzer "$probe" -o "$out/probe" >/dev/null 2>&1; then
  echo "fuzz: $cxx cannot link libFuzzer; skipped (install libclang-rt-dev)"
  exit 0
fi

binary="$out/fuzz_$target"
eigen_include=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo "-I/usr/include/eigen3")
echo "fuzz: building fuzz_$target"
"$cxx" -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
  -Iinclude -Itests ${eigen_include//-I/-isystem } "tests/fuzz/fuzz_$target.cpp" -o "$binary"

echo "fuzz: running fuzz_$target for $seconds s"
set +e
"$binary" "${seed_option[@]}" -max_total_time="$seconds" -timeout=10 \
  -rss_limit_mb="${MPC_FUZZ_RSS_MB:-8192}" -print_final_stats=1 \
  -artifact_prefix="$out/artifacts/" "$out/corpus" "$corpus" "$finds" >"$out/log.txt" 2>&1
status=$?
set -e
grep -v -e ' NEW ' -e ' REDUCE ' -e ' pulse ' "$out/log.txt" | tail -40
if [ "$status" -ne 0 ]; then
  echo "fuzz: fuzz_$target FAILED (exit $status); inputs in $out/artifacts/"
  exit 1
fi
echo "fuzz: fuzz_$target passed ($seconds s)"
