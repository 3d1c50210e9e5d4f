#!/usr/bin/env bash
# The long fuzzing campaign (outside CI): every decoder of outside input, a million mutated or
# random inputs each by default, with the allocation guard and the hang watchdog of the CI test.
# Writes a markdown table row per target to $REPORT and any finding's input to fuzz-findings/.
#
#   scripts/fuzz_campaign.sh                       # all targets, 1,000,000 cases each
#   CASES=100000 TARGETS=urdf,mesh_stl scripts/fuzz_campaign.sh
#   JOBS=2 scripts/fuzz_campaign.sh                # targets two at a time (one process each)
#   FIRST=400000 CASES=600000 TARGETS=merge scripts/fuzz_campaign.sh   # go on where one stopped
set -euo pipefail
cd "$(dirname "$0")/.."
CASES="${CASES:-1000000}"
FIRST="${FIRST:-0}"
SEED="${SEED:-1}"
JOBS="${JOBS:-1}"
REPORT="${REPORT:-fuzz-campaign.md}"
# The dev profile: dependencies optimised as in release, and the project's own crates with debug
# assertions, so that an integer overflow is a finding (a panic) rather than a wrapped number.
cargo build --locked -p fuzz-decoders --bin fuzz-campaign
bin="${CARGO_TARGET_DIR:-target}/debug/fuzz-campaign"
targets="${TARGETS:-$("$bin" --list | awk '{print $1}' | paste -sd, -)}"
echo "| target | reads | cases | accepted / rejected | result | slowest case | peak memory per case | time |" > "$REPORT"
echo "|---|---|---|---|---|---|---|---|" >> "$REPORT"
status=0
echo "$targets" | tr ',' '\n' | xargs -P "$JOBS" -I{} \
  "$bin" --target {} --cases "$CASES" --first-case "$FIRST" --seed "$SEED" --report "$REPORT" || status=$?
echo "results in $REPORT"
exit "$status"
