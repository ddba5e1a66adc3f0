#!/usr/bin/env bash
# Installs the Debian packages needed to build, test and run mpc, if any are
# missing. Used by cmake/run-tests.sh and cmake/run-example.sh; can be run on
# its own (bash cmake/install-deps.sh) or sourced (defines mpc_install_deps,
# which installs MPC_DEB_PACKAGES).
#
# Optional lists, named on the command line instead of the default one:
#   bash cmake/install-deps.sh mcu           the bare-metal cross toolchain
#                                            and QEMU (cmake/run-mcu.sh)
#   bash cmake/install-deps.sh default mcu   both

MPC_DEB_PACKAGES=(
  cmake g++ make
  libeigen3-dev catch2 libbenchmark-dev libcli11-dev nlohmann-json3-dev
  gnuplot-nox
  python3-dev pybind11-dev python3-numpy python3-pytest python3-matplotlib
)

MPC_DEB_PACKAGES_MCU=(
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib
  qemu-system-arm
)

mpc_install_deps() {
  if ! command -v dpkg >/dev/null 2>&1; then
    echo "install-deps: no dpkg (not Debian/Ubuntu); install these yourself: ${MPC_DEB_PACKAGES[*]}" >&2
    return 0
  fi

  local missing=() pkg
  for pkg in "${MPC_DEB_PACKAGES[@]}"; do
    if ! dpkg -s "$pkg" 2>/dev/null | grep -q '^Status: install ok installed'; then
      missing+=("$pkg")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi

  echo "install-deps: installing ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "install-deps: not root and no sudo; cannot install ${missing[*]}" >&2
      return 1
    fi
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q || return 1
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -q --no-install-recommends "${missing[@]}" || return 1
}

# Run directly rather than sourced: do the installation.
if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  set -euo pipefail
  if [ $# -gt 0 ]; then
    selected=()
    for list in "$@"; do
      case "$list" in
        default) selected+=("${MPC_DEB_PACKAGES[@]}") ;;
        mcu) selected+=("${MPC_DEB_PACKAGES_MCU[@]}") ;;
        *) echo "install-deps: unknown package list '$list' (default, mcu)" >&2; exit 2 ;;
      esac
    done
    MPC_DEB_PACKAGES=("${selected[@]}")
  fi
  mpc_install_deps
fi
