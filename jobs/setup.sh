#!/usr/bin/env bash
# Installs the Debian packages that building and testing sph needs. Idempotent: packages that
# are already installed are left alone, and the script says what it installs.
# The CUDA toolkit is not a Debian package here: when nvcc is on the PATH or in /usr/local/cuda,
# the CUDA backend is built too (SPH_ENABLE_CUDA=AUTO).
#
#   bash jobs/setup.sh              what the default build and CI need (no ParaView)
#   bash jobs/setup.sh --catalyst   also ParaView 5.11 with its development files, for the
#                                   Catalyst adaptor (SPH_ENABLE_CATALYST=AUTO then builds it;
#                                   ~270 MB of archives, 1.3 GB on disk) and the paraview tests
set -euo pipefail

catalyst=0
for arg in "$@"; do
  case "$arg" in
    --catalyst) catalyst=1 ;;
    *) echo "setup: unknown argument '$arg' (use --catalyst or nothing)" >&2; exit 2 ;;
  esac
done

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

# Optional: ParaView Catalyst (src/io/catalyst_adaptor.h). paraview-dev must come without its
# recommends (they pull in systemd, udev, modemmanager); ParaView's exported VTK targets need
# GLEW's and NetCDF's development files as well (cmake/catalyst.cmake). xvfb + xauth: this
# ParaView renders only through X, the tests run under xvfb-run.
if [ "$catalyst" = 1 ]; then
  packages+=(paraview python3-paraview paraview-dev libglew-dev libnetcdf-dev xvfb xauth)
fi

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
