#!/usr/bin/env bash
# The long training of #20 (item 4) as a resumable campaign, outside CI: MinD's `ee_pose` model on
# the seven RLBench tasks and its action-only ablation with the same budget, with the evaluation
# checkpoints kept along the way for learning curves (scripts/learning_curve.sh).
#
#   scripts/train_long.sh ROOT [harness binary]
#
# Run it again (after a kill, or in a later session) and it continues where it stopped: data
# collection skips a finished dataset, and each training resumes from its last checkpoint (every
# 250 steps), reading its latent cache instead of encoding again. ROOT must not be inside the
# repository: the resumable state is large (latents, optimizer, raw weights) and is not shipped.
# It keeps both cores busy. Run nothing timed beside it: on these 2-core machines even
# `chrt --idle 0` left it about half the CPU next to a cargo build.
set -euo pipefail
root=${1:?usage: scripts/train_long.sh ROOT [harness binary]}
harness=${2:-target/release/harness}
[ -x "$harness" ] || { echo "error: $harness is not built (cargo build --release -p harness)" >&2; exit 2; }
mkdir -p "$root"
log="$root/campaign.log"
say() { echo "$(date -u +%FT%TZ) $*" | tee -a "$log"; }

steps=${STEPS:-20000}
data="$root/data/rlbench"
if ! [ -f "$data/.complete" ]; then
  say "collecting 100 demonstrations per RLBench task into $data"
  rm -rf "$data"
  "$harness" collect --task rlbench --episodes 100 --out "$data" >>"$log" 2>&1
  touch "$data/.complete"
fi

# train NAME ARGS...: one model, resumed if it has a checkpoint.
train() {
  local name=$1; shift
  local out="$root/ckpt/$name/ee_pose"
  local resume=()
  [ -f "$out/train_state.json" ] && resume=(--resume)
  if [ -f "$out/.complete" ]; then
    say "$name: done ($out)"
    return
  fi
  say "$name: training to $steps steps ${resume[*]:-(fresh)}"
  "$harness" train --data "$data" --config tiny --out "$out" --steps "$steps" --batch 16 \
    --lr 3e-4 --warmup 500 --checkpoint-every 250 --keep-every 2000 "$@" "${resume[@]}" \
    >>"$log" 2>&1
  touch "$out/.complete"
  say "$name: finished"
}

# The action pathway first: it is what succeeds or fails, and it is cheap without the video
# pathway. Then the full model, its video loss on every 4th step (README: --video-every).
train action-only --ablation action-only
train mind --latent-variants 2 --video-every 4
