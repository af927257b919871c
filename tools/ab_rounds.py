#!/usr/bin/env python3
"""Side-by-side wall-clock comparison of two terracut binaries in interleaved rounds.

Each round runs every scene once with each binary (the order alternates from round to round,
so that a machine that speeds up or slows down during the rounds favours neither), reads the
paper scope (summary.json paper_scope_median_ms: the median over steps of carve + overlap +
slope + fee) and the median of each of those phases, and prints per scene: each binary's
median over the rounds with its range, and the ratio NEW / OLD formed within each round (its
median and range; a ratio within a round is what a drifting machine blurs least). Also the
slope / carve ratio of each binary, the target of issue 11. docs/performance.md "Measuring on
a virtual machine" says why rounds, and why tools/cpu_speed.sh should run before and after.

  tools/ab_rounds.py OLD NEW [--rounds 5] [--threads 2] [--scene FILE ...] [--set KEY=VALUE ...]
                     [--no-default-set] [--no-cpu-check] [--out DIR]

OLD and NEW are terracut executables. Scenes default to experiments/flat_cut.json,
bulldozer_dome.json and excavator_cut.json; every run gets --no-render --quiet --overwrite
--threads T and `--set particles.enabled=false` (unless --no-default-set) plus the --set
options given. With two threads, tools/cpu_speed.sh runs once before the rounds and once after
(unless --no-cpu-check, or taskset is missing), and its slowest/fastest ratio is printed: a
vCPU running at a fraction of the other's speed makes a two-thread comparison meaningless.
The raw rows go to DIR/rounds.json (default /tmp/terracut_ab). Nothing is asserted: these are
measurements. Exit status 2 for bad arguments, 1 when a run fails.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SCENES = [os.path.join(HERE, "experiments", n + ".json") for n in ("flat_cut", "bulldozer_dome", "excavator_cut")]
PHASES = ("carve", "overlap", "slope", "fee")


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("old", help="the reference terracut executable")
    p.add_argument("new", help="the terracut executable compared with it")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--threads", type=int, default=2, choices=(1, 2))
    p.add_argument("--scene", action="append", default=None, help="scene file (repeatable)")
    p.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE")
    p.add_argument("--no-default-set", action="store_true", help="do not turn particles off")
    p.add_argument("--no-cpu-check", action="store_true", help="do not run tools/cpu_speed.sh")
    p.add_argument("--out", default="/tmp/terracut_ab")
    a = p.parse_args(argv)
    if a.rounds < 1:
        p.error("--rounds must be at least 1")
    for b in (a.old, a.new):
        if not (os.path.isfile(b) and os.access(b, os.X_OK)):
            p.error(f"not an executable file: {b}")
    a.scene = a.scene or DEFAULT_SCENES
    for s in a.scene:
        if not os.path.isfile(s):
            p.error(f"no such scene file: {s}")
    return a


def run_once(binary, scene, out_dir, args):
    cmd = [binary, "run", scene, "--out", out_dir, "--no-render", "--quiet", "--overwrite",
           "--threads", str(args.threads)]
    sets = ([] if args.no_default_set else ["particles.enabled=false"]) + args.overrides
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(f"ab_rounds: {' '.join(cmd)} exited with {r.returncode}:\n{r.stderr[-2000:]}")
        sys.exit(1)
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    row = {"scope": summary["paper_scope_median_ms"]}
    for ph in PHASES:
        row[ph] = summary["phases"].get(ph, {}).get("median_ms", 0.0)
    return row


def cpu_check(args):
    """tools/cpu_speed.sh's last line ("slowest/fastest R"), or None when it is not run."""
    if args.no_cpu_check or args.threads < 2 or shutil.which("taskset") is None:
        return None
    r = subprocess.run([os.path.join(HERE, "tools", "cpu_speed.sh"), "1"], capture_output=True, text=True)
    lines = r.stdout.strip().splitlines()
    return lines[-1] if r.returncode == 0 and lines else f"tools/cpu_speed.sh failed ({r.returncode})"


def span(values):
    return f"{statistics.median(values):.3f} ({min(values):.3f}-{max(values):.3f})"


def main(argv):
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    rows = []  # {round, scene, binary ("old"/"new"), scope, carve, ...}
    names = []
    for s in args.scene:  # a name per scene for its output folders; repeated names get a number
        base = os.path.splitext(os.path.basename(s))[0]
        name, k = base, 2
        while name in names:
            name, k = f"{base}_{k}", k + 1
        names.append(name)
    total = args.rounds * len(args.scene) * 2
    done = 0
    cpu_before = cpu_check(args)
    for r in range(args.rounds):
        order = ("old", "new") if r % 2 == 0 else ("new", "old")
        for scene, name in zip(args.scene, names):
            for which in order:
                binary = args.old if which == "old" else args.new
                out_dir = os.path.join(args.out, which, name)
                row = run_once(binary, scene, out_dir, args)
                row.update({"round": r + 1, "scene": name, "binary": which})
                rows.append(row)
                done += 1
                sys.stderr.write(f"ab_rounds: {done}/{total} round {r + 1} {name} {which}: "
                                 f"paper scope {row['scope']:.3f} ms\n")
    cpu_after = cpu_check(args)
    with open(os.path.join(args.out, "rounds.json"), "w") as f:
        json.dump({"old": os.path.abspath(args.old), "new": os.path.abspath(args.new),
                   "threads": args.threads, "overrides": args.overrides, "rows": rows}, f, indent=1)
    print(f"{args.rounds} interleaved rounds, {args.threads} thread(s); medians over the rounds [ms], "
          "ratios new / old within each round")
    if cpu_before is not None:
        print(f"vCPU speeds (tools/cpu_speed.sh): before {cpu_before}, after {cpu_after}")
    for name in names:
        print(f"\n{name}\n")
        print("| quantity | old | new | new / old |")
        print("|---|---|---|---|")
        by = {w: sorted((x for x in rows if x["scene"] == name and x["binary"] == w), key=lambda x: x["round"])
              for w in ("old", "new")}
        for q, label in [("scope", "paper scope")] + [(p, p) for p in PHASES]:
            o = [x[q] for x in by["old"]]
            n = [x[q] for x in by["new"]]
            ratios = [b / a for a, b in zip(o, n) if a > 0.0]
            ratio = span(ratios) if ratios else "-"
            print(f"| {label} | {span(o)} | {span(n)} | {ratio} |")
        sc = {w: [x["slope"] / x["carve"] for x in by[w] if x["carve"] > 0.0] for w in ("old", "new")}
        if sc["old"] and sc["new"]:
            print(f"| slope / carve | {span(sc['old'])} | {span(sc['new'])} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
