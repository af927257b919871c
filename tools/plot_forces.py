#!/usr/bin/python3
"""Figures and key frames of the paper's experiments from terracut's logs.

    /usr/bin/python3 tools/plot_forces.py RUNS_DIR OUT_DIR [name ...]

RUNS_DIR/<name>/forces.json (+ scene.resolved.json) -> OUT_DIR/<name>_forces.png, and a few
key frames from RUNS_DIR/<name>/frames/ downscaled to OUT_DIR/<name>_frame_<t>s.png.
Layouts follow the paper: Figure 4 for the excavator-like cut (names starting "excavator"),
Figure 5 for the bulldozer and dome (names starting "bulldozer", with
RUNS_DIR/<name>_nosurcharge as the no-surcharge comparison); other runs get a generic figure.
Forces act on the tool [N]; moments [N m] (or kN, kN m where stated); angles [deg].
Angles and depths are plotted over the steps with at least one cutting slice only (gaps where
the tool is out of the soil), since their means are undefined there.
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# Key frames copied into OUT_DIR (simulated times [s]) and their width [px].
KEY_TIMES = {"excavator": [1.5, 3.4, 4.0], "bulldozer": [1.5, 3.5, 5.5]}
KEY_FRAME_WIDTH = 640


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


def active_only(steps, values):
    """values where the step has cutting slices, NaN elsewhere (gaps in the plot)."""
    return [v if s["fee"]["slices_active"] > 0 else float("nan") for s, v in zip(steps, values)]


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


def norm(a):
    return math.sqrt(dot(a, a))


def blade_frame_moments(steps, scene):
    """FEE moments about the blade centre (local (0, length/2, 0)) in the blade frame:
    primary = front normal (+z local), secondary = up the blade (+y local), tertiary = width
    axis (+x local). forces.json gives the torque about the tool origin (the centre of the
    cutting edge): M_c = M_o - (c - o) x F."""
    length = scene["tool"]["shape"].get("length", 0.0)
    prim, sec, ter = [], [], []
    for s in steps:
        q = s["tool"]["quat_wxyz"]
        F = s["fee"]["force"]
        M = s["fee"]["torque"]
        y = quat_rotate(q, [0, 1, 0])
        r = [0.5 * length * y[i] for i in range(3)]
        rc = cross(r, F)
        Mc = [M[i] - rc[i] for i in range(3)]
        prim.append(dot(Mc, quat_rotate(q, [0, 0, 1])))
        sec.append(dot(Mc, y))
        ter.append(dot(Mc, quat_rotate(q, [1, 0, 0])))
    return prim, sec, ter


def kilo(values):
    return [v / 1000.0 for v in values]


def robust_ylim(ax, *curves, q=0.02, pad=0.15):
    """Fit the y-axis to the bulk of the data (quantiles q and 1 - q over all curves, padded)
    and say on the axes how many points fall outside and how far: a handful of outlier steps
    (shallow engagement, see results/README.md) would otherwise flatten the whole figure."""
    vals = sorted(v for c in curves for v in c if v == v)
    if len(vals) < 10:
        return
    lo = vals[int(q * (len(vals) - 1))]
    hi = vals[int((1 - q) * (len(vals) - 1))]
    span = max(hi - lo, 1e-9)
    lo, hi = lo - pad * span, hi + pad * span
    if vals[0] >= 0 and lo < 0:
        lo = -0.05 * span
    out = [v for v in vals if v < lo or v > hi]
    if not out:
        return
    ax.set_ylim(lo, hi)
    ax.text(0.99, 0.02, "%d outlier points off scale (range %.3g .. %.3g)" % (len(out), vals[0], vals[-1]),
            transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.3")


def mark_time(ax, t, label):
    ax.axvline(t, color="0.5", lw=0.8, ls="--")
    ax.text(t, 0.98, " " + label, transform=ax.get_xaxis_transform(), va="top", fontsize=8, color="0.35")


def fig_generic(name, forces, scene, out):
    st = forces["steps"]
    t = series(st, "t")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(t, kilo(series(st, "fee", "normal")), label="normal")
    ax[0].plot(t, kilo(series(st, "fee", "tangential")), label="tangential")
    ax[0].set(xlabel="t [s]", ylabel="FEE force on the tool [kN]", title="FEE force")
    ax[0].legend()
    ax[1].plot(t, active_only(st, series(st, "fee", "depth_mean")), label="mean depth")
    ax1b = ax[1].twinx()
    ax1b.plot(t, active_only(st, series(st, "fee", "rho_mean_deg")), "r", label="mean rho")
    ax[1].set(xlabel="t [s]", ylabel="mean depth d [m]", title="depth and rho")
    ax1b.set_ylabel("mean rho [deg]", color="r")
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def joint_switch_time(scene):
    """First rate change of the base joint after t = 0 (3.5 s in the paper's experiment)."""
    try:
        rates = scene["tool"]["motion"]["joints"][0]["rates"]
        return rates[1]["t"] if len(rates) > 1 else None
    except (KeyError, IndexError):
        return None


def fig_excavator(name, forces, scene, out):
    st = forces["steps"]
    t = series(st, "t")
    ts = joint_switch_time(scene)
    fig, ax = plt.subplots(2, 2, figsize=(12, 7.5))
    a = ax[0][0]
    fn, ft = kilo(series(st, "fee", "normal")), kilo(series(st, "fee", "tangential"))
    a.plot(t, fn, label="normal (w_s F cos delta', resists the cut)")
    a.plot(t, ft, label="tangential (along the blade, + = up)")
    a.axhline(0, color="k", lw=0.5)
    robust_ylim(a, fn, ft)
    a.set(xlabel="t [s]", ylabel="FEE force on the blade [kN]", title="(a) FEE forces acting on the blade")
    a.legend(loc="upper left", fontsize=8)
    a = ax[0][1]
    dm = active_only(st, series(st, "fee", "depth_mean"))
    a.plot(t, dm, "C0")
    robust_ylim(a, dm)
    a.set(xlabel="t [s]", title="(b-top) tool depth and tool/soil angle rho (means over slices)")
    a.set_ylabel("mean depth d [m]", color="C0")
    b = a.twinx()
    rm = active_only(st, series(st, "fee", "rho_mean_deg"))
    b.plot(t, rm, "C3")
    b.set_ylabel("mean rho [deg]", color="C3")
    b.set_ylim(0, 180)
    a = ax[1][0]
    a.plot(t, active_only(st, series(st, "fee", "delta_eff_mean_deg")), "C2")
    a.axhline(0, color="k", lw=0.5)
    a.set(xlabel="t [s]", ylabel="mean delta' [deg]",
          title="(b-bottom) effective tool/soil friction delta' (Eq. 3)")
    a = ax[1][1]
    v = series(st, "tool", "velocity")
    for i, c in enumerate("xyz"):
        a.plot(t, [x[i] for x in v], label="v_" + c)
    a.axhline(0, color="k", lw=0.5)
    a.set(xlabel="t [s]", ylabel="velocity [m/s]", title="(c) blade tip velocity (world frame)")
    a.legend(fontsize=8)
    if ts is not None:
        for row in ax:
            for a in row:
                mark_time(a, ts, "boom stops")
    fig.suptitle(name + ": flat 5 m x 5 m blade in an excavator-like motion (cf. paper Fig. 4)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_dome(name, forces, scene, out, nosur):
    st = forces["steps"]
    t = series(st, "t")
    fig, ax = plt.subplots(2, 2, figsize=(12, 7.5))
    a = ax[0][0]
    a.plot(t, kilo(series(st, "fee", "normal")), label="FEE normal")
    a.plot(t, kilo(series(st, "fee", "tangential")), label="FEE tangential")
    pf = series(st, "particles", "tool_force")
    a.plot(t, kilo([norm(f) for f in pf]), label="|particle-blade contact force|")
    sf = series(st, "surcharge", "force")
    a.plot(t, kilo([-f[2] for f in sf]), "k:", label="surcharge: particle weight on the wedges")
    a.set(xlabel="t [s]", ylabel="force [kN]", title="(a) forces on the blade and surcharge from particles")
    a.legend(loc="upper left", fontsize=8)
    a = ax[0][1]
    a.plot(t, active_only(st, series(st, "fee", "depth_mean")), "C0")
    a.set(xlabel="t [s]", title="(b-top) mean tool depth and tool/soil angle rho")
    a.set_ylabel("mean depth d [m]", color="C0")
    b = a.twinx()
    b.plot(t, active_only(st, series(st, "fee", "rho_mean_deg")), "C3")
    b.set_ylabel("mean rho [deg]", color="C3")
    a = ax[1][0]
    a.plot(t, kilo(series(st, "fee", "normal")), label="with surcharge (particles on)")
    if nosur is not None:
        a.plot(series(nosur["steps"], "t"), kilo(series(nosur["steps"], "fee", "normal")),
               label="without surcharge (particles off)")
    a.set(xlabel="t [s]", ylabel="FEE normal force [kN]", title="(b-bottom) FEE normal force: surcharge effect")
    a.legend(loc="upper left", fontsize=8)
    p, s, q = blade_frame_moments(st, scene)
    a = ax[1][1]
    a.plot(t, kilo(p), label="primary (about the blade normal)")
    a.plot(t, kilo(s), label="secondary (about the axis up the blade)")
    a.plot(t, kilo(q), label="tertiary (about the width axis)")
    a.axhline(0, color="k", lw=0.5)
    a.set(xlabel="t [s]", ylabel="moment [kN m]", title="(c) FEE moments about the blade centre (blade frame)")
    a.legend(loc="upper left", fontsize=8)
    fig.suptitle(name + ": bulldozer blade driven into the side of a dome (cf. paper Fig. 5)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def key_frames(runs, name, scene, outdir, times):
    """Downscaled copies of the frames nearest to the given times (frame k is step
    k * render.every; frame 0 is t = 0)."""
    frames = os.path.join(runs, name, "frames")
    if not os.path.isdir(frames):
        return
    every = scene["render"]["every"]
    dt = scene["dt"]
    for t in times:
        k = int(round(t / (dt * every)))
        src = os.path.join(frames, "frame_%05d.png" % k)
        if not os.path.exists(src):
            continue
        img = plt.imread(src)
        h, w = img.shape[:2]
        step = max(1, w // KEY_FRAME_WIDTH)
        # Box filter (mean of step x step pixels) rather than striding: no aliasing.
        hh, ww = h // step * step, w // step * step
        small = img[:hh, :ww].reshape(hh // step, step, ww // step, step, -1).mean(axis=(1, 3))
        small = small.clip(0.0, 1.0)
        dst = os.path.join(outdir, "%s_frame_%.1fs.png" % (name, t))
        plt.imsave(dst, small)
        print("key frame:", dst)


def main():
    runs, outdir = sys.argv[1], sys.argv[2]
    names = sys.argv[3:] or sorted(os.listdir(runs))
    os.makedirs(outdir, exist_ok=True)
    for name in names:
        if name.endswith("_nosurcharge"):
            continue
        forces, scene = load(runs, name)
        out = os.path.join(outdir, name + "_forces.png")
        kind = None
        if name.startswith("excavator"):
            kind = "excavator"
            fig_excavator(name, forces, scene, out)
        elif name.startswith("bulldozer"):
            kind = "bulldozer"
            ns = os.path.join(runs, name + "_nosurcharge")
            nosur = load(runs, name + "_nosurcharge")[0] if os.path.isdir(ns) else None
            fig_dome(name, forces, scene, out, nosur)
        else:
            fig_generic(name, forces, scene, out)
        print("figure:", out)
        if kind:
            key_frames(runs, name, scene, outdir, KEY_TIMES[kind])


if __name__ == "__main__":
    main()
