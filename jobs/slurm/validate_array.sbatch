#!/bin/bash
# One run of a validation suite per array task: task K runs `sph validate SUITE --only-run K`
# into the shared report folder's runs/. Submit it with validate_submit.sh, which sizes the array
# from the suite and queues the report job (validate_report.sbatch) after it; or by hand:
#   n=$(./build/sph validate SUITE --count-runs)
#   sbatch --array=0-$((n - 1)) --export=ALL,SUITE=SUITE,REPORT=DIR jobs/slurm/validate_array.sbatch
#SBATCH --job-name=sph-validate   # name in squeue
#SBATCH --array=0-9               # task ids = run indices (validate_submit.sh sets the range)
#SBATCH --ntasks=1                # one process per run (sph validate runs sph run as a child)
#SBATCH --gpus-per-task=1         # one GPU per run (each task is independent)
#SBATCH --cpus-per-task=4         # host cores per run
#SBATCH --time=02:00:00           # the longest single run of the suite
#SBATCH --output=sph-validate-%A_%a.log  # %A = array job id, %a = task id
# #SBATCH --partition=gpu         # the cluster's GPU partition, if it is not the default

SPH=${SPH:-./build/sph}                                  # the sph executable
SUITE=${SUITE:-configs/validation/suite_gpu.toml}        # the suite file
REPORT=${REPORT:-out/validate-${SLURM_ARRAY_JOB_ID}}     # report folder shared by the tasks
BACKEND=${BACKEND:-}                                     # empty: the suite's backend

set -u
if [ "$(id -u)" = 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
args=(); [ -n "$BACKEND" ] && args=(--backend "$BACKEND")
echo "task $SLURM_ARRAY_TASK_ID of array $SLURM_ARRAY_JOB_ID: $SUITE into $REPORT"
# Exit 3 when the run failed (a guard, a crash, the suite's timeout): the report says which.
exec "$SPH" validate "$SUITE" --out "$REPORT" --only-run "$SLURM_ARRAY_TASK_ID" "${args[@]}"
