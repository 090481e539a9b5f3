#!/usr/bin/env bash
# Hard-case scenes (configs/hard) at CI size, each with assertions on OUTDIR/diagnostics.json:
# never NaN, never a particle behind a wall, bounded compression, and for the CFL sweep either a
# clean run or a stop with exit 3 naming step and particle. jobs/hard_cases_gpu.sh runs the same
# scenes at full size on the GPU (HARD_SIZE=full here does that with this script's checks).
# Prints one table line per case: scene, particles, steps, outcome, checks.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}
backend=${SPH_BACKEND:-cpu}
size=${HARD_SIZE:-ci}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0

# jv FILE SECTION KEY: a number from the one-line "start"/"end" objects of diagnostics.json.
jv() { sed -n "s/.*\"$2\": {[^}]*\"$3\": \([^,}]*\).*/\1/p" "$1"; }
# check DESCRIPTION AWK-EXPRESSION: the expression over the variables set by load().
checks=""
check() {
  if awk "BEGIN { exit !($2) }" </dev/null; then checks="$checks $1:ok"
  else checks="$checks $1:FAIL"; fail=1; fi
}
printf '%-12s %9s %7s %7s  %-20s %s\n' scene particles steps wall_s outcome checks
row() { printf '%-12s %9s %7s %7s  %-20s %s\n' "$1" "$2" "$3" "$secs" "$4" "$5"; }

run() {  # case-name scene args... ; sets rc, msg, d (diagnostics file), and the v_* values
  local name=$1 scene=$2; shift 2
  out="$tmp/$name"
  local t0=$SECONDS
  msg=$("$exe" run "$src/configs/hard/$scene.toml" --backend "$backend" --out "$out" -q "$@" 2>&1); rc=$?
  secs=$((SECONDS - t0))
  d="$out/diagnostics.json"
  checks=""
  if [ ! -f "$d" ]; then row "$name" - - "exit $rc" "no diagnostics.json: $(tail -2 <<<"$msg")"; fail=1; return 1; fi
  outcome=$(sed -n 's/.*"outcome": "\([a-z_]*\)".*/\1/p' "$d")
  n=$(( $(jv "$d" end fluid) + $(jv "$d" end boundary) ))
  steps=$(jv "$d" end step)
  nonfinite=$(jv "$d" end non_finite); behind=$(jv "$d" end outside_walls)
  comp=$(jv "$d" end max_density_error); vmax=$(jv "$d" end max_speed); vmax0=$(jv "$d" start max_speed)
  ke0=$(jv "$d" start kinetic); ke=$(jv "$d" end kinetic); iso0=$(jv "$d" start isolated)
  drift=$(sed -n 's/.*"energy_drift": \([^,}]*\).*/\1/p' "$d")
  return 0
}
finish() { row "$1" "$n" "$steps" "$outcome(rc $rc)" "$checks"; }

if [ "$size" = full ]; then
  I=(); T=(); S=(); W=(); Q=(); C=()
else
  I=(--set particles.spacing=0.03 --set time.end=0.022)
  T=(--set particles.spacing=0.04 --set time.end=0.03)
  S=(--set particles.spacing=0.02 --set time.end=0.12)
  W=(--set particles.spacing=0.025 --set time.end=0.12)
  Q=(--set particles.spacing=0.04 --set time.max_steps=800)
  C=(--set particles.spacing=0.025 --set time.end=0.06)
fi

if run impact impact "${I[@]}"; then
  check exit0 "$rc == 0"; check finite "$nonfinite == 0"; check inside "$behind == 0"
  check "compression<0.5" "$comp < 0.5"; check "start_v=20" "$vmax0 > 19.9"
  check "wall_stops_slug(KE/KE0<0.5)" "$ke < 0.5 * $ke0"
  finish impact
fi
if run tall_column tall_column "${T[@]}"; then
  check exit0 "$rc == 0"; check finite "$nonfinite == 0"; check inside "$behind == 0"
  # no particle faster than free fall from the top (sqrt(2 g H) = 8.9 m/s): the column holds
  check "compression<0.05" "$comp < 0.05"; check "vmax<8.9" "$vmax < 8.9"
  finish tall_column
fi
if run splash splash "${S[@]}"; then
  check exit0 "$rc == 0"; check finite "$nonfinite == 0"; check inside "$behind == 0"
  check "isolated_at_start>=1" "$iso0 >= 1"; check "compression<0.5" "$comp < 0.5"
  finish splash
fi
if run thin_walls thin_walls "${W[@]}"; then
  check exit0 "$rc == 0"; check finite "$nonfinite == 0"; check inside "$behind == 0"
  check "compression<0.5" "$comp < 0.5"
  finish thin_walls
fi
if run still_water still_water "${Q[@]}"; then
  check exit0 "$rc == 0"; check finite "$nonfinite == 0"; check inside "$behind == 0"
  check "vmax<0.5" "$vmax < 0.5"; check "|drift|<0.01" "$drift < 0.01 && $drift > -0.01"
  check "compression<0.05" "$comp < 0.05"
  finish still_water
fi
for cfl in 0.2 0.5 1.0 1.5 2.0; do
  run "cfl_$cfl" cfl_sweep "${C[@]}" --set time.cfl=$cfl || continue
  if [ "$rc" -eq 0 ]; then
    check finite "$nonfinite == 0"; check inside "$behind == 0"; check "outcome=completed" "\"$outcome\" == \"completed\""
  else
    # a blow-up must be diagnosed: exit 3, step and particle named, state written
    check exit3 "$rc == 3"; check "outcome=numerical_error" "\"$outcome\" == \"numerical_error\""
    grep -q "numerical trouble at step [0-9]* .*particle id [0-9]*" <<<"$msg" && checks="$checks names_step_and_particle:ok" \
      || { checks="$checks names_step_and_particle:FAIL"; fail=1; }
  fi
  finish "cfl_$cfl"
done
[ $fail -eq 0 ] && echo "ok: every hard case ran correctly or stopped with a diagnosis"
exit $fail
