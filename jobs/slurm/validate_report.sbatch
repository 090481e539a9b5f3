#!/bin/bash
# The report of a job-array suite: evaluates every run in REPORT/runs/ (sph validate --reanalyse)
# and writes report.md, summary.csv, metrics.csv and the plots. validate_submit.sh queues it
# after the array (--dependency=afterany: failed runs are reported, not lost).
#SBATCH --job-name=sph-report     # name in squeue
#SBATCH --ntasks=1                # one process
#SBATCH --cpus-per-task=1         # no simulation: reading CSVs and gnuplot
#SBATCH --time=00:30:00           # ample
#SBATCH --output=sph-report-%j.log

SPH=${SPH:-./build/sph}
SUITE=${SUITE:?SUITE: the suite file of the array}
REPORT=${REPORT:?REPORT: the report folder of the array}
BACKEND=${BACKEND:-}
args=(); [ -n "$BACKEND" ] && args=(--backend "$BACKEND")
exec "$SPH" validate "$SUITE" --out "$REPORT" --reanalyse "${args[@]}"
