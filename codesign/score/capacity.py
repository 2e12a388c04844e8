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

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from codesign.design.changes import with_changes
from codesign.design.channels import ALL_GROUP, CHANNEL_KINDS, channel_groups
from codesign.design.spec import WASHOUT_PERIODS, Morphology
from codesign.exceptions import SpecError
from codesign.score import ipc
from codesign.sim import simulate

__all__ = [
    "IPCSettings",
    "check_ipc_settings",
    "hold_samples_of",
    "ipc_settings",
    "ipc_settings_from_table",
    "CapacityFigure",
    "capacity_figure_data",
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


def check_ipc_settings(
    settings: IPCSettings,
    n_classes: int,
    source: str,
    options: Mapping[str, tuple[str, str]] | None = None,
) -> None:
    """Every field of ``settings`` in its range for a design with ``n_classes`` plate classes:
    counts >= 1 (``max_delay``, ``n_surrogate`` >= 0), ``n_input`` above the basis's longest
    window, ``washout_s`` finite and >= 0, ``plate_class`` one of the design's. ``options`` names
    where a field came from, as (source, name) (a command's ``--samples`` for ``n_input``); any
    other field is ``ipc.<field>`` of ``source``.

    Raises:
      SpecError: the first field out of range, on one line."""

    def fail(name: str, allowed: str) -> SpecError:
        src, shown_name = (options or {}).get(name, (source, f"ipc.{name}"))
        return SpecError(src, shown_name, getattr(settings, name), allowed)

    for name in ("n_input", "n_run", "hold_samples", "max_degree"):
        value = getattr(settings, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise fail(name, "expected a whole number >= 1")
    for name in ("max_delay", "n_surrogate", "seed"):
        value = getattr(settings, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise fail(name, "expected a whole number >= 0")
    longest = max(settings.max_delay, settings.max_degree) + 1
    if settings.n_input <= longest:
        raise fail("n_input", f"expected more than max(max_delay, max_degree) + 1 = {longest} inputs")
    w = settings.washout_s
    if isinstance(w, bool) or not isinstance(w, int | float) or not math.isfinite(w) or w < 0:
        raise fail("washout_s", "expected a number of seconds >= 0")
    pc = settings.plate_class
    if pc is not None and (isinstance(pc, bool) or not isinstance(pc, int) or not 0 <= pc < n_classes):
        raise fail("plate_class", f"expected a plate class 0 ... {n_classes - 1} of the design, or none")
    if settings.noise is not None and not isinstance(settings.noise, bool):
        raise fail("noise", "expected true or false (or none: the spec's)")


def hold_samples_of(hold_s: float, sampling_rate_Hz: float, source: str, name: str = "hold_s") -> int:
    """How many samples at ``sampling_rate_Hz`` a hold of ``hold_s`` [s] lasts.

    Raises:
      SpecError: not a whole number >= 1 of samples."""
    samples = hold_s * sampling_rate_Hz
    if not (math.isfinite(samples) and samples >= 1 and abs(samples - round(samples)) < 1e-6):
        raise SpecError(
            source, name, hold_s, f"expected a whole number >= 1 of samples at {sampling_rate_Hz:g} Hz"
        )
    return int(round(samples))


#: The fields a study's ``[ipc]`` table may set: every setting but the seed, which is the
#: design's ``noise.seed`` (another noise draw of the design draws other inputs too).
STUDY_FIELDS = tuple(f.name for f in fields(IPCSettings) if f.name != "seed")


def ipc_settings(
    values: Mapping[str, Any],
    source: str,
    n_classes: int,
    sampling_rate_Hz: float,
    options: Mapping[str, tuple[str, str]] | None = None,
) -> IPCSettings:
    """The checked :class:`IPCSettings` of ``values`` (field names of :class:`IPCSettings`, or
    ``hold_s`` [s] instead of ``hold_samples``; a field not given keeps its default) for a design
    with ``n_classes`` plate classes sampled at ``sampling_rate_Hz`` [Hz]: the one constructor of
    ``codesign ipc``'s options and a study's ``[ipc]`` table. ``source`` and ``options`` name where
    a field came from (:func:`check_ipc_settings`; ``hold_s`` too).

    Raises:
      SpecError: a hold that is not a whole number of samples, a field out of range."""
    values = dict(values)
    if "hold_s" in values:
        where, name = (options or {}).get("hold_s", (source, "ipc.hold_s"))
        values["hold_samples"] = hold_samples_of(float(values.pop("hold_s")), sampling_rate_Hz, where, name)
    if type(values.get("washout_s")) is int:
        values["washout_s"] = float(values["washout_s"])
    settings = IPCSettings(**values)
    check_ipc_settings(settings, n_classes, source, options)
    return settings


def ipc_settings_from_table(table: Any, source: str, n_classes: int, sampling_rate_Hz: float) -> IPCSettings:
    """The :class:`IPCSettings` of a study's ``[ipc]`` table (:data:`STUDY_FIELDS`, or
    ``hold_s`` [s] instead of ``hold_samples``), checked (:func:`ipc_settings`).

    Raises:
      SpecError: not a table, an unknown field, a value of the wrong type or out of range."""
    if not isinstance(table, Mapping):
        raise SpecError(source, "ipc", table, f"expected a table of: {', '.join(STUDY_FIELDS)}")
    for key, value in table.items():
        if key == "hold_s":
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise SpecError(source, "ipc.hold_s", value, "expected a number of seconds")
        elif key not in STUDY_FIELDS:
            raise SpecError(
                source, f"ipc.{key}", value, f"unknown field; allowed: {', '.join(STUDY_FIELDS)}, hold_s"
            )
    if "hold_s" in table and "hold_samples" in table:
        raise SpecError(source, "ipc.hold_s", table["hold_s"], "expected hold_s or hold_samples, not both")
    return ipc_settings(table, source, n_classes, sampling_rate_Hz)


#: The channel groups, by the names of :attr:`codesign.design.spec.Sensors.channel_names`: each
#: kind's group, then every channel (:func:`codesign.design.channels.channel_groups`).
GROUPS = (*(k.group for k in CHANNEL_KINDS), ALL_GROUP)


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
    return with_changes(morph, {"noise.enabled": settings.noise}), settings.noise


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
    """:func:`codesign.design.channels.channel_groups` without the groups nothing is recorded of."""
    return {k: v for k, v in channel_groups(channels).items() if v}


def measure_ipc(morph: Morphology, settings: IPCSettings | None = None) -> IPCResult:
    """Drive ``morph`` with held random inputs and measure the IPC of each channel group.

    Raises:
      ResourceLimitError: :func:`ipc_memory_bytes` above the memory limit (checked before the
        model is built).
      SimulationDiverged: as the acquisition.
      SpecError: settings out of range (:func:`check_ipc_settings`: counts < 1, too few inputs
        for the basis, a plate class the design lacks)."""
    settings = IPCSettings() if settings is None else settings
    check_ipc_settings(settings, morph.environment.n_classes, morph.name)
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
    result: IPCResult, group: str | None = None, sampling_rate_Hz: float = 700.0
) -> CapacityFigure:
    """The figure's data for one channel group (pure: matplotlib only draws it); ``group`` None
    is ``all`` where the spec records it, else its first group."""
    if group is None:
        group = ALL_GROUP if ALL_GROUP in result.profiles else next(iter(result.profiles))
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
