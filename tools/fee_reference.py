#!/usr/bin/env python3
"""`terracut fee` against an independent trial-wedge minimum, on random wedges.

The reference is written from docs/model.md section 5 alone, in plain Python (no code shared
with src/cutting/fee.cpp): Eq. 3 gives delta' = tanh(-c1 v_bw) delta, bounded to [-phi, phi]
(the blade's friction bounded by the soil's), and c_a' = tanh(-c1 v_bw) c_a; Eq. 1-2 give F(beta) with McKyes' factors and the surcharge Q + P d (cot rho + cot beta);
beta runs over (0, beta_up), beta_up = min(pi - (delta' + rho + phi), pi - rho), scanned at
20,001 points and refined by golden section around the best; the force is min(F, k_sing d /
d_nominal) clamped at 0, and the cap alone where delta' + rho + phi >= pi - 1e-9. The tool force
components are checked against F: normal F cos delta', tangential F sin delta' + c_a' d / sin
rho (the adhesion term capped at k_sing d / d_nominal).

Each case draws rho, d, alpha, phi, delta, gamma, c, c_a, Q, P and v_bw over their ranges,
zero often (so that each term is also seen alone), and v_bw on both sides of 0 (delta' < 0
included). A case fails when the force differs from the reference by more than 1e-6 of it
(of k_sing d for a force near 0), or a component or delta' disagrees.

  tools/fee_reference.py [--terracut BIN] [--cases 120] [--seed 1]

Prints one line per failing case and a summary line; exit status 0 when every case agrees,
1 when one does not (or `terracut fee` fails), 2 for bad arguments.
"""
import argparse
import json
import math
import os
import random
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def reference(rho, d, alpha, phi, delta, gamma, c, ca, Q, P, v_bw, c1, k_sing, d_nominal):
    """Force per width and delta', c_a' of the wedge (angles in radians)."""
    t = math.tanh(-c1 * v_bw)
    de, cae = max(-phi, min(phi, t * delta)), t * ca
    cap = k_sing * d / d_nominal
    if de + rho + phi >= math.pi - 1e-9:
        return cap, de, cae
    b_max = math.pi - (de + rho + phi)
    b_up = min(b_max, math.pi - rho)
    cot_rho = 1.0 / math.tan(rho)

    def F(b):
        D = math.sin(b_max - b)
        cot_b = 1.0 / math.tan(b)
        n_gamma = (cot_rho + cot_b) * math.sin(alpha + phi + b) / (2.0 * D)
        n_c = math.cos(phi) / (math.sin(b) * D)
        n_q = math.sin(alpha + phi + b) / D
        n_a = -math.cos(rho + phi + b) / (math.sin(rho) * D)
        q = Q + P * d * (cot_rho + cot_b)
        return gamma * d * d * n_gamma + c * d * n_c + q * n_q + cae * d * n_a

    m = 20000
    lo, hi = 1e-9 * b_up, (1.0 - 1e-9) * b_up
    grid = [lo + (hi - lo) * k / m for k in range(m + 1)]
    values = [F(b) for b in grid]
    best = min(range(m + 1), key=lambda k: values[k])
    a, z = grid[max(best - 1, 0)], grid[min(best + 1, m)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(100):
        x1, x2 = z - g * (z - a), a + g * (z - a)
        if F(x1) < F(x2):
            z = x2
        else:
            a = x1
    f_min = min(F(0.5 * (a + z)), values[best])
    return max(0.0, min(f_min, cap)), de, cae


def draw(rng):
    return {
        "rho_deg": rng.uniform(5, 175), "depth": 10 ** rng.uniform(-3, 0.5),
        "alpha_deg": rng.uniform(-60, 60), "phi_deg": rng.uniform(0, 60), "delta_deg": rng.uniform(0, 45),
        "gamma": rng.choice([0.0, 17658.0, rng.uniform(1e3, 3e4)]),
        "c": rng.choice([0.0, 0.0, rng.uniform(0, 5e4)]), "ca": rng.choice([0.0, rng.uniform(0, 2e4)]),
        "Q": rng.choice([0.0, rng.uniform(0, 2e4)]), "q_pressure": rng.choice([0.0, 0.0, rng.uniform(0, 1e4)]),
        "v_bw": rng.choice([-1.0, -0.01, 0.0, 0.003, 0.01, 1.0]),
    }


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--terracut", default=os.path.join(HERE, "build", "terracut"))
    p.add_argument("--cases", type=int, default=120)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)
    if a.cases < 1:
        p.error("--cases must be at least 1")
    if not (os.path.isfile(a.terracut) and os.access(a.terracut, os.X_OK)):
        p.error(f"not an executable file: {a.terracut}")
    rng = random.Random(a.seed)
    c1, k_sing, d_nominal = 100.0, 1e6, 1.0  # terracut fee's defaults
    failures, worst = 0, 0.0
    for n in range(a.cases):
        case = draw(rng)
        cmd = [a.terracut, "fee"] + [x for k, v in case.items() for x in ("--" + k, repr(v))]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"case {n}: terracut fee exited {r.returncode}: {r.stderr.strip()}")
            failures += 1
            continue
        out = json.loads(r.stdout)
        rad = math.radians
        f_ref, de, cae = reference(rad(case["rho_deg"]), case["depth"], rad(case["alpha_deg"]), rad(case["phi_deg"]),
                                   rad(case["delta_deg"]), case["gamma"], case["c"], case["ca"], case["Q"],
                                   case["q_pressure"], case["v_bw"], c1, k_sing, d_nominal)
        f = out["force_per_width"]
        scale = max(abs(f_ref), 1e-6 * k_sing * case["depth"] / d_nominal)
        err = abs(f - f_ref) / scale
        worst = max(worst, err)
        problems = []
        if err > 1e-6:
            problems.append(f"force {f!r} against {f_ref!r} (relative {err:.2e})")
        if abs(math.radians(out["delta_eff_deg"]) - de) > 1e-12:
            problems.append(f"delta' {out['delta_eff_deg']!r} deg against {math.degrees(de)!r}")
        de_out = math.radians(out["delta_eff_deg"])
        normal = f * math.cos(de_out)
        if abs(out["normal_per_width"] - normal) > 1e-9 * max(1.0, abs(normal)):
            problems.append(f"normal {out['normal_per_width']!r} against F cos delta' = {normal!r}")
        adhesion = cae * case["depth"] / math.sin(math.radians(case["rho_deg"]))  # capped in magnitude
        adhesion = math.copysign(min(abs(adhesion), k_sing * case["depth"] / d_nominal), adhesion)
        tangential = f * math.sin(de_out) + adhesion
        if abs(out["tangential_per_width"] - tangential) > 1e-7 * max(1.0, abs(tangential)):
            problems.append(f"tangential {out['tangential_per_width']!r} against {tangential!r}")
        if problems:
            failures += 1
            print(f"case {n} {json.dumps(case)}: " + "; ".join(problems))
    print(f"fee_reference: {a.cases} cases, {failures} failing, largest force difference {worst:.1e} of the force")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
