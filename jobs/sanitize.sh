#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer over the CPU build and its tests, MPI included
# (CUDA, EGL and Catalyst off). Two modes:
# - full (the default): the `sanitize` preset (build-sanitize, -O2 -g, every target), then every
#   CPU test but cli.estimate (its host-memory figures cannot hold under ASan: the runs' peak RSS
#   was 19-66% above the estimates). Measured on 2 cores (Debian 12, shared with another build):
#   build ~35 min, tests ~8.5 min (unit 11 s, cli + mpi 4.6 min, validation 3.5 min).
# - ci (run by jobs/test.sh; SPH_SANITIZE=0 skips it there): the `sanitize-ci` preset
#   (build-sanitize-ci: -O1 -g1, Ninja) building only sph_unit_tests, sph_mpi_tests,
#   sph_mpi_abort_helper and sph, then the unit, cli and mpi tests but cli.estimate, slurm.jobs
#   and mpi.dist_np1/2/4: the distributed tests run at 3 ranks only, where the middle rank has
#   two neighbours and the end ranks one, so every halo and migration path of 1, 2 and 4 ranks
#   runs there too (under ASan np1 took 71 s, np2 66 s, np3 78 s on 2 cores): core, io, the CPU
#   backend, the dist plans and stages, the command line, checkpoints and restarts; no
#   validation or GPU tests.
#   Measured on 2 cores from scratch in a clean clone: configure + build 3.0 min, tests 3.7 min
#   (unit 6 s); 6.6 min in all, and jobs/test.sh ~17.6 min (an earlier build, with the machine's
#   other user busy, took 5.2 min: sph_unit_tests 2.5, sph_mpi_tests 0.2, sph 2.4).
# UBSan stops at the first finding (-fno-sanitize-recover). Leak checking runs on the unit tests
# (no MPI_Init there); every process that initialises Open MPI leaks from its dlclose'd plugins
# ("<unknown module>" frames that no suppression can name), so the other tests run with
# detect_leaks=0 (ASan's memory errors and UBSan still abort them).
# The job fails on a failed test and on any finding, also where a test expected its command to
# fail and so passed over a sanitizer's abort (mpi.failing_rank_aborts, exit-code cases of the
# cli tests): ASan and LSan write their reports into BUILD/sanitizer-reports (log_path); UBSan in
# GCC's combined runtime ignores log_path and prints to stderr, so every test's whole output
# (ctest's LastTest.log, kept there as ctest_*.log) is searched for "runtime error:".
# Usage: bash jobs/sanitize.sh [ci] [ctest arguments, e.g. -L unit or -R cli.reliability]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=full
if [ "${1:-}" = ci ]; then mode=ci; shift; fi
bash jobs/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/sanitize_lsan.supp:print_suppressions=0}
t0=$SECONDS
if [ $mode = ci ]; then
  bdir=build-sanitize-ci
  mkdir -p "$bdir"
  cmake --preset sanitize-ci >"$bdir/configure.log" 2>&1 || { tail -30 "$bdir/configure.log"; exit 1; }
  cmake --build "$bdir" -j "$(nproc)" --target sph_unit_tests sph_mpi_tests sph_mpi_abort_helper sph \
    >"$bdir/build.log" 2>&1 || { grep -E -m20 "error|Error" "$bdir/build.log"; tail -20 "$bdir/build.log"; exit 1; }
  echo "sanitize: configure + build $((SECONDS - t0)) s ($bdir/build.log)"
else
  bdir=build-sanitize
  cmake --preset sanitize >/dev/null
  cmake --build "$bdir" -j "$(nproc)"
fi
reports=$PWD/$bdir/sanitizer-reports
rm -rf "$reports" && mkdir -p "$reports"
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
asan() { echo "detect_leaks=$1:detect_odr_violation=0:log_path=$reports/asan${ASAN_OPTIONS:+:$ASAN_OPTIONS}"; }
rc=0
run_ctest() {  # name, detect_leaks (0/1), ctest arguments...
  local name=$1 leaks=$2; shift 2
  ASAN_OPTIONS=$(asan "$leaks") ctest --output-on-failure --timeout 900 -j 2 "$@" || rc=1
  cp Testing/Temporary/LastTest.log "$reports/ctest_$name.log" 2>/dev/null || true  # all output
}
t1=$SECONDS
cd "$bdir"
if [ $# -gt 0 ]; then
  run_ctest args 0 "$@"
else
  run_ctest unit 1 -L unit
  if [ $mode = ci ]; then
    run_ctest cli_mpi 0 -L 'cli|mpi' -E 'cli.estimate|slurm|mpi.dist_np[124]'
  else
    run_ctest rest 0 -LE unit -E cli.estimate
  fi
fi
asan_reports=$(find "$reports" -name 'asan.*' | sort)
ubsan_logs=$(grep -l -E 'runtime error:|ERROR: (Address|Leak)Sanitizer' "$reports"/ctest_*.log || true)
if [ -n "$asan_reports$ubsan_logs" ]; then
  rc=1
  echo "sanitize: findings (ASan/LSan reports, and test output with UBSan's 'runtime error:'):"
  for f in $asan_reports; do echo "--- $f"; grep -v "^  0x\|^Shadow\|^  [A-Z].*: " "$f" | head -50; done
  for f in $ubsan_logs; do
    echo "--- $f"; grep -E -B2 -A25 -m3 'runtime error:|ERROR: (Address|Leak)Sanitizer' "$f"
  done
fi
echo "sanitize ($mode): tests $((SECONDS - t1)) s, total $((SECONDS - t0)) s, $([ $rc = 0 ] && echo passed || echo FAILED)"
exit $rc
