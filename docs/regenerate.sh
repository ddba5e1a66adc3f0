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

# The paper preset next to the default on the obstacle run: both paths in
# the horizontal plane (the sphere is at the flight altitude), r_min drawn.
build/release/examples/lemniscate --preset paper --scenario obstacle --no-plots --out "$tmp/paper" \
  >/dev/null
gnuplot <<PLOT
set terminal pngcairo size 900,700
set output "docs/figures/obstacle-paper-vs-default.png"
set title "obstacle run after take-off (k >= 10): the paper preset against the default, top view"
set size ratio -1
set xlabel "x [m]"
set ylabel "y [m]"
set key outside bottom center horizontal
set datafile separator ","
set object 1 circle at 0,0 size 0.25 fc rgb "#cccccc" fs solid 0.5 border lc rgb "black"
plot [-1.5:1.5][-0.8:0.8] \
  "$tmp/obstacle.csv" every ::11 using 3:4 with linespoints pt 7 ps 0.4 lw 2 lc rgb "#1f77b4" \
    title "default", \
  "$tmp/paper/obstacle.csv" every ::11 using 3:4 with linespoints pt 7 ps 0.4 lw 2 \
    lc rgb "#d62728" title "paper preset", \
  "$tmp/obstacle.csv" every ::1 using 21:22 with lines dt 2 lc rgb "black" title "reference"
PLOT
ls -l docs/figures
