#!/usr/bin/env bash
# The README's second command (and CI's): set up, build, and run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
# Open MPI refuses root without these; 4 ranks on 2 cores need oversubscription.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
SPH_WARNINGS_AS_ERRORS=${SPH_WARNINGS_AS_ERRORS:-ON} bash jobs/build.sh
build=${SPH_BUILD_DIR:-build}
(cd "$build" && ctest --output-on-failure --timeout 900 -j 2)
# Brief fuzzing of the scene parser and the checkpoint reader (separate clang + ASan build).
FUZZ_SECONDS=${FUZZ_SECONDS:-15} bash jobs/fuzz.sh "$build/sph"
