"""The sensor-channel registry: every kind of recorded channel and what each layer reads of it.

A spec's ``[sensors] channels`` names channel *kinds* (``"joint_angles"``, ``"beak_force"``); each
kind records several channels (the 17 joint angles ``C2 ... C18``; the force's tangential and
vertical components). :data:`CHANNEL_KINDS` lists the kinds in recording order: a recording's
channels are those of its kinds, in this order, each kind's channels in their own order.

A :class:`ChannelKind` says what the layers above need without knowing the kind by name: its
channel names and data unit (what the simulator records), the channel group every reader uses
(:func:`channel_groups`: ``"joints"``, ``"force"``, ``"all"``), its fields of the spec's
``[sensors]`` and ``[noise]`` tables (:class:`SpecField`: the flat TOML key a user writes, its
default, bounds and unit; :mod:`codesign.design.spec` reads and checks them for every kind, and
holds their values in ``Sensors.kind_values`` / ``Noise.kind_values``), the quantizer range of
each channel from ``[sensors]`` and its sensor model from ``[noise]`` (white-noise RMS, bias
drift, range, step; :func:`codesign.sim.noise.sense` applies it), the log columns and their units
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
from typing import TYPE_CHECKING, Literal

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
    "SpecField",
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

# Upper bounds of the kinds' spec fields (a value above is refused at load, like every bound of
# codesign.design.spec).
#: Angle ranges and angle noise [deg]: a turn each way, beyond the +-90 deg joints and the AS5600's
#: one turn; noise, resolution and drift of the joint angles at most the joints' +-90 deg.
MAX_ANGLE_RANGE_DEG = 360.0
MAX_ANGLE_NOISE_DEG = 90.0
#: Force ranges, noise, resolution and drift [N]: five times the MMS101's 200 N capacity.
MAX_FORCE_N = 1000.0
#: Force sensor bandwidth and output rate [Hz]: the fastest physics step (10 kHz x 100 substeps,
#: 1 MHz) resolves nothing faster.
MAX_FORCE_RATE_HZ = 1.0e6
#: The force sensor's low-pass (a Butterworth of this order at the physics steps): a sanity bound;
#: the sinc filters of delta-sigma converters that it stands for are of order 1 ... 5.
MAX_FORCE_FILTER_ORDER = 8


@dataclass(frozen=True)
class SpecField:
    """One ``[sensors]`` or ``[noise]`` field of a channel kind, as a user writes it, and its check
    (:mod:`codesign.design.spec` reads it; its messages are the spec's usual ones).

    ``key``: the flat TOML key (``joint_noise_rms_deg``); ``default``: its value where a spec
    gives none, a TOML value (a number, or a list for a pair or per-channel numbers); ``form``:

    - ``"number"``: a finite number > 0 (``positive``) or >= 0, at most ``high`` [``unit``];
      with ``steps_over`` (the key of a ``"pair"`` field of the same table) a quantizer step, at
      most ``codesign.design.spec.MAX_STEPS`` of which span that pair's range;
    - ``"integer"``: an integer >= ``low`` and <= ``high``;
    - ``"pair"``: ``[min, max]``, min < max, within [-``high``, ``high``] [``unit``];
      ``zero_inside``: also min < 0 < max (a sensor's range, about its zero);
    - ``"per_channel"``: one number >= 0, at most ``high`` [``unit``], per channel of its kind,
      in channel order; ``labels`` names them in the message (``"tangential, vertical"``).
    """

    key: str
    default: float | int | tuple[float, ...]
    form: Literal["number", "integer", "pair", "per_channel"]
    unit: str = ""
    high: float = math.inf
    positive: bool = False
    low: int = 0
    zero_inside: bool = False
    steps_over: str | None = None
    labels: str = ""

    def default_value(self) -> float | int | list[float]:
        """:attr:`default` as a spec file holds it (a list for a pair or per-channel numbers)."""
        return list(self.default) if isinstance(self.default, tuple) else self.default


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
    high) [spec unit] a log's sidecar assumes where it gives none; ``sensor_fields`` and
    ``noise_fields``: its fields of ``[sensors]`` and ``[noise]``, in file order (every kind's
    follow the tables' common fields, kinds in registry order); its ``[noise]`` fields include
    the sensor model's :attr:`noise_rms_field`, :attr:`bias_drift_field`, :attr:`range_field` and
    :attr:`resolution_field` (a scalar noise RMS is every channel's, a ``"per_channel"`` one each
    channel's); ``white_noise_what``: how ``codesign logs calibrate`` estimates its white noise,
    in words, with ``{rate_Hz}`` (the logger's rate [Hz]) and ``{runs}`` (runs) to fill in;
    ``recorded_by_default``: whether the default ``[sensors] channels`` lists it; ``log_digits``:
    the decimals of its log columns (:data:`codesign.robot.export.LOG_DIGITS`), well below its
    sensors' step."""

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
    sensor_fields: tuple[SpecField, ...] = ()
    noise_fields: tuple[SpecField, ...] = ()
    white_noise_what: str = ""
    recorded_by_default: bool = True
    log_digits: int = 4

    def to_data(self, values: ArrayLike) -> NDArray[np.float64]:
        """``values`` in :attr:`spec_unit` converted to the recording's :attr:`unit`."""
        converted: NDArray[np.float64] = np.radians(values) if self.spec_unit == "deg" else np.asarray(values)
        return converted

    def from_data(self, value: float) -> float:
        """``value`` in the recording's :attr:`unit` converted to :attr:`spec_unit` (the inverse of
        :meth:`to_data`)."""
        return math.degrees(value) if self.spec_unit == "deg" else float(value)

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

    @property
    def noise_rms_field(self) -> str:
        """The ``[noise]`` field of its sensors' white noise, e.g. ``joint_noise_rms_deg``."""
        return f"{self.stem}_noise_rms_{self.spec_unit}"

    @property
    def bias_drift_field(self) -> str:
        """The ``[noise]`` field of its sensors' bias drift, e.g. ``joint_bias_drift_deg_per_sqrt_s``."""
        return f"{self.stem}_bias_drift_{self.spec_unit}_per_sqrt_s"

    def spec_fields(self, table: str) -> tuple[SpecField, ...]:
        """Its fields of the spec table ``table`` (``"sensors"`` or ``"noise"``)."""
        return {"sensors": self.sensor_fields, "noise": self.noise_fields}[table]

    def sensor_rows(self, nz: Noise) -> tuple[SensorRow, ...]:
        """Each channel's sensor model from its standard ``[noise]`` fields (white-noise RMS, a
        scalar for every channel or one per channel; bias drift; range; step) [spec unit]: what a
        kind's :attr:`sensor_model` returns where its sensors have no other model."""
        values = nz.kind_values
        rms = values[self.noise_rms_field]
        per_channel = rms if isinstance(rms, tuple) else (rms,) * len(self.channels)
        lo, hi = values[self.range_field]
        drift, step = values[self.bias_drift_field], values[self.resolution_field]
        return tuple((float(r), float(drift), float(lo), float(hi), float(step)) for r in per_channel)


def log_column(channel: str, unit: str) -> str:
    """The log column of a channel in ``unit``: ``C2_deg``, ``force_vertical_N``."""
    return f"{channel}_{unit}"


def _joint_range(s: Sensors) -> Sequence[tuple[float, float]]:
    return (s.kind_values["joint_angle_range_deg"],) * N_JOINTS


def _joint_model(nz: Noise) -> Sequence[SensorRow]:
    return channel_kind("joint_angles").sensor_rows(nz)  # one noise RMS for all 17


def _force_range(s: Sensors) -> Sequence[tuple[float, float]]:
    return (s.kind_values["force_tangential_range_N"], s.kind_values["force_vertical_range_N"])


def _force_model(nz: Noise) -> Sequence[SensorRow]:
    return channel_kind("beak_force").sensor_rows(nz)  # tangential, vertical


# The [sensors] and [noise] fields of the joint angles and of the beak force, with their sources.
_JOINT_SENSOR_FIELDS = (
    # The quantizer range of every joint channel (noise off: [sensors] bits over it).
    SpecField("joint_angle_range_deg", (-30.0, 30.0), "pair", "deg", MAX_ANGLE_RANGE_DEG),
)
_JOINT_NOISE_FIELDS = (
    # AS5600 magnetic encoder (ams OSRAM datasheet): 12 bits over a full turn.
    SpecField(
        "joint_resolution_deg",
        360.0 / 4096,
        "number",
        "deg",
        MAX_ANGLE_NOISE_DEG,
        positive=True,
        steps_over="joint_range_deg",
    ),
    # Output noise of the AS5600's slow filter 8x (1.1 ms settling, the slowest setting that
    # settles within one 700 Hz sample); 16x: 0.015, 4x: 0.030, 2x: 0.043 deg RMS.
    SpecField("joint_noise_rms_deg", 0.021, "number", "deg", MAX_ANGLE_NOISE_DEG),
    # Random-walk offset; assumption (off).
    SpecField("joint_bias_drift_deg_per_sqrt_s", 0.0, "number", "deg/sqrt(s)", MAX_ANGLE_NOISE_DEG),
    # A full turn.
    SpecField("joint_range_deg", (-180.0, 180.0), "pair", "deg", MAX_ANGLE_RANGE_DEG, zero_inside=True),
)
_FORCE_SENSOR_FIELDS = (
    SpecField("force_tangential_range_N", (-50.0, 50.0), "pair", "N", MAX_FORCE_N),
    # Impacts of stiff bodies reach ~100 N.
    SpecField("force_vertical_range_N", (-10.0, 150.0), "pair", "N", MAX_FORCE_N),
)
_FORCE_NOISE_FIELDS = (
    # MMS101 force sensor (MinebeaMitsumi datasheet): 0.04 N RMS (Fx, Fy), 0.06 N RMS (Fz).
    # Tangential taken as Fx, vertical as Fz (assumption: the sensor's z axis near vertical).
    SpecField(
        "force_noise_rms_N", (0.04, 0.06), "per_channel", "N", MAX_FORCE_N, labels="tangential, vertical"
    ),
    # The digital output's step is not in the datasheet: assumption, well below the noise.
    SpecField(
        "force_resolution_N", 0.01, "number", "N", MAX_FORCE_N, positive=True, steps_over="force_range_N"
    ),
    SpecField("force_bias_drift_N_per_sqrt_s", 0.0, "number", "N/sqrt(s)", MAX_FORCE_N),  # assumption (off)
    # Load rating per force axis (capacity 200 N).
    SpecField("force_range_N", (-40.0, 40.0), "pair", "N", MAX_FORCE_N, zero_inside=True),
    # The MMS101's own signal path, at physics-step resolution before it is read at f_s
    # (codesign.sim.noise.sense_force): the front end saturates, a low-pass filter, a new
    # output word every 1 / force_output_rate_Hz, the latest word read at each sample.
    # Front end (MEMS bridges and AFE ICs) full scale: not in the data sheet. Assumption: it
    # reads up to the sensor's capacity, 200 N (range: the 40 N rating ... the 200 N
    # capacity); the 24-bit output word at 0.001 N a count (+-8388 N) does not clip first.
    SpecField("force_front_end_range_N", (-200.0, 200.0), "pair", "N", MAX_FORCE_N, zero_inside=True),
    # A new output word every 781 us: MMS101 Evakit1 reader written against the data sheet
    # Rev4.1 and the ForceSensorController communication spec Rev.5 (github.com/XG11/
    # MMS101EvalKit-for-Mac, README: "The sensor updates every 781 us"); the board reads it
    # at 1 kHz by default.
    SpecField("force_output_rate_Hz", 1280.0, "number", "Hz", MAX_FORCE_RATE_HZ, positive=True),
    # The filter is not in the data sheet. Assumption: the AFE's delta-sigma converter with a
    # sinc3 decimation filter at the output rate, -3 dB at 0.262 x 1280 Hz = 335 Hz (range:
    # sinc4 0.228 x 1280 = 290 Hz ... sinc1 0.443 x 1280 = 570 Hz), modelled as a Butterworth
    # low-pass of order 2 (range 1 ... 4; 0: no filter).
    SpecField("force_bandwidth_Hz", 335.0, "number", "Hz", MAX_FORCE_RATE_HZ, positive=True),
    SpecField("force_filter_order", 2, "integer", high=MAX_FORCE_FILTER_ORDER),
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
        sensor_fields=_JOINT_SENSOR_FIELDS,
        # The encoders' step is 0.088 deg: the rounding (at most half the last decimal) is 1/1800
        # of a step, far below the noise.
        log_digits=4,
        noise_fields=_JOINT_NOISE_FIELDS,
        white_noise_what=(
            "third differences of the 17 joint angles at {rate_Hz:g} Hz, {runs} runs, 3-sigma clipped"
        ),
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
        sensor_fields=_FORCE_SENSOR_FIELDS,
        log_digits=4,  # the sensor's step is 0.01 N: the rounding is 1/200 of a step
        noise_fields=_FORCE_NOISE_FIELDS,
        white_noise_what=(
            "third differences of the tangential and vertical force at {rate_Hz:g} Hz, {runs} runs, "
            "3-sigma clipped (strikes cut)"
        ),
    ),
)

#: The names ``[sensors] channels`` may list.
SENSOR_CHANNELS: tuple[str, ...] = tuple(k.name for k in CHANNEL_KINDS)


# The look-ups below read CHANNEL_KINDS at each call (a few kinds, a few dozen channels): a kind
# registered at run time (a test's) is found like the others.
def channel_kind(name: str) -> ChannelKind:
    """The kind named ``name`` (a word of ``[sensors] channels``); KeyError for another."""
    for k in CHANNEL_KINDS:
        if k.name == name:
            return k
    raise KeyError(name)


def _by_channel() -> dict[str, ChannelKind]:
    return {c: k for k in CHANNEL_KINDS for c in k.channels}


def kind_of_channel(channel: str) -> ChannelKind:
    """The kind that records ``channel`` (``"C5"``, ``"force_vertical"``); KeyError for another."""
    return _by_channel()[channel]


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
    by_channel = _by_channel()
    for i, c in enumerate(channels):
        kind = by_channel.get(c)
        if kind is not None:
            out[kind.group].append(i)
    out[ALL_GROUP] = list(range(len(channels)))
    return out
