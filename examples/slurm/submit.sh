#!/bin/bash
# Submits a sharded harness run to Slurm: a job array of SHARDS tasks (eval.sbatch), then a merge
# job that starts when every task has succeeded. The arguments are the run's options.
#   SHARDS=10 RUN_DIR=/shared/sweep examples/slurm/submit.sh --task all --runs 3
# CPUS_PER_SHARD (default 2) is each task's --cpus-per-task and so its harness --workers.
# Prints the two job IDs. If a task fails (a crash, a lost node, a time limit), the merge job waits
# forever (DependencyNeverSatisfied): scancel it and run this again with the same arguments; the
# finished shards have nothing left to do and the others resume where they stopped.
set -euo pipefail
: "${RUN_DIR:?set RUN_DIR to a folder on storage that every node sees}"
SHARDS=${SHARDS:-4}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$RUN_DIR"
export SHARDS
ARRAY=$(sbatch --parsable --array="0-$((SHARDS - 1))" --cpus-per-task="${CPUS_PER_SHARD:-2}" \
    --chdir="$RUN_DIR" --export=ALL \
    "$HERE/eval.sbatch" "$@")
MERGE=$(sbatch --parsable --dependency="afterok:$ARRAY" --chdir="$RUN_DIR" --export=ALL \
    "$HERE/merge.sbatch")
echo "array job $ARRAY ($SHARDS shards), merge job $MERGE"
