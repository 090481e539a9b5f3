#!/usr/bin/env bash
# Installs the Debian packages that building and testing sph needs. Idempotent: packages that
# are already installed are left alone, and the script says what it installs.
# The CUDA toolkit is not a Debian package here: when nvcc is on the PATH or in /usr/local/cuda,
# the CUDA backend is built too (SPH_ENABLE_CUDA=AUTO).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git      # toolchain
  ninja-build                               # the sanitize-ci preset (jobs/sanitize.sh ci)
  libopenmpi-dev openmpi-bin                # MPI (required)
  libhdf5-openmpi-dev hdf5-tools            # parallel HDF5 (required), h5ls for the CLI tests
  libtomlplusplus-dev                       # scene files
  libcli11-dev libfmt-dev                   # command line, formatting
  libgtest-dev                              # tests
  libegl-dev libopengl-dev libgl-dev        # renderer: EGL + OpenGL (glvnd) headers and libs
  libegl-mesa0 libgl1-mesa-dri              # Mesa's EGL and llvmpipe: headless GL 4.5 without a GPU
  libpng-dev                                # PNG frames
  gnuplot-nox                               # sph validate plots (pngcairo terminal)
  clang libclang-rt-dev libomp-dev          # fuzzing (jobs/fuzz.sh): libFuzzer + ASan, OpenMP for clang
  slurmctld slurmd slurm-client munge       # the Slurm job scripts' test (tests/slurm/): a one-node Slurm
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
