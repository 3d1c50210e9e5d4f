#!/usr/bin/env bash
# The LeRobot round trip with LeRobot's own tools: collect expert demonstrations, export them as a
# LeRobot v3.0 dataset, load it with LeRobotDataset (one DataLoader batch), train ACT on it with
# `lerobot-train`, and evaluate the trained policy back in the harness with `lerobot-eval`
# (`--env.type=harness`). A smoke test of the pipeline, not of ACT: the default is 20 training
# steps on CPU. Not in .ci/run: LeRobot needs PyTorch (PyPI's CUDA build, 6.7 GB with its NVIDIA
# libraries).
#   scripts/lerobot_round_trip.sh [WORK_DIR] [EPISODES] [STEPS]   (venv: $LEROBOT_VENV, default /tmp/lerobot-venv)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=${1:-$(mktemp -d)}
EPISODES=${2:-2}
STEPS=${3:-20}
VENV=${LEROBOT_VENV:-/tmp/lerobot-venv}
# `harness export` needs the `lerobot` feature: the debug binary `cargo test --workspace` builds has it.
HARNESS=${HARNESS_BIN:-$ROOT/target/debug/harness}
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/pip" install -q "lerobot==0.4.4" "torch==2.9.0" "maturin==1.9.6"
(cd "$ROOT/harness/python" && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" maturin develop --quiet --profile dev --locked)
mkdir -p "$WORK" && cd "$WORK"
rm -rf demos close_box act eval
set -x
"$HARNESS" collect --task close_box --episodes "$EPISODES" --action-mode ee_delta --out demos
"$HARNESS" export demos --format lerobot --out close_box
"$VENV/bin/python" - close_box <<'PY'
import sys, torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset("local/close_box", root=sys.argv[1], video_backend="pyav")
batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=8, shuffle=True)))
print(f"LeRobotDataset: {ds.num_episodes} episodes, {len(ds)} frames at {ds.fps} fps;",
      {k: tuple(v.shape) for k, v in batch.items() if hasattr(v, "shape")})
PY
"$VENV/bin/lerobot-train" --dataset.repo_id=local/close_box --dataset.root=close_box \
  --dataset.video_backend=pyav --policy.type=act --policy.device=cpu --policy.push_to_hub=false \
  --policy.pretrained_backbone_weights=null --output_dir=act --steps="$STEPS" --batch_size=4 \
  --save_freq="$STEPS" --log_freq=5 --num_workers=0 --wandb.enable=false
"$VENV/bin/python" -m lerobot_env_harness.eval --env.type=harness --env.task=CloseBox-v0 \
  --env.action_mode=ee_delta --policy.path=act/checkpoints/last/pretrained_model \
  --policy.device=cpu --eval.n_episodes=2 --eval.batch_size=2 --output_dir=eval 2>&1 \
  | grep -A1 "Overall Aggregated Metrics"
