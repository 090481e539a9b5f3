#!/usr/bin/env bash
# probes.csv written by `sph run`: (1) a header naming every column with its unit and one row per
# step (probes.interval_steps = 1) plus the final state with interval_steps = 7 (a "highest"
# gauge reads the column's top exactly, a "fraction" gauge within a quarter spacing); (2) a restart
# continues the file: equal to an uninterrupted run's rows except the wall-clock column;
# (3) with MPIEXEC set, 2 and 3 ranks write the same values as one rank (all columns but the
# wall clock, digit for digit: sums run in particle-id order, see solver/probes.h).
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
scene="$src/configs/validation/martin_moyce.toml"
common=(--backend cpu -q --set particles.spacing=0.04 --set output.interval=0
  --set 'probe[0].name="wall"' --set 'probe[0].position=[0.0, 0.05, 0.02]'
  --set 'probe[1].name="u"' --set 'probe[1].position=[0.1, 0.05, 0.1]' --set 'probe[1].quantity="velocity"'
  --set 'gauge[0].name="col"' --set gauge[0].x=0.1 --set gauge[0].y=0.05 --set 'gauge[0].method="highest"'
  --set 'gauge[1].name="colf"' --set gauge[1].x=0.1 --set gauge[1].y=0.05)
nowall() { grep -v '^#' "$1" | cut -d, -f1,2,4-; }

# (1)
"$exe" run "$scene" --out "$tmp/a" "${common[@]}" --max-steps 40 || bad "run a"
head=$(grep -v '^#' "$tmp/a/probes.csv" | head -1)
[ "$head" = "step,t [s],solver_wall [s],wall_p [Pa],u_vx [m/s],u_vy [m/s],u_vz [m/s],col_h [m],colf_h [m],front [m],rho_compression_max [1],rho_dev_mean [1]" ] \
  || bad "header: $head"
[ "$(grep -vc '^#' "$tmp/a/probes.csv")" -eq 42 ] || bad "expected header + 41 rows (steps 0..40)"
nowall "$tmp/a/probes.csv" | sed -n 2p | awk -F, '{ d1 = $7 - 0.4; d2 = $9 - 0.2; d3 = $8 - 0.4;
  exit !($1 == 0 && d1 * d1 < 1e-12 && d2 * d2 < 1e-12 && d3 * d3 < 0.01 * 0.01) }' \
  || bad "step 0: gauges 0.4 m and front 0.2 m expected: $(nowall "$tmp/a/probes.csv" | sed -n 2p)"
"$exe" run "$scene" --out "$tmp/c" "${common[@]}" --max-steps 40 --set probes.interval_steps=7 || bad "run c"
[ "$(grep -v '^#' "$tmp/c/probes.csv" | cut -d, -f1 | tr '\n' ' ')" = "step 0 7 14 21 28 35 40 " ] \
  || bad "interval 7 rows: $(grep -v '^#' "$tmp/c/probes.csv" | cut -d, -f1 | tr '\n' ' ')"

# (2)
"$exe" run "$scene" --out "$tmp/b" "${common[@]}" --max-steps 25 --set checkpoint.interval_steps=10 || bad "run b"
"$exe" run "$scene" --out "$tmp/b" "${common[@]}" --max-steps 40 --set checkpoint.interval_steps=10 \
  --restart latest || bad "restart b"
diff <(nowall "$tmp/a/probes.csv") <(nowall "$tmp/b/probes.csv") > /dev/null \
  || bad "restarted probes.csv differs from the uninterrupted one"

# (3)
if [ -n "${MPIEXEC:-}" ]; then
  for np in 2 3; do
    $MPIEXEC -n $np "$exe" run "$scene" --out "$tmp/m$np" "${common[@]}" --max-steps 40 || bad "mpirun -n $np"
    diff <(nowall "$tmp/a/probes.csv") <(nowall "$tmp/m$np/probes.csv") > "$tmp/d$np" \
      || { head -5 "$tmp/d$np"; bad "probes.csv at $np ranks differs from one rank"; }
  done
fi
[ $fail -eq 0 ] && echo "probes: all checks passed"
exit $fail
