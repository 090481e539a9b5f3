# gnuplot script written by sph validate; run from this folder: gnuplot lobovsky_sensors.gp
set terminal pngcairo size 960,960 enhanced font 'Sans,10'
set output 'lobovsky_sensors.png'
set datafile separator ','
set datafile missing 'nan'
set grid
set key right top noenhanced
set xrange [0:7]
set yrange [-0.5:8]
set multiplot layout 3,1
set title "lobovsky: sensor1_z3mm" noenhanced
set xlabel "T = t sqrt(g/H)"
set ylabel "P = p / (rho0 g H)"
plot '../reference/lobovsky__sensor1_z3mm.csv' using 1:2 with linespoints pt 7 ps 0.6 lc rgb 'black' title 'measured (digitised)', \
     '../curves/lobovsky__wcsph__dx0.01.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph dx=0.01 m', \
     '../curves/lobovsky__wcsph__dx0.005.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph dx=0.005 m', \
     '../curves/lobovsky__wcsph__dx0.00333333.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph dx=0.00333333 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.01.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph_fourtakas dx=0.01 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.005.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph_fourtakas dx=0.005 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.00333333.csv' using 1:(column('sensor1_z3mm')) with lines title 'wcsph_fourtakas dx=0.00333333 m', \
     '../curves/lobovsky__pcisph__dx0.01.csv' using 1:(column('sensor1_z3mm')) with lines title 'pcisph dx=0.01 m', \
     '../curves/lobovsky__pcisph__dx0.005.csv' using 1:(column('sensor1_z3mm')) with lines title 'pcisph dx=0.005 m', \
     '../curves/lobovsky__pcisph__dx0.00333333.csv' using 1:(column('sensor1_z3mm')) with lines title 'pcisph dx=0.00333333 m'
set title "lobovsky: sensor3_z30mm" noenhanced
set xlabel "T = t sqrt(g/H)"
set ylabel "P = p / (rho0 g H)"
plot '../reference/lobovsky__sensor3_z30mm.csv' using 1:2 with linespoints pt 7 ps 0.6 lc rgb 'black' title 'measured (digitised)', \
     '../curves/lobovsky__wcsph__dx0.01.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph dx=0.01 m', \
     '../curves/lobovsky__wcsph__dx0.005.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph dx=0.005 m', \
     '../curves/lobovsky__wcsph__dx0.00333333.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph dx=0.00333333 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.01.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph_fourtakas dx=0.01 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.005.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph_fourtakas dx=0.005 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.00333333.csv' using 1:(column('sensor3_z30mm')) with lines title 'wcsph_fourtakas dx=0.00333333 m', \
     '../curves/lobovsky__pcisph__dx0.01.csv' using 1:(column('sensor3_z30mm')) with lines title 'pcisph dx=0.01 m', \
     '../curves/lobovsky__pcisph__dx0.005.csv' using 1:(column('sensor3_z30mm')) with lines title 'pcisph dx=0.005 m', \
     '../curves/lobovsky__pcisph__dx0.00333333.csv' using 1:(column('sensor3_z30mm')) with lines title 'pcisph dx=0.00333333 m'
set title "lobovsky: sensor4_z80mm" noenhanced
set xlabel "T = t sqrt(g/H)"
set ylabel "P = p / (rho0 g H)"
plot '../reference/lobovsky__sensor4_z80mm.csv' using 1:2 with linespoints pt 7 ps 0.6 lc rgb 'black' title 'measured (digitised)', \
     '../curves/lobovsky__wcsph__dx0.01.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph dx=0.01 m', \
     '../curves/lobovsky__wcsph__dx0.005.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph dx=0.005 m', \
     '../curves/lobovsky__wcsph__dx0.00333333.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph dx=0.00333333 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.01.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph_fourtakas dx=0.01 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.005.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph_fourtakas dx=0.005 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.00333333.csv' using 1:(column('sensor4_z80mm')) with lines title 'wcsph_fourtakas dx=0.00333333 m', \
     '../curves/lobovsky__pcisph__dx0.01.csv' using 1:(column('sensor4_z80mm')) with lines title 'pcisph dx=0.01 m', \
     '../curves/lobovsky__pcisph__dx0.005.csv' using 1:(column('sensor4_z80mm')) with lines title 'pcisph dx=0.005 m', \
     '../curves/lobovsky__pcisph__dx0.00333333.csv' using 1:(column('sensor4_z80mm')) with lines title 'pcisph dx=0.00333333 m'
unset multiplot
