#!/usr/bin/env bash
# Configures and builds sph into ./build (Release; CUDA for sm_90 when nvcc is available).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -x /usr/local/cuda/bin/nvcc ] && ! command -v nvcc >/dev/null; then
  export PATH=/usr/local/cuda/bin:$PATH
fi
build=${SPH_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 \
  -DSPH_WARNINGS_AS_ERRORS=${SPH_WARNINGS_AS_ERRORS:-OFF} ${SPH_CMAKE_ARGS:-}
cmake --build "$build" -j "$(nproc)"
