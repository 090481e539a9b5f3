#!/usr/bin/env bash
# Frames of a run on several MPI ranks (render.compositing = "exact", the default) are bitwise
# the frames of the one-rank run: the dam break after it has started moving, on RANKS (default
# "2 3") ranks, every frame compared byte for byte; also with the field over the domain and the
# rays over the volume box. The frames change over the run (they are not empty), the run logs the
# compositing time per frame, and an unknown render.compositing exits 2 naming the key without
# creating the output folder (the scalable mode: tests/mpi/render_scalable.sh).
# BACKEND=cuda: the same on the CUDA backend (the one-rank frame through CUDA-OpenGL interop,
# the ranks' fields on their devices); skips (exit 77) without a GPU, fails instead when
# SPH_REQUIRE_GPU=1, which also requires the CUDA field path in both runs.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:?}
backend=${BACKEND:-cpu}; ranks=${RANKS:-2 3}
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=render_runs.sh
source "$here/render_runs.sh"
path_of() { grep -oE '(CUDA|CPU) field path|CUDA-OpenGL interop path' "$tmp/$1.log" | head -1; }

run one 0 || exit 1
if cmp -s "$tmp/one/frames/frame_000000.png" "$tmp/one/frames/frame_000200.png"; then
  echo "FAIL: the frames of steps 0 and 200 are equal (nothing rendered?)"; fail=1
fi
grep -q 'render ms per frame (rank 0, 3 frames)' "$tmp/one.log" ||
  { echo "FAIL: no render timing line at one rank"; fail=1; }
for np in $ranks; do
  run np$np "$np" || continue
  same_frames one np$np "$np ranks ($backend, $(path_of np$np))"
  grep -q "composited over $np ranks" "$tmp/np$np.log" ||
    { echo "FAIL: $np ranks: the log does not say the frames were composited"; fail=1; }
  c=$(grep -c '^frame [0-9]* -> .*composite [0-9.]* raycast' "$tmp/np$np.log")
  [ "$c" -eq 3 ] || { echo "FAIL: $np ranks: $c frame lines with a composite time, want 3"; fail=1; }
  grep -E 'render ms per frame .*composite' "$tmp/np$np.log" | sed 's/^/     /'
done
if [ "$backend" = cuda ] && [ "${SPH_REQUIRE_GPU:-0}" = 1 ]; then
  grep -q 'CUDA-OpenGL interop path' "$tmp/one.log" || { echo "FAIL: one rank not on the interop path"; fail=1; }
  np=${ranks%% *}
  grep -q 'CUDA field path' "$tmp/np$np.log" || { echo "FAIL: $np ranks not on the CUDA field path"; fail=1; }
fi

# The field over the domain box and rays through the whole volume (other grid placement).
np=${ranks%% *}
vol=(--set render.field_bounds=domain --set render.ray_bounds=volume)
run one_domain 0 "${vol[@]}" && run np${np}_domain "$np" "${vol[@]}" &&
  same_frames one_domain np${np}_domain "$np ranks, field_bounds = domain, ray_bounds = volume"

expect_exit2() {  # name fragment set
  local out code
  out=$("$mpiexec" -np 2 "$exe" "${args[@]}" --set "$3" --out "$tmp/$1" 2>&1)
  code=$?
  if [ $code -ne 2 ] || ! grep -qF -- "$2" <<<"$out"; then
    echo "FAIL: $1: exit $code (want 2), message lacks '$2'"; echo "$out" | head -3; fail=1
  elif [ -e "$tmp/$1" ]; then
    echo "FAIL: $1: output folder created"; fail=1
  else
    echo "ok   $1 (exit 2): $(grep -m1 -F -- "$2" <<<"$out")"
  fi
}
expect_exit2 unknown_mode 'render.compositing' 'render.compositing="fast"'
exit $fail
