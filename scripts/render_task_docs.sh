#!/usr/bin/env bash
# The renders in docs/tasks/: every task's (and every named variation's) seed-0 episode through
# each of its cameras, in the default look (`--appearance rlbench`). The wiped-board sequence
# (wipe_whiteboard_{start,half,end}.png) comes from the render test instead, which drives the
# expert: `UPDATE_GOLDEN=1 cargo test --workspace --test harness_integration wiped_marks`.
#   scripts/render_task_docs.sh HARNESS_BIN [PYTHON]
set -euo pipefail
H=$1; PY=${2:-python3}
OUT=$(cd "$(dirname "$0")/.." && pwd)/docs/tasks
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
mkdir -p "$OUT"
# One line per render: TASK VARIATION FILE-PREFIX CAMERA...
"$H" list --json | "$PY" -c '
import json, sys
for task in json.load(sys.stdin):
    variations = task.get("variations", [])
    names = [v if isinstance(v, str) else v.get("name") for v in variations] or ["0"]
    for name in names:
        prefix = task["name"] if len(names) == 1 else task["name"] + "_" + name
        print(task["name"], name, prefix, *task["cameras"])
' | while read -r task variation prefix cameras; do
  "$H" render --task "$task" --variation "$variation" --seed 0 --camera all --out "$t/$prefix" >/dev/null
  for camera in $cameras; do
    cp "$t/$prefix/${camera}_rgb.png" "$OUT/${prefix}_${camera}.png"
  done
done
echo "wrote $OUT"
