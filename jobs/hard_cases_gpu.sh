#!/usr/bin/env bash
# Every hard case (configs/hard) at full size on the GPU (CUDA backend), with the checks of
# tests/cli/hard_cases.sh on each run's diagnostics.json, plus the GPU reliability tests
# (restart bitwise on CUDA, a block of many times N particles). Prints the table
#   scene  particles  steps  wall_s  outcome  checks
# Expected well under 8 minutes on an H100 (the still-water run is 1e5 steps of 54k particles).
# Usage: bash jobs/hard_cases_gpu.sh [build-dir]   (builds with jobs/device_build.sh if needed)
set -uo pipefail
cd "$(dirname "$0")/.."
b=${1:-build-gpu}
t0=$(date +%s)
if [ ! -x "$b/sph" ] || [ ! -x "$b/tests/sph_gpu_tests" ]; then
  bash jobs/device_build.sh "$b" >/tmp/hard_cases_build.log 2>&1 || { tail -40 /tmp/hard_cases_build.log; exit 1; }
  echo "build: $(( $(date +%s) - t0 )) s"
fi
SPH_REQUIRE_GPU=1 "$b/tests/sph_gpu_tests" --gtest_filter='GpuReliability*' 2>&1 |
  grep -E "^\[ +(OK|FAILED|PASSED|SKIPPED) |N = |Failure|differ" ; rc_tests=${PIPESTATUS[0]}
echo "gpu reliability tests rc=$rc_tests"
SPH_EXE="$b/sph" SPH_SOURCE_DIR="$PWD" SPH_BACKEND=cuda HARD_SIZE=full bash tests/cli/hard_cases.sh
rc_cases=$?
echo "hard cases rc=$rc_cases; total $(( $(date +%s) - t0 )) s"
[ $rc_tests -eq 0 ] && [ $rc_cases -eq 0 ]
