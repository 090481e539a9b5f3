#!/bin/bash
# A run longer than the time limit: Slurm sends SIGUSR1 to every rank --signal's seconds before
# the limit; sph then checkpoints in the same step on every rank, writes diagnostics.json with
# outcome "stopped" and exits 0; this script sees that and requeues the job (scontrol requeue);
# the requeued job (same id, same $OUT) continues with --restart latest, and so on until the
# scene's time.end. The result is bitwise the run an unlimited job would have made.
# Submit from the sph checkout: sbatch jobs/slurm/run_requeue.sbatch (variables as in
# run_1node.sbatch; OUT must be fixed, not per job: the default uses the job id, which a requeue
# keeps). The log of every segment goes to the same sph-<jobid>.log (--open-mode=append).
#SBATCH --job-name=sph-long       # name in squeue
#SBATCH --nodes=1                 # nodes
#SBATCH --ntasks-per-node=4       # MPI ranks per node: one per GPU
#SBATCH --gpus-per-task=1         # each rank its own GPU
#SBATCH --cpus-per-task=8         # host cores per rank
#SBATCH --time=04:00:00           # the limit of ONE segment (the queue's maximum, usually)
#SBATCH --signal=USR1@300         # SIGUSR1 to the ranks 300 s before the limit: time for one step
#                                 # and a checkpoint (Slurm may send it up to 60 s earlier)
#SBATCH --requeue                 # the job may be requeued (scontrol requeue below)
#SBATCH --open-mode=append        # a requeued segment appends to the log instead of truncating it
#SBATCH --output=sph-%j.log       # job log (%j = job id, the same for every segment)
# #SBATCH --partition=gpu         # the cluster's GPU partition, if it is not the default

SPH=${SPH:-./build/sph}                       # the sph executable
SCENE=${SCENE:-configs/dam_break.toml}         # the scene
OUT=${OUT:-out/$(basename "$SCENE" .toml)-$SLURM_JOB_ID}   # output folder, kept across segments
SETS=${SETS:-}                                 # scene overrides, e.g. "time.end=20"
BACKEND=${BACKEND:-auto}                       # auto, cuda or cpu
SPH_ARGS=${SPH_ARGS:-}                         # more sph run options, e.g. "-q"
CKPT_STEPS=${CKPT_STEPS:-1000}                 # also checkpoint every this many steps (crashes, node loss)
MAX_REQUEUES=${MAX_REQUEUES:-20}               # give up after this many segments

set -u
if [ "$(id -u)" = 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
sets=(--set "checkpoint.interval_steps=$CKPT_STEPS"); for kv in $SETS; do sets+=(--set "$kv"); done
segment=${SLURM_RESTART_COUNT:-0}
echo "job $SLURM_JOB_ID segment $segment on $SLURM_JOB_NODELIST at $(date '+%F %T'): $SLURM_NTASKS ranks, output $OUT"

# A checkpoint in $OUT: continue from the newest; none: a new run (--overwrite clears what a
# segment that died before its first checkpoint left).
if ls "$OUT"/checkpoint_*.h5 >/dev/null 2>&1; then
  start=(--restart latest)
  echo "segment $segment: continuing from $(ls "$OUT"/checkpoint_*.h5 | tail -n 1)"
else
  start=(--overwrite)
fi
mkdir -p "$OUT"
marker=$(mktemp "${TMPDIR:-/tmp}/sph-segment.XXXXXX")  # diagnostics.json newer than this is ours
srun --mpi=pmix --cpus-per-task="${SLURM_CPUS_PER_TASK:-1}" "$SPH" run "$SCENE" "${sets[@]}" \
  --backend "$BACKEND" --out "$OUT" "${start[@]}" $SPH_ARGS
rc=$?
diag="$OUT/diagnostics.json"
if [ "$rc" -eq 0 ] && [ "$diag" -nt "$marker" ] && grep -q '"outcome": "stopped"' "$diag"; then
  rm -f "$marker"
  # SIGUSR1 is the time limit's signal (--signal above); a SIGTERM is scancel's: no requeue.
  if grep -q '"message": "received SIGTERM' "$diag"; then
    echo "segment $segment: stopped by SIGTERM (scancel?): not requeued; continue with --restart latest"
    exit 0
  fi
  if [ "$segment" -ge "$MAX_REQUEUES" ]; then
    echo "segment $segment: stopped, but MAX_REQUEUES=$MAX_REQUEUES reached: not requeued"
    exit 1
  fi
  echo "segment $segment: stopped before the time limit ($(grep -o '"message": "[^"]*"' "$diag")); requeueing job $SLURM_JOB_ID"
  scontrol requeue "$SLURM_JOB_ID"
  sleep 60  # the requeue ends this segment; do not let the script exit first (that ends the job)
  exit 0
fi
rm -f "$marker"
echo "segment $segment: sph run exited $rc at $(date '+%F %T')$([ -f "$diag" ] && echo ", $(grep -o '"outcome": "[^"]*"' "$diag")")"
exit "$rc"
