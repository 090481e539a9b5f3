#!/usr/bin/env bash
# `sph validate` over configs/validation/suite_ci.toml (a few seconds on the CPU backend):
# (1) the report folder holds report.md, summary.csv, metrics.csv, curves, error series, reference
#     copies and gnuplot scripts; the deliberately failing run is reported (exit 3 of the suite,
#     status "failed (exit 3)") and the others still ran;
# (2) the numbers are the expected ones: particle counts, reference points compared, errors in
#     their plausible range, the same values in summary.csv, metrics.csv and report.md;
# (3) without gnuplot (--gnuplot pointing nowhere) no PNG is made and report.md says so;
#     --plot-only then makes every PNG (when gnuplot is installed) and removes the note;
# (4) bad input: a missing suite, an unknown suite key, a non-empty report folder, basin_level
#     cases with a scene it cannot read or bad keys, --solvers naming none of a case's -> exit 2;
# (5) the GPU suite's runs (--dry-run): 13 per solver with the expected particle counts, and the
#     jet basin's 4 (WCSPH only) with their walls and emitted counts;
# (6) --reanalyse evaluates the saved runs again without running them: the same summary and
#     metrics, the failed run still failed, the machine section kept; without runs/ it exits 2.
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
suite="$src/configs/validation/suite_ci.toml"
rep="$tmp/report"

# (1)
"$exe" validate "$suite" --out "$rep" --gnuplot "$tmp/no-gnuplot" > "$tmp/out.log" 2>&1
rc=$?
[ $rc -eq 3 ] || bad "suite with a failing run: exit $rc, expected 3"
for f in report.md summary.csv metrics.csv curves/hydrostatic__wcsph__dx0.02.csv \
         curves/martin_moyce__wcsph__dx0.05.csv errors/hydrostatic__wcsph.csv \
         reference/martin_moyce_1952_surge_front_n2_2.csv reference/martin_moyce_points.csv \
         plots/hydrostatic_quantity.gp plots/hydrostatic_cost.gp plots/martin_moyce_quantity.gp \
         runs/hydrostatic__wcsph__dx0.025/probes.csv runs/hydrostatic__wcsph__dx0.025/scene.toml \
         runs/guard_trip__wcsph__dx0.025.log; do
  [ -s "$rep/$f" ] || bad "$f missing or empty"
done

# (2) summary rows: case,solver,spacing,fluid,all,status,steps,...,primary error value (col 13)
row() { grep "^$1,wcsph,$2," "$rep/summary.csv"; }
[ "$(grep -c ',wcsph,' "$rep/summary.csv")" -eq 4 ] || bad "summary.csv should have 4 runs"
[ "$(row hydrostatic 0.025 | cut -d, -f4,6)" = "128,ok" ] || bad "hydrostatic 0.025: $(row hydrostatic 0.025)"
[ "$(row hydrostatic 0.02 | cut -d, -f4,6)" = "250,ok" ] || bad "hydrostatic 0.02: $(row hydrostatic 0.02)"
[ "$(row martin_moyce 0.05 | cut -d, -f4,6)" = "64,ok" ] || bad "martin_moyce: $(row martin_moyce 0.05)"
[ "$(row guard_trip 0.025 | cut -d, -f6)" = "failed (exit 3)" ] || bad "guard_trip: $(row guard_trip 0.025)"
grep -q "| failed (exit 3) |" "$rep/report.md" || bad "report.md does not report the failed run"
grep -q "density 1000.1.*outside the guard band" "$rep/runs/guard_trip__wcsph__dx0.025.log" \
  || bad "the failed run's log lacks the guard message"
in_range() { awk -v v="$1" -v lo="$2" -v hi="$3" 'BEGIN { exit !(v >= lo && v <= hi) }'; }
for dx in 0.025 0.02; do
  l2=$(row hydrostatic $dx | cut -d, -f13)
  in_range "$l2" 0.1 10 || bad "hydrostatic dx=$dx: pressure L2 error $l2 % outside [0.1, 10]"
  grep -q "^hydrostatic,wcsph,$dx,pressure_l2,$l2,%,2$" "$rep/metrics.csv" || bad "metrics.csv lacks pressure_l2 $l2"
  grep -q "| wcsph | $dx | .*| $(printf '%.4g' "$l2") |" "$rep/report.md" || bad "report.md lacks the L2 error $l2 for dx=$dx"
  dens=$(grep "^hydrostatic,wcsph,$dx,density_max," "$rep/metrics.csv" | cut -d, -f5)
  in_range "$dens" 0.05 3 || bad "hydrostatic dx=$dx: max compression $dens % outside [0.05, 3]"
done
# Martin & Moyce at a/dx = 4 up to T = 0.9: the two first measurements, front ahead by < 15 %.
grep -q "^martin_moyce,wcsph,0.05,front_points,2,1," "$rep/metrics.csv" || bad "martin_moyce: not 2 reference points"
rms=$(row martin_moyce 0.05 | cut -d, -f13)
in_range "$rms" 0.5 15 || bad "martin_moyce front RMS error $rms % outside [0.5, 15]"
steps=$(row hydrostatic 0.02 | cut -d, -f7)
last=$(tail -1 "$rep/runs/hydrostatic__wcsph__dx0.02/probes.csv" | cut -d, -f1)
[ "$steps" = "$last" ] || bad "summary steps $steps != last probes.csv step $last"
wps=$(row hydrostatic 0.02 | cut -d, -f10)
in_range "$wps" 0.001 10000 || bad "wall per simulated second $wps implausible"
[ "$(wc -l < "$rep/errors/hydrostatic__wcsph.csv")" -eq 3 ] || bad "hydrostatic error series should have 2 points"
grep -q "Machine" "$rep/report.md" && grep -q "backend of the runs: \*\*cpu\*\*" "$rep/report.md" \
  || bad "report.md lacks the machine/backend section"

# (3)
ls "$rep"/plots/*.png > /dev/null 2>&1 && bad "PNGs made without gnuplot"
grep -q "plots-missing" "$rep/report.md" || bad "report.md does not say the plots are missing"
if command -v gnuplot > /dev/null; then
  "$exe" validate --plot-only "$rep" > "$tmp/plot.log" 2>&1 || { cat "$tmp/plot.log"; bad "--plot-only failed"; }
  for gp in "$rep"/plots/*.gp; do
    png="${gp%.gp}.png"
    [ "$(head -c 4 "$png" 2>/dev/null | od -An -c | tr -d ' ')" = "211PNG" ] || bad "$(basename "$png") is not a PNG"
  done
  grep -q "plots-missing" "$rep/report.md" && bad "--plot-only left the missing-plots note"
  grep -q "plots/martin_moyce_quantity.png" "$rep/report.md" || bad "report.md does not show the plots"
else
  echo "gnuplot not installed: --plot-only part skipped"
fi

# (4)
"$exe" validate "$tmp/none.toml" --out "$tmp/r2" > "$tmp/e.log" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "none.toml" "$tmp/e.log" || bad "missing suite: exit $rc $(cat "$tmp/e.log")"
printf '[suite]\nname = "x"\nsolver = ["wcsph"]\n' > "$tmp/bad.toml"
"$exe" validate "$tmp/bad.toml" --out "$tmp/r3" > "$tmp/e.log" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "unknown key 'suite.solver'" "$tmp/e.log" || bad "unknown key: exit $rc $(cat "$tmp/e.log")"
[ -e "$tmp/r3" ] && bad "a bad suite created its report folder"
"$exe" validate "$suite" --out "$rep" > "$tmp/e.log" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "not empty" "$tmp/e.log" || bad "non-empty report folder: exit $rc"
# basin_level cases: the scene must have what the check reads, and its keys are checked.
cfg="$src/configs/validation"
bad_case() {  # bad_case NAME EXPECTED-MESSAGE CASE-LINES...
  local name=$1 want=$2
  shift 2
  printf '[suite]\nname = "x"\n\n[[case]]\nname = "c"\nspacings = [0.02]\n' > "$tmp/$name.toml"
  printf '%s\n' "$@" >> "$tmp/$name.toml"
  "$exe" validate "$tmp/$name.toml" --out "$tmp/r_$name" > "$tmp/e.log" 2>&1; rc=$?
  [ $rc -eq 2 ] && grep -qF -- "$want" "$tmp/e.log" || bad "$name: exit $rc, wanted '$want': $(cat "$tmp/e.log")"
}
bad_case basin_no_emitter "check = \"basin_level\" needs scene 'hydrostatic_tank.toml': the scene must have exactly one [[emitter]] (it has 0)" \
  "scene = \"$cfg/hydrostatic_tank.toml\"" 'check = "basin_level"'
bad_case basin_depth "case[0].min_depth = -1: expected >= 0 (spacings)" \
  "scene = \"$cfg/jet_basin.toml\"" 'check = "basin_level"' 'min_depth = -1'
bad_case basin_settle "case[0].settle = -0.5: expected a time >= 0 (s)" \
  "scene = \"$cfg/jet_basin.toml\"" 'check = "basin_level"' 'settle = -0.5'
bad_case basin_key_elsewhere 'case[0].land_margin: only for check = "basin_level"' \
  "scene = \"$cfg/hydrostatic_tank.toml\"" 'check = "hydrostatic"' 'land_margin = 0.2'
bad_case basin_solver "case[0].solvers: 'sph' is not wcsph, pcisph" \
  "scene = \"$cfg/jet_basin.toml\"" 'check = "basin_level"' 'solvers = ["sph"]'
bad_case basin_check "case[0].check: 'basin' is not surge_front, hydrostatic, wall_pressure or basin_level" \
  "scene = \"$cfg/jet_basin.toml\"" 'check = "basin"'
bad_case basin_typo "unknown key 'case[0].settling'" \
  "scene = \"$cfg/jet_basin.toml\"" 'check = "basin_level"' 'settling = 0.3'
# A case's own solvers: --solvers keeps those it names, leaves the case out when it names none.
"$exe" validate "$cfg/suite_gpu.toml" --dry-run --backend cpu --solvers pcisph --cases jet_basin \
  > "$tmp/e.log" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "case jet_basin left out: it runs only wcsph" "$tmp/e.log" \
  && grep -q "no case chosen of .* runs any of them" "$tmp/e.log" \
  || bad "--solvers pcisph on a wcsph-only case: exit $rc $(cat "$tmp/e.log")"
# (5) the GPU suite parses and its spacings fill the scenes exactly (--dry-run runs nothing)
"$exe" validate "$src/configs/validation/suite_gpu.toml" --dry-run --solvers wcsph --backend cpu \
  > "$tmp/dry.log" 2>&1 || bad "suite_gpu --dry-run failed: $(cat "$tmp/dry.log")"
for want in "martin_moyce__wcsph__dx0.0025: 512000 fluid" "hydrostatic__wcsph__dx0.0025: 128000 fluid" \
            "koshizuka_oka__wcsph__dx0.00243333: 216000 fluid" "lobovsky__wcsph__dx0.00333333: 243000 fluid"; do
  grep -q "$want" "$tmp/dry.log" || bad "suite_gpu --dry-run lacks '$want'"
done
for want in "jet_basin__wcsph__dx0.005: 0 fluid, 314616 particles (+500228 emitted by t_end)" \
            "jet_basin_noshift__wcsph__dx0.01: 0 fluid, 82416 particles (+62560 emitted by t_end)"; do
  grep -qF "$want" "$tmp/dry.log" || bad "suite_gpu --dry-run lacks '$want'"
done
[ "$(grep -c ' fluid, ' "$tmp/dry.log")" -eq 17 ] || bad "suite_gpu should list 17 runs with wcsph (13 + the jet basin's 4)"
# The basin cases run WCSPH only: with the suite's three solvers, 13 x 3 + 4.
[ "$("$exe" validate "$src/configs/validation/suite_gpu.toml" --count-runs)" = 43 ] || bad "suite_gpu should have 43 runs"
# (6)
cp "$rep/summary.csv" "$tmp/summary.before"; cp "$rep/metrics.csv" "$tmp/metrics.before"
machine_before=$(grep -A3 "^## Machine" "$rep/report.md" | grep "host:")
rm -f "$rep/runs"/*.h5 "$rep/runs"/*/*.h5
"$exe" validate "$suite" --out "$rep" --reanalyse --gnuplot "$tmp/no-gnuplot" > "$tmp/re.log" 2>&1; rc=$?
[ $rc -eq 3 ] || bad "--reanalyse: exit $rc, expected 3 (the failed run is still failed)"
grep -q "^run .*: ok in" "$tmp/re.log" || bad "--reanalyse did not evaluate the runs: $(head -5 "$tmp/re.log")"
grep -q "\$ .* run " "$tmp/re.log" && bad "--reanalyse started a run"
# process wall and the summary's other columns come back from the .status files and probes.csv
diff <(cut -d, -f1-10,12- "$tmp/summary.before") <(cut -d, -f1-10,12- "$rep/summary.csv") > /dev/null \
  || bad "--reanalyse changed summary.csv: $(diff "$tmp/summary.before" "$rep/summary.csv" | head -4)"
cmp -s "$tmp/metrics.before" "$rep/metrics.csv" || bad "--reanalyse changed metrics.csv"
grep -qF -- "$machine_before" "$rep/report.md" || bad "--reanalyse lost the machine section"
grep -q "evaluated again" "$rep/report.md" || bad "--reanalyse: report.md does not say so"
"$exe" validate "$suite" --out "$tmp/nothing" --reanalyse > "$tmp/e.log" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "not a report folder" "$tmp/e.log" || bad "--reanalyse of no report: exit $rc"
[ $fail -eq 0 ] && echo "validate: all checks passed"
exit $fail
