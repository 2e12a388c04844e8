"""What the report says about the model where the simulation and the paper disagree.

:func:`findings` turns stored results into short statements with their tables (pure; no
simulation): the robot's sensors as the realistic studies' base sets them, the change made to the
measurement protocol (the washout) and the checks behind it (``studies/paper/checks/``), how long
each body remembers (its free modes), each paper body's strike (collision time against T/4,
impact speed, peak force against the force sensor's rating) in each setting, the plate's height,
joint friction, the sensitivity checks and saturation. Checks whose study was not given are left
out.

Every number a statement gives is formatted from the data it describes (the trials, their
series, the study files' base designs and presets) or from a named, sourced constant (the
MMS101's rating and capacity); no sentence carries a typed-in number
(``tests/app/test_report.py`` scans these templates).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from codesign.app.report.claims import ESP_HOLDS_RAD
from codesign.app.report.results import (
    PAPER_SETTING,
    SETTING_TITLES,
    SETTINGS,
    Row,
    StudyResults,
)
from codesign.app.report.strikes import (
    FORCE_CAPACITY_N,
    FORCE_RATING_N,
    PEAK_FORCE_RESOLUTION,
    peak_vertical_force_N,
    row_period_s,
    row_strikes,
)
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
    WASHOUT_PERIODS,
)

__all__ = ["FORCE_RATING_N", "findings"]

#: LP x HM at or above which a design counts as saturated (no room left to rank designs).
SATURATED = 0.999


def _r(x: Any, n: int = 3) -> Any:
    """Table numbers rounded to ``n`` digits, NaN as None (:func:`codesign.serialize.json_ready`)."""
    return json_ready(x, n)


def _g(x: Any) -> str:
    """A number as a sentence gives it (3 significant digits; "n/a" for a missing one)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{float(x):.3g}"


def _span(values: Sequence[float], unit: str) -> str:
    """ "a-b unit" (or "a unit") over the finite ``values``; "n/a" where there are none."""
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return "n/a"
    lo, hi = min(v), max(v)
    return f"{_g(lo)} {unit}" if _g(lo) == _g(hi) else f"{_g(lo)}-{_g(hi)} {unit}"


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


def _washout_of(row: Row) -> int | None:
    """The washout periods a trial simulated (its record; else its fidelity's)."""
    w = row.attrs.get(WASHOUT_PERIODS)
    if w is None:
        w = (row.attrs.get("fidelity") or {}).get("n_washout")
    return None if w is None else int(w)


def _label(row: Row) -> str:
    """A trial's name in a table: its preset parameters' choices (body, input, design ...)."""
    return ", ".join(str(v) for v in row.params.values()) or str(row.number)


# --------------------------------------------------------------------------- the noise model


def _noise_model(by: Mapping[str, StudyResults]) -> dict[str, Any]:
    """The robot's sensors and disturbances as the realistic studies' base sets them."""
    title = "Changed: the robot's sensors and disturbances (noise model, on by default)"
    base = next((r.base for r in by.values() if r.base and r.base.get("noise", {}).get("enabled")), None)
    generic = (
        "The acquisition models the robot as built (codesign/sim/noise.py): the AS5600 encoders and the "
        "MMS101 force sensor with their datasheet noise and resolution, the force saturating at the "
        "sensor's range, the motor's amplitude and timing jitter per period (an assumption, with its "
        "sensitivity in the motor-jitter check). Draws are common random numbers (seed, class, initial "
        "state, period). noise.enabled = false restores the idealized data bit for bit: the paper's "
        "setting, measured beside the realistic one for every claim."
    )
    if base is None:
        return {"title": title, "text": generic + " (No realistic study with its study file was given: the "
                "model's values are not shown.)"}  # fmt: skip
    n, sens = base["noise"], base.get("sensors", {})
    recorded = ((r.attrs.get("fidelity") or {}).get("C") for s in by.values() for r in s.rows)
    c_values = sorted({float(c) for c in recorded if c is not None})
    fn = n.get("force_noise_rms_N", [math.nan, math.nan])
    fr = n.get("force_range_N", [math.nan, math.nan])
    jr = sens.get("joint_angle_range_deg", [math.nan, math.nan])
    step, noise = _g(n.get("joint_resolution_deg")), _g(n.get("joint_noise_rms_deg"))
    amplitude = _g(100 * n.get("motor_amplitude_rms", math.nan))
    timing = _g(1000 * n.get("motor_timing_rms_s", math.nan))
    text = (
        "The idealized simulation (the paper's setting) records exact channels quantized to "
        f"{sens.get('bits', 'n/a')} bits over the sensors' ranges (joint angles {_g(jr[0])} to "
        f"{_g(jr[-1])} deg). The realistic studies model the robot as built (codesign/sim/noise.py), "
        f"with these values of their base design: encoders with a {step} deg step and {noise} deg RMS "
        f"noise; the force sensor with {_g(fn[0])} / {_g(fn[-1])} N RMS noise, saturating at {_g(fr[0])} "
        f"to {_g(fr[-1])} N; the motor's amplitude jitter {amplitude} % RMS and timing jitter {timing} ms "
        "RMS per period (assumptions, with their sensitivity in the motor-jitter check). Draws are "
        "common random numbers (seed, class, initial state, period). The readout's L2 strength as the "
        f"trials recorded it: C = {', '.join(_g(c) for c in c_values) or 'n/a'}. noise.enabled = false "
        "restores the idealized data bit for bit: the paper's setting, measured beside the realistic "
        "one for every claim."
    )
    return {"title": title, "text": text}


# --------------------------------------------------------------------------- the washout


def _washout(by: Mapping[str, StudyResults]) -> dict[str, Any] | None:
    runs = [by.get(k) for k in ("check_washout_2", "bodies", "check_washout_10")]
    if sum(r is not None for r in runs) < 2:
        return None
    table = []
    for body in ("flex", "proper", "rigid"):
        for res in runs:
            if res is None:
                continue
            rows = res.where(body=body, input="rapid")
            if rows:
                table.append({"body": body, "washout_periods": _washout_of(rows[0]), **_scores(rows[0])})
    flex = [t for t in table if t["body"] == "flex" and t["washout_periods"] is not None]
    flex.sort(key=lambda t: t["washout_periods"])
    esp = "; ".join(f"{t['ESP_index_rad']} rad after {t['washout_periods']}" for t in flex)
    bodies = by.get("bodies")
    decay = [
        (r.attrs.get(MODES) or {}).get("decay_time_s", [math.nan])[0]
        for r in (bodies.where(body="flex", input="rapid") if bodies is not None else [])
    ]
    washouts = sorted({t["washout_periods"] for t in table if t["washout_periods"] is not None})
    return {
        "title": "Changed: the washout, lengthened in every preset",
        "text": (
            "With the first presets' washout the flexible bodies still carried their initial state into "
            "the recorded periods, and the readout, trained on other initial states, could not "
            "generalize. Washout is a measurement setting the paper does not give, so it was lengthened "
            "(codesign.score.fidelity.WASHOUT_PERIODS); nothing in the metrics changed. The table is "
            f"this check at the bodies study's rapid input, with {', '.join(map(str, washouts))} washout "
            f"periods. The flex body's ESP index: {esp or 'n/a'} (the ESP holds below "
            f"{ESP_HOLDS_RAD:g} rad); its slowest free mode decays in {_span(decay, 's')} (free modes below)."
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
    left = [t["left_after_one_period"] for t in table]
    return {
        "title": "How long each body remembers: its slowest free mode",
        "text": (
            "Linear modes of the neck hanging at rest (tendon released, no plate), from "
            "codesign.sim.simulate.free_modes. The slowest mode of these bodies is a swing of the whole "
            f"neck at {_span([t['slowest_mode_Hz'] for t in table], 'Hz')}, decaying in "
            f"{_span([t['decay_time_s'] for t in table], 's')}; one period later a strike's perturbation "
            f"keeps a share of {_span(left, '')} of itself. What is left at t = 0 of the next period carries "
            "the class of the last strike into the joint angles before the collision: without sensor "
            "noise (the paper's setting) the readout can use the smallest such difference, with the "
            "robot's sensors (realistic) only those above the noise; claim 5 shows both. Backlash or "
            "stick-slip in the tendon are not modelled."
        ),
        "table": table,
    }


# --------------------------------------------------------------------------- strikes


def _strike_row(study: StudyResults, row: Row) -> dict[str, Any]:
    """One design's strike: collision time against T/4, impact speed, peak force, contact and HM."""
    a = row.attrs
    strikes = row_strikes(row)
    period = row_period_s(row)
    first = last = speed = tip = math.nan
    after = None
    at_start = None
    if strikes is not None:
        t = strikes.time_s
        if np.isfinite(t).any():
            first, last = float(np.nanmin(t)), float(np.nanmax(t))
        # After T/4 in every class: the memory window 0 <= t <= T/4 holds no collision.
        after = bool(np.isfinite(t).all() and (t > period / 4).all()) if math.isfinite(period) else None
        v, w = strikes.vertical_speed_m_per_s, strikes.speed_m_per_s
        speed = float(np.nanmean(v)) if np.isfinite(v).any() else math.nan
        tip = float(np.nanmean(w)) if np.isfinite(w).any() else math.nan
        at_start = int(strikes.in_contact_at_start.sum())
    peak = peak_vertical_force_N(row)
    return {
        "study": study.name,
        "design": _label(row),
        "period_s": _r(period),
        "quarter_period_s": _r(period / 4),
        "first_collision_after_t0_s": _r(first),
        "last_class_first_collision_s": _r(last),
        "collision_after_T/4": after,
        "classes_touching_at_t0": at_start,
        "impact_speed_m_per_s": _r(speed),
        "tip_speed_m_per_s": _r(tip),
        "peak_force_vertical_N": _r(peak, 1),
        "above_rating": None if not math.isfinite(peak) else bool(peak > FORCE_RATING_N),
        "contact_share_0_to_T/4": _r(a.get(CONTACT_FRACTION)),
        "HM": _r(a.get(HM)),
        "HM_before_any_contact": _r(a.get(HM_PRECONTACT)),
        "recorded_collision_time_s": _r(a.get(COLLISION_TIME)),
    }


def _strikes(setting: str, studies: Sequence[StudyResults]) -> dict[str, Any] | None:
    """The paper bodies' strikes in one setting (the bodies study, and the realtime designs)."""
    table = [_strike_row(s, row) for s in studies for row in s.rows]
    if not table:
        return None
    measured = [t for t in table if t["collision_after_T/4"] is not None]
    after = sum(bool(t["collision_after_T/4"]) for t in measured)
    early = sum((t["contact_share_0_to_T/4"] or 0) > 0 for t in table)
    peaks = [t["peak_force_vertical_N"] for t in table if t["peak_force_vertical_N"] is not None]
    over = sum(p > FORCE_RATING_N for p in peaks)
    names = ", ".join(s.name for s in studies)
    speed_by = "; ".join(
        f"{t['design']} {t['impact_speed_m_per_s']} m/s"
        for t in table
        if t["impact_speed_m_per_s"] is not None
    )
    text = (
        f"{SETTING_TITLES[setting]} ({names}). The paper's haptic memory averages the accuracy over "
        "0 <= t <= T/4, before the collision. From each class's stored beak trajectory (the first "
        "contact after t = 0; codesign.app.report.strikes.first_strikes): "
        f"{after} of {len(measured)} designs with a stored trajectory strike after T/4 in every class"
        f"{' (' + str(len(table) - len(measured)) + ' kept none)' if len(measured) < len(table) else ''}; "
        f"in {early} of {len(table)} the beak touches the plate inside that window (a flexible body "
        "may sag onto it as soon as the tendon slackens), so their HM mixes touch with memory "
        "(HM_before_any_contact averages only the nodes before the earliest contact). Impact speeds "
        "(the beak tip's downward speed over the last sampling interval before the touch, mean over "
        "classes; tip_speed_m_per_s adds the sliding along the plate): "
        f"{speed_by or 'n/a'}. Peak vertical force ({PEAK_FORCE_RESOLUTION}): {over} of {len(peaks)} "
        f"above the MMS101's {FORCE_RATING_N:g} N rating, largest {_g(max(peaks, default=math.nan))} N."
    )
    title = f"The paper bodies' strikes: collision time, impact speed, force ({SETTING_TITLES[setting]})"
    return {"title": title, "text": text, "table": table}


def _beak_force(setting: str, results: Sequence[StudyResults]) -> dict[str, Any] | None:
    """The peak vertical beak force of every design of one setting that recorded it, against the rating."""
    rows = [(r.name, row) for r in results for row in r.rows if math.isfinite(peak_vertical_force_N(row))]
    if not rows:
        return None
    peaks = sorted(peak_vertical_force_N(row) for _, row in rows)
    over = sum(p > FORCE_RATING_N for p in peaks)
    table = [
        {"study": name, "design": ", ".join(f"{k}={v}" for k, v in row.params.items()),
         "peak_force_vertical_N": _r(peak_vertical_force_N(row), 1)}
        for name, row in sorted(rows, key=lambda nr: -peak_vertical_force_N(nr[1]))[:5]
    ]  # fmt: skip
    envs = [r.base.get("environment", {}) for r in results if r.base]
    contact = sorted({str(e.get("contact_model", "MuJoCo soft contact")) for e in envs})
    paper = [e for e in envs if e.get("contact_model", "paper") == "paper"]
    foam = [e for e in envs if e.get("contact_model") == "foam"]
    stiffness = sorted({e["contact_stiffness_per_s2"] for e in paper if "contact_stiffness_per_s2" in e})
    static = sorted({e["plate_stiffness_N_per_m"] for e in foam if "plate_stiffness_N_per_m" in e})
    plate = (
        f" The plate: {', '.join(contact)}"
        + (f", direct solref stiffness {', '.join(f'{k:g}' for k in stiffness)} 1/s^2" if stiffness else "")
        + (f", static stiffness {', '.join(f'{k:g}' for k in static)} N/m" if static else "")
        + " (the studies' base design)."
        if envs
        else ""
    )
    return {
        "title": f"Beak force against the MMS101's rating ({SETTING_TITLES[setting]})",
        "text": (
            f"{over} of {len(peaks)} designs strike harder than the sensor's {FORCE_RATING_N:g} N load "
            f"rating (median peak {_g(float(np.median(peaks)))} N, largest {_g(peaks[-1])} N; the MMS101's "
            f"capacity is {FORCE_CAPACITY_N:g} N). The peak is {PEAK_FORCE_RESOLUTION}.{plate} Where the "
            "noise is on, the sensor model saturates at its range, which clips the impulse; the sensors "
            "check reads the force up to the capacity instead to show what the clipping costs. The five "
            "hardest strikes:"
        ),
        "table": table,
    }


# --------------------------------------------------------------------------- checks


def _presets_text(res: StudyResults, param: str) -> str:
    """What each preset of ``param`` sets, as the study file gives it ("name: table; ...")."""
    presets = (res.presets or {}).get(param, {})

    def flat(table: Mapping[str, Any], prefix: str = "") -> list[str]:
        out = []
        for k, v in table.items():
            if isinstance(v, Mapping):
                out.extend(flat(v, f"{prefix}{k}."))
            else:
                out.append(f"{prefix}{k} = {v}")
        return out

    return "; ".join(f"{name}: {', '.join(flat(t))}" for name, t in presets.items())


def _check(res: StudyResults, param: str, title: str, text: str) -> dict[str, Any]:
    table = [
        {"body": r.params.get("body"), param: r.params.get(param), **_scores(r)}
        for r in sorted(res.rows, key=lambda r: (str(r.params.get("body")), r.params.get(param)))
    ]
    what = _presets_text(res, param)
    bodies = sorted({str(r.params.get("body")) for r in res.rows})
    tail = f" Bodies: {', '.join(bodies)}." + (f" What each {param} preset sets: {what}." if what else "")
    return {"title": title, "text": text + tail, "table": table}


def _checks(by: Mapping[str, StudyResults]) -> list[dict[str, Any]]:
    out = []
    if "check_plate_height" in by:
        out.append(
            _check(
                by["check_plate_height"],
                "plate_z",
                "Plate height (checked, unchanged)",
                "A lower plate delays the strike past T/4, so no contact falls inside the memory window. "
                "If the flexible bodies' low HM came from touching the plate early, a lower plate would "
                "raise it above the rigid body's; the table shows whether it does (plate top in m).",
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
                "The AK80-6's period-to-period tracking is not in the paper; the default motor jitter "
                "(amplitude share and timing per period boundary) is an assumption. The table gives the "
                "scores with no jitter, the default and more.",
            )
        )
    if "check_sensors" in by:
        out.append(
            _check(
                by["check_sensors"],
                "sensors",
                "Sensor models (checked)",
                "The same bodies with the paper's idealized sensors (noise off), the robot's sensors "
                "without the motor jitter, the encoder at its fastest filter and the force read up to the "
                "MMS101's capacity instead of its rating.",
            )
        )
    return out


def _saturation(grid: StudyResults, setting: str) -> dict[str, Any]:
    sat = sum(1 for r in grid.rows if (r.attrs.get(OBJECTIVE) or 0) >= SATURATED)
    return {
        "title": f"Saturation ({SETTING_TITLES[setting]})",
        "text": (
            f"{sat} of {len(grid.rows)} designs of {grid.name} score LP x HM >= {SATURATED:g} at "
            f"{grid.fidelity} fidelity."
        ),
    }


def findings(results: Sequence[StudyResults]) -> list[dict[str, Any]]:
    """Statements with their tables from the studies given: the realistic studies' model notes
    and checks, then per setting the paper bodies' strikes, the beak force and saturation."""
    # The model notes and checks are about the realistic model (the checks have no paper setting).
    by = {r.role: r for r in results if r.setting != PAPER_SETTING}
    out: list[dict[str, Any]] = []
    if by:
        out.append(_noise_model(by))
    washout = _washout(by)
    if washout:
        out.append(washout)
    bodies = by.get("bodies")
    if bodies is not None:
        modes = _modes(bodies)
        if modes:
            out.append(modes)
    out.extend(_checks(by))
    for setting in SETTINGS:
        mine = [r for r in results if r.setting == setting]
        strikes = _strikes(setting, [r for r in mine if r.role in ("bodies", "realtime")])
        if strikes:
            out.append(strikes)
        force = _beak_force(setting, mine)
        if force:
            out.append(force)
        grid = next((r for r in mine if r.role == "input_grid"), None)
        if grid is not None:
            out.append(_saturation(grid, setting))
    return out
