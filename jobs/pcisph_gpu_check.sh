#!/usr/bin/env bash
# PCISPH and the viscosity switch on a GPU machine: build, the GPU tests (CUDA PCISPH against
# CPU PCISPH included), memcheck of the PCISPH tests, and bench rows for WCSPH, PCISPH and
# WCSPH without viscosity at the same sizes, and the hydrostatic tank at rest for 5 s at
# H/dx = 40 and 80 (issue 18). Logs go to $OUT (or /tmp/sph-pcisph-check).
# Env: REST_ONLY=1 builds and runs only the tank (REST_DX="0.005 0.0025", REST_END=5 seconds,
# REST_TIMEOUT=540 per run); REST=0 leaves the tank out.
set -uo pipefail
out=${OUT:-/tmp/sph-pcisph-check}
mkdir -p "$out"
b=build-gpu
t0=$(date +%s)
bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
echo "build: $(( $(date +%s) - t0 )) s"
rest() {
  # The tank at rest (configs/validation/hydrostatic_tank.toml, H = 0.2 m): the largest speed at
  # the end against 1% of sqrt(g H) = 0.014 m/s, the density error and the PCISPH summary.
  for dx in ${REST_DX:-0.005 0.0025}; do
    o=/tmp/sph_rest_$dx
    timeout "${REST_TIMEOUT:-540}" $b/sph run configs/validation/hydrostatic_tank.toml \
      --backend cuda --set solver.method=pcisph --set particles.spacing=$dx \
      --set time.end=${REST_END:-5} --set output.interval=0 --out $o --overwrite \
      >"$out/rest_$dx.log" 2>&1
    echo "tank at rest dx=$dx (H/dx $(python3 -c "print(round(0.2/$dx))")) rc=$?"
    grep -E "^diagnostics|max compression|max speed|^done|^PCISPH" "$out/rest_$dx.log"
    cp $o/diagnostics.json "$out/rest_$dx.json" 2>/dev/null
  done
}
if [ "${REST_ONLY:-0}" = 1 ]; then rest; echo "total: $(( $(date +%s) - t0 )) s"; exit 0; fi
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
[ "${REST:-1}" = 1 ] && rest
echo "total: $(( $(date +%s) - t0 )) s"
