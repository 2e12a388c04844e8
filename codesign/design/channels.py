"""The sensor-channel registry: every kind of recorded channel and what each layer reads of it.

A spec's ``[sensors] channels`` names channel *kinds* (``"joint_angles"``, ``"beak_force"``); each
kind records several channels (the 17 joint angles ``C2 ... C18``; the force's tangential and
vertical components). :data:`CHANNEL_KINDS` lists the kinds in recording order: a recording's
channels are those of its kinds, in this order, each kind's channels in their own order.

A :class:`ChannelKind` says what the layers above need without knowing the kind by name: its
channel names and data unit (what the simulator records), the channel group every reader uses
(:func:`channel_groups`: ``"joints"``, ``"force"``, ``"all"``), the quantizer range of each
channel from ``[sensors]`` and its sensor model from ``[noise]`` (white-noise RMS, bias drift,
range, step; :func:`codesign.sim.noise.sense` applies it), the log columns and their units
(:mod:`codesign.robot.logs` reads them, :mod:`codesign.robot.export` writes them). The physics of
a kind (the MuJoCo sensor, where its channels lie in sensordata, a signal path at the physics
steps) lives in :mod:`codesign.sim.model` and :mod:`codesign.sim.noise`, keyed by the kind's name.

The joint names live here because they are the joint-angle channels' names; the spec
re-exports them (:data:`codesign.design.spec.JOINT_NAMES`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from codesign.design.spec import Noise, Sensors

__all__ = [
    "ALL_GROUP",
    "CHANNEL_KINDS",
    "ChannelKind",
    "JOINT_NAMES",
    "LOG_UNITS",
    "N_JOINTS",
    "SENSOR_CHANNELS",
    "channel_groups",
    "channel_kind",
    "channel_names",
    "kind_of_channel",
    "kind_slices",
    "log_column",
]

N_JOINTS = 17
#: Joint (and vertebra) names, cranial first: C2 is next to the head, C18 at the base.
JOINT_NAMES: tuple[str, ...] = tuple(f"C{k}" for k in range(2, 2 + N_JOINTS))

#: One channel's sensor model in its kind's spec unit (deg or N): white-noise RMS, bias drift per
#: sqrt(s), saturation range (low, high) and quantization step.
SensorRow = tuple[float, float, float, float, float]

#: A log column's unit -> (factor to the recording's unit, factor back). Separate factors, not
#: one and its inverse: the reader multiplies by pi / 180 and the exporter by 180 / pi.
LOG_UNITS: dict[str, tuple[float, float]] = {
    "deg": (math.pi / 180, 180 / math.pi),
    "rad": (1.0, 1.0),
    "N": (1.0, 1.0),
}

#: The group of every recorded channel, beside each kind's own group.
ALL_GROUP = "all"


@dataclass(frozen=True)
class ChannelKind:
    """One kind of recorded channel.

    ``name``: the word in ``[sensors] channels``; ``group``: the readers' name for its channels
    (:func:`channel_groups`); ``stem``: the prefix of its ``[noise]`` fields and of the logs'
    sidecar fields (``<stem>_full_scale_<spec_unit>``, ``<stem>_resolution_<spec_unit>``), also
    the key of its decimals in :data:`codesign.robot.export.LOG_DIGITS`; ``channels``: its
    channel names, in recording order; ``unit``: the recording's unit (rad, N); ``spec_unit``: the
    unit of its spec and sidecar fields (deg, N); ``log_units``: the units a log column may have
    (``<channel>_<unit>``; the exporter writes the first); ``quantizer_range``: each channel's
    ``[sensors]`` range (low, high) [spec unit] (noise off: ``bits`` over it); ``sensor_model``:
    each channel's ``[noise]`` model [spec unit] (noise on); ``all_or_none``: what a log's header
    must give of its columns and ``what``: its channels in words (the reader's messages);
    ``traced``: the channels a figure of traces shows; ``full_scale``: its sensors' range (low,
    high) [spec unit] a log's sidecar assumes where it gives none."""

    name: str
    group: str
    stem: str
    channels: tuple[str, ...]
    unit: str
    spec_unit: str
    log_units: tuple[str, ...]
    quantizer_range: Callable[[Sensors], Sequence[tuple[float, float]]]
    sensor_model: Callable[[Noise], Sequence[SensorRow]]
    all_or_none: str
    what: str
    traced: tuple[str, ...]
    full_scale: tuple[float, float]

    def to_data(self, values: ArrayLike) -> NDArray[np.float64]:
        """``values`` in :attr:`spec_unit` converted to the recording's :attr:`unit`."""
        converted: NDArray[np.float64] = np.radians(values) if self.spec_unit == "deg" else np.asarray(values)
        return converted

    def log_columns(self, unit: str | None = None) -> tuple[str, ...]:
        """Its log columns in ``unit`` (default: the exporter's, the first of :attr:`log_units`)."""
        return tuple(log_column(c, unit or self.log_units[0]) for c in self.channels)

    @property
    def full_scale_field(self) -> str:
        """The sidecar field of its sensors' range, e.g. ``joint_full_scale_deg``."""
        return f"{self.stem}_full_scale_{self.spec_unit}"

    @property
    def resolution_field(self) -> str:
        """The sidecar field of its sensors' step, e.g. ``joint_resolution_deg`` (also the name of
        the ``[noise]`` field of the step)."""
        return f"{self.stem}_resolution_{self.spec_unit}"

    @property
    def range_field(self) -> str:
        """The ``[noise]`` field of its sensors' range, e.g. ``joint_range_deg``."""
        return f"{self.stem}_range_{self.spec_unit}"


def log_column(channel: str, unit: str) -> str:
    """The log column of a channel in ``unit``: ``C2_deg``, ``force_vertical_N``."""
    return f"{channel}_{unit}"


def _joint_range(s: Sensors) -> Sequence[tuple[float, float]]:
    return (s.joint_angle_range_deg,) * N_JOINTS


def _joint_model(nz: Noise) -> Sequence[SensorRow]:
    lo, hi = nz.joint_range_deg
    row = (nz.joint_noise_rms_deg, nz.joint_bias_drift_deg_per_sqrt_s, lo, hi, nz.joint_resolution_deg)
    return (row,) * N_JOINTS


def _force_range(s: Sensors) -> Sequence[tuple[float, float]]:
    return (s.force_tangential_range_N, s.force_vertical_range_N)


def _force_model(nz: Noise) -> Sequence[SensorRow]:
    lo, hi = nz.force_range_N
    return tuple(
        (rms, nz.force_bias_drift_N_per_sqrt_s, lo, hi, nz.force_resolution_N) for rms in nz.force_noise_rms_N
    )


#: Every channel kind, in recording order.
CHANNEL_KINDS: tuple[ChannelKind, ...] = (
    ChannelKind(
        name="joint_angles",
        group="joints",
        stem="joint",
        channels=JOINT_NAMES,
        unit="rad",
        spec_unit="deg",
        log_units=("deg", "rad"),
        quantizer_range=_joint_range,
        sensor_model=_joint_model,
        all_or_none="all 17 joints or none",
        what="the 17 joint angles",
        traced=("C2", "C5", "C10", "C18"),
        full_scale=(-180.0, 180.0),  # a full turn
    ),
    ChannelKind(
        name="beak_force",
        group="force",
        stem="force",
        # The force of the plate on the beak: tangential (world x), vertical (world z).
        channels=("force_tangential", "force_vertical"),
        unit="N",
        spec_unit="N",
        log_units=("N",),
        quantizer_range=_force_range,
        sensor_model=_force_model,
        all_or_none="both forces or none",
        what="the 2 forces",
        traced=("force_tangential", "force_vertical"),
        full_scale=(-40.0, 40.0),  # per axis
    ),
)

#: The names ``[sensors] channels`` may list.
SENSOR_CHANNELS: tuple[str, ...] = tuple(k.name for k in CHANNEL_KINDS)
_BY_NAME = {k.name: k for k in CHANNEL_KINDS}
_BY_CHANNEL = {c: k for k in CHANNEL_KINDS for c in k.channels}


def channel_kind(name: str) -> ChannelKind:
    """The kind named ``name`` (a word of ``[sensors] channels``); KeyError for another."""
    return _BY_NAME[name]


def kind_of_channel(channel: str) -> ChannelKind:
    """The kind that records ``channel`` (``"C5"``, ``"force_vertical"``); KeyError for another."""
    return _BY_CHANNEL[channel]


def channel_names(kinds: Sequence[str]) -> tuple[str, ...]:
    """The channels recorded by ``kinds`` (names of :data:`CHANNEL_KINDS`), in recording order."""
    return tuple(c for k in CHANNEL_KINDS if k.name in kinds for c in k.channels)


def kind_slices(kinds: Sequence[str]) -> dict[str, slice]:
    """Where each of ``kinds`` lies among the channels they record (:func:`channel_names`)."""
    out: dict[str, slice] = {}
    start = 0
    for k in CHANNEL_KINDS:
        if k.name in kinds:
            out[k.name] = slice(start, start + len(k.channels))
            start += len(k.channels)
    return out


def channel_groups(channels: Sequence[str]) -> dict[str, list[int]]:
    """The index of each group's channels among ``channels`` (a recording's channel names): one
    entry per kind's group (``"joints"``, ``"force"``; empty where none is recorded) and
    :data:`ALL_GROUP` (every channel, a name of no kind too), in that order."""
    out: dict[str, list[int]] = {k.group: [] for k in CHANNEL_KINDS}
    for i, c in enumerate(channels):
        kind = _BY_CHANNEL.get(c)
        if kind is not None:
            out[kind.group].append(i)
    out[ALL_GROUP] = list(range(len(channels)))
    return out
