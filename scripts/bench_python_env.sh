#!/usr/bin/env bash
# Python throughput against the CLI's own loop and MuJoCo's Python loop, interleaved, ROUNDS rounds;
# one JSON line per round. The single env, the CLI and MuJoCo run pinned to one core (the anchors'
# protocol), the vector env on two.
#   scripts/bench_python_env.sh PYTHON HARNESS_BIN [ROUNDS]
# PYTHON has the package installed (`pip install ./harness/python`); mujoco is installed into it
# for the anchor if missing, and MuJoCo Menagerie's Panda materialised as ../shared/anchors says.
set -euo pipefail
PY=$1; H=$2; R=${3:-3}
HERE=$(cd "$(dirname "$0")/.." && pwd)
ANCHORS=${ANCHORS:-$HERE/../shared/anchors}
M=${MENAGERIE:-${TMPDIR:-/tmp}/anchors-panda}
[ -f "$M/panda.xml" ] || PATH="$(dirname "$PY"):$PATH" bash "$ANCHORS/get_menagerie_panda.sh" "$M" >/dev/null
"$PY" -c "import mujoco" 2>/dev/null || "$PY" -m pip install -q mujoco pillow
t=$(mktemp -d)
for i in $(seq 1 "$R"); do
  taskset -c 0 "$PY" "$HERE/harness/python/benchmarks/bench_env.py" --only single >"$t/py1.json"
  taskset -c 0,1 "$PY" "$HERE/harness/python/benchmarks/bench_env.py" --only vector --threads 2 >"$t/pyn.json"
  taskset -c 0 "$PY" "$HERE/harness/python/benchmarks/bench_env.py" --only single --cameras none --steps 400 >"$t/py1n.json"
  taskset -c 0,1 "$PY" "$HERE/harness/python/benchmarks/bench_env.py" --only vector --threads 2 --cameras none --steps 800 >"$t/pynn.json"
  taskset -c 0 "$H" bench episode --task pick_and_place --episodes 2 --json 2>/dev/null >"$t/cli.json"
  taskset -c 0 "$PY" "$ANCHORS/bench_mujoco.py" "$M" --gl egl --repeats 3 --sections control \
    --out "$t/mj.json" >/dev/null 2>&1
  "$PY" - "$t" <<'PY'
import json, sys
t = sys.argv[1]
py = json.load(open(f"{t}/py1.json")); pyn = json.load(open(f"{t}/pyn.json"))
cli = json.load(open(f"{t}/cli.json"))
nocam1 = json.load(open(f"{t}/py1n.json")); nocamn = json.load(open(f"{t}/pynn.json"))
mj = json.load(open(f"{t}/mj.json"))
def find(d, key):
    if isinstance(d, dict):
        for k, v in d.items():
            if k == key:
                return v["median"] if isinstance(v, dict) and "median" in v else v
            r = find(v, key)
            if r is not None:
                return r
cli_rate = cli["tasks"][0]["actions_per_second"]
print(json.dumps({
    "python_single_steps_per_s": py["single_env_steps_per_s"],
    "python_vector_steps_per_s": pyn["vector_env_steps_per_s"],
    "vector_env": pyn["vector_env"],
    "cli_actions_per_s": round(cli_rate, 1),
    "mujoco_python_control_steps_per_s_lean": round(find(mj, "control_steps_per_s_lean"), 1),
    "single_over_cli": round(py["single_env_steps_per_s"] / cli_rate, 2),
    "single_over_mujoco": round(py["single_env_steps_per_s"] / find(mj, "control_steps_per_s_lean"), 2),
    "vector_over_single": round(pyn["vector_env_steps_per_s"] / py["single_env_steps_per_s"], 2),
    "no_cameras_single_steps_per_s": nocam1["single_env_steps_per_s"],
    "no_cameras_vector_steps_per_s": nocamn["vector_env_steps_per_s"],
}))
PY
done
