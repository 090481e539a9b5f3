#!/usr/bin/env bash
# Issue 19's benchmarks and profile on a GPU machine in one call (carry .deps/ and .gl/; about 6
# minutes on one H100 after the build). Writes to $OUT (default /tmp/sph-bench-gpu):
#   gpu.txt                  the card (name, driver, memory)
#   bench_dam_break.json     the default dam break (cubic spline, h = 1.2 dx) at 1M and 4M fluid
#   bench_spheric.json       SPHERIC Test 2 (configs/spheric_test2.toml, Wendland C2, h = 2 dx) at
#                            about 0.3M and 1.05M fluid (0.88M / 1.95M total): the rows of the
#                            comparison with DualSPHysics and TNL-SPH
#   bench_render.json        rendering 1M fluid at 1920x1080 and 3840x2160, field 128^3, with
#                            empty-space skipping, with --fixed-step ("skipping": false) and
#                            with render.ray_bounds = "volume"
#   ncu.csv                  Nsight Compute per kernel of one dam-break step at 1M (duration,
#                            throughput, occupancy, registers, warp stall reasons)
#   nsys_kern.csv, nsys_api.csv  Nsight Systems kernel and API sums over 20 steps (launch gaps:
#                            the step's wall time against the kernels' sum), when nsys is there
#   bench.tgz                the logs
# The README's performance tables come from these JSON files (one record per size: ms per stage,
# steps/s, particle-steps/s, neighbours and candidates, GPU bytes per particle).
# Usage: bash jobs/bench_gpu.sh [build-dir]   (env SKIP_PROFILE=1: benches only)
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-/tmp/sph-bench-gpu}
mkdir -p "$out"
b=${1:-build-gpu}
t0=$(date +%s)
stamp() { echo "[$(( $(date +%s) - t0 )) s] $*"; }
if [ ! -x "$b/sph" ]; then
  SPH_TARGETS=sph bash jobs/device_build.sh "$b" >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
  stamp built
fi
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$out/gpu.txt"
row() { grep -E "^ +[0-9]|particles|fluid" "$1" | head -12; }
$b/sph bench --sizes 1M,4M --json "$out/bench_dam_break.json" >"$out/bench_dam_break.log" 2>&1
stamp "dam break rc=$?"; row "$out/bench_dam_break.log"
$b/sph bench --scene configs/spheric_test2.toml --sizes 300k,1.05M --block 32 --tpp 4 \
  --json "$out/bench_spheric.json" >"$out/bench_spheric.log" 2>&1
stamp "spheric rc=$?"; row "$out/bench_spheric.log"
# Rendering with empty-space skipping, with the fixed step (the same frames), and with skipping
# from the field's box instead of the particle boxes (render.ray_bounds = "volume").
for res in 1920x1080 3840x2160; do
  for mode in skip fixed volume; do
    extra=()
    [ $mode = fixed ] && extra=(--fixed-step)
    [ $mode = volume ] && extra=(--set 'render.ray_bounds="volume"')
    $b/sph bench --render --sizes 1M --fields 128 --width "${res%x*}" --height "${res#*x}" \
      "${extra[@]}" \
      --json "$out/bench_render_${res}_$mode.json" >"$out/bench_render_${res}_$mode.log" 2>&1
    stamp "render $res $mode rc=$?"; row "$out/bench_render_${res}_$mode.log"
  done
done
# One JSON array of all the render records (each bench run writes an array of its own).
python3 -c 'import json, sys; print(json.dumps([r for f in sys.argv[1:] for r in json.load(open(f))], indent=1))' \
  "$out"/bench_render_*.json >"$out/bench_render.json" && rm -f "$out"/bench_render_*.json
if [ "${SKIP_PROFILE:-0}" != 1 ]; then
  ncu=$(command -v ncu || ls /usr/local/cuda/bin/ncu 2>/dev/null | head -1)
  if [ -n "$ncu" ]; then
    # Skip the set-up and warm-up launches, then one step's worth of each pass.
    timeout 300 "$ncu" --clock-control none --section SpeedOfLight --section Occupancy \
      --section LaunchStats --section WarpStateStats --section MemoryWorkloadAnalysis \
      -k regex:'fluidDensityKernel|forcesKernel|wallPressureKernel|integrateKernel|computeKeysKernel|gatherKernel|piecesKernel|Onesweep|Histogram' \
      --launch-skip 40 --launch-count 12 -o /tmp/sph_prof -f \
      $b/sph bench --sizes 1M --steps 2 --repeats 1 --warmup 5 --probes none >"$out/ncu.log" 2>&1
    stamp "ncu rc=$?"
    "$ncu" --import /tmp/sph_prof.ncu-rep --csv --page details >"$out/ncu.csv" 2>>"$out/ncu.log"
    "$ncu" --import /tmp/sph_prof.ncu-rep --page details 2>/dev/null |
      grep -E "^  [A-Za-z].*\(|Duration|Compute \(SM\) Throughput|Memory Throughput|Achieved Occupancy|Theoretical Occupancy|Registers Per Thread|Block Size|Warp Cycles Per Issued" \
      >"$out/ncu_summary.txt"
    cat "$out/ncu_summary.txt"
  else
    stamp "no ncu on this machine"
  fi
  nsys=$(command -v nsys || ls /usr/local/cuda/bin/nsys /opt/nvidia/nsight-systems/*/bin/nsys 2>/dev/null | head -1)
  if [ -n "$nsys" ]; then
    timeout 200 "$nsys" profile -q -t cuda -o /tmp/sph_nsys -f true \
      $b/sph bench --sizes 1M --steps 20 --repeats 1 --warmup 5 --probes none >"$out/nsys.log" 2>&1
    "$nsys" stats -q --report cuda_gpu_kern_sum --format csv -o /tmp/sph_nsys_k /tmp/sph_nsys.nsys-rep >/dev/null 2>&1
    "$nsys" stats -q --report cuda_api_sum --format csv -o /tmp/sph_nsys_a /tmp/sph_nsys.nsys-rep >/dev/null 2>&1
    cp /tmp/sph_nsys_k_cuda_gpu_kern_sum.csv "$out/nsys_kern.csv" 2>/dev/null
    cp /tmp/sph_nsys_a_cuda_api_sum.csv "$out/nsys_api.csv" 2>/dev/null
    stamp "nsys: $(ls "$out"/nsys_*.csv 2>/dev/null | wc -l) reports"
  else
    stamp "no nsys on this machine"
  fi
fi
tar -C "$out" -czf "$out/bench.tgz" $(cd "$out" && ls *.log *.txt 2>/dev/null) && (cd "$out" && rm -f *.log)
stamp done
