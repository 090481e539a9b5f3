#!/usr/bin/env bash
# Every GPU check of the project in three device calls of under 10 minutes each (the GPU machine
# lacks toml++, EGL/GL headers and gnuplot: carry .deps/ and .gl/).
#   bash jobs/gpu_all.sh tests    build (CUDA + EGL), all GPU tests, memcheck of the new kernels,
#                                 render check (bench --render, frames), bench of both solvers
#                                 and viscosity on/off, 1 vs 2 MPI ranks on the GPU (bitwise)
#   bash jobs/gpu_all.sh hard     hard cases at full size (jobs/hard_cases_gpu.sh), scaling
#                                 (jobs/scaling.sh: 1 vs 2 ranks sharing the GPU)
#   bash jobs/gpu_all.sh validate the validation report (jobs/validation_gpu.sh)
# Logs under $OUT.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-/tmp/sph-gpu-all}
mkdir -p "$out"
b=build-gpu
t0=$(date +%s)
if ! ldconfig -p | grep -q libEGL.so.1; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
grep -E "EGL renderer|CUDA backend" "$out/build.log"
echo "build: $(( $(date +%s) - t0 )) s"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
case "${1:-tests}" in
tests)
  SPH_REQUIRE_GPU=1 $b/tests/sph_gpu_tests >"$out/gpu_tests.log" 2>&1; echo "gpu tests rc=$?"
  grep -E "^\[  (PASSED|FAILED)|OK \]|FAILED \]|Failure|max \||PCISPH|differ" "$out/gpu_tests.log" | head -60
  compute-sanitizer --tool memcheck $b/tests/sph_gpu_tests \
    --gtest_filter='GpuPcisph.*:GpuBackend.DistributionStagesMatchCpu:GpuReliability*' >"$out/memcheck.log" 2>&1
  echo "memcheck rc=$?: $(grep -E 'ERROR SUMMARY' "$out/memcheck.log" | tail -1)"
  OUT="$out/render" bash jobs/gpu_render_check.sh 2>&1 | tail -45
  for v in "--solver wcsph" "--solver wcsph --viscosity 0" "--solver pcisph" "--solver pcisph --viscosity 0"; do
    echo "== bench $v"
    $b/sph bench $v --sizes 255600,1M --json "$out/bench_$(echo "$v" | tr -d ' -').json" 2>&1 |
      grep -E "^ +[0-9]|particles"
  done
  for np in 1 2; do
    mpirun -np $np $b/sph run configs/dam_break.toml --backend cuda --set particles.spacing=0.03 \
      --set output.interval=0.005 --max-steps 100 --out /tmp/mpi$np --overwrite >"$out/mpi$np.log" 2>&1
    echo "mpi np=$np rc=$?"; grep -E "exchange|done" "$out/mpi$np.log"
  done
  python3 jobs/compare_runs.py /tmp/mpi1 /tmp/mpi2
  ;;
hard)
  bash jobs/hard_cases_gpu.sh $b 2>&1 | tee "$out/hard_cases.log" | tail -30
  OUT="$out/scaling" RANKS="1 2" SIZES=${SIZES:-"1000000 4000000"} STEPS=20 BACKEND=cuda \
    bash jobs/scaling.sh $b 2>&1 | tail -30
  ;;
validate)
  OUT="$out" bash jobs/validation_gpu.sh --skip-build 2>&1 | tail -40
  ;;
esac
echo "total: $(( $(date +%s) - t0 )) s"
