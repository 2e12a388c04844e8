"""``codesign bench``: throughput of the acquisition path against its two yardsticks.

All three run the same design for the same simulated time in one process: the acquisition
(:func:`codesign.simulate.acquire`), a plain Python ``mj_step`` loop recording the same sensors,
and one bare :func:`mujoco.rollout` call with nothing around it (the practical limit).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.model import build
from codesign.simulate import acquire, control_signal, initial_states
from codesign.spec import Morphology

__all__ = ["bench_simulation"]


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

    def best(fn) -> float:  # type: ignore[no-untyped-def]
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        return min(times)

    t_acq = best(lambda: acquire(morph, n_classes=n_classes, n_periods=n_periods, built=built))

    states, _ = initial_states(built, replace(morph.acquisition, n_periods=n_periods, n_washout=0))
    init = np.tile(states, (n_classes, 1))
    models = [built.models[c] for c in range(n_classes) for _ in range(n_states)]
    control = control_signal(morph, np.arange(steps) * built.models[0].opt.timestep).reshape(1, steps, 1)
    datas = [mujoco.MjData(built.models[0]) for _ in range(nthread)]
    nstate = init.shape[1]
    state = np.empty((nbatch, steps, nstate))
    sensordata = np.empty((nbatch, steps, built.models[0].nsensordata))
    with mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0) as runner:
        t_bare = best(
            lambda: runner.rollout(models, datas, init, control, state=state, sensordata=sensordata)
        )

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
        "n_steps": total,
        "n_threads": nthread,
    }
