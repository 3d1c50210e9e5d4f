#!/usr/bin/env bash
# The Python package's tests: builds it into a virtual environment with maturin, in cargo's dev
# profile so that it reuses `cargo test --workspace`'s build (Cargo.toml says how the features are
# kept equal), and runs pytest against the real gymnasium from PyPI.
#   bash harness/python/test.sh [PYTEST ARGS]    (venv: $HARNESS_PYTHON_VENV, default $TMPDIR/harness-python-venv)
set -euo pipefail
cd "$(dirname "$0")"
venv=${HARNESS_PYTHON_VENV:-${TMPDIR:-/tmp}/harness-python-venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  "maturin==1.9.6" "gymnasium==1.2.2" "numpy<2" "pytest==9.2.0"
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" maturin develop --quiet --profile dev --locked --features python,wgpu,lerobot
"$venv/bin/python" -m pytest -q tests "$@"
