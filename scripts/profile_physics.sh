#!/usr/bin/env bash
# Where the time of a physics step goes: perf's CPU samples of `harness bench sim` at the anchor
# setting and of expert episodes on every task, each grouped into rapier's stages and the harness's
# own per-step work by symbol name (self time; inlined functions count toward their caller). Needs
# `perf` (Debian's linux-perf; software cpu-clock sampling, so it runs in VMs without PMU access)
# and a binary with symbols (release builds here keep line tables).
#   scripts/profile_physics.sh HARNESS_BIN [TRIALS] [PYTHON]
set -euo pipefail
H=$(realpath "$1"); TRIALS=${2:-3}; PY=${3:-python3}
HERE=$(cd "$(dirname "$0")" && pwd)
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
profile() { # NAME COMMAND...: records, then prints the grouped table as one JSON line
  local name=$1; shift
  perf record -q -F 4000 -e cpu-clock -o "$t/$name.data" taskset -c 0 "$@" >/dev/null 2>&1
  perf report -i "$t/$name.data" --no-children --sort symbol --stdio 2>/dev/null \
    | "$PY" "$HERE/profile_groups.py" "$name"
}
profile "bench sim (anchor setting)" "$H" bench sim --repeats 3 --seconds 5
tasks=$("$H" list --json | "$PY" -c 'import json,sys; print(" ".join(t["name"] for t in json.load(sys.stdin)))')
for task in $tasks; do
  profile "expert $task" "$H" run --policy expert --task "$task" --trials "$TRIALS" --workers 1 --out "$t/run-$task"
done
