"""Timing of the fast readout against the scikit-learn reference, and synthetic recordings.

``benchmark_readout`` gives the readout's share of ``codesign bench readout`` (JSON keys
``seconds_readout``, ``seconds_readout_reference``, ``accuracy_difference_vs_reference``) and,
with ``exact``, how far both are from the tightly solved optimum.
``synthetic_recordings`` makes arrays of the simulator's shape with a known class structure,
for tests and for benchmarking without a simulation.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from codesign.design.channels import SENSOR_CHANNELS, channel_kind, channel_names
from codesign.readout import (
    REFERENCE_MAX_ITER,
    REFERENCE_TOL,
    ReadoutSettings,
    accuracy_curve,
    reference_accuracy_curve_counted,
)

__all__: list[str] = []

# The channels of a recording of every kind: the joint angles first, then the beak force's.
N_JOINT = len(channel_kind("joint_angles").channels)
N_CHANNEL = len(channel_names(SENSOR_CHANNELS))
#: Tolerance and iteration cap of the tightly solved curve of ``benchmark_readout(exact=True)``.
EXACT_TOL = 1e-6
EXACT_MAX_ITER = 20_000


def synthetic_recordings(
    n_class: int = 9,
    n_initial_state: int = 10,
    n_period: int = 8,
    n_sample: int = 700,
    n_channel: int = N_CHANNEL,
    *,
    f_s: float = 700.0,
    damping: tuple[float, float] = (0.05, 0.2),
    noise: float = 0.0,
    jitter: float = 0.03,
    state_offset: float = 0.02,
    seed: int = 0,
) -> NDArray[np.float64]:
    """Recordings ``(n_class, n_initial_state, n_period, n_sample, n_channel)`` with classes
    that differ in how a ring after each impact decays, like plates of different damping.

    Each period ``T = n_sample / f_s`` [s] has an impact at ``T / 4``. Channel ``j`` rings as
    ``g_j A exp(-zeta_c w_j tau) sin(w_j tau)`` with ``tau`` the time since the last impact
    (so the ring of the previous period reaches into the next one: memory), ``zeta_c``
    linearly spaced over ``damping`` by class, ``A`` a random impact strength per period (so
    amplitude alone does not tell classes apart; relative std ``jitter``), on top of a common
    periodic motion, an initial-state offset (std ``state_offset`` rad) that decays over
    periods, optional white sensor noise of std ``noise`` (rad; 20x that for force channels,
    N) and 12-bit quantization (joints over +-pi rad, forces over +-50 N). The first
    ``min(17, n_channel)`` channels are "joints", the rest "forces" (non-zero only for 50 ms
    after each impact). The defaults give a learning performance near 0.9 for 9 classes, as
    the paper's best bodies. Seeded.
    """
    rng = np.random.default_rng(seed)
    period = n_sample / f_s
    t = np.arange(n_sample) / f_s
    j = np.arange(n_channel)
    is_force = j >= N_JOINT
    omega = 2 * np.pi * (5.0 + 0.5 * (j % N_JOINT))  # rad/s
    gain = np.where(is_force, 5.0, 0.08 * (1.0 - 0.03 * j))
    zeta = np.linspace(damping[0], damping[1], n_class)
    impact = period / 4
    # time since the last impact for each sample of a period (previous period's before T/4)
    tau = np.where(t >= impact, t - impact, t + period - impact)
    phase = rng.uniform(0, 2 * np.pi, n_channel)
    base = np.where(is_force, 0.0, 0.3) * np.cos(2 * np.pi * t[:, None] / period + phase)
    strength = 1.0 + jitter * rng.standard_normal((n_class, n_initial_state, n_period + 1))
    offset = state_offset * rng.standard_normal((n_initial_state, n_channel))
    out = np.empty((n_class, n_initial_state, n_period, n_sample, n_channel))
    for c in range(n_class):
        envelope = np.exp(-zeta[c] * omega * tau[:, None])  # (n_sample, n_channel)
        wave = np.where(
            is_force,
            np.abs(np.sin(omega * tau[:, None])),
            np.sin(omega * tau[:, None]),
        )
        ring = gain * envelope * wave
        ring = np.where(is_force & (tau[:, None] > 0.05), 0.0, ring)
        for n in range(n_initial_state):
            for p in range(n_period):
                # strength of the impact that started the ring: this period's after T/4
                amp = np.where(t >= impact, strength[c, n, p + 1], strength[c, n, p])[:, None]
                decay = np.exp(-(p + t / period) / 2.0)[:, None]
                x = base + amp * ring + offset[n] * decay * ~is_force
                x += noise * np.where(is_force, 20.0, 1.0) * rng.standard_normal(x.shape)
                out[c, n, p] = x
    step = np.where(is_force, 100.0, 2 * np.pi) / 4096  # 12 bits over the sensor's range
    return np.round(out / step) * step


#: The benchmark's readout: the readout's defaults on every CPU.
BENCHMARK_SETTINGS = ReadoutSettings(n_jobs=-1)


def benchmark_readout(
    recordings: ArrayLike,
    settings: ReadoutSettings = BENCHMARK_SETTINGS,
    *,
    reference: bool = True,
    exact: bool = False,
) -> dict[str, float]:
    """Time :func:`~codesign.readout.accuracy.accuracy_curve` against the scikit-learn reference.

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``. Both curves
    use the same trials, combinations and features (``settings``; the reference at its own
    tolerance, :data:`~codesign.readout.accuracy.REFERENCE_TOL` and
    :data:`~codesign.readout.accuracy.REFERENCE_MAX_ITER`). Returns ``seconds_readout``,
    ``seconds_readout_reference`` [s] (NaN when ``reference`` is False),
    ``accuracy_difference_vs_reference`` (largest absolute difference of the mean curves over
    the intervals; NaN without reference), ``learning_performance`` and
    ``learning_performance_reference`` (eq. ``max_pi``) and ``reference_fits_not_converged``
    (scikit-learn fits that stopped at ``max_iter``, out of ``reference_fits``).

    ``exact`` also solves the same problem a hundred times tighter, to :data:`EXACT_TOL` (the
    fast solver, up to :data:`EXACT_MAX_ITER` iterations; on a paper-fidelity recording its
    held-out accuracy equals, interval by interval, that of a float64 solve to 1e-8), and reports how far
    each curve is from that optimum: ``accuracy_difference_vs_exact`` (fast) and, with the reference,
    ``reference_difference_vs_exact``. Both readouts stop at a tolerance, and a held-out trial
    near a decision boundary flips with an objective difference of 1e-5: the second number is
    the floor under ``accuracy_difference_vs_reference``.
    """
    start = time.perf_counter()
    fast = accuracy_curve(recordings, settings)
    out = {
        "seconds_readout": time.perf_counter() - start,
        "seconds_readout_reference": math.nan,
        "accuracy_difference_vs_reference": math.nan,
        "learning_performance": float(fast.mean.max()),
        "learning_performance_reference": math.nan,
        "reference_fits_not_converged": math.nan,
        "reference_fits": math.nan,
    }
    if reference:
        start = time.perf_counter()
        slow, n_stopped = reference_accuracy_curve_counted(
            recordings, replace(settings, tol=REFERENCE_TOL, max_iter=REFERENCE_MAX_ITER)
        )
        out["seconds_readout_reference"] = time.perf_counter() - start
        out["reference_fits_not_converged"] = float(n_stopped)
        out["reference_fits"] = float(slow.per_combination.size)
        out["accuracy_difference_vs_reference"] = float(np.max(np.abs(fast.mean - slow.mean)))
        out["learning_performance_reference"] = float(slow.mean.max())
    if exact:
        start = time.perf_counter()
        best = accuracy_curve(recordings, replace(settings, tol=EXACT_TOL, max_iter=EXACT_MAX_ITER))
        out["seconds_readout_exact"] = time.perf_counter() - start
        out["accuracy_difference_vs_exact"] = float(np.max(np.abs(fast.mean - best.mean)))
        if reference:
            out["reference_difference_vs_exact"] = float(np.max(np.abs(slow.mean - best.mean)))
    return out
