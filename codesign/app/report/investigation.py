"""What the report says about the model where the simulation and the paper disagree.

:func:`findings` turns stored results into short statements with their tables (pure; no
simulation): the change made to the measurement protocol (the washout) and the checks behind
it (``studies/paper/checks/``), how long each body remembers (its free modes), contact inside
the haptic-memory window, the plate's height, joint friction and saturation. Checks whose
study was not given are left out; :data:`MODEL_NOTES` holds what was checked without a study.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from codesign.app.report.results import Row, StudyResults
from codesign.serialize import json_ready
from codesign.store.record import (
    COLLISION_TIME,
    CONTACT_FRACTION,
    ESP_INDEX,
    HM,
    HM_PRECONTACT,
    INFORMATION_OBJECTIVE,
    LP,
    MODES,
    OBJECTIVE,
    OBJECTIVE_SE,
    PEAK_FORCE,
)

__all__ = ["MODEL_NOTES", "findings"]

MODEL_NOTES: tuple[dict[str, str], ...] = (
    {
        "title": "Changed: the robot's sensors and disturbances (noise model, on by default)",
        "text": (
            "The idealized simulation (exact channels, 12 bits over +-30 deg) saturated LP x HM at 1.0 "
            "for most bodies: once the ESP holds every class settles on its own deterministic orbit. "
            "The acquisition now models the robot as built (codesign/sim/noise.py): AS5600 encoders, 12 bits "
            "over a full turn (0.088 deg) with 0.021 deg RMS noise; the MMS101 force sensor with 0.04 / "
            "0.06 N RMS noise, saturating at its 40 N rating; the motor's amplitude (1 % RMS) and timing "
            "(1 ms RMS) jitter per period, an assumption with its sensitivity shown in the motor-jitter "
            "check. Draws are common random numbers (seed, class, initial state, period). The readout's "
            "L2 strength is C = 0.1, fixed by a sweep on four bodies (codesign bench "
            "--readout-strength). noise.enabled = false restores the idealized data bit for bit."
        ),
    },
)


def _r(x: Any, n: int = 3) -> Any:
    """Table numbers rounded to ``n`` digits, NaN as None (:func:`codesign.serialize.json_ready`)."""
    return json_ready(x, n)


def _scores(row: Row) -> dict[str, Any]:
    a = row.attrs
    return {
        "LP": _r(a.get(LP)),
        "HM": _r(a.get(HM)),
        "LP_x_HM": _r(a.get(OBJECTIVE)),
        "LP_x_HM_se": _r(a.get(OBJECTIVE_SE)),
        "information_objective": _r(a.get(INFORMATION_OBJECTIVE)),
        "ESP_index_rad": _r(a.get(ESP_INDEX), 6),
        "collision_time_s": _r(a.get(COLLISION_TIME)),
    }


def _washout(by: dict[str, StudyResults]) -> dict[str, Any] | None:
    runs = [(w, by.get(f"check_washout_{w}")) for w in (2, 10)]
    bodies = by.get("bodies")
    runs.insert(1, (5, bodies))
    if sum(r is not None for _, r in runs) < 2:
        return None
    table = []
    for body in ("flex", "proper", "rigid"):
        for w, res in runs:
            if res is None:
                continue
            rows = res.where(body=body, input="rapid")
            if rows:
                table.append({"body": body, "washout_periods": w, **_scores(rows[0])})
    return {
        "title": "Changed: the washout, 2 -> 5 periods in every preset",
        "text": (
            "With 2 washout periods (the first presets) the flexible bodies still carried their initial "
            "state into the recorded periods: the ESP index stayed above the 1e-3 rad threshold and the "
            "readout, trained on other initial states, could not generalize. Their slowest free mode "
            "decays in about 12 s (see the free modes below), far longer than 2 s of washout. Washout "
            "is a measurement setting the paper does not give, so it was lengthened to 5 periods "
            "(codesign.design.spec.WASHOUT_PERIODS), after which 10 periods change little. Nothing in "
            "the metrics changed. The table is this check at A = 90 deg, T = 1 s, 9 classes."
        ),
        "table": table,
    }


def _modes(bodies: StudyResults) -> dict[str, Any] | None:
    table = []
    for row in bodies.rows:
        m = row.attrs.get(MODES)
        if not m or row.params.get("input") != "rapid":
            continue
        table.append(
            {
                "body": row.params.get("body"),
                "slowest_mode_Hz": _r(m["frequency_Hz"][0]),
                "decay_time_s": _r(m["decay_time_s"][0]),
                "damping_ratio": _r(m["damping_ratio"][0]),
                "left_after_one_period": _r(m["memory_after_one_period"]),
                "left_after_washout": _r(m["memory_after_washout"]),
                **_scores(row),
            }
        )
    if not table:
        return None
    return {
        "title": "How long each body remembers: its slowest free mode",
        "text": (
            "Linear modes of the neck hanging at rest (tendon released, no plate), from "
            "codesign.sim.simulate.free_modes. The slowest mode is a lightly damped swing of the whole "
            "neck near 0.6-1.2 Hz. Even the stiffest, most damped body keeps a share of a strike's "
            "perturbation one period later, so the class of the last strike is still in the joint "
            "angles at t = 0 of the next period. In the idealized, noise-free simulation that was "
            "enough for the readout to name the plate before the collision, which is why stiff bodies "
            "kept a high haptic memory where the paper's rigid bodies lose it. The robot's sensor noise "
            "(from the datasheets, not fitted to a claim) now hides the smallest of these differences; "
            "backlash or stick-slip in the tendon are not modelled."
        ),
        "table": table,
    }


def _contact(bodies: StudyResults) -> dict[str, Any]:
    table = []
    early = 0
    for row in bodies.rows:
        a = row.attrs
        share = a.get(CONTACT_FRACTION)
        early += share is not None and share > 0
        table.append(
            {
                "body": row.params.get("body"),
                "input": row.params.get("input"),
                "contact_share_0_to_T/4": _r(share),
                "HM": _r(a.get(HM)),
                "HM_before_any_contact": _r(a.get(HM_PRECONTACT)),
                "collision_time_s": _r(a.get(COLLISION_TIME)),
            }
        )
    return {
        "title": "Contact inside the haptic-memory window",
        "text": (
            f"The paper's haptic memory averages the accuracy over 0 <= t <= T/4, assuming the collision "
            f"comes later. In {early} of {len(table)} designs of {bodies.name} the beak touches the plate "
            "inside that window (flexible bodies sag onto the plate as soon as the tendon slackens), so "
            "their HM mixes touch with memory. HM_before_any_contact averages only the nodes before the "
            "earliest contact (empty where the beak touches at t = 0). HM itself is reported as the "
            "paper defines it."
        ),
        "table": table,
    }


#: The MMS101's load rating per force axis [N] (datasheet; capacity 200 N).
FORCE_RATING_N = 40.0


def _beak_force(results: Sequence[StudyResults]) -> dict[str, Any] | None:
    """The exact peak vertical beak force of every design that recorded it, against the rating."""
    rows = [(r.name, row) for r in results for row in r.rows if row.attrs.get(PEAK_FORCE)]
    if not rows:
        return None
    peaks = sorted(float(row.attrs[PEAK_FORCE]) for _, row in rows)
    over = sum(p > FORCE_RATING_N for p in peaks)
    table = [
        {
            "study": name,
            "design": ", ".join(f"{k}={v}" for k, v in row.params.items()),
            "peak_force_vertical_N": _r(row.attrs[PEAK_FORCE], 1),
        }
        for name, row in sorted(rows, key=lambda nr: -float(nr[1].attrs[PEAK_FORCE]))[:5]
    ]
    return {
        "title": "Beak force against the MMS101's rating (checked, contact unchanged)",
        "text": (
            f"{over} of {len(peaks)} designs strike harder than the sensor's {FORCE_RATING_N:g} N load "
            f"rating (exact contact force; median peak {_r(peaks[len(peaks) // 2], 1)} N, largest "
            f"{_r(peaks[-1], 1)} N; the MMS101's capacity is 200 N). paper_best strikes at about 1.6 m/s. "
            "The plate's contact stiffness (2e5 1/s^2, MuJoCo's direct solref) has no measured source; "
            "a softer plate would lower the peaks roughly with the square root of its stiffness. The "
            "sensor model saturates at the rating, which clips the impulse; the sensors check reads the "
            "force up to 200 N instead to show what the clipping costs. Without a measurement of the "
            "robot's plates the contact is left as it was; the five hardest strikes:"
        ),
        "table": table,
    }


def _check(res: StudyResults, param: str, title: str, text: str) -> dict[str, Any]:
    table = [
        {"body": r.params.get("body"), param: r.params.get(param), **_scores(r)}
        for r in sorted(res.rows, key=lambda r: (str(r.params.get("body")), r.params.get(param)))
    ]
    return {"title": title, "text": text, "table": table}


def findings(results: Sequence[StudyResults]) -> list[dict[str, Any]]:
    """Statements with their tables from the studies given, then :data:`MODEL_NOTES`."""
    by = {r.role: r for r in results}
    out: list[dict[str, Any]] = []
    washout = _washout(by)
    if washout:
        out.append(washout)
    bodies = by.get("bodies")
    if bodies is not None:
        modes = _modes(bodies)
        if modes:
            out.append(modes)
        out.append(_contact(bodies))
    if "check_plate_height" in by:
        out.append(
            _check(
                by["check_plate_height"],
                "plate_z",
                "Plate height (checked, unchanged)",
                "A lower plate delays the strike past T/4, so no contact falls inside the memory window. "
                "If the flexible bodies' low HM came from touching the plate early, a lower plate would "
                "raise it above the rigid body's; the table shows whether it does (plate top in m; at 0 m "
                "the beak never reaches it).",
            )
        )
    if "check_joint_friction" in by:
        out.append(
            _check(
                by["check_joint_friction"],
                "friction",
                "Joint friction (checked, unchanged)",
                "Coulomb friction per joint (Nm, MuJoCo frictionloss), standing in for bearing and bush "
                "friction: if the stiff bodies' memory lived only in sub-threshold oscillations, friction "
                "would wipe it out; the table shows whether it does.",
            )
        )
    if "check_motor_jitter" in by:
        out.append(
            _check(
                by["check_motor_jitter"],
                "motor",
                "Motor jitter: sensitivity to the one unsourced disturbance (checked)",
                "The AK80-6's period-to-period tracking is not in the paper; the default (1 % RMS amplitude, "
                "1 ms RMS timing per period boundary) is an assumption. The table gives the scores of four "
                "bodies with no jitter, the default and three times the default (A = 90 deg, T = 1 s).",
            )
        )
    if "check_sensors" in by:
        out.append(
            _check(
                by["check_sensors"],
                "sensors",
                "Sensor models (checked)",
                "The same four bodies with the paper's idealized sensors (noise off), the robot's sensors "
                "without the motor jitter, the encoder at its fastest filter (0.043 deg RMS) and the force "
                "read up to the MMS101's 200 N capacity instead of its 40 N rating.",
            )
        )
    force = _beak_force(results)
    if force:
        out.append(force)
    grid = by.get("input_grid")
    if grid is not None:
        sat = sum(1 for r in grid.rows if (r.attrs.get(OBJECTIVE) or 0) >= 0.999)
        out.append(
            {
                "title": "Saturation",
                "text": (
                    f"{sat} of {len(grid.rows)} designs of {grid.name} score LP x HM >= 0.999 at "
                    f"{grid.fidelity} fidelity."
                ),
            }
        )
    out.extend(dict(n) for n in MODEL_NOTES)
    return out
