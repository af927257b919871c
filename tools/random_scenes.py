#!/usr/bin/env python3
"""Random variants of the project's scenes, run to check what holds for every input.

Each run takes one of the scenes of experiments/ and experiments/hard/ (the hard cases' "scene"
part) and changes one to six keys at random among those below, with values across their
ranges and at their ends (a frictionless or 89 deg soil, no weight, slices narrower than a
cell, one particle at most, a tool turning fast, ...), or replaces a whole object: the tool's
motion (linear, dynamic, keyframes), its shape (plate, box, bucket) or the terrain (plane, dome,
a heightmap from a small image written to the work folder), for 0.05-0.5 s of simulated time on
one or two threads, with or without --slices. What must hold for every run:
- the exit status is 0, or 2 with an "error:" message (a combination the scene rules refuse);
  never 1, a signal or a timeout;
- after exit 0: every number in forces.json is finite (no null), summary.json's volume
  budget error stays under 1e-9 of the initial volume in every step, and a run that renders
  has written its frames;
- after exit 2: no output folder is left behind.

  tools/random_scenes.py [--terracut BIN] [--runs 40] [--seed 1] [--out DIR] [--timeout 300]

Prints a line per failing run (its command) and a summary; exit status 0 when every run
holds, 1 when one does not, 2 for bad arguments. Outputs in DIR (default a temporary folder,
removed at the end).
"""
import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXPERIMENTS = os.path.join(HERE, "experiments")


def vec(rng, scale):
    return "[%r,%r,%r]" % tuple(rng.uniform(-scale, scale) for _ in range(3))


# Key -> a function drawing a value (as `--set` text).
CHOICES = {
    "dt": lambda r: r.choice([0.001, 0.005, 0.02, 0.05, 0.1]),
    "grid.dx": lambda r: r.choice([0.02, 0.04, 0.05, 0.08, 0.1, 0.2]),
    "grid.volume": lambda r: r.choice(['"paper"', '"centered"']),
    "terrain.height": lambda r: r.choice([-1.9, -0.5, 0, 0.5, 0.95]),
    "soil.gamma": lambda r: r.choice([0, 1, 17658, 1e5]),
    "soil.phi_deg": lambda r: r.choice([0, 1, 20, 35, 45, 60, 80, 89]),
    "soil.c": lambda r: r.choice([0, 1000, 5e4]),
    "soil.delta_deg": lambda r: r.choice([0, 10, 20, 30, 45, 60, 89]),
    "soil.ca": lambda r: r.choice([0, 1000, 2e4]),
    "soil.k_sing": lambda r: r.choice([1e3, 1e6, 1e9]),
    "soil.nominal_depth": lambda r: r.choice([0.01, 1, 100]),
    "tool.motion.velocity": lambda r: vec(r, r.choice([0.1, 1, 5])),
    "tool.motion.angular_velocity": lambda r: vec(r, r.choice([0.1, 1, 3])),
    "cutting.slice_width": lambda r: r.choice([0.01, 0.03, 0.05, 0.1, 0.3, 1.0]),
    "cutting.slope_window": lambda r: r.choice(['"wedge"', '"fixed"']),
    "cutting.slope_margin": lambda r: r.choice([0, 1, 3, 10]),
    "cutting.slope_decay_fraction": lambda r: r.choice([0.05, 0.33, 1, 3]),
    "cutting.slope_decay": lambda r: r.choice([0.01, 0.5, 5]),
    "cutting.slope_march": lambda r: r.choice([0.05, 1, 3, 10]),
    "cutting.velocity_beta": lambda r: r.choice(['"static"', '"previous"', '"fixed_point"']),
    "particles.enabled": lambda r: r.choice(["true", "false"]),
    "particles.radius": lambda r: r.choice([0.01, 0.03, 0.05, 0.1, 0.3]),
    "particles.max_count": lambda r: r.choice([0, 1, 10, 1000]),
    "particles.friction": lambda r: r.choice([0, 0.5, 1, 5]),
    "particles.rolling_friction": lambda r: r.choice([0, 0.001, 0.1]),
    "particles.surcharge_tau": lambda r: r.choice([0, 0.01, 1]),
    "particles.substeps": lambda r: r.choice([1, 2, 8]),
    "render.enabled": lambda r: r.choice(["false", "false", "true"]),
    "render.width": lambda r: r.choice([16, 64, 160]),
    "render.height": lambda r: r.choice([16, 48, 120]),
    # Whole objects: another motion, tool shape or terrain than the scene's.
    "tool.motion": lambda r: json.dumps(r.choice([
        {"type": "linear", "velocity": [r.uniform(-2, 2), r.uniform(-1, 1), r.uniform(-1, 1)]},
        {"type": "dynamic", "mass": r.choice([1, 100, 2000, 1e5]),
         "drive_force": [r.uniform(-1e5, 1e5), r.uniform(-1e4, 1e4), r.uniform(-1e5, 1e5)],
         "drive_torque": [r.uniform(-1e4, 1e4) for _ in range(3)], "lock_rotation": r.choice([True, False]),
         "hold_weight": r.choice([True, False])},
        {"type": "keyframes", "keyframes": [
            {"t": 0.0},
            {"t": r.uniform(0.01, 0.3), "pose": {"position": [r.uniform(-1, 2), r.uniform(-1, 1), r.uniform(-1, 0.5)],
                                                 "rpy_deg": [r.uniform(-90, 90) for _ in range(3)]}}]}])),
    "tool.shape": lambda r: json.dumps(r.choice([
        {"type": "plate", "width": r.choice([0.05, 1, 5]), "length": r.choice([0.1, 1, 3]),
         "thickness": r.choice([0.002, 0.05, 0.3])},
        {"type": "box", "min": [-r.uniform(0.01, 1), -r.uniform(0.01, 1), -r.uniform(0.01, 1)],
         "max": [r.uniform(0.01, 1), r.uniform(0.01, 1), r.uniform(0.01, 1)]},
        {"type": "bucket", "width": r.choice([0.5, 1, 2]), "length": r.choice([0.5, 1]),
         "thickness": r.choice([0.02, 0.05]), "height": r.choice([0.1, 0.5])}])),
    "terrain": lambda r: json.dumps(r.choice([
        {"type": "plane", "height": r.uniform(-0.5, 0.5)},
        {"type": "dome", "height": r.uniform(-0.5, 0.2), "center": [r.uniform(-1, 3), r.uniform(-1, 1)],
         "radius": r.choice([0.05, 0.5, 2, 10]), "dome_height": r.choice([0.01, 0.5, 3])},
        {"type": "heightmap", "path": HEIGHTMAP, "size": [r.uniform(1, 12), r.uniform(1, 12)],
         "height_range": [r.uniform(-1, 0), r.uniform(0, 1)]}])),
}
HEIGHTMAP = ""  # set by scenes(): a small random image in the work folder


def scenes(work):
    """The scene files to vary: experiments/*.json, and each hard case's scene (written to
    work/hard/ beside a link to its assets, which the scenes name relative to their folder)."""
    global HEIGHTMAP
    HEIGHTMAP = os.path.join(work, "heightmap.pgm")  # a 9 x 7 grey image (P2), rising and rough
    with open(HEIGHTMAP, "w") as fh:
        fh.write("P2 9 7 255\n" + "\n".join(" ".join(str((37 * x * y + 11 * x) % 256) for x in range(9)) for y in range(7)) + "\n")
    out = sorted(os.path.join(EXPERIMENTS, f) for f in os.listdir(EXPERIMENTS) if f.endswith(".json"))
    hard = os.path.join(EXPERIMENTS, "hard")
    os.makedirs(os.path.join(work, "hard"), exist_ok=True)
    if os.path.isdir(os.path.join(hard, "assets")) and not os.path.lexists(os.path.join(work, "hard", "assets")):
        os.symlink(os.path.join(hard, "assets"), os.path.join(work, "hard", "assets"))
    for f in sorted(os.listdir(hard)):
        if f.endswith(".json"):
            with open(os.path.join(hard, f)) as fh:
                case = json.load(fh)
            path = os.path.join(work, "hard", f)
            with open(path, "w") as fh:
                json.dump(case["scene"], fh, indent=1)
            out.append(path)
    return out


def non_finite(o, path=""):
    if isinstance(o, dict):
        for k, v in o.items():
            yield from non_finite(v, path + "." + k)
    elif isinstance(o, list):
        for i, v in enumerate(o):
            yield from non_finite(v, f"{path}[{i}]")
    elif o is None or (isinstance(o, float) and not math.isfinite(o)):
        yield path


def check(cmd, out_dir, renders, timeout):
    """The problems of one run (empty when it holds)."""
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return [f"no exit within {timeout} s"]
    if r.returncode == 2:
        problems = [] if "error:" in r.stderr else ["exit 2 without an error: message"]
        if os.path.exists(out_dir):
            problems.append("exit 2 left an output folder")
        return problems
    if r.returncode != 0:
        tail = r.stderr.strip().splitlines()[-3:]
        return [f"exit {r.returncode}: " + " / ".join(tail)]
    problems = []
    try:
        with open(os.path.join(out_dir, "forces.json")) as fh:
            bad = list(non_finite(json.load(fh)))
        if bad:
            problems.append(f"{len(bad)} non-finite numbers in forces.json, first {bad[0]}")
        with open(os.path.join(out_dir, "summary.json")) as fh:
            budget = json.load(fh)["volume"]["budget_max_relative_error"]
        if not budget < 1e-9:
            problems.append(f"volume budget error {budget!r}")
    except (OSError, ValueError, KeyError) as e:
        problems.append(f"unreadable output: {e}")
    frames = os.path.join(out_dir, "frames")
    if renders and not (os.path.isdir(frames) and any(f.endswith(".png") for f in os.listdir(frames))):
        problems.append("render on, no frame written")
    return problems


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--terracut", default=os.path.join(HERE, "build", "terracut"))
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default=None)
    p.add_argument("--timeout", type=float, default=300.0)
    a = p.parse_args(argv)
    if a.runs < 1:
        p.error("--runs must be at least 1")
    if not (os.path.isfile(a.terracut) and os.access(a.terracut, os.X_OK)):
        p.error(f"not an executable file: {a.terracut}")
    work = a.out or tempfile.mkdtemp(prefix="terracut_random_scenes_")
    os.makedirs(work, exist_ok=True)
    rng = random.Random(a.seed)
    files = scenes(work)
    failures, refused = 0, 0
    for n in range(a.runs):
        scene = rng.choice(files)
        keys = rng.sample(sorted(CHOICES), rng.randint(1, 6))
        sets = ["duration=%r" % rng.choice([0.05, 0.2, 0.5])] + [f"{k}={CHOICES[k](rng)}" for k in keys]
        out_dir = os.path.join(work, f"run{n}")
        shutil.rmtree(out_dir, ignore_errors=True)  # left by an interrupted invocation
        cmd = [a.terracut, "run", scene, "--out", out_dir, "--quiet", "--threads", str(rng.choice([1, 2]))]
        if rng.random() < 0.5:
            cmd.append("--slices")
        for s in sets:
            cmd += ["--set", s]
        with open(scene) as fh:
            renders = json.load(fh).get("render", {}).get("enabled", False)  # the key's default
        for s in sets:
            if s.startswith("render.enabled="):
                renders = s.endswith("true")
        problems = check(cmd, out_dir, renders, a.timeout)
        if problems:
            failures += 1
            print(f"run {n}: " + "; ".join(problems) + "\n  " + " ".join(cmd), flush=True)
        elif not os.path.exists(out_dir):
            refused += 1
        shutil.rmtree(out_dir, ignore_errors=True)
    if a.out is None:
        shutil.rmtree(work, ignore_errors=True)
    print(f"random_scenes: {a.runs} runs, {a.runs - refused - failures} ran, {refused} refused with exit 2, "
          f"{failures} failing")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
