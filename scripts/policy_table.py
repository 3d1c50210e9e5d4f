#!/usr/bin/env python3
"""Markdown tables comparing policies' run folders per task: success with n and a Wilson 95%
interval, the mean and standard deviation over runs, and the median control rate.

    python3 scripts/policy_table.py expert=runs/expert mind=runs/mind-tiny action-only=runs/ao

Reads each folder's episodes.csv (success is `success_once`, as in summary.json). Standard
library only.
"""

import csv
import math
import statistics
import sys
from collections import defaultdict


def wilson(k, n, z=1.959963984540054):
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    denom = 1 + z * z / n
    return (max(0.0, (centre - spread) / denom), min(1.0, (centre + spread) / denom))


def load(folder):
    by_task = defaultdict(list)
    with open(f"{folder}/episodes.csv", newline="") as f:
        for row in csv.DictReader(f):
            by_task[row["task"]].append(row)
    return by_task


def cell(rows):
    n = len(rows)
    k = sum(r["success_once"] == "true" for r in rows)
    lo, hi = wilson(k, n)
    per_run = defaultdict(list)
    for r in rows:
        per_run[r["run"]].append(r["success_once"] == "true")
    rates = [100 * sum(v) / len(v) for v in per_run.values()]
    spread = f", {statistics.mean(rates):.0f} ± {statistics.stdev(rates):.0f}" if len(rates) > 1 else ""
    return f"{k}/{n} = {100 * k / n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]{spread}"


def hz(rows):
    values = [float(r["control_hz"]) for r in rows if r["control_hz"]]
    return f"{statistics.median(values):.1f}" if values else "-"


def main(args):
    if not args:
        sys.exit(__doc__)
    runs = []
    for arg in args:
        name, _, folder = arg.partition("=")
        if not folder:
            sys.exit(f"{arg}: give NAME=FOLDER")
        runs.append((name, load(folder)))
    tasks = []
    for _, by_task in runs:
        tasks += [t for t in by_task if t not in tasks]
    print("Success (`success_once`): successes/episodes = rate [Wilson 95%], mean ± sd over runs (%)\n")
    print("| task | " + " | ".join(name for name, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for task in tasks:
        print(f"| {task} | " + " | ".join(cell(r.get(task, [])) if r.get(task) else "-" for _, r in runs) + " |")
    everything = [[row for rows in r.values() for row in rows] for _, r in runs]
    print("| **all** | " + " | ".join(cell(rows) for rows in everything) + " |")
    print("\nMedian control rate (control steps per wall-clock second, per episode, Hz)\n")
    print("| task | " + " | ".join(name for name, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for task in tasks:
        print(f"| {task} | " + " | ".join(hz(r.get(task, [])) for _, r in runs) + " |")
    print("| **all** | " + " | ".join(hz(rows) for rows in everything) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
