#!/usr/bin/env bash
# Regenerates the figures in docs/figures/ from the lemniscate example:
# builds it (release preset), runs every scenario into a temporary directory
# and copies the chosen PNGs here. Needs gnuplot (apt-get install gnuplot-nox).
#
#   bash docs/regenerate.sh
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v gnuplot >/dev/null 2>&1 || {
  echo "regenerate: gnuplot not found (sudo apt-get install gnuplot-nox)" >&2
  exit 1
}

cmake --preset release >/dev/null
cmake --build build/release --target lemniscate -j 2

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
build/release/examples/lemniscate --out "$tmp" --plot-script "$PWD/examples/plot.gp"

# The figures kept in docs/figures/ (file names as the example writes them):
figures=(
  obstacle-path.png              # Fig. 4a: the path bends around the sphere, twice
  obstacle-positions.png         # Fig. 4b: x, y, z against the reference, avoidance shaded
  aps-vs-cps-inputs-compare.png  # Fig. 2: inputs under CPS and APS, the same five kicks
  full-positions.png             # Fig. 5b: small kicks at 20, 50, the large one at 65
  noise-inputs-compare.png       # measurement noise: CPS input jitter against APS
)
mkdir -p docs/figures
rm -f docs/figures/*.png
for f in "${figures[@]}"; do
  cp "$tmp/$f" "docs/figures/$f"
done
ls -l docs/figures
