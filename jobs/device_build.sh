#!/usr/bin/env bash
# Builds sph on a GPU machine that lacks toml++ and the EGL/OpenGL/libpng headers (Ubuntu 24.04
# image with CUDA 13, serial HDF5): the header packages are carried in .deps/ and unpacked into
# a private prefix; the glvnd runtime (.gl/) is unpacked into / when libEGL.so.1 is missing.
# The libraries are passed by their runtime names (the .so links in the -dev packages are
# relative and would dangle in the prefix).
# Usage: bash jobs/device_build.sh [build-dir]   (then run tests/bench from that dir); extra CMake
# arguments in SPH_CMAKE_ARGS (e.g. -DSPH_BUILD_TESTS=OFF); SPH_TARGETS builds only those targets
# (e.g. "sph sph_gpu_tests").
set -euo pipefail
build=${1:-build-gpu}
prefix=${SPH_DEPS_PREFIX:-/tmp/sph-deps}
lib=/usr/lib/x86_64-linux-gnu
mkdir -p "$prefix"
for f in .deps/*.deb; do [ -f "$f" ] && dpkg -x "$f" "$prefix"; done
if [ ! -e "$lib/libEGL.so.1" ] || [ ! -e "$lib/libOpenGL.so.0" ]; then
  for f in .gl/*.deb; do [ -f "$f" ] && dpkg -x "$f" /; done
  ldconfig
fi
egl=(-DSPH_ENABLE_EGL=ON
  -DOPENGL_INCLUDE_DIR="$prefix/usr/include" -DOPENGL_EGL_INCLUDE_DIR="$prefix/usr/include"
  -DOPENGL_opengl_LIBRARY="$lib/libOpenGL.so.0" -DOPENGL_egl_LIBRARY="$lib/libEGL.so.1")
if [ ! -f /usr/include/png.h ]; then
  png_lib="$lib/libpng16.so.16"
  [ -e "$png_lib" ] || png_lib="$prefix$lib/libpng16.so.16"  # Debian's runtime from .deps
  egl+=(-DPNG_PNG_INCLUDE_DIR="$prefix/usr/include" -DPNG_LIBRARY="$png_lib")
fi
if [ ! -f /usr/include/zlib.h ]; then  # FindPNG needs ZLIB; zlib1g-dev is carried in .deps
  egl+=(-DZLIB_INCLUDE_DIR="$prefix/usr/include" -DZLIB_LIBRARY="$lib/libz.so.1")
fi
if [ ! -e "$lib/libEGL.so.1" ]; then
  echo "device_build: no libEGL.so.1 (is .gl/ carried?); building without the renderer" >&2
  egl=(-DSPH_ENABLE_EGL=OFF)
fi
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S . -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 \
  -DSPH_ENABLE_CUDA=ON "${egl[@]}" -DSPH_ENABLE_CATALYST=OFF \
  -DTOMLPP_INCLUDE_DIR="$prefix/usr/include" ${SPH_CMAKE_ARGS:-} >"${OUT:-/tmp}/configure${SPH_LOG_SUFFIX:-}.log" 2>&1 ||
  { tail -50 "${OUT:-/tmp}/configure${SPH_LOG_SUFFIX:-}.log"; exit 1; }
grep -E "EGL renderer|CUDA backend" "${OUT:-/tmp}/configure${SPH_LOG_SUFFIX:-}.log" || true
cmake --build "$build" -j "$(nproc)" ${SPH_TARGETS:+--target $SPH_TARGETS} 2>&1 | tail -40
