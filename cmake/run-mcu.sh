#!/usr/bin/env bash
# Builds and runs the bare-metal obstacle run (examples/mcu/README.md):
#  1. the host trace: examples/mcu/host in float, one header per N;
#  2. the Cortex-M4F images (STM32F405 map, netduinoplus2, mps2-an386) and
#     the Cortex-M7 ones (mps2-an500), N = 10 and 20, each linked alone so
#     that one that does not fit is reported and the others still run;
#  3. every runnable image under qemu-system-arm -icount shift=0, with a
#     timeout, printing its mcu-calibration:, mcu-kernels:, mcu-memory: and mcu: lines.
# Exits non-zero if anything failed: a compile or link (an image that does
# not fit its memory map), a QEMU error or timeout, a status that differs
# from the host's, an allocation in a step, a failed calibration or kernel check.
#
#   bash cmake/run-mcu.sh [BUILD_DIR]    default build/mcu
#
# Environment: MPC_MCU_JOBS (build jobs, default 2), MPC_MCU_TIMEOUT
# (seconds per QEMU run, default 60), MPC_INCLUDE_DIR (mpc headers to
# build against, default the repository's include/).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo=$PWD
source cmake/install-deps.sh
MPC_DEB_PACKAGES=(cmake g++ make libeigen3-dev "${MPC_DEB_PACKAGES_MCU[@]}")
mpc_install_deps

build=${1:-build/mcu}
jobs=${MPC_MCU_JOBS:-2}
run_timeout=${MPC_MCU_TIMEOUT:-60}
mkdir -p "$build/logs"
build=$(cd "$build" && pwd)
logs=$build/logs
include_args=()
if [ -n "${MPC_INCLUDE_DIR:-}" ]; then
  include_args=("-DMPC_INCLUDE_DIR=$(cd "$MPC_INCLUDE_DIR" && pwd)")
fi

start=$SECONDS
failures=()
fail() {
  failures+=("$*")
  echo "FAIL: $*"
}

# Runs a command with its output in a log; on failure shows the log's tail.
logged() {
  local log=$1
  shift
  if "$@" >"$log" 2>&1; then
    return 0
  fi
  tail -n 40 "$log"
  return 1
}

horizons=(10 20)

echo "== host trace (float, Eigen scalar paths, no FMA)"
logged "$logs/host-configure.log" cmake -S examples/mcu/host -B "$build/host" "${include_args[@]}" ||
  { echo "run-mcu: host configure failed" >&2; exit 1; }
logged "$logs/host-build.log" cmake --build "$build/host" -j "$jobs" ||
  { echo "run-mcu: host build failed" >&2; exit 1; }
for n in "${horizons[@]}"; do
  mkdir -p "$build/trace/n$n"
  "$build/host/obstacle_trace" "$n" "$build/trace/n$n/host_trace.hpp" ||
    { echo "run-mcu: host trace N=$n failed" >&2; exit 1; }
done

# core board N QEMU-machine ("-": link only: the chip's own map, which
# QEMU cannot run, see examples/mcu/ld/stm32f405.ld)
images=(
  "cortex-m4f stm32f405 10 -"
  "cortex-m4f stm32f405 20 -"
  "cortex-m4f netduinoplus2 10 netduinoplus2"
  "cortex-m4f netduinoplus2 20 netduinoplus2"
  "cortex-m4f mps2-an386 10 mps2-an386"
  "cortex-m4f mps2-an386 20 mps2-an386"
  "cortex-m7 mps2-an500 10 mps2-an500"
  "cortex-m7 mps2-an500 20 mps2-an500"
)

built_cores=()
for core in cortex-m4f cortex-m7; do
  echo "== build $core"
  dir=$build/$core
  if ! logged "$logs/$core-configure.log" cmake -S examples/mcu -B "$dir" \
      "-DCMAKE_TOOLCHAIN_FILE=$repo/cmake/toolchains/arm-none-eabi-$core.cmake" \
      "-DMCU_HOST_TRACE_DIR=$build/trace" "${include_args[@]}"; then
    fail "$core: configure"
    continue
  fi
  # The objects once (shared by the boards of a core), then each image.
  if ! logged "$logs/$core-objects.log" cmake --build "$dir" -j "$jobs" \
      --target mcu_runtime mcu_obstacle_n10 mcu_obstacle_n20; then
    fail "$core: compile"
    continue
  fi
  built_cores+=("$core")
done

# The value of key=value in an mcu: line.
field() { sed -n "s/.* $2=\([^ ]*\).*/\1/p" <<<"$1"; }

is_built() {
  local c
  for c in "${built_cores[@]}"; do [ "$c" = "$1" ] && return 0; done
  return 1
}

for entry in "${images[@]}"; do
  read -r core board n machine <<<"$entry"
  is_built "$core" || continue
  image=obstacle-$board-n$n
  elf=$build/$core/$image.elf
  link_log=$logs/$image-link.log
  echo "== $image"
  if ! cmake --build "$build/$core" --target "$image" -j 1 >"$link_log" 2>&1; then
    reason=$(grep -E "overflowed by|will not fit|undefined reference" "$link_log" |
             sed 's/^.*ld: //' | sort -u | head -n 3 | paste -sd ';' -)
    fail "$board N=$n: link: ${reason:-see $link_log}"
    continue
  fi
  if nm_out=$(arm-none-eabi-nm "$elf") && grep -qE ' __aeabi_(dadd|dmul|ddiv)$' <<<"$nm_out"; then
    echo "mcu-note: $image links software double arithmetic: a double in the float path"
  fi
  if [ "$machine" = "-" ]; then
    echo "mcu-link: $board N=$n links (not run: QEMU has no such map)"
    grep -E '^ *[A-Z]+: ' "$link_log" | sed 's/^/  /'
    continue
  fi
  out=$logs/$image.out
  rm -f "$out"
  rc=0
  timeout "$run_timeout" qemu-system-arm -M "$machine" -nodefaults -display none \
    -chardev "file,id=semihost,path=$out" \
    -semihosting-config enable=on,target=native,chardev=semihost \
    -icount shift=0 -kernel "$elf" >"$logs/$image.qemu.log" 2>&1 || rc=$?
  [ -f "$out" ] && grep -E '^mcu' "$out" || true
  if [ "$rc" -eq 124 ]; then
    fail "$board N=$n: QEMU timed out after $run_timeout s"
    continue
  fi
  lines=$(grep -c '^mcu: ' "$out" 2>/dev/null || true)
  if [ "$lines" != 1 ]; then
    fail "$board N=$n: exit $rc without one mcu: line (QEMU: $(head -c 300 "$logs/$image.qemu.log" | tr '\n' ' '))"
    continue
  fi
  # The image's exit code says the same; the line is checked too, so that a
  # lost exit code cannot pass a failed run.
  line=$(grep '^mcu: ' "$out")
  mismatches=$(field "$line" status_mismatches)
  mallocs=$(field "$line" mallocs_in_steps)
  [ "$mismatches" = 0 ] || fail "$board N=$n: $mismatches status mismatches with the host"
  [ "$mallocs" = 0 ] || fail "$board N=$n: $mallocs allocations in the steps"
  if ! grep -q '^mcu-calibration: .* ok$' "$out"; then
    fail "$board N=$n: instruction-count calibration"
  fi
  if ! grep -q '^mcu-kernels: .* ok$' "$out"; then
    fail "$board N=$n: the vector kernels differ from plain loops"
  fi
  if grep -q 'STACK_LIMIT_REACHED' "$out"; then
    fail "$board N=$n: the stack reached its limit"
  fi
  [ "$rc" -eq 0 ] || fail "$board N=$n: the image exited with $rc"
done

echo
if [ ${#failures[@]} -gt 0 ]; then
  echo "run-mcu: ${#failures[@]} check(s) failed in $((SECONDS - start)) s (logs in $logs):"
  printf '  %s\n' "${failures[@]}"
  exit 1
fi
echo "run-mcu: all passed in $((SECONDS - start)) s"
