#!/usr/bin/env bash
# Bad scene input: each case must exit non-zero with a message naming the file/key/value, and
# must not create or touch the output folder.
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
  if [ $code -eq 0 ]; then echo "FAIL $name: exit 0"; fail=1; return; fi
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
printf '[domain\nmin = [0,0,0]\n' >"$tmp/broken.toml"
expect_error malformed "broken.toml" "$tmp/broken.toml"
sed 's/^max = \[0.4, 0.6, 0.8\]/max = [0.4, 0.6, 5.0]/' "$base" >"$tmp/outside.toml"
expect_error fluid_outside "fluid" "$tmp/outside.toml"

# An existing, non-empty output folder is never overwritten without --overwrite.
mkdir -p "$tmp/keep" && echo precious >"$tmp/keep/step_000000.h5"
out=$("$exe" run "$base" --out "$tmp/keep" --set time.end=0.001 2>&1)
if [ $? -eq 0 ] || ! grep -q -- "--overwrite" <<<"$out" || [ "$(cat "$tmp/keep/step_000000.h5")" != precious ]; then
  echo "FAIL existing_output: $out"; fail=1
else
  echo "ok   existing_output"
fi
exit $fail
