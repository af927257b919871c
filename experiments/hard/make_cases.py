#!/usr/bin/env python3
"""Writes the hard-case files of experiments/hard/ (one per case): {"expect": ..., "scene": ...}.
The scene is an ordinary terracut scene (run it with `terracut run`, after extracting
"scene", or through tests/app/test_hard_cases.cpp, which runs them all). Expectations:
  finite            every logged number finite, no value repaired (always true)
  budget_tol        relative volume budget error bound, every step
  max_jump_ratio    max_k |F_k - F_(k-1)| / max_k |F_k|: force continuous in time
  max_over_median   max_k |F_k| / median_k |F_k| over steps with active slices (no spike)
  fee_opposes_motion  F_fee . v_tool <= 1e-9 |F_fee| |v_tool| every step
  min_active_steps  steps with active slices at least this (the case really cuts)
  known_failures    {expectation: reason}: measured to fail on this branch; the reason names
                    the change (issue, branch) expected to fix it, or says it is open
"""
import copy, json, math, os

here = os.path.dirname(os.path.abspath(__file__))

BASE = {
    "dt": 0.02, "duration": 0.4,
    "grid": {"dx": 0.1, "min": [-1, -1, -1], "max": [3.5, 1, 0.6]},
    "terrain": {"type": "plane", "height": 0.0},
    "soil": {"phi_deg": 35, "delta_deg": 20, "c": 0, "gamma": 17658},
    "tool": {
        "shape": {"type": "plate", "width": 1.0, "length": 1.0, "thickness": 0.05},
        "pose": {"position": [0, 0, -0.3], "normal": [0.866, 0, 0.5], "width_axis": [0, 1, 0]},
        "motion": {"type": "linear", "velocity": [1, 0, 0]},
    },
    "cutting": {"slice_width": 0.1, "slope_march": 1.0},
    "particles": {"enabled": False},
    "render": {"enabled": False},
}
# Steady cutting advances 0.2 dx per step through uniform soil: the force may change by the
# discretisation of the carved front (one dx row entering a slice changes its depth by at most
# dx / depth = 1/3), so a per-step jump above 0.35 of the peak is a spike. Geometric events
# (first contact with a face, leaving the soil, 10 dx per step) change the wedge by a whole
# step's worth of depth: bound 1.0 there, which still catches a sign flip or blow-up.
STEADY = 0.35
EVENT = 1.0


def case(name, desc, patch, **expect):
    s = copy.deepcopy(BASE)

    def merge(a, b):
        for k, v in b.items():
            if v is None:
                a.pop(k, None)
            elif isinstance(v, dict) and isinstance(a.get(k), dict):
                merge(a[k], v)
            else:
                a[k] = v
    merge(s, patch)
    s["name"] = "hard_" + name
    s["description"] = desc
    e = {"finite": True, "budget_tol": 1e-9, "max_jump_ratio": STEADY, "fee_opposes_motion": True,
         "min_active_steps": 1}
    e.update(expect)
    with open(os.path.join(here, name + ".json"), "w") as f:
        json.dump({"description": desc, "expect": e, "scene": s}, f, indent=2)
        f.write("\n")


def normal(rho_deg):
    r = math.radians(rho_deg)
    return [round(math.sin(r), 6), 0, round(math.cos(r), 6)]


mesh_terrain = lambda p: {"type": "mesh", "path": "assets/" + p, "height": None}

case("grazing", "The cutting edge 0.1 dx below a flat surface: depths of a hundredth of the band.",
     {"tool": {"pose": {"position": [0, 0, -0.01]}}}, max_jump_ratio=EVENT)
case("buried", "A 0.5 m plate fully below the surface (top 0.27 m deep): no free surface over the wedge.",
     {"tool": {"shape": {"length": 0.5}, "pose": {"position": [0, 0, -0.7]}}})
case("vertical_face", "Soil is a block x in [1, 4]: the tool meets a vertical face at x = 1 m.",
     {"terrain": mesh_terrain("vertical_face.obj"), "tool": {"pose": {"position": [0.3, 0, -0.3]}},
      "duration": 0.8}, max_jump_ratio=EVENT)
case("overhang", "The block with a 0.3 m thick shelf over air at x in [0.5, 1]: the tool cuts under the "
     "overhang, then into the face.",
     {"terrain": mesh_terrain("overhang.obj"), "tool": {"pose": {"position": [0.0, 0, -0.5]}}, "duration": 0.8},
     max_jump_ratio=EVENT)
case("leaving_soil", "The tool rises out of the soil (1.5 m/s up): the force falls to zero.",
     {"tool": {"motion": {"velocity": [0.5, 0, 1.5]}}}, max_jump_ratio=EVENT)
case("reaching_grid_end", "The tool cuts from x = 1.5 m to past the grid's end at 3.5 m and beyond.",
     {"tool": {"pose": {"position": [1.5, 0, -0.3]}}, "duration": 2.6},
     max_over_median=1.3,
     known_failures={"max_jump_ratio": "open: the spike before the grid's end is gone (the slope estimator treats the "
                                       "grid's faces as unknown), but the force falls from its peak to 0 in one step "
                                       "(1.00 of it; 0.90 before the continuous slope line) at t = 1.92 s, when the "
                                       "last cells ahead of the edge that are far enough from the tool to be sampled "
                                       "leave the grid and no slice has a slope line"})
case("cliff_edge", "The tool pushes towards a cliff (a step down of 1 m at x = 1.5 m) and over its edge.",
     {"terrain": mesh_terrain("cliff.obj"), "tool": {"pose": {"position": [0.0, 0, -0.3]}}, "duration": 1.6},
     known_failures={"max_jump_ratio": "open (docs/slope_estimation.md section 5, the step down): the force falls "
                                       "smoothly while the window reaches the edge, then alternates between 0 and "
                                       "up to 0.9 of the peak (0.96 per step) once the wedge spans it: one straight "
                                       "slope line cannot describe the edge; alpha falls below -phi (Eq. 1 clamped) "
                                       "or the next window's base lies along L (no active slice)"})
case("rho_near_singular", "rho = 105 deg, just below the singular wedge for phi 35, delta 20.",
     {"tool": {"pose": {"normal": normal(105)}}})
case("rho_past_singular", "rho = 140 deg: past the singularity, the singular resistance k_sing applies.",
     {"tool": {"pose": {"normal": normal(140)}}})
case("slope_up", "The tool cuts into a 25 deg slope rising ahead of it (open OBJ sheet).",
     {"terrain": mesh_terrain("slope_up.obj"), "grid": {"max": [3.5, 1, 2.0]}, "tool": {"pose": {"position": [0, 0, -0.3]}}})
case("slope_down", "The tool cuts along a 25 deg slope falling ahead of it (open OBJ sheet).",
     {"terrain": mesh_terrain("slope_down.obj"), "grid": {"min": [-1, -1, -2.0]},
      "tool": {"pose": {"position": [0, 0, -0.3]}, "motion": {"velocity": [0.9063, 0, -0.4226]}}})
case("fast_tool", "The tool moves 10 dx (1 m) per step.",
     {"tool": {"pose": {"position": [-0.5, 0, -0.3]}, "motion": {"velocity": [50, 0, 0]}}, "duration": 0.06},
     max_jump_ratio=EVENT)
# Until the tip walk's inset adapted to thin plates (edgeBelow, src/cutting/cutting_model.cpp),
# the walk started on the plate's back face, or ran along its front face at SDF ~ 0 where the
# plane fitted to few P_t lay in front of it, in one step of every five: the tip stayed a cell
# up and the force fell by half (0.54-0.56 of the peak per step). Then 0.026: a thin plate's
# P_t are sparse, and in one slice of two steps the lowest lay beyond the walk's two cells,
# which thin tools now pass while the soil in front of the face goes on. Now 0.000.
case("thin_tool", "A plate 0.01 m thick, a tenth of dx.",
     {"tool": {"shape": {"thickness": 0.01}}})
# The same 1 cm cutting plate as the lip of a mesh tool whose box is 0.6 m thick (a top plate
# reaching back, experiments/hard/assets/thin_walled_tool.obj). Until the carve and the tip walk
# were sized by the tool's thinnest wall instead of its box (ToolShape::thinnest), the walk
# missed the edge in two steps of five (jump 0.56 of the peak) and one sub-step of 0.2 dx per
# step let the lip pass vertices (1.3 % less volume removed). Now 0.000.
case("thin_walled_mesh", "A mesh tool of 1 cm plates in a 0.6 m box: its cutting lip is a tenth of dx.",
     {"tool": {"shape": {"type": "mesh", "path": "assets/thin_walled_tool.obj", "width": None, "length": None,
                         "thickness": None}}})
case("sideways", "The tool moves along its width axis (1 m/s in y), not into the soil ahead.",
     {"tool": {"motion": {"velocity": [0, 1, 0]}}, "duration": 0.2, "grid": {"min": [-1, -1, -1], "max": [3.5, 1.5, 0.6]}},
     # The blade does not advance into the soil: its slices are active in the first step only
     # (the soil it starts in), then the force is zero: an event, not steady cutting.
     min_active_steps=0, max_jump_ratio=EVENT)
case("backwards", "The blade moves backwards (-x, away from its front face).",
     {"tool": {"pose": {"position": [1.5, 0, -0.3]}, "motion": {"velocity": [-1, 0, 0]}}},
     min_active_steps=0,
     # Held since the approach gate of issue 12 (docs/wedge_physics.md): no force on a
     # retreating blade.
     )
case("yawed", "The blade yawed 30 deg about the vertical (oblique cutting: the width axis 30 deg off y).",
     {"tool": {"pose": {"width_axis": [0.5, 0.866, 0]}}})
case("rolled", "The blade rolled 20 deg about its direction of travel (one side deeper).",
     {"tool": {"pose": {"width_axis": [0, 0.94, 0.342]}}})
case("vertical_blade", "A vertical blade (rake 90 deg).", {"tool": {"pose": {"normal": [1, 0, 0]}}})
case("spinning", "The blade turns about the vertical at 3 rad/s while it cuts forward.",
     {"tool": {"motion": {"angular_velocity": [0, 0, 3.0]}}})
case("phi_0", "phi = 0: a frictionless soil (with cohesion, so that there is a force).",
     {"soil": {"phi_deg": 0, "c": 2000}})
case("phi_60", "phi = 60 deg.", {"soil": {"phi_deg": 60}})
case("gamma_0", "gamma = 0 (weightless cohesive soil).", {"soil": {"gamma": 0, "c": 3000}})
case("particles_cap_1", "Particles on, at most one.",
     {"particles": {"enabled": True, "max_count": 1, "radius": 0.05}}, budget_tol=0.02)
