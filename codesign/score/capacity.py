"""The information processing capacity of a design: the driven run and the IPC of its channels.

Composes :func:`codesign.sim.simulate.acquire_driven` (the tendon driven by held i.i.d.
uniform inputs, the body alone unless a plate class is named) and
:func:`codesign.score.ipc.capacity_profile` (Dambre et al.'s capacities with ipc-module's
surrogate threshold) for three channel groups: the joint angles, the beak force and all of
them. The states are the recorded channels at the last sample of each hold, standardised per
channel over all runs (a constant channel, such as the force of a body that never touches the
plate with the noise off, is dropped from the rank).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from codesign.design.spec import JOINT_NAMES, WASHOUT_PERIODS, Morphology
from codesign.score import ipc
from codesign.sim import simulate

__all__ = [
    "IPCResult",
    "IPCSettings",
    "CapacityFigure",
    "capacity_figure_data",
    "ipc_memory_bytes",
    "ipc_summary",
    "measure_ipc",
]


@dataclass(frozen=True)
class IPCSettings:
    """How a design's IPC is measured.

    ``n_input`` held inputs per run after the washout, ``n_run`` independent runs (one per
    rollout thread, each from its own initial state), ``hold_samples`` samples a hold (10: one
    readout interval Delta t at 700 Hz, 14.3 ms), ``washout_s`` [s] of inputs dropped first
    (the acquisition's washout of 5 periods of 1 s); ``max_degree``, ``max_delay`` [holds] the
    basis; ``n_surrogate`` and ``seed`` the threshold's surrogates (the same seed draws the
    inputs); ``plate_class`` None for the body alone; ``noise`` None keeps the spec's sensing
    and noise model, True switches it on, False off (then the exact channels, no sensor)."""

    n_input: int = 1000
    n_run: int = 4
    hold_samples: int = 10
    washout_s: float = float(WASHOUT_PERIODS)
    max_degree: int = 3
    max_delay: int = 40
    n_surrogate: int = ipc.IPC_DEFAULT_SURROGATES
    seed: int = 0
    plate_class: int | None = None
    noise: bool | None = None


#: The channel groups, by the names of :attr:`codesign.design.spec.Sensors.channel_names`.
GROUPS = ("joints", "force", "all")


@dataclass(frozen=True)
class IPCResult:
    """The IPC of one design: a :class:`codesign.score.ipc.CapacityProfile` per channel group
    (``joints``, ``force``, ``all``; a group the spec does not record is absent), the settings,
    the simulation's and the capacities' wall times [s]."""

    design: str
    settings: IPCSettings
    profiles: dict[str, ipc.CapacityProfile]
    n_feature: dict[str, int]
    seconds_simulation: float
    seconds_capacity: float


def _morph_for(morph: Morphology, settings: IPCSettings) -> tuple[Morphology, bool]:
    """The design with the requested noise model, and whether the sensors report (quantized)."""
    if settings.noise is None:
        return morph, True
    return replace(morph, noise=replace(morph.noise, enabled=settings.noise)), settings.noise


def _washout_inputs(morph: Morphology, settings: IPCSettings) -> int:
    return int(round(settings.washout_s * morph.sensors.sampling_rate_Hz / settings.hold_samples))


def ipc_memory_bytes(morph: Morphology, settings: IPCSettings) -> int:
    """An upper estimate [bytes] of :func:`measure_ipc`'s peak: the driven run's and the
    largest group's capacity profile."""
    morph, _ = _morph_for(morph, settings)
    w = _washout_inputs(morph, settings)
    sim = simulate.driven_memory_bytes(morph, settings.n_run, settings.n_input, settings.hold_samples, w)
    n_time = settings.n_run * settings.n_input
    n_ch = len(morph.sensors.channel_names)
    # Three groups share the targets; their states and bases add at most twice the channels.
    prof = ipc.profile_bytes(n_time, 2 * n_ch, settings.max_degree, settings.max_delay, settings.n_surrogate)
    return sim + prof


def _group_index(channels: tuple[str, ...]) -> dict[str, list[int]]:
    joints = [i for i, c in enumerate(channels) if c in JOINT_NAMES]
    force = [i for i, c in enumerate(channels) if c.startswith("force")]
    out = {"joints": joints, "force": force, "all": list(range(len(channels)))}
    return {k: v for k, v in out.items() if v}


def measure_ipc(morph: Morphology, settings: IPCSettings | None = None) -> IPCResult:
    """Drive ``morph`` with held random inputs and measure the IPC of each channel group.

    Raises:
      ResourceLimitError: :func:`ipc_memory_bytes` above the memory limit (checked before the
        model is built).
      SimulationDiverged: as the acquisition.
      ValueError: settings out of range (counts < 1, a plate class the design lacks)."""
    settings = IPCSettings() if settings is None else settings
    if settings.n_input <= max(settings.max_delay, settings.max_degree) + 1:
        raise ValueError(
            f"n_input must exceed max_delay + 1 = {settings.max_delay + 1}, got {settings.n_input}"
        )
    simulate.check_memory(
        ipc_memory_bytes(morph, settings),
        f"the IPC of design {morph.name!r}",
        f"{settings.n_run} runs x {settings.n_input} inputs, degree <= {settings.max_degree}, "
        f"delay <= {settings.max_delay}, {settings.n_surrogate} surrogates",
    )
    run_morph, sensed = _morph_for(morph, settings)
    run = simulate.acquire_driven(
        run_morph,
        n_input=settings.n_input,
        hold_samples=settings.hold_samples,
        n_washout_input=_washout_inputs(run_morph, settings),
        n_run=settings.n_run,
        seed=settings.seed,
        plate_class=settings.plate_class,
        quantized=sensed,
    )
    t0 = time.perf_counter()
    x = run.states
    sd = x.std(axis=(0, 1))
    keep = sd > 1e-12 * np.maximum(1.0, np.abs(x).max(axis=(0, 1)))
    z = np.where(keep, (x - x.mean(axis=(0, 1))) / np.where(keep, sd, 1.0), 0.0)
    index = _group_index(run.channels)
    found = ipc.capacity_profiles(
        run.inputs,
        [z[..., idx] for idx in index.values()],
        max_degree=settings.max_degree,
        max_delay=settings.max_delay,
        n_surrogate=settings.n_surrogate,
        seed=settings.seed,
    )
    profiles = dict(zip(index, found, strict=True))
    n_feature = {name: len(idx) for name, idx in index.items()}
    return IPCResult(
        design=morph.name,
        settings=settings,
        profiles=profiles,
        n_feature=n_feature,
        seconds_simulation=run.seconds,
        seconds_capacity=time.perf_counter() - t0,
    )


def ipc_summary(result: IPCResult) -> dict[str, object]:
    """What the command prints: per group the total, the capacity per degree (degree 1: the
    linear memory capacity), the rank (the total's bound) and the features; the settings and
    the wall times [s]."""
    s = result.settings
    return {
        "design": result.design,
        "settings": {k: getattr(s, k) for k in s.__dataclass_fields__},
        "groups": {
            name: {
                "total": p.total,
                "memory_capacity": float(p.by_degree(s.max_degree)[0]),
                "by_degree": [float(v) for v in p.by_degree(s.max_degree)],
                "rank": p.rank,
                "n_feature": result.n_feature[name],
                "n_sample": p.n_time,
            }
            for name, p in result.profiles.items()
        },
        "seconds_simulation": result.seconds_simulation,
        "seconds_capacity": result.seconds_capacity,
    }


class CapacityFigure(NamedTuple):
    """The data of the figure of a design's IPC: ``capacity`` (max_degree, max_delay + 1), the
    capacity of the terms of each degree whose oldest input is at each delay [holds], ``delay_s``
    (max_delay + 1,) the delays [s], ``by_degree`` (max_degree,), ``rank``, ``title``."""

    capacity: np.ndarray
    delay_s: np.ndarray
    by_degree: np.ndarray
    rank: int
    title: str


def capacity_figure_data(
    result: IPCResult, group: str = "all", sampling_rate_Hz: float = 700.0
) -> CapacityFigure:
    """The figure's data for one channel group (pure: matplotlib only draws it)."""
    s = result.settings
    p = result.profiles[group]
    cap = np.zeros((s.max_degree, s.max_delay + 1))
    by_delay = p.by_delay(s.max_degree)
    cap[:, : by_delay.shape[1]] = by_delay
    return CapacityFigure(
        capacity=cap,
        delay_s=np.arange(s.max_delay + 1) * s.hold_samples / sampling_rate_Hz,
        by_degree=p.by_degree(s.max_degree),
        rank=p.rank,
        title=f"{result.design}: IPC of {group} (total {p.total:.2f}, rank {p.rank})",
    )
