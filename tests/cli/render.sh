#!/usr/bin/env bash
# `sph run` with render.interval writes PNG frames (frames/frame_NNNNNN.png) every k steps;
# `sph render OUTDIR` re-renders the saved steps with --set overrides; bad render input exits 2
# naming the key and leaves no output.
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
scene="$src/configs/validation/hydrostatic_tank.toml"
small=(--set render.width=64 --set render.height=48 --set render.field_resolution=32)

is_png() { [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]; }

"$exe" run "$scene" --out "$tmp/run" --max-steps 4 -q --set render.interval=2 \
  --set output.interval=0.0001 "${small[@]}" || { echo "FAIL run with frames: exit $?"; fail=1; }
for f in frame_000000.png frame_000002.png frame_000004.png; do
  if is_png "$tmp/run/frames/$f"; then echo "ok   run wrote frames/$f"; else echo "FAIL no frames/$f"; fail=1; fi
done
[ -e "$tmp/run/frames/frame_000001.png" ] && { echo "FAIL frame of step 1 (interval 2)"; fail=1; }

"$exe" render "$tmp/run" --frames "$tmp/again" -q "${small[@]}" \
  --set 'render.camera_position=[0.5,0.4,0.5]' >/dev/null 2>&1 ||
  { echo "FAIL sph render: exit $?"; fail=1; }
n=$(ls "$tmp/again" 2>/dev/null | grep -c '^frame_.*\.png$')
steps=$(ls "$tmp/run" | grep -c '^step_.*\.h5$')
if [ "$n" -eq "$steps" ] && [ "$n" -gt 0 ]; then echo "ok   sph render: $n frames for $steps steps"
else echo "FAIL sph render: $n frames for $steps steps"; fail=1; fi
if cmp -s "$tmp/run/frames/frame_000000.png" "$tmp/again/frame_000000.png"; then
  echo "FAIL another camera gave the same frame"; fail=1
else echo "ok   another camera gives another frame"; fi

expect_exit2() {  # name, fragment, command...
  local name=$1 frag=$2
  shift 2
  local out code
  out=$("$@" 2>&1)
  code=$?
  if [ $code -ne 2 ]; then echo "FAIL $name: exit $code (want 2)"; echo "$out" | head -3; fail=1; return; fi
  if ! grep -qF -- "$frag" <<<"$out"; then echo "FAIL $name: message lacks '$frag'"; echo "$out" | head -3; fail=1; return; fi
  echo "ok   $name (exit 2): $(grep -m1 -F -- "$frag" <<<"$out")"
}
expect_exit2 iso_outside_band "render.iso" "$exe" run "$scene" --out "$tmp/bad1" --set render.iso=3 --set render.radius=2
[ -e "$tmp/bad1" ] && { echo "FAIL bad1 output created"; fail=1; }
expect_exit2 bad_bounds "render.field_bounds" "$exe" run "$scene" --out "$tmp/bad2" --set render.field_bounds=box
expect_exit2 missing_env "render.environment" "$exe" run "$scene" --out "$tmp/bad3" --set render.environment=/nope.png
expect_exit2 render_no_dir "not an output folder" "$exe" render "$tmp/nothing"
expect_exit2 render_existing "--overwrite" "$exe" render "$tmp/run" "${small[@]}"
exit $fail
