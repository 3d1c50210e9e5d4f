"""The units that took longest in a `cargo build --timings` report, and the CPU time by group.

    python3 scripts/timings_top.py target/cargo-timings/cargo-timing.html [N]
"""
import json
import re
import sys

WORKSPACE = {"harness", "harness-python", "tasks", "policy", "mind", "robots", "results",
             "lerobot-format", "risk", "e2e", "fuzz-decoders"}
GROUPS = [
    ("burn's wgpu backend, cubecl, turso (feature wgpu)",
     r"^(cubecl|cubek|burn-cubecl|burn-wgpu|burn-fusion|pliron|turso)"),
    ("LeRobot datasets: parquet, arrow, rav1e, rav1d, muxide (feature lerobot)",
     r"^(parquet|arrow|rav1e|rav1d|muxide)"),
    ("burn: flex and the framework", r"^burn"),
    ("wgpu and naga (the renderer)", r"^(wgpu|naga)"),
    ("rapier, parry, nalgebra", r"^(rapier|parry|nalgebra|simba)"),
]


def main():
    html = open(sys.argv[1]).read()
    top = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    units = json.loads(re.search(r"const UNIT_DATA = (\[.*?\]);\n", html, re.S).group(1))
    total = sum(u["duration"] for u in units)
    print(f"{len(units)} units, {total / 60:.1f} CPU-minutes; the longest:")
    for u in sorted(units, key=lambda u: -u["duration"])[:top]:
        print(f"  {u['duration']:6.1f} s  {u['name']} {u['target'].strip()}")
    print("CPU-minutes by group:")
    left = {i: u for i, u in enumerate(units)}
    ours = [i for i, u in left.items() if u["name"] in WORKSPACE]
    print(f"  {sum(left[i]['duration'] for i in ours) / 60:5.1f}  the workspace's own crates, tests and binaries")
    for i in ours:
        del left[i]
    for name, pattern in GROUPS:
        hits = [i for i, u in left.items() if re.match(pattern, u["name"])]
        print(f"  {sum(left[i]['duration'] for i in hits) / 60:5.1f}  {name}")
        for i in hits:
            del left[i]
    print(f"  {sum(u['duration'] for u in left.values()) / 60:5.1f}  everything else")


if __name__ == "__main__":
    main()
