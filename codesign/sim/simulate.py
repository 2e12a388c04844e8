"""Acquisition: every plate class x initial neck state in one batched :func:`mujoco.rollout`.

The hot path has no Python loop per time step: the control u(t) of eq. ``input`` is precomputed, the
rollout runs in chunks of whole periods (to bound memory) on a thread pool with one
:class:`mujoco.MjData` per core, the beak force passes the force sensor's own signal path at
physics-step resolution (:func:`codesign.sim.noise.sense_force`, noise on: its state carried from
chunk to chunk), and the sensors are subsampled to f_s and quantized with numpy. Models disable
the solver warmstart, so chunking changes no number: the result equals a plain ``mj_step`` loop
(:func:`simulate_reference`) to round-off.

Adaptive washout (``acquisition.washout_tolerance`` > 0): the washout runs one period per chunk
and ends at the first period boundary where the stroboscopic state has converged
(:func:`washout_converged`), at least :data:`MIN_ADAPTIVE_WASHOUT` and at most ``n_washout``
periods; the kept periods follow in the same rollout, so no period is simulated twice. Common
random numbers: the kept periods draw their disturbances as if the washout had been the full
``n_washout`` periods (kept period k is keyed ``n_washout + k``, see :func:`_run_periods`), so
two designs, or one design with a fixed and an adaptive washout, see the same disturbances in
the data they are scored on.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.design.changes import with_changes
from codesign.design.channels import channel_kind, kind_slices
from codesign.design.spec import (
    JOINT_NAMES,
    MAX_INITIAL_STATES,
    MAX_PERIODS,
    N_JOINTS,
    Acquisition,
    Morphology,
    read_integer,
)
from codesign.exceptions import ResourceLimitError, SimulationDiverged, SpecError
from codesign.sim import noise as noise_model
from codesign.sim.cpus import usable_cpus
from codesign.sim.model import SENSOR_LAYOUT, BuiltModel, build, channel_rows, sensor_layout, without_contact

__all__ = [
    "Recording",
    "acquire",
    "acquire_driven",
    "driven_memory_bytes",
    "acquire_switching",
    "acquisition_memory_bytes",
    "check_memory",
    "control_signal",
    "initial_states",
    "simulate_reference",
    "raw_channels",
    "summarize",
    "MAX_JOINT_SPEED_RAD_S",
    "STRIKE_GAP_S",
    "free_modes",
]

#: A joint faster than this [rad/s] is a runaway simulation, not a neck.
MAX_JOINT_SPEED_RAD_S = 500.0
_CHUNK_BYTES = 64 * 2**20  # rollout state buffer per chunk
_FATAL_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)
#: Contacts closer than this [s] belong to one strike (bounces): ``summarize`` and
#: :mod:`codesign.sim.strikes` count strikes by it.
STRIKE_GAP_S = 0.05
#: Size of a physics state (mjSTATE_FULLPHYSICS) with the paper's static plate: time, qpos and
#: qvel of the 17 joints and the spool (no actuator state, no plugins); the foam plate adds its two
#: slide joints (:func:`state_size`). And the size of MuJoCo's sensordata (SENSOR_LAYOUT). A test
#: checks both against built models.
STATE_SIZE = 1 + 2 * (N_JOINTS + 1)
_PLATE_DOFS = {"paper": 0, "foam": 2}
SENSOR_SIZE = sum(n for _, n in SENSOR_LAYOUT.values())
#: The fewest washout periods of an adaptive washout: the run starts at rest, off the periodic
#: orbit, so the first period's change always is large; the first test compares the strobes at
#: the ends of periods 1 and 2.
MIN_ADAPTIVE_WASHOUT = 2
#: An environment variable that replaces the memory limit [bytes] (tests, shared machines).
MEMORY_LIMIT_ENV = "CODESIGN_MEMORY_LIMIT_BYTES"

#: Where MuJoCo's warnings go (instead of stderr and a ``MUJOCO_LOG.TXT`` in the working folder):
#: this logger, at WARNING level. It has a ``NullHandler``, so they are silent unless the program
#: configures logging; a diverged simulation is reported as one :class:`SimulationDiverged`.
MUJOCO_LOGGER = logging.getLogger("codesign.sim.mujoco")
MUJOCO_LOGGER.addHandler(logging.NullHandler())
log = logging.getLogger(__name__)


def _mujoco_warning(message: str) -> None:
    MUJOCO_LOGGER.warning("MuJoCo: %s", message)


def _route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings to :data:`MUJOCO_LOGGER` (unless the program set its own handler)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


_route_mujoco_warnings()


@dataclass(frozen=True)
class Recording:
    """Sensor data of one design.

    ``data`` has shape ``(n_class, n_initial_state, n_period, n_sample, n_channel)``: washout
    periods removed, ``n_sample = T f_s``, channels named by ``channels`` (joint angles [rad],
    beak force [N]), quantized to ``bits``. ``time_s`` (n_sample,) is the time within a period.
    ``diagnostics`` holds unquantized extras of the same leading shape: ``contact`` (beak-plate
    contacts, count), ``force_vertical_N`` (the exact vertical beak force at the samples [N],
    before the sensor), ``tendon_slack`` (bool), ``penetration_m``, ``beak_tip_m`` (x, z); and
    one value per period, ``(n_class, n_initial_state, n_period)``: ``force_vertical_peak_N``
    (the largest exact vertical beak force over every physics step of the period [N], the
    strike's true peak, which the samples at f_s may miss)."""

    morphology: Morphology
    data: np.ndarray
    time_s: np.ndarray
    channels: tuple[str, ...]
    initial_qpos_rad: np.ndarray  # (n_initial_state, 17), cranial first
    diagnostics: dict[str, np.ndarray] = field(repr=False)
    seconds: float = 0.0
    #: Washout periods actually simulated (``acquisition.n_washout`` unless the washout is adaptive).
    washout_periods: int = 0

    @property
    def labels(self) -> np.ndarray:
        """Class index of every period, shape (n_class, n_initial_state, n_period)."""
        c, n, p = self.data.shape[:3]
        return np.broadcast_to(np.arange(c)[:, None, None], (c, n, p))


def _default_nthread() -> int:
    """Rollout threads: ``CODESIGN_NTHREAD`` if set (parallel study workers share the cores),
    else one per CPU this process may use (:func:`codesign.sim.cpus.usable_cpus`).

    Raises:
      SpecError: ``CODESIGN_NTHREAD`` that is not a whole number >= 1.
    """
    value = os.environ.get("CODESIGN_NTHREAD", "")
    if not value:
        return usable_cpus()
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise SpecError(
            "CODESIGN_NTHREAD", "CODESIGN_NTHREAD", value, "expected a whole number of threads >= 1"
        )
    return n


def control_signal(morph: Morphology, t: np.ndarray) -> np.ndarray:
    """u(t) = A R cos(2 pi t / T) + Dr [m] (eq. ``input``), A converted from deg to rad: the exact input,
    :func:`codesign.sim.noise.control_sequence` without the motor's jitter."""
    u: np.ndarray = noise_model.control_sequence(morph, None, t)[0]
    return u


def initial_states(
    built: BuiltModel, acquisition: Acquisition | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Reproducible initial neck states: joint angles uniform in +-spread (inside the joint
    ranges), at rest; the spool where the tendon is taut or at u(0), whichever is less.

    ``acquisition`` overrides the design's (count, spread, seed).
    Returns (full physics states (N x nstate), joint angles (N x 17) [rad])."""
    morph = built.morphology
    acq = morph.acquisition if acquisition is None else acquisition
    rng = np.random.default_rng(acq.seed)
    spread = np.radians(acq.initial_angle_spread_deg)
    ranges = np.radians(np.array(morph.geometry.joint_range_deg))
    q = rng.uniform(-spread, spread, size=(acq.n_initial_states, len(JOINT_NAMES)))
    q = np.clip(q, ranges[:, 0], ranges[:, 1])
    model = built.models[0]
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.empty((len(q), mujoco.mj_stateSize(model, spec)))
    jadr, sadr = built.joint_qpos_adr, built.spool_qpos_adr
    u0 = float(control_signal(morph, np.zeros(1))[0])
    tid = model.tendon("tendon").id
    for n, qn in enumerate(q):
        mujoco.mj_resetData(model, data)
        data.qpos[jadr] = qn
        mujoco.mj_kinematics(model, data)
        mujoco.mj_tendon(model, data)
        # The spool site moves straight away from the base bush: length grows by exactly s.
        taut = built.tendon_rest_length_m - data.ten_length[tid]
        data.qpos[sadr] = min(u0, taut)
        data.ctrl[:] = data.qpos[sadr]
        mujoco.mj_getState(model, data, states[n], spec)
    return states, q


def quantize(x: np.ndarray, low: np.ndarray, high: np.ndarray, bits: int) -> np.ndarray:
    """Uniform ``bits``-bit quantization over [low, high] per channel (last axis); values out
    of range saturate, like an ADC. Returns the reconstructed values (same units)."""
    levels = 2**bits - 1
    step = (high - low) / levels
    codes = np.clip(np.rint((x - low) / step), 0, levels)
    quantized: np.ndarray = low + codes * step
    return quantized


def _channel_ranges(morph: Morphology) -> tuple[np.ndarray, np.ndarray]:
    """Saturation range of every recorded channel: the robot's sensors with noise on, the
    declared quantizer ranges of ``[sensors]`` with it off."""
    if morph.noise.enabled:
        model = noise_model.channel_model(morph)
        return model.low, model.high
    ranges = [r for name in morph.sensors.channels for r in _quantizer_ranges(morph, name)]
    lo, hi = zip(*ranges, strict=True)
    return np.array(lo), np.array(hi)


def _quantizer_ranges(morph: Morphology, name: str) -> list[tuple[float, float]]:
    """The ``[sensors]`` range of each channel of the kind ``name``, in the recording's unit."""
    kind = channel_kind(name)
    return [
        (float(kind.to_data(lo)), float(kind.to_data(hi))) for lo, hi in kind.quantizer_range(morph.sensors)
    ]


def raw_channels(morph: Morphology, sensordata: np.ndarray) -> np.ndarray:
    """Select the recorded channels from MuJoCo sensordata (..., nsensordata): joint angles
    [rad] and the force of the plate on the beak, tangential (world x) and vertical (world z)
    [N]."""
    # With geom1 = plate, geom2 = beak, the net-force contact sensor gives the force that the
    # plate exerts on the beak, in the world frame (checked in tests: +z at rest).
    parts = [sensordata[..., channel_rows(name)] for name in morph.sensors.channels]
    return np.concatenate(parts, axis=-1)


def _period_peaks(sensordata: np.ndarray, n_period: int) -> np.ndarray:
    """The largest exact vertical beak force [N] of each period over all its physics steps:
    ``sensordata`` (nbatch, n_period x steps per period, nsensordata) -> (nbatch, n_period)."""
    fz = sensordata[:, :, sensor_layout()["contact"][0] + 2]
    peaks: np.ndarray = fz.reshape(fz.shape[0], n_period, -1).max(axis=2).astype(np.float32)
    return peaks


def _diagnostics(built: BuiltModel, sensordata: np.ndarray) -> dict[str, np.ndarray]:
    layout = sensor_layout()
    f, p = layout["contact_found"][0], layout["penetration"][0]
    t, b = layout["tendon_length"][0], layout["beak_tip"][0]
    c0 = layout["contact"][0]
    return {
        "contact": sensordata[..., f].astype(np.int8),
        "force_vertical_N": sensordata[..., c0 + 2].astype(np.float32),  # exact, before any sensor
        "tendon_slack": sensordata[..., t] < built.tendon_rest_length_m - 1e-4,
        "penetration_m": sensordata[..., p].astype(np.float32),
        "beak_tip_m": sensordata[..., [b, b + 2]].astype(np.float32),
    }


def _check(
    built: BuiltModel, state: np.ndarray, t0: float, step0: int, n_states: int, datas: list[mujoco.MjData]
) -> None:
    """Raise SimulationDiverged on NaN, an automatic reset (time jumps back) or runaway speed."""
    model = built.models[0]
    dt = model.opt.timestep
    nv = model.nv
    qvel = state[:, :, 1 + model.nq : 1 + model.nq + nv]
    times = state[:, :, 0]
    expected = t0 + dt * np.arange(1, state.shape[1] + 1)
    tol = 1e-6 * max(1.0, expected[-1])
    # Fast path, one pass each: NaN propagates through a sum, and a reset anywhere in the chunk
    # leaves the final time short of the expected one.
    if (
        np.isfinite(state.sum())
        and np.abs(times[:, -1] - expected[-1]).max() <= tol
        and np.abs(qvel).max() <= MAX_JOINT_SPEED_RAD_S
        and not any(d.warning[w].number for d in datas for w in _FATAL_WARNINGS)
    ):
        return
    bad_time = np.abs(times - expected) > tol
    bad_nan = ~np.isfinite(state).all(axis=2)
    bad_speed = np.abs(qvel).max(axis=2) > MAX_JOINT_SPEED_RAD_S
    for mask, reason in (
        (bad_nan, "NaN or Inf in the state"),
        (bad_time, "MuJoCo reset the simulation (bad QACC: unstable accelerations)"),
        (bad_speed, f"runaway: a joint moved faster than {MAX_JOINT_SPEED_RAD_S:g} rad/s"),
    ):
        if mask.any():
            b = int(np.flatnonzero(mask.any(axis=1))[0])
            k = int(np.flatnonzero(mask[b])[0])
            raise SimulationDiverged(built.morphology.name, reason, step0 + k, b // n_states, b % n_states)
    for d in datas:
        for w in _FATAL_WARNINGS:
            if d.warning[w].number:
                # The thread's data does not tell which trajectory warned: -1 marks "unknown".
                raise SimulationDiverged(built.morphology.name, f"MuJoCo warning {w.name}", step0, -1, -1)


def _available_memory_bytes() -> int | None:
    """The memory this process may still take: MemAvailable of /proc/meminfo (free pages
    and reclaimable cache), else the free physical pages, and at most what is left below a
    cgroup v2 limit and below the process's address-space limit (``ulimit -v``); None where
    none of these can be read."""
    available: int | None = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                available = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        available = None
    if available is None:
        try:
            available = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
        except (OSError, ValueError, AttributeError):
            return None
    try:
        cgroup = Path("/sys/fs/cgroup")
        high = (cgroup / "memory.max").read_text().strip()
        if high != "max":
            left = int(high) - int((cgroup / "memory.current").read_text())
            available = min(available, max(0, left))
    except (OSError, ValueError):
        pass
    address_space = _address_space_left_bytes()
    if address_space is not None:
        available = min(available, address_space)
    return available


def _address_space_left_bytes() -> int | None:
    """What is left below the process's address-space limit (``RLIMIT_AS``, ``ulimit -v``): the
    limit less the virtual memory it maps now (VmSize of /proc/self/status); None without a
    limit or where either cannot be read."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return max(0, soft - int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        return None
    return None


def memory_limit_bytes() -> tuple[int | None, str]:
    """The memory limit [bytes] of a run and where it comes from: ``CODESIGN_MEMORY_LIMIT_BYTES``
    if set, else the memory available now (None: unknown, nothing is refused).

    Raises:
      SpecError: the variable is set but is not a number of bytes > 0.
    """
    text = os.environ.get(MEMORY_LIMIT_ENV)
    if text:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise SpecError("environment", MEMORY_LIMIT_ENV, text, "expected a number of bytes > 0")
        return int(value), MEMORY_LIMIT_ENV
    return _available_memory_bytes(), f"available memory; {MEMORY_LIMIT_ENV} sets another"


def check_memory(needed_bytes: int, what: str, detail: str) -> None:
    """Refuse a run whose estimate ``needed_bytes`` exceeds :func:`memory_limit_bytes`.

    Raises:
      ResourceLimitError: one line with ``what``, the estimate, ``detail`` and the limit.
    """
    limit, source = memory_limit_bytes()
    shown = "none" if limit is None else f"{limit / 2**20:,.0f} MiB ({source.split(';')[0]})"
    log.info("%s: needs about %.0f MiB (%s); limit %s", what, needed_bytes / 2**20, detail, shown)
    if limit is not None and needed_bytes > limit:
        raise ResourceLimitError(what, needed_bytes, detail, limit, source)


def state_size(morph: Morphology) -> int:
    """The size of a physics state of ``morph``'s model (mjSTATE_FULLPHYSICS)."""
    return STATE_SIZE + 2 * _PLATE_DOFS[morph.environment.contact_model]


def _periods_per_chunk(nbatch: int, steps_per_period: int, n_periods: int, nstate: int) -> int:
    """Periods per rollout call: as many as keep the float64 states under ``_CHUNK_BYTES``, at
    least one (what :func:`_run_periods` runs and :func:`_run_bytes` counts)."""
    return max(1, min(n_periods, _CHUNK_BYTES // (8 * nbatch * steps_per_period * nstate)))


def _run_bytes(morph: Morphology, nbatch: int, n_periods: int, n_keep: int) -> int:
    """Upper estimate [bytes] of what :func:`_run_periods` and :func:`_sense` allocate at once."""
    spp = morph.samples_per_period
    steps_per_period = spp * morph.acquisition.substeps
    n_ch = len(morph.sensors.channel_names)
    nstate = state_size(morph)
    periods_per_chunk = _periods_per_chunk(nbatch, steps_per_period, n_periods, nstate)
    chunk_steps = periods_per_chunk * steps_per_period
    kept = nbatch * n_keep * spp  # kept samples of every trajectory
    data = 8 * kept * n_ch  # the float64 channels
    # Rollout buffers (state and sensordata) twice (the last, shorter chunk gets its own pair)
    # and the control sequence (motor, plate position: at most 8 values a step).
    buffers = 8 * nbatch * chunk_steps * (2 * (nstate + SENSOR_SIZE) + 8)
    # A chunk's samples: the subsampled sensordata, the picked channels and their concatenation.
    samples = 8 * nbatch * periods_per_chunk * spp * (SENSOR_SIZE + 2 * n_ch)
    # The force sensor's path at every step of a chunk: the two force components clipped and
    # filtered, and a temporary of the filter (three arrays of 2 values a step).
    force_path = 8 * nbatch * chunk_steps * 3 * 2
    # Diagnostics, 18 bytes a kept sample (int8 contact, bool slack, four float32), twice while
    # the chunks are concatenated.
    diagnostics = 2 * 18 * kept
    # The raw channels, the sensor model's copy, its codes and two temporaries of the same size.
    return 5 * data + buffers + samples + force_path + diagnostics


def _with_acquisition(morph: Morphology, n_initial_states: int | None, n_periods: int | None) -> Morphology:
    """``morph`` with the acquisition's counts overridden (the washout shortened to fit, with a
    note on the log: the CLI refuses such a request instead)."""
    acq = morph.acquisition
    if n_initial_states is None and n_periods is None:
        return morph
    # The spec's caps hold for an override as for a file (it would bypass them: no re-parse).
    if n_initial_states is not None:
        read_integer("acquire", "n_initial_states", n_initial_states, low=1, high=MAX_INITIAL_STATES)
    if n_periods is not None:
        read_integer("acquire", "n_periods", n_periods, low=1, high=MAX_PERIODS)
    acq = replace(
        acq,
        n_initial_states=n_initial_states or acq.n_initial_states,
        n_periods=n_periods or acq.n_periods,
    )
    if acq.n_washout >= acq.n_periods:
        log.info(
            "%s: washout shortened from %d to %d periods to fit n_periods = %d",
            morph.name, acq.n_washout, acq.n_periods - 1, acq.n_periods,
        )  # fmt: skip
        acq = replace(acq, n_washout=acq.n_periods - 1)
    counts = {
        "n_initial_states": acq.n_initial_states,
        "n_periods": acq.n_periods,
        "n_washout": acq.n_washout,
    }
    return with_changes(morph, {f"acquisition.{k}": v for k, v in counts.items()})


def acquisition_memory_bytes(
    morph: Morphology,
    *,
    n_classes: int | None = None,
    n_initial_states: int | None = None,
    n_periods: int | None = None,
) -> int:
    """An upper estimate of the memory [bytes] :func:`acquire` needs at its peak, with the same
    arguments: from the batch (classes x initial states), the periods, the samples per period
    (T f_s), the substeps and the channels. It counts the float64 arrays the acquisition
    allocates: the channels (five arrays of their size at the sensor model's peak: the raw
    channels, the sensed copy, its codes, two temporaries), the rollout's chunk buffers
    (states, sensordata, control; at least one period, 64 MiB of states otherwise), the force
    sensor's path over a chunk's steps and the diagnostics; MuJoCo's own data (a few MB per
    thread) is left out."""
    morph = _with_acquisition(morph, n_initial_states, n_periods)
    acq = morph.acquisition
    n_cls = morph.environment.n_classes if n_classes is None else n_classes
    return _run_bytes(morph, n_cls * acq.n_initial_states, acq.n_periods, acq.n_periods - acq.n_washout)


def _size_detail(morph: Morphology, nbatch: int, n_periods: int) -> str:
    return (
        f"{nbatch} trajectories x {n_periods} periods x {morph.samples_per_period} samples x "
        f"{morph.acquisition.substeps} substeps, {len(morph.sensors.channel_names)} channels"
    )


def acquire(
    morph: Morphology,
    *,
    n_classes: int | None = None,
    n_initial_states: int | None = None,
    n_periods: int | None = None,
    nthread: int | None = None,
    quantized: bool = True,
    built: BuiltModel | None = None,
) -> Recording:
    """Record C plate classes x N initial states x P periods of a design in batched rollouts.

    Args:
      morph: the design.
      n_classes: use the first ``n_classes`` plate classes (default: all of the spec).
      n_initial_states: override the spec's initial states N.
      n_periods: override the spec's periods P (P includes the washout).
      nthread: rollout threads (default: ``CODESIGN_NTHREAD`` or one per core).
      quantized: what the sensors report: with ``noise.enabled`` the robot's sensor model (the
        force sensor's signal path, :func:`codesign.sim.noise.sense_force`, then
        :func:`codesign.sim.noise.sense`), else the spec's bits over its ranges. False gives the
        exact float64 channels, no sensor at all (the motor and plate disturbances still act).

    Returns:
      A :class:`Recording` whose data is (C, N, P - P_washout, T f_s, channels).

    Raises:
      SimulationDiverged: NaN, a MuJoCo reset (bad QACC) or runaway speed, naming the step.
      ResourceLimitError: :func:`acquisition_memory_bytes` is above :func:`memory_limit_bytes`
        (checked before anything is built or allocated).
    """
    t_start = time.perf_counter()
    morph = _with_acquisition(morph, n_initial_states, n_periods)
    acq = morph.acquisition
    n_cls = morph.environment.n_classes if n_classes is None else n_classes
    if not 1 <= n_cls <= morph.environment.n_classes:
        raise ValueError(f"n_classes must be in 1 ... {morph.environment.n_classes}, got {n_cls}")
    check_memory(
        _run_bytes(morph, n_cls * acq.n_initial_states, acq.n_periods, acq.n_periods - acq.n_washout),
        f"the acquisition of design {morph.name!r}",
        _size_detail(morph, n_cls * acq.n_initial_states, acq.n_periods),
    )
    # The model does not depend on the acquisition settings: reuse a given build when only those differ.
    # Another noise seed keeps the model too, unless the plate's being a mocap body changes.
    if (
        built is None
        or replace(built.morphology, acquisition=acq, noise=morph.noise) != morph
        or (built.morphology.noise.moves_plate != morph.noise.moves_plate)
    ):
        built = build(morph)
    states0, q0 = initial_states(built, acq)
    n_states = len(states0)
    models = [built.models[c] for c in range(n_cls) for _ in range(n_states)]
    init = np.tile(states0, (n_cls, 1))

    nthread = _default_nthread() if nthread is None else nthread
    classes = np.repeat(np.arange(n_cls), n_states)
    state_ids = np.tile(np.arange(n_states), n_cls)
    out, diag, washout = _run_periods(
        built,
        morph,
        lambda period: models,
        init,
        acq.n_periods,
        acq.n_washout,
        nthread,
        classes,
        state_ids,
        acq.washout_tolerance,
        sensed=quantized,
    )
    spp = morph.samples_per_period
    n_keep = acq.n_periods - acq.n_washout
    n_ch = out.shape[-1]
    if quantized:
        out = _sense(morph, out, classes, state_ids, acq.n_washout)
    shape = (n_cls, n_states, n_keep, spp)
    diagnostics = {k: v.reshape(n_cls, n_states, *v.shape[1:]) for k, v in diag.items()}
    return Recording(
        morphology=morph,
        data=out.reshape(*shape, n_ch),
        time_s=np.arange(spp) / morph.sensors.sampling_rate_Hz,
        channels=morph.sensors.channel_names,
        initial_qpos_rad=q0,
        diagnostics=diagnostics,
        seconds=time.perf_counter() - t_start,
        washout_periods=washout,
    )


def _sense(
    morph: Morphology, raw: np.ndarray, classes: np.ndarray, states: np.ndarray, first_period: int
) -> np.ndarray:
    """The recorded channels (nbatch, n_period, n_sample, n_channel) as the sensors report them."""
    if morph.noise.enabled:
        return noise_model.sense(morph, raw, classes.tolist(), states.tolist(), first_period)
    lo, hi = _channel_ranges(morph)
    return quantize(raw, lo, hi, morph.sensors.bits)


def washout_converged(
    start: np.ndarray, period: np.ndarray, qpos_index: np.ndarray, qvel_index: np.ndarray, tolerance: float
) -> bool:
    """Whether the stroboscopic state (once per period, at the same phase) has converged.

    ``start`` (nbatch, nstate) is the physics state at the start of a period, ``period``
    (nbatch, n_step, nstate) the state after each of its steps (the last one: the state at its
    end, the next strobe); ``qpos_index`` / ``qvel_index`` pick the 17 joint angles [rad] and
    speeds [rad/s]. Converged: for every trajectory (plate class x initial state), the largest
    change of a joint angle between the two strobes is at most ``tolerance`` times the
    trajectory's angle scale (the largest peak-to-peak swing of a joint over the period), and the
    largest change of a joint speed at most ``tolerance`` times its speed scale (the largest
    joint speed over the period)."""
    q = period[:, :, qpos_index]
    v = period[:, :, qvel_index]
    tiny = np.finfo(float).tiny
    scale_q = np.maximum(np.ptp(q, axis=1).max(axis=1), tiny)
    scale_v = np.maximum(np.abs(v).max(axis=(1, 2)), tiny)
    dq = np.abs(q[:, -1] - start[:, qpos_index]).max(axis=1)
    dv = np.abs(v[:, -1] - start[:, qvel_index]).max(axis=1)
    return bool(np.all(dq <= tolerance * scale_q) and np.all(dv <= tolerance * scale_v))


def _run_periods(
    built: BuiltModel,
    morph: Morphology,
    models_at: Callable[[int], list[mujoco.MjModel]],
    init: np.ndarray,
    n_periods: int,
    n_washout: int,
    nthread: int,
    classes: np.ndarray,
    states: np.ndarray,
    washout_tolerance: float = 0.0,
    *,
    sensed: bool = True,
    command: Callable[[noise_model.MotorKnots | None, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray], int]:
    """Roll ``init`` (nbatch x nstate) forward ``n_periods`` periods in chunks of whole periods.

    ``models_at(period)`` gives the batch's models for a period; a chunk never spans a change of
    models (the state carries over: all models have the same sizes). ``classes`` and
    ``states`` (nbatch,) key each trajectory's disturbances (:mod:`codesign.sim.noise`); the motor
    command and, with a moving plate, the plate's position are precomputed control sequences.

    ``washout_tolerance`` > 0 makes the washout adaptive: the washout periods run one per chunk
    and the washout ends after ``w`` periods, ``MIN_ADAPTIVE_WASHOUT <= w <= n_washout``, at the
    first strobe that :func:`washout_converged` accepts; the ``n_periods - n_washout`` kept
    periods follow, ``w + n_periods - n_washout`` periods in all. The disturbance keys of the
    kept periods are those of a full washout: period ``w + k`` takes the motor knots and plate
    height of period ``n_washout + k`` (the command stays continuous: the first kept period
    starts from the washout's last knot), and the sensors are keyed by ``n_washout + k`` (the
    caller's ``first_period``). With ``w = n_washout`` this is the fixed washout, number for number.

    ``sensed`` (with noise on): the force channels are what the force sensor passes on
    (:func:`codesign.sim.noise.sense_force`: its front end's saturation, low-pass and output
    words, run over every step of every period, washout included, its state carried across
    chunks), before :func:`codesign.sim.noise.sense`; else the exact force at the samples.

    ``command(knots, t)`` replaces eq. ``input`` (:func:`codesign.sim.noise.control_sequence`):
    the motor command [m] (nbatch or 1, nstep) at times t [s] (nstep,) given the motor's jitter.

    Returns the raw channels (nbatch, n_periods - n_washout, T f_s, n_channel), the diagnostics
    of the kept periods and the washout periods simulated."""
    nbatch, nstate = init.shape
    sub = morph.acquisition.substeps
    spp = morph.samples_per_period
    steps_per_period = spp * sub
    model = built.models[0]
    periods_per_chunk = _periods_per_chunk(nbatch, steps_per_period, n_periods, nstate)
    datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
    n_keep = n_periods - n_washout
    out = np.empty((nbatch, n_keep, spp, len(morph.sensors.channel_names)))
    diag_parts: list[dict[str, np.ndarray]] = []
    dt = model.opt.timestep
    chunk_steps = periods_per_chunk * steps_per_period
    buffers = (np.empty((nbatch, chunk_steps, nstate)), np.empty((nbatch, chunk_steps, model.nsensordata)))
    steps_idx = np.arange(chunk_steps)
    n_states = morph.acquisition.n_initial_states
    disturbances = _Disturbances.draw(morph, model, classes, states, n_periods)
    # The kinds whose sensors filter at the physics steps (the force sensor), their state and
    # where they are in sensordata and among the recorded channels.
    step_sensors = noise_model.step_sensors(morph) if sensed else {}
    step_states = {name: sensor.start(nbatch) for name, sensor in step_sensors.items()}
    in_record = kind_slices(morph.sensors.channels)
    adaptive = washout_tolerance > 0 and n_washout > MIN_ADAPTIVE_WASHOUT
    washout = n_washout  # the periods of washout; an adaptive one is settled when `settled`
    settled = not adaptive
    with mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0) as runner:
        period = 0
        state = init
        while period < washout + n_keep:
            models = models_at(period)
            # Until an adaptive washout has converged: one period at a time (the first chunk
            # reaches the first strobe that is tested), so that none runs with the wrong keys.
            most = min(periods_per_chunk, washout + n_keep - period)
            if not settled:
                most = min(most, max(1, MIN_ADAPTIVE_WASHOUT - period))
            n_p = _periods_alike(models_at, models, period, most)
            n_steps = n_p * steps_per_period
            step0 = period * steps_per_period
            t_steps = (step0 + steps_idx[:n_steps]) * dt
            control = disturbances.control(morph, command, t_steps, period, n_p, steps_per_period)
            st, sd = _roll(runner, models, datas, state, control, disturbances.control_spec, buffers, n_steps)
            _check(built, st, step0 * dt, step0, n_states, datas)
            start, state = state, st[:, -1].copy()
            # Sample k of a period is the sensor reading at physics step k * substeps.
            samples = sd[:, ::sub].reshape(nbatch, n_p, spp, -1)
            first = max(0, washout - period)
            sensed_steps = _sense_steps(step_sensors, step_states, sd, step0)
            if first < n_p:
                kept = out[:, period + first - washout : period + n_p - washout]
                diag_parts.append(
                    _keep_periods(built, morph, kept, samples, sd, sensed_steps, in_record, first)
                )
            period += n_p
            if not settled and period >= MIN_ADAPTIVE_WASHOUT:
                # The strobe that starts the chunk's last period.
                strobe = start if n_p == 1 else st[:, -steps_per_period - 1]
                if period >= n_washout or _converged(
                    built, strobe, st[:, -steps_per_period:], washout_tolerance
                ):
                    settled, washout = True, period
                    disturbances = disturbances.keyed_as_full_washout(washout, n_washout)
    diag = {k: np.concatenate([d[k] for d in diag_parts], axis=1) for k in diag_parts[0]}
    return out, diag, washout


def _roll(
    runner: mj_rollout.Rollout,
    models: list[mujoco.MjModel],
    datas: list[mujoco.MjData],
    state: np.ndarray,
    control: np.ndarray,
    control_spec: int,
    buffers: tuple[np.ndarray, np.ndarray],
    n_steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Roll ``state`` (nbatch, nstate) ``n_steps`` physics steps under ``control``; returns the
    states and sensordata after each step, (nbatch, n_steps, nstate) and (nbatch, n_steps,
    nsensordata), in ``buffers`` (a whole chunk's) where the chunk is whole."""
    st, sd = buffers[0][:, :n_steps], buffers[1][:, :n_steps]
    if n_steps != buffers[0].shape[1]:  # a sliced buffer is not contiguous: rollout needs whole arrays
        st, sd = np.empty_like(st), np.empty_like(sd)
    runner.rollout(
        models,
        datas,
        state,
        control,
        control_spec=control_spec,
        state=st,
        sensordata=sd,
        nstep=n_steps,
    )
    return st, sd


def _sense_steps(
    step_sensors: dict[str, noise_model.ForceSensor],
    step_states: dict[str, noise_model.ForceSensorState],
    sensordata: np.ndarray,
    step0: int,
) -> dict[str, np.ndarray]:
    """Each step sensor's readings at f_s over a chunk whose physics steps start at ``step0``,
    from its kind's rows of ``sensordata`` (nbatch, n_step, nsensordata); carries each one's
    state on in ``step_states``."""
    sensed = {}
    for name, sensor in step_sensors.items():
        # The kind's rows as a strided view: the sensor's clip makes the one copy.
        sensed[name], step_states[name] = noise_model.sense_force(
            sensor, sensordata[:, :, channel_rows(name)], step0, step_states[name]
        )
    return sensed


def _converged(built: BuiltModel, start: np.ndarray, period: np.ndarray, tolerance: float) -> bool:
    """:func:`washout_converged` on the joints of ``built``'s models."""
    model = built.models[0]
    qpos_index = 1 + built.joint_qpos_adr
    qvel_index = 1 + model.nq + np.array([model.jnt_dofadr[model.joint(j).id] for j in JOINT_NAMES])
    return washout_converged(start, period, qpos_index, qvel_index, tolerance)


def _periods_alike(
    models_at: Callable[[int], list[mujoco.MjModel]], models: list[mujoco.MjModel], period: int, most: int
) -> int:
    """How many periods from ``period`` on (at least 1, at most ``most``) run on ``models``."""
    n_p = 1
    while n_p < most and models_at(period + n_p) == models:
        n_p += 1
    return n_p


def _keep_periods(
    built: BuiltModel,
    morph: Morphology,
    kept: np.ndarray,
    samples: np.ndarray,
    sensordata: np.ndarray,
    sensed_steps: dict[str, np.ndarray],
    in_record: dict[str, slice],
    first: int,
) -> dict[str, np.ndarray]:
    """Write a chunk's periods from ``first`` on into ``kept`` (nbatch, n_kept, T f_s, n_channel):
    the raw channels of ``samples`` (nbatch, n_p, T f_s, nsensordata), with each step sensor's
    kind (``sensed_steps``, its readings at f_s over the chunk) in its ``in_record`` columns; and
    return their diagnostics, with the vertical force's peak per period from ``sensordata``
    (nbatch, n_step, nsensordata) at every physics step."""
    nbatch, n_p, spp = samples.shape[:3]
    kept[:] = raw_channels(morph, samples[:, first:])
    for name, sensed_rows in sensed_steps.items():
        kept[..., in_record[name]] = sensed_rows.reshape(nbatch, n_p, spp, -1)[:, first:]
    diag = _diagnostics(built, samples[:, first:])
    diag["force_vertical_peak_N"] = _period_peaks(sensordata, n_p)[:, first:]
    return diag


@dataclass(frozen=True)
class _Disturbances:
    """What a run is driven with besides the models: the motor's jitter at each period boundary
    (``knots``, None with noise off), and with a moving plate its height offset per period
    (``heights_m`` (nbatch, n_period) [m], added to the plate's rest position ``plate_pos_m``);
    ``control_spec`` the rollout's control vector, [u] or [u, x, y, z] with the plate's position."""

    knots: noise_model.MotorKnots | None
    heights_m: np.ndarray | None
    plate_pos_m: np.ndarray | None
    control_spec: int

    @classmethod
    def draw(
        cls, morph: Morphology, model: mujoco.MjModel, classes: np.ndarray, states: np.ndarray, n_periods: int
    ) -> _Disturbances:
        """The disturbances of trajectories keyed ``classes`` x ``states`` (nbatch,) over ``n_periods``."""
        noise = morph.noise
        knots = None
        if noise.enabled:
            knots = noise_model.motor_knots(noise, classes.tolist(), states.tolist(), n_periods)
        control_spec = mujoco.mjtState.mjSTATE_CTRL
        if not noise.moves_plate:
            return cls(knots, None, None, int(control_spec))
        # The plate is a mocap body: its position is part of the control vector [u, x, y, z].
        control_spec |= mujoco.mjtState.mjSTATE_MOCAP_POS
        plate_pos = model.body("plate").pos.copy()
        heights = noise_model.plate_offsets_m(noise, classes.tolist(), states.tolist(), n_periods)
        return cls(knots, heights, plate_pos, int(control_spec))

    def control(
        self,
        morph: Morphology,
        command: Callable[[noise_model.MotorKnots | None, np.ndarray], np.ndarray] | None,
        t_steps: np.ndarray,
        period: int,
        n_p: int,
        steps_per_period: int,
    ) -> np.ndarray:
        """The control sequence (nbatch or 1, n_step, 1 or 4) of the ``n_p`` periods from ``period``
        at the physics steps' times ``t_steps`` [s]: the motor command (eq. ``input``, or
        ``command``), with a moving plate followed by the plate's position [m]."""
        if command is None:
            u = noise_model.control_sequence(morph, self.knots, t_steps)
        else:
            u = command(self.knots, t_steps)
        n_steps = len(t_steps)
        control = u.reshape(u.shape[0], n_steps, 1)
        if self.heights_m is not None and self.plate_pos_m is not None:
            nbatch = self.heights_m.shape[0]
            pos = np.broadcast_to(self.plate_pos_m, (nbatch, n_p, 3)).copy()
            pos[..., 2] += self.heights_m[:, period : period + n_p]
            pos = np.repeat(pos, steps_per_period, axis=1)  # (nbatch, n_steps, 3)
            control = np.concatenate([np.broadcast_to(control, (nbatch, n_steps, 1)), pos], axis=2)
        return np.ascontiguousarray(control)

    def keyed_as_full_washout(self, washout: int, n_washout: int) -> _Disturbances:
        """After a washout of ``washout`` periods: the kept periods take the keys of periods
        ``n_washout``, ``n_washout + 1``, ... (the motor's knots from the washout's last one on)."""
        knots, heights = self.knots, self.heights_m
        if knots is not None:
            knots = noise_model.MotorKnots(
                *(np.concatenate([k[:, : washout + 1], k[:, n_washout + 1 :]], axis=1) for k in knots)
            )
        if heights is not None:
            heights = np.concatenate([heights[:, :washout], heights[:, n_washout:]], axis=1)
        return replace(self, knots=knots, heights_m=heights)


@dataclass(frozen=True)
class SwitchingRun:
    """A plate-switching run (the robot's turntable): the plate takes ``class_sequence`` in
    turn for ``periods_per_class`` periods each, without stopping the neck.

    ``stream`` (n_initial_state, n_time, n_channel) quantized channels after the washout (sample
    0 starts a period); ``labels`` (n_time,) the plate's class at each sample."""

    stream: np.ndarray
    labels: np.ndarray
    class_sequence: tuple[int, ...]
    periods_per_class: int
    channels: tuple[str, ...]


def acquire_switching(
    morph: Morphology,
    class_sequence: Sequence[int],
    periods_per_class: int,
    *,
    nthread: int | None = None,
    built: BuiltModel | None = None,
) -> SwitchingRun:
    """Simulate every initial state of ``morph`` through a plate-switching run.

    The spec's ``n_washout`` periods run first on ``class_sequence[0]`` and are discarded.
    Raises SimulationDiverged like :func:`acquire`."""
    if periods_per_class < 1 or not class_sequence:
        raise ValueError("need periods_per_class >= 1 and a non-empty class_sequence")
    n_cls = morph.environment.n_classes
    if any(not 0 <= c < n_cls for c in class_sequence):
        raise ValueError(f"classes must be in 0 ... {n_cls - 1}, got {list(class_sequence)}")
    acq = morph.acquisition
    schedule = [class_sequence[0]] * acq.n_washout + [
        c for c in class_sequence for _ in range(periods_per_class)
    ]
    check_memory(
        _run_bytes(morph, acq.n_initial_states, len(schedule), len(schedule) - acq.n_washout),
        f"the plate-switching run of design {morph.name!r}",
        _size_detail(morph, acq.n_initial_states, len(schedule)),
    )
    built = build(morph) if built is None else built
    init, _ = initial_states(built, acq)
    n_states = len(init)
    nthread = _default_nthread() if nthread is None else nthread
    # The plate changes within a run: its draws are keyed by "no class" (-1) and the state.
    classes = np.full(n_states, -1)
    state_ids = np.arange(n_states)
    out, _, _ = _run_periods(  # a fixed washout: the schedule counts its periods
        built,
        morph,
        lambda p: [built.models[schedule[p]]] * n_states,
        init,
        len(schedule),
        acq.n_washout,
        nthread,
        classes,
        state_ids,
    )
    out = _sense(morph, out, classes, state_ids, acq.n_washout)
    spp = morph.samples_per_period
    labels = np.repeat(np.asarray(class_sequence, dtype=np.int64), periods_per_class * spp)
    return SwitchingRun(
        out.reshape(n_states, -1, out.shape[-1]),
        labels,
        tuple(class_sequence),
        periods_per_class,
        morph.sensors.channel_names,
    )


@dataclass(frozen=True)
class DrivenRun:
    """A run driven by held random inputs (the IPC experiment, :func:`acquire_driven`).

    ``inputs`` (n_run, n_input) the values in [-1, 1] after the washout, one per hold;
    ``states`` (n_run, n_input, n_channel) the recorded channels (joint angles [rad], beak
    force [N]) at the last sample of each hold, the state after its input; ``channels`` names
    them; ``hold_samples`` samples a hold; ``seconds`` the wall time of the simulation [s]."""

    inputs: np.ndarray
    states: np.ndarray
    channels: tuple[str, ...]
    hold_samples: int
    washout_inputs: int
    seconds: float


def driven_periods(morph: Morphology, n_input: int, hold_samples: int, n_washout_input: int) -> int:
    """Periods T of ``morph`` that hold ``n_washout_input + n_input`` inputs of ``hold_samples``
    samples (the rollout runs in whole periods; the last period's rest is simulated and dropped)."""
    return -(-(n_input + n_washout_input) * hold_samples // morph.samples_per_period)


def driven_memory_bytes(
    morph: Morphology, n_run: int, n_input: int, hold_samples: int, n_washout_input: int
) -> int:
    """An upper estimate [bytes] of what :func:`acquire_driven` allocates at its peak (the
    acquisition's own estimate for ``n_run`` trajectories over the periods it needs, and the
    inputs and states it returns)."""
    n_periods = driven_periods(morph, n_input, hold_samples, n_washout_input)
    n_ch = len(morph.sensors.channel_names)
    return _run_bytes(morph, n_run, n_periods, n_periods) + 8 * n_run * (n_input + n_washout_input) * (
        n_ch + 2
    )


def acquire_driven(
    morph: Morphology,
    *,
    n_input: int,
    hold_samples: int,
    n_washout_input: int,
    n_run: int = 1,
    seed: int = 0,
    plate_class: int | None = None,
    quantized: bool = True,
    nthread: int | None = None,
    built: BuiltModel | None = None,
) -> DrivenRun:
    """Drive the tendon by i.i.d. inputs v_k uniform on [-1, 1], each held ``hold_samples``
    samples (``hold_samples / f_s`` [s]), mapped onto the motor's range as A R v + Dr
    (eq. ``input`` with the cosine replaced, :func:`codesign.sim.noise.held_input_sequence`;
    with noise on, the motor's jitter applies as for the cosine), in one batched rollout of
    ``n_run`` independent runs, each from its own initial neck state (the spec's spread and
    seed) with its own inputs.

    ``plate_class`` None: the plate is out of reach (contact switched off, as for the rest
    posture: the body alone); else the plate of that class is in place (a mocap plate keeps its
    drawn heights). The first ``n_washout_input`` inputs of a run are a washout and dropped.
    ``quantized``: what the sensors report, as in :func:`acquire`; False the exact channels.
    ``seed`` draws the inputs (run r, input k: the same for every design).

    Raises:
      SimulationDiverged: as :func:`acquire`.
      ResourceLimitError: :func:`driven_memory_bytes` above the memory limit (checked first).
      ValueError: counts < 1 (washout < 0) or a plate class out of range.
    """
    t_start = time.perf_counter()
    if min(n_input, hold_samples, n_run) < 1 or n_washout_input < 0:
        raise ValueError("need n_input, hold_samples, n_run >= 1 and n_washout_input >= 0")
    if plate_class is not None and not 0 <= plate_class < morph.environment.n_classes:
        raise ValueError(f"plate_class must be in 0 ... {morph.environment.n_classes - 1}, got {plate_class}")
    check_memory(
        driven_memory_bytes(morph, n_run, n_input, hold_samples, n_washout_input),
        f"the driven (IPC) run of design {morph.name!r}",
        f"{n_run} runs x {n_washout_input + n_input} inputs x {hold_samples} samples x "
        f"{morph.acquisition.substeps} substeps, {len(morph.sensors.channel_names)} channels",
    )
    n_periods = driven_periods(morph, n_input, hold_samples, n_washout_input)
    acq = replace(
        morph.acquisition, n_initial_states=n_run, n_periods=n_periods, n_washout=0, washout_tolerance=0.0
    )
    # Not with_changes: a driven run's periods may exceed the spec's cap (MAX_PERIODS), and this
    # design is only simulated here, never changed again.
    morph = replace(morph, acquisition=acq)
    if built is None or replace(built.morphology, acquisition=acq) != morph:
        built = build(morph)
    states0, _ = initial_states(built, acq)
    model = built.models[0 if plate_class is None else plate_class]
    if plate_class is None:
        model = without_contact(model)
    n_total = n_washout_input + n_input
    values = np.stack([np.random.default_rng([seed, r]).uniform(-1.0, 1.0, n_total) for r in range(n_run)])
    f_s = morph.sensors.sampling_rate_Hz
    hold_s = hold_samples / f_s
    cls = -1 if plate_class is None else plate_class  # the disturbances' key: "no class" without a plate

    def command(knots: noise_model.MotorKnots | None, t: np.ndarray) -> np.ndarray:
        return noise_model.held_input_sequence(morph, knots, t, values, hold_s)

    classes = np.full(n_run, cls)
    state_ids = np.arange(n_run)
    nthread = _default_nthread() if nthread is None else nthread
    out, _, _ = _run_periods(
        built,
        morph,
        lambda period: [model] * n_run,
        states0,
        n_periods,
        0,
        nthread,
        classes,
        state_ids,
        sensed=quantized,
        command=command,
    )
    if quantized:
        out = _sense(morph, out, classes, state_ids, 0)
    stream = out.reshape(n_run, -1, out.shape[-1])
    # The state after input k: the last sample of its hold.
    last = (np.arange(n_washout_input, n_total) + 1) * hold_samples - 1
    return DrivenRun(
        inputs=values[:, n_washout_input:],
        states=stream[:, last],
        channels=morph.sensors.channel_names,
        hold_samples=hold_samples,
        washout_inputs=n_washout_input,
        seconds=time.perf_counter() - t_start,
    )


def simulate_reference(
    built: BuiltModel, plate_class: int, initial_state: np.ndarray, n_steps: int, initial_state_index: int = 0
) -> np.ndarray:
    """The slow, obvious path: a Python ``mj_step`` loop from a full physics state.

    With noise on, the motor's jitter of trajectory (``plate_class``, ``initial_state_index``)
    is applied and the plate moves by its drawn height offsets, as in :func:`acquire`.
    Returns the sensordata after every step, (n_steps x nsensordata), like rollout's output:
    the exact force, which :func:`codesign.sim.noise.sense_force` in one piece turns into the
    force sensor's readings that :func:`acquire` records in chunks."""
    morph = built.morphology
    model = built.models[plate_class]
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, initial_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out = np.empty((n_steps, model.nsensordata))
    dt = model.opt.timestep
    steps_per_period = morph.samples_per_period * morph.acquisition.substeps
    n_periods = -(-n_steps // steps_per_period)
    key = ([plate_class], [initial_state_index])
    knots = noise_model.motor_knots(morph.noise, *key, n_periods) if morph.noise.enabled else None
    heights = noise_model.plate_offsets_m(morph.noise, *key, n_periods)[0]
    plate_z = model.body("plate").pos[2]
    for k in range(n_steps):
        data.ctrl[0] = noise_model.control_sequence(morph, knots, np.array([k * dt]))[0, 0]
        if morph.noise.moves_plate:
            data.mocap_pos[0, 2] = plate_z + heights[k // steps_per_period]
        mujoco.mj_step(model, data)
        out[k] = data.sensordata
    return out


def _strikes(contact: np.ndarray, f_s: float) -> np.ndarray:
    """Strikes per period: contact onsets after at least ``STRIKE_GAP_S`` without contact.

    contact: (..., n_period, n_sample) contact counts. Returns (..., n_period)."""
    gap = max(1, int(round(STRIKE_GAP_S * f_s)))
    flat = contact.reshape(*contact.shape[:-2], -1) > 0
    # Free samples before each sample (run length of no-contact), computed without a Python loop.
    idx = np.arange(flat.shape[-1])
    last_contact = np.maximum.accumulate(np.where(flat, idx, -(10**9)), axis=-1)
    prev = np.concatenate([np.full(flat.shape[:-1] + (1,), -(10**9)), last_contact[..., :-1]], axis=-1)
    onset = flat & (idx - prev > gap)
    counts: np.ndarray = onset.reshape(contact.shape).sum(axis=-1)
    return counts


def summarize(rec: Recording) -> dict[str, object]:
    """Physics summary of a recording: strikes per period, tendon slack fraction, peak beak
    force per class [N] (as recorded; the exact one over every physics step, and at the samples
    at f_s), deepest penetration [m], quantizer saturation, wall time [s]."""
    diag = rec.diagnostics
    morph = rec.morphology
    strikes = _strikes(diag["contact"], morph.sensors.sampling_rate_Hz)
    names = rec.channels
    summary: dict[str, object] = {
        "design": morph.name,
        "shape": list(rec.data.shape),
        "channels": list(names),
        "contacts_per_period": float(strikes.mean()),
        "contacts_per_period_per_class": strikes.mean(axis=(1, 2)).round(3).tolist(),
        "slack_fraction": float(diag["tendon_slack"].mean()),
        "max_penetration_m": float(max(0.0, -diag["penetration_m"].min())),
        "seconds": round(rec.seconds, 3),
    }
    if "force_vertical" in names:
        fz = rec.data[..., names.index("force_vertical")]
        summary["peak_force_per_class"] = fz.max(axis=(1, 2, 3)).round(3).tolist()
    # The contact's own peak, whatever the sensor reports (the MMS101 is rated for 40 N): over
    # every physics step, and at the samples at f_s only (a spike can fall between them).
    exact = diag["force_vertical_peak_N"]
    summary["peak_force_exact_per_class"] = exact.max(axis=(1, 2)).astype(float).round(3).tolist()
    at_samples = diag["force_vertical_N"].max(axis=(1, 2, 3)).astype(float)
    summary["peak_force_exact_at_samples_per_class"] = at_samples.round(3).tolist()
    lo, hi = _channel_ranges(morph)
    summary["saturated_fraction"] = float(((rec.data <= lo) | (rec.data >= hi)).mean())
    return summary


@dataclass(frozen=True)
class FreeModes:
    """Linear modes of the neck hanging at rest with the tendon released and no plate.

    ``frequency_Hz`` (0 for an overdamped mode), ``decay_time_s`` (1 / decay rate) and
    ``damping_ratio`` of every mode, slowest decay first; ``settled_speed_rad_per_s`` the largest joint speed
    left when the linearization was taken (small: the posture is an equilibrium)."""

    frequency_Hz: np.ndarray
    decay_time_s: np.ndarray
    damping_ratio: np.ndarray
    settled_speed_rad_per_s: float

    def memory_after(self, seconds: float) -> float:
        """The share of a perturbation of the slowest mode left after ``seconds``: exp(-t / tau)."""
        return float(np.exp(-seconds / self.decay_time_s[0])) if self.decay_time_s.size else 0.0


def free_modes(morph: Morphology, settle_s: float = 120.0, built: BuiltModel | None = None) -> FreeModes:
    """How long the body remembers: the neck's linear modes about its hanging equilibrium.

    The spool is held at full release, u = Dr - A R (eq. ``input``), the plate is switched off, and the
    neck settles for ``settle_s`` [s] in one :func:`mujoco.rollout`; then
    :func:`mujoco.mjd_transitionFD` linearizes one step and the eigenvalues ``mu`` of the
    transition matrix give continuous rates ``log(mu) / dt``. The slowest mode's decay time
    bounds how long the body carries a strike (or its initial state) along."""
    built = build(morph) if built is None else built
    model = without_contact(built.models[0])
    data = mujoco.MjData(model)
    inp = morph.input
    release = inp.drift_m - np.radians(inp.amplitude_deg) * morph.tendon.pulley_radius_m
    data.qpos[built.spool_qpos_adr] = release
    data.ctrl[:] = release
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    n_steps = int(round(settle_s / model.opt.timestep))
    st = np.empty((1, n_steps, state.size))
    with mj_rollout.Rollout(nthread=0) as runner:
        runner.rollout(model, data, state[None], np.full((1, n_steps, 1), release), state=st, nstep=n_steps)
    mujoco.mj_setState(model, data, st[0, -1], spec)
    mujoco.mj_forward(model, data)
    speed = float(np.abs(data.qvel).max())
    nx = 2 * model.nv + model.na
    a = np.zeros((nx, nx))
    mujoco.mjd_transitionFD(model, data, 1e-6, True, a, None, None, None)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.log(np.linalg.eigvals(a).astype(complex)) / model.opt.timestep
    # One entry per mode: conjugate pairs once (imag >= 0); real (overdamped) modes have 0 Hz.
    modes = rate[np.isfinite(rate) & (rate.imag >= 0) & (rate.real < 0)]
    modes = modes[np.argsort(-modes.real)]
    return FreeModes(modes.imag / (2 * np.pi), 1.0 / -modes.real, -modes.real / np.abs(modes), speed)
