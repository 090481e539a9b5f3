# gnuplot script written by sph validate; run from this folder: gnuplot hydrostatic_quantity.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'hydrostatic_quantity.png'
set datafile separator ','
set datafile missing 'nan'
set title "hydrostatic: time-averaged pressure against depth" noenhanced
set xlabel "p [Pa]"
set ylabel "z [m]"
set grid
set key left top noenhanced
set key right top
plot '../curves/hydrostatic__wcsph__dx0.01.csv' using 3:1 with lines lw 2 lc rgb 'black' title 'rho0 g (H - z)', \
     '../curves/hydrostatic__wcsph__dx0.01.csv' using 2:1 with linespoints pt 7 title 'wcsph dx=0.01 m', \
     '../curves/hydrostatic__wcsph__dx0.005.csv' using 2:1 with linespoints pt 7 title 'wcsph dx=0.005 m', \
     '../curves/hydrostatic__wcsph__dx0.0025.csv' using 2:1 with linespoints pt 7 title 'wcsph dx=0.0025 m', \
     '../curves/hydrostatic__wcsph_fourtakas__dx0.01.csv' using 2:1 with linespoints pt 7 title 'wcsph_fourtakas dx=0.01 m', \
     '../curves/hydrostatic__wcsph_fourtakas__dx0.005.csv' using 2:1 with linespoints pt 7 title 'wcsph_fourtakas dx=0.005 m', \
     '../curves/hydrostatic__wcsph_fourtakas__dx0.0025.csv' using 2:1 with linespoints pt 7 title 'wcsph_fourtakas dx=0.0025 m', \
     '../curves/hydrostatic__pcisph__dx0.01.csv' using 2:1 with linespoints pt 7 title 'pcisph dx=0.01 m', \
     '../curves/hydrostatic__pcisph__dx0.005.csv' using 2:1 with linespoints pt 7 title 'pcisph dx=0.005 m', \
     '../curves/hydrostatic__pcisph__dx0.0025.csv' using 2:1 with linespoints pt 7 title 'pcisph dx=0.0025 m'
