#!/usr/bin/env python3
"""Where in a run a phase's time goes, and which steps set its median: reads a run's timings.json.

A phase's median over a run (summary.json's median_ms, the figure of issue 11's targets) is
one step's time; on a scene whose cost changes along the run (the dome: flat ground, then a
deep cut, then flat ground again) that step lies where the cost changes, not where it is
largest. This tool prints, for the phases asked for (default carve and slope):
  - the median over all steps, and the medians of SEGMENTS equal runs of steps in order;
  - for a pair A / B (--pair, default slope/carve): how many steps of A take at most B's
    median, how many the median needs for median(A) <= median(B), and the steps that set
    A's median (the steps ranked within --around of the middle, as ranges of step indices).
docs/performance.md ("Where the dome's slope time goes") shows it on experiments/bulldozer_dome.json.

  tools/phase_profile.py RUN_DIR_OR_TIMINGS_JSON [--phases carve,slope] [--segments 10]
                         [--pair slope/carve] [--around 35]

Times are printed in microseconds. Nothing is asserted: these are measurements of one run.
Exit status 2 for bad arguments or an unreadable timings.json.
"""
import argparse
import json
import os
import statistics
import sys


def fail(message):
    print(f"phase_profile: {message}", file=sys.stderr)
    sys.exit(2)


def load(path):
    if os.path.isdir(path):
        path = os.path.join(path, "timings.json")
    try:
        with open(path) as f:
            t = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"cannot read {path}: {e}")
    if not isinstance(t, dict) or not isinstance(t.get("phases"), list) or not isinstance(t.get("steps"), list):
        fail(f"{path}: not a timings.json (needs 'phases' and 'steps')")
    if t.get("unit", "ms") != "ms":
        fail(f"{path}: unit {t.get('unit')!r}, expected 'ms'")
    phases = t["phases"]
    steps = t["steps"]
    if not steps:
        fail(f"{path}: no steps")
    for n, row in enumerate(steps):
        if not isinstance(row, list) or len(row) != len(phases) or not all(isinstance(v, (int, float)) for v in row):
            fail(f"{path}: step {n} does not hold one number per phase")
    return path, phases, steps


def ranges(indices):
    """Sorted step indices as 'a-b' ranges."""
    out = []
    for i in sorted(indices):
        if out and i == out[-1][1] + 1:
            out[-1][1] = i
        else:
            out.append([i, i])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in out)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", help="a terracut run's output folder, or its timings.json")
    p.add_argument("--phases", default="carve,slope", help="comma-separated phases to profile (default carve,slope)")
    p.add_argument("--segments", type=int, default=10, help="equal runs of steps to give medians for (default 10)")
    p.add_argument("--pair", default="slope/carve", help="A/B: which steps of A take at most B's median (default slope/carve)")
    p.add_argument("--around", type=int, default=35, help="steps ranked this far either side of A's middle are listed (default 35)")
    args = p.parse_args(argv)
    path, phases, steps = load(args.run)
    names = [s for s in args.phases.split(",") if s]
    pair = args.pair.split("/")
    if len(pair) != 2:
        fail(f"--pair {args.pair!r}: expected A/B, e.g. slope/carve")
    for name in names + pair:
        if name not in phases:
            fail(f"no phase {name!r} in {path} (it has {', '.join(phases)})")
    n = len(steps)
    if args.segments < 1 or args.segments > n:
        fail(f"--segments {args.segments}: must be 1..{n} (the run's steps)")
    if args.around < 0:
        fail(f"--around {args.around}: must be >= 0")
    column = {name: [row[phases.index(name)] * 1000.0 for row in steps] for name in set(names + pair)}
    print(f"{path}: {n} steps; times in us")
    bounds = [round(q * n / args.segments) for q in range(args.segments + 1)]
    print("segment steps: " + " ".join(f"{bounds[q]}-{bounds[q + 1] - 1}" for q in range(args.segments)))
    for name in names:
        v = column[name]
        seg = [statistics.median(v[bounds[q]:bounds[q + 1]]) for q in range(args.segments)]
        print(f"{name}: median {statistics.median(v):.1f}; per segment " + " ".join(f"{x:.0f}" for x in seg))
    a, b = pair
    va, vb = column[a], column[b]
    mb = statistics.median(vb)
    under = sum(1 for x in va if x <= mb)
    # median(A) <= m once the middle value(s) of A are <= m: floor(n/2) + 1 steps (n odd: the
    # middle one and those below; n even: both middle ones, whose mean is the median).
    need = n // 2 + 1
    verdict = "met" if statistics.median(va) <= mb else f"missed; {max(0, need - under)} more steps under it would meet it"
    print(f"{a} <= median {b} ({mb:.1f}): {under} of {n} steps; {need} make median({a}) <= median({b}) ({verdict})")
    order = sorted(range(n), key=lambda i: (va[i], i))
    lo, hi = max(0, (n - 1) // 2 - args.around), min(n, n // 2 + args.around + 1)
    print(f"steps that set the median of {a} (ranks {lo}-{hi - 1}, {va[order[lo]]:.1f}-{va[order[hi - 1]]:.1f}): "
          + ranges(order[lo:hi]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
