#!/usr/bin/env bash
# [catalyst] on bad input (issue 14), in every build: a missing script file or a folder, an
# interval <= 0, an empty list exit 2 with a message naming the key and the value, before any
# output is written. Without Catalyst built in, a scene with [catalyst] exits 2 saying so. With
# Catalyst: a script with a syntax error (found when the run starts), and one that raises in
# catalyst_execute (at 1 and 2 ranks), end the run with exit 1 and a message naming the script
# and the step.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
scene="$src/configs/dam_break.toml"
good="$src/configs/catalyst/particles_vtp.py"
base=(--backend cpu --set particles.spacing=0.05 --max-steps 2 --set output.interval=0)
# expect NAME CODE TEXT [sph args...]: exit code CODE and TEXT in the output.
expect() {
  local name=$1 code=$2 text=$3
  shift 3
  local out rc
  out=$("$@" 2>&1); rc=$?
  if [ "$rc" -ne "$code" ]; then
    echo "FAIL: $name: exit $rc, want $code"; echo "$out" | tail -5; fail=1; return
  fi
  if ! grep -qF -- "$text" <<<"$out"; then
    echo "FAIL: $name: the output lacks '$text'"; echo "$out" | tail -5; fail=1; return
  fi
  echo "ok   $name: exit $code, '$text'"
}
expect "missing script" 2 "catalyst.scripts[1]: cannot open Catalyst script '$tmp/nope.py': No such file or directory" \
  "$exe" run "$scene" --out "$tmp/a" "${base[@]}" --set "catalyst.scripts=[\"$good\", \"$tmp/nope.py\"]"
[ -e "$tmp/a" ] && { echo "FAIL: missing script: the output folder was created"; fail=1; }
expect "script is a folder" 2 "catalyst.scripts[0]" \
  "$exe" run "$scene" --out "$tmp/b" "${base[@]}" --set "catalyst.scripts=[\"$tmp\"]"
expect "interval 0" 2 "catalyst.interval: value 0 is out of range" \
  "$exe" run "$scene" --out "$tmp/c" "${base[@]}" --set "catalyst.scripts=[\"$good\"]" \
  --set catalyst.interval=0
expect "interval < 0" 2 "catalyst.interval: value -5 is out of range" \
  "$exe" run "$scene" --out "$tmp/c" "${base[@]}" --set "catalyst.scripts=[\"$good\"]" \
  --set catalyst.interval=-5
expect "empty list" 2 "catalyst.scripts: the list is empty" \
  "$exe" run "$scene" --out "$tmp/c" "${base[@]}" --set "catalyst.scripts=[]"
printf '[catalyst]\ninterval = 3\n' >"$tmp/no_scripts.toml"
cat "$scene" "$tmp/no_scripts.toml" >"$tmp/scene_no_scripts.toml"
expect "no scripts key" 2 "catalyst.scripts: missing required key" \
  "$exe" run "$tmp/scene_no_scripts.toml" --out "$tmp/c" "${base[@]}"

if ! "$exe" info 2>/dev/null | grep -q 'Catalyst *: ParaView'; then
  expect "built without Catalyst" 2 "[catalyst] asks for ParaView Catalyst pipelines ($good), but this build has no ParaView Catalyst adaptor" \
    "$exe" run "$scene" --out "$tmp/d" "${base[@]}" --set "catalyst.scripts=[\"$good\"]"
  [ -e "$tmp/d" ] && { echo "FAIL: built without Catalyst: the output folder was created"; fail=1; }
  exit $fail
fi
printf '# script-version: 2\nfrom paraview.simple import *\ndef catalyst_execute(info:\n' >"$tmp/broken.py"
expect "script does not load" 1 "catalyst.scripts[0]: the Catalyst script '$tmp/broken.py' did not load" \
  "$exe" run "$scene" --out "$tmp/e" "${base[@]}" --set "catalyst.scripts=[\"$tmp/broken.py\"]"
cat >"$tmp/raises.py" <<'PY'
# script-version: 2
from paraview.simple import *
particles = TrivialProducer(registrationName="input")
def catalyst_execute(info):
    raise RuntimeError("deliberate failure at step %d" % info.timestep)
PY
expect "script raises" 1 "Catalyst: a pipeline of $tmp/raises.py failed at step 0" \
  "$exe" run "$scene" --out "$tmp/f" "${base[@]}" --set "catalyst.scripts=[\"$tmp/raises.py\"]"
if [ -n "$mpiexec" ]; then
  expect "script raises, 2 ranks" 1 "failed at step 0 (its Python error is printed above) (rank 0 of 2)" \
    "$mpiexec" -np 2 "$exe" run "$scene" --out "$tmp/g" "${base[@]}" \
    --set "catalyst.scripts=[\"$tmp/raises.py\"]"
fi
exit $fail
