#!/usr/bin/python3
"""tools/plot_study.py on studies with nothing to put on log axes: every run but the reference
failed, every error is 0 (repeats of the reference's own settings), and a convergence axis
whose errors are all at round-off. Each must still exit 0 and write its figures. matplotlib
raised "Data has no positive values" on the first two before; the third passed before too
(its axis was drawn empty, now it says why) and guards that panel. Exit 77 (CTest: skipped) where
matplotlib is missing.

  plot_study_no_errors.py PLOT_STUDY_PY WORK_DIR"""
import json
import os
import shutil
import subprocess
import sys

try:
    import matplotlib  # noqa: F401
except ImportError:
    print("matplotlib missing: skipped")
    sys.exit(77)

script, work = sys.argv[1], sys.argv[2]
ref = {"id": "r0", "run": {"grid.dx": 0.1}}
ok_run = {"id": "r0", "status": "ok", "reference": True, "default": False, "pareto": False,
          "overrides": {"grid.dx": 0.1}, "errors": {"force_rms": 0.0},
          "ms_per_step": {"paper_scope": 0.25, "total": 1.0}}
studies = {
    "only_the_reference": {"runs": [ok_run, {"id": "r1", "status": "failed", "error": "grid.dx: -1",
                                             "overrides": {"grid.dx": -1}}], "convergence": []},
    "errors_zero": {"runs": [ok_run, dict(ok_run, id="r1", reference=False)], "convergence": []},
    "round_off_axis": {
        # r1's Pareto error is positive, so that only the convergence figure has nothing to draw.
        "runs": [ok_run, dict(ok_run, id="r1", reference=False, overrides={"grid.dx": 0.2},
                              errors={"force_rms": 0.02})],
        "convergence": [{"axis": "grid.dx", "metric": "force_rms", "fixed": {}, "order": None,
                         "points": [[0.1, 0.0], [0.2, 1e-9]], "points_fitted": 0, "points_at_round_off": 2}]},
}
failures = 0
for name, body in studies.items():
    d = os.path.join(work, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    with open(os.path.join(d, "study.json"), "w") as f:
        json.dump(dict(body, metrics=["force_rms"], pareto_metric="force_rms", pareto_time="paper_scope",
                       reference=ref), f)
    r = subprocess.run([sys.executable, script, d], capture_output=True, text=True)
    want = ["pareto.png"] + (["convergence.png"] if body["convergence"] else [])
    missing = [w for w in want if not os.path.isfile(os.path.join(d, w))]
    if r.returncode != 0 or missing:
        failures += 1
        print(f"{name}: exit {r.returncode}, missing {missing}: {r.stderr.strip().splitlines()[-1:]}")
print(f"plot_study_no_errors: {len(studies)} studies, {failures} failing")
sys.exit(1 if failures else 0)
