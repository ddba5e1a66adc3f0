#!/usr/bin/env bash
# Installs missing dependencies, then configures, builds and tests the
# release preset (build/release). Extra arguments are passed to ctest,
# e.g. `bash cmake/run-tests.sh -L consumer` or `-R qp`.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
source cmake/install-deps.sh
mpc_install_deps

cmake --preset release
cmake --build --preset release -j 2
ctest --preset release -j 2 --output-on-failure "$@"
