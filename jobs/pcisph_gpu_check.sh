#!/usr/bin/env bash
# PCISPH and the viscosity switch on a GPU machine: build, the GPU tests (CUDA PCISPH against
# CPU PCISPH included), memcheck of the PCISPH tests, and bench rows for WCSPH, PCISPH and
# WCSPH without viscosity at the same sizes. Logs go to $OUT (or /tmp/sph-pcisph-check).
set -uo pipefail
out=${OUT:-/tmp/sph-pcisph-check}
mkdir -p "$out"
b=build-gpu
t0=$(date +%s)
bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
echo "build: $(( $(date +%s) - t0 )) s"
SPH_REQUIRE_GPU=1 $b/tests/sph_gpu_tests >"$out/gpu_tests.log" 2>&1; echo "gpu tests rc=$?"
grep -E "^\[  (PASSED|FAILED)|OK \]|FAILED \]|PCISPH|Failure" "$out/gpu_tests.log" | head -40
compute-sanitizer --tool memcheck $b/tests/sph_gpu_tests --gtest_filter='GpuPcisph.*' \
  >"$out/memcheck_pcisph.log" 2>&1
echo "memcheck rc=$?: $(grep -E 'ERROR SUMMARY' "$out/memcheck_pcisph.log" | tail -1)"
sizes=${SIZES:-255600,1M,4M}
for v in "--solver wcsph" "--solver wcsph --viscosity 0" "--solver pcisph" "--solver pcisph --viscosity 0"; do
  tag=$(echo "$v" | tr -d ' -')
  echo "== $v"
  $b/sph bench $v --sizes "$sizes" --json "$out/bench_$tag.json" 2>&1 | tee "$out/bench_$tag.log" \
    | grep -E "^ +[0-9]|particles|PCISPH"
done
timeout 300 $b/sph run configs/dam_break.toml --set solver.method=pcisph --set time.end=0.5 \
  --out /tmp/db_pcisph --overwrite >"$out/dam_break_pcisph.log" 2>&1
echo "dam break PCISPH rc=$?"; tail -3 "$out/dam_break_pcisph.log"
echo "total: $(( $(date +%s) - t0 )) s"
