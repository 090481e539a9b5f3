#!/usr/bin/env bash
# SIGKILL of one rank of a 2-rank run ends the whole job (non-zero) within 30 s instead of leaving
# the other rank hanging in a collective.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:-mpirun}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$mpiexec" -np 2 "$exe" run "$src/configs/dam_break.toml" --backend cpu --set particles.spacing=0.05 \
  --set time.end=1000 --max-steps 10000000 --out "$tmp/o" -q >"$tmp/log" 2>&1 &
pid=$!
sleep 3
ranks=$(pgrep -P "$pid" -f "$exe" | tr '\n' ' ')
victim=$(echo $ranks | awk '{print $NF}')
[ -n "$victim" ] || { echo "FAIL: no rank process under mpirun $pid"; kill -KILL $pid; exit 1; }
start=$(date +%s.%N)
kill -KILL "$victim"
timeout 30 tail --pid="$pid" -f /dev/null; waited=$?
wait "$pid"; rc=$?
elapsed=$(echo "$(date +%s.%N) - $start" | bc)
# Ranks still running (zombies waiting to be reaped do not count), 2 s after mpirun ended.
sleep 2
left=""
for r in $ranks; do
  st=$(awk '/^State:/ {print $2}' "/proc/$r/status" 2>/dev/null)
  [ -n "$st" ] && [ "$st" != Z ] && left="$left $r($st)"
done
if [ $waited -ne 0 ] || [ -n "$left" ]; then
  echo "FAIL: job still running 30 s after SIGKILL of rank pid $victim (left:$left)"
  for r in $ranks $pid; do kill -KILL "$r" 2>/dev/null; done
  exit 1
fi
[ "$rc" -ne 0 ] || { echo "FAIL: mpirun exited 0 after a rank was killed"; exit 1; }
echo "ok: killed rank pid $victim; the job ended with exit $rc after ${elapsed} s"
tail -3 "$tmp/log"
