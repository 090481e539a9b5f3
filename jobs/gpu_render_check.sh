#!/usr/bin/env bash
# Rendering on the GPU machine (about 5 minutes): builds with EGL + CUDA (jobs/device_build.sh,
# needs .deps/ and .gl/ carried), runs the GPU render tests with SPH_REQUIRE_GPU=1 and the Mesa
# image tests, `sph bench --render`, and renders dam-break frames; logs, JSON and PNGs go to
# $OUT. Usage: bash jobs/gpu_render_check.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/sph-render-check}
mkdir -p "$OUT/frames"
t0=$(date +%s)
vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
if [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ] && [ -e "$vendor" ] &&
   [ ! -e /usr/share/glvnd/egl_vendor.d/10_nvidia.json ]; then
  export __EGL_VENDOR_LIBRARY_FILENAMES=$vendor
fi
echo "== EGL vendor: ${__EGL_VENDOR_LIBRARY_FILENAMES:-default search path}"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader || true
bash jobs/device_build.sh build-gpu > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; exit 1; }
grep -E "EGL renderer|CUDA backend" "$OUT/build.log"
cd build-gpu
echo "== GPU render tests (SPH_REQUIRE_GPU=1)"
SPH_REQUIRE_GPU=1 ./tests/sph_gpu_render_tests > "$OUT/gpu_render_tests.log" 2>&1
rc_gpu=$?
grep -E "^\s+(GPU|CPU|[0-9]+x)|OK|FAILED|PASSED|Failure|error" "$OUT/gpu_render_tests.log" | head -40
cp -f gpu_render_*.png "$OUT/" 2>/dev/null
echo "== render tests (references from Mesa llvmpipe; on NVIDIA's GL they show the driver difference)"
./tests/sph_render_tests > "$OUT/render_tests.log" 2>&1
rc_img=$?
grep -E "^\s+(pool|without)|OK|FAILED|PASSED" "$OUT/render_tests.log" | head -20
cp -f render_*.png "$OUT/" 2>/dev/null
echo "== sph bench --render (1920x1080; 255,600 and 1M fluid; fields 64^3, 128^3, 256^3)"
timeout 180 ./sph bench --render --json "$OUT/bench_render.json" 2>&1 | tee "$OUT/bench_render.log"
rc_bench=${PIPESTATUS[0]}
echo "== dam break with frames every 460 steps (1280x720), CUDA backend"
timeout 90 ./sph run ../configs/dam_break.toml --out /tmp/sph-db-frames --overwrite -q \
  --set render.interval=460 --set render.width=1280 --set render.height=720 > "$OUT/run.log" 2>&1
rc_run=$?
tail -5 "$OUT/run.log"
cp -f /tmp/sph-db-frames/frames/*.png "$OUT/frames/" 2>/dev/null
echo "== summary: gpu_render_tests rc=$rc_gpu render_tests rc=$rc_img bench rc=$rc_bench run rc=$rc_run" \
     "frames=$(ls "$OUT/frames" | wc -l) wall=$(( $(date +%s) - t0 )) s"
