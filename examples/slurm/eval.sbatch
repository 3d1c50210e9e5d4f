#!/bin/bash
# One shard of a harness run per task of a Slurm job array. Submit it with submit.sh (which adds
# the merge job), or by hand:
#   RUN_DIR=/shared/sweep sbatch --array=0-9 --export=ALL eval.sbatch --task all --runs 3
# The harness reads its shard from the array (--shard auto: SLURM_ARRAY_TASK_ID within the
# array's range). A task that is requeued or rerun after a crash, a timeout or a preemption
# finds its own folder and finishes it with --resume: no episode is lost or run twice.
#SBATCH --job-name=harness-eval
#SBATCH --cpus-per-task=2
#SBATCH --requeue
#SBATCH --output=harness-eval-%A_%a.out
set -euo pipefail
: "${RUN_DIR:?set RUN_DIR to a folder on storage that every node sees}"
HARNESS=${HARNESS:-harness}
OUT="$RUN_DIR/shard-$SLURM_ARRAY_TASK_ID"
WORKERS=${SLURM_CPUS_PER_TASK:-1}
if [ -f "$OUT/run.json" ]; then
    echo "shard $SLURM_ARRAY_TASK_ID: resuming $OUT"
    exec "$HARNESS" --resume "$OUT" --workers "$WORKERS"
fi
# SHARDS (set by submit.sh) makes a task of a differently sized array an error, not a wrong shard.
exec "$HARNESS" "$@" --shard auto ${SHARDS:+--shard-count "$SHARDS"} --workers "$WORKERS" --out "$OUT"
