#!/usr/bin/env bash
# Can a recipe fit a handful of demonstrations? (#20) Trains the action-only model (Table 3 row A)
# on 3 close_box demonstrations, without augmentation or EMA, keeping a checkpoint every 1,000
# steps, and prints each checkpoint's keyframe error on those same demonstrations beside the error
# of staying put. A recipe that cannot bring the training error well under staying put on 188
# samples will not generalise from 33,000: check this before a long training.
#
#   scripts/overfit_check.sh OUT [harness binary] [extra train options...]
#
# About 8 minutes on 2 cores for the default 4,000 steps (STEPS=... to change it).
set -euo pipefail
out=${1:?usage: scripts/overfit_check.sh OUT [harness binary] [train options...]}
harness=${2:-target/debug/harness}
shift $(($# >= 2 ? 2 : 1))
[ -x "$harness" ] || { echo "error: $harness is not built (cargo build -p harness)" >&2; exit 2; }
steps=${STEPS:-4000}
if ! [ -f "$out/data/manifest.json" ]; then
  "$harness" collect --task close_box --episodes 3 --seed 5 --cameras front --out "$out/data" >&2
fi
"$harness" train --data "$out/data" --out "$out/model" --ablation action-only --steps "$steps" \
  --lr 1e-3 --warmup 200 --autoencoder-steps 30 --latent-variants 1 --shift 0 --ema-decay 0 \
  --checkpoint-every 1000 --keep-every 1000 "$@" >"$out/train.log" 2>&1
for dir in "$out"/model/steps/*/; do
  echo "step $((10#$(basename "$dir"))): $("$harness" checkpoint "$dir" --keyframe-error "$out/data" | tail -1)"
done
