#!/usr/bin/env bash
# Success along a training (#20 item 5): every checkpoint `harness train --keep-every N` kept in
# CKPT/steps/, evaluated on the seven RLBench tasks, 25 trials each, on seeds from --seed 1000
# (the same for every checkpoint; collect's demonstration seeds come from a separate stream), then
# one table with a column per step.
#
#   scripts/learning_curve.sh CKPT OUT [harness binary]
#
# An evaluation already in OUT is skipped, an interrupted one resumed.
set -euo pipefail
ckpt=${1:?usage: scripts/learning_curve.sh CKPT OUT [harness binary]}
out=${2:?usage: scripts/learning_curve.sh CKPT OUT [harness binary]}
harness=${3:-target/release/harness}
[ -d "$ckpt/steps" ] || { echo "error: $ckpt/steps: no kept checkpoints (train with --keep-every N)" >&2; exit 2; }
columns=()
for dir in "$ckpt"/steps/*/; do
  step=$(basename "$dir")
  run="$out/$step"
  if [ -f "$run/summary.json" ]; then
    :
  elif [ -d "$run" ]; then
    "$harness" --resume "$run" >&2
  else
    "$harness" --task rlbench --policy mind --checkpoint "$dir" --trials 25 --seed 1000 \
      --out "$run" >&2
  fi
  columns+=("step$((10#$step))=$run")
done
python3 "$(dirname "$0")/policy_table.py" "${columns[@]}"
