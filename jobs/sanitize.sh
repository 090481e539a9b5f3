#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer over the CPU build and its tests, MPI included:
# the `sanitize` preset of CMakePresets.json (build-sanitize; CUDA, EGL and Catalyst off), then
# ctest. UBSan stops at the first finding (-fno-sanitize-recover); ASan reports leaks of our code
# (tests/sanitize_lsan.supp lists the libraries whose own allocations live until exit).
# Usage: bash jobs/sanitize.sh [ctest arguments, e.g. -L unit or -R cli.reliability]
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:detect_odr_violation=0}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/sanitize_lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
cmake --preset sanitize >/dev/null
cmake --build build-sanitize -j "$(nproc)"
cd build-sanitize
ctest --output-on-failure --timeout 900 -j 2 "$@"
