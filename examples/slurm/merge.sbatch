#!/bin/bash
# Joins the shards of RUN_DIR into RUN_DIR/merged once the array has finished (submit.sh makes it
# depend on the array with afterok). harness merge refuses shards of different runs and, unless
# --allow-incomplete is added, a run with a planned episode missing.
#SBATCH --job-name=harness-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=harness-merge-%j.out
set -euo pipefail
: "${RUN_DIR:?set RUN_DIR to the folder of the run}"
HARNESS=${HARNESS:-harness}
exec "$HARNESS" merge "$RUN_DIR"/shard-* --out "$RUN_DIR/merged"
