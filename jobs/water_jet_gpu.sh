#!/usr/bin/env bash
# The water jet (issue 16) on a GPU machine in one call (carry .deps/ and .gl/ as for
# jobs/gpu_check.sh): builds, runs the open-scene GPU tests (GpuJet.*, SPH_REQUIRE_GPU=1), a
# memcheck of the capacity growth, the CUDA jet with outflow on 2 ranks against one rank, then the
# paper-size basin (configs/water_jet.toml, 100k fluid at the end) with frames every 500 steps and
# the larger one (spacing 0.005, 800k fluid) for 2,000 steps without output: steps/s and the
# capacity growth log lines. Logs and frames in $OUT.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-/tmp/sph-water-jet-gpu}
mkdir -p "$out"
t0=$(date +%s)
stamp() { echo "[$(( $(date +%s) - t0 )) s] $*"; }
if ! ldconfig -p | grep -q libEGL.so.1; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
b=build-gpu
bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
stamp "built"
export SPH_REQUIRE_GPU=1
$b/tests/sph_gpu_tests --gtest_filter='GpuJet.*' >"$out/gpu_jet_tests.log" 2>&1
stamp "GpuJet.* rc=$?"; grep -E "OK \]|FAILED \]|    (jet|capacity)" "$out/gpu_jet_tests.log"
compute-sanitizer --tool memcheck $b/tests/sph_gpu_tests \
  --gtest_filter='GpuJet.CapacityGrows*:GpuJet.StagedSort*' >"$out/memcheck.log" 2>&1
stamp "memcheck rc=$?: $(grep -E 'ERROR SUMMARY' "$out/memcheck.log" | tail -1)"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
timeout 300 mpirun -np 2 --bind-to none $b/tests/sph_mpi_tests \
  --gtest_filter='DeviceStages.CudaJetWithOutflowRanksBitwiseEqualToOneRank' >"$out/mpi_jet.log" 2>&1
stamp "2-rank CUDA jet rc=$?"; grep -E "OK \]|FAILED \]" "$out/mpi_jet.log"
timeout 900 $b/sph run configs/water_jet.toml --backend cuda --set render.interval=500 \
  --out "$out/water_jet" --overwrite >"$out/water_jet.log" 2>&1
stamp "water_jet rc=$?"; grep -E "capacity|open scene|^done" "$out/water_jet.log"
timeout 900 $b/sph run configs/water_jet.toml --backend cuda --set particles.spacing=0.005 \
  --set output.interval=0 --max-steps 2000 --out "$out/water_jet_800k" --overwrite \
  >"$out/water_jet_800k.log" 2>&1
stamp "water_jet 0.005 rc=$?"; grep -E "capacity|open scene|^done" "$out/water_jet_800k.log"
stamp "frames: $(ls "$out/water_jet/frames" 2>/dev/null | wc -l) in $out/water_jet/frames"
