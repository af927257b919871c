#!/usr/bin/env python3
"""Mutation testing of the model code: seed one small fault at a time, rebuild only what it
needs, run the test executables that cover it, restore the file, report killed / survived.

Each mutant changes a single physical constant, formula or limit in src/levelset, src/cutting,
src/particles or src/sim by a few percent (a .cpp file only, so that exactly one object is
recompiled). A mutant is KILLED when at least one of its test executables exits non-zero
(a failed check) or times out; it SURVIVES when all of them pass. A mutant whose text is not
found (the code moved on) is reported as "stale" and skipped.

Usage (from the repository root, after `cmake -S . -B build` and a first build):
  tools/mutate.py                       # all mutants, build/ for library and tests
  tools/mutate.py --only M01,M04        # a subset
  tools/mutate.py --test-build OLD=DIR --test-build NEW=build
                                        # run the test executables of several build folders
                                        # (each linking this tree's libterracut_core.a, e.g.
                                        # the tests of an older commit) against every mutant:
                                        # one verdict column per folder, one rebuild per mutant
  tools/mutate.py --markdown out.md     # also write the table as Markdown

The file is restored after every mutant (also on Ctrl-C), and the library is rebuilt from the
restored sources at the end, so the build folder is left as it was.
"""
import argparse
import os
import pathlib
import signal
import subprocess
import sys
import time

# test_sim without the end-to-end `terracut run` cases (output layout, bad input, determinism):
# they re-run what the other sim tests check and take most of the executable's time.
SIM = ["--test-case-exclude=terracut run*"]

# id, file, original text (must occur exactly once), mutated text, what it changes, tests.
# tests: executables (in the test build folder) with optional doctest arguments.
MUTANTS = [
    ("M01", "src/cutting/fee.cpp",
     "* s_apb / (2.0 * D);", "* s_apb / (2.1 * D);",
     "FEE Eq. 2a: N_gamma 5% low (its 1/2 factor)", [("test_cutting", [])]),
    ("M02", "src/cutting/fee.cpp",
     "r.N_c = std::cos(soil.phi) / (std::sin(beta) * D);",
     "r.N_c = 1.05 * std::cos(soil.phi) / (std::sin(beta) * D);",
     "FEE Eq. 2a: cohesion factor N_c +5%", [("test_cutting", [])]),
    ("M03", "src/cutting/fee.cpp",
     "r.normal_per_width = F * std::cos(r.delta_eff);",
     "r.normal_per_width = F * std::cos(1.05 * r.delta_eff);",
     "normal force F cos(delta'): delta' 5% too large", [("test_cutting", [])]),
    # applicationPoint: the force's resultant x up the contact from the tip (rec.centre, the
    # contact's midpoint, no longer carries the moment arm since the per-term levers).
    ("M04", "src/cutting/cutting_model.cpp",
     "return frame.to3D(index, g.tip + x * up) + stripOffset(frame, index) * frame.width_axis;",
     "return frame.to3D(index, g.tip + 1.06 * x * up) + stripOffset(frame, index) * frame.width_axis;",
     "application point: its lever up the blade from the tip 6% long (moment arm)", [("test_cutting", [])]),
    # The shared march (marchShared) weighs the samples of every slice the cutting model fits;
    # estimate(index, window) is its per-slice reference.
    ("M05", "src/cutting/slope_estimation.cpp",
     "std::exp(-dist / windows_[size_t(k - k_min)].decay));",
     "std::exp(-dist / (1.05 * windows_[size_t(k - k_min)].decay)));",
     "slope estimation: decay length of the sample weights +5%", [("test_cutting", [])]),
    ("M06", "src/cutting/slicing.cpp",
     "return std::max(0.0, hi - lo);", "return std::max(0.0, 1.03 * (hi - lo));",
     "slicing: slice overlap width +3%", [("test_cutting", [])]),
    ("M07", "src/levelset/terrain.cpp",
     "R_((r * r + H * H) / (2.0 * H))", "R_((r * r + H * H) / (2.1 * H))",
     "dome terrain: sphere radius of the cap 5% small", [("test_levelset", [])]),
    ("M08", "src/levelset/volume.cpp",
     "total += double(ni) * nj * nk * vertexVolume(", "total += 1.02 * double(ni) * nj * nk * vertexVolume(",
     "volume: all-soil blocks counted 2% large", [("test_levelset", []), ("test_sim", SIM)]),
    ("M09", "src/levelset/carve.cpp",
     "result.removed_volume += dv;", "result.removed_volume += 1.02 * dv;",
     "carve: removed volume reported 2% large", [("test_levelset", []), ("test_sim", SIM)]),
    # surchargeProfiles: the per-slice load profile Q(beta) the simulation feeds to the FEE.
    ("M10", "src/particles/surcharge.cpp",
     "per_bin[slices[size_t(n)].index][size_t(k)] += c.force.dot(down) / fr[size_t(n)].width;",
     "per_bin[slices[size_t(n)].index][size_t(k)] += 1.04 * c.force.dot(down) / fr[size_t(n)].width;",
     "surcharge Q per slice 4% large", [("test_particles", []), ("test_sim", SIM)]),
    ("M11", "src/particles/particle_system.cpp",
     "particle_volume_ = 4.0 / 3.0 * std::numbers::pi * r * r * r;",
     "particle_volume_ = 4.1 / 3.0 * std::numbers::pi * r * r * r;",
     "particle volume 4/3 pi r^3 2.5% large", [("test_particles", []), ("test_sim", SIM)]),
    ("M12", "src/sim/dynamic_tool.cpp",
     "applied_torque_ = boundedMotor(-(inv_inertia.inverse() * w_free) / dt, torque_com);",
     "applied_torque_ = boundedMotor(-(inv_inertia.inverse() * w_free) / dt, 1.05 * torque_com);",
     "dynamic tool: soil moment bound 5% large", [("test_sim", SIM)]),
    ("M13", "src/sim/dynamic_tool.cpp",
     "applied_force_ = boundedMotor(-m * v_free / dt, resist_force_);",
     "applied_force_ = boundedMotor(-m * v_free / dt, 1.04 * resist_force_);",
     "dynamic tool: soil force bound 4% large", [("test_sim", SIM)]),
    ("M14", "src/sim/dynamic_tool.cpp",
     "const Vec3 torque_com = resist_torque_ + arm.cross(resist_force_);",
     "const Vec3 torque_com = resist_torque_ + 0.95 * arm.cross(resist_force_);",
     "dynamic tool: FEE moment moved to the centre of mass with a 5% short arm", [("test_sim", SIM)]),
    ("M15", "src/sim/dynamic_tool.cpp",
     "config_.drive_torque + ext_torque_ + arm.cross(ext_force_);",
     "config_.drive_torque + ext_torque_ + 0.95 * arm.cross(ext_force_);",
     "dynamic tool: external load moved to the centre of mass with a 5% short arm", [("test_sim", SIM)]),
    ("M16", "src/cutting/fee.cpp",
     "return speed >= floor ? v_b : Vec2(v_b * (floor / speed));",
     "return speed >= floor ? v_b : Vec2(v_b * (0.3 * floor / speed));",
     "dynamic tool at rest: incipient speed of an attempted motion 0.3x", [("test_cutting", []), ("test_sim", SIM)]),
    ("M17", "src/cutting/fee.cpp",
     "const double w = t * t * (3.0 - 2.0 * t);",
     "const double w = t >= 1.0 ? 1.0 : 0.0;",
     "static decomposition at the pole: a hard switch to the fixed point instead of the blend",
     [("test_cutting", [])]),
    ("M18", "src/cutting/cutting_model.cpp",
     "v_eq3 = incipientVelocity(frame.dirTo2D(v_try), soil_.c1);",
     "v_eq3 = frame.dirTo2D(v_try);",
     "dynamic tool at rest: the attempted motion without the incipient speed", [("test_cutting", []), ("test_sim", SIM)]),
    ("M19", "src/cutting/slope_estimation.cpp",
     "margin_cells * dx * std::clamp(sin_rho, 0.0, 1.0)",
     "margin_cells * dx",
     "wedge window: the margin measured from the tool plane (m dx) instead of along the slope line (m dx sin rho)",
     [("test_cutting", [])]),
    ("M20", "src/particles/surcharge.cpp",
     "c[k] = c[k - 1] + std::max(0.0, load);",
     "c[k] = c[k - 1] + load;",
     "surcharge: a bin whose contacts pull on the surface kept as a negative load (no lower bound)",
     [("test_particles", [])]),
]

TIMEOUT_S = 600


def run(cmd, cwd=None, timeout=None):
    t0 = time.time()
    try:
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, timeout=timeout)
        return p.returncode, p.stdout, time.time() - t0
    except subprocess.TimeoutExpired as e:
        return None, (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or ""), time.time() - t0


def first_failure(output):
    """The first failed check and the test case it belongs to, shortened."""
    case = ""
    for line in output.splitlines():
        if "TEST CASE:" in line:
            case = line.split("TEST CASE:", 1)[1].strip()[:70]
        if "ERROR:" in line or "FATAL" in line:
            check = line.split("ERROR:", 1)[-1].strip()[:90]
            return (case + ": " + check) if case else check
    return ""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = pathlib.Path(__file__).resolve().parent.parent
    ap.add_argument("--src", default=str(root), help="source tree the mutants are applied to")
    ap.add_argument("--build", default=None, help="build folder of --src (default SRC/build)")
    ap.add_argument("--test-build", action="append", default=[],
                    help="LABEL=DIR: a build folder holding test executables (repeatable; default: --build)")
    ap.add_argument("--only", default="", help="comma-separated mutant ids")
    ap.add_argument("--markdown", default="", help="write the result table to this file")
    ap.add_argument("--label", default="", help="label for the table heading")
    ap.add_argument("-j", default="2")
    args = ap.parse_args()
    src = pathlib.Path(args.src).resolve()
    build = pathlib.Path(args.build or src / "build").resolve()
    test_builds = []
    for tb in args.test_build or [f"tests={build}"]:
        label, _, d = tb.rpartition("=")
        test_builds.append((label or d, pathlib.Path(d).resolve()))
    only = set(x for x in args.only.split(",") if x)
    mutants = [m for m in MUTANTS if not only or m[0] in only]

    state = {"path": None, "text": None}

    def restore():
        if state["path"] is not None:
            state["path"].write_text(state["text"])
            state["path"] = None

    def on_signal(signum, frame):
        restore()
        sys.exit(130)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    rows = []
    labels = [l for l, _ in test_builds]
    try:
        for mid, rel, old, new, what, tests in mutants:
            path = src / rel
            text = path.read_text()
            if text.count(old) != 1:
                rows.append((mid, rel, what, {l: ("stale", "") for l in labels}, 0.0))
                print(f"{mid} stale: text found {text.count(old)} times in {rel}", flush=True)
                continue
            t0 = time.time()
            state["path"], state["text"] = path, text
            path.write_text(text.replace(old, new))
            exes = [t for t, _ in tests]
            verdicts = {}
            rc, out, _ = run(["cmake", "--build", str(build), "-j", args.j, "--target", "terracut_core", "terracut"])
            if rc != 0:
                restore()
                rows.append((mid, rel, what, {l: ("build error", first_failure(out)) for l in labels}, time.time() - t0))
                print(f"{mid} build error\n{out[-2000:]}", flush=True)
                continue
            for label, tb in test_builds:
                rc, out, _ = run(["cmake", "--build", str(tb), "-j", args.j, "--target", *exes])
                if rc != 0:
                    verdicts[label] = ("build error", first_failure(out) or out[-200:])
                    continue
                verdict, detail = "survived", ""
                for exe, extra in tests:
                    # abort at the first failed assertion: one is enough to kill the mutant
                    rc, out, dt = run([str(tb / exe), "--abort-after=1", "--no-colors", *extra],
                                      cwd=str(tb), timeout=TIMEOUT_S)
                    if rc is None:
                        verdict, detail = "killed", f"{exe}: timeout after {TIMEOUT_S} s"
                        break
                    if rc != 0:
                        verdict, detail = "killed", f"{exe}: {first_failure(out)}"
                        break
                verdicts[label] = (verdict, detail)
            restore()
            rows.append((mid, rel, what, verdicts, time.time() - t0))
            print(f"{mid} ({time.time() - t0:.0f} s) {what}: " +
                  "; ".join(f"{l} {v[0]} {v[1]}" for l, v in verdicts.items()), flush=True)
    finally:
        restore()
        # leave the builds as the restored sources say
        run(["cmake", "--build", str(build), "-j", args.j, "--target", "terracut_core", "terracut"])

    lines = [f"### Mutation run{(': ' + args.label) if args.label else ''}", ""]
    for l in labels:
        killed = sum(1 for r in rows if r[3][l][0] == "killed")
        counted = sum(1 for r in rows if r[3][l][0] in ("killed", "survived"))
        lines.append(f"- {l}: {killed} of {counted} mutants killed")
    lines += ["", "| id | file | fault | " + " | ".join(labels) + " | s |",
              "|---|---|---|" + "---|" * len(labels) + "---|"]
    for mid, rel, what, verdicts, dt in rows:
        cells = []
        for l in labels:
            v, d = verdicts[l]
            cells.append(v + (f" ({d.replace('|', '/')})" if d and v != "survived" else ""))
        lines.append(f"| {mid} | {rel} | {what} | " + " | ".join(cells) + f" | {dt:.0f} |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
