#!/usr/bin/env bash
# Compositing on the GPU machine (carry .deps/ and .gl/; about 8 minutes): builds with EGL +
# CUDA (jobs/device_build.sh), runs tests/mpi/render_composite.sh (exact mode: frames at 2, 3
# and 4 ranks sharing the GPU bitwise equal to the one-rank interop frames) and
# tests/mpi/render_scalable.sh (scalable mode: frames at 2, 3 and 4 ranks, each rank's field on
# the GPU and its own EGL context, within 1/255 of the one-rank exact frame with refraction
# off) on the CUDA backend with SPH_REQUIRE_GPU=1 and on the CPU backend, then times the
# compositing of dam-break frames (960x540, field 128^3) at 1-4 ranks in both modes (refraction
# off) on both backends. Logs in $OUT.
# Usage: bash jobs/gpu_composite_check.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/sph-composite-check}
mkdir -p "$OUT"
t0=$(date +%s)
vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
if [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ] && [ -e "$vendor" ] &&
   [ ! -e /usr/share/glvnd/egl_vendor.d/10_nvidia.json ]; then
  export __EGL_VENDOR_LIBRARY_FILENAMES=$vendor
fi
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader || true
bash jobs/device_build.sh build-gpu > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; exit 1; }
grep -E "EGL renderer|CUDA backend" "$OUT/build.log"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
exe=$PWD/build-gpu/sph
rc=()
for backend in cuda cpu; do
  echo "== render_composite.sh, $backend backend"
  SPH_EXE=$exe SPH_SOURCE_DIR=$PWD MPIEXEC=mpirun BACKEND=$backend RANKS="2 3 4" \
    SPH_REQUIRE_GPU=1 timeout 300 bash tests/mpi/render_composite.sh 2>&1 | tee "$OUT/test_$backend.log"
  rc+=("$backend=${PIPESTATUS[0]}")
  echo "== render_scalable.sh, $backend backend"
  SPH_EXE=$exe SPH_SOURCE_DIR=$PWD MPIEXEC=mpirun BACKEND=$backend RANKS="2 3 4" \
    SPH_IMAGE_DIFF=$PWD/build-gpu/tests/sph_image_diff SPH_REQUIRE_GPU=1 timeout 400 \
    bash tests/mpi/render_scalable.sh 2>&1 | tee "$OUT/test_scalable_$backend.log"
  rc+=("scalable-$backend=${PIPESTATUS[0]}")
done
echo "== compositing time per frame (dam break, 960x540, field 128^3, 5 frames)"
for mode in exact scalable; do
  for backend in cuda cpu; do
    for np in 1 2 3 4; do
      [ $mode = scalable ] && [ $np = 1 ] && continue  # one rank: the one-rank renderer
      log="$OUT/time_${mode}_${backend}_np$np.log"
      timeout 120 mpirun -np $np --bind-to none "$exe" run configs/dam_break.toml --backend $backend \
        --out "/tmp/sph-composite-$backend-$np" --overwrite --max-steps 40 \
        --set render.interval=10 --set output.interval=0 --set render.refractions=0 \
        --set "render.compositing=\"$mode\"" > "$log" 2>&1
      echo "$mode $backend np=$np rc=$? $(grep -E 'render ms per frame' "$log")"
    done
  done
done
echo "== summary: ${rc[*]} wall=$(( $(date +%s) - t0 )) s"
