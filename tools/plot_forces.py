#!/usr/bin/python3
"""Figures of the paper's experiments from terracut's force logs.

    /usr/bin/python3 tools/plot_forces.py RUNS_DIR OUT_DIR [name ...]

RUNS_DIR/<name>/forces.json (+ scene.resolved.json) -> OUT_DIR/<name>_forces.png.
Layouts follow the paper: Figure 4 for the excavator-like cut, Figure 5 for the bulldozer
and dome (with RUNS_DIR/bulldozer_dome_nosurcharge as the no-surcharge comparison).
Forces act on the tool [N]; moments [N m]; angles [deg].
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(runs, name):
    d = os.path.join(runs, name)
    with open(os.path.join(d, "forces.json")) as f:
        forces = json.load(f)
    with open(os.path.join(d, "scene.resolved.json")) as f:
        scene = json.load(f)
    return forces, scene


def series(steps, *path):
    out = []
    for s in steps:
        v = s
        for p in path:
            v = v[p]
        out.append(v)
    return out


def quat_rotate(q, v):
    w, x, y, z = q
    # v' = q v q*
    tx = 2 * (y * v[2] - z * v[1])
    ty = 2 * (z * v[0] - x * v[2])
    tz = 2 * (x * v[1] - y * v[0])
    return [v[0] + w * tx + (y * tz - z * ty),
            v[1] + w * ty + (z * tx - x * tz),
            v[2] + w * tz + (x * ty - y * tx)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def blade_frame_moments(steps, scene):
    """Moments about the blade centre in the blade frame: primary = normal (+z local),
    secondary = up the blade (+y local), tertiary = width axis (+x local)."""
    length = scene["tool"]["shape"].get("length", 0.0)
    prim, sec, ter = [], [], []
    for s in steps:
        q = s["tool"]["quat_wxyz"]
        o = s["tool"]["position"]
        F = s["fee"]["force"]
        M = s["fee"]["torque"]
        y = quat_rotate(q, [0, 1, 0])
        c = [o[i] + 0.5 * length * y[i] for i in range(3)]
        r = [c[i] - o[i] for i in range(3)]
        rc = cross(r, F)
        Mc = [M[i] - rc[i] for i in range(3)]
        prim.append(dot(Mc, quat_rotate(q, [0, 0, 1])))
        sec.append(dot(Mc, y))
        ter.append(dot(Mc, quat_rotate(q, [1, 0, 0])))
    return prim, sec, ter


def fig_generic(name, forces, scene, out):
    st = forces["steps"]
    t = series(st, "t")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(t, series(st, "fee", "normal"), label="normal")
    ax[0].plot(t, series(st, "fee", "tangential"), label="tangential")
    for i, c in enumerate("xyz"):
        ax[0].plot(t, [f[i] for f in series(st, "fee", "force")], "--", label="F" + c)
    ax[0].set(xlabel="t [s]", ylabel="force on tool [N]", title="FEE force")
    ax[0].legend()
    ax[1].plot(t, series(st, "fee", "depth_mean"), label="mean depth [m]")
    ax1b = ax[1].twinx()
    ax1b.plot(t, series(st, "fee", "rho_mean_deg"), "r", label="mean rho [deg]")
    ax[1].set(xlabel="t [s]", ylabel="depth [m]", title="depth and rho")
    ax1b.set_ylabel("rho [deg]")
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_excavator(name, forces, scene, out):
    st = forces["steps"]
    t = series(st, "t")
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax[0][0].plot(t, series(st, "fee", "normal"), label="normal")
    ax[0][0].plot(t, series(st, "fee", "tangential"), label="tangential")
    ax[0][0].axhline(0, color="k", lw=0.5)
    ax[0][0].set(xlabel="t [s]", ylabel="force [N]", title="(a) FEE forces on the blade")
    ax[0][0].legend()
    a = ax[0][1]
    a.plot(t, series(st, "fee", "depth_mean"), label="depth")
    a.set(xlabel="t [s]", ylabel="mean depth [m]", title="(b-top) depth and rho")
    b = a.twinx()
    b.plot(t, series(st, "fee", "rho_mean_deg"), "r", label="rho")
    b.set_ylabel("rho [deg]", color="r")
    ax[1][0].plot(t, series(st, "fee", "delta_eff_mean_deg"))
    ax[1][0].axhline(0, color="k", lw=0.5)
    ax[1][0].set(xlabel="t [s]", ylabel="delta' [deg]", title="(b-bottom) effective tool/soil friction delta'")
    v = series(st, "tool", "velocity")
    for i, c in enumerate("xyz"):
        ax[1][1].plot(t, [x[i] for x in v], label="v" + c)
    ax[1][1].set(xlabel="t [s]", ylabel="velocity [m/s]", title="(c) blade tip velocity (world)")
    ax[1][1].legend()
    fig.suptitle(name + ": flat blade in an excavator-like motion (paper Fig. 4)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_dome(name, forces, scene, out, nosur):
    st = forces["steps"]
    t = series(st, "t")
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    a = ax[0][0]
    a.plot(t, series(st, "fee", "normal"), label="FEE normal")
    a.plot(t, series(st, "fee", "tangential"), label="FEE tangential")
    pf = series(st, "particles", "tool_force")
    a.plot(t, [math.sqrt(dot(f, f)) for f in pf], label="|particle contact force|")
    a.set(xlabel="t [s]", ylabel="force [N]", title="(a) forces on the blade and surcharge")
    b = a.twinx()
    b.plot(t, series(st, "surcharge", "Q_mean"), "k:", label="Q mean")
    b.set_ylabel("mean surcharge Q [N/m]")
    a.legend(loc="upper left")
    a = ax[0][1]
    a.plot(t, series(st, "fee", "depth_mean"))
    a.set(xlabel="t [s]", ylabel="mean depth [m]", title="(b-top) mean depth and rho")
    b = a.twinx()
    b.plot(t, series(st, "fee", "rho_mean_deg"), "r")
    b.set_ylabel("mean rho [deg]", color="r")
    a = ax[1][0]
    a.plot(t, series(st, "fee", "normal"), label="with surcharge")
    if nosur is not None:
        a.plot(series(nosur["steps"], "t"), series(nosur["steps"], "fee", "normal"), label="without surcharge")
    a.set(xlabel="t [s]", ylabel="FEE normal force [N]", title="(b-bottom) normal force, surcharge effect")
    a.legend()
    p, s, q = blade_frame_moments(st, scene)
    ax[1][1].plot(t, p, label="primary (blade normal)")
    ax[1][1].plot(t, s, label="secondary (up the blade)")
    ax[1][1].plot(t, q, label="tertiary (width axis)")
    ax[1][1].set(xlabel="t [s]", ylabel="moment [N m]", title="(c) FEE moments about the blade centre")
    ax[1][1].legend()
    fig.suptitle(name + ": bulldozer blade driven into a dome (paper Fig. 5)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    runs, outdir = sys.argv[1], sys.argv[2]
    names = sys.argv[3:] or sorted(os.listdir(runs))
    os.makedirs(outdir, exist_ok=True)
    for name in names:
        if name.endswith("_nosurcharge"):
            continue
        forces, scene = load(runs, name)
        out = os.path.join(outdir, name + "_forces.png")
        if name.startswith("excavator"):
            fig_excavator(name, forces, scene, out)
        elif name.startswith("bulldozer"):
            ns = os.path.join(runs, name + "_nosurcharge")
            nosur = load(runs, name + "_nosurcharge")[0] if os.path.isdir(ns) else None
            fig_dome(name, forces, scene, out, nosur)
        else:
            fig_generic(name, forces, scene, out)
        print("figure:", out)


if __name__ == "__main__":
    main()
