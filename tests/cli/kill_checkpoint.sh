#!/usr/bin/env bash
# SIGKILL at random moments of a run that checkpoints every step (so most kills land in or near a
# checkpoint write): after each kill the latest checkpoint must read and restart, and a temporary
# file is never taken as a checkpoint. Five kills, each continuing the same run from `latest`.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
scene="$src/configs/dam_break.toml"
common=(--backend cpu --set particles.spacing=0.03 --set output.interval=0 -q
        --set checkpoint.interval_steps=1 --set checkpoint.keep=2 --set time.end=1000)
d="$tmp/run"
fail=0
bad() { echo "FAIL: $*"; fail=1; }
RANDOM=${KILL_SEED:-7}
tmps_seen=0
for k in 1 2 3 4 5; do
  extra=(); [ $k -gt 1 ] && extra=(--restart latest)
  "$exe" run "$scene" --out "$d" "${common[@]}" --max-steps 1000000 "${extra[@]}" &
  pid=$!
  # random moment: 1.0 .. 2.5 s after the start (the start itself takes ~0.5 s)
  sleep "$(printf '1.%03d' $((RANDOM % 1000)))"; sleep "0.$((RANDOM % 10))"
  kill -KILL "$pid"; wait "$pid" 2>/dev/null
  ls "$d"/*.tmp >/dev/null 2>&1 && tmps_seen=$((tmps_seen + 1))
  latest=$(ls "$d"/checkpoint_*.h5 2>/dev/null | sort | tail -1)
  [ -n "$latest" ] || { bad "kill $k: no checkpoint"; continue; }
  h5ls "$latest" >/dev/null 2>&1 || bad "kill $k: latest checkpoint $latest is not readable"
  echo "kill $k: latest $(basename "$latest"), temporaries: $(ls "$d" | grep -c '\.tmp$')"
done
# A temporary of a later step (a checkpoint being written when the kill came) is never used.
st=$(basename "$(ls "$d"/checkpoint_*.h5 | sort | tail -1)" .h5); st=$((10#${st#checkpoint_}))
head -c 5000 /dev/urandom >"$d/checkpoint_99999999.h5.tmp"
msg=$("$exe" run "$scene" --out "$d" "${common[@]}" --restart latest --max-steps $((st + 2)) 2>&1) \
  || bad "restart after the kills failed: $msg"
[ -f "$d/checkpoint_$(printf %08d $((st + 2))).h5" ] || bad "the final restart wrote no checkpoint at step $((st + 2))"
grep -q 99999999 <<<"$msg" && bad "the temporary file was taken as a checkpoint: $msg"
[ $fail -eq 0 ] && echo "ok: 5 random SIGKILLs, every latest checkpoint restartable (kills that left a temporary: $tmps_seen)"
exit $fail
