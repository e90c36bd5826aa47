#!/usr/bin/python3
"""Plots `mhgame solve` results: a top-down view of the lanes with every agent's path and time
markers, and a speed-over-time panel. Several runs (for example one per probability, from
`--compare-p`) overlay in one figure, like the paper's figures.

Usage: plot_solve.py --out plot.png --lanes -2,2 --lane-width 4 RUN [RUN ...]
where RUN is `trajectory.csv` or `LABEL@trajectory.csv`. Run with /usr/bin/python3 (Debian's
matplotlib).
"""
import argparse
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CAR_COLOURS = {"ego": "tab:blue", "red": "tab:red", "green": "tab:green"}
FALLBACK = ["tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
STYLES = ["-", "--", ":", "-."]


def colour(agent, cache):
    base = agent.split("_")[0]
    if base in CAR_COLOURS:
        return CAR_COLOURS[base]
    if base not in cache:
        cache[base] = FALLBACK[len(cache) % len(FALLBACK)]
    return cache[base]


def read_run(path):
    agents = defaultdict(lambda: defaultdict(list))
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            a = agents[row["agent"]]
            for k in ("t", "p_lat", "p_long", "v_lat", "v_long"):
                a[k].append(float(row[k]))
    if not agents:
        raise SystemExit(f"plot_solve.py: {path}: no rows")
    return agents


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", help="trajectory.csv or LABEL@trajectory.csv")
    ap.add_argument("--out", required=True)
    ap.add_argument("--lanes", default="-2,2", help="lane centres, comma separated")
    ap.add_argument("--lane-width", type=float, default=4.0)
    ap.add_argument("--title", default="")
    ap.add_argument("--marker-every", type=int, default=10, help="time marker every N knots")
    args = ap.parse_args()

    runs = []
    for r in args.runs:
        label, path = (r.split("@", 1) if "@" in r else ("", r))
        runs.append((label, read_run(path)))
    centres = [float(c) for c in args.lanes.split(",") if c.strip()]
    half = args.lane_width / 2

    fig, (top, speed) = plt.subplots(2, 1, figsize=(11, 6.5),
                                     gridspec_kw={"height_ratios": [1.2, 1]})
    # Lanes: travel to the right, lateral axis drawn so that negative p_lat (left) is up.
    xs = [x for _, run in runs for a in run.values() for x in a["p_long"]]
    xmin, xmax = min(xs) - 3, max(xs) + 3
    edges = sorted({c - half for c in centres} | {c + half for c in centres})
    for e in edges:
        outer = e in (edges[0], edges[-1])
        top.plot([xmin, xmax], [-e, -e], color="0.3" if outer else "0.6",
                 lw=1.5 if outer else 1, ls="-" if outer else (0, (6, 6)))
    for c in centres:
        top.plot([xmin, xmax], [-c, -c], color="0.85", lw=0.8)

    cache = {}
    for k, (label, run) in enumerate(runs):
        style = STYLES[k % len(STYLES)]
        for agent, a in run.items():
            col = colour(agent, cache)
            name = f"{agent}" + (f" ({label})" if label else "")
            lw = 2.2 if agent == "ego" else 1.4
            top.plot(a["p_long"], [-y for y in a["p_lat"]], style, color=col, lw=lw, label=name,
                     alpha=0.9 if agent == "ego" else 0.7)
            n = args.marker_every
            top.plot(a["p_long"][::n], [-y for y in a["p_lat"]][::n], "o", color=col, ms=3.5,
                     alpha=0.9)
            speed.plot(a["t"], a["v_long"], style, color=col, lw=lw, label=name,
                       alpha=0.9 if agent == "ego" else 0.7)
    top.set_xlim(xmin, xmax)
    top.set_xlabel("longitudinal position p_long")
    top.set_ylabel("lateral (left up)")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title(args.title or "paths (markers every %d knots)" % args.marker_every)
    speed.set_xlabel("time t")
    speed.set_ylabel("v_long")
    speed.grid(alpha=0.3)
    handles, labels = speed.get_legend_handles_labels()
    speed.legend(handles, labels, fontsize=7, ncol=max(1, len(labels) // 6), loc="best")
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main())
