"""Identify the built body from its own recordings: fit the simulator to robot logs.

Input: logs of the commissioning protocol (:mod:`codesign.robot.protocol`: every run starts at
rest and is logged from the release) and the design the robot was built from (its build sheet's
``as_built.toml``: the starting point and everything that is not fitted). Output: the measured
design, a morphology spec every command takes, and each fitted parameter with its standard error.

**The model of the data.** Each run is replayed (:func:`codesign.sim.replay.replay`) from rest
under its own logged motor signal, so the motor's jitter is in the input. Its start posture is
fitted too (17 nuisance angles per run, starting from the first logged row): that row is one
encoder reading (0.021 deg RMS noise, 0.088 deg step), and a replay started from it as it is
carries its error through the whole run, correlated in time, which the fit then absorbs into the
body (measured on the worked example: 5 to 20 standard errors of bias in every stiffness). With
the start fitted, the sensors' noise is the only difference between a log and the simulation of
the right body. The residuals are the logged channels less the simulated ones, each divided by its sensor's
noise level (joint angles: the encoder's RMS noise and its step / sqrt(12); forces: likewise), so
that at the truth they are about unit white noise. Least squares (:func:`scipy.optimize.least_squares`,
trust-region reflective) minimises their sum of squares over the parameters; its Jacobian is
forward differences, every candidate of one Jacobian in one batched rollout.

**The parameters** (:data:`KINDS`): each joint's stiffness [Nm/rad], viscous damping [Nms/rad]
and Coulomb friction [Nm] (MuJoCo's ``frictionloss``), the tendon servo's stiffness [N/m] and
damping [Ns/m], the plate's static stiffness [N/m] and each logged plate's dashpot [N s/m] (the
foam plate; the paper contact's [1/s^2] and [1/s]). Each is a factor on the design's value,
fitted as its logarithm (positive, relative steps); a friction the design has at 0 is fitted in Nm.

**What the data determine** is decided from the data before the fit: the Fisher information
J^T J of the noise-normalised residuals at the design gives every parameter's standard error
(the inverse's diagonal: correlations included). A joint whose stiffness, damping or friction has
a relative standard error above ``max_se`` is tied to the other such joints of its region (the
design's regions, else the paper's three: cranial C2-C5, middle C6-C13, caudal C14-C18): one
factor for them. A region still above ``max_se`` is not determined: a stiffness or damping is
then an error (too little data; ``allow_undetermined`` keeps the design's value instead), the
others keep the design's value and are reported. After the fit, the standard errors come from the
Jacobian at the optimum, scaled by the residuals' own variance (chi^2 / (N - p)), the start
postures' uncertainty included (the body's block of the joint inverse; the grouping uses the same
errors). They assume white residuals: the fit reports the residuals' autocorrelation at the
optimum (:attr:`Identification.residual_autocorrelation`, about 0 when only sensor noise is left);
well above 0, the model misses something in time and the errors are too small.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from codesign.design.changes import changed_spec, with_changes
from codesign.design.channels import CHANNEL_KINDS
from codesign.design.spec import JOINT_NAMES, REGION_LAYOUTS, Morphology, morphology_from_dict
from codesign.exceptions import CodesignError, SpecError
from codesign.robot.logs import RobotLog, read_logs
from codesign.serialize import dump_toml

__all__ = [
    "Identification",
    "KINDS",
    "ACF_LAGS",
    "identify",
    "measured_toml",
    "prepare_runs",
    "read_log_folders",
]

LOGGER = logging.getLogger(__name__)

#: Each fitted kind: its unit and the spec field it writes (``{contact}``: the contact model's).
KINDS: dict[str, tuple[str, str]] = {
    "stiffness": ("Nm/rad", "joints.stiffness_Nm_per_rad"),
    "damping": ("Nms/rad", "joints.damping_Nms_per_rad"),
    "friction": ("Nm", "joints.friction_Nm"),
    "servo_stiffness": ("N/m", "tendon.servo_stiffness_N_per_m"),
    "servo_damping": ("Ns/m", "tendon.servo_damping_Ns_per_m"),
    "plate_stiffness": ("N/m", "environment.plate_stiffness_N_per_m"),
    "plate_damping": ("N s/m", "environment.plate_damping_Ns_per_m"),
}
_JOINT_KINDS = ("stiffness", "damping", "friction")
#: Kinds whose undetermined value is an error unless allowed: what the identification is for.
REQUIRED = ("stiffness", "damping")
#: The fewest rows of a run: a run replays from rest near its first row (the protocol's release:
#: the motion starts within a sample, as the servo takes up the tendon, so the first row is the
#: posture, to an encoder reading, and its speed cannot be checked from the rows after it).
MIN_ROWS = 10
#: Finite-difference steps of the fitted coordinates: 1 % of a factor (log), 1 mNm of a friction.
_STEP_LOG = 0.01
_FRICTION_SCALE_NM = 0.01
_STEP_ABS = 0.1
#: The lags [samples] of :attr:`Identification.residual_autocorrelation`.
ACF_LAGS = (1, 5, 25)
#: Finite-difference step of a run's start posture: one joint noise level (0.033 deg for the AS5600).
_STEP_START = 1.0
#: The paper contact's fields for the plate kinds.
_PAPER_FIELDS = {
    "plate_stiffness": ("1/s^2", "environment.contact_stiffness_per_s2"),
    "plate_damping": ("1/s", "environment.contact_damping_per_s"),
}


class FitError(CodesignError):
    """A fit that cannot give an answer: too little data to determine a parameter, or no
    convergence. The message names the logs and the field."""


@dataclass(frozen=True)
class LoggedRun:
    """One run ready to replay: its file, plate class, channels (n_sample, n_channel) in the
    recording's units (rad, N) named by the log, the spool command [m] (n_sample,) and the
    posture at the release (17,) [rad]."""

    source: str
    folder: str
    plate: int
    channels: np.ndarray
    command_m: np.ndarray
    q0_rad: np.ndarray
    rate_Hz: float


def read_log_folders(paths: Sequence[str | Path]) -> list[RobotLog]:
    """The logs of several protocol steps: each folder (or the folder of each file) read and
    validated by :func:`codesign.robot.logs.read_logs` on its own, with its own sidecar."""
    groups: dict[Path, list[str | Path]] = {}
    for given in paths:
        p = Path(given)
        groups.setdefault(p if p.is_dir() else p.parent, []).append(given)
    return [read_logs(files) for files in groups.values()]


def prepare_runs(logs: Sequence[RobotLog], design: Morphology) -> list[LoggedRun]:
    """Every run of ``logs`` as a :class:`LoggedRun`; the motor angle times the design's pulley
    radius is the spool command.

    Raises:
      SpecError: logs without the 17 joint angles, of another rate than the others, with more
        plates than the design, or a run of fewer than :data:`MIN_ROWS` rows.
    """
    runs = []
    rate = None
    for log in logs:
        src = log.meta.source
        if "C2" not in log.channels:
            raise SpecError(
                src, "columns", list(log.channels), "expected the 17 joint angles C2_deg ... C18_deg"
            )
        if rate is not None and abs(log.sampling_rate_Hz / rate - 1) > 1e-6:
            raise SpecError(
                src, "sampling_rate_Hz", log.sampling_rate_Hz, f"expected the other logs' {rate:g} Hz"
            )
        rate = log.sampling_rate_Hz
        if len(log.plates) > design.environment.n_classes:
            raise SpecError(
                src, "plates", list(log.plates),
                f"expected at most the design's {design.environment.n_classes} plate classes "
                "(plate k is class k)",
            )  # fmt: skip
        joints = [log.channels.index(j) for j in JOINT_NAMES]
        for run in log.runs:
            n = run.time_s.size
            if n < MIN_ROWS:
                raise SpecError(
                    run.source, f"line {run.first_line}", f"{n} rows", f"expected at least {MIN_ROWS}"
                )
            runs.append(
                LoggedRun(
                    source=f"{run.source} (line {run.first_line})",
                    folder=src,
                    plate=run.plate,
                    channels=run.channels,
                    command_m=run.motor_rad * design.tendon.pulley_radius_m,
                    q0_rad=run.channels[0, joints],
                    rate_Hz=log.sampling_rate_Hz,
                )
            )
    return runs


@dataclass(frozen=True)
class Parameter:
    """One fitted coordinate: ``kind`` (:data:`KINDS`) acting on ``members`` (joint names, or
    plate classes for ``plate_damping``, or ``()`` for a scalar), named ``label``. ``absolute``:
    the coordinate is the value in units of 10 mNm (a friction the design has at 0); else the
    log of a factor on every member's design value."""

    kind: str
    members: tuple[Any, ...]
    label: str
    absolute: bool = False


@dataclass(frozen=True)
class Estimate:
    """A fitted (or kept) value: ``field`` the spec path (``joints.stiffness_Nm_per_rad[C5]``),
    ``value`` and ``se`` in ``unit``, ``resolution`` ``joint``, ``region <name>``, ``scalar``,
    ``plate`` or ``not determined`` (then ``value`` is the design's), ``design`` the design's
    value."""

    field: str
    kind: str
    value: float
    se: float
    unit: str
    resolution: str
    design: float

    @property
    def determined(self) -> bool:
        return self.resolution != "not determined"

    @property
    def relative_se(self) -> float:
        return self.se / abs(self.value) if self.value else math.inf


@dataclass(frozen=True)
class Identification:
    """The fit's outcome: the ``measured`` design, every :class:`Estimate`, the parameters
    fitted, ``chi2`` (sum of squared noise-normalised residuals) over ``n_residuals``, the reduced
    chi^2 ``chi2 / (N - p)`` (about 1 when only sensor noise is left), the condition number of the
    Jacobian at the optimum, the evaluations, the optimizer's message and what was not determined."""

    measured: Morphology
    estimates: tuple[Estimate, ...]
    parameters: tuple[Parameter, ...]
    chi2: float
    chi2_start: float
    n_residuals: int
    condition: float
    n_evaluations: int
    message: str
    not_determined: tuple[str, ...]
    files: tuple[str, ...]
    seconds: float = 0.0
    covariance: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    #: (n_run, 17) [rad]: each run's fitted start posture less its first logged row ((n_run, 0)
    #: when the start was not fitted).
    start_offset_rad: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    #: The residuals' autocorrelation at the optimum at the lags :data:`ACF_LAGS` [samples]
    #: (the median over channels and runs): about 0 when only sensor noise is left, which is
    #: what the standard errors assume; well above it, the model misses something in time (an
    #: unfitted parameter, a start, a delay) and the errors are too small.
    residual_autocorrelation: tuple[float, ...] = (math.nan,) * 3

    @property
    def n_fitted(self) -> int:
        """Every fitted coordinate: the body's and the runs' start postures."""
        return len(self.parameters) + self.start_offset_rad.size

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / max(1, self.n_residuals - self.n_fitted)

    def to_json(self) -> dict[str, Any]:
        return {
            "design": self.measured.name,
            "estimates": [
                {**e.__dict__, "determined": e.determined, "relative_se": e.relative_se}
                for e in self.estimates
            ],
            "parameters": [p.label for p in self.parameters],
            "chi2": self.chi2,
            "chi2_start": self.chi2_start,
            "n_residuals": self.n_residuals,
            "reduced_chi2": self.reduced_chi2,
            "condition": self.condition,
            "n_evaluations": self.n_evaluations,
            "message": self.message,
            "not_determined": list(self.not_determined),
            "files": list(self.files),
            "seconds": self.seconds,
            "start_offset_deg": np.degrees(self.start_offset_rad).tolist(),
            "residual_autocorrelation": {
                str(lag): a for lag, a in zip(ACF_LAGS, self.residual_autocorrelation, strict=True)
            },
        }


# --------------------------------------------------------------------------- the model


def _field(design: Morphology, kind: str) -> tuple[str, str]:
    if kind in _PAPER_FIELDS and design.environment.contact_model == "paper":
        return _PAPER_FIELDS[kind]
    return KINDS[kind]


def _base(design: Morphology) -> dict[str, np.ndarray]:
    j, env = design.joints, design.environment
    plate_k = env.plate_stiffness_N_per_m if env.contact_model == "foam" else env.contact_stiffness_per_s2
    return {
        "stiffness": np.array(j.stiffness_Nm_per_rad),
        "damping": np.array(j.damping_Nms_per_rad),
        "friction": np.array(j.friction_Nm),
        "servo_stiffness": np.array([design.tendon.servo_stiffness_N_per_m]),
        "servo_damping": np.array([design.tendon.servo_damping_Ns_per_m]),
        "plate_stiffness": np.array([plate_k]),
        "plate_damping": np.array(env.class_damping),
    }


def _index(kind: str, member: Any) -> int:
    return JOINT_NAMES.index(member) if kind in _JOINT_KINDS else (0 if member is None else int(member))


def _values(base: dict[str, np.ndarray], params: Sequence[Parameter], x: np.ndarray) -> dict[str, np.ndarray]:
    out = {k: v.copy() for k, v in base.items()}
    for p, xi in zip(params, x, strict=True):
        idx = [_index(p.kind, m) for m in p.members]
        if p.absolute:
            out[p.kind][idx] = xi * _FRICTION_SCALE_NM
        else:
            out[p.kind][idx] = base[p.kind][idx] * math.exp(xi)
    return out


def _changes(design: Morphology, v: dict[str, np.ndarray]) -> dict[str, Any]:
    env = design.environment
    changes: dict[str, Any] = {
        "joints": {
            "layout": "per_joint",
            "stiffness_Nm_per_rad": [float(x) for x in v["stiffness"]],
            "damping_Nms_per_rad": [float(x) for x in v["damping"]],
            "friction_Nm": [float(x) for x in v["friction"]],
        },
        "tendon.servo_stiffness_N_per_m": float(v["servo_stiffness"][0]),
        "tendon.servo_damping_Ns_per_m": float(v["servo_damping"][0]),
        _field(design, "plate_stiffness")[1]: float(v["plate_stiffness"][0]),
    }
    if not np.allclose(v["plate_damping"], env.class_damping, rtol=1e-12, atol=0):
        changes["environment.class_set"] = "custom"
        changes[_field(design, "plate_damping")[1]] = [float(x) for x in v["plate_damping"]]
    return changes


def _noise_levels(design: Morphology, channels: tuple[str, ...], log: RobotLog | None = None) -> np.ndarray:
    """Each channel's noise level [rad, N]: RMS noise and quantization step / sqrt(12)."""
    nz, s = design.noise, design.sensors
    levels = 2**s.bits - 1
    level: dict[str, float] = {}
    for kind in CHANNEL_KINDS:
        if nz.enabled:
            # The step: the sidecar's where it gives one, else the design's.
            logged = log.meta.resolution[kind.name] if log else None
            spec_unit = [math.hypot(r[0], (logged or r[4]) / math.sqrt(12)) for r in kind.sensor_model(nz)]
        else:
            spec_unit = [(hi - lo) / levels / math.sqrt(12) for lo, hi in kind.quantizer_range(s)]
        level.update(zip(kind.channels, (float(kind.to_data(v)) for v in spec_unit), strict=True))
    return np.array([level[c] for c in channels])


class _Problem:
    """The residuals of candidates, every candidate x run in one batched replay.

    A candidate is the body's coordinates ``x`` (p,) and each run's start offset ``dq``
    (n_run, 17) in joint noise levels: the run is replayed from its first logged posture plus
    ``dq x sigma_joint``. Residual blocks are cached per (x, run, that run's offset), so that a
    start coordinate's Jacobian column replays only its own run."""

    def __init__(
        self,
        design: Morphology,
        logs: Sequence[RobotLog],
        runs: Sequence[LoggedRun],
        use_force: bool,
        nthread: int,
    ) -> None:
        channels = logs[0].channels
        for log in logs[1:]:
            if log.channels != channels:
                raise SpecError(
                    log.meta.source, "columns", list(log.channels), f"expected the channels {list(channels)}"
                )
        kinds = ["joint_angles"] + (["beak_force"] if use_force and "force_vertical" in channels else [])
        self.design = with_changes(
            design, {"sensors.sampling_rate_Hz": runs[0].rate_Hz, "sensors.channels": kinds}
        )
        self.channel_names = self.design.sensors.channel_names
        pick = [channels.index(c) for c in self.channel_names]
        sigma = _noise_levels(self.design, self.channel_names, logs[0])
        self.runs = list(runs)
        self.targets = [r.channels[:, pick] / sigma for r in runs]
        self.sigma = sigma
        #: The joint angles' noise level [rad]: the unit of the start coordinates.
        self.sigma_joint = float(sigma[0])
        self.base = _base(self.design)
        self.nthread = nthread
        self.n_residuals = sum(t.size for t in self.targets)
        self.cache: dict[tuple[bytes, int, bytes], np.ndarray] = {}
        self.n_evaluations = 0
        self._zero = np.zeros((len(self.runs), len(JOINT_NAMES)))

    @property
    def n_start(self) -> int:
        """The start coordinates: 17 per run."""
        return self._zero.size

    def morphology(self, params: Sequence[Parameter], x: np.ndarray, source: str | None = None) -> Morphology:
        return with_changes(self.design, _changes(self.design, _values(self.base, params, x)), source)

    def _blocks(
        self, params: Sequence[Parameter], wanted: Sequence[tuple[np.ndarray, int, np.ndarray]]
    ) -> list[np.ndarray]:
        """The residual block (n_sample x n_channel,) of each (x, run k, its offset dq_k (17,))."""
        from codesign.sim.model import build
        from codesign.sim.replay import replay, rest_state

        keys = [(x.tobytes(), k, dq.tobytes()) for x, k, dq in wanted]
        todo: dict[tuple[bytes, int, bytes], tuple[np.ndarray, int, np.ndarray]] = {}
        for key, item in zip(keys, wanted, strict=True):
            if key not in self.cache:
                todo.setdefault(key, item)
        if todo:
            builds: dict[bytes, Any] = {}
            for x, _, _ in todo.values():
                if x.tobytes() not in builds:
                    builds[x.tobytes()] = build(self.morphology(params, x))
            by_length: dict[int, list[tuple[bytes, int, bytes]]] = {}
            for key in todo:
                by_length.setdefault(self.runs[key[1]].channels.shape[0], []).append(key)
            for group in by_length.values():
                models, inits, commands = [], [], []
                for key in group:
                    _, k, dq = todo[key]
                    b, r = builds[key[0]], self.runs[k]
                    models.append(b.models[r.plate])
                    inits.append(rest_state(b, r.q0_rad + dq * self.sigma_joint, float(r.command_m[0])))
                    commands.append(r.command_m)
                out = replay(self.design, models, np.array(inits), np.array(commands), nthread=self.nthread)
                for key, y in zip(group, out, strict=True):
                    self.cache[key] = (y / self.sigma - self.targets[key[1]]).ravel()
            self.n_evaluations += math.ceil(len(todo) / len(self.runs))
        return [self.cache[key] for key in keys]

    def residuals(
        self, params: Sequence[Parameter], xs: Sequence[np.ndarray], dqs: Sequence[np.ndarray] | None = None
    ) -> list[np.ndarray]:
        """The residual vector (N,) of each candidate ``xs[i]`` with start offsets ``dqs[i]``
        (n_run, 17) [joint noise levels; default 0], in noise levels."""
        dqs = [self._zero] * len(xs) if dqs is None else dqs
        n_run = len(self.runs)
        wanted = [(x, k, dq[k]) for x, dq in zip(xs, dqs, strict=True) for k in range(n_run)]
        blocks = self._blocks(params, wanted)
        return [np.concatenate(blocks[i * n_run : (i + 1) * n_run]) for i in range(len(xs))]

    def jacobian(
        self, params: Sequence[Parameter], x: np.ndarray, dq: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Forward differences at (x, dq): the body's columns (N, p) and the start coordinates'
        (N, 17 n_run), run k's joint j at column 17 k + j (zero outside run k's rows). The
        start columns replay only their own run: 17 run replays each, not 17 x n_run."""
        dq = self._zero if dq is None else dq
        steps = np.array([_STEP_ABS if p.absolute else _STEP_LOG for p in params])
        xs = [x] + [x + steps[i] * np.eye(len(x))[i] for i in range(len(x))]
        res = self.residuals(params, xs, [dq] * len(xs))
        body = np.stack([(res[i + 1] - res[0]) / steps[i] for i in range(len(x))], axis=1).reshape(
            res[0].size, len(x)
        )
        n_run, n_j = dq.shape
        wanted = []
        for k in range(n_run):
            for j in range(n_j):
                d = dq[k].copy()
                d[j] += _STEP_START
                wanted.append((x, k, d))
        blocks = self._blocks(params, wanted)
        start = np.zeros((res[0].size, n_run * n_j))
        row = 0
        for k in range(n_run):
            n = self.targets[k].size
            base = res[0][row : row + n]
            for j in range(n_j):
                start[row : row + n, k * n_j + j] = (blocks[k * n_j + j] - base) / _STEP_START
            row += n
        LOGGER.info(
            "identify: Jacobian of %d parameters and %d start coordinates, chi^2 %.6g (%d evaluations)",
            len(x), start.shape[1], float(res[0] @ res[0]), self.n_evaluations,
        )  # fmt: skip
        return body, start


def _standard_errors(
    jac: np.ndarray, scale: float = 1.0, nuisance: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The covariance (p, p) of the coordinates from the Jacobian (N, p) of noise-normalised
    residuals, times ``scale`` (the residuals' variance), and the standard errors (p,); a
    direction the data do not see at all gets an infinite error. ``nuisance`` (N, q): the
    Jacobian of coordinates fitted alongside (the runs' start postures), whose uncertainty the
    returned covariance includes: the (p, p) block of the joint inverse, not the inverse of the
    (p, p) block."""
    p = jac.shape[1]
    full = jac if nuisance is None or nuisance.shape[1] == 0 else np.hstack([jac, nuisance])
    fisher = full.T @ full
    d = np.sqrt(np.maximum(np.diag(fisher), 1e-300))
    scaled = fisher / np.outer(d, d)
    cov = (np.linalg.pinv(scaled, rcond=1e-12, hermitian=True) / np.outer(d, d) * scale)[:p, :p]
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se[np.diag(fisher)[:p] <= 1e-300] = np.inf
    return cov, se


def _autocorrelation(res: np.ndarray, shapes: Sequence[tuple[int, ...]]) -> tuple[float, ...]:
    """The median over runs and channels of the residuals' autocorrelation at :data:`ACF_LAGS`
    (``res`` (N,): the runs' (n_sample, n_channel) blocks one after the other)."""
    out: list[list[float]] = [[] for _ in ACF_LAGS]
    row = 0
    for n_sample, n_ch in shapes:
        r = res[row : row + n_sample * n_ch].reshape(n_sample, n_ch)
        row += n_sample * n_ch
        r = r - r.mean(axis=0)
        var = np.maximum((r * r).sum(axis=0), 1e-300)
        for i, lag in enumerate(ACF_LAGS):
            if lag < n_sample:
                out[i] += list((r[lag:] * r[:-lag]).sum(axis=0) / var)
    return tuple(float(np.median(v)) if v else math.nan for v in out)


def _regions(design: Morphology) -> dict[str, tuple[str, ...]]:
    regions = dict(design.joints.regions)
    if len(regions) < 2 or design.joints.layout not in ("two_region", "three_region", "custom"):
        regions = dict(REGION_LAYOUTS["three_region"])
    return regions


def _region_of(regions: dict[str, tuple[str, ...]], joint: str) -> str:
    return next(name for name, js in regions.items() if joint in js)


def _initial_parameters(
    design: Morphology, base: dict[str, np.ndarray], plates: set[int], fit: Sequence[str]
) -> list[Parameter]:
    params = []
    for kind in _JOINT_KINDS:
        if kind not in fit:
            continue
        for j in JOINT_NAMES:
            absolute = kind == "friction" and base["friction"][JOINT_NAMES.index(j)] <= 0
            params.append(Parameter(kind, (j,), j, absolute))
    for kind in ("servo_stiffness", "servo_damping", "plate_stiffness"):
        if kind in fit:
            params.append(Parameter(kind, (None,), "tendon" if kind.startswith("servo") else "plate"))
    if "plate_damping" in fit:
        params += [Parameter("plate_damping", (c,), f"plate{c}") for c in sorted(plates)]
    return params


def _x0(params: Sequence[Parameter], base: dict[str, np.ndarray]) -> np.ndarray:
    return np.array(
        [
            float(np.mean(base[p.kind][[_index(p.kind, m) for m in p.members]])) / _FRICTION_SCALE_NM
            if p.absolute
            else 0.0
            for p in params
        ]
    )


def _group(members: Sequence[Parameter], label: str) -> Parameter:
    joints = tuple(m for p in members for m in p.members)
    return Parameter(members[0].kind, joints, label, members[0].absolute)


def _grouped_jacobian(
    jac: np.ndarray, params: Sequence[Parameter], grouped: Sequence[Parameter]
) -> np.ndarray:
    """The Jacobian of the grouped coordinates from the per-member one: one coordinate moving
    all its members by the same step is the sum of their columns."""
    where = {(p.kind, p.members): i for i, p in enumerate(params)}
    return np.stack(
        [
            jac[:, [where[(g.kind, (m,))] for m in g.members]].sum(axis=1)
            if (g.kind, g.members) not in where
            else jac[:, where[(g.kind, g.members)]]
            for g in grouped
        ],
        axis=1,
    )


def _relative(p: Parameter, se: float, x: float) -> float:
    """A coordinate's standard error as a share of its value (a log coordinate's error is one)."""
    if not p.absolute:
        return se
    value = x * _FRICTION_SCALE_NM
    return se * _FRICTION_SCALE_NM / max(value, _FRICTION_SCALE_NM)


def _resolve(
    params: list[Parameter],
    jac: np.ndarray,
    x0: np.ndarray,
    regions: dict[str, tuple[str, ...]],
    max_se: float,
    nuisance: np.ndarray | None = None,
) -> tuple[list[Parameter], list[Parameter]]:
    """Tie what the data cannot separate into regions; returns (fitted, not determined).
    ``nuisance``: the start coordinates' Jacobian, whose uncertainty the errors include."""
    _, se = _standard_errors(jac, nuisance=nuisance)
    keep: list[Parameter] = []
    weak: dict[tuple[str, str, bool], list[Parameter]] = {}
    for i, p in enumerate(params):
        if p.kind in _JOINT_KINDS and _relative(p, se[i], x0[i]) > max_se:
            weak.setdefault((p.kind, _region_of(regions, p.members[0]), p.absolute), []).append(p)
        else:
            keep.append(p)
    for (_, region, _), members in weak.items():
        label = members[0].label if len(members) == 1 else f"{region} ({', '.join(m.label for m in members)})"
        keep.append(_group(members, label))
    return _resolve_final(params, jac, x0, keep, [], max_se, nuisance)


def _resolve_final(
    params: list[Parameter],
    jac: np.ndarray,
    x0: np.ndarray,
    fitted: list[Parameter],
    dropped: list[Parameter],
    max_se: float,
    nuisance: np.ndarray | None = None,
) -> tuple[list[Parameter], list[Parameter]]:
    """Drop undetermined coordinates one at a time until the rest are all determined."""
    while fitted:
        g_jac = _grouped_jacobian(jac, params, fitted)
        _, gse = _standard_errors(g_jac, nuisance=nuisance)
        gx0 = np.array([_group_x0(params, x0, g) for g in fitted])
        rel = np.array([_relative(g, gse[i], gx0[i]) for i, g in enumerate(fitted)])
        if rel.max() <= max_se:
            break
        worst = int(np.argmax(rel))
        dropped.append(fitted.pop(worst))
    return fitted, dropped


def _group_x0(params: list[Parameter], x0: np.ndarray, g: Parameter) -> float:
    idx = [i for i, p in enumerate(params) if p.kind == g.kind and p.members[0] in g.members]
    return float(x0[idx].mean()) if g.kind in _JOINT_KINDS else float(x0[params.index(g)])


def _range_label(joints: Sequence[str]) -> str:
    return joints[0] if len(joints) == 1 else f"{joints[0]}-{joints[-1]}"


def identify(
    logs: Sequence[RobotLog],
    design: Morphology,
    *,
    fit: Sequence[str] = tuple(KINDS),
    max_se: float = 0.1,
    use_force: bool = True,
    allow_undetermined: bool = False,
    max_evaluations: int = 30,
    resolution: str = "auto",
    nthread: int | None = None,
    name: str | None = None,
    fit_start: bool = True,
) -> Identification:
    """Fit ``design``'s parameters of the kinds ``fit`` (:data:`KINDS`) to protocol ``logs``.

    Args:
      logs: validated logs, one :class:`RobotLog` per protocol step (:func:`read_log_folders`).
      design: the design the robot was built from; the start of the fit, and everything not fitted.
      fit: the kinds to fit.
      max_se: the largest relative standard error of a determined parameter (0.1: 10 %); joints
        above it are tied into regions, regions above it are not determined.
      use_force: fit the beak force channels too (where the logs have them).
      allow_undetermined: keep the design's value of an undetermined stiffness or damping
        instead of refusing.
      max_evaluations: the optimizer's budget of residual evaluations (each Jacobian counts one).
      resolution: ``auto`` (per joint where the data determine it, else per region) or
        ``region`` (one factor per region and kind from the start: fewer rollouts).
      nthread: rollout threads (default: the CPUs this process may use).
      name: the measured design's name (default ``<design>_measured``).
      fit_start: fit each run's start posture (17 angles per run) alongside the body, as
        nuisance coordinates whose uncertainty the body's standard errors include; False
        replays every run from its first logged row as it is (its encoder noise and
        quantization then bias the body and the errors do not know it).

    Raises:
      SpecError: bad logs (:func:`prepare_runs`), an unknown kind.
      FitError: fewer residuals than parameters, a stiffness or damping the data do not
        determine, a fit that does not converge within ``max_evaluations``.
    """
    import time

    from codesign.sim.cpus import usable_cpus

    t0 = time.perf_counter()
    _check_options(fit, resolution, max_se)
    files = tuple(f for log in logs for f in log.files)
    where = ", ".join(sorted({log.meta.source for log in logs}))
    runs = prepare_runs(logs, design)
    problem = _Problem(design, logs, runs, use_force, usable_cpus() if nthread is None else nthread)
    base = problem.base
    params = _initial_parameters(problem.design, base, {r.plate for r in runs}, fit)
    regions = _regions(problem.design)
    if resolution == "region":  # one factor per region from the start: a smaller, faster fit
        params = _by_region(params, regions)
    n = problem.n_residuals
    if n <= len(params):
        raise FitError(f"{where}: {n} logged values for {len(params)} parameters: too little data")
    x0 = _x0(params, base)
    LOGGER.info("identify: %d runs, %d residuals, %d candidate parameters", len(runs), n, len(params))
    fitted, dropped = _determined(
        problem, params, x0, regions, resolution, max_se, fit_start, allow_undetermined, where
    )
    chi2_start = float(np.sum(problem.residuals(params, [x0])[0] ** 2))  # replayed by the Jacobian
    z0 = np.concatenate(
        [[_group_x0(params, x0, g) for g in fitted], np.zeros(problem.n_start if fit_start else 0)]
    )
    result = _least_squares(problem, fitted, z0, fit_start, max_evaluations, where, chi2_start)
    x, dq = _split(result.x, len(fitted), len(runs), fit_start)
    chi2 = float(2 * result.cost)
    cov, se, condition = _uncertainty(problem, fitted, x, dq, chi2)
    values = _values(base, fitted, x)
    not_determined = tuple(
        f"{_field(problem.design, g.kind)[1]}[{_range_label([str(m) for m in g.members])}]" for g in dropped
    )
    source = f"{design.name} identified from {where}"
    measured = with_changes(
        design,
        {**_changes(problem.design, values), "name": name or f"{design.name}_measured",
         "description": f"Identified by codesign logs identify from {where}"},
        source,
    )  # fmt: skip
    return Identification(
        measured=measured,
        estimates=tuple(_estimates(problem, fit, fitted, se, values, regions)),
        parameters=tuple(fitted),
        chi2=chi2,
        chi2_start=chi2_start,
        n_residuals=n,
        condition=condition,
        n_evaluations=problem.n_evaluations,
        message=str(result.message),
        not_determined=not_determined,
        files=files,
        seconds=time.perf_counter() - t0,
        covariance=cov,
        start_offset_rad=(np.zeros((len(runs), 0)) if dq is None else dq * problem.sigma_joint),
        residual_autocorrelation=_autocorrelation(result.fun, [t.shape for t in problem.targets]),
    )


def _determined(
    problem: _Problem,
    params: list[Parameter],
    x0: np.ndarray,
    regions: dict[str, tuple[str, ...]],
    resolution: str,
    max_se: float,
    fit_start: bool,
    allow_undetermined: bool,
    where: str,
) -> tuple[list[Parameter], list[Parameter]]:
    """The coordinates the logs determine at the start ``x0`` (relative standard error at most
    ``max_se``, the start offsets' uncertainty included with ``fit_start``; resolution ``auto``
    ties weak joints into regions first) and those they do not; a FitError naming ``where`` for
    an undetermined stiffness or damping unless ``allow_undetermined``."""
    jac0, start0 = problem.jacobian(params, x0)
    nuisance0 = start0 if fit_start else None
    if resolution == "region":
        fitted, dropped = _resolve_final(params, jac0, x0, list(params), [], max_se, nuisance0)
    else:
        fitted, dropped = _resolve(params, jac0, x0, regions, max_se, nuisance0)
    missing = [g for g in dropped if g.kind in REQUIRED]
    if missing and not allow_undetermined:
        path = _field(problem.design, missing[0].kind)[1]
        raise FitError(
            f"{where}: {path}[{_range_label(missing[0].members)}]: not determined by these logs (relative "
            f"standard error above {100 * max_se:g} % even for the region): too little data; record the "
            "whole commissioning protocol (codesign build-sheet), or pass --allow-undetermined to keep "
            "the design's value"
        )
    return fitted, dropped


def _check_options(fit: Sequence[str], resolution: str, max_se: float) -> None:
    """:func:`identify`'s options: the kinds known, the resolution auto or region, max_se a share."""
    unknown = [k for k in fit if k not in KINDS]
    if unknown:
        raise SpecError("--fit", "fit", unknown[0], f"expected some of {', '.join(KINDS)}")
    if resolution not in ("auto", "region"):
        raise SpecError("--resolution", "resolution", resolution, "expected auto or region")
    if not 0 < max_se <= 1:
        raise SpecError("--max-se", "max_se", max_se, "expected a share > 0 and <= 1")


def _by_region(params: list[Parameter], regions: dict[str, tuple[str, ...]]) -> list[Parameter]:
    """The joint parameters tied into one per region and kind (labelled with their members),
    then the others as they are."""
    by_region: dict[tuple[str, str], list[Parameter]] = {}
    others = []
    for p in params:
        if p.kind in _JOINT_KINDS:
            by_region.setdefault((p.kind, _region_of(regions, p.members[0])), []).append(p)
        else:
            others.append(p)
    return [
        _group(ms, f"{region} ({', '.join(m.label for m in ms)})") for (_, region), ms in by_region.items()
    ] + others


def _split(z: np.ndarray, n_fit: int, n_run: int, fit_start: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """The fitted vector ``z`` as the body's ``n_fit`` coordinates and (``fit_start``) each run's
    start offset in joint noise levels (n_run, 17), run by run, C2 first; else None."""
    return z[:n_fit], (z[n_fit:].reshape(n_run, -1) if fit_start else None)


def _least_squares(
    problem: _Problem,
    fitted: list[Parameter],
    z0: np.ndarray,
    fit_start: bool,
    max_evaluations: int,
    where: str,
    chi2_start: float,
) -> Any:
    """SciPy's trust-region fit of the coordinates ``fitted`` (and, ``fit_start``, the runs' start
    offsets, which start at 0: the first logged row) from ``z0``; a FitError naming ``where``
    when it does not converge within ``max_evaluations``. Returns SciPy's ``OptimizeResult``."""
    from scipy.optimize import least_squares

    n_fit, n_run = len(fitted), len(problem.runs)
    n_start = z0.size - n_fit

    def fun(z: np.ndarray) -> np.ndarray:
        x, dq = _split(z, n_fit, n_run, fit_start)
        return problem.residuals(fitted, [x], None if dq is None else [dq])[0]

    def jac(z: np.ndarray) -> np.ndarray:
        body, start = problem.jacobian(fitted, *_split(z, n_fit, n_run, fit_start))
        return np.hstack([body, start]) if fit_start else body

    lower = np.concatenate([[0.0 if g.absolute else -np.inf for g in fitted], np.full(n_start, -np.inf)])
    result = least_squares(
        fun, z0, jac=jac, method="trf", bounds=(lower, np.full(z0.size, np.inf)),
        x_scale=1.0, xtol=1e-4, ftol=1e-5, gtol=1e-8, max_nfev=max_evaluations,
    )  # fmt: skip
    if result.status <= 0:
        raise FitError(
            f"{where}: the fit did not converge within {max_evaluations} evaluations "
            f"({result.message}); "
            f"chi^2 went from {chi2_start:.4g} to {2 * result.cost:.4g}: raise --max-evaluations or check "
            "the design"
        )
    return result


def _uncertainty(
    problem: _Problem, fitted: list[Parameter], x: np.ndarray, dq: np.ndarray | None, chi2: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """At the optimum (``x``, start offsets ``dq`` or None): the covariance of the coordinates
    ``fitted`` and their standard errors, scaled by the reduced ``chi2`` (the start offsets'
    uncertainty included), and the condition number of the column-normalised Jacobian."""
    n_par = len(fitted) + (0 if dq is None else dq.size)
    final_jac, final_start = problem.jacobian(fitted, x, dq)
    nuisance = None if dq is None else final_start
    cov, se = _standard_errors(final_jac, chi2 / max(1, problem.n_residuals - n_par), nuisance)
    full = final_jac if nuisance is None else np.hstack([final_jac, nuisance])
    sv = np.linalg.svd(full / np.maximum(np.linalg.norm(full, axis=0), 1e-300), compute_uv=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    return cov, se, condition


def _estimates(
    problem: _Problem,
    fit: Sequence[str],
    fitted: list[Parameter],
    se: np.ndarray,
    values: dict[str, np.ndarray],
    regions: dict[str, tuple[str, ...]],
) -> list[Estimate]:
    """One :class:`Estimate` per joint, plate or scalar of each kind in ``fit``: its fitted value
    with its standard error and resolution (joint, region, plate or scalar), or the design's
    value, not determined."""
    resolved: dict[tuple[str, Any], tuple[float, str]] = {}
    for i, g in enumerate(fitted):
        if g.kind in _JOINT_KINDS:
            res = "joint" if len(g.members) == 1 else f"region {_region_of(regions, g.members[0])}"
        else:
            res = "plate" if g.kind == "plate_damping" else "scalar"
        for m in g.members:
            resolved[(g.kind, m)] = (se[i], res)
    estimates: list[Estimate] = []
    for kind in fit:
        unit, path = _field(problem.design, kind)
        members: list[Any] = list(JOINT_NAMES) if kind in _JOINT_KINDS else (
            sorted({r.plate for r in problem.runs}) if kind == "plate_damping" else [None]
        )  # fmt: skip
        for m in members:
            idx = _index(kind, m)
            value, d = float(values[kind][idx]), float(problem.base[kind][idx])
            if (kind, m) in resolved:
                s, res = resolved[(kind, m)]
                g = next(g for g in fitted if g.kind == kind and m in g.members)
                err = s * _FRICTION_SCALE_NM if g.absolute else s * value
            else:
                err, res = math.nan, "not determined"
            label = (
                f"{path}[{m}]"
                if kind in _JOINT_KINDS
                else (f"{path}[{m}]" if kind == "plate_damping" else path)
            )
            estimates.append(Estimate(label, kind, value, float(err), unit, res, d))
    return estimates


def measured_toml(ident: Identification, design: Morphology) -> str:
    """The measured design as a spec file: the design's spec with the fitted values, every
    estimate with its standard error as a comment, validated before it is returned."""
    lines = [
        f"# {ident.measured.description}",
        f"# chi^2 {ident.chi2:.6g} over {ident.n_residuals} residuals (reduced {ident.reduced_chi2:.4g}; "
        f"start {ident.chi2_start:.6g}), {len(ident.parameters)} parameters, Jacobian condition "
        f"{ident.condition:.3g}; {ident.start_offset_rad.size} start angles fitted",
        f"# residual autocorrelation at lags {', '.join(map(str, ACF_LAGS))} samples: "
        + ", ".join(f"{a:.2f}" for a in ident.residual_autocorrelation)
        + " (about 0 where the standard errors hold)",
        "# estimate +- standard error [unit] (resolution; design's value):",
    ]
    for e in ident.estimates:
        lines.append(
            f"#   {e.field} = {e.value:.6g} +- {e.se:.2g} {e.unit} ({e.resolution}; design {e.design:.6g})"
        )
    if ident.not_determined:
        lines.append(
            "# not determined by the logs (the design's value kept): " + ", ".join(ident.not_determined)
        )
    spec = changed_spec(design.raw, _measured_changes(ident, design), design.source)
    text = "\n".join(lines) + "\n" + dump_toml(spec)
    import tomllib

    morphology_from_dict(tomllib.loads(text), "measured spec")  # it must read back as a valid spec
    return text


def _measured_changes(ident: Identification, design: Morphology) -> dict[str, Any]:
    m = ident.measured
    changes = _changes(design, _base(m))
    changes["name"] = m.name
    changes["description"] = m.description
    return changes
