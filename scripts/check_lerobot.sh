#!/usr/bin/env bash
# LeRobot's own evaluation on the harness: `lerobot-eval --env.type=harness` with a randomly
# initialised ACT policy (no download from the Hugging Face Hub), 2 episodes of close_box.
# Not in .ci/run: LeRobot needs PyTorch (PyPI's CUDA build, 6.7 GB with its NVIDIA libraries).
#   scripts/check_lerobot.sh [VENV]    (default /tmp/lerobot-venv; reused if it exists)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
VENV=${1:-/tmp/lerobot-venv}
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/pip" install -q "lerobot==0.4.4" "torch==2.9.0" "maturin==1.9.6"
(cd "$ROOT/harness/python" && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" maturin develop --quiet --profile dev --locked)
POLICY=$(mktemp -d)
OUT=$(mktemp -d)
"$VENV/bin/python" - "$POLICY" <<'PY'
import sys
import lerobot_env_harness
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.factory import make_policy, make_pre_post_processors
env = lerobot_env_harness.HarnessEnvConfig(task="CloseBox-v0", image_size=64)
policy = make_policy(ACTConfig(pretrained_backbone_weights=None, device="cpu"), env_cfg=env)
policy.save_pretrained(sys.argv[1])
for processor in make_pre_post_processors(policy.config, dataset_stats=None):
    processor.save_pretrained(sys.argv[1])
PY
"$VENV/bin/python" -m lerobot_env_harness.eval --env.type=harness --env.task=CloseBox-v0 \
  --env.image_size=64 --policy.path="$POLICY" --policy.device=cpu --eval.n_episodes=2 \
  --eval.batch_size=2 --output_dir="$OUT/eval" 2>&1 | grep -A1 "Overall Aggregated Metrics"
ls "$OUT/eval/videos/harness_0"
