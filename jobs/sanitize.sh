#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer over the CPU build and its tests, MPI included:
# the `sanitize` preset of CMakePresets.json (build-sanitize; CUDA, EGL and Catalyst off), then
# ctest. UBSan stops at the first finding (-fno-sanitize-recover). Leak checking runs on the unit
# tests (no MPI_Init there); every process that initialises Open MPI leaks from its dlclose'd
# plugins ("<unknown module>" frames that no suppression can name), so the other tests run with
# detect_leaks=0 (ASan's memory errors and UBSan still abort them).
# Measured on 2 cores (Debian 12, shared with another build): build ~35 min, tests ~8.5 min
# (unit 11 s, cli + mpi 4.6 min, validation 3.5 min): too slow for jobs/test.sh, so it is a job
# of its own. Usage: bash jobs/sanitize.sh [ctest arguments, e.g. -L unit or -R cli.reliability]
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/sanitize_lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
cmake --preset sanitize >/dev/null
cmake --build build-sanitize -j "$(nproc)"
cd build-sanitize
if [ $# -gt 0 ]; then
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:detect_odr_violation=0} ctest --output-on-failure --timeout 900 -j 2 "$@"
  exit
fi
rc=0
ASAN_OPTIONS=detect_leaks=1:detect_odr_violation=0 ctest --output-on-failure --timeout 900 -j 2 -L unit || rc=1
ASAN_OPTIONS=detect_leaks=0:detect_odr_violation=0 ctest --output-on-failure --timeout 900 -j 2 -LE unit || rc=1
exit $rc
