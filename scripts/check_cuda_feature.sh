#!/usr/bin/env bash
# MinD's `cuda` feature compiles (burn's CUDA backend; no GPU or CUDA toolkit needed to check it).
# Kept out of .ci/run for time: it re-checks burn and cubecl with the CUDA runtime's features,
# about 10 minutes on CI's 2 cores, which would take .ci/run past its 45-minute budget.
#
# DOCS_RS=1 makes cubecl-llvm's build script skip downloading tracel's LLVM bundle from GitHub
# (CI's network reaches only crates.io, PyPI, Debian and npm); a real `--features cuda` build
# downloads it.
set -euo pipefail
cd "$(dirname "$0")/.."
DOCS_RS=1 cargo check --locked -p mind --features cuda
