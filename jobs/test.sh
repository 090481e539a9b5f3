#!/usr/bin/env bash
# The README's second command (and CI's): set up, build, and run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
phase() { echo "test.sh: $1 $((SECONDS - t0)) s"; t0=$SECONDS; }  # where CI's time goes
bash jobs/setup.sh
phase setup
# Open MPI refuses root without these; 4 ranks on 2 cores need oversubscription.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
SPH_WARNINGS_AS_ERRORS=${SPH_WARNINGS_AS_ERRORS:-ON} bash jobs/build.sh
phase build
build=${SPH_BUILD_DIR:-build}
(cd "$build" && ctest --output-on-failure --timeout 900 -j 2)
phase ctest
rc=0
# Brief fuzzing of the scene parser and the checkpoint reader (separate clang + ASan build).
FUZZ_SECONDS=${FUZZ_SECONDS:-15} bash jobs/fuzz.sh "$build/sph" || rc=1
phase fuzz
# ASan + UBSan over the unit, cli and mpi tests (jobs/sanitize.sh ci: its own -O1 build of those
# targets, ~13 min on 2 cores); SPH_SANITIZE=0 skips it.
if [ "${SPH_SANITIZE:-1}" != 0 ]; then
  bash jobs/sanitize.sh ci || rc=1
  phase sanitize
else
  echo "sanitize: skipped (SPH_SANITIZE=0)"
fi
exit $rc
