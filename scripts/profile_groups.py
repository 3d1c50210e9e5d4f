"""Groups `perf report --no-children --sort symbol --stdio` lines (stdin) into the stages of a
physics step and the harness's own work; prints one JSON object: {"name", "samples", "groups": {group:
percent}}. Used by profile_physics.sh."""
import json
import re
import sys

# First match wins. rapier's multibody (the Panda is one articulated multibody) recomputes its mass
# matrix with nalgebra's dynamic matrices, so nalgebra's dense kernels belong to it.
GROUPS = [
    ("harness: controller, health checks, hooks", r"^harness::(sim|engine|rollout)"),
    ("harness: IK and keyframe paths", r"^robots::"),
    ("harness: task conditions and expert", r"^(tasks|policy)::"),
    ("harness: other", r"^(harness|results)::"),
    ("rapier: constraints (contacts, joint limits and motors)", r"constraint|solver::contact|solver::joint"),
    ("rapier: multibody dynamics (mass matrix, LU, kinematics)", r"multibody|nalgebra::"),
    ("rapier: constraint solver (other)", r"solver"),
    ("rapier: narrow phase", r"narrow_phase|parry3d::query|contact_manifold|pair_update|parry3d::shape"),
    ("rapier: broad phase", r"broad_phase|[Bb]vh|compute_aabb"),
    ("rapier: islands", r"island"),
    ("rapier: CCD", r"ccd|CCD|Ccd"),
    ("rapier: body integration and update", r"rigid_body|RigidBody|mass_properties|integrat|rapier3d::|parry3d::"),
    ("memory allocation and copies", r"malloc|free|memcpy|memmove|realloc|alloc::"),
]

name = sys.argv[1]
totals = {g: 0.0 for g, _ in GROUPS}
totals["other"] = 0.0
samples = None
for line in sys.stdin:
    m = re.match(r"# Samples: ([\d.]+)([KM]?)", line)
    if m:
        samples = round(float(m.group(1)) * {"": 1, "K": 1e3, "M": 1e6}[m.group(2)])
    m = re.match(r"\s+([\d.]+)%\s+\[[.k]\]\s+(.*\S)", line)
    if not m:
        continue
    share, symbol = float(m.group(1)), m.group(2)
    for group, pattern in GROUPS:
        if re.search(pattern, symbol):
            totals[group] += share
            break
    else:
        totals["other"] += share
print(json.dumps({"name": name, "samples": samples, "groups": {g: round(v, 1) for g, v in totals.items()}}))
