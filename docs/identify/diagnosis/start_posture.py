"""Diagnosis of the identification's SE: residuals at the TRUE body, seed 1, short protocol."""

# A one-off measurement script: its report lines are long f-strings, kept whole to read.
# ruff: noqa: E501, E702

import dataclasses
import time
from pathlib import Path

import numpy as np

from codesign.app.hardware.commissioning import draw_true_body
from codesign.design.spec import load_morphology
from codesign.parts.mapping import map_design
from codesign.robot.identify import _Problem, prepare_runs, read_log_folders
from codesign.robot.protocol import SHORT, simulate_protocol, step_design, step_postures_deg
from codesign.sim.simulate import acquire

out = Path("runs/diag")
target = load_morphology("docs/identify/design.toml")
build = map_design(target, mould_policy="joint")
truth = draw_true_body(build, 1)
t0 = time.time()
folders = simulate_protocol(truth, out / "logs", SHORT, nthread=2)
logs = read_log_folders(folders)
runs = prepare_runs(logs, truth)
print("runs", [r.source for r in runs], [r.channels.shape for r in runs])
q_true = [np.radians(step_postures_deg(truth, s)[0]) for s in SHORT]
exact = [acquire(step_design(truth, s), n_classes=1, quantized=False, nthread=2) for s in SHORT]
exact_j = [e.data[0, 0].reshape(-1, e.data.shape[-1])[:, :17] for e in exact]
for r, q, e in zip(runs, q_true, exact, strict=False):
    print(
        "q0 logged - true [deg]",
        np.round(np.degrees(r.q0_rad - q), 4),
        "max",
        np.degrees(np.abs(r.q0_rad - q)).max(),
    )
    print("acquire initial_qpos - posture", np.abs(e.initial_qpos_rad[0] - q).max())
runs_true = [dataclasses.replace(r, q0_rad=q) for r, q in zip(runs, q_true, strict=False)]
pA = _Problem(truth, logs, runs, True, 2)
pB = _Problem(truth, logs, runs_true, True, 2)
rA = pA.residuals([], [np.zeros(0)])[0]
rB = pB.residuals([], [np.zeros(0)])[0]
sig = pA.sigma
nch = len(sig)
print("channels", pA.channel_names, "sigma", sig)


def split(r):
    out = []
    i = 0
    for t in pA.targets:
        out.append(r[i : i + t.size].reshape(t.shape))
        i += t.size
    return out


N = rA.size
print(
    f"N={N} chi2 truth logged-start {rA @ rA:.1f} ({rA @ rA / N:.3f}/res)  true-start {rB @ rB:.1f} ({rB @ rB / N:.3f}/res)"
)
# pure sensor noise: logged - exact (joints only), and model error: exact - replay(true start)
for k, (r, e) in enumerate(zip(runs, exact_j, strict=False)):
    n = min(len(e), r.channels.shape[0])
    noise = (r.channels[:n, :17] - e[:n]) / sig[:17]
    simB = split(rB)[k][:n, :17] + pB.targets[k][:n, :17]  # sim/sigma
    model_err = e[:n] / sig[:17] - simB
    print(
        f"run{k}: n={n} sensor noise chi2/res {np.mean(noise**2):.3f}; model err (exact - replay true start) chi2/res {np.mean(model_err**2):.4f} max {np.abs(model_err).max():.3f} sigma"
    )
    # start effect
    dAB = split(rA)[k] - split(rB)[k]
    print(
        f"run{k}: start effect (replay logged start - true start) rms {np.sqrt(np.mean(dAB**2)):.3f} sigma, per-res chi2 increase A-B {np.mean(split(rA)[k] ** 2) - np.mean(split(rB)[k] ** 2):.4f}"
    )

    def acf(x, lags=(1, 2, 5, 10, 20, 50)):
        x = x - x.mean(axis=0)
        v = (x * x).sum(axis=0)
        return {L: float(np.median((x[L:] * x[:-L]).sum(axis=0) / v)) for L in lags}

    print(f"run{k}: median acf over joint channels: sensor noise {acf(noise)}")
    print(f"run{k}: residual at truth true start {acf(split(rB)[k][:, :17])}")
    print(f"run{k}: residual at truth logged start {acf(split(rA)[k][:, :17])}")
    if nch > 17:
        print(
            f"run{k}: force residual acf true start {acf(split(rB)[k][:, 17:])}, chi2/res force {np.mean(split(rB)[k][:, 17:] ** 2):.3f}"
        )
np.savez(out / "diag1.npz", rA=rA, rB=rB, q_true=np.array(q_true), q_log=np.array([r.q0_rad for r in runs]))
print("seconds", time.time() - t0)
