#!/bin/bash
# One node, one MPI rank per GPU. Copy, edit the #SBATCH lines and the variables below (or
# pass them: sbatch --export=ALL,SCENE=configs/my.toml,OUT=out/my jobs/slurm/run_1node.sbatch),
# and submit from the sph checkout: sbatch jobs/slurm/run_1node.sbatch
# Output: the run's files in $OUT (step_*.h5, series.xdmf, diagnostics.json, ...), the job's log
# in sph-<jobid>.log in the folder you submitted from.
#SBATCH --job-name=sph            # name in squeue
#SBATCH --nodes=1                 # one node
#SBATCH --ntasks-per-node=4       # MPI ranks on it: one per GPU (set to the node's GPU count)
#SBATCH --gpus-per-task=1         # each rank gets its own GPU (sph picks it by node-local rank)
#SBATCH --cpus-per-task=8         # host cores per rank (OpenMP threads of the host work)
#SBATCH --time=01:00:00           # wall-time limit (HH:MM:SS); see run_requeue.sbatch for longer
#SBATCH --output=sph-%j.log       # job log (%j = job id), in the submit folder
# #SBATCH --partition=gpu         # the cluster's GPU partition, if it is not the default
# #SBATCH --account=myproject     # the project to charge, where the cluster asks for one

SPH=${SPH:-./build/sph}                       # the sph executable
SCENE=${SCENE:-configs/dam_break.toml}         # the scene
OUT=${OUT:-out/$(basename "$SCENE" .toml)-$SLURM_JOB_ID}   # output folder (must be new or empty)
SETS=${SETS:-}                                 # scene overrides, e.g. "time.end=2 particles.spacing=0.01"
BACKEND=${BACKEND:-auto}                       # auto (CUDA when the rank sees a GPU), cuda or cpu
SPH_ARGS=${SPH_ARGS:-}                         # more sph run options, e.g. "-q" or "--max-steps 100"

set -u
# Open MPI as root (containers, test machines) refuses to start without these.
if [ "$(id -u)" = 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
sets=(); for kv in $SETS; do sets+=(--set "$kv"); done
[ "$BACKEND" = cpu ] && est_backend=cpu || est_backend=cuda
echo "job $SLURM_JOB_ID on $SLURM_JOB_NODELIST: $SLURM_NTASKS ranks, scene $SCENE, output $OUT"
"$SPH" estimate "$SCENE" "${sets[@]}" --backend "$est_backend" --ranks "$SLURM_NTASKS" || exit 2  # refuses what cannot fit
# srun starts the ranks; Debian's Open MPI needs PMIx (pmi2 and none fail). Since Slurm 22.05
# srun does not inherit --cpus-per-task from the job: pass it.
srun --mpi=pmix --cpus-per-task="${SLURM_CPUS_PER_TASK:-1}" "$SPH" run "$SCENE" "${sets[@]}" --backend "$BACKEND" \
  --out "$OUT" $SPH_ARGS
