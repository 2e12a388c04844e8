"""The robot's sensing and disturbances: what makes one period differ from the next.

The simulated neck is deterministic; the RobOstrich is not. This module turns the
``[noise]`` section of a spec (:class:`codesign.design.spec.Noise`) into

- the motor command of every trajectory (:func:`motor_knots`, :func:`control_sequence`):
  eq. ``input`` with a per-period amplitude, timing and drift, as the precomputed control sequence that
  :func:`mujoco.rollout` takes (no Python loop per step);
- the plate's height in every period (:func:`plate_offsets_m`), applied through a mocap plate;
- the force sensor's own signal path at physics-step resolution (:func:`force_sensor`,
  :func:`sense_force`): the MMS101's front end saturates, its low-pass filter, and its output
  words (a new one every 1 / ``force_output_rate_Hz``), of which each sample at f_s reads the
  latest; vectorised along the step axis, its state carried from one rollout chunk to the next;
- the sensors (:func:`sense`): bias drift, white noise, saturation and quantization per channel,
  like the AS5600 encoders and the MMS101 force sensor and their converters.

Common random numbers: every draw comes from a generator keyed by ``(noise.seed, stream,
plate class, initial state[, period])``, so two designs evaluated with the same seed see the
same disturbances, and a search ranks bodies, not draws. No draw depends on the design (for
the same period T and f_s the arrays are identical; with another T only the number of samples
differs).

Shapes: a batch is a list of trajectories, each named by its plate class and initial state
(``classes``, ``states``: (nbatch,) ints); raw channels are
``(nbatch, n_period, n_sample, n_channel)`` with the 17 joint angles [rad] first, then the
tangential and vertical beak force [N] (those the spec records).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from codesign.design.channels import CHANNEL_KINDS, channel_kind, channel_names, kind_slices
from codesign.design.spec import Morphology, Noise

__all__ = [
    "ForceSensor",
    "ForceSensorState",
    "MotorKnots",
    "channel_model",
    "control_sequence",
    "held_input_sequence",
    "motor_knots",
    "plate_offsets_m",
    "sense",
    "sense_force",
    "step_sensors",
]

FloatArray = NDArray[np.float64]

# Independent streams of the common random numbers.
_STREAM_MOTOR = 1
_STREAM_PLATE = 2
_STREAM_SENSOR = 3
_STREAM_BIAS = 4


def _rng(noise: Noise, stream: int, *key: int) -> np.random.Generator:
    # A negative key (e.g. "no class") is shifted into the non-negative integers SeedSequence takes.
    return np.random.default_rng([noise.seed, stream, *(k + 2**31 for k in key)])


class MotorKnots(NamedTuple):
    """Per-trajectory motor disturbances at the period boundaries t = p T, p = 0 .. n_period.

    ``amplitude`` relative factor on A (1 = exact), ``timing_s`` delay of the command [s],
    ``drift_m`` added to Dr [m]; each (nbatch, n_period + 1)."""

    amplitude: FloatArray
    timing_s: FloatArray
    drift_m: FloatArray


def motor_knots(noise: Noise, classes: Sequence[int], states: Sequence[int], n_period: int) -> MotorKnots:
    """Draw the motor's jitter of every trajectory (one generator per class and initial state,
    so that the first periods' draws do not depend on how many periods are simulated)."""
    nb = len(classes)
    amp = np.ones((nb, n_period + 1))
    timing = np.zeros((nb, n_period + 1))
    drift = np.zeros((nb, n_period + 1))
    if noise.enabled:
        for b, (c, n) in enumerate(zip(classes, states, strict=True)):
            z = _rng(noise, _STREAM_MOTOR, c, n).standard_normal((n_period + 1, 3))
            amp[b] += noise.motor_amplitude_rms * z[:, 0]
            timing[b] = noise.motor_timing_rms_s * z[:, 1]
            drift[b] = noise.motor_drift_rms_m * z[:, 2]
    return MotorKnots(amp, timing, drift)


def _weights(t: FloatArray, period_s: float, n_knot: int) -> tuple[NDArray[np.int64], FloatArray]:
    """Knot index p and weight w of times t (nstep,) between the boundaries p T and (p + 1) T."""
    pos = t / period_s
    p = np.clip(np.floor(pos).astype(np.int64), 0, n_knot - 2)
    return p, pos - p


def _interpolate(knots: FloatArray, p: NDArray[np.int64], w: FloatArray) -> FloatArray:
    """Linear interpolation of knots (nbatch, n_period + 1) with :func:`_weights`."""
    return knots[:, p] * (1.0 - w) + knots[:, p + 1] * w


def control_sequence(morph: Morphology, knots: MotorKnots | None, t: FloatArray) -> FloatArray:
    """Tendon command u(t) [m] of every trajectory, (nbatch, nstep); (1, nstep) without knots.

    u(t) = a(t) A R cos(2 pi (t - tau(t)) / T) + Dr + d(t) (eq. ``input`` with the motor's jitter),
    where a, tau and d interpolate the knots linearly between period boundaries, so the command
    stays continuous. With ``knots`` None (or noise off) this is exactly eq. ``input``."""
    period_s = morph.input.period_s
    return _jittered_command(morph, knots, t, lambda s: np.cos(2 * np.pi * s / period_s))


def held_input_sequence(
    morph: Morphology, knots: MotorKnots | None, t: FloatArray, values: FloatArray, hold_s: float
) -> FloatArray:
    """Tendon command [m] driven by held random values instead of the cosine, (nbatch, nstep).

    u(t) = a(t) A R v(t - tau(t)) + Dr + d(t) (eq. ``input`` with the cosine replaced by v), where
    v(s) = ``values[:, floor(s / hold_s)]`` (values (nbatch, n_value) in [-1, 1], each held
    ``hold_s`` [s]; before 0 and after the last value the first and last are held) and a, tau,
    d are the motor's jitter as in :func:`control_sequence` (none with ``knots`` None or noise
    off). ``values`` (1, n_value) drives every trajectory alike."""
    n_value = values.shape[1]

    def held(s: FloatArray) -> FloatArray:
        k = np.clip(np.floor(s / hold_s).astype(np.int64), 0, n_value - 1)  # (1 or nbatch, nstep)
        if k.shape[0] == 1:
            v: FloatArray = values[:, k[0]]
            return v
        out: FloatArray = np.take_along_axis(np.broadcast_to(values, (k.shape[0], n_value)), k, axis=1)
        return out

    return _jittered_command(morph, knots, t, held)


def _jittered_command(
    morph: Morphology, knots: MotorKnots | None, t: FloatArray, wave: Callable[[FloatArray], FloatArray]
) -> FloatArray:
    """u(t) = a(t) A R wave(t - tau(t)) + Dr + d(t) [m] (eq. ``input`` with ``wave`` in place of
    the cosine, a value in [-1, 1] of the shifted time (1 or nbatch, nstep) [s]): the motor's
    amplitude, timing and drift jitter interpolated from ``knots`` between period boundaries;
    exactly A R wave(t) + Dr, (1, nstep) or ``wave``'s rows, with ``knots`` None or noise off."""
    inp = morph.input
    scale = np.radians(inp.amplitude_deg) * morph.tendon.pulley_radius_m
    if knots is None or not morph.noise.enabled:
        # eq. ``input``: u(t) = A R wave(t) + Dr
        exact: FloatArray = scale * wave(t[None, :]) + inp.drift_m
        return exact
    p, w = _weights(t, inp.period_s, knots.amplitude.shape[1])
    amp = _interpolate(knots.amplitude, p, w)
    tau = _interpolate(knots.timing_s, p, w)
    drift = _interpolate(knots.drift_m, p, w)
    u: FloatArray = amp * scale * wave(t - tau) + inp.drift_m + drift
    return u


def plate_offsets_m(noise: Noise, classes: Sequence[int], states: Sequence[int], n_period: int) -> FloatArray:
    """Height offset [m] of the plate in every period of every trajectory, (nbatch, n_period).

    Zero when the plate does not move (``noise.moves_plate`` false)."""
    out = np.zeros((len(classes), n_period))
    if noise.moves_plate:
        for b, (c, n) in enumerate(zip(classes, states, strict=True)):
            out[b] = noise.plate_height_rms_m * _rng(noise, _STREAM_PLATE, c, n).standard_normal(n_period)
    return out


class ForceSensor(NamedTuple):
    """The force sensor's signal path between the contact and the samples at f_s.

    ``low``, ``high`` (2,): the front end's saturation [N] (tangential, vertical); ``sos``: the
    low-pass as second-order sections at the physics rate (``(n_section, 6)``, None: no filter);
    ``steps_per_output``: physics steps per output word (physics rate / output rate, need not be
    whole); ``substeps``: physics steps per sample at f_s."""

    low: FloatArray
    high: FloatArray
    sos: FloatArray | None
    steps_per_output: float
    substeps: int

    def start(self, nbatch: int) -> ForceSensorState:
        """The state at the start of a run: at rest with no force (a tared sensor reads 0 N)."""
        n_section = 0 if self.sos is None else len(self.sos)
        return ForceSensorState(np.zeros((n_section, nbatch, 2, 2)), np.zeros((nbatch, 2)))


class ForceSensorState(NamedTuple):
    """What :func:`sense_force` carries from one chunk of steps to the next: ``zi`` the filter's
    state, (n_section, nbatch, 2, 2) (:func:`scipy.signal.sosfilt` along the step axis), and
    ``held`` (nbatch, 2) the latest output word [N] (tangential, vertical)."""

    zi: FloatArray
    held: FloatArray


def force_sensor(morph: Morphology) -> ForceSensor | None:
    """The force sensor of ``morph`` (``[noise]`` ``force_*`` fields), at its physics rate
    f_s x substeps [Hz]; None where nothing passes through it: noise off (the paper's exact,
    idealized force) or no beak force recorded. Its low-pass (``sos``) is None with order 0 or
    a cutoff at or above half the physics rate."""
    nz = morph.noise
    if not nz.enabled or "beak_force" not in morph.sensors.channels:
        return None
    from scipy import signal  # only where a force is sensed: the CLI's start stays light

    # The beak force's signal-path fields (codesign.design.channels).
    order: int = nz.kind_values["force_filter_order"]
    bandwidth_Hz: float = nz.kind_values["force_bandwidth_Hz"]
    rate_Hz = 1.0 / morph.timestep_s
    sos = None
    # A cutoff at or above the physics steps' Nyquist rate removes nothing the simulation can
    # represent (a coarse step, e.g. a log's low f_s): the filter is left out, not refused.
    if order > 0 and bandwidth_Hz < rate_Hz / 2:
        sos = np.asarray(signal.butter(order, bandwidth_Hz, fs=rate_Hz, output="sos"), dtype=float)
    lo, hi = nz.kind_values["force_front_end_range_N"]
    steps_per_output = rate_Hz / nz.kind_values["force_output_rate_Hz"]
    substeps = morph.acquisition.substeps
    return ForceSensor(np.array([lo, lo]), np.array([hi, hi]), sos, steps_per_output, substeps)


#: The channel kinds whose sensor has a signal path at the physics steps, before f_s reads it: the
#: kind's name -> its sensor of a design (None where nothing passes through it). The acquisition
#: runs each through :func:`sense_force` on the kind's rows of sensordata.
STEP_SENSORS: dict[str, Callable[[Morphology], ForceSensor | None]] = {"beak_force": force_sensor}


def step_sensors(morph: Morphology) -> dict[str, ForceSensor]:
    """The signal paths at the physics steps of ``morph``'s recorded kinds (:data:`STEP_SENSORS`)."""
    out: dict[str, ForceSensor] = {}
    for name, make in STEP_SENSORS.items():
        sensor = make(morph)
        if sensor is not None:
            out[name] = sensor
    return out


#: Absolute slack [steps] of the output clock's floor: exact for whole steps per word, and a
#: word time within 1e-6 steps of a step's end counts as taken after that step (the same in
#: every chunking, since only absolute step indices enter).
_CLOCK_SLACK = 1e-6


def _word_step(sensor: ForceSensor, step: NDArray[np.int64]) -> NDArray[np.int64]:
    """For the state after physics step ``step`` (absolute rollout index, time (step + 1) dt):
    the step whose filtered force the sensor's latest output word holds. Word k is taken at
    t_k = k / f_out from the run's start, from the latest step ending at or before t_k; -1 is
    the sensor's initial word (0 N)."""
    spo = sensor.steps_per_output
    word = np.floor((step + 1) / spo + _CLOCK_SLACK)
    return (np.floor(word * spo + _CLOCK_SLACK) - 1).astype(np.int64)


def sense_force(
    sensor: ForceSensor, force: FloatArray, step0: int, state: ForceSensorState
) -> tuple[FloatArray, ForceSensorState]:
    """The force sensor's readings at f_s of one chunk of physics steps.

    ``force`` (nbatch, n_step, 2): the exact force on the beak [N] (tangential = world x,
    vertical = world z) after physics steps ``step0 ... step0 + n_step - 1`` of the run (rollout
    order: entry i is the state after step ``step0 + i``); ``step0`` and ``n_step`` are whole
    multiples of ``sensor.substeps``. The force saturates at the front end, passes the low-pass
    (state carried in ``state``), and each sample at f_s (steps ``step0``, ``step0 + substeps``,
    ...) reads the sensor's latest output word (zero-order hold of the word clock).

    Returns the samples (nbatch, n_step / substeps, 2) [N] and the state after the chunk; a run
    cut into chunks gives the same numbers as in one piece."""
    x = np.clip(force, sensor.low, sensor.high)  # the bridges and the AFE clip before any filter
    if sensor.sos is None:
        y, zi = x, state.zi
    else:
        from scipy import signal

        y, zi = signal.sosfilt(sensor.sos, x, axis=1, zi=state.zi)
    n_step = x.shape[1]
    src = _word_step(sensor, step0 + np.arange(0, n_step, sensor.substeps)) - step0
    out: FloatArray = y[:, np.maximum(src, 0)]
    before = src < 0  # the latest word was taken in an earlier chunk: the one held
    out[:, before] = state.held[:, None, :]
    last = int(_word_step(sensor, np.array([step0 + n_step - 1]))[0]) - step0
    held = y[:, last].copy() if last >= 0 else state.held
    return out, ForceSensorState(zi, held)


class ChannelModel(NamedTuple):
    """Per-channel sensor model (n_channel,) in the data's units (rad, N): white-noise RMS,
    bias drift per sqrt(s), saturation range and quantization step."""

    noise_rms: FloatArray
    bias_drift_per_sqrt_s: FloatArray
    low: FloatArray
    high: FloatArray
    step: FloatArray


def channel_model(morph: Morphology) -> ChannelModel:
    """The sensor model of every recorded channel of ``morph`` (joint angles, then force)."""
    rows: list[list[float]] = []
    for name in morph.sensors.channels:
        kind = channel_kind(name)
        rows += [[float(kind.to_data(v)) for v in row] for row in kind.sensor_model(morph.noise)]
    arr = np.array(rows, dtype=float).reshape(-1, 5)
    return ChannelModel(*(arr[:, k].copy() for k in range(5)))


# Noise is drawn for every channel of every kind (17 joint angles, 2 forces), whatever is
# recorded. A kind added to the registry adds columns to the draws, so it changes the other
# channels' noise; append it last and give it its own stream to keep theirs.
def _n_drawn() -> int:
    """How many channels the noise is drawn for: every kind's (:data:`CHANNEL_KINDS`)."""
    return len(channel_names([k.name for k in CHANNEL_KINDS]))


def _all_channel_index(morph: Morphology) -> list[int] | slice:
    """Index of each recorded channel among all :func:`_n_drawn` (17 joints, 2 forces): draws
    are made for all of them, so that recording fewer channels does not change the others'
    noise. All recorded: ``slice(None)``, which selects them as a view (no copy)."""
    every = kind_slices([k.name for k in CHANNEL_KINDS])
    n_drawn = _n_drawn()
    idx = [i for name in morph.sensors.channels for i in range(n_drawn)[every[name]]]
    return slice(None) if idx == list(range(n_drawn)) else idx


def sense(
    morph: Morphology,
    raw: FloatArray,
    classes: Sequence[int],
    states: Sequence[int],
    first_period: int,
) -> FloatArray:
    """What the robot's sensors report for the exact channels ``raw``.

    ``raw`` (nbatch, n_period, n_sample, n_channel): channels of trajectories (``classes``,
    ``states``) over periods ``first_period ...`` of the run (absolute period index, washout
    included: it keys the draws). Each channel gets a random-walk bias (which starts at 0 at the
    run's first sample), white noise, saturation at its range and quantization to its step
    (round to the nearest level). Returns a new float64 array of the same shape."""
    nb, n_period, n_sample, n_ch = raw.shape
    model = channel_model(morph)
    pick = _all_channel_index(morph)
    nz = morph.noise
    out = np.array(raw, dtype=float, copy=True)
    dt = 1.0 / morph.sensors.sampling_rate_Hz
    drifting = bool(np.any(model.bias_drift_per_sqrt_s > 0))
    n_drawn = _n_drawn()
    for b, (c, n) in enumerate(zip(classes, states, strict=True)):
        for p in range(n_period):
            z = _rng(nz, _STREAM_SENSOR, c, n, first_period + p).standard_normal((n_sample, n_drawn))[:, pick]
            z *= model.noise_rms
            out[b, p] += z
        if drifting:
            total = (first_period + n_period) * n_sample
            walk = np.cumsum(_rng(nz, _STREAM_BIAS, c, n).standard_normal((total, n_drawn))[:, pick], axis=0)
            walk = walk[first_period * n_sample :].reshape(n_period, n_sample, n_ch)
            out[b] += walk * model.bias_drift_per_sqrt_s * np.sqrt(dt)
    # Saturate, then quantize to the nearest level of the channel's step (codes relative to the
    # range's low end, like an ADC's output code).
    np.clip(out, model.low, model.high, out=out)
    codes = np.rint((out - model.low) / model.step)
    top = np.floor((model.high - model.low) / model.step)
    np.clip(codes, 0, top, out=codes)
    quantized: FloatArray = model.low + codes * model.step
    return quantized
