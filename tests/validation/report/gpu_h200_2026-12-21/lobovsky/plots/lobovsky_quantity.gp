# gnuplot script written by sph validate; run from this folder: gnuplot lobovsky_quantity.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'lobovsky_quantity.png'
set datafile separator ','
set datafile missing 'nan'
set title "lobovsky: wall pressure at sensor2_z15mm (P clipped to -0.5..8)" noenhanced
set xlabel "T = t sqrt(g/H)"
set ylabel "P = p / (rho0 g H)"
set grid
set key left top noenhanced
set xrange [0:7]
set yrange [-0.5:8]
set key right top
plot '../reference/lobovsky_points.csv' using 1:2:4 with filledcurves fc rgb '#c0c0c0' title 'measured 2.5-97.5 %', \
     '../reference/lobovsky_points.csv' using 1:3 with lines lw 2 lc rgb 'black' title 'measured median', \
     '../curves/lobovsky__wcsph__dx0.01.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph dx=0.01 m', \
     '../curves/lobovsky__wcsph__dx0.005.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph dx=0.005 m', \
     '../curves/lobovsky__wcsph__dx0.00333333.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph dx=0.00333333 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.01.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph_fourtakas dx=0.01 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.005.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph_fourtakas dx=0.005 m', \
     '../curves/lobovsky__wcsph_fourtakas__dx0.00333333.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'wcsph_fourtakas dx=0.00333333 m', \
     '../curves/lobovsky__pcisph__dx0.01.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'pcisph dx=0.01 m', \
     '../curves/lobovsky__pcisph__dx0.005.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'pcisph dx=0.005 m', \
     '../curves/lobovsky__pcisph__dx0.00333333.csv' using 1:(column('sensor2_z15mm')) with lines lw 1.5 title 'pcisph dx=0.00333333 m'
