#!/usr/bin/env bash
# The renders in docs/appearance/: every task's seed-0 episode through the front and wrist cameras,
# before (`--appearance legacy`) and after (`--appearance rlbench`, the default), and one montage
# per camera with a task per row (before | after); and close_box's front view under each visual
# perturbation factor at level 1 (seed 0), in a grid. The montages need Python with Pillow.
#   scripts/render_appearance_docs.sh HARNESS_BIN [PYTHON]
set -euo pipefail
H=$1; PY=${2:-python3}
HERE=$(cd "$(dirname "$0")/.." && pwd)
OUT=$HERE/docs/appearance
t=$(mktemp -d)
mkdir -p "$OUT/before" "$OUT/after"
tasks=$("$H" list --json | "$PY" -c 'import json,sys; print(" ".join(t["name"] for t in json.load(sys.stdin)))')
for task in $tasks; do
  for look in legacy rlbench; do
    dir=$([ "$look" = legacy ] && echo before || echo after)
    for camera in front wrist; do
      "$H" render --task "$task" --camera "$camera" --appearance "$look" --out "$t/$task-$look" >/dev/null
      cp "$t/$task-$look/${camera}_rgb.png" "$OUT/$dir/${task}_${camera}.png"
    done
  done
done
factors="none table_color table_texture object_color background_color light_direction light_intensity light_color camera_pose distractors"
mkdir -p "$OUT/perturbed"
for factor in $factors; do
  "$H" render --task close_box --camera front --perturb "$factor" --out "$t/p-$factor" >/dev/null
  cp "$t/p-$factor/front_rgb.png" "$OUT/perturbed/close_box_front_$factor.png"
done
"$PY" - "$OUT" $factors <<'PY'
import sys
from PIL import Image
out, factors = sys.argv[1], sys.argv[2:]
grid = Image.new("RGB", (5 * 132, 2 * 132), "white")
for i, factor in enumerate(factors):
    grid.paste(Image.open(f"{out}/perturbed/close_box_front_{factor}.png").convert("RGB"), ((i % 5) * 132, (i // 5) * 132))
grid.save(f"{out}/perturbations_close_box_front.png")
PY
"$PY" - "$OUT" $tasks <<'PY'
import sys
from PIL import Image
out, tasks = sys.argv[1], sys.argv[2:]
for camera in ("front", "wrist"):
    grid = Image.new("RGB", (2 * 128 + 8, len(tasks) * 132), "white")
    for row, task in enumerate(tasks):
        for col, look in enumerate(("before", "after")):
            grid.paste(Image.open(f"{out}/{look}/{task}_{camera}.png").convert("RGB"), (col * 136, row * 132))
    grid.save(f"{out}/before_after_{camera}.png")
PY
rm -rf "$t"
echo "wrote $OUT"
