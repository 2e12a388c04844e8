"""The commissioning protocol: recordings of a built neck that determine its joints.

Each step is a set of runs in the log format of :mod:`codesign.robot.logs` (one CSV per run, one
folder per step with its sidecar). Every run starts **at rest** in a set posture (the neck held
still, the motor at its start angle) and is logged from the release on: joint speeds 0 at the
first row is what lets :func:`codesign.robot.identify.identify` replay the run from its first
logged posture without guessing a velocity. The steps (:data:`COMMISSIONING`):

- ``slow_sweep``: a slow, small cosine (T = 2 s, A = 60 deg) from set postures: the neck is near
  its static equilibrium under gravity, the ligaments and the tendon at many postures, which is
  what determines each joint's stiffness [Nm/rad];
- ``pecking``: the design's own input on every plate: the strikes, the bounce after them and the
  plates' dashpots [N s/m];
- ``fast_sweep``: fast reversals (T = 0.5 s, A = 60 deg): the tendon slacks and the neck swings
  and rings down on its own, which separates viscous damping [Nms/rad] (torque proportional to
  speed) from Coulomb friction [Nm] (constant torque) by their different dependence on speed.

The set postures are drawn once per step (uniform in +-spread per joint, from the step's seed,
as :func:`codesign.sim.simulate.initial_states` draws them) and printed on the build sheet, so
the robot and the simulation start from the same angles. :func:`simulate_protocol` records the
protocol of a design through :func:`codesign.sim.simulate.acquire` (noise model on if the design
has it) and writes it with :func:`codesign.robot.export.export_recording`: the logs a validation
fits.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from codesign.design.changes import with_changes
from codesign.design.spec import Morphology
from codesign.robot.export import export_recording

__all__ = [
    "COMMISSIONING",
    "ProtocolStep",
    "RECORD",
    "SHORT",
    "protocol_duration_s",
    "protocol_rows",
    "simulate_protocol",
    "step_design",
    "step_postures_deg",
]

#: What every run records (the log format, docs/logs.md).
RECORD = (
    "one CSV per run from the release on (time_s, C2_deg ... C18_deg, force_tangential_N, "
    "force_vertical_N, motor_deg, plate), one folder per step with its log.toml (plates, design)"
)


@dataclass(frozen=True)
class ProtocolStep:
    """One step of the protocol: the cosine input of eq. ``input`` (``amplitude_deg`` [deg],
    ``period_s`` [s]; None: the design's own), ``n_periods`` periods per run, on the first
    ``n_plates`` plates (at most the design's classes), from ``n_postures`` set postures each
    (uniform in +-``posture_spread_deg`` [deg] per joint, drawn with ``seed``). ``purpose`` says
    what it determines."""

    name: str
    purpose: str
    amplitude_deg: float | None
    period_s: float | None
    n_periods: int
    n_plates: int
    n_postures: int
    posture_spread_deg: float
    seed: int


#: The default protocol: 13 s of logged motion at the default design's T = 1 s.
COMMISSIONING: tuple[ProtocolStep, ...] = (
    ProtocolStep(
        "slow_sweep",
        "quasi-static postures: each joint's stiffness against gravity, ligaments and tendon",
        60.0, 2.0, 2, 1, 1, 10.0, 101,
    ),
    ProtocolStep(
        "pecking",
        "the design's input on every plate: strikes, bounce, the plates' dashpots",
        None, None, 2, 3, 1, 5.0, 102,
    ),
    ProtocolStep(
        "fast_sweep",
        "fast reversals, slack tendon, free swing and ring-down: viscous damping vs Coulomb friction",
        60.0, 0.5, 3, 1, 2, 10.0, 103,
    ),
)  # fmt: skip


#: A short protocol (3 s logged: one slow and one fast sweep from one posture each, no plate
#: struck): what a quick validation and the tests fit; the plates' parameters are not in it.
SHORT: tuple[ProtocolStep, ...] = (
    ProtocolStep("slow_sweep", COMMISSIONING[0].purpose, 60.0, 2.0, 1, 1, 1, 10.0, 101),
    ProtocolStep("fast_sweep", COMMISSIONING[2].purpose, 60.0, 0.5, 2, 1, 1, 10.0, 103),
)


def step_design(morph: Morphology, step: ProtocolStep) -> Morphology:
    """``morph`` set up for one step: its input, no washout (the log starts at the release),
    ``n_postures`` initial states drawn with the step's spread and seed."""
    changes: dict[str, Any] = {
        "acquisition.n_initial_states": step.n_postures,
        "acquisition.n_periods": step.n_periods,
        "acquisition.n_washout": 0,
        "acquisition.washout_tolerance": 0.0,
        "acquisition.initial_angle_spread_deg": step.posture_spread_deg,
        "acquisition.seed": step.seed,
    }
    if step.amplitude_deg is not None:
        changes["input.amplitude_deg"] = step.amplitude_deg
    if step.period_s is not None:
        changes["input.period_s"] = step.period_s
    return with_changes(morph, changes)


def _n_plates(morph: Morphology, step: ProtocolStep) -> int:
    return min(step.n_plates, morph.environment.n_classes)


def step_postures_deg(morph: Morphology, step: ProtocolStep) -> np.ndarray:
    """The set postures of a step, (n_postures, 17) [deg], C2 first."""
    from codesign.sim.model import build
    from codesign.sim.simulate import initial_states

    design = step_design(morph, step)
    _, q = initial_states(build(design), design.acquisition)
    out: np.ndarray = np.degrees(q)
    return out


def protocol_duration_s(morph: Morphology, steps: tuple[ProtocolStep, ...] = COMMISSIONING) -> float:
    """The logged time of the whole protocol [s] (runs x periods x T; setting the postures aside)."""
    total = 0.0
    for step in steps:
        period = morph.input.period_s if step.period_s is None else step.period_s
        total += _n_plates(morph, step) * step.n_postures * step.n_periods * period
    return total


def protocol_rows(morph: Morphology, steps: tuple[ProtocolStep, ...] = COMMISSIONING) -> list[dict[str, Any]]:
    """One row per step: its name, input (A [deg], T [s], Dr [m]), periods, plates, postures,
    runs, logged duration [s] and what it determines."""
    rows = []
    for step in steps:
        design = step_design(morph, step)
        n_plates = _n_plates(morph, step)
        rows.append(
            {
                "step": step.name,
                "amplitude_deg": design.input.amplitude_deg,
                "period_s": design.input.period_s,
                "drift_m": design.input.drift_m,
                "periods_per_run": step.n_periods,
                "plates": n_plates,
                "postures": step.n_postures,
                "runs": n_plates * step.n_postures,
                "duration_s": n_plates * step.n_postures * step.n_periods * design.input.period_s,
                "determines": step.purpose,
            }
        )
    return rows


def simulate_protocol(
    morph: Morphology,
    out: str | Path,
    steps: tuple[ProtocolStep, ...] = COMMISSIONING,
    nthread: int | None = None,
) -> list[Path]:
    """Record the protocol of ``morph`` (its noise model as it is) and write each step as logs into
    ``out/<step>/`` (the caller stages ``out``). Returns the step folders."""
    from codesign.sim.simulate import acquire

    out = Path(out)
    folders = []
    for step in steps:
        rec = acquire(step_design(morph, step), n_classes=_n_plates(morph, step), nthread=nthread)
        export_recording(rec, out / step.name)
        folders.append(out / step.name)
    return folders
