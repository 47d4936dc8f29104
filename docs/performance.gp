# docs/figures/performance-scaling.png from the table `mrtb-bench-testbed --scaling 1 --data FILE` writes
# (index 0: robots sweep at 10 targets, index 1: targets sweep at 4 robots):
#   gnuplot -e "data='FILE'" docs/performance.gp
#   gnuplot -e "data='FILE'; before='FILE0'" docs/performance.gp   # with a "before" DDS curve (dotted)
#   (before_title / after_title name the two DDS curves in the keys)
# Columns: sweep robots targets events/trial msgs/event inproc_ms/trial inproc_us/event dds_ms/trial
#          dds_us/event dds_us/msg ctx/event equal trials
if (!exists("data")) data = 'scaling.dat'
if (!exists("out")) out = 'docs/figures/performance-scaling.png'
if (!exists("before")) before = ''
if (!exists("before_title")) before_title = 'DDS before'
if (!exists("after_title")) after_title = 'DDS (one session)'
# The "before" curves as plot elements (macros), or an empty element when there is none.
if (before ne '') { before0 = "before index 0 using 2:9 with linespoints dt 3 lw 2 pt 6 lc 1 title before_title"; \
                    before1 = "before index 1 using 3:9 with linespoints dt 3 lw 2 pt 6 lc 1 title before_title" } \
else { before0 = "1/0 notitle"; before1 = "1/0 notitle" }
# DDS cost per event = a + b x (message copies per event), copies = msgs/event x (robots - 1)
f(c) = a + b * c
a = 100; b = 50
set fit quiet logfile '/dev/null'
fit f(x) data index 0 using ($5 * ($2 - 1)):9:($9 * 0.1) yerrors via a, b  # relative errors: each point counts alike
set terminal pngcairo size 1100,450 font ",10"
set output out
set multiplot layout 1,2 title sprintf("mrtb CPU per event, all processes (acbba B=3, Bernoulli 0.25, 19x19 grid); DDS fit: %.0f us + %.0f us per message copy", a, b)
set logscale y
set grid
set key top left
set ylabel "CPU per event (us)"
set yrange [1:10000]
set xlabel "robots (10 targets)"
set logscale x 2
set xrange [1.7:19]
set xtics (2, 4, 8, 16)
plot data index 0 using 2:9 with linespoints lw 2 pt 7 lc 1 title after_title, \
     data index 0 using 2:(f($5 * ($2 - 1))) with lines dt 2 lw 2 lc rgb "gray40" title "fit a + b x msgs/event x (robots-1)", \
     data index 0 using 2:7 with linespoints lw 2 pt 5 lc 2 title "in-process", \
     @before0
set xlabel "targets (4 robots)"
set xrange [4.3:46]
set xtics (5, 10, 20, 40)
plot data index 1 using 3:9 with linespoints lw 2 pt 7 lc 1 title after_title, \
     data index 1 using 3:(f($5 * ($2 - 1))) with lines dt 2 lw 2 lc rgb "gray40" title "same fit", \
     data index 1 using 3:7 with linespoints lw 2 pt 5 lc 2 title "in-process", \
     @before1
unset multiplot
