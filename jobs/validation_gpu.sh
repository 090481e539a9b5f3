#!/usr/bin/env bash
# The GPU validation report: builds sph with CUDA (jobs/device_build.sh), runs
# configs/validation/suite_gpu.toml on the GPU and writes the report folder to $OUT/report
# (report.md, summary.csv, metrics.csv, curves/, errors/, reference/, plots/*.gp, runs/ with each
# run's probes.csv, scene.toml and log). The GPU machine has no gnuplot: make the PNGs afterwards
# on a machine with gnuplot-nox:  cp -r <fetched>/report tests/validation/report &&
#   build/sph validate --plot-only tests/validation/report
# Usage: bash jobs/validation_gpu.sh [--skip-build]   (env: CASES=a,b to run some cases only,
#        SOLVERS=wcsph,pcisph to override the suite's solvers, PACK=1 to pack the report folder)
# Issue 16's jet basin alone (4 WCSPH runs, an estimated 6-8 minutes on one H100):
#   CASES=jet_basin,jet_basin_noshift PACK=1 bash jobs/validation_gpu.sh
set -uo pipefail
out=${OUT:-/tmp/sph-validation}
mkdir -p "$out"
b=build-gpu
t0=$(date +%s)
if [ "${1:-}" != "--skip-build" ]; then
  bash jobs/device_build.sh $b >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
  echo "build: $(( $(date +%s) - t0 )) s"
fi
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$out/gpu.txt" 2>&1
cat "$out/gpu.txt"
args=(validate configs/validation/suite_gpu.toml --out "$out/report" --overwrite)
[ -n "${CASES:-}" ] && args+=(--cases "$CASES")
[ -n "${SOLVERS:-}" ] && args+=(--solvers "$SOLVERS")
$b/sph "${args[@]}" 2>&1 | tee "$out/validate.log" | grep -E "^run .*: |report written|error"
rc=${PIPESTATUS[0]}
# A failed run leaves its last state as an HDF5 step file: large and not needed for the report.
find "$out/report/runs" -name '*.h5' -delete 2>/dev/null
echo "sph validate rc=$rc (0 all runs finished, 3 some run failed: see report.md); total $(( $(date +%s) - t0 )) s"
cat "$out/report/summary.csv" 2>/dev/null
# The device machine returns a handful of files per call: with PACK=1 the report folder goes back
# as one report.tar.gz (unpack it and run `sph validate SUITE --out DIR --reanalyse` or
# `--plot-only DIR` here).
if [ "${PACK:-0}" = 1 ] && [ -d "$out/report" ]; then
  tar -C "$out" -czf "$out/report.tar.gz" report && rm -rf "$out/report"
  ls -la "$out/report.tar.gz"
fi
