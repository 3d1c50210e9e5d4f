#!/usr/bin/env python3
"""A learning curve as an SVG, with no dependencies: success rate (with its Wilson 95% interval)
and, on a second axis, the held-out keyframe error, against the training step.

    scripts/plot_curve.py CURVE.csv OUT.svg [title]

CURVE.csv has a header and the columns step, successes, n, keyframe_mm (keyframe_mm may be empty).
"""
import csv
import math
import sys


def wilson(k, n, z=1.959964):
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: scripts/plot_curve.py CURVE.csv OUT.svg [title]")
    rows = list(csv.DictReader(open(sys.argv[1])))
    if not rows:
        sys.exit(f"error: {sys.argv[1]} has no rows")
    title = sys.argv[3] if len(sys.argv) > 3 else "learning curve"
    steps = [int(r["step"]) for r in rows]
    rates = [int(r["successes"]) / int(r["n"]) for r in rows]
    bands = [wilson(int(r["successes"]), int(r["n"])) for r in rows]
    errors = [float(r["keyframe_mm"]) if r.get("keyframe_mm") else None for r in rows]
    width, height, left, right, top, bottom = 640, 360, 60, 70, 40, 50
    plot_w, plot_h = width - left - right, height - top - bottom
    x_max = max(steps) * 1.05
    e_max = max([e for e in errors if e is not None] + [1.0]) * 1.2

    def x(step):
        return left + plot_w * step / x_max

    def y_rate(rate):
        return top + plot_h * (1 - rate)

    def y_error(mm):
        return top + plot_h * (1 - mm / e_max)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        'font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
        f'<text x="{width / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
    ]
    for tick in range(0, 11, 2):
        rate = tick / 10
        out.append(f'<line x1="{left}" x2="{left + plot_w}" y1="{y_rate(rate)}" '
                   f'y2="{y_rate(rate)}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{y_rate(rate) + 4}" text-anchor="end">'
                   f'{int(100 * rate)}%</text>')
        mm = e_max * rate
        out.append(f'<text x="{left + plot_w + 6}" y="{y_rate(rate) + 4}" fill="#c05000">'
                   f'{mm:.0f}</text>')
    magnitude = 10 ** int(math.log10(x_max))
    tick_step = magnitude if x_max / magnitude > 3 else magnitude / 2
    tick = 0.0
    while tick <= x_max:
        out.append(f'<text x="{x(tick)}" y="{top + plot_h + 18}" text-anchor="middle">'
                   f'{int(tick):,}</text>')
        tick += tick_step
    out.append(f'<text x="{left + plot_w / 2}" y="{height - 10}" text-anchor="middle">'
               'co-training step (batch 16)</text>')
    out.append(f'<text transform="translate(14,{top + plot_h / 2}) rotate(-90)" '
               'text-anchor="middle" fill="#1f5fbf">success (Wilson 95%)</text>')
    out.append(f'<text transform="translate({width - 12},{top + plot_h / 2}) rotate(90)" '
               'text-anchor="middle" fill="#c05000">held-out keyframe error (mm)</text>')
    out.append(f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" fill="none" '
               'stroke="#888"/>')
    for step, (low, high) in zip(steps, bands):
        out.append(f'<line x1="{x(step)}" x2="{x(step)}" y1="{y_rate(low)}" y2="{y_rate(high)}" '
                   'stroke="#1f5fbf" stroke-width="2" opacity="0.5"/>')
    points = " ".join(f"{x(s)},{y_rate(r)}" for s, r in zip(steps, rates))
    out.append(f'<polyline points="{points}" fill="none" stroke="#1f5fbf" stroke-width="2"/>')
    for s, r in zip(steps, rates):
        out.append(f'<circle cx="{x(s)}" cy="{y_rate(r)}" r="3.5" fill="#1f5fbf"/>')
    measured = [(s, e) for s, e in zip(steps, errors) if e is not None]
    if measured:
        points = " ".join(f"{x(s)},{y_error(e)}" for s, e in measured)
        out.append(f'<polyline points="{points}" fill="none" stroke="#c05000" '
                   'stroke-width="2" stroke-dasharray="5,3"/>')
    out.append("</svg>")
    with open(sys.argv[2], "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
