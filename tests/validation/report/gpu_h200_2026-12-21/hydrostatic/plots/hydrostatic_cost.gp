# gnuplot script written by sph validate; run from this folder: gnuplot hydrostatic_cost.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'hydrostatic_cost.png'
set datafile separator ','
set datafile missing 'nan'
set title "hydrostatic: hydrostatic pressure L2 error (7 probes, t >= 0.8 s) against cost" noenhanced
set xlabel "wall-clock seconds per simulated second"
set ylabel "hydrostatic pressure L2 error (7 probes, t >= 0.8 s) [%]"
set grid
set key left top noenhanced
set logscale xy
set key right top
set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05
plot '../errors/hydrostatic__wcsph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph', \
     '../errors/hydrostatic__wcsph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/hydrostatic__wcsph_fourtakas.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph_fourtakas', \
     '../errors/hydrostatic__wcsph_fourtakas.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/hydrostatic__pcisph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'pcisph', \
     '../errors/hydrostatic__pcisph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     2 with lines dt 2 lc rgb 'red' title 'target 2 %'
