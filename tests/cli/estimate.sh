#!/usr/bin/env bash
# sph estimate against real runs of the dam break (CPU backend, one rank) at three spacings:
#  - fluid and wall particles exactly those of the run (the `particles` attribute of
#    step_000000.h5 and boundary.h5, and the run's own log line);
#  - host memory within 10% of the run's peak resident set (VmHWM via /usr/bin/time -v);
#  - nothing written by the estimate; refusals (id range, host memory, device memory) exit 2
#    with the figures; a wall time from `sph bench --json` within a factor 3 of the run's.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
scene="$src/configs/dam_break.toml"
fail=0
bad() { echo "FAIL: $*"; fail=1; }
attr() { h5dump -a particles "$1" | sed -n 's/^ *(0): *\([0-9]*\).*/\1/p'; }
[ -x /usr/bin/time ] || { echo "FAIL: /usr/bin/time (package time) is needed"; exit 1; }

for dx in 0.04 0.02 0.01; do
  mkdir -p "$tmp/cwd"
  est=$(cd "$tmp/cwd" && "$exe" estimate "$scene" --set particles.spacing=$dx) || bad "estimate at $dx: exit $?"
  [ -z "$(ls -A "$tmp/cwd")" ] || bad "estimate at $dx wrote files: $(ls "$tmp/cwd")"
  fluid=$(sed -n 's/^particles: \([0-9]*\) fluid + \([0-9]*\) wall.*/\1/p' <<<"$est")
  wall=$(sed -n 's/^particles: \([0-9]*\) fluid + \([0-9]*\) wall.*/\2/p' <<<"$est")
  host=$(sed -n 's/^host memory per rank: \([0-9.]*\) MiB.*/\1/p' <<<"$est")
  out="$tmp/run_$dx"
  /usr/bin/time -v -o "$tmp/time_$dx" "$exe" run "$scene" --backend cpu --set particles.spacing=$dx \
    --max-steps 3 --out "$out" >"$tmp/log_$dx" 2>&1 || bad "run at $dx failed: $(tail -3 "$tmp/log_$dx")"
  rf=$(attr "$out/step_000000.h5"); rw=$(attr "$out/boundary.h5")
  [ "$fluid" = "$rf" ] || bad "dx $dx: estimate $fluid fluid, the run $rf"
  [ "$wall" = "$rw" ] || bad "dx $dx: estimate $wall wall, the run $rw"
  grep -q "$rf fluid + $rw boundary particles" "$tmp/log_$dx" || bad "dx $dx: the run's log disagrees"
  peak=$(sed -n 's/.*Maximum resident set size (kbytes): \([0-9]*\)/\1/p' "$tmp/time_$dx")
  peak_mib=$(awk -v k="$peak" 'BEGIN { printf "%.1f", k / 1024 }')
  rel=$(awk -v e="$host" -v m="$peak_mib" 'BEGIN { printf "%.1f", 100 * (e - m) / m }')
  awk -v r="$rel" -v p="$peak" 'BEGIN { exit !(p > 0 && r <= 10 && r >= -10) }' ||
    { bad "dx $dx: host memory estimate $host MiB, the run's peak $peak_mib MiB ($rel%)"; continue; }
  echo "ok   dx $dx: $fluid fluid + $wall wall exact; host $host MiB estimated, $peak_mib MiB peak RSS ($rel%)"
done

# Two ranks: the largest rank's peak (rank 0 also gathers the global state for output).
mpiexec=${MPIEXEC:-mpirun}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
for dx in 0.02 0.01; do
  host=$("$exe" estimate "$scene" --set particles.spacing=$dx --ranks 2 | sed -n 's/^host memory per rank: \([0-9.]*\) MiB.*/\1/p')
  # Each rank's peak into its own file (the ranks' forwarded output can interleave on a line).
  "$mpiexec" -np 2 sh -c '/usr/bin/time -f "%M" -o "$0.$OMPI_COMM_WORLD_RANK" "$@"' "$tmp/peak_$dx" \
    "$exe" run "$scene" --backend cpu --set particles.spacing=$dx --max-steps 3 --out "$tmp/np2_$dx" -q \
    >/dev/null 2>&1
  peak=$(cat "$tmp/peak_$dx".* 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -n 1)
  peak_mib=$(awk -v k="$peak" 'BEGIN { printf "%.1f", k / 1024 }')
  rel=$(awk -v e="$host" -v m="$peak_mib" 'BEGIN { printf "%.1f", 100 * (e - m) / m }')
  if awk -v r="$rel" -v p="$peak" 'BEGIN { exit !(p > 0 && r <= 10 && r >= -10) }'; then
    echo "ok   2 ranks, dx $dx: host $host MiB per rank estimated, largest rank's peak $peak_mib MiB ($rel%)"
  else
    bad "2 ranks, dx $dx: host memory estimate $host MiB per rank, the largest rank's peak $peak_mib MiB ($rel%)"
  fi
done

# Refusals before anything is allocated: exit 2, the figures named.
msg=$("$exe" estimate "$scene" --set particles.spacing=0.00035 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "32-bit particle id range" <<<"$msg" && echo "ok   id range refused: $(grep -o '[0-9]* particles ([^)]*)' <<<"$msg")" ||
  bad "spacing 0.00035 (4.5e9 fluid particles): exit $rc, $msg"
avail=$(awk '/MemAvailable/ { print $2 }' /proc/meminfo)
# Spacing for twice the available memory at 180 B a particle in the fluid's 0.192 m^3 alone.
dx=$(awk -v kb="$avail" 'BEGIN { n = 2 * kb * 1024 / 180; printf "%.5f", (0.192 / n) ^ (1 / 3) }')
msg=$("$exe" estimate "$scene" --set particles.spacing=$dx 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "of host memory per rank" <<<"$msg" && echo "ok   host memory refused at dx $dx" ||
  bad "dx $dx (twice the host memory): exit $rc, $msg"
msg=$("$exe" estimate "$scene" --backend cuda --device-memory 0.001 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "of device memory per rank" <<<"$msg" && grep -q "104.2 B" <<<"$msg" &&
  echo "ok   device memory refused: $(grep -o 'needs about [^,]*' <<<"$msg" | head -1)" ||
  bad "--device-memory 0.001: exit $rc, $msg"
msg=$("$exe" estimate "$scene" --set particles.spacing=-1 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "particles.spacing" <<<"$msg" || bad "bad spacing: exit $rc, $msg"
msg=$("$exe" estimate "$scene" --bench "$tmp/none.json" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "none.json" <<<"$msg" || bad "missing --bench file: exit $rc, $msg"

# Wall time from bench figures of this machine against a real run (contended 2-core CI: x3).
"$exe" bench --backend cpu --sizes 3000 --steps 10 --warmup 2 --repeats 1 --json "$tmp/bench.json" \
  >/dev/null 2>&1 || bad "sph bench failed"
set_=(--set particles.spacing=0.04 --set time.end=0.05 --set output.interval=0)
est=$("$exe" estimate "$scene" "${set_[@]}" --bench "$tmp/bench.json") || bad "estimate --bench: exit $?"
wall=$(sed -n 's/^wall time: \([0-9.e+]*\) to \([0-9.e+]*\) s.*/\2/p' <<<"$est")
steps=$(sed -n 's/^steps to time.end = [0-9.]* s: \([0-9]*\) to \([0-9]*\).*/\1 \2/p' <<<"$est")
t0=$(date +%s.%N)
"$exe" run "$scene" "${set_[@]}" --backend cpu --out "$tmp/timed" -q || bad "timed run failed"
t1=$(date +%s.%N)
real=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
ran=$(sed -n 's/.*"step": \([0-9]*\).*/\1/p' "$tmp/timed/diagnostics.json" | tail -n 1)
read -r smin smax <<<"$steps"
[ -n "$ran" ] && [ "$ran" -ge "$smin" ] && [ "$ran" -le "$smax" ] || bad "steps: the run took $ran, the estimate said $smin to $smax"
awk -v w="$wall" -v r="$real" 'BEGIN { exit !(w > 0 && w < 3 * r && r < 3 * w) }' ||
  bad "wall time: estimated $wall s, the run took $real s"
echo "ok   $ran steps (estimate $smin to $smax); wall time estimated $wall s, the run $real s"

[ $fail -eq 0 ] && echo "ok: sph estimate matches the runs"
exit $fail
