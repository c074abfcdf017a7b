#!/bin/bash
# Slurm job array: one nbvgrasp experiment shard per array task (deploy/README.md).
#
#   sbatch --array=1-20 deploy/slurm_experiment.sh                      # Table 2 in 20 shards
#   SPEC=benchmarks/paper_table3.yaml sbatch --array=1-20 deploy/slurm_experiment.sh
#
# Task k of N runs `--shard k/N`: every trial whose index % N == k-1. All tasks write into the same
# shared folder, each into its own file (<experiment>.shard-k-of-N.jsonl), so no two tasks ever
# append to one file. A requeued or rerun task resumes: finished trials are skipped, a torn last line
# (the task was killed mid-write) is repaired and that trial reruns.
#SBATCH --job-name=nbvgrasp-experiment
#SBATCH --array=1-20
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=08:00:00
#SBATCH --requeue
#SBATCH --signal=TERM@120
#SBATCH --output=nbvgrasp-%A_%a.log
set -euo pipefail

SPEC=${SPEC:-benchmarks/paper_table2.yaml}   # experiment spec, relative to the submit directory
OUT=${OUT:-shared/results}                   # a folder every node sees (NFS, Lustre, ...)
NBVGRASP=${NBVGRASP:-nbvgrasp}               # the executable (e.g. build/cli/nbvgrasp)
# N must be the same for every task: the array size. Override with NUM_SHARDS when the array is
# not 1-N (e.g. --array=1-20%5 still has N = 20).
NUM_SHARDS=${NUM_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?run this with sbatch --array=1-N, or set NUM_SHARDS}}
TASK=${SLURM_ARRAY_TASK_ID:?run this as a Slurm array task (sbatch --array=1-N)}
if (( TASK < 1 || TASK > NUM_SHARDS )); then
  echo "slurm_experiment.sh: array task $TASK is outside 1-$NUM_SHARDS; use --array=1-N" >&2
  exit 2
fi

cd "${SLURM_SUBMIT_DIR:-.}"
# --json: no progress bar in the log, one summary line at the end. --signal=TERM@120 above lets the
# run finish its trial in flight before the time limit; a SIGKILL later only costs that trial.
exec "$NBVGRASP" --json experiment --config "$SPEC" --out "$OUT" \
  --shard "$TASK/$NUM_SHARDS" --jobs "${SLURM_CPUS_PER_TASK:-1}"
