#!/usr/bin/env bash
# Builds sph on a GPU machine that lacks toml++ (Ubuntu 24.04 image with CUDA 13, serial HDF5):
# the toml++ header package is carried in .deps/ and unpacked into a private prefix.
# Usage: bash jobs/device_build.sh [build-dir]   (then run tests/bench from that dir)
set -euo pipefail
build=${1:-build-gpu}
prefix=/tmp/sph-deps
mkdir -p "$prefix"
for f in .deps/*.deb; do [ -f "$f" ] && dpkg -x "$f" "$prefix"; done
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S . -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 \
  -DSPH_ENABLE_CUDA=ON -DSPH_ENABLE_EGL=OFF -DSPH_ENABLE_CATALYST=OFF \
  -DTOMLPP_INCLUDE_DIR="$prefix/usr/include" >"${OUT:-/tmp}/configure.log" 2>&1 ||
  { tail -50 "${OUT:-/tmp}/configure.log"; exit 1; }
cmake --build "$build" -j "$(nproc)" 2>&1 | tail -40
