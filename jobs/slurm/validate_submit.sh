#!/bin/bash
# Submits a validation suite as a job array (one run per task) and its report job after it.
# Usage (from the sph checkout): bash jobs/slurm/validate_submit.sh SUITE REPORT [sbatch options]
#   e.g. bash jobs/slurm/validate_submit.sh configs/validation/suite_gpu.toml out/validate --partition=gpu
# Prints the two job ids. The report is REPORT/report.md once the second job ends.
set -euo pipefail
suite=${1:?usage: validate_submit.sh SUITE REPORT [sbatch options]}
report=${2:?usage: validate_submit.sh SUITE REPORT [sbatch options]}
shift 2
here=$(cd "$(dirname "$0")" && pwd)
SPH=${SPH:-./build/sph}
n=$("$SPH" validate "$suite" --count-runs)
[ "$n" -gt 0 ] || { echo "validate_submit: $suite has no runs"; exit 2; }
export SPH SUITE=$suite REPORT=$report
array=$(sbatch --parsable --array=0-$((n - 1)) --export=ALL "$@" "$here/validate_array.sbatch")
report_job=$(sbatch --parsable --dependency=afterany:"$array" --export=ALL "$@" "$here/validate_report.sbatch")
echo "array $array ($n runs), report job $report_job -> $report/report.md"
