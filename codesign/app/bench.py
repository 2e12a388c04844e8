"""``codesign bench``: throughput of the acquisition path against its two yardsticks.

All three run the same design for the same simulated time in one process: the acquisition
(:func:`codesign.sim.simulate.acquire`), a plain Python ``mj_step`` loop recording the same sensors,
and one bare :func:`mujoco.rollout` call with nothing around it (the practical limit).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.design.spec import Morphology
from codesign.sim.model import build
from codesign.sim.simulate import acquire, control_signal, initial_states

__all__ = ["bench_simulation", "bench_readout", "readout_strength", "STRENGTH_BODIES", "STRENGTH_C"]

#: Bodies of the readout-strength sweep (S [Nm/rad], D [Nms/rad]): flex, proper, rigid and
#: high viscoelasticity of the paper's grid (levels 3/3, 5/5, 9/8, 14/14).
STRENGTH_BODIES: dict[str, tuple[float, float]] = {
    "flex": (0.3024, 0.0504),
    "proper": (0.6325, 0.0935),
    "rigid": (2.7666, 0.3209),
    "high": (17.5, 1.5),
}
#: Inverse L2 strengths C of the sweep (scikit-learn's convention).
STRENGTH_C: tuple[float, ...] = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)


def bench_simulation(
    morph: Morphology, *, n_classes: int = 3, n_periods: int = 4, repeat: int = 3
) -> dict[str, float]:
    """Steps per second of acquisition, Python loop and bare rollout (best of ``repeat``).

    The batch is ``n_classes`` x the spec's initial states, ``n_periods`` periods each."""
    built = build(morph)
    n_states = morph.acquisition.n_initial_states
    nbatch = n_classes * n_states
    steps = n_periods * morph.samples_per_period * morph.acquisition.substeps
    total = nbatch * steps
    nthread = os.cpu_count() or 1

    def best(fn: Callable[[], object], n: int = repeat) -> float:
        times = []
        for _ in range(n):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        return min(times)

    states, _ = initial_states(built, replace(morph.acquisition, n_periods=n_periods, n_washout=0))
    init = np.tile(states, (n_classes, 1))
    models = [built.models[c] for c in range(n_classes) for _ in range(n_states)]
    control = control_signal(morph, np.arange(steps) * built.models[0].opt.timestep).reshape(1, steps, 1)
    datas = [mujoco.MjData(built.models[0]) for _ in range(nthread)]
    nstate = init.shape[1]
    state = np.empty((nbatch, steps, nstate))
    sensordata = np.empty((nbatch, steps, built.models[0].nsensordata))
    acq_times, bare_times, quiet_times = [], [], []
    # The same acquisition with the noise model off (the paper's idealized sensors, exact input).
    quiet = replace(morph, noise=replace(morph.noise, enabled=False))
    quiet_built = replace(built, morphology=quiet)
    with mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0) as runner:
        # Interleaved rounds, so that a slow spell of this shared machine hits both alike.
        for _ in range(repeat):
            acq_times.append(
                best(lambda: acquire(morph, n_classes=n_classes, n_periods=n_periods, built=built), 1)
            )
            quiet_times.append(
                best(lambda: acquire(quiet, n_classes=n_classes, n_periods=n_periods, built=quiet_built), 1)
            )
            bare_times.append(
                best(
                    lambda: runner.rollout(models, datas, init, control, state=state, sensordata=sensordata),
                    1,
                )
            )
    t_acq, t_bare, t_quiet = min(acq_times), min(bare_times), min(quiet_times)

    # The Python loop runs one trajectory per class-state (serially, as a plain script would).
    loop_batches = min(nbatch, 2)

    def python_loop() -> None:
        for b in range(loop_batches):
            m = models[b]
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, init[b], mujoco.mjtState.mjSTATE_FULLPHYSICS)
            out = np.empty((steps, m.nsensordata))
            u = control[0, :, 0]
            for k in range(steps):
                d.ctrl[0] = u[k]
                mujoco.mj_step(m, d)
                out[k] = d.sensordata

    t_loop = best(python_loop) * nbatch / loop_batches
    return {
        "steps_per_second_acquisition": total / t_acq,
        "steps_per_second_python_loop": total / t_loop,
        "steps_per_second_bare_rollout": total / t_bare,
        "ratio_acquisition_vs_bare_rollout": t_bare / t_acq,
        "ratio_acquisition_vs_python_loop": t_loop / t_acq,
        # > 0.95: the noise model costs less than 5 % of the acquisition.
        "ratio_noise_on_vs_off": t_quiet / t_acq,
        "noise_enabled": morph.noise.enabled,
        "n_steps": total,
        "n_threads": nthread,
    }


def bench_readout(
    morph: Morphology, fidelity: str = "paper", n_reference_combinations: int = 1
) -> dict[str, Any]:
    """Readout time vs simulation time of one evaluation, and vs a plain scikit-learn reference.

    The simulation and the fast readout run exactly as :func:`codesign.score.evaluate.evaluate` does.
    The reference (a ``StandardScaler`` + ``LogisticRegression`` pipeline fitted per interval)
    runs ``n_reference_combinations`` held-out combinations; its time is scaled to the full count,
    and the accuracy difference is the largest gap between its mean curve and the fast readout's
    on the same combinations."""
    from codesign.readout import accuracy as readout
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity

    fid = resolve_fidelity(fidelity)
    m = apply_fidelity(morph, fid)
    t = time.perf_counter()
    rec = acquire(m)
    seconds_simulation = time.perf_counter() - t
    t = time.perf_counter()
    readout.accuracy_curve(  # timed only: the full evaluation readout
        rec.data, fid.delta_t, fid.n_train, fid.n_combinations, fid.seed, C=fid.C, n_jobs=fid.n_jobs
    )
    seconds_readout = time.perf_counter() - t
    k = min(n_reference_combinations, fid.n_combinations)
    t = time.perf_counter()
    ref = readout.reference_accuracy_curve(rec.data, fid.delta_t, fid.n_train, k, fid.seed, C=fid.C)
    seconds_reference = (time.perf_counter() - t) * fid.n_combinations / k
    # Same k combinations for both (the seeded draw depends on the count, so draw k for both).
    fast_k = readout.accuracy_curve(
        rec.data, fid.delta_t, fid.n_train, k, fid.seed, C=fid.C, n_jobs=fid.n_jobs
    )
    diff = float(np.abs(fast_k.mean - ref.mean).max())
    return {
        "readout_fidelity": fid.name,
        "seconds_simulation": seconds_simulation,
        "seconds_readout": seconds_readout,
        "seconds_readout_reference": seconds_reference,
        "ratio_readout_vs_simulation": seconds_readout / seconds_simulation,
        "accuracy_difference_vs_reference": diff,
        "reference_combinations_run": k,
    }


def readout_strength(
    morph: Morphology,
    fidelity: str = "reduced",
    strengths: tuple[float, ...] = STRENGTH_C,
    bodies: dict[str, tuple[float, float]] | None = None,
) -> dict[str, object]:
    """The readout's L2 strength against the scores: one recording per body, every C on it.

    ``morph`` is the base design; each body sets its joints uniform at (S, D). For every body
    and C the scores of :func:`codesign.score.metrics.score_curve` (LP, HM, LP x HM, their information
    companions and standard errors). ``best_C`` maximizes the information objective averaged
    over the bodies (the held-out cross-entropy is what an L2 strength trades: overconfident
    models lose information, underfit ones accuracy); ``best_C_accuracy`` maximizes mean LP x HM.
    """
    from codesign.design.changes import with_changes
    from codesign.readout import accuracy as readout
    from codesign.score import metrics
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity

    fid = resolve_fidelity(fidelity)
    bodies = STRENGTH_BODIES if bodies is None else bodies
    rows: dict[str, list[dict[str, float]]] = {}
    for name, (stiffness, damping) in bodies.items():
        joints = {"layout": "uniform", "stiffness_Nm_per_rad": stiffness, "damping_Nms_per_rad": damping}
        body = apply_fidelity(with_changes(morph, {"joints": joints}, f"<{name}>"), fid)
        rec = acquire(body)
        rows[name] = []
        for c in strengths:
            curve = readout.accuracy_curve(
                rec.data, fid.delta_t, fid.n_train, fid.n_combinations, fid.seed, C=c, n_jobs=fid.n_jobs
            )
            sc = metrics.score_curve(
                curve, rec.data.shape[0], body.input.period_s, fid.delta_t, body.sensors.sampling_rate_Hz
            )
            rows[name].append({"C": c, **{k: float(getattr(sc, k)) for k in sc._fields if "curve" not in k}})

    def mean_of(key: str) -> list[float]:
        return [float(np.mean([rows[b][i][key] for b in rows])) for i in range(len(strengths))]

    info, acc = mean_of("information_objective"), mean_of("objective")
    return {
        "fidelity": fid.name,
        "noise_enabled": morph.noise.enabled,
        "bodies": {k: list(v) for k, v in bodies.items()},
        "C": list(strengths),
        "mean_information_objective": info,
        "mean_objective": acc,
        "best_C": strengths[int(np.argmax(info))],
        "best_C_accuracy": strengths[int(np.argmax(acc))],
        "rows": rows,
    }
