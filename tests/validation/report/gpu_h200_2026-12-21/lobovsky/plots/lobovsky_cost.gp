# gnuplot script written by sph validate; run from this folder: gnuplot lobovsky_cost.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'lobovsky_cost.png'
set datafile separator ','
set datafile missing 'nan'
set title "lobovsky: first-impact peak, moving average over T +- 0.025, |P - median| / median against cost" noenhanced
set xlabel "wall-clock seconds per simulated second"
set ylabel "first-impact peak, moving average over T +- 0.025, |P - median| / median [%]"
set grid
set key left top noenhanced
set logscale xy
set key right top
set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05
plot '../errors/lobovsky__wcsph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph', \
     '../errors/lobovsky__wcsph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/lobovsky__wcsph_fourtakas.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph_fourtakas', \
     '../errors/lobovsky__wcsph_fourtakas.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/lobovsky__pcisph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'pcisph', \
     '../errors/lobovsky__pcisph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     10 with lines dt 2 lc rgb 'red' title 'target 10 %'
