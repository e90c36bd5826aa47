#!/usr/bin/python3
"""Plots one `mhgame run` episode: speed, acceleration and jerk over time, and a top-down strip
of the ego's path (road frame: s along the route, d to the left) with the surrounding cars at key
moments. Usage: plot_run.py RUN_DIR [--out RUN_DIR/plot.png]. Run with /usr/bin/python3."""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as patches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def diff(t, y):
    return [(y[i] - y[i - 1]) / (t[i] - t[i - 1]) if t[i] > t[i - 1] else float("nan")
            for i in range(1, len(y))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out")
    args = ap.parse_args()
    steps = read_csv(os.path.join(args.run_dir, "steps.csv"))
    if not steps:
        print(f"plot_run.py: {args.run_dir}/steps.csv has no rows", file=sys.stderr)
        return 1
    snaps_path = os.path.join(args.run_dir, "snapshots.csv")
    snaps = read_csv(snaps_path) if os.path.exists(snaps_path) else []
    summary = {}
    sp = os.path.join(args.run_dir, "summary.json")
    if os.path.exists(sp):
        with open(sp) as f:
            summary = json.load(f)

    t = [fnum(r["t"]) for r in steps]
    s = [fnum(r["s"]) for r in steps]
    d = [fnum(r["d"]) for r in steps]
    vs = [fnum(r["v_s"]) for r in steps]
    vd = [fnum(r["v_d"]) for r in steps]
    a_s, a_d = diff(t, vs), diff(t, vd)
    j_s, j_d = diff(t[1:], a_s), diff(t[1:], a_d)

    fig = plt.figure(figsize=(12, 8.5))
    gs = fig.add_gridspec(4, 1, height_ratios=[1, 1, 1, 1.4])
    ax_v, ax_a, ax_j, ax_top = (fig.add_subplot(gs[i]) for i in range(4))
    ax_v.plot(t, vs, color="tab:blue", label="v_s (along the road)")
    desired = summary.get("config", {}).get("ego", {}).get("desired_speed")
    if desired:
        ax_v.axhline(desired, color="0.5", ls="--", lw=1, label="desired speed")
    ax_v.set_ylabel("speed (m/s)")
    ax_v.legend(fontsize=8, loc="lower right")
    ax_a.plot(t[1:], a_s, color="tab:blue", lw=1, label="longitudinal")
    ax_a.plot(t[1:], a_d, color="tab:orange", lw=1, label="lateral")
    ax_a.set_ylabel("accel (m/s²)")
    ax_a.legend(fontsize=8, loc="lower right")
    ax_j.plot(t[2:], j_s, color="tab:blue", lw=0.8, label="longitudinal")
    ax_j.plot(t[2:], j_d, color="tab:orange", lw=0.8, label="lateral")
    ax_j.set_ylabel("jerk (m/s³)")
    ax_j.set_xlabel("time (s)")
    ax_j.legend(fontsize=8, loc="lower right")
    fallbacks = [t[i] for i, r in enumerate(steps) if r.get("plan") in ("previous", "brake")]
    for ax in (ax_v, ax_a, ax_j):
        ax.grid(alpha=0.3)
        for tf in fallbacks[:200]:
            ax.axvline(tf, color="tab:red", alpha=0.15, lw=0.8)

    ax_top.plot(s, d, color="tab:blue", lw=2, label="ego path")
    times = sorted({r["t"] for r in snaps}, key=float)
    cmap = plt.get_cmap("viridis")
    for k, ts in enumerate(times):
        col = cmap(k / max(1, len(times) - 1))
        for r in snaps:
            if r["t"] != ts:
                continue
            L, W = fnum(r["length"]), fnum(r["width"])
            x0, y0 = fnum(r["s"]) - L / 2, fnum(r["d"]) - W / 2
            ego = r["is_ego"] == "1"
            ax_top.add_patch(patches.Rectangle((x0, y0), L, W, fill=ego, alpha=0.8 if ego else 0.6,
                                               edgecolor=col, facecolor=col if ego else "none",
                                               lw=1.2))
        ax_top.text(fnum([r for r in snaps if r["t"] == ts][0]["s"]), max(d) + 2.0,
                    f"{float(ts):.0f}s", fontsize=6, color=col, ha="center")
    ax_top.set_xlabel("s along the route (m)")
    ax_top.set_ylabel("d (m, left up)")
    ax_top.grid(alpha=0.3)
    m = summary.get("metrics", {})
    title = (f"{summary.get('scenario', '')} seed {summary.get('seed', '')} "
             f"[{summary.get('variant', '')}]: {summary.get('end_reason', '')}; "
             f"collisions {m.get('collisions')}, min gap {m.get('min_gap_m')}, "
             f"fallbacks {m.get('fallbacks')}")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out or os.path.join(args.run_dir, "plot.png"), dpi=80)
    return 0


if __name__ == "__main__":
    sys.exit(main())
