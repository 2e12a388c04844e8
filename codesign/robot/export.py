"""Write a simulated :class:`~codesign.sim.simulate.Recording` as robot logs (:mod:`codesign.robot.logs`).

One CSV per plate class and initial state (``plate<k>_run<n>.csv``: the kept periods, the time
starting at 0 at a period's start), the sidecar ``log.toml`` and the design as ``design.toml``.
The motor column is the command of eq. ``input`` with the motor's jitter (``noise.control_sequence``)
as a motor angle, u / R [deg]; the sidecar's ``[simulated]`` table records the noise the
simulator used, the truth a calibration (:mod:`codesign.robot.calibrate`) is checked against.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from codesign.design.channels import CHANNEL_KINDS, LOG_UNITS, kind_of_channel, log_column
from codesign.design.spec import Morphology, table_fields
from codesign.robot.logs import PLATE_COLUMN, SIDECAR, TIME_COLUMN
from codesign.serialize import dump_toml, toml_value
from codesign.sim import noise as noise_model
from codesign.sim.simulate import Recording

__all__ = ["export_recording"]

#: The design the logs were simulated from, beside them.
DESIGN_FILE = "design.toml"
#: Decimals written per column kind: time [s], each channel kind's (by its ``stem``: its
#: ``log_digits``, :data:`codesign.design.channels.CHANNEL_KINDS`; joint angles [deg], forces
#: [N]), motor [deg].
LOG_DIGITS = {"time": 6, **{k.stem: k.log_digits for k in CHANNEL_KINDS}, "motor": 4}


def log_ranges(morph: Morphology) -> dict[str, object]:
    """The sensors' full scales and steps of a design, as the sidecar's fields: the robot's
    sensors with noise on (``[noise]``), the quantizer of ``[sensors]`` with it off."""
    full_scale: dict[str, object] = {}
    resolution: dict[str, object] = {}
    levels = 2**morph.sensors.bits - 1
    for kind in CHANNEL_KINDS:
        if morph.noise.enabled:
            rows = kind.sensor_model(morph.noise)
            lows, highs, step = [r[2] for r in rows], [r[3] for r in rows], max(r[4] for r in rows)
        else:
            ranges = kind.quantizer_range(morph.sensors)
            lows, highs = [lo for lo, _ in ranges], [hi for _, hi in ranges]
            step = max(hi - lo for lo, hi in ranges) / levels
        full_scale[kind.full_scale_field] = [min(lows), max(highs)]
        resolution[kind.resolution_field] = step
    return {**full_scale, **resolution}


def motor_command_rad(rec: Recording) -> np.ndarray:
    """The motor angle u / R [rad] of every kept sample of ``rec``, (n_class, n_state, n_period,
    n_sample): eq. ``input`` with the motor's jitter of each trajectory, as the acquisition drew it."""
    morph = rec.morphology
    n_class, n_state, n_period, n_sample = rec.data.shape[:4]
    acq = morph.acquisition
    classes = np.repeat(np.arange(n_class), n_state).tolist()
    states = np.tile(np.arange(n_state), n_class).tolist()
    knots = (
        noise_model.motor_knots(morph.noise, classes, states, acq.n_periods) if morph.noise.enabled else None
    )
    t = (acq.n_washout * n_sample + np.arange(n_period * n_sample)) / morph.sensors.sampling_rate_Hz
    u = noise_model.control_sequence(morph, knots, t)
    u = np.broadcast_to(u, (n_class * n_state, t.size))
    out: np.ndarray = (u / morph.tendon.pulley_radius_m).reshape(n_class, n_state, n_period, n_sample)
    return out


def _sidecar(rec: Recording, plates: list[str]) -> str:
    morph = rec.morphology
    fields: dict[str, object] = {
        "sampling_rate_Hz": morph.sensors.sampling_rate_Hz,
        "period_s": morph.input.period_s,
        "period_start_s": 0.0,
        "washout_periods": 0,
        "plates": plates,
        "design": DESIGN_FILE,
        **log_ranges(morph),
    }
    truth = table_fields(morph.noise)  # the simulator's [noise]
    env = morph.environment
    damping = env.class_damping
    lines = [
        f"# Simulated robot logs of design {morph.name!r}, written by codesign simulate --export-csv.",
        f"# The plates are the design's plate classes ({env.contact_model} contact), "
        f"damping [{env.class_damping_unit}]: "
        + ", ".join(f"{p} {d:g}" for p, d in zip(plates, damping, strict=False)),
        f"# {rec.data.shape[1]} runs (initial states) per plate, {rec.data.shape[2]} periods each, "
        f"the {morph.acquisition.n_washout} washout periods left out.",
        dump_toml(fields).rstrip("\n"),
        "",
        "# The noise the simulator used (codesign.sim.noise): not read; the truth to check calibrations.",
        "[simulated]",
        *(f"{k} = {toml_value(list(v) if isinstance(v, tuple) else v)}" for k, v in truth.items()),
    ]
    return "\n".join(lines) + "\n"


def export_recording(rec: Recording, out: str | Path, digits: dict[str, int] | None = None) -> list[Path]:
    """Write ``rec`` as robot logs into the folder ``out`` (made if missing; the caller stages
    it); returns the paths written: the CSVs, ``log.toml`` and ``design.toml``. ``digits``
    replaces entries of :data:`LOG_DIGITS` (decimals per column kind)."""
    # The registry read now, not at import: a kind registered at run time gets its decimals.
    places = {**LOG_DIGITS, **{k.stem: k.log_digits for k in CHANNEL_KINDS}, **(digits or {})}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    morph = rec.morphology
    n_class, n_state, n_period, n_sample, _ = rec.data.shape
    plates = [f"plate{k}" for k in range(n_class)]
    motor = np.degrees(motor_command_rad(rec))
    f_s = morph.sensors.sampling_rate_Hz
    t = np.arange(n_period * n_sample) / f_s
    columns = [TIME_COLUMN]
    fmts = [f"%.{places['time']}f"]
    picks: list[int] = []
    scales: list[float] = []
    for k, name in enumerate(rec.channels):
        kind = kind_of_channel(name)
        unit = kind.log_units[0]
        columns.append(log_column(name, unit))
        fmts.append(f"%.{places[kind.stem]}f")
        scales.append(LOG_UNITS[unit][1])
        picks.append(k)
    columns.append("motor_deg")
    fmts.append(f"%.{places['motor']}f")
    paths = []
    for c in range(n_class):
        for n in range(n_state):
            values = rec.data[c, n].reshape(n_period * n_sample, -1)[:, picks] * np.array(scales)
            block = np.column_stack([t, values, motor[c, n].reshape(-1)])
            buf = io.StringIO()
            np.savetxt(buf, block, fmt=fmts, delimiter=",")
            body = "".join(f"{line},{plates[c]}\n" for line in buf.getvalue().splitlines())
            path = out / f"{plates[c]}_run{n}.csv"
            path.write_text(",".join([*columns, PLATE_COLUMN]) + "\n" + body)
            paths.append(path)
    sidecar = out / SIDECAR
    sidecar.write_text(_sidecar(rec, plates))
    design = out / DESIGN_FILE
    design.write_text(
        "# The design of the logs beside this file (codesign simulate --export-csv).\n"
        + dump_toml(dict(morph.raw))
    )
    return [*paths, sidecar, design]
