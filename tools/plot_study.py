#!/usr/bin/python3
"""Figures of a `terracut study` folder: pareto.png (error against ms per step, the
Pareto-optimal runs marked and labelled) and convergence.png (error against each numeric
product axis, log-log, with the fitted order in the legend).

usage: tools/plot_study.py STUDY_DIR
Reads STUDY_DIR/study.json (docs/batch.md, study section). Debian's matplotlib, Agg backend."""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def label(overrides, axes):
    parts = []
    for k in axes:
        if k in overrides:
            parts.append("%s=%s" % (k.split(".")[-1], overrides[k]))
    return ", ".join(parts) if parts else "base"


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    with open(os.path.join(d, "study.json")) as f:
        study = json.load(f)
    metric = study["pareto_metric"]
    runs = [r for r in study["runs"] if "errors" in r]
    axes = []
    for r in runs:
        for k in r["overrides"]:
            vals = {json.dumps(q["overrides"].get(k)) for q in runs}
            if len(vals) > 1 and k not in axes:
                axes.append(k)

    fig, ax = plt.subplots(figsize=(8, 5.5))
    tkey = study.get("pareto_time", "paper_scope")
    # The reference and its other repeats ("reference_repeat") are not candidates of the front.
    pts = [(r["ms_per_step"][tkey], r["errors"].get(metric), r) for r in runs
           if not r.get("reference") and not r.get("reference_repeat")]
    pts = [(x, y, r) for x, y, r in pts if y is not None and y > 0]
    ax.scatter([p[0] for p in pts], [100 * p[1] for p in pts], c="#9aa", s=28, label="runs")
    front = sorted([p for p in pts if p[2]["pareto"]], key=lambda p: p[0])
    if front:
        ax.plot([p[0] for p in front], [100 * p[1] for p in front], "o-", c="#c33", ms=7, label="Pareto front")
        for i, (x, y, r) in enumerate(front):
            ax.annotate(label(r["overrides"], axes), (x, 100 * y), textcoords="offset points",
                        xytext=(6, 5 if i % 2 == 0 else -11), fontsize=7)
    for x, y, r in pts:
        if r.get("default"):
            ax.scatter([x], [100 * y], marker="*", s=180, c="#36c", zorder=5, label="default settings")
    if pts:
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        # Nothing to put on log axes (every run but the reference failed, or each one's error
        # is 0, as for repeats of the reference's own settings): say so on the figure.
        ax.text(0.5, 0.5, "no run other than the reference has a positive %s error" % metric,
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    ax.set_xlabel("ms per step (paper scope: carve + overlap + slope + FEE, median)" if tkey == "paper_scope"
                  else "ms per step (total: every phase, mean)")
    ax.set_ylabel("%s error [%%]" % metric)
    ref = study["reference"]
    ax.set_title("%s: speed against error\nreference %s" % (
        os.path.basename(os.path.normpath(d)),
        json.dumps({k: v for k, v in ref.items() if k in ("run", "path", "analytic")})), fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    if pts:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "pareto.png"), dpi=110)
    plt.close(fig)

    conv = study.get("convergence", [])
    if conv:
        # Resolution axes (grid spacing, particle radius) when there are any, else every axis.
        axes_c = sorted({c["axis"] for c in conv})
        res = [a for a in axes_c if a.endswith(".dx") or a.endswith(".radius")]
        axes_c = res or axes_c
        fig, axs = plt.subplots(1, len(axes_c), figsize=(6.5 * len(axes_c), 5), squeeze=False)
        for a, axis in zip(axs[0], axes_c):
            plotted = 0
            for c in [c for c in conv if c["axis"] == axis]:
                # Clamp errors at the float round-off (1e-7, left out of the fit) to it.
                xs = [p[0] for p in c["points"] if p[1] is not None]
                ys = [100 * max(p[1], 1e-7) for p in c["points"] if p[1] is not None]
                if len(xs) < 2 or max(ys) <= 100 * 1e-7:
                    continue
                order = c["order"]
                fixed = ", ".join("%s=%s" % (k.split(".")[-1], v) for k, v in c["fixed"].items()
                                  if k in axes) or "-"
                a.plot(xs, ys, "o-", ms=5,
                       label="%s (%s): p = %s" % (c["metric"], fixed,
                                                  "-" if order is None else "%.2f" % order))
                plotted += 1
            if not plotted:
                # Every error along this axis is missing or at round-off: no line to draw.
                a.text(0.5, 0.5, "no errors above the float round-off along %s" % axis,
                       transform=a.transAxes, ha="center", va="center", fontsize=9)
                a.set_xticks([])
                a.set_yticks([])
                a.set_xlabel(axis)
                continue
            a.axhline(100 * 1e-7, ls="--", c="#888", lw=0.8)
            a.text(a.get_xlim()[0], 100 * 1.3e-7, " float round-off (not fitted)", fontsize=6, color="#666")
            a.set_xscale("log")
            a.set_yscale("log")
            a.set_xlabel(axis)
            a.set_ylabel("relative error [%]")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=6)
            a.set_title("convergence along %s (fitted order p: err ~ h^p)" % axis, fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(d, "convergence.png"), dpi=110)
        plt.close(fig)


if __name__ == "__main__":
    main()
