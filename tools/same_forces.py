#!/usr/bin/env python3
"""Do two terracut binaries compute the same forces? forces.json byte for byte, ten runs.

The check behind the "forces byte-identical" statements of docs/performance.md: a change
meant to make a step faster without changing what it computes must leave every logged number
as it was. The ten configurations: the three experiments (flat_cut, bulldozer_dome,
excavator_cut) without particles on 1 and on 2 threads; the three as ./run.sh runs them
(particles as each scene sets them) with --slices, which logs every slice; the dome without
particles with --slices. Each configuration runs with both binaries (two at a time), and the
two forces.json files are compared byte for byte.

  tools/same_forces.py OLD NEW [--set KEY=VALUE ...] [--out DIR] [--jobs 2]

--set options go to every run (e.g. `--set duration=0.2` for a quick look). Prints one line
per configuration, "same" or "DIFFERENT" (with the first differing step when the files
parse); exit status 0 when all ten are the same, 1 when one differs or a run fails, 2 for bad
arguments. Outputs in DIR (default /tmp/terracut_same_forces)/{old,new}/CONFIG/.
"""
import argparse
import concurrent.futures
import filecmp
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NO_PARTICLES = ["--set", "particles.enabled=false"]


def configurations():
    configs = []
    for e in ("flat_cut", "bulldozer_dome", "excavator_cut"):
        for t in (1, 2):
            configs.append((f"{e}_threads{t}", e, ["--threads", str(t)] + NO_PARTICLES))
    for e in ("flat_cut", "bulldozer_dome", "excavator_cut"):
        configs.append((f"{e}_slices", e, ["--slices"]))
    configs.append(("bulldozer_dome_slices_no_particles", "bulldozer_dome", ["--slices"] + NO_PARTICLES))
    return configs


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("old")
    p.add_argument("new")
    p.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE")
    p.add_argument("--out", default="/tmp/terracut_same_forces")
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args(argv)
    for b in (a.old, a.new):
        if not (os.path.isfile(b) and os.access(b, os.X_OK)):
            p.error(f"not an executable file: {b}")
    if a.jobs < 1:
        p.error("--jobs must be at least 1")
    return a


def run(binary, experiment, extra, out_dir, overrides):
    cmd = [binary, "run", os.path.join(HERE, "experiments", experiment + ".json"), "--out", out_dir,
           "--no-render", "--quiet", "--overwrite"] + extra
    for s in overrides:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode, r.stderr


def first_difference(a, b):
    """The first step whose entry differs, or None when the files do not parse as logs."""
    try:
        with open(a) as fa, open(b) as fb:
            sa, sb = json.load(fa).get("steps", []), json.load(fb).get("steps", [])
    except (OSError, ValueError, AttributeError):
        return None
    for x, y in zip(sa, sb):
        if x != y:
            return x.get("step") if isinstance(x, dict) else None
    return None if len(sa) == len(sb) else min(len(sa), len(sb))


def main(argv):
    args = parse_args(argv)
    configs = configurations()
    jobs = [(name, which, exp, extra) for name, exp, extra in configs for which in ("old", "new")]
    failed = False
    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {}
        for name, which, exp, extra in jobs:
            binary = args.old if which == "old" else args.new
            out_dir = os.path.join(args.out, which, name)
            futures[pool.submit(run, binary, exp, extra, out_dir, args.overrides)] = (name, which)
        for f in concurrent.futures.as_completed(futures):
            results[futures[f]] = f.result()
    for name, _, _ in configs:
        bad = [w for w in ("old", "new") if results[(name, w)][0] != 0]
        if bad:
            failed = True
            for w in bad:
                code, err = results[(name, w)]
                print(f"{name}: the {w} binary's run failed (exit {code}): {err.strip()[-500:]}")
            continue
        a = os.path.join(args.out, "old", name, "forces.json")
        b = os.path.join(args.out, "new", name, "forces.json")
        if filecmp.cmp(a, b, shallow=False):
            print(f"same       {name}")
        else:
            failed = True
            step = first_difference(a, b)
            where = f" (first at step {step})" if step is not None else ""
            print(f"DIFFERENT  {name}{where}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
