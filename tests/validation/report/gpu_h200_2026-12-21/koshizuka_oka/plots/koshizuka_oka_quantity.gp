# gnuplot script written by sph validate; run from this folder: gnuplot koshizuka_oka_quantity.gp
set terminal pngcairo size 960,640 enhanced font 'Sans,11'
set output 'koshizuka_oka_quantity.png'
set datafile separator ','
set datafile missing 'nan'
set title "koshizuka_oka: surge front" noenhanced
set xlabel "T = t sqrt(2g/a)"
set ylabel "Z = x / a"
set grid
set key left top noenhanced
set xrange [0:3.6]
plot '../reference/koshizuka_oka_points.csv' using 1:2 with points pt 7 ps 1.3 lc rgb 'black' title 'measured (experiment)', \
     '../curves/koshizuka_oka__wcsph__dx0.0073.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.0073 m (8000 fluid)', \
     '../curves/koshizuka_oka__wcsph__dx0.00365.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.00365 m (64000 fluid)', \
     '../curves/koshizuka_oka__wcsph__dx0.00243333.csv' using 1:2 with lines lw 2 title 'wcsph dx=0.00243333 m (216000 fluid)', \
     '../curves/koshizuka_oka__wcsph_fourtakas__dx0.0073.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.0073 m (8000 fluid)', \
     '../curves/koshizuka_oka__wcsph_fourtakas__dx0.00365.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.00365 m (64000 fluid)', \
     '../curves/koshizuka_oka__wcsph_fourtakas__dx0.00243333.csv' using 1:2 with lines lw 2 title 'wcsph_fourtakas dx=0.00243333 m (216000 fluid)', \
     '../curves/koshizuka_oka__pcisph__dx0.0073.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.0073 m (8000 fluid)', \
     '../curves/koshizuka_oka__pcisph__dx0.00365.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.00365 m (64000 fluid)', \
     '../curves/koshizuka_oka__pcisph__dx0.00243333.csv' using 1:2 with lines lw 2 title 'pcisph dx=0.00243333 m (216000 fluid)'
