#!/usr/bin/env python3
"""Print the step timings of finished runs against the paper's 5 ms and the 0.5 ms target.

  tools/timing_summary.py RUNS_DIR NAME...

Reads RUNS_DIR/NAME/summary.json of each run (written by `terracut run`) and prints one table
row per run: steps, threads, the paper scope (summary.json paper_scope_median_ms: the median
over steps of carve + overlap + slope + FEE), the median of each of those four phases [ms],
slope / carve (issue 11's second target: at most 1) and the volume budget's largest relative
error over the run. A run without a summary.json (failed, or not run) gets a row saying so.
./run.sh prints this at its end (tools/run_experiments.sh). The runs there log every slice
(--slices), all but the dome without surcharge render frames, and the dome simulates particles
on the same cores, so their phases run slower than in the side-by-side measurements of
docs/performance.md (tools/ab_rounds.py: particles off, no frames, no --slices). Exit status 0, or 2 for bad
arguments; nothing is asserted: these are measurements.
"""
import json
import os
import sys

PHASES = ("carve", "overlap", "slope", "fee")


def row(runs, name):
    path = os.path.join(runs, name, "summary.json")
    try:
        with open(path) as f:
            s = json.load(f)
    except (OSError, ValueError) as e:
        return f"| {name} | no summary.json ({e.__class__.__name__}) | | | | | | | | |"
    try:
        med = {p: float(s["phases"][p]["median_ms"]) for p in PHASES}
        ratio = med["slope"] / med["carve"] if med["carve"] > 0 else float("inf")
        cells = [name, str(s["steps"]), str(s.get("threads", "?")), f"**{float(s['paper_scope_median_ms']):.3f}**"]
        cells += [f"{med[p]:.3f}" for p in PHASES]
        cells += [f"{ratio:.2f}", f"{float(s['volume']['budget_max_relative_error']):.1e}"]
    except (KeyError, TypeError, ValueError) as e:
        return f"| {name} | summary.json without {e} | | | | | | | | |"
    return "| " + " | ".join(cells) + " |"


def main(argv):
    if len(argv) < 3 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr if len(argv) < 3 else sys.stdout)
        return 0 if len(argv) >= 2 and argv[1] in ("-h", "--help") else 2
    runs, names = argv[1], argv[2:]
    if not os.path.isdir(runs):
        print(f"timing_summary: {runs} is not a folder", file=sys.stderr)
        return 2
    print("| run | steps | threads | paper scope [ms] | carve | overlap | slope | fee | slope / carve | budget error |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        print(row(runs, name))
    print("Medians per step. The paper: 5 ms for the paper scope; the target: 0.5 ms, and slope / carve <= 1,")
    print("both with particles off and without --slices or frames (docs/performance.md, \"Where the targets stand\").")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
