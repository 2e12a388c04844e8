"""Calibrate the simulator's noise model (``[noise]``, :mod:`codesign.sim.noise`) from robot logs.

What the logs determine, and how (each estimate with its standard error and its source):

- **sensor white noise** of every channel kind the logs record, in one call
  (:data:`~codesign.design.channels.CHANNEL_KINDS`; pooled over a kind's channels where its
  ``[noise]`` holds one value for all, the 17 joint angles; else per channel, each force
  component): from the high-frequency residual, the third difference of every channel at the
  logger's rate. For white noise of variance s^2 it has variance 20 s^2, while the neck's motion
  (a few Hz at 700 Hz) contributes (w dt)^3 of its amplitude, nothing; strikes are outliers,
  cut by iterated 3-sigma clipping (with the clipped Gaussian's variance corrected). The
  quantizer's step q adds q^2 / 12 (Sheppard), removed; a noise below q / 2 is not resolved
  and reported as an upper bound.
- **force bias drift** (random walk per sqrt(s)): from the force while the beak is off the
  plate (its true value is 0): the change of that level from one period to the next has
  variance b^2 T plus the noise of the two means, removed.
- **motor jitter** (amplitude, timing, drift): from the motor signal, by a Gauss-Newton fit of
  eq. ``input`` with the simulator's own jitter model, knots at every period boundary linearly
  interpolated in between; the spread of the fitted knots about each run's mean (their fitting
  noise, from the residual, removed).

Not determined by pecking logs (nor a kind's bias drift that no estimator here covers): the
joints' bias drift (a slow offset of an encoder cannot be told from the neck's own
period-to-period change without rests in the log) and the plate's height jitter (it acts only
through the contact; estimating it needs the model fitted to the strikes). They keep the
design's values.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from codesign.design.channels import CHANNEL_KINDS, channel_groups
from codesign.design.spec import Morphology, deep_merge, morphology_from_dict
from codesign.robot.logs import RobotLog, Run, motor_fit
from codesign.serialize import toml_value

__all__ = ["calibrate", "checked_fragment_toml", "fragment_toml"]

FloatArray = NDArray[np.float64]

#: Third differences: var(sum_k (-1)^k C(3, k) x_{i+k}) = C(6, 3) var(x) = 20 var(x) for white x.
_DIFF_ORDER = 3
_DIFF_GAIN = math.comb(2 * _DIFF_ORDER, _DIFF_ORDER)
_CLIP = 3.0
#: Variance of a standard normal clipped to +-3: 1 - 2 c phi(c) / (2 Phi(c) - 1) at c = 3.
_CLIPPED_VARIANCE = 1 - 2 * _CLIP * math.exp(-(_CLIP**2) / 2) / math.sqrt(2 * math.pi) / math.erf(
    _CLIP / math.sqrt(2)
)


@dataclass(frozen=True)
class Estimate:
    """One ``[noise]`` field estimated from logs: ``value`` and its standard error ``se`` (same
    unit, a list for ``force_noise_rms_N``), ``unit``, what it was estimated ``source``-d from,
    and whether the logs determine it (``determined``; else ``value`` is the design's and
    ``source`` says why)."""

    field: str
    value: float | list[float]
    se: float | list[float]
    unit: str
    source: str
    determined: bool = True


@dataclass(frozen=True)
class Calibration:
    """The estimates of every ``[noise]`` field that the logs speak to, and the rest."""

    estimates: tuple[Estimate, ...]
    design: str
    n_runs: int
    files: tuple[str, ...]
    sensor_fields: dict[str, object] = field(default_factory=dict)


def _clipped_variance(d: FloatArray) -> float:
    """Variance of the Gaussian core of ``d`` (zero mean): iterated 3-sigma clipping from the
    median absolute deviation, corrected for the clipped tails."""
    if d.size < 8:
        return math.nan
    s = 1.4826 * float(np.median(np.abs(d)))
    if s == 0.0:
        return float(np.mean(d**2))  # quantized to a constant: whatever is left
    for _ in range(20):
        kept = d[np.abs(d) <= _CLIP * s]
        new = math.sqrt(float(np.mean(kept**2)) / _CLIPPED_VARIANCE)
        if abs(new - s) <= 1e-6 * s:
            break
        s = new
    return s * s


def white_noise_rms(x: FloatArray) -> float:
    """RMS of the white noise on a signal ``x`` (n,), from its third differences (see the module)."""
    d = np.diff(x, n=_DIFF_ORDER)
    return math.sqrt(_clipped_variance(d) / _DIFF_GAIN)


def _mean_se(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray([x for x in values if math.isfinite(x)])
    if v.size == 0:
        return math.nan, math.nan
    se = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    return float(v.mean()), se


def _sheppard(rms: float, se: float, step: float) -> tuple[float, float, bool]:
    """Remove the quantizer's q^2 / 12 from a measured RMS; returns (rms, se, resolved)."""
    var = rms * rms - step * step / 12
    resolved = var > (step / 2) ** 2
    value = math.sqrt(max(var, 0.0))
    # d sqrt(r^2 - c) / dr = r / sqrt(r^2 - c)
    return value, (se * rms / value if value > 0 else se), resolved


def _sensor_noise(log: RobotLog, design: Morphology) -> tuple[list[Estimate], dict[str, float]]:
    """The white noise of every channel kind the log records (:data:`CHANNEL_KINDS`, in their
    order), each its ``[noise]`` field ``ChannelKind.noise_rms_field``: pooled over the kind's
    channels where the design holds one value for all (the joint angles), else per channel (each
    force component). The quantizer's step is the sidecar's (``LogMeta.resolution``), else the
    design's. Also returns each channel's noise [data unit] by channel name."""
    out: list[Estimate] = []
    sigma: dict[str, float] = {}
    groups = channel_groups(log.channels)
    n_runs = len(log.runs)
    for kind in CHANNEL_KINDS:
        picks = groups[kind.group]
        if not picks:
            continue
        step_spec = log.meta.resolution[kind.name] or design.noise.kind_values[kind.resolution_field]
        step = float(kind.to_data(step_spec))
        what = kind.white_noise_what.format(rate_Hz=log.sampling_rate_Hz, runs=n_runs)
        what += f"; step {kind.from_data(step):.4g} {kind.spec_unit} removed (Sheppard)"
        if isinstance(design.noise.kind_values[kind.noise_rms_field], tuple):
            values, ses, resolved_all = [], [], True
            for k in picks:
                rms, se = _mean_se([white_noise_rms(r.channels[:, k]) for r in log.runs])
                value, se, resolved = _sheppard(rms, se, step)
                values.append(kind.from_data(value))
                ses.append(kind.from_data(se))
                resolved_all &= resolved
                sigma[log.channels[k]] = value
            out.append(Estimate(kind.noise_rms_field, values, ses, kind.spec_unit, what, resolved_all))
            continue
        # Per run, the RMS pooled over the channels (one noise level for all in the model).
        per_run = [
            math.sqrt(np.mean([white_noise_rms(r.channels[:, j]) ** 2 for j in picks])) for r in log.runs
        ]
        rms, se = _mean_se(per_run)
        value, se, resolved = _sheppard(rms, se, step)
        if not resolved:
            what += "; below half the step: an upper bound, not resolved"
        value_spec, se_spec = kind.from_data(value), kind.from_data(se)
        out.append(Estimate(kind.noise_rms_field, value_spec, se_spec, kind.spec_unit, what, resolved))
        sigma.update(dict.fromkeys((log.channels[j] for j in picks), value))
    return out, sigma


def _mean_min(x: FloatArray) -> float:
    """mean over all pairs (i, j) of min(x_i, x_j), from the sorted values (O(n log n))."""
    v = np.sort(x)
    n = v.size
    return float(np.sum(v * (2 * (n - np.arange(n)) - 1)) / (n * n))


def _off_plate_samples(run: Run, forces: list[int], sigma: list[float]) -> NDArray[np.bool_]:
    """The samples where the beak is off the plate: within 4 sigma of the run's off-plate
    level (its median: the beak is off the plate most of a period) on every force component,
    with their neighbours two samples either side off too (a strike's edge is not noise)."""
    f = run.channels[:, forces]
    quiet: NDArray[np.bool_] = np.all(np.abs(f - np.median(f, axis=0)) <= 4 * np.asarray(sigma), axis=1)
    for shift in (1, 2):
        quiet[shift:] &= quiet[:-shift]
        quiet[:-shift] &= quiet[shift:]
    return quiet


def _force_drift(
    log: RobotLog, sigma: dict[str, float], period_s: float, phases: list[float]
) -> Estimate | None:
    """The force's random-walk bias b [N/sqrt(s)]: for consecutive periods with off-plate
    samples at times t (period p) and s (period p + 1), the change of the mean level has
    variance b^2 g + s_n^2 (1 / n_t + 1 / n_s), g = mm(s) + mm(t) - 2 mean(t) with mm(x) the
    mean of min(x_i, x_j) over pairs (a random walk's covariance). Least squares over the pairs
    and both components; the standard error from the spread of the pairs."""
    names = log.channels
    forces = channel_groups(names)["force"]
    if not forces:
        return None
    noise = np.array([sigma[names[k]] for k in forces])
    excess: list[float] = []  # d^2 minus the noise term, per pair (both components averaged)
    gains: list[float] = []
    for run, phase in zip(log.runs, phases, strict=True):
        quiet = _off_plate_samples(run, forces, noise.tolist())
        t = run.time_s - run.time_s[0]
        k = np.floor((run.time_s - phase) / period_s + 0.5 / (log.sampling_rate_Hz * period_s)).astype(
            np.int64
        )
        prev: tuple[FloatArray, FloatArray] | None = None
        for p in range(int(k.min()), int(k.max()) + 1):
            sel = quiet & (k == p)
            whole = np.sum(k == p) >= 0.99 * period_s * log.sampling_rate_Hz
            if not whole or sel.sum() < 20:
                prev = None
                continue
            cur = (t[sel], run.channels[sel][:, forces].mean(axis=0))
            if prev is not None:
                (tp, mp), (tc, mc) = prev, cur
                g = _mean_min(tc) + _mean_min(tp) - 2 * float(tp.mean())
                excess.append(float(np.mean((mc - mp) ** 2 - noise**2 * (1 / tp.size + 1 / tc.size))))
                gains.append(g)
            prev = cur
    if len(excess) < 2:
        return Estimate(
            "force_bias_drift_N_per_sqrt_s", math.nan, math.nan, "N/sqrt(s)",
            "not determined: fewer than 2 pairs of consecutive periods with the beak off the plate", False,
        )  # fmt: skip
    ex, gn = np.asarray(excess), np.asarray(gains)
    var = float(ex.sum() / gn.sum())
    # The ratio's standard error from the pairs' scatter about it.
    se_var = float(np.sqrt(np.sum((ex - var * gn) ** 2)) / gn.sum())
    value = math.sqrt(max(var, 0.0))
    se_value = se_var / (2 * value) if value > 0 else math.sqrt(max(se_var, 0.0))
    what = (
        f"change of the off-plate force level from period to period ({len(excess)} pairs, both "
        "components pooled; a random walk's covariance, the means' noise removed)"
    )
    return Estimate("force_bias_drift_N_per_sqrt_s", value, se_value, "N/sqrt(s)", what)


def _hat(
    t: FloatArray, phase_s: float, period_s: float, n_knot: int, first: int
) -> tuple[NDArray[np.int64], FloatArray]:
    """Knot index (relative to ``first``) and weight of each time between two boundaries."""
    pos = (t - phase_s) / period_s - first
    p = np.clip(np.floor(pos).astype(np.int64), 0, n_knot - 2)
    return p, pos - p


def motor_knots_fit(
    run: Run, period_s: float, phase_s: float, iterations: int = 4
) -> tuple[FloatArray, FloatArray]:
    """Fit eq. ``input`` with the simulator's motor jitter to a run's motor angle [rad]:
    theta(t) = A (1 + a(t)) cos(w (t - t0 - tau(t))) + c + d(t), with a, tau [s] and d [rad]
    linear between knots at the period boundaries t0 + k T (Gauss-Newton from the plain cosine
    fit). Returns the knots (n_knot, 3) [a, tau, d] and their fitting variances (n_knot, 3)
    from the residual."""
    fit = motor_fit(run, period_s)
    amp, offset = fit.amplitude_rad, fit.offset_rad
    t = run.time_s
    first = math.floor((t[0] - phase_s) / period_s + 1e-9)
    last = math.ceil((t[-1] - phase_s) / period_s - 1e-9)
    n_knot = max(2, last - first + 1)
    p, w = _hat(t, phase_s, period_s, n_knot, first)
    omega = 2 * math.pi / period_s
    x = np.zeros((n_knot, 3))
    rows = np.arange(t.size)
    for _ in range(iterations):
        a = x[p, 0] * (1 - w) + x[p + 1, 0] * w
        tau = x[p, 1] * (1 - w) + x[p + 1, 1] * w
        d = x[p, 2] * (1 - w) + x[p + 1, 2] * w
        psi = omega * (t - phase_s - tau)
        model = amp * (1 + a) * np.cos(psi) + offset + d
        resid = run.motor_rad - model
        grads = (amp * np.cos(psi), amp * (1 + a) * omega * np.sin(psi), np.ones_like(t))
        jac = np.zeros((t.size, 3 * n_knot))
        for q, g in enumerate(grads):
            jac[rows, 3 * p + q] = g * (1 - w)
            jac[rows, 3 * (p + 1) + q] += g * w
        step, *_ = np.linalg.lstsq(jac, resid, rcond=None)
        x += step.reshape(n_knot, 3)
    a = x[p, 0] * (1 - w) + x[p + 1, 0] * w
    tau = x[p, 1] * (1 - w) + x[p + 1, 1] * w
    d = x[p, 2] * (1 - w) + x[p + 1, 2] * w
    resid = run.motor_rad - (amp * (1 + a) * np.cos(omega * (t - phase_s - tau)) + offset + d)
    dof = max(1, t.size - 3 * n_knot)
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    return x, np.diag(cov).reshape(n_knot, 3)


def _motor(log: RobotLog, morph: Morphology, period_s: float, phases: list[float]) -> list[Estimate]:
    knots, variances, counts = [], [], []
    for run, phase in zip(log.runs, phases, strict=True):
        x, v = motor_knots_fit(run, period_s, phase)
        knots.append(x - x.mean(axis=0))  # about the run's own mean: its A, phase and offset
        variances.append(v)
        counts.append(len(x))
    allk = np.concatenate(knots)
    dof = sum(n - 1 for n in counts)
    fit_var = np.concatenate(variances).mean(axis=0)
    var = np.maximum((allk**2).sum(axis=0) / dof - fit_var, 0.0)
    rms = np.sqrt(var)
    se = rms / math.sqrt(2 * dof)  # the standard error of an RMS from dof Gaussian values
    r = morph.tendon.pulley_radius_m
    what = (
        f"Gauss-Newton fit of eq. ``input`` with per-period jitter to the motor angle, {allk.shape[0]} knots "
        f"at period boundaries in {len(log.runs)} runs, spread about each run's mean"
    )
    return [
        Estimate("motor_amplitude_rms", float(rms[0]), float(se[0]), "relative to A", what),
        Estimate("motor_timing_rms_s", float(rms[1]), float(se[1]), "s", what),
        Estimate(
            "motor_drift_rms_m",
            float(rms[2] * r),
            float(se[2] * r),
            "m",
            what + f"; x R = {r:g} m (the design)",
        ),
    ]


#: The kinds whose sensors' bias drift the logs determine, by the kind's name: the force's is 0
#: off the plate, so its level's change from period to period is the drift.
_DRIFT_ESTIMATORS: dict[str, Callable[[RobotLog, dict[str, float], float, list[float]], Estimate | None]] = {
    "beak_force": _force_drift,
}
#: Why the other kinds' drift is not determined (a kind of neither table: :data:`_NO_DRIFT_ESTIMATOR`).
_UNDETERMINED_DRIFT = {
    "joint_angles": "an encoder's slow offset is not told from the neck's own period-to-period "
    "change without rests in the log (the design's value)",
}
_NO_DRIFT_ESTIMATOR = "no estimate of its drift from pecking logs (the design's value)"


def calibrate(
    log: RobotLog,
    design: Morphology,
    period_s: float,
    phases_s: Sequence[float],
) -> Calibration:
    """Estimate the ``[noise]`` fields of ``design`` that ``log`` determines (see the module).

    ``period_s`` is the input's period T [s] and ``phases_s`` the period start of every run of
    ``log`` (as :func:`codesign.robot.logs.to_recording` found them). The quantizer's steps
    are the sidecar's (``LogMeta.resolution``), else the design's."""
    meta = log.meta
    estimates, sigma = _sensor_noise(log, design)
    for estimate_drift in _DRIFT_ESTIMATORS.values():  # None where its kind is not recorded
        drift = estimate_drift(log, sigma, period_s, list(phases_s))
        if drift is not None:
            estimates.append(drift)
    estimates += _motor(log, design, period_s, list(phases_s))
    nz = design.noise
    estimates += [
        Estimate(
            kind.bias_drift_field, nz.kind_values[kind.bias_drift_field], math.nan,
            f"{kind.spec_unit}/sqrt(s)",
            "not determined: " + _UNDETERMINED_DRIFT.get(kind.name, _NO_DRIFT_ESTIMATOR), False,
        )
        for kind in CHANNEL_KINDS
        if kind.name not in _DRIFT_ESTIMATORS
    ]  # fmt: skip
    estimates.append(
        Estimate(
            "plate_height_rms_m", nz.plate_height_rms_m, math.nan, "m",
            "not determined: the plate's height acts only through the contact; it needs the model fitted "
            "to the strikes (the design's value)", False,
        )
    )  # fmt: skip
    sensor_fields: dict[str, object] = {}
    for kind in CHANNEL_KINDS:
        step = meta.resolution[kind.name]
        if step is not None:
            sensor_fields[kind.resolution_field] = step
    if meta.source.endswith(".toml"):  # a sidecar was read (else the source is the folder)
        for kind in CHANNEL_KINDS:
            sensor_fields[kind.range_field] = list(meta.full_scale[kind.name])
    return Calibration(tuple(estimates), design.name, len(log.runs), log.files, sensor_fields)


def _round(v: float | list[float]) -> float | list[float]:
    if isinstance(v, list):
        return [float(f"{x:.4g}") for x in v]
    return float(f"{v:.4g}")


def fragment_toml(cal: Calibration, source: str) -> str:
    """The ``[noise]`` spec fragment: every determined estimate (4 significant digits), with its
    standard error and source as a comment, the sensors' full scales and steps of the sidecar,
    and the fields the logs do not determine as comments."""
    lines = [
        f"# The [noise] section estimated from {cal.n_runs} runs of robot logs ({source}) by codesign logs",
        f"# calibrate, design {cal.design!r}. Each value: estimate  # +- standard error [unit]; "
        "estimated from.",
        "# Include it in a morphology by copying the [noise] table (or with a study's base morphology).",
    ]
    for e in cal.estimates:
        if not e.determined:
            lines.append(f"# {e.field}: {e.source}")
    lines += ["[noise]", "enabled = true"]
    for e in cal.estimates:
        if e.determined:
            se = _round(e.se)
            lines.append(
                f"{e.field} = {toml_value(_round(e.value))}  # +- {toml_value(se)} {e.unit}; {e.source}"
            )
    for key, value in cal.sensor_fields.items():
        lines.append(f"{key} = {toml_value(value)}  # the sidecar's sensor specification")
    return "\n".join(lines) + "\n"


def checked_fragment_toml(cal: Calibration, source: str, morph: Morphology, where: str) -> str:
    """:func:`fragment_toml`, checked to be a valid ``[noise]`` section of ``morph``: the design
    with the fragment merged in is read as a spec (named ``where``, the file to be written).

    Raises:
      SpecError: the merged design is not a valid spec.
    """
    text = fragment_toml(cal, source)
    morphology_from_dict(deep_merge(dict(morph.raw), tomllib.loads(text)), where)
    return text
