"""Linearised bias from the logged start at the truth, and the Jacobian's step sensitivity."""

# A one-off measurement script: its report lines are long f-strings, kept whole to read.
# ruff: noqa: E501, E702

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

import codesign.robot.identify as ident
from codesign.app.hardware.commissioning import draw_true_body
from codesign.design.spec import load_morphology
from codesign.parts.mapping import map_design
from codesign.robot.identify import (
    _initial_parameters,
    _Problem,
    _standard_errors,
    _x0,
    prepare_runs,
    read_log_folders,
)
from codesign.robot.protocol import SHORT, step_postures_deg

out = Path("runs/diag")
target = load_morphology("docs/identify/design.toml")
truth = draw_true_body(map_design(target, mould_policy="joint"), 1)
logs = read_log_folders([out / "logs" / s.name for s in SHORT])
runs = prepare_runs(logs, truth)
q_true = [np.radians(step_postures_deg(truth, s)[0]) for s in SHORT]
runs_true = [dataclasses.replace(r, q0_rad=q) for r, q in zip(runs, q_true, strict=False)]
d = np.load(out / "diag1.npz")
rA, rB = d["rA"], d["rB"]
pB = _Problem(truth, logs, runs_true, True, 2)
params = _initial_parameters(pB.design, pB.base, {0}, ("stiffness", "damping", "friction"))
x0 = _x0(params, pB.base)
# The errors of the fit from the first logged row (before the start was fitted):
#   git show 992d045:docs/identify/validation_seed1.json > runs/diag/before.json
val = json.load(open("runs/diag/before.json"))
rows = {(r["kind"], r["joint"]): r for r in val["joints"]}
actual = np.array(
    [np.log(rows[(p.kind, p.label)]["estimate"] / rows[(p.kind, p.label)]["true"]) for p in params]
)
res = {}
for step in (0.01, 0.003):
    t0 = time.time()
    ident._STEP_LOG = step
    ident._STEP_ABS = 10 * step
    J, _ = pB.jacobian(params, x0)  # the body columns (the start held at the truth)
    cov, se = _standard_errors(J)
    # friction coordinate is absolute (10 mNm units): convert to relative
    rel_se = np.array(
        [
            s * ident._FRICTION_SCALE_NM / (xi * ident._FRICTION_SCALE_NM) if p.absolute else s
            for p, s, xi in zip(params, se, x0, strict=False)
        ]
    )
    bias = -cov @ (J.T @ (rA - rB))
    rel_bias = np.array([b / xi if p.absolute else b for p, b, xi in zip(params, bias, x0, strict=False)])
    res[step] = (J, rel_se, rel_bias)
    print(f"step {step}: {time.time() - t0:.0f}s")
    for kind in ("stiffness", "damping", "friction"):
        sel = [i for i, p in enumerate(params) if p.kind == kind]
        print(
            f"  {kind}: median rel SE {np.median(rel_se[sel]):.2e}; median |predicted start bias| {np.median(np.abs(rel_bias[sel])):.2e}; median |actual err| {np.median(np.abs(actual[sel])):.2e}; corr(pred, actual) {np.corrcoef(rel_bias[sel], actual[sel])[0, 1]:.2f}"
        )
J1, s1, _ = res[0.01]
J2, s2, _ = res[0.003]
for kind in ("stiffness", "damping", "friction"):
    sel = [i for i, p in enumerate(params) if p.kind == kind]
    print(
        f"  {kind}: SE ratio step .003/.01 median {np.median(s2[sel] / s1[sel]):.3f} min {np.min(s2[sel] / s1[sel]):.3f} max {np.max(s2[sel] / s1[sel]):.3f}"
    )
np.savez(out / "diag2.npz", J1=J1, J2=J2, actual=actual)
