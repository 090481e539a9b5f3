#!/usr/bin/env bash
# Scalable compositing (render.compositing = "scalable"): every rank raycasts its own surface
# and the (depth, colour) images are depth-composited onto rank 0. The dam break after it has
# started moving, refraction off, frames of steps 0, 100, 200:
#   - at one rank the scalable frames are the exact frames byte for byte (one rank has nothing
#     to composite: the one-rank renderer draws both);
#   - on RANKS (default "2 3 4") ranks every frame is within a mean absolute RGB difference of
#     1/255 of the one-rank exact frame (sph_image_diff prints mean, max and where);
#   - binary swap and direct send give the same frames byte for byte (2 and 4 ranks);
#   - the field over the domain with rays through the whole volume, and refraction on (2 ranks:
#     it runs; its difference to the exact frame with refraction is printed, not bounded);
#   - bad combinations exit 2 naming the key, without creating the output folder.
# BACKEND=cuda: the same on the CUDA backend (each rank's field on its device); skips (exit 77)
# without a GPU, fails instead when SPH_REQUIRE_GPU=1.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:?}; diff_exe=${SPH_IMAGE_DIFF:?}
backend=${BACKEND:-cpu}; ranks=${RANKS:-2 3 4}
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=render_runs.sh
source "$here/render_runs.sh"
straight=(--set render.refractions=0)
scalable=(--set 'render.compositing="scalable"')
# close_frames reference other label [bound]: every frame's mean |diff| (0-255) <= bound
# (default 1, i.e. 1/255); bound "-" only prints.
close_frames() {
  local bound=${4:-1} n=0 f line mean
  for f in "$tmp/$1"/frames/frame_*.png; do
    n=$((n + 1))
    if ! line=$("$diff_exe" "$f" "$tmp/$2/frames/$(basename "$f")"); then
      echo "FAIL: $3: $(basename "$f") cannot be compared"; fail=1; continue
    fi
    mean=$(awk '{print $2}' <<<"$line")
    if [ "$bound" != - ] && ! awk -v m="$mean" -v b="$bound" 'BEGIN { exit !(m <= b) }'; then
      echo "FAIL: $3: $(basename "$f"): $line (mean over $bound/255)"; fail=1
    else
      echo "     $3: $(basename "$f"): $line"
    fi
  done
  [ "$n" -eq 3 ] && [ "$(count_frames "$2")" -eq 3 ] ||
    { echo "FAIL: $3: $n and $(count_frames "$2") frames, want 3"; fail=1; }
}

run exact1 0 "${straight[@]}" || exit 1
if cmp -s "$tmp/exact1/frames/frame_000000.png" "$tmp/exact1/frames/frame_000200.png"; then
  echo "FAIL: the frames of steps 0 and 200 are equal (nothing rendered?)"; fail=1
fi
run scalable1 0 "${straight[@]}" "${scalable[@]}" &&
  same_frames exact1 scalable1 "1 rank, scalable = exact"
for np in $ranks; do
  run np$np "$np" "${straight[@]}" "${scalable[@]}" || continue
  algo=$(grep -oE '(binary swap|direct send) depth compositing' "$tmp/np$np.log" | head -1)
  [ -n "$algo" ] || { echo "FAIL: $np ranks: the log does not name the depth compositing"; fail=1; }
  close_frames exact1 np$np "$np ranks ($backend, ${algo:-?})"
  c=$(grep -c '^frame [0-9]* -> .*composite [0-9.]* raycast' "$tmp/np$np.log")
  [ "$c" -eq 3 ] || { echo "FAIL: $np ranks: $c frame lines with a composite time, want 3"; fail=1; }
  grep -E 'render ms per frame .*composite' "$tmp/np$np.log" | sed 's/^/     /'
done
# Binary swap and direct send: the same frames (nearest depth, ties to the lower rank).
for np in 2 4; do
  grep -qw "$np" <<<"$ranks" || continue
  grep -q 'binary swap depth compositing' "$tmp/np$np.log" 2>/dev/null || continue
  run np${np}_direct "$np" "${straight[@]}" "${scalable[@]}" --set 'render.depth_compositing="direct_send"' &&
    same_frames np$np np${np}_direct "$np ranks, direct send = binary swap"
done

# The field over the domain box and rays through the whole volume.
np=${ranks%% *}
vol=(--set render.field_bounds=domain --set render.ray_bounds=volume)
run exact1_domain 0 "${straight[@]}" "${vol[@]}" &&
  run np${np}_domain "$np" "${straight[@]}" "${scalable[@]}" "${vol[@]}" &&
  close_frames exact1_domain np${np}_domain "$np ranks, field_bounds = domain, ray_bounds = volume"
# Refraction on: bent only at each rank's own surfaces (no bound).
run exact1_refr 0 && run np${np}_refr "$np" "${scalable[@]}" &&
  close_frames exact1_refr np${np}_refr "$np ranks, refractions = 2 (not bounded)" -

expect_exit2() {  # name np fragment set...
  local name=$1 n=$2 frag=$3 out code
  shift 3
  out=$("$mpiexec" -np "$n" "$exe" "${args[@]}" "$@" --out "$tmp/$name" 2>&1)
  code=$?
  if [ $code -ne 2 ] || ! grep -qF -- "$frag" <<<"$out"; then
    echo "FAIL: $name: exit $code (want 2), message lacks '$frag'"; echo "$out" | head -3; fail=1
  elif [ -e "$tmp/$name" ]; then
    echo "FAIL: $name: output folder created"; fail=1
  else
    echo "ok   $name (exit 2): $(grep -m1 -F -- "$frag" <<<"$out")"
  fi
}
expect_exit2 binary_swap_np3 3 'needs a power-of-two number of MPI ranks, not 3' \
  "${scalable[@]}" --set 'render.depth_compositing="binary_swap"'
expect_exit2 depth_with_exact 2 'applies only to render.compositing = "scalable"' \
  --set 'render.depth_compositing="direct_send"'
expect_exit2 unknown_depth 2 'render.depth_compositing' "${scalable[@]}" \
  --set 'render.depth_compositing="tree"'
exit $fail
