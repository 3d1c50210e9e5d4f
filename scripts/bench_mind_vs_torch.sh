#!/usr/bin/env bash
# MinD's networks in burn (the harness) and in PyTorch, one after the other on the same threads:
# the burn/PyTorch time ratio per network, for inference and for a training step.
#
#   scripts/bench_mind_vs_torch.sh [PRESET=tiny] [THREADS=2] [CALLS=10] [DEVICE=cpu]
#
# DEVICE is the harness's --device: cpu (burn flex) or libtorch (burn's LibTorch backend, a build
# with --features tch: PyTorch's kernels under burn's autodiff, so the ratio is burn's overhead).
# Needs a release build (cargo build --release -p harness) and PyTorch in $TORCH_PYTHON
# (default /tmp/torchenv/bin/python: python3 -m venv /tmp/torchenv && /tmp/torchenv/bin/pip install torch numpy).
set -euo pipefail
preset=${1:-tiny}
threads=${2:-2}
calls=${3:-10}
device=${4:-cpu}
root=$(cd "$(dirname "$0")/.." && pwd)
python=${TORCH_PYTHON:-/tmp/torchenv/bin/python}
harness=${HARNESS_BIN:-$root/target/release/harness}
report=$(mktemp --suffix=.json)
trap 'rm -f "$report"' EXIT
# burn's flex backend runs on rayon's pool; PyTorch (and burn's LibTorch) on its intra-op pool:
# both get $threads.
RAYON_NUM_THREADS=$threads OMP_NUM_THREADS=$threads "$harness" bench policy --networks --json \
  --config "$preset" --calls "$calls" --device "$device" > "$report"
OMP_NUM_THREADS=$threads "$python" "$root/scripts/bench_mind_torch.py" --report "$report" --threads "$threads"
