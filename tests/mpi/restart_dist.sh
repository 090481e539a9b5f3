#!/usr/bin/env bash
# Checkpoint/restart under MPI (CPU backend, dam break at spacing 0.05 m). Every comparison is
# bitwise (h5diff without tolerance) against the uninterrupted run:
#  (1) 2 ranks: 20 steps + restart to 40 at 2 ranks == 40 steps uninterrupted at 2 ranks == 1 rank
#  (2) a 1-rank checkpoint restarts at 2 ranks, (3) a 2-rank checkpoint restarts at 1 rank
#  (4) SIGUSR1 to mpirun and SIGTERM to a single rank: all ranks stop in the same step, write one
#      checkpoint, exit 0, and the run restarts from it; (5) checkpoint.wall_limit under MPI
#  (6) a corrupted checkpoint is refused at 2 ranks (exit 2, the file named, nothing changed).
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:-mpirun}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
scene="$src/configs/dam_break.toml"
common=(--backend cpu --set particles.spacing=0.05 --set output.interval=0.01 -q)
ck=(--set checkpoint.interval_steps=10)
fail=0
bad() { echo "FAIL: $*"; fail=1; }
same() {  # file a, file b, what
  local d
  for d in position velocity density pressure id; do
    h5diff -q "$1" "$2" "/$d" "/$d" >/dev/null || { bad "$3: /$d differs ($1 vs $2)"; return; }
  done
  echo "ok   $3"
}
one() { "$exe" run "$scene" "${common[@]}" "$@"; }
two() { "$mpiexec" -np 2 "$exe" run "$scene" "${common[@]}" "$@"; }

one --out "$tmp/ref1" --max-steps 40 || bad "1-rank reference run"
two --out "$tmp/ref2" --max-steps 40 || bad "2-rank reference run"
ref="$tmp/ref1/step_000040.h5"
same "$ref" "$tmp/ref2/step_000040.h5" "uninterrupted: 2 ranks == 1 rank"

# (1) 2 ranks -> 2 ranks
two --out "$tmp/a" --max-steps 20 "${ck[@]}" || bad "2-rank first half"
[ -f "$tmp/a/checkpoint_00000020.h5" ] || bad "2 ranks: no checkpoint at step 30"
two --out "$tmp/a" --max-steps 40 "${ck[@]}" --restart latest || bad "2-rank restart"
same "$tmp/ref2/step_000040.h5" "$tmp/a/step_000040.h5" "restart 2 -> 2 ranks == uninterrupted 2 ranks"
a=$(grep -c '<Time ' "$tmp/a/series.xdmf"); b=$(ls "$tmp"/a/step_*.h5 | wc -l)
[ "$a" = "$b" ] || bad "restart 2 -> 2: XDMF lists $a steps, the folder holds $b"

# (2) 1 rank -> 2 ranks
one --out "$tmp/b" --max-steps 20 "${ck[@]}" || bad "1-rank first half"
two --out "$tmp/b" --max-steps 40 "${ck[@]}" --restart latest || bad "restart of a 1-rank checkpoint at 2 ranks"
same "$ref" "$tmp/b/step_000040.h5" "restart 1 -> 2 ranks == uninterrupted"

# (3) 2 ranks -> 1 rank
two --out "$tmp/c" --max-steps 20 "${ck[@]}" || bad "2-rank first half (c)"
one --out "$tmp/c" --max-steps 40 "${ck[@]}" --restart latest || bad "restart of a 2-rank checkpoint at 1 rank"
same "$ref" "$tmp/c/step_000040.h5" "restart 2 -> 1 rank == uninterrupted"

# (4) signals: SIGUSR1 to mpirun (forwarded to every rank), SIGTERM to one rank only
for how in usr1_mpirun term_one_rank; do
  d="$tmp/sig_$how"
  # mpirun itself in the background ($! is then mpirun, not a subshell)
  "$mpiexec" -np 2 "$exe" run "$scene" "${common[@]}" --out "$d" --max-steps 1000000 --set time.end=1000 &
  pid=$!
  sleep 3
  if [ $how = usr1_mpirun ]; then
    kill -USR1 "$pid"
  else
    rk=$(pgrep -P "$pid" -f "$exe" | tail -1)
    [ -n "$rk" ] && kill -TERM "$rk" || bad "$how: no rank process found under mpirun $pid"
  fi
  timeout 60 tail --pid="$pid" -f /dev/null || { bad "$how: still running after 60 s"; kill -KILL "$pid"; }
  wait "$pid"; rc=$?
  [ "$rc" -eq 0 ] || { bad "$how: exit code $rc, expected 0"; continue; }
  n=$(ls "$d"/checkpoint_*.h5 2>/dev/null | wc -l)
  [ "$n" -eq 1 ] || { bad "$how: $n checkpoints, expected exactly 1 (all ranks stop together)"; continue; }
  grep -q '"outcome": "stopped"' "$d/diagnostics.json" || bad "$how: diagnostics.json outcome is not 'stopped'"
  st=$(basename "$(ls "$d"/checkpoint_*.h5)" .h5); st=$((10#${st#checkpoint_}))
  two --out "$d" --max-steps $((st + 5)) --restart latest || bad "$how: restart failed"
  [ -f "$d/step_$(printf %06d $((st + 5))).h5" ] && echo "ok   $how: stopped at step $st, restarted to $((st + 5))" \
    || bad "$how: the restart wrote no final step"
done

# (5) wall limit under MPI
w="$tmp/wall"
timeout 120 "$mpiexec" -np 2 "$exe" run "$scene" "${common[@]}" --out "$w" --max-steps 1000000 \
  --set time.end=1000 --set checkpoint.wall_limit=2; rc=$?
[ "$rc" -eq 0 ] || bad "wall_limit at 2 ranks: exit code $rc"
[ "$(ls "$w"/checkpoint_*.h5 2>/dev/null | wc -l)" -eq 1 ] && echo "ok   wall limit at 2 ranks" \
  || bad "wall_limit at 2 ranks: expected one checkpoint"

# (6) a corrupted checkpoint: one flipped byte in the middle of the file
f="$tmp/a/checkpoint_00000040.h5"
before=$(cd "$tmp/a" && md5sum ./* | grep -v checkpoint_00000040)
size=$(stat -c %s "$f")
printf '\xff\xfe\xfd\xfc' | dd of="$f" bs=1 seek=$((size / 2)) conv=notrunc status=none
msg=$(two --out "$tmp/a" --max-steps 50 "${ck[@]}" --restart latest 2>&1); rc=$?
[ "$rc" -eq 2 ] || bad "corrupted checkpoint at 2 ranks: exit code $rc, expected 2"
grep -q "checkpoint_00000040.h5" <<<"$msg" || bad "corrupted checkpoint: file not named: $msg"
after=$(cd "$tmp/a" && md5sum ./* | grep -v checkpoint_00000040)
[ "$before" = "$after" ] && echo "ok   corrupted checkpoint refused at 2 ranks: $(grep -m1 checkpoint_ <<<"$msg")" \
  || bad "corrupted checkpoint: the output folder was changed"

ls "$tmp"/*/*.tmp >/dev/null 2>&1 && bad "temporary files left"
[ $fail -eq 0 ] && echo "ok: MPI checkpoint/restart bitwise at 1 and 2 ranks and across rank counts"
exit $fail
