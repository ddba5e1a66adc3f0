#!/usr/bin/env bash
# Installs missing dependencies, builds the lemniscate example with the
# release preset and runs it; arguments are passed to the example
# (e.g. `bash cmake/run-example.sh --help`).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
source cmake/install-deps.sh
mpc_install_deps

cmake --preset release >/dev/null

if [ -f examples/lemniscate.cpp ]; then
  cmake --build --preset release -j 2 --target lemniscate
  exec build/release/examples/lemniscate "$@"
fi

seq=tests/data/qp/lemniscate-obstacle.qpseq
if [ -f benchmarks/qp_replay.cpp ] && [ -f "$seq" ]; then
  echo "run-example: examples/lemniscate.cpp does not exist yet;" \
       "replaying the recorded lemniscate QPs with qp_replay instead." >&2
  cmake --build --preset release -j 2 --target qp_replay
  exec build/release/benchmarks/qp_replay --warm "$seq"
fi

echo "run-example: neither examples/lemniscate.cpp nor benchmarks/qp_replay.cpp + $seq exists yet; nothing to run." >&2
exit 1
