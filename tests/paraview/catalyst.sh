#!/usr/bin/env bash
# ParaView Catalyst in situ (issue 14): a tiny dam break on NP MPI ranks (CPU backend) with the
# shipped pipelines configs/catalyst/pressure_png.py and particles_vtp.py every 10 steps, under
# xvfb-run (this ParaView renders only through X). check_catalyst.py then asserts, for steps 0,
# 10 and 20, that the .pvtp extracts hold every particle of the run once (fluid + wall, one
# piece per rank), the surface extracts only free-surface fluid particles, and that each PNG is
# a picture, not a blank image. On more than one rank the surface counts must equal the
# one-rank run's (the ranks' surface flags see their ghosts). The run logs its Catalyst cost.
# Skips (exit 77) when sph was built without Catalyst or xvfb-run / pvpython are missing.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:?}; np=${NP:-1}
if ! "$exe" info 2>/dev/null | grep -q 'Catalyst *: ParaView'; then
  echo "SKIP: sph was built without Catalyst (SPH_ENABLE_CATALYST=OFF, or AUTO without paraview-dev)"
  exit 77
fi
if ! command -v xvfb-run >/dev/null || ! command -v pvpython >/dev/null; then
  echo "SKIP: xvfb-run or pvpython not installed"
  exit 77
fi
# -noreset: with several ranks (several X clients) Xvfb's reset when one client disconnects made
# another's connection fail now and then ("bad X server connection"); a random first display
# number keeps concurrent xvfb-runs (-a picks the first free one) from racing for the same one.
xvfb() { xvfb-run -n $((100 + RANDOM % 5000)) -a -s "-screen 0 1280x1024x24 -noreset" "$@"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
scripts="[\"$src/configs/catalyst/pressure_png.py\", \"$src/configs/catalyst/particles_vtp.py\"]"
# run NAME NP: the run's log in $tmp/NAME.log, its output in $tmp/NAME.
run() {
  local launch=()
  [ "$2" -gt 1 ] && launch=("$mpiexec" -np "$2")
  if ! xvfb "${launch[@]}" "$exe" run "$src/configs/dam_break.toml" --out "$tmp/$1" \
      --backend cpu --set particles.spacing=0.04 --max-steps 20 --set output.interval=0 \
      --set "catalyst.scripts=$scripts" --set catalyst.interval=10 >"$tmp/$1.log" 2>&1; then
    echo "FAIL: the $2-rank run exited non-zero"; grep -v '^ *[0-9]* *0x' "$tmp/$1.log" | tail -20; return 1
  fi
}
run np$np "$np" || exit 1
counts=$(grep -oE '[0-9]+ fluid \+ [0-9]+ boundary particles' "$tmp/np$np.log" | head -1)
n_fluid=$(echo "$counts" | awk '{print $1}')
n_all=$(echo "$counts" | awk '{print $1 + $4}')
[ -n "$n_fluid" ] || { echo "FAIL: no particle counts in the log"; exit 1; }
echo "run: $np rank(s), $n_all particles ($n_fluid fluid)"
grep -E '^catalyst ms per call' "$tmp/np$np.log" ||
  { echo "FAIL: the run did not log its Catalyst cost"; fail=1; }
check() {
  xvfb pvpython "$src/tests/paraview/check_catalyst.py" "$tmp/$1/catalyst" "$2" "$n_all" \
    "$n_fluid" 0,10,20 >"$tmp/$1.check" 2>&1
  local rc=$?
  grep -v '^surface ' "$tmp/$1.check"
  [ $rc -eq 0 ] || fail=1
}
check np$np "$np"
if [ "$np" -gt 1 ]; then
  run np1 1 || exit 1
  check np1 1
  if cmp -s <(grep '^surface ' "$tmp/np1.check") <(grep '^surface ' "$tmp/np$np.check"); then
    echo "ok   the surface counts at $np ranks equal the one-rank run's"
  else
    echo "FAIL: surface counts differ: one rank $(grep '^surface ' "$tmp/np1.check" | paste -sd' '), \
$np ranks $(grep '^surface ' "$tmp/np$np.check" | paste -sd' ')"
    fail=1
  fi
fi
exit $fail
