#!/usr/bin/env bash
# One batch on a GPU machine: build, GPU tests, compute-sanitizer, bench variants, a profile of
# the force kernel and the dam break run. Logs go to $OUT (or /tmp/sph-gpu-check).
# QUICK=1 skips the bench variants, the Wendland bench and the profile.
set -uo pipefail
out=${OUT:-/tmp/sph-gpu-check}
mkdir -p "$out"
b=build-gpu
t0=$(date +%s)
bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
echo "build: $(( $(date +%s) - t0 )) s"
$b/sph info | tee "$out/info.log"
SPH_REQUIRE_GPU=1 $b/tests/sph_gpu_tests >"$out/gpu_tests.log" 2>&1; echo "gpu tests rc=$?"
grep -E "^\[  (PASSED|FAILED)|OK \]|FAILED \]|max \|" "$out/gpu_tests.log" | head -30
compute-sanitizer --tool memcheck $b/tests/sph_gpu_tests \
  --gtest_filter='*Density*:*Guard*:*Empty*:*Forces*:*Surface*' >"$out/memcheck.log" 2>&1
echo "memcheck rc=$?: $(grep -E 'ERROR SUMMARY' "$out/memcheck.log" | tail -1)"
timeout 200 $b/sph run configs/dam_break.toml --out /tmp/db --overwrite >"$out/dam_break.log" 2>&1
echo "dam break rc=$?"; tail -2 "$out/dam_break.log"
$b/sph bench --json "$out/bench.json" 2>&1 | tee "$out/bench.log" | grep -E "^ +[0-9]|particles"
if [ "${QUICK:-0}" != 1 ]; then
for v in "--block 32 --tpp 1" "--block 16 --tpp 4" "--block 8 --tpp 4"; do
  echo "== $v"; $b/sph bench $v --sizes 255600,1M 2>&1 | grep -E "^ +[0-9]"
done | tee "$out/bench_variants.log"
fi
# 1 vs 2 MPI ranks sharing the GPU (exercises the GPU halo path; no speed-up expected).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for np in 1 2; do
  s0=$(date +%s.%N)
  mpirun -np $np $b/sph run configs/dam_break.toml --backend cuda --set particles.spacing=0.03 \
    --set output.interval=0.005 --max-steps 100 --out /tmp/mpi$np --overwrite >"$out/mpi$np.log" 2>&1
  echo "mpi np=$np rc=$? wall $(awk "BEGIN{print $(date +%s.%N) - $s0}") s"; grep -iE "rank|comm|halo|done" "$out/mpi$np.log" | tail -6
done
python3 jobs/compare_runs.py /tmp/mpi1 /tmp/mpi2
if [ "${QUICK:-0}" != 1 ]; then
echo "== wendland h=2dx"; $b/sph bench --kernel wendland_c2 --h-factor 2.0 --block 32 --tpp 4 \
  --sizes 1M,2M,4M --json "$out/bench_wc2.json" 2>&1 | tee "$out/bench_wc2.log" | grep -E "^ +[0-9]"
ncu --clock-control none -k regex:forcesKernel -c 1 --section SpeedOfLight --section Occupancy \
  --section LaunchStats --section WarpStateStats $b/sph bench --sizes 1M --steps 2 --repeats 1 \
  --warmup 1 >"$out/ncu_forces.log" 2>&1
grep -E "Duration|Throughput|Achieved Occupancy|Theoretical Occupancy|Registers Per|Warp Cycles Per Issued|Block Size|Block Limit" "$out/ncu_forces.log" | head -20
fi
tar czf "$out/logs.tgz" -C "$out" gpu_tests.log memcheck.log ncu_forces.log info.log 2>/dev/null
echo "total: $(( $(date +%s) - t0 )) s"
