#!/usr/bin/env bash
# The distributed step on a GPU machine in one call (carry .deps/ .gl/, and .base/ = an older
# commit's tree for the baseline): builds this tree and the baseline side by side, runs the
# distribution tests on the GPU (backend stages against the CPU backend, CUDA runs on 1 and 2
# ranks against one rank, SPH_REQUIRE_GPU=1), the GPU test suite, a memcheck of the stage
# test, and jobs/scaling.sh (1 and 2 ranks sharing the GPU, baseline beside); PROFILE=1 adds an
# Nsight Systems summary of 2 ranks. Logs in $OUT.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-/tmp/sph-dist-gpu}
mkdir -p "$out"
t0=$(date +%s)
stamp() { echo "[$(( $(date +%s) - t0 )) s] $*"; }
if ! ldconfig -p | grep -q libEGL.so.1; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
if [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ] && [ -e "$vendor" ] &&
   [ ! -e /usr/share/glvnd/egl_vendor.d/10_nvidia.json ]; then
  export __EGL_VENDOR_LIBRARY_FILENAMES=$vendor
fi
[ -d .base ] && [ ! -e .base/.deps ] && ln -s ../.deps .base/.deps
(bash jobs/device_build.sh build-gpu >"$out/build.log" 2>&1; echo "rc=$?" >>"$out/build.log") &
if [ -d .base ]; then
  (cd .base && SPH_LOG_SUFFIX=_base SPH_DEPS_PREFIX=/tmp/sph-deps-base SPH_CMAKE_ARGS="-DSPH_BUILD_TESTS=OFF -DSPH_ENABLE_EGL=OFF" \
     bash jobs/device_build.sh build-base >"$out/build_base.log" 2>&1; echo "rc=$?" >>"$out/build_base.log") &
fi
wait
stamp "built: $(tail -1 "$out/build.log") base $(tail -1 "$out/build_base.log" 2>/dev/null)"
b=build-gpu
[ -x $b/sph ] || { tail -30 "$out/build.log"; exit 1; }
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$out/gpu.txt"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export SPH_REQUIRE_GPU=1
if [ "${TESTS:-1}" = 1 ]; then
for np in 1 2; do
  timeout 240 mpirun -np $np --bind-to none $b/tests/sph_mpi_tests --gtest_filter='DeviceStages.*' \
    >"$out/mpi_gpu_np$np.log" 2>&1
  stamp "mpi DeviceStages np=$np rc=$?: $(grep -E '^\S*\[  (PASSED|FAILED)' "$out/mpi_gpu_np$np.log" | tr '\n' ' ')"
  grep -E "Failure|FAILED \]|differ|Expected|Which is" "$out/mpi_gpu_np$np.log" | head -12
done
timeout 300 $b/tests/sph_gpu_tests >"$out/gpu_tests.log" 2>&1
stamp "gpu tests rc=$?: $(grep -E '^\S*\[  (PASSED|FAILED)' "$out/gpu_tests.log" | tr '\n' ' ')"
grep -E "FAILED \]|Failure" "$out/gpu_tests.log" | head -10
fi
if [ "${MPS:-0}" = 1 ]; then
  # The same 2-rank runs with the CUDA Multi-Process Service (a user-space daemon; the card's
  # settings are untouched): the ranks' kernels then share the GPU instead of time-slicing.
  export CUDA_MPS_PIPE_DIRECTORY=/tmp/sph-mps CUDA_MPS_LOG_DIRECTORY=/tmp/sph-mps-log
  mkdir -p $CUDA_MPS_PIPE_DIRECTORY $CUDA_MPS_LOG_DIRECTORY
  if nvidia-cuda-mps-control -d; then
    OUT="$out/scaling_mps" SIZES="${SIZES:-1000000 4000000}" STEPS=${STEPS:-50} BACKEND=cuda \
      RANKS="1 2" timeout 240 bash jobs/scaling.sh $b ${BASE:-.base/build-base} >"$out/scaling_mps.log" 2>&1
    stamp "scaling with MPS rc=$?"; grep -E "^\|" "$out/scaling_mps/scaling.md" 2>/dev/null | head -12
    if [ "${NOOVERLAP:-0}" = 1 ]; then
      OUT="$out/scaling_mps_nooverlap" SIZES="${SIZES:-1000000 4000000}" STEPS=${STEPS:-50} BACKEND=cuda \
        RANKS="2" SETS="distribution.overlap=false" timeout 200 bash jobs/scaling.sh $b >"$out/scaling_mps_nooverlap.log" 2>&1
      stamp "scaling with MPS, without overlap rc=$?"; grep -E "^\|" "$out/scaling_mps_nooverlap/scaling.md" 2>/dev/null | head -12
    fi
    echo quit | nvidia-cuda-mps-control
  else
    stamp "no MPS daemon could be started"
  fi
fi
if [ "${SCALING:-1}" = 1 ]; then
  OUT="$out/scaling" SIZES="${SIZES:-1000000 4000000}" STEPS=${STEPS:-50} BACKEND=cuda \
    timeout 330 bash jobs/scaling.sh $b ${BASE:-.base/build-base} >"$out/scaling.log" 2>&1
  stamp "scaling rc=$?"; grep -E "^\|" "$out/scaling/scaling.md" 2>/dev/null | head -40
fi
if [ "${NOOVERLAP:-0}" = 1 ] && [ "${SCALING:-1}" = 1 ]; then
  # The same 2-rank runs without the overlap of the refresh (whole passes, then the refresh).
  OUT="$out/scaling_nooverlap" SIZES="${SIZES:-1000000 4000000}" STEPS=${STEPS:-50} BACKEND=cuda \
    RANKS="2" SETS="distribution.overlap=false" timeout 200 bash jobs/scaling.sh $b >"$out/scaling_nooverlap.log" 2>&1
  stamp "scaling without overlap rc=$?"; grep -E "^\|" "$out/scaling_nooverlap/scaling.md" 2>/dev/null | head -12
fi
if [ "${TESTS:-1}" = 1 ] && [ -x $b/tests/sph_gpu_render_tests ]; then
  timeout 200 $b/tests/sph_gpu_render_tests >"$out/gpu_render_tests.log" 2>&1
  stamp "gpu render tests rc=$?: $(grep -E '^\S*\[  (PASSED|FAILED)' "$out/gpu_render_tests.log" | tr '\n' ' ')"
  grep -E "FAILED \]|Failure" "$out/gpu_render_tests.log" | head -10
fi
if [ "${COMPOSITE:-0}" = 1 ]; then
  # Exact compositing on CUDA (frames of 2 and 3 ranks sharing the GPU bitwise the one-rank
  # interop frames; jobs/gpu_composite_check.sh does more and times it).
  SPH_EXE=$PWD/$b/sph SPH_SOURCE_DIR=$PWD MPIEXEC=mpirun BACKEND=cuda RANKS="2 3" \
    timeout 150 bash tests/mpi/render_composite.sh >"$out/render_composite.log" 2>&1
  stamp "render_composite (cuda) rc=$?"; grep -E "FAIL|PASS|ok" "$out/render_composite.log" | head -8
fi
if [ "${PROFILE:-0}" = 1 ]; then
  # Nsight Systems over 2 ranks sharing the GPU at the largest size (where present): the CUDA
  # API and kernel summaries of rank 0 say where a step's time goes.
  nsys=$(command -v nsys || ls /usr/local/cuda/bin/nsys /opt/nvidia/nsight-systems/*/bin/nsys 2>/dev/null | head -1)
  if [ -n "$nsys" ]; then
    n=${SIZES##* }; dx=$(python3 -c "print(f'{(0.192/$n)**(1/3):.6g}')")
    timeout 200 mpirun -np 2 --bind-to none $nsys profile -q -t cuda,mpi,osrt -o "$out/prof_%q{OMPI_COMM_WORLD_RANK}" \
      $b/sph run configs/dam_break.toml --backend cuda --set particles.spacing=$dx --set output.interval=0 \
      --set time.end=100 --max-steps 30 --out /tmp/sph-prof --overwrite >"$out/profile_run.log" 2>&1
    stamp "profile rc=$?"
    for r in 0 1; do
      $nsys stats -q --report cuda_api_sum,cuda_gpu_kern_sum,cuda_gpu_mem_time_sum,mpi_event_sum \
        --format csv -o "$out/prof_stats_r$r" "$out/prof_$r.nsys-rep" >/dev/null 2>&1
    done
    rm -f "$out"/prof_*.nsys-rep "$out"/prof_*.sqlite
  else
    stamp "no nsys on this machine"
  fi
fi
[ "${TESTS:-1}" = 1 ] && timeout 120 compute-sanitizer --tool memcheck $b/tests/sph_gpu_tests \
  --gtest_filter='GpuBackend.DistributionStagesMatchCpu' >"$out/memcheck.log" 2>&1
[ "${TESTS:-1}" = 1 ] && stamp "memcheck rc=$?: $(grep -E 'ERROR SUMMARY' "$out/memcheck.log" | tail -1)"
tar -czf "$out/logs.tar.gz" -C "$out" --exclude=logs.tar.gz . 2>/dev/null
if [ "${BENCH:-0}" = 1 ] && [ -x .base/build-base/sph ]; then
  # One rank through the decomposition (this build) against the single-device path of the
  # baseline build, interleaved: new, base, new.
  for exe in $b/sph .base/build-base/sph $b/sph; do
    $exe bench --backend cuda --sizes 1M,4M --steps 20 --repeats 3 2>&1 | tee -a "$out/bench_1rank.log" |
      grep -E "^ +[0-9]" | sed "s#^#$exe #"
  done
  stamp "bench done"
fi
