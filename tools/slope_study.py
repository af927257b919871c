#!/usr/bin/env python3
"""Speed against error of the slope estimation's window (docs/slope_estimation.md).

Runs `terracut run` on the dome and excavator experiments (particles off, no frames) and on
flat ground (experiments/flat_cut.json) for each window setting, and prints a Markdown table:
rho and depth at the times of issue 11's table, the FEE normal force, and the median phase
times per step from summary.json (slope, carve, paper scope = carve + overlap + slope + fee).
Nothing here is asserted; the numbers are measurements on a shared machine.

  tools/slope_study.py PATH/TO/terracut [OUT_DIR=/tmp/terracut_slope_study] [scene ...]
"""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (label, --set overrides)
SETTINGS = [
    ("wedge (default: margin 3 dx, decay 1/3 reach)", []),
    ("wedge, decay 1/5 reach", ["cutting.slope_decay_fraction=0.2"]),
    ("wedge, decay 1/2 reach", ["cutting.slope_decay_fraction=0.5"]),
    ("wedge, margin 1 dx", ["cutting.slope_margin=1"]),
    ("wedge, margin 6 dx", ["cutting.slope_margin=6"]),
    ("fixed march 3 m, decay 0.5 m (old default)", ["cutting.slope_window=fixed"]),
    ("fixed march 1 m, decay 0.5 m", ["cutting.slope_window=fixed", "cutting.slope_march=1"]),
    ("fixed march 3 m, decay 0.15 m", ["cutting.slope_window=fixed", "cutting.slope_decay=0.15"]),
]

# scene -> (experiment file, extra overrides, sample times for rho [s], time for depth, time for force)
SCENES = {
    "bulldozer_dome": ("bulldozer_dome.json", ["particles.enabled=false"], [0.5, 1.0, 1.3], 1.0, 3.5),
    "excavator_cut": ("excavator_cut.json", ["particles.enabled=false"], [1.0, 2.0, 3.0], 2.0, 3.0),
    "flat_cut": ("flat_cut.json", ["particles.enabled=false"], [0.5, 1.0, 1.5], 1.0, 1.5),
}


def at(steps, t):
    return min(steps, key=lambda s: abs(s["t"] - t))


def run(binary, scene, overrides, out):
    cmd = [binary, "run", os.path.join(HERE, "experiments", scene), "--out", out, "--no-render", "--quiet"]
    for o in overrides:
        cmd += ["--set", o]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "forces.json")) as f:
        forces = json.load(f)
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return forces["steps"], summary


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    out_root = sys.argv[2] if len(sys.argv) > 2 else "/tmp/terracut_slope_study"
    names = sys.argv[3:] or list(SCENES)
    for name in names:
        scene, extra, t_rho, t_depth, t_force = SCENES[name]
        print(f"\n### {name} (particles off)\n")
        print(f"| setting | rho at t = {' / '.join(str(t) for t in t_rho)} s [deg] | depth at {t_depth} s [m] "
              f"| FEE normal at {t_force} s [kN] | slope ms/step | carve ms/step | paper scope ms/step |")
        print("|---|---|---|---|---|---|---|")
        for label, sets in SETTINGS:
            out = os.path.join(out_root, name, str(SETTINGS.index((label, sets))))
            steps, summary = run(binary, scene, extra + sets, out)
            rho = " / ".join(f"{at(steps, t)['fee']['rho_mean_deg']:.1f}" for t in t_rho)
            depth = at(steps, t_depth)["fee"]["depth_mean"]
            normal = at(steps, t_force)["fee"]["normal"] / 1e3
            ph = summary["phases"]
            print(f"| {label} | {rho} | {depth:.3f} | {normal:.1f} | {ph['slope']['median_ms']:.3f} "
                  f"| {ph['carve']['median_ms']:.3f} | {summary['paper_scope_median_ms']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
