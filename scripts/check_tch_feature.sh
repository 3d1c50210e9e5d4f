#!/usr/bin/env bash
# MinD's `tch` feature (`--device libtorch`: burn's LibTorch backend, PyTorch's CPU kernels) builds
# against PyTorch 2.9.0 and agrees with the CPU: the agreement tests of policy/mind/tests/mind_integration/device.rs
# (every network's output, two AdamW steps, and two trainings from one seed giving the same bits).
#
#   scripts/check_tch_feature.sh [VENV=/tmp/torchenv]
#
# Kept out of .ci/run for time: PyPI's PyTorch 2.9.0 for Linux is the CUDA build (0.9 GB, 6.7 GB
# installed with its NVIDIA libraries, which libtorch_cpu.so links even on a CPU), and the feature
# rebuilds most of the workspace (tch's dependencies change shared crates' features): about 35
# minutes on 2 cores from cold, which would take .ci/run past its 45-minute budget.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${1:-/tmp/torchenv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -c 'import torch; assert torch.__version__.startswith("2.9.0")' 2>/dev/null ||
  "$venv/bin/pip" install --quiet --disable-pip-version-check "torch==2.9.0"
lib=$("$venv/bin/python" -c 'import os, torch; print(os.path.join(os.path.dirname(torch.__file__), "lib"))' 2>/dev/null)
export VIRTUAL_ENV=$venv PATH=$venv/bin:$PATH LIBTORCH_USE_PYTORCH=1 LD_LIBRARY_PATH=$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
cargo test --workspace --locked --features harness/tch --test mind_integration libtorch -- --nocapture
