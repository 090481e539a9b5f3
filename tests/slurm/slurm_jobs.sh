#!/usr/bin/env bash
# The repository's Slurm job scripts (jobs/slurm/) on a real one-node Slurm started here
# (tests/slurm/local_slurm.sh), CPU backend, 2 ranks, dam break at spacing 0.04 m:
#  (1) run_1node.sbatch and run_nodes.sbatch (--nodes=1): the job ends 0 and every step file
#      equals an `mpirun -np 2` run of the same scene bitwise;
#  (2) run_requeue.sbatch with a 1-minute limit and --signal=USR1@55: the ranks are signalled
#      mid-run, checkpoint, the job requeues itself and finishes; every step file (the final one
#      included) equals the uninterrupted run bitwise; the log shows the requeue;
#  (3) scancel of a running job: the last checkpoint restarts (mpirun -np 2 --restart latest)
#      and reaches the uninterrupted run's state bitwise;
#  (4) validate_submit.sh: the suite as a job array + the --reanalyse report job gives the same
#      report (metrics.csv, the summary without times, the met/missed lines) as `sph validate`.
# Slurm holds a requeued job back (Reason=BeginTime, ~2 minutes: AuthInfo's cred_expire); the test
# releases it early with `scontrol update StartTime=now` so that it stays short, but only once the
# clock has left the second of the requeue: see release_requeued below.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:-mpirun}
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=local_slurm.sh
source "$here/local_slurm.sh"
tmp=$(mktemp -d)
# SLURM_TEST_KEEP=1 keeps the folder (job logs, slurmctld/slurmd logs under slurm/log) and prints it.
cleanup() { slurm_stop; if [ -n "${SLURM_TEST_KEEP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi; }
trap cleanup EXIT
trap 'exit 130' INT TERM
fail=0
bad() { echo "FAIL: $*"; fail=1; }
t_start=$(date +%s)
elapsed() { echo "$(( $(date +%s) - t_start )) s"; }
# Every wait gives up at this many seconds in (well inside CTest's TIMEOUT, which kills without
# running the trap), so that Slurm is always stopped.
deadline=${SLURM_TEST_DEADLINE:-720}
late() { [ $(( $(date +%s) - t_start )) -ge "$deadline" ]; }

slurm_start "$tmp/slurm" || { echo "FAIL: could not start Slurm"; exit 1; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
export SPH=$exe BACKEND=cpu SPH_ARGS=-q
scene="$src/configs/dam_break.toml"
base="particles.spacing=0.04 output.interval=0.02"
short="$base time.end=0.1"
sets=(); for kv in $short; do sets+=(--set "$kv"); done
slurmdir="$src/jobs/slurm"
sb=(--ntasks-per-node=2 --cpus-per-task=1)
cd "$tmp" || exit 1

# Every step file present in both folders bitwise equal (h5diff without tolerance); at least $3.
same_steps() {
  local a=$1 b=$2 need=$3 what=$4 n=0 f d
  for f in "$b"/step_*.h5; do
    [ -f "$a/$(basename "$f")" ] || continue
    for d in position velocity density pressure id; do
      h5diff -q "$a/$(basename "$f")" "$f" "/$d" "/$d" >/dev/null ||
        { bad "$what: $(basename "$f") /$d differs"; return 1; }
    done
    n=$((n + 1))
  done
  [ "$n" -ge "$need" ] || { bad "$what: only $n common step files (expected >= $need)"; return 1; }
  echo "ok   $what: $n step files bitwise equal ($(elapsed))"
}
job_state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
wait_job() {  # id, seconds: until the job has left the queue (COMPLETED/FAILED/...)
  local i s
  for i in $(seq 1 $(($2 * 2))); do
    s=$(job_state "$1")
    case "$s" in COMPLETED|FAILED|CANCELLED|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL|"") echo "$s"; return 0;; esac
    late && break
    sleep 0.5
  done
  echo "STILL_$s"
}

# Reference: the uninterrupted 2-rank run; its speed sizes the requeue run below.
t0=$(date +%s.%N)
"$mpiexec" -np 2 "$exe" run "$scene" "${sets[@]}" --backend cpu --out "$tmp/ref" -q || bad "reference mpirun run"
t1=$(date +%s.%N)
ref_steps=$(sed -n 's/.*"step": \([0-9]*\).*/\1/p' "$tmp/ref/diagnostics.json" | tail -n 1)
# The first segment is signalled by the test after its first checkpoint (below); a run of ~15 s at
# this machine's speed leaves it most of the work, and needs few segments (each one costs a
# requeue hold and a restart; the speed during the job may differ from the reference's by 3x
# when other tests run beside it).
rq_steps=$(awk -v n="${ref_steps:-100}" -v a="$t0" -v b="$t1" 'BEGIN { m = int(15 * n / (b - a)); print (m < 300 ? 300 : m) }')
echo "ok   reference: mpirun -np 2, $ref_steps steps in $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }') s; requeue run: $rq_steps steps ($(elapsed))"

# (sbatch --wait polls at growing intervals: a job state poll every second is faster.)
submit_wait() {  # what, sbatch arguments...: the job must end COMPLETED (exit 0)
  local what=$1 id s; shift
  id=$(sbatch --parsable "$@") || { bad "$what: sbatch failed"; return 1; }
  s=$(wait_job "$id" 300)
  [ "$s" = COMPLETED ] || { bad "$what: job $id ended $s: $(cat "sph-$id.log")
$(slurm_job_log "$id")"; return 1; }
}
submit_wait run_1node.sbatch "${sb[@]}" --time=10 \
  --export=ALL,SCENE="$scene",OUT="$tmp/job1",SETS="$base time.end=0.06" "$slurmdir/run_1node.sbatch"
same_steps "$tmp/job1" "$tmp/ref" 4 "run_1node.sbatch (2 ranks) == mpirun -np 2"
submit_wait run_nodes.sbatch "${sb[@]}" --nodes=1 --time=10 \
  --export=ALL,SCENE="$scene",OUT="$tmp/jobn",SETS="$base time.end=0.02" "$slurmdir/run_nodes.sbatch"
same_steps "$tmp/jobn" "$tmp/ref" 2 "run_nodes.sbatch (--nodes=1, 2 ranks) == mpirun -np 2"

# (2) time limit mid-run: signalled 5-35 s into each 1-minute segment, requeued, continued with
# --restart latest, until --max-steps (time.end is out of reach). The first segment is sent the
# same signal by the test as soon as it has written its first checkpoint (scancel --signal=USR1,
# to the job's steps, as the time limit's warning is sent): the run is sized from the reference's
# speed, and when the machine is loaded while the reference runs but not during the job (ctest
# runs tests beside each other), the job could finish before Slurm's signal came, and never
# requeue. Later segments get Slurm's own signal.
rq_sets="$base time.end=100"
"$mpiexec" -np 2 "$exe" run "$scene" $(printf -- '--set %s ' $rq_sets) --backend cpu --max-steps "$rq_steps" \
  --out "$tmp/ref_rq" -q || bad "requeue reference mpirun run"
ref_last=$(ls "$tmp"/ref_rq/step_*.h5 | tail -n 1)
id=$(sbatch --parsable "${sb[@]}" --time=1 --signal=USR1@55 --output="$tmp/requeue.log" \
  --export=ALL,SCENE="$scene",OUT="$tmp/rq",SETS="$rq_sets",CKPT_STEPS=50,SPH_ARGS="-q --max-steps $rq_steps" \
  "$slurmdir/run_requeue.sbatch")
# The requeue's kill makes slurmd revoke the job's credentials as of that second (time_t), and it
# refuses a launch whose credential is not newer ("Job N already killed, do not launch batch job";
# slurmctld: "Killing non-startable batch JobId=N: Job credential revoked", the job ends FAILED
# without running the script). Slurm's own hold avoids that; a release within the second of the
# requeue let the scheduler relaunch in that same second, now and then. So: release only once the
# clock has passed the second in which the job was first seen held (the kill came before that).
held_at=""
signalled=""
signal_first_segment() {
  [ -z "$signalled" ] && ls "$tmp"/rq/checkpoint_*.h5 >/dev/null 2>&1 || return 0
  [ "$(scontrol show job "$id" | grep -o 'Restarts=[0-9]*' | cut -d= -f2)" = 0 ] || { signalled=1; return 0; }
  scancel --signal=USR1 "$id" && echo "     job $id sent SIGUSR1 after its first checkpoint ($(elapsed))"
  signalled=1
}
release_requeued() {
  if [ -z "$held_at" ]; then held_at=$(date +%s); fi
  [ "$(date +%s)" -gt "$held_at" ] || return 0
  scontrol update JobId="$id" StartTime=now && echo "     requeued job $id released (was held for BeginTime)"
  held_at=""
}
for i in $(seq 1 800); do
  s=$(job_state "$id")
  [ "$s" = RUNNING ] && signal_first_segment
  if [ "$s" = PENDING ] && scontrol show job "$id" | grep -q 'Reason=BeginTime'; then
    release_requeued
  fi
  case "$s" in COMPLETED|FAILED|CANCELLED|TIMEOUT|"") break;; esac
  late && { bad "requeue: past the test's deadline ($deadline s), job $id $s"; break; }
  sleep 0.5
done
restarts=$(scontrol show job "$id" | grep -o 'Restarts=[0-9]*' | cut -d= -f2)
[ "$s" = COMPLETED ] ||
  bad "run_requeue.sbatch: job ended $s: $(cat "$tmp/requeue.log")
$(slurm_job_log "$id")"
[ "${restarts:-0}" -ge 1 ] || bad "run_requeue.sbatch: the job was never requeued (Restarts=$restarts); the run ended before the signal"
grep -q "requeueing job $id" "$tmp/requeue.log" || bad "requeue: the log does not show the requeue"
grep -q "received SIGUSR1" "$tmp/rq/diagnostics.json" && bad "requeue: the last segment did not complete"
grep -q '"outcome": "completed"' "$tmp/rq/diagnostics.json" || bad "requeue: diagnostics.json outcome is not completed"
[ -f "$tmp/rq/$(basename "$ref_last")" ] || bad "requeue: the final step $(basename "$ref_last") is missing"
same_steps "$tmp/rq" "$tmp/ref_rq" "$(ls "$tmp"/ref_rq/step_*.h5 | wc -l)" \
  "run_requeue.sbatch: signalled, requeued $restarts time(s), finished == uninterrupted"
grep -E "segment|requeue|continuing" "$tmp/requeue.log" | sed 's/^/     log: /'

# (3) scancel of a running job: its last checkpoint restarts and reaches the same state.
id=$(sbatch --parsable "${sb[@]}" --time=10 --output="$tmp/cancel.log" \
  --export=ALL,SCENE="$scene",OUT="$tmp/cx",SETS="$base time.end=100",CKPT_STEPS=20 "$slurmdir/run_requeue.sbatch")
for i in $(seq 1 120); do
  [ "$(ls "$tmp"/cx/checkpoint_*.h5 2>/dev/null | wc -l)" -ge 2 ] && break
  sleep 0.5
done
scancel "$id"
s=$(wait_job "$id" 60)
[ "$s" = CANCELLED ] || bad "scancel: job state $s"
grep -q "requeueing" "$tmp/cancel.log" && bad "scancel: the cancelled job requeued itself"
ck=$(ls "$tmp"/cx/checkpoint_*.h5 2>/dev/null | tail -n 1)
if [ -z "$ck" ]; then
  bad "scancel: no checkpoint left"
else
  st=$(basename "$ck" .h5); st=$((10#${st#checkpoint_}))
  to=$((st + 10))
  "$mpiexec" -np 2 "$exe" run "$scene" --set time.end=100 $(printf -- '--set %s ' $base) --backend cpu \
    --out "$tmp/cx" --restart latest --max-steps "$to" -q || bad "scancel: restart from $(basename "$ck") failed"
  "$mpiexec" -np 2 "$exe" run "$scene" --set time.end=100 $(printf -- '--set %s ' $base) --backend cpu \
    --out "$tmp/cx_ref" --max-steps "$to" -q || bad "scancel: uninterrupted run to step $to failed"
  f=$(printf 'step_%06d.h5' "$to")
  [ -f "$tmp/cx/$f" ] || bad "scancel: the restart wrote no $f"
  same_steps "$tmp/cx" "$tmp/cx_ref" 2 "scancel at step >= $st: restart from $(basename "$ck") to step $to == uninterrupted"
fi

# (4) the validation suite as a job array, assembled by the report job.
suite="$src/configs/validation/suite_ci.toml"
"$exe" validate "$suite" --out "$tmp/v_direct" >"$tmp/v_direct.log" 2>&1
[ $? -eq 3 ] || bad "sph validate (direct): expected exit 3 (guard_trip fails on purpose)"
out=$(bash "$slurmdir/validate_submit.sh" "$suite" "$tmp/v_array" --cpus-per-task=1 --time=10) ||
  bad "validate_submit.sh failed: $out"
echo "     $out"
ids=$(grep -o '[0-9]\+' <<<"$out" | sed -n '1p;3p')
for j in $ids; do
  for i in $(seq 1 300); do [ -z "$(squeue -h -j "$j" 2>/dev/null)" ] && break; late && break; sleep 1; done
done
n=$("$exe" validate "$suite" --count-runs)
[ "$(ls "$tmp"/v_array/runs/*.status 2>/dev/null | wc -l)" -eq "$n" ] || bad "job array: not $n runs in runs/"
[ -f "$tmp/v_array/report.md" ] || bad "job array: no report.md ($(cat sph-report-*.log 2>/dev/null))"
cmp -s "$tmp/v_direct/metrics.csv" "$tmp/v_array/metrics.csv" || bad "job array: metrics.csv differs from the direct run's"
notimes() { cut -d, -f1-8,12- "$1"; }
[ "$(notimes "$tmp/v_direct/summary.csv")" = "$(notimes "$tmp/v_array/summary.csv")" ] ||
  bad "job array: summary.csv (without times) differs"
verdicts() { grep -E '\*\*(met|missed)\*\*|no result' "$1" | sed 's/([0-9.]* s)//'; }
[ "$(verdicts "$tmp/v_direct/report.md")" = "$(verdicts "$tmp/v_array/report.md")" ] ||
  bad "job array: report.md targets differ"
[ -n "$(verdicts "$tmp/v_array/report.md")" ] || bad "job array: report.md has no target lines"
[ $fail -eq 0 ] && echo "ok   job array of $n runs + --reanalyse == sph validate: metrics, summary, targets ($(elapsed))"

[ $fail -eq 0 ] && echo "ok: Slurm job scripts (1 node, nodes, requeue, scancel, job array) in $(elapsed)"
exit $fail
