#!/usr/bin/env bash
# Bad input: each case must exit non-zero (2) with a message naming the file/key/value, and must
# not create or touch the output folder. Covered here: missing file, a directory as the scene
# file, unreadable file (non-root only: root reads mode-000 files), malformed TOML, unknown key
# (file and --set), wrong type, out of range, bad enum, empty domain, fluid outside the domain,
# output path that is a file / cannot be created / is read-only (non-root), an existing output
# folder (never overwritten without --overwrite; a bad scene with --overwrite leaves it intact),
# checkpoints that are not HDF5, corrupted (flipped byte) or given as a missing file.
# Elsewhere: truncated checkpoint and checkpoint of another scene (restart.sh), corrupted
# checkpoint at 2 ranks (tests/mpi/restart_dist.sh), schema details (tests/unit/test_config.cpp).
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0

expect_error() {  # name, expected message fragment, args...
  local name=$1 frag=$2
  shift 2
  local out code
  out=$("$exe" run "$@" --out "$tmp/out_$name" 2>&1)
  code=$?
  if [ $code -ne 2 ]; then echo "FAIL $name: exit $code, expected 2: $out"; fail=1; return; fi
  if ! grep -qF -- "$frag" <<<"$out"; then
    echo "FAIL $name: message lacks '$frag':"; echo "$out" | head -5; fail=1; return
  fi
  if [ -e "$tmp/out_$name" ]; then echo "FAIL $name: output folder was created"; fail=1; return; fi
  echo "ok   $name (exit $code): $(grep -m1 -F -- "$frag" <<<"$out")"
}

base="$src/configs/dam_break.toml"
expect_error missing_file "nope.toml" "$tmp/nope.toml"
sed 's/^end = 1.0/ned = 1.0/' "$base" >"$tmp/typo.toml"
expect_error unknown_key "did you mean 'time.end'" "$tmp/typo.toml"
expect_error unknown_key_set "time.ned" "$base" --set time.ned=2
expect_error wrong_type "time.end" "$base" --set 'time.end="soon"'
expect_error out_of_range "time.cfl" "$base" --set time.cfl=50
expect_error bad_enum "cubic_spline" "$base" --set sph.kernel=gaussian
# Issue 18: the density keys, the gauge method and the sensor area.
expect_error bad_density "sph.density: unknown value \"sum\"" "$base" --set sph.density=sum
expect_error bad_diffusion "sph.density_diffusion: unknown value \"molteny\" (did you mean 'molteni'?)" \
  "$base" --set sph.density_diffusion=molteny
expect_error diffusion_coefficient "sph.density_diffusion_coefficient" "$base" \
  --set sph.density=continuity --set sph.density_diffusion=molteni --set sph.density_diffusion_coefficient=2
expect_error diffusion_needs_continuity "sph.density_diffusion: sph.density_diffusion = \"fourtakas\" is a term of the continuity equation" \
  "$base" --set sph.density_diffusion=fourtakas
expect_error continuity_pcisph "sph.density: sph.density = \"continuity\" is a WCSPH option" "$base" \
  --set sph.density=continuity --set solver.method=pcisph
expect_error bad_wall_density "sph.wall_density: unknown value \"extrapolate\" (did you mean 'extrapolated'?)" \
  "$base" --set sph.wall_density=extrapolate
expect_error wall_density_pcisph "sph.wall_density: sph.wall_density = \"extrapolated\" is a WCSPH option" \
  "$base" --set sph.wall_density=extrapolated --set solver.method=pcisph
expect_error bad_gauge_method "gauge[0].method" "$base" --set 'gauge[0].name="g"' --set gauge[0].x=0.1 \
  --set gauge[0].y=0.1 --set gauge[0].method=wave
expect_error sensor_off_wall "probe[0].diameter: a sensor disc" "$base" --set 'probe[0].name="s"' \
  --set 'probe[0].position=[0.8, 0.3, 0.1]' --set probe[0].diameter=0.01
printf '[domain\nmin = [0,0,0]\n' >"$tmp/broken.toml"
expect_error malformed "broken.toml" "$tmp/broken.toml"
sed 's/^max = \[0.4, 0.6, 0.8\]/max = [0.4, 0.6, 5.0]/' "$base" >"$tmp/outside.toml"
expect_error fluid_outside "fluid" "$tmp/outside.toml"
expect_error empty_domain "domain.max" "$base" --set 'domain.max=[-0.2, -0.2, -0.2]'
mkdir -p "$tmp/dir.toml"
expect_error scene_is_directory "dir.toml" "$tmp/dir.toml"
if [ "$(id -u)" -ne 0 ]; then
  cp "$base" "$tmp/secret.toml" && chmod 000 "$tmp/secret.toml"
  expect_error unreadable "secret.toml" "$tmp/secret.toml"
else
  echo "skip unreadable: running as root, which reads mode-000 files (scene_is_directory covers open failures)"
fi

# [[emitter]] and domain.outflow (configs/water_jet.toml): each bad key named.
jet="$src/configs/water_jet.toml"
expect_error emitter_speed_and_flow "emitter[0].speed" "$jet" --set emitter[0].speed=2
expect_error emitter_no_size "emitter[0].radius" "$jet" --set emitter[0].radius=0
expect_error emitter_two_shapes "not both" "$jet" --set emitter[0].width=0.1 --set emitter[0].height=0.1
expect_error emitter_half_rect "emitter[0].height" "$jet" --set emitter[0].radius=0 --set emitter[0].width=0.1
expect_error emitter_no_point "no lattice point" "$jet" --set emitter[0].radius=0.004
expect_error emitter_direction "emitter[0].direction" "$jet" --set 'emitter[0].direction=[0,0,0]'
expect_error emitter_stop "emitter[0].stop" "$jet" --set emitter[0].start=5 --set emitter[0].stop=4
expect_error emitter_outside "emitter[0].position" "$jet" --set 'emitter[0].position=[0.25,0.25,1.2]'
expect_error emitter_in_wall "container's walls" "$jet" --set 'emitter[0].position=[0.52,0.25,0.3]'
expect_error emitter_negative "emitter[0].volume_flow_rate" "$jet" --set emitter[0].volume_flow_rate=-1
expect_error emitter_typo "did you mean 'emitter[0].radius'" "$jet" --set emitter[0].radus=0.05
expect_error emitter_missing "emitter[1].position" "$jet" --set 'emitter[1].direction=[1,0,0]'
expect_error outflow_enum "domain.outflow" "$jet" --set 'domain.outflow="drain"'

# Output paths that cannot be used; checked before any simulation work.
expect_out_error() {  # name, fragment, out path, args...
  local name=$1 frag=$2 o=$3
  shift 3
  local msg code
  msg=$("$exe" run "$@" --out "$o" --set time.end=0.001 2>&1); code=$?
  if [ $code -ne 2 ] || ! grep -qF -- "$frag" <<<"$msg"; then
    echo "FAIL $name: exit $code, message: $msg"; fail=1
  else
    echo "ok   $name (exit $code): $(grep -m1 -F -- "$frag" <<<"$msg")"
  fi
}
touch "$tmp/plainfile"
expect_out_error out_is_file "plainfile" "$tmp/plainfile" "$base"
expect_out_error out_under_file "plainfile/o" "$tmp/plainfile/o" "$base"
expect_out_error out_uncreatable "/proc/sph-test-out" /proc/sph-test-out "$base"
if [ "$(id -u)" -ne 0 ]; then
  mkdir -p "$tmp/ro" && chmod 555 "$tmp/ro"
  expect_out_error out_read_only "not writable" "$tmp/ro" "$base"
else
  echo "skip out_read_only: running as root (mode 555 does not stop root; out_uncreatable covers it)"
fi

# An existing, non-empty output folder is never overwritten without --overwrite.
mkdir -p "$tmp/keep" && echo precious >"$tmp/keep/step_000000.h5"
out=$("$exe" run "$base" --out "$tmp/keep" --set time.end=0.001 2>&1)
if [ $? -eq 0 ] || ! grep -q -- "--overwrite" <<<"$out" || [ "$(cat "$tmp/keep/step_000000.h5")" != precious ]; then
  echo "FAIL existing_output: $out"; fail=1
else
  echo "ok   existing_output"
fi

# A bad scene with --overwrite leaves an existing output folder as it was.
before=$(md5sum "$tmp/keep/step_000000.h5")
"$exe" run "$base" --out "$tmp/keep" --overwrite --set time.ned=1 >/dev/null 2>&1; code=$?
if [ $code -ne 2 ] || [ "$(md5sum "$tmp/keep/step_000000.h5")" != "$before" ]; then
  echo "FAIL bad_scene_with_overwrite: exit $code or the folder changed"; fail=1
else
  echo "ok   bad_scene_with_overwrite: exit 2, existing output untouched"
fi

# Bad checkpoints: not HDF5, a flipped byte in the data or in the attributes (checksums), a
# missing file. Exit 2, file named,
# the run's folder unchanged.
r="$tmp/run"
"$exe" run "$base" --backend cpu --out "$r" --set particles.spacing=0.05 --max-steps 3 \
  --set checkpoint.interval_steps=3 -q || { echo "FAIL: could not make a checkpoint"; fail=1; }
ck="$r/checkpoint_00000003.h5"
head -c 20000 /dev/urandom >"$r/garbage.h5"
cp "$ck" "$r/flipped.h5"   # a byte in the particle data
printf '\x55\xaa' | dd of="$r/flipped.h5" bs=1 seek=$(( $(stat -c %s "$ck") / 2 )) conv=notrunc status=none
cp "$ck" "$r/flipmeta.h5"  # a byte of the scene text kept in the root attributes
at=$(grep -aob 'rest_density' "$ck" | head -1 | cut -d: -f1)
printf 'R' | dd of="$r/flipmeta.h5" bs=1 seek="${at:-0}" conv=notrunc status=none
state=$(cd "$r" && md5sum ./*)
for c in "garbage.h5:not an HDF5|truncated" "flipped.h5:checksum mismatch" "flipmeta.h5:checksum mismatch" "nothere.h5:no such file"; do
  f=${c%%:*}; pat=${c#*:}
  msg=$("$exe" run "$base" --backend cpu --out "$r" --set particles.spacing=0.05 --max-steps 6 \
        --restart "$r/$f" 2>&1); code=$?
  if [ $code -ne 2 ] || ! grep -q "$f" <<<"$msg" || ! grep -qE "$pat" <<<"$msg"; then
    echo "FAIL checkpoint_$f: exit $code: $msg"; fail=1
  else
    echo "ok   checkpoint_$f (exit 2): $(grep -m1 "$f" <<<"$msg" | cut -c1-200)"
  fi
done
[ "$state" = "$(cd "$r" && md5sum ./*)" ] || { echo "FAIL: a refused restart changed the run folder"; fail=1; }
exit $fail
