#!/usr/bin/python3
# Plots of an mhgame sweep report; `mhgame report` copies this script next to the report
# (OUT_DIR/plot_report.py, so the folder can redraw its plots) and runs it with /usr/bin/python3.
# Usage: plot_report.py OUT_DIR [BY]   (reads summary.csv and runs.csv there, writes *.png; BY
# labels the x axis, default "parameter")
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = sys.argv[1]
by = sys.argv[2] if len(sys.argv) > 2 else "parameter"


def read(name):
    with open(os.path.join(out, name), newline="") as f:
        return list(csv.DictReader(f))


def num(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return None


summary = read("summary.csv")
runs = [r for r in read("runs.csv") if r["status"] == "ok"]
variants = []
for r in summary:
    if r["variant"] not in variants:
        variants.append(r["variant"])
pvalues = []
for r in summary:
    if r["param_value"] not in pvalues:
        pvalues.append(r["param_value"])
numeric = all(num(p) is not None for p in pvalues) and len(pvalues) > 0
xpos = {p: (num(p) if numeric else i) for i, p in enumerate(pvalues)}
colors = {v: plt.cm.tab10(i % 10) for i, v in enumerate(variants)}

# Collision rate against the parameter, Wilson 95 % interval bars.
fig, ax = plt.subplots(figsize=(7, 4.5))
for v in variants:
    rows = [r for r in summary if r["variant"] == v and num(r["collision_rate"]) is not None]
    xs = [xpos[r["param_value"]] for r in rows]
    ys = [num(r["collision_rate"]) for r in rows]
    # Clipped at 0: a Wilson bound can sit a rounding error on the wrong side of the rate.
    lo = [max(0.0, y - num(r["collision_lo"])) for y, r in zip(ys, rows)]
    hi = [max(0.0, num(r["collision_hi"]) - y) for y, r in zip(ys, rows)]
    ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=v, color=colors[v])
ax.set_xlabel(by)
ax.set_ylabel("collision rate (Wilson 95% CI)")
ax.set_ylim(-0.02, 1.02)
if not numeric:
    ax.set_xticks(range(len(pvalues)), pvalues)
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(os.path.join(out, "collision_rate.png"), dpi=120)
plt.close(fig)


def boxes(metric, ylabel, fname):
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(pvalues) * max(1, len(variants)) / 2), 4.5))
    width = 0.8 / max(1, len(variants))
    handles = []
    for j, v in enumerate(variants):
        data, pos = [], []
        for i, p in enumerate(pvalues):
            vals = [num(r[metric]) for r in runs
                    if r["variant"] == v and r["param_value"] == p and num(r[metric]) is not None]
            if vals:
                data.append(vals)
                pos.append(i - 0.4 + width * (j + 0.5))
        if data:
            b = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                           manage_ticks=False)
            for patch in b["boxes"]:
                patch.set_facecolor(colors[v])
                patch.set_alpha(0.6)
            handles.append(plt.Rectangle((0, 0), 1, 1, color=colors[v], alpha=0.6, label=v))
    ax.set_xticks(range(len(pvalues)), pvalues)
    ax.set_xlabel(by)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, axis="y")
    if handles:
        ax.legend(handles=handles)
    fig.tight_layout()
    fig.savefig(os.path.join(out, fname), dpi=120)
    plt.close(fig)


boxes("min_ttc_s", "minimum TTC (s)", "box_min_ttc.png")
boxes("jerk_long_rms", "longitudinal jerk RMS (m/s^3)", "box_jerk.png")

# Safety against efficiency, one colour per variant (small: runs, large: group means).
fig, ax = plt.subplots(figsize=(7, 4.5))
ykey = "min_ttc_s" if any(num(r["min_ttc_s"]) is not None for r in runs) else "min_gap_m"
for v in variants:
    pts = [(num(r["time_loss_s"]), num(r[ykey])) for r in runs if r["variant"] == v]
    pts = [p for p in pts if p[0] is not None and p[1] is not None]
    if pts:
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=12, alpha=0.4, color=colors[v])
    rows = [r for r in summary if r["variant"] == v]
    mx = [num(r["time_loss_s_mean"]) for r in rows]
    my = [num(r[ykey + "_mean"]) for r in rows]
    mm = [(a, b) for a, b in zip(mx, my) if a is not None and b is not None]
    if mm:
        ax.scatter([p[0] for p in mm], [p[1] for p in mm], s=70, marker="D", color=colors[v],
                   edgecolor="black", label=v)
ax.set_xlabel("time loss (s)  [efficiency: lower is better]")
ax.set_ylabel(("minimum TTC (s)" if ykey == "min_ttc_s" else "minimum gap (m)")
              + "  [safety: higher is better]")
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(os.path.join(out, "safety_efficiency.png"), dpi=120)
plt.close(fig)
# Reliability of the lane-change probability: per group, the share of predictions followed by a
# lane change against their mean P, per tenth of P (marker area ~ predictions); the diagonal is
# a calibrated predictor. Only with hypothesis-accuracy data.
rel = []
for r in summary:
    pts = []
    for b in range(10):
        n = num(r.get("rel_n_%d" % b))
        if n:
            pts.append((num(r["rel_p_sum_%d" % b]) / n, num(r["rel_changed_%d" % b]) / n, n))
    if pts:
        rel.append((r["param_value"] + " " + r["variant"], pts))
if rel:
    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.plot([0, 1], [0, 1], color="grey", lw=1, ls="--", label="calibrated")
    most = max(n for _, pts in rel for _, _, n in pts)
    for i, (label, pts) in enumerate(rel):
        c = plt.cm.tab20(i % 20)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=c, lw=1, alpha=0.8)
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], color=c, label=label,
                   s=[15 + 200 * p[2] / most for p in pts])
    ax.set_xlabel("P(lane change) of the hypotheses (mean in each tenth)")
    ax.set_ylabel("share of predictions followed by a lane change within 3 s")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "reliability.png"), dpi=120)
    plt.close(fig)
print("plots written to", out)
