# Figures of the lemniscate example, from its per-run CSV files (pngcairo).
# The example calls this script itself; by hand:
#
#   gnuplot -c plot.gp run CSV PREFIX TITLE "OBSTACLES" "DISTURBANCES"
#       writes PREFIX-path.png       3D true path, reference, obstacle spheres
#              PREFIX-inputs.png     ux, uy, uz over the steps
#              PREFIX-positions.png  x, y, z measured and desired over the steps
#   gnuplot -c plot.gp compare CSV_A CSV_B OUT.png TITLE "DISTURBANCES" LABEL_A LABEL_B
#       writes OUT.png: the inputs of two runs stacked (the paper's Fig. 2)
#
# OBSTACLES: "cx cy cz r" per sphere, space separated ("" for none).
# DISTURBANCES: the steps with a disturbance, space separated ("" for none),
# drawn as vertical dash-dotted lines.
#
# Row k of the CSV holds the state at time kh and the reference for (k+1)h, so
# the desired positions are drawn at step + 1, where they are meant to be met.

mode = ARG1
set datafile separator comma
set datafile columnheaders
set terminal pngcairo size 800,600 enhanced font "sans,10" linewidth 1.2
set grid lc rgb "#dddddd"
set key below horizontal
red = "#d62728"; green = "#2ca02c"; blue = "#1f77b4"

# Vertical lines at the disturbance steps (current graph).
do_marks = 'unset arrow; do for [i = 1:words(disturbances)] { s = word(disturbances, i) + 0; set arrow from s, graph 0 to s, graph 1 nohead front lc rgb "black" dt (8, 4, 2, 4) lw 1 }'

if (mode eq "run") {
  csv = ARG2; prefix = ARG3; title = ARG4; obstacles = ARG5; disturbances = ARG6
  nobs = words(obstacles) / 4
  # gnuplot parses a plot element even when its loop is empty: keep ob() numeric.
  obstacle_words = nobs > 0 ? obstacles : "0 0 0 0"
  ob(i, j) = word(obstacle_words, 4 * (i - 1) + j) + 0

  # Which optional curves have points (an empty curve only draws a warning).
  stats csv using (column("aps_reset")) nooutput name "R"
  has_resets = R_max > 0 ? 1 : 0
  stats csv using (abs(column("disturbance_x")) + abs(column("disturbance_y")) + \
                   abs(column("disturbance_z"))) nooutput name "D"
  has_disturbances = D_max > 0 ? 1 : 0
  stats csv using (column("obstacle_rows")) nooutput name "O"
  has_rows = O_max > 0 ? 1 : 0

  # ---- 3D path ----
  set output prefix . "-path.png"
  set title title . ": path" noenhanced
  set parametric
  set urange [0:2 * pi]
  set vrange [-pi / 2:pi / 2]
  set isosamples 25, 13
  set xlabel "x [m]"; set ylabel "y [m]"; set zlabel "z [m]" rotate parallel
  set view 40, 20, 1.9
  set view equal xyz
  set xyplane at 0
  set xtics 0.5; set ytics 0.5; set ztics 0.25
  set zrange [0:*]
  set key at screen 0.98, screen 0.95 right top vertical
  splot csv using (column("reference_x")):(column("reference_y")):(column("reference_z")) \
          with lines lc rgb blue dt 2 lw 1.5 title "reference", \
        csv using (column("true_x")):(column("true_y")):(column("true_z")) \
          with lines lc rgb red lw 2 title "true path", \
        csv using (column("true_x")):(column("true_y")):(column("true_z")) every ::0::0 \
          with points pt 7 ps 1.2 lc rgb "black" title "start", \
        for [d = 1:has_disturbances] csv using (column("true_x")):(column("true_y")): \
          ((column("disturbance_x") != 0 || column("disturbance_y") != 0 || \
            column("disturbance_z") != 0) ? column("true_z") : 1/0) \
          with points pt 6 ps 2 lw 2 lc rgb green title "disturbance", \
        for [i = 1:nobs] ob(i, 1) + ob(i, 4) * cos(u) * cos(v), \
                         ob(i, 2) + ob(i, 4) * sin(u) * cos(v), \
                         ob(i, 3) + ob(i, 4) * sin(v) \
          with lines lc rgb "#555555" lw 0.6 title (i == 1 ? "obstacle" : "")
  unset parametric
  unset zlabel
  set xtics autofreq; set ytics autofreq

  # ---- inputs ----
  set output prefix . "-inputs.png"
  set title title . ": commanded acceleration" noenhanced
  set key below horizontal
  set xlabel "step k"; set ylabel "u [m/s^2]"
  set xrange [0:*]
  set yrange [-1.15:1.15]
  eval do_marks
  plot for [d = 1:has_resets] csv using (column("step")):(column("aps_reset") > 0 ? 1.08 : 1/0) \
         with points pt 11 ps 1.2 lc rgb "black" title "APS reset", \
       csv using (column("step")):(column("command_x")) with steps lc rgb red lw 1.5 title "u_x", \
       csv using (column("step")):(column("command_y")) with steps lc rgb green lw 1.5 title "u_y", \
       csv using (column("step")):(column("command_z")) with steps lc rgb blue lw 1.5 title "u_z", \
       NaN with lines lc rgb "black" dt (8, 4, 2, 4) title (words(disturbances) > 0 ? "disturbance" : "")

  # ---- positions ----
  set output prefix . "-positions.png"
  set title title . ": measured (solid) and desired (dashed) position" noenhanced
  set ylabel "position [m]"
  set autoscale y  # stats drops values outside the current yrange
  stats csv using (column("measured_x")) nooutput name "X"
  stats csv using (column("measured_y")) nooutput name "Y"
  stats csv using (column("measured_z")) nooutput name "Z"
  stats csv using (column("reference_x")) nooutput name "RX"
  stats csv using (column("reference_y")) nooutput name "RY"
  lo = X_min; lo = Y_min < lo ? Y_min : lo; lo = Z_min < lo ? Z_min : lo
  lo = RX_min < lo ? RX_min : lo; lo = RY_min < lo ? RY_min : lo
  hi = X_max; hi = Y_max > hi ? Y_max : hi; hi = Z_max > hi ? Z_max : hi
  hi = RX_max > hi ? RX_max : hi; hi = RY_max > hi ? RY_max : hi
  lo = lo - 0.1; hi = hi + 0.1
  set yrange [lo:hi]
  mid = 0.5 * (lo + hi); half = 0.5 * (hi - lo)
  eval do_marks
  plot for [d = 1:has_rows] csv using (column("step")):(mid):(0.5):(column("obstacle_rows") > 0 ? half : 1/0) \
         with boxxyerror fs transparent solid 0.3 noborder lc rgb "#f0c080" title "avoiding (obstacle rows)", \
       csv using (column("step") + 1):(column("reference_x")) with lines lc rgb red dt 2 notitle, \
       csv using (column("step") + 1):(column("reference_y")) with lines lc rgb green dt 2 notitle, \
       csv using (column("step") + 1):(column("reference_z")) with lines lc rgb blue dt 2 notitle, \
       csv using (column("step")):(column("measured_x")) with lines lc rgb red lw 1.5 title "x", \
       csv using (column("step")):(column("measured_y")) with lines lc rgb green lw 1.5 title "y", \
       csv using (column("step")):(column("measured_z")) with lines lc rgb blue lw 1.5 title "z", \
       NaN with lines lc rgb "black" dt (8, 4, 2, 4) title (words(disturbances) > 0 ? "disturbance" : "")
} else {
  if (mode eq "compare") {
    csv_a = ARG2; csv_b = ARG3; out = ARG4; title = ARG5; disturbances = ARG6
    label_a = ARG7; label_b = ARG8
    set output out
    set multiplot layout 2, 1 title title . ": commanded acceleration, " . label_a . " vs " . label_b noenhanced
    set xlabel "step k"; set ylabel "u [m/s^2]"
    set xrange [0:*]
    set yrange [-1.15:1.15]
    do for [panel = 1:2] {
      csv = panel == 1 ? csv_a : csv_b
      set title (panel == 1 ? label_a : label_b) noenhanced
      eval do_marks
      stats csv using (column("aps_reset")) nooutput name "R"
      has_resets = R_max > 0 ? 1 : 0
      plot for [d = 1:has_resets] csv using (column("step")):(column("aps_reset") > 0 ? 1.08 : 1/0) \
             with points pt 11 ps 1.2 lc rgb "black" title "APS reset", \
           csv using (column("step")):(column("command_x")) with steps lc rgb red lw 1.5 title "u_x", \
           csv using (column("step")):(column("command_y")) with steps lc rgb green lw 1.5 title "u_y", \
           csv using (column("step")):(column("command_z")) with steps lc rgb blue lw 1.5 title "u_z", \
           NaN with lines lc rgb "black" dt (8, 4, 2, 4) title (words(disturbances) > 0 ? "disturbance" : "")
    }
    unset multiplot
  } else {
    print "plot.gp: the first argument must be run or compare"
    exit status 1
  }
}
