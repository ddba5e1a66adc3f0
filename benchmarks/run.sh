#!/usr/bin/env bash
# Runs the whole Google Benchmark suite (QP, planner, attitude map) and the
# QP replay in the release preset. Writes one JSON file per binary and a
# short human-readable table into OUT (default: out/bench).
#
#   bash benchmarks/run.sh [OUT]
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=${1:-out/bench}
source cmake/install-deps.sh
mpc_install_deps

cmake --preset release >/dev/null
cmake --build build/release -j 2 --target bench_qp bench_planner bench_map qp_replay
mkdir -p "$out"
table="$out/summary.txt"
{
  echo "machine: $(uname -m), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
  echo "compiler: $(c++ --version | head -1)"
  echo
  build/release/benchmarks/qp_replay --warm --shift 3 tests/data/qp/*.qpseq
  echo
} >"$table"
for bench in bench_qp bench_planner bench_map; do
  build/release/benchmarks/$bench --benchmark_out="$out/$bench.json" \
    --benchmark_out_format=json --benchmark_counters_tabular=true | tee -a "$table"
done
echo "wrote $out/*.json and $table"
