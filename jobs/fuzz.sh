#!/usr/bin/env bash
# libFuzzer over the scene parser and the checkpoint reader (tests/fuzz), briefly: a separate
# clang build (SPH_FUZZ=ON, ASan) in build-fuzz, seed corpora from configs/ and from a real
# checkpoint, FUZZ_SECONDS (default 25) per target. Prints executions, time and crashes per
# target; exits non-zero on a crash (the reproducer is kept in $FUZZ_OUT). Skips (exit 0, with a
# message) where clang++ with libFuzzer is not installed.
# ASan runs with allocator_may_return_null=1 (a corrupted size makes HDF5 ask malloc for
# exabytes; it handles the NULL as an error, as with glibc) and the leak suppressions of
# tests/fuzz/lsan.supp (HDF5's own leaks on failed opens).
# FUZZ_HDF5=1 also runs fuzz_checkpoint_image, which hands mutated bytes to HDF5 itself (past
# the whole-file checksum that protects sph): it finds HDF5 1.10's own memory errors, reported
# separately and not counted as a failure.
# Usage: bash jobs/fuzz.sh [SPH_EXE]   (an sph executable to write the seed checkpoint with;
#        default build/sph)
set -uo pipefail
cd "$(dirname "$0")/.."
secs=${FUZZ_SECONDS:-25}
bdir=${SPH_FUZZ_BUILD_DIR:-build-fuzz}
out=${FUZZ_OUT:-/tmp/sph-fuzz}
sph=${1:-${SPH_BUILD_DIR:-build}/sph}
cxx=$(command -v clang++ || true); cc=$(command -v clang || true)
if [ -z "$cxx" ] || [ -z "$cc" ] || ! echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long){return 0;}' |
     "$cxx" -x c++ -fsanitize=fuzzer,address -o /tmp/sph_fuzz_probe - 2>/dev/null; then
  echo "fuzz: skipped (no clang++ with -fsanitize=fuzzer; apt-get install clang libclang-rt-dev)"
  exit 0
fi
rm -f /tmp/sph_fuzz_probe
CC=$cc CXX=$cxx cmake -S . -B "$bdir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPH_FUZZ=ON \
  -DSPH_BUILD_TESTS=OFF -DSPH_ENABLE_CUDA=OFF -DSPH_ENABLE_EGL=OFF -DSPH_ENABLE_CATALYST=OFF \
  >"$bdir.configure.log" 2>&1 || { tail -30 "$bdir.configure.log"; exit 1; }
cmake --build "$bdir" -j "$(nproc)" --target fuzz_scene fuzz_checkpoint fuzz_checkpoint_image >"$bdir.build.log" 2>&1 ||
  { tail -30 "$bdir.build.log"; exit 1; }

rm -rf "$out" && mkdir -p "$out/scene" "$out/checkpoint" "$out/checkpoint_image" "$out/crashes"
# Seeds: every scene in configs/, and checkpoints of a small run.
i=0; for f in $(find configs -name '*.toml' | sort); do cp "$f" "$out/scene/seed_$((i++)).toml"; done
if [ -x "$sph" ]; then
  "$sph" run configs/hard/still_water.toml --backend cpu --out "$out/run" -q \
    --set particles.spacing=0.06 --set output.interval=0 --max-steps 2 \
    --set checkpoint.interval_steps=1 >/dev/null 2>&1 || echo "fuzz: could not write the seed checkpoint with $sph"
  cp "$out"/run/checkpoint_*.h5 "$out/checkpoint/" 2>/dev/null
  for f in "$out"/checkpoint/*.h5; do  # the HDF5 part alone (the 24-byte trailer cut off)
    [ -f "$f" ] && head -c -24 "$f" >"$out/checkpoint_image/$(basename "$f")"
  done
fi
[ -n "$(ls "$out/checkpoint")" ] || echo "fuzz: no seed checkpoint (no sph at $sph): fuzzing from empty input"
rc=0
printf '%-16s %10s %8s %8s %s\n' target executions seconds crashes corpus
targets="scene checkpoint"; [ "${FUZZ_HDF5:-0}" = 1 ] && targets="$targets checkpoint_image"
for t in $targets; do
  log="$out/$t.log"
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 LSAN_OPTIONS=suppressions=$PWD/tests/fuzz/lsan.supp "$bdir/tests/fuzz/fuzz_$t" "$out/$t" -max_total_time="$secs" \
    -timeout=10 -rss_limit_mb=2048 -max_len=$([ $t = scene ] && echo 8192 || echo 65536) \
    -artifact_prefix="$out/crashes/${t}_" -print_final_stats=1 >"$log" 2>&1
  r=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  took=$(sed -n 's/.*Done \([0-9]*\) runs in \([0-9]*\) second.*/\2/p' "$log")
  crashes=$(ls "$out/crashes" | grep -c "^${t}_")
  printf '%-16s %10s %8s %8s %s\n' "fuzz_$t" "${execs:-?}" "${took:-$secs}" "$crashes" "$(ls "$out/$t" | wc -l) inputs"
  if [ $t = checkpoint_image ] && { [ $r -ne 0 ] || [ "$crashes" -ne 0 ]; }; then
    echo "fuzz_$t: a crash with mutated bytes inside HDF5 (not counted; sph verifies the whole-file"
    echo "  checksum before HDF5 parses a checkpoint):"; grep -m3 -E "ERROR|#[0-9] .*H5" "$log"
  elif [ $r -ne 0 ] || [ "$crashes" -ne 0 ]; then
    rc=1; echo "fuzz_$t: crash (rc $r), reproducer(s) in $out/crashes:"; grep -m5 -E "ERROR|SUMMARY|abort|==" "$log"
  fi
done
exit $rc
