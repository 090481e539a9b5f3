#!/usr/bin/env bash
# `sph run --restart`: (1) 30 steps with checkpoints + a restart to 60 continue the step numbering
# and the XDMF series and end bitwise equal to an uninterrupted 60-step run; (2) SIGTERM writes a
# checkpoint and exits 0, and the run restarts from it; (3) after SIGKILL the previous checkpoint
# still restarts; (4) a different scene is refused (exit 2, scene hash named, nothing written);
# (5) a truncated checkpoint is refused naming the file.
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
scene="$src/configs/dam_break.toml"
common=(--backend cpu --set particles.spacing=0.05 -q)
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# (1) interrupted vs uninterrupted
a="$tmp/a"; b="$tmp/b"
"$exe" run "$scene" --out "$a" "${common[@]}" --max-steps 30 --set checkpoint.interval_steps=10 \
  || bad "first run"
[ -f "$a/checkpoint_00000030.h5" ] || bad "no checkpoint at step 30"
"$exe" run "$scene" --out "$a" "${common[@]}" --restart latest --max-steps 60 \
  --set checkpoint.interval_steps=10 || bad "restart run"
"$exe" run "$scene" --out "$b" "${common[@]}" --max-steps 60 || bad "uninterrupted run"
for s in 000000 000030 000060; do [ -f "$a/step_$s.h5" ] || bad "step_$s.h5 missing"; done
files=$(ls "$a"/step_*.h5 | wc -l)
listed=$(grep -c '<Time ' "$a/series.xdmf")
[ "$files" -eq "$listed" ] || bad "series.xdmf lists $listed steps, folder has $files"
for f in "$a"/step_*.h5; do
  grep -q "$(basename "$f"):/position" "$a/series.xdmf" || bad "$(basename "$f") not in series.xdmf"
done
h5diff "$a/step_000060.h5" "$b/step_000060.h5" /position /position \
  || bad "final /position differs from the uninterrupted run"
h5diff "$a/step_000060.h5" "$b/step_000060.h5" /velocity /velocity \
  || bad "final /velocity differs from the uninterrupted run"
n=$(ls "$a"/checkpoint_*.h5 | wc -l)
[ "$n" -eq 3 ] || bad "expected 3 checkpoints kept (checkpoint.keep), found $n"

# (2) SIGTERM: checkpoint, exit 0, restartable
c="$tmp/c"
"$exe" run "$scene" --out "$c" "${common[@]}" --max-steps 100000 &
pid=$!
sleep 2
kill -TERM "$pid"
wait "$pid"; rc=$?
[ "$rc" -eq 0 ] || bad "SIGTERM: exit code $rc, expected 0"
ck=$(ls "$c"/checkpoint_*.h5 2>/dev/null | tail -1)
if [ -z "$ck" ]; then
  bad "SIGTERM: no checkpoint written"
else
  st=$(basename "$ck" .h5); st=$((10#${st#checkpoint_}))
  [ -f "$c/step_$(printf %06d "$st").h5" ] || bad "SIGTERM: no output step at step $st"
  "$exe" run "$scene" --out "$c" "${common[@]}" --restart latest --max-steps $((st + 5)) \
    || bad "SIGTERM: restart failed"
  [ -f "$c/step_$(printf %06d $((st + 5))).h5" ] || bad "SIGTERM: restart wrote no final step"
fi

# (2b) checkpoint.wall_limit: checkpoint and exit 0 after that much wall time
w="$tmp/w"
timeout 60 "$exe" run "$scene" --out "$w" "${common[@]}" --max-steps 100000 \
  --set checkpoint.wall_limit=1; rc=$?
[ "$rc" -eq 0 ] || bad "wall_limit: exit code $rc, expected 0"
ls "$w"/checkpoint_*.h5 >/dev/null 2>&1 || bad "wall_limit: no checkpoint written"

# (3) SIGKILL mid-run: the previous checkpoint is intact
d="$tmp/d"
"$exe" run "$scene" --out "$d" "${common[@]}" --max-steps 100000 --set checkpoint.interval_steps=7 &
pid=$!
sleep 2
kill -KILL "$pid"
wait "$pid" 2>/dev/null
ck=$(ls "$d"/checkpoint_*.h5 2>/dev/null | tail -1)
if [ -z "$ck" ]; then
  bad "SIGKILL: no checkpoint before the kill"
else
  st=$(basename "$ck" .h5); st=$((10#${st#checkpoint_}))
  "$exe" run "$scene" --out "$d" "${common[@]}" --restart latest --max-steps $((st + 3)) \
    --set checkpoint.interval_steps=7 || bad "SIGKILL: restart from latest failed"
fi

# (4) a different scene is refused, nothing written
before=$(cd "$a" && ls -l --time-style=full-iso && md5sum ./*)
msg=$("$exe" run "$scene" --out "$a" "${common[@]}" --restart latest --max-steps 70 \
  --set physics.viscosity_alpha=0.1 2>&1); rc=$?
[ "$rc" -eq 2 ] || bad "different scene: exit code $rc, expected 2"
grep -q "scene hash" <<<"$msg" || bad "different scene: message does not name the scene hash: $msg"
grep -q "checkpoint_00000060.h5" <<<"$msg" || bad "different scene: message does not name the checkpoint: $msg"
after=$(cd "$a" && ls -l --time-style=full-iso && md5sum ./*)
[ "$before" = "$after" ] || bad "different scene: the output folder was changed"

# (5) a truncated checkpoint is refused, naming the file
truncate -s 1000 "$a/checkpoint_00000060.h5"
msg=$("$exe" run "$scene" --out "$a" "${common[@]}" --restart latest --max-steps 70 2>&1); rc=$?
[ "$rc" -ne 0 ] || bad "truncated checkpoint: exit code 0"
grep -q "checkpoint_00000060.h5" <<<"$msg" || bad "truncated checkpoint: message does not name the file: $msg"

# Restarts under MPI (any rank count, bitwise): tests/mpi/restart_dist.sh.

[ $fail -eq 0 ] && echo "ok: restart continues bitwise, SIGTERM/SIGKILL/scene/corruption checks pass"
exit $fail
