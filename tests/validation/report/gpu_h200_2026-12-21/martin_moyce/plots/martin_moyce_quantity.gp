# gnuplot script written by sph validate; run from this folder: gnuplot martin_moyce_quantity.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'martin_moyce_quantity.png'
set datafile separator ','
set datafile missing 'nan'
set title "martin_moyce: surge front" noenhanced
set xlabel "T = t sqrt(2g/a)"
set ylabel "Z = x / a"
set grid
set key left top noenhanced
set xrange [0:3.5]
plot '../reference/martin_moyce_points.csv' using 1:2 with points pt 7 ps 1.3 lc rgb 'black' title 'measured', \
     '../curves/martin_moyce__wcsph__dx0.01.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.01 m (8000 fluid)', \
     '../curves/martin_moyce__wcsph__dx0.005.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.005 m (64000 fluid)', \
     '../curves/martin_moyce__wcsph__dx0.004.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.004 m (125000 fluid)', \
     '../curves/martin_moyce__wcsph__dx0.0025.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.0025 m (512000 fluid)', \
     '../curves/martin_moyce__wcsph_fourtakas__dx0.01.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.01 m (8000 fluid)', \
     '../curves/martin_moyce__wcsph_fourtakas__dx0.005.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.005 m (64000 fluid)', \
     '../curves/martin_moyce__wcsph_fourtakas__dx0.004.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.004 m (125000 fluid)', \
     '../curves/martin_moyce__wcsph_fourtakas__dx0.0025.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.0025 m (512000 fluid)', \
     '../curves/martin_moyce__pcisph__dx0.01.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.01 m (8000 fluid)', \
     '../curves/martin_moyce__pcisph__dx0.005.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.005 m (64000 fluid)', \
     '../curves/martin_moyce__pcisph__dx0.004.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.004 m (125000 fluid)', \
     '../curves/martin_moyce__pcisph__dx0.0025.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.0025 m (512000 fluid)'
