# gnuplot script written by sph validate; run from this folder: gnuplot martin_moyce_cost.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'martin_moyce_cost.png'
set datafile separator ','
set datafile missing 'nan'
set title "martin_moyce: surge front RMS error, T <= 3 against cost" noenhanced
set xlabel "wall-clock seconds per simulated second"
set ylabel "surge front RMS error, T <= 3 [%]"
set grid
set key left top noenhanced
set logscale xy
set key right top
set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05
plot '../errors/martin_moyce__wcsph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph', \
     '../errors/martin_moyce__wcsph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/martin_moyce__wcsph_fourtakas.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'wcsph_fourtakas', \
     '../errors/martin_moyce__wcsph_fourtakas.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     '../errors/martin_moyce__pcisph.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title 'pcisph', \
     '../errors/martin_moyce__pcisph.csv' using 1:2:(sprintf('%d', $4)) with labels offset char 1,1 font ',9' notitle, \
     5 with lines dt 2 lc rgb 'red' title 'target 5 %'
