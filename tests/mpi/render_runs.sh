# Shared by render_composite.sh and render_scalable.sh (sourced after exe, src, mpiexec and
# backend are set): the GPU skip, the temporary folder, the small dam break that writes three
# frames, and the helpers
#   run NAME NP [--set ...]      the scene into $tmp/NAME (NP = 0: without mpirun); fail=1 on error
#   count_frames NAME            frames written into $tmp/NAME/frames
#   same_frames REF OTHER LABEL  every frame of OTHER byte for byte REF's, three of each
if [ "$backend" = cuda ] && ! "$exe" info 2>/dev/null | grep -q 'backends *:.*cuda'; then
  if [ "${SPH_REQUIRE_GPU:-0}" = 1 ]; then echo "FAIL: SPH_REQUIRE_GPU=1 but no usable GPU"; exit 1; fi
  echo "SKIP: no usable GPU"; exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
args=(run "$src/configs/dam_break.toml" --backend "$backend" --set particles.spacing=0.04
      --max-steps 200 --set render.interval=100 --set render.width=160 --set render.height=120
      --set render.field_resolution=48 --set output.interval=0)

run() {
  local name=$1 np=$2
  shift 2
  local launch=()
  [ "$np" -gt 0 ] && launch=("$mpiexec" -np "$np")
  if ! "${launch[@]}" "$exe" "${args[@]}" "$@" --out "$tmp/$name" >"$tmp/$name.log" 2>&1; then
    echo "FAIL: $name exited non-zero"; tail -5 "$tmp/$name.log"; fail=1; return 1
  fi
}
count_frames() { ls "$tmp/$1/frames" 2>/dev/null | grep -c '^frame_.*\.png$'; }
same_frames() {
  local n=0 f
  for f in "$tmp/$1"/frames/frame_*.png; do
    n=$((n + 1))
    cmp -s "$f" "$tmp/$2/frames/$(basename "$f")" ||
      { echo "FAIL: $3: $(basename "$f") differs from $1's"; fail=1; }
  done
  [ "$n" -eq 3 ] && [ "$(count_frames "$2")" -eq 3 ] ||
    { echo "FAIL: $3: $n and $(count_frames "$2") frames, want 3"; fail=1; return; }
  echo "ok   $3: 3 frames byte for byte equal to $1's"
}
