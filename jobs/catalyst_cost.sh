#!/usr/bin/env bash
# The cost of a Catalyst call against the step time (README "In situ with ParaView Catalyst"):
# the dam break on the CPU backend with each shipped pipeline alone and both together, at the
# spacings of SPACINGS and the rank counts of RANKS, under xvfb-run. Prints one table row per
# run from the run's own line "catalyst ms per call (slowest rank ...)": the first call (the
# pipelines' set-up) apart, then the later calls' parts and the mean step without Catalyst.
#   bash jobs/catalyst_cost.sh [build-dir]
# Environment: SPACINGS (default "0.04 0.02"), RANKS (default "1 2"), STEPS (default 100),
# INTERVAL (default 10).
set -uo pipefail
b=${1:-build}
exe=$b/sph
SPACINGS=${SPACINGS:-"0.04 0.02"}
RANKS=${RANKS:-"1 2"}
STEPS=${STEPS:-100}
INTERVAL=${INTERVAL:-10}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
if ! "$exe" info | grep -q 'Catalyst *: ParaView'; then
  echo "catalyst_cost: $exe was built without Catalyst (jobs/setup.sh --catalyst, then" \
       "-DSPH_ENABLE_CATALYST=ON)" >&2
  exit 2
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
png=configs/catalyst/pressure_png.py
vtp=configs/catalyst/particles_vtp.py
echo "| spacing | particles | ranks | scripts | first call | snapshot + surface | to vtkPolyData | pipelines | total per call | step |"
echo "|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
for dx in $SPACINGS; do
  for np in $RANKS; do
    threads=$(( $(nproc) / np )); [ "$threads" -ge 1 ] || threads=1
    for which in png vtp both; do
      case $which in
        png) scripts="[\"$png\"]" ;;
        vtp) scripts="[\"$vtp\"]" ;;
        both) scripts="[\"$png\", \"$vtp\"]" ;;
      esac
      launch=(); [ "$np" -gt 1 ] && launch=(mpirun -np "$np")
      # -noreset: several X clients (ranks) under Xvfb's default reset fail now and then.
      OMP_NUM_THREADS=$threads xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" "${launch[@]}" "$exe" run configs/dam_break.toml \
        --out "$tmp/run" --overwrite --backend cpu --set particles.spacing="$dx" \
        --max-steps "$STEPS" --set output.interval=0 --set "catalyst.scripts=$scripts" \
        --set catalyst.interval="$INTERVAL" >"$tmp/log" 2>&1 ||
        { echo "catalyst_cost: run failed (dx $dx, $np ranks, $which)" >&2; tail -5 "$tmp/log" >&2; continue; }
      n=$(grep -oE '[0-9]+ fluid \+ [0-9]+ boundary' "$tmp/log" | head -1 | awk '{print $1 + $4}')
      line=$(grep '^catalyst ms per call' "$tmp/log")
      python3 - "$dx" "$n" "$np" "$which" "$line" <<'PY'
import re, sys
dx, n, np, which, line = sys.argv[1:]
f = lambda pat: re.search(pat, line).group(1)
print("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
    dx, f"{int(n):,}", np, which, f(r"first call ([0-9.]+)"), f(r"snapshot \+ surface ([0-9.]+)"),
    f(r"to vtkPolyData ([0-9.]+)"), f(r"pipelines ([0-9.]+)"), f(r"total ([0-9.]+)"),
    f(r"step without Catalyst ([0-9.]+)")))
PY
    done
  done
done
