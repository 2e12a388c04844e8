"""The paper's eight claims, each measured on study results and given a verdict.

Each ``claim_k`` is a pure function of :class:`codesign.app.report.results.StudyResults` (no I/O,
no plotting) returning a :class:`Claim`: the claim's text, a verdict (``reproduced``,
``partly``, ``not reproduced``, or ``not evaluated`` where a study it needs was not given), the
reason in one sentence, the evidence as numbers, and the data its figure draws. The rule behind
each verdict is written in its docstring and fixed before the results are read: a verdict
follows from the numbers, never the other way round.

Thresholds shared by the claims:

- a score "differs" when it differs by at least :data:`MARGIN` (0.05, about one held-out
  period of 9 classes x 2 periods at the reduced fidelity) and, where the trials recorded
  standard errors (``*_se``), by at least twice the standard error of the difference
  (:func:`_margin`): with noisy sensing a gap inside the noise is not a difference;
- the ESP "holds" where the ESP index is below :data:`ESP_HOLDS_RAD` (1e-3 rad, about four
  quantization steps of the default 12-bit, +-30 deg joint-angle range).

Every claim is measured in each setting (:data:`codesign.app.report.results.SETTINGS`) on that
setting's studies alone (:func:`evaluate_claims`). Every number a reason states is formatted from
the data or from the rule's constant here, never typed into the text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from codesign.app.report.results import REALISTIC, SETTING_FOLDERS, Row, StudyResults
from codesign.design.spec import JOINT_NAMES
from codesign.score.metrics import spearman
from codesign.serialize import json_ready
from codesign.store.record import (
    CHANCE,
    COLLISION_TIME,
    CONTACT_FRACTION,
    ESP_INDEX,
    HM,
    HM_PRECONTACT,
    LP,
    OBJECTIVE,
    PER_JOINT,
    REALTIME,
)

__all__ = ["CLAIMS", "Claim", "ESP_HOLDS_RAD", "MARGIN", "evaluate_claims"]

MARGIN = 0.05
ESP_HOLDS_RAD = 1e-3
#: The paper's flexible / rigid threshold on stiffness [Nm/rad] (main text: S < 2.77).
RIGID_STIFFNESS = 2.7666
#: The paper's best fixed damping [Nms/rad] (D = 0.0935, level 5 of its grid).
PAPER_DAMPING = 0.0935
#: Claim 1: the too slow and too fast input speeds, the proper range [deg/s], the paper's LP
#: there (about 0.9) and the floor the rule asks of it.
SLOW_SPEED, FAST_SPEED = 15.0, 240.0
MID_SPEEDS = (45.0, 90.0)
PAPER_LP = 0.9
LP_FLOOR = 0.8
#: The paper's main input: period T [s] and amplitude A [deg].
MAIN_PERIOD_S, MAIN_AMPLITUDE_DEG = 1.0, 90.0
#: Claim 3: the share of near-best designs that must hold the ESP, and how many grid steps from
#: an ESP-broken design the best may lie.
ESP_SHARE = 0.9
ESP_STEPS = 1
#: Claim 8, the robot's result: 3 objects, about 70 % of the accuracy kept at Delta t' = 50 of
#: its 750 samples; and the share of inferences that must hold the previous class.
ROBOT_CLASSES = 3
ROBOT_WINDOW = 50
KEEP_SHARE = 0.7
HOLD_SHARE = 0.8
CRANIAL = JOINT_NAMES[:4]  # C2-C5
CAUDAL = JOINT_NAMES[12:]  # C14-C18


class Claim(NamedTuple):
    """One claim of the paper as measured here."""

    number: int
    title: str
    text: str
    verdict: str
    reason: str
    evidence: dict[str, Any]
    figure: dict[str, Any]
    studies: tuple[str, ...]
    #: The setting it was measured in (:data:`codesign.app.report.results.SETTINGS`).
    setting: str = REALISTIC


def _missing(number: int, needs: Sequence[str]) -> Claim:
    title, text = CLAIMS[number]
    return Claim(number, title, text, "not evaluated", f"needs the {', '.join(needs)} study", {}, {}, ())


def _verdict(checks: Mapping[str, bool]) -> str:
    held = sum(bool(v) for v in checks.values())
    return "reproduced" if held == len(checks) else ("partly" if held else "not reproduced")


def _reason(checks: Mapping[str, bool]) -> str:
    ok = [k for k, v in checks.items() if v]
    bad = [k for k, v in checks.items() if not v]
    parts = []
    if ok:
        parts.append("holds: " + "; ".join(ok))
    if bad:
        parts.append("fails: " + "; ".join(bad))
    return ". ".join(parts)


def _a(row: Row, key: str) -> float:
    v = row.attrs.get(key)
    return float("nan") if v is None else float(v)


def _se(row: Row | None, key: str) -> float:
    """The recorded standard error of ``key`` on ``row`` (0 where none was recorded)."""
    if row is None:
        return 0.0
    v = row.attrs.get(f"{key}_se")
    return float(v) if v is not None and math.isfinite(float(v)) else 0.0


def _margin(a: Row | None, b: Row | None, key: str) -> float:
    """The gap ``key`` must clear between rows ``a`` and ``b`` to count as a difference:
    MARGIN, or twice the standard error of the difference, sqrt(se_a^2 + se_b^2), if larger."""
    return max(MARGIN, 2.0 * math.hypot(_se(a, key), _se(b, key)))


def _speed(row: Row) -> float:
    return round(float(row.params["amplitude"]) / float(row.params["period"]), 6)


def _made(
    number: int,
    checks: Mapping[str, bool],
    evidence: dict[str, Any],
    figure: dict[str, Any],
    studies: Sequence[str],
) -> Claim:
    """A claim whose verdict and reason follow from its checks."""
    title, text = CLAIMS[number]
    return Claim(number, title, text, _verdict(checks), _reason(checks), evidence, figure, tuple(studies))


def _r(x: Any, n: int = 3) -> Any:
    """Evidence numbers rounded to ``n`` digits, NaN as None (:func:`codesign.serialize.json_ready`)."""
    return json_ready(x, n)


CLAIMS: dict[int, tuple[str, str]] = {
    1: (
        "Input speed",
        "Learning performance is low for too fast (A/T = 240) and too slow (15) inputs; about 0.9 "
        "(9 classes) with proper viscoelasticity at 45 to 90.",
    ),
    2: (
        "Stiffness against speed",
        "As the input speed rises, the body stiffness at the best performance falls (flexible body "
        "driven fast, or rigid body driven slowly).",
    ),
    3: (
        "Echo state property",
        "High performance lies inside the region where the ESP holds; the ESP breaks with too much "
        "and with too little viscosity. Performance peaks near the ESP boundary.",
    ),
    4: (
        "Separation in the bounce",
        "Force trajectories separate in the bounce after the impact, not at the impulse itself.",
    ),
    5: (
        "Haptic memory",
        "With rapid input and a flexible body, accuracy exceeds chance before the collision (haptic "
        'memory); memory is higher for "flex" than "rigid"; the separation lasts longer in joints '
        "near the head.",
    ),
    6: (
        "Heterogeneity",
        "A cranial region softer than the caudal one raises the best haptic memory and moves it to a "
        "higher viscosity; the caudal region matters little.",
    ),
    7: ("Ligaments", "Ligaments carry the reaction force to the base, so caudal joints alone learn better."),
    8: (
        "Real-time inference",
        "The body's memory keeps the inferred class until the next strike (like a D flip-flop); "
        "accuracy degrades gracefully as Delta t' shrinks.",
    ),
}


# --------------------------------------------------------------------------- claims 1-3: input grid


def _best_rows_by_speed(grid: StudyResults) -> dict[float, Row]:
    """The row of the best LP at each input speed A/T [deg/s] (first of ties)."""
    out: dict[float, Row] = {}
    for r in grid.rows:
        s = _speed(r)
        if s not in out or _a(r, LP) > _a(out[s], LP):
            out[s] = r
    return dict(sorted(out.items()))


def _cell_map(grid: StudyResults, key: str, period: float, amplitude: float) -> dict[str, Any]:
    """A value over (S, D) at one input: ``z`` (n_S, n_D)."""
    S, D = grid.values("stiffness"), grid.values("damping")
    z = np.full((len(S), len(D)), np.nan)
    for r in grid.where(period=period, amplitude=amplitude):
        z[S.index(r.params["stiffness"]), D.index(r.params["damping"])] = _a(r, key)
    return {
        "stiffness": S,
        "damping": D,
        "z": z.tolist(),
        "value": key,
        "period": period,
        "amplitude": amplitude,
    }


def claim_1(grid: StudyResults | None) -> Claim:
    """Best LP per input speed A/T [deg/s] over the body grid. Reproduced when the best LP at
    both SLOW_SPEED (15) and FAST_SPEED (240 deg/s) is at least MARGIN below the best over
    MID_SPEEDS (45-90 deg/s) and that best is >= LP_FLOOR (0.8; the paper: about 0.9); partly
    when some of the three hold."""
    if grid is None:
        return _missing(1, ["input_grid"])
    rows = _best_rows_by_speed(grid)
    best = {s: _a(r, LP) for s, r in rows.items()}
    lo, hi = MID_SPEEDS
    mid_speed = max((s for s in best if lo <= s <= hi), key=lambda s: best[s], default=None)
    mid = best[mid_speed] if mid_speed is not None else float("nan")
    mid_row = rows.get(mid_speed) if mid_speed is not None else None
    slow, fast = best.get(SLOW_SPEED, float("nan")), best.get(FAST_SPEED, float("nan"))
    lp = LP
    band = f"{lo:g}-{hi:g}"
    checks = {
        f"best LP at {SLOW_SPEED:g} deg/s ({slow:.3f}) below the {band} best ({mid:.3f})": mid - slow
        >= _margin(mid_row, rows.get(SLOW_SPEED), lp),
        f"best LP at {FAST_SPEED:g} deg/s ({fast:.3f}) below the {band} best": mid - fast
        >= _margin(mid_row, rows.get(FAST_SPEED), lp),
        f"{band} best LP {mid:.3f} >= {LP_FLOOR:g} (paper about {PAPER_LP:g})": mid >= LP_FLOOR,
    }
    chance = _a(grid.rows[0], CHANCE) if grid.rows else float("nan")
    return _made(
        1,
        checks,
        {
            "best_lp_by_speed_deg_per_s": {str(k): _r(v) for k, v in best.items()},
            "chance": _r(chance),
            "best_lp_45_to_90": _r(mid),
            "n_designs": len(grid.rows),
        },
        {
            "speed": list(best),
            "best_lp": list(best.values()),
            "chance": chance,
            "lp_map": _cell_map(grid, LP, MAIN_PERIOD_S, MAIN_AMPLITUDE_DEG),
        },
        (grid.name,),
    )


def _best_stiffness(rows: list[Row]) -> float:
    """Stiffness [Nm/rad] of the best LP; ties (within 0.005) give their geometric mean."""
    lp = np.array([_a(r, LP) for r in rows])
    s = np.array([r.params["stiffness"] for r in rows], dtype=float)
    tied = lp >= np.nanmax(lp) - 0.005
    return float(np.exp(np.mean(np.log(s[tied]))))


def claim_2(grid: StudyResults | None) -> Claim:
    """Stiffness at the best LP for each of the 12 inputs against A/T. Reproduced when the
    Spearman correlation of speed and that stiffness is negative both over the inputs of
    45-90 deg/s (the paper's focus) and over all inputs; partly when one is."""
    if grid is None:
        return _missing(2, ["input_grid"])
    per_input = []
    for T in grid.values("period"):
        for A in grid.values("amplitude"):
            rows = grid.where(period=T, amplitude=A)
            if rows:
                per_input.append((A / T, T, A, _best_stiffness(rows), max(_a(r, LP) for r in rows)))
    per_input.sort()
    sp = np.array([p[0] for p in per_input])
    st = np.array([p[3] for p in per_input])
    mid = (sp >= MID_SPEEDS[0]) & (sp <= MID_SPEEDS[1])

    def rho(mask: np.ndarray) -> float:
        return spearman(sp[mask], st[mask]) if mask.sum() >= 3 else float("nan")

    r_mid, r_all = rho(mid), rho(np.ones_like(mid))
    checks = {
        f"Spearman rho(speed, best S) over {MID_SPEEDS[0]:g}-{MID_SPEEDS[1]:g} deg/s = {r_mid:.2f} < 0": r_mid
        < 0,
        f"over all {len(per_input)} inputs = {r_all:.2f} < 0": r_all < 0,
    }
    return _made(
        2,
        checks,
        {
            "per_input": [
                {
                    "speed_deg_per_s": _r(p[0]),
                    "period_s": p[1],
                    "amplitude_deg": p[2],
                    "best_stiffness_Nm_per_rad": _r(p[3], 4),
                    "best_lp": _r(p[4]),
                }
                for p in per_input
            ],
            "spearman_45_to_90": _r(r_mid),
            "spearman_all": _r(r_all),
        },
        {"speed": sp.tolist(), "stiffness": st.tolist(), "mid": mid.tolist()},
        (grid.name,),
    )


def claim_3(grid: StudyResults | None) -> Claim:
    """ESP index against LP. Checks: (a) of the designs within MARGIN of their input's best
    LP, at least ESP_SHARE (90 %) have the ESP holding; (b) at the main input (A = 90 deg,
    T = 1 s) the ESP breaks at the lowest damping and at the highest damping for some
    stiffness; (c) the best LP at that input lies within ESP_STEPS (one) grid step of an
    ESP-broken design. Reproduced when all hold."""
    if grid is None:
        return _missing(3, ["input_grid"])
    high, high_ok = 0, 0
    for T in grid.values("period"):
        for A in grid.values("amplitude"):
            rows = grid.where(period=T, amplitude=A)
            if not rows:
                continue
            top = max(_a(r, LP) for r in rows)
            for r in rows:
                if _a(r, LP) >= top - MARGIN:
                    high += 1
                    high_ok += _a(r, ESP_INDEX) < ESP_HOLDS_RAD
    share = high_ok / high if high else float("nan")
    esp_map = _cell_map(grid, ESP_INDEX, MAIN_PERIOD_S, MAIN_AMPLITUDE_DEG)
    lp_map = _cell_map(grid, LP, MAIN_PERIOD_S, MAIN_AMPLITUDE_DEG)
    esp, lp = np.array(esp_map["z"]), np.array(lp_map["z"])
    broken = esp >= ESP_HOLDS_RAD
    low_d, high_d = bool(broken[:, 0].any()), bool(broken[:, -1].any())
    i, j = np.unravel_index(np.nanargmax(lp), lp.shape)
    bi, bj = np.nonzero(broken)
    dist = int(np.min(np.maximum(abs(bi - i), abs(bj - j)))) if bi.size else -1
    at = f"A = {MAIN_AMPLITUDE_DEG:g} deg, T = {MAIN_PERIOD_S:g} s"
    checks = {
        f"{100 * share:.0f} % of near-best designs ({high}) have the ESP holding "
        f"(>= {100 * ESP_SHARE:.0f} %)": share >= ESP_SHARE,
        f"ESP broken at the lowest damping ({low_d}) and at the highest ({high_d}) at {at}": low_d and high_d,
        f"best LP at {at} is {dist} grid step(s) from an ESP-broken design (<= {ESP_STEPS})": (
            0 <= dist <= ESP_STEPS
        ),
    }
    S, D = grid.values("stiffness"), grid.values("damping")
    return _made(
        3,
        checks,
        {
            "near_best_designs": high,
            "near_best_with_esp": high_ok,
            "esp_threshold_rad": ESP_HOLDS_RAD,
            "esp_broken_lowest_damping": low_d,
            "esp_broken_highest_damping": high_d,
            "best_lp_design": {
                "stiffness_Nm_per_rad": S[i],
                "damping_Nms_per_rad": D[j],
                "lp": _r(float(lp[i, j])),
            },
            "steps_to_esp_boundary": dist,
        },
        {
            "esp_map": esp_map,
            "lp_map": lp_map,
            "threshold": ESP_HOLDS_RAD,
        },
        (grid.name,),
    )


# --------------------------------------------------------------------------- claims 4-5: bodies


def _silhouette_at_impulse(row: Row) -> tuple[float, float, float, float]:
    """(time of the force peak [s], force silhouette there, the best silhouette in the bounce
    after it, time of that best [s]). The impulse is the peak of the class-mean vertical force;
    "at the impulse" is the best within +-2 samples; the bounce runs from 3 samples after it to
    a quarter period later."""
    sil = row.series["silhouette_force"].astype(float)
    force = row.series["force_mean"][..., -1].astype(float).mean(axis=0)  # vertical, mean over classes
    t = row.series["sample_time_s"].astype(float)
    k = int(np.argmax(force))
    quarter = len(t) // 4
    at = float(np.nanmax(sil[max(0, k - 2) : k + 3]))
    lo, hi = k + 3, min(len(t), k + 3 + quarter)
    if lo >= hi:
        return float(t[k]), at, float("nan"), float("nan")
    m = lo + int(np.nanargmax(sil[lo:hi]))
    return float(t[k]), at, float(sil[m]), float(t[m])


def claim_4(bodies: StudyResults | None) -> Claim:
    """Force silhouette at the impulse against the bounce after it, for every body and input of
    the bodies study whose beak strikes the plate (a design with no collision has no impulse).
    The bounce separates the classes when its best silhouette is positive and exceeds the
    impulse's by MARGIN. Reproduced when it does in at least two thirds of the striking designs;
    partly in at least one."""
    if bodies is None or not any(r.series for r in bodies.rows):
        return _missing(4, ["bodies"])
    table = []
    for r in bodies.rows:
        if not r.series or not math.isfinite(_a(r, COLLISION_TIME)):
            continue
        tk, at, after, tm = _silhouette_at_impulse(r)
        table.append(
            {
                "body": r.params.get("body"),
                "input": r.params.get("input"),
                "impulse_time_s": _r(tk),
                "silhouette_at_impulse": _r(at),
                "silhouette_in_bounce": _r(after),
                "bounce_time_s": _r(tm),
                "bounce_wins": bool(after > 0 and after - at >= MARGIN),
            }
        )
    wins = sum(t["bounce_wins"] for t in table)
    verdict = "reproduced" if wins >= 2 * len(table) / 3 else ("partly" if wins else "not reproduced")
    reason = (
        f"the bounce separates the force better than the impulse in {wins} of the {len(table)} designs "
        "that strike the plate"
    )
    # The figure: the proper body at the rapid input where the study has it, else the first.
    shown = [r for r in bodies.rows if r.series]
    shown.sort(key=lambda r: (r.params.get("body") != "proper", r.params.get("input") != "rapid", r.number))
    row = shown[0]
    fig = {
        "label": f"{row.params.get('body', row.number)}, {row.params.get('input', '')}",
        "time_s": row.series["sample_time_s"].tolist(),
        "silhouette": row.series["silhouette_force"].tolist(),
        "force": row.series["force_mean"][..., -1].tolist(),
        # The force's silhouette at low, proper and high viscoelasticity (same input as above).
        "by_body": {
            str(r.params.get("body")): r.series["silhouette_force"].tolist()
            for r in shown
            if r.params.get("input") == row.params.get("input")
            and r.params.get("body") in ("low", "proper", "high")
        },
    }
    title, text = CLAIMS[4]
    return Claim(4, title, text, verdict, reason, {"designs": table}, fig, (bodies.name,))


def _mean_silhouette(row: Row) -> np.ndarray:
    """Each joint's silhouette averaged over the period (17,)."""
    mean: np.ndarray = row.series["silhouette_joints"].astype(float).mean(axis=1)
    return mean


def claim_5(bodies: StudyResults | None, grid: StudyResults | None) -> Claim:
    """Checks at the rapid input (A/T = 90 deg/s): (a) the flex body's HM exceeds chance by at
    least MARGIN; (b) HM of flex exceeds rigid by MARGIN (bodies study), and in the input grid at
    A = 90, T = 1 the mean HM of the flexible designs (S < 2.77 Nm/rad) exceeds that of the rigid
    ones (S >= 2.77); (c) for the flex body, the cranial joints (C2-C5) stay separated (joint
    silhouette averaged over the period) better than the caudal ones (C14-C18) by MARGIN, and
    their per-joint HM exceeds the rigid body's. The pre-contact HM (only nodes before any
    contact) is reported beside HM."""
    if bodies is None:
        return _missing(5, ["bodies"])
    flex = next(iter(bodies.where(body="flex", input="rapid")), None)
    rigid = next(iter(bodies.where(body="rigid", input="rapid")), None)
    if flex is None or rigid is None:
        return _missing(5, ["bodies (flex and rigid at the rapid input)"])
    chance = _a(flex, CHANCE)
    hm_f, hm_r = _a(flex, HM), _a(rigid, HM)
    grid_flex, grid_rigid = _grid_mean_hm(grid) if grid is not None else (float("nan"), float("nan"))
    dur_c = dur_k = float("nan")
    if flex.series:
        d = _mean_silhouette(flex)
        dur_c, dur_k = float(d[:4].mean()), float(d[12:].mean())
    pj_f = flex.attrs.get(PER_JOINT, {}).get(HM)
    pj_r = rigid.attrs.get(PER_JOINT, {}).get(HM)
    head_f = float(np.mean(pj_f[:4])) if pj_f else float("nan")
    head_r = float(np.mean(pj_r[:4])) if pj_r else float("nan")
    # Without a finished input grid its half of check (b) is not made, and the reason says so
    # (rather than comparing two NaN means).
    grid_text = (
        f"grid mean HM flexible {grid_flex:.3f} > rigid {grid_rigid:.3f}"
        if grid is not None
        else "the input grid's flexible against rigid mean HM not checked (no finished input_grid study)"
    )
    checks = {
        f"flex HM {hm_f:.3f} above chance {chance:.3f}": hm_f - chance >= _margin(flex, None, HM),
        f"flex HM {hm_f:.3f} above rigid {hm_r:.3f}, and {grid_text}": (
            hm_f - hm_r >= _margin(flex, rigid, HM) and (grid is None or grid_flex > grid_rigid)
        ),
        f"flex: mean joint silhouette cranial {dur_c:.3f} vs caudal {dur_k:.3f}; "
        f"cranial per-joint HM flex {head_f:.3f} vs rigid {head_r:.3f}": dur_c - dur_k >= MARGIN
        and head_f > head_r,
    }
    fig: dict[str, Any] = {"joints": list(JOINT_NAMES), "flex_per_joint_hm": pj_f, "rigid_per_joint_hm": pj_r}
    if grid is not None:
        fig["hm_map"] = _cell_map(grid, HM, MAIN_PERIOD_S, MAIN_AMPLITUDE_DEG)
    fig["curves"] = _accuracy_curves(bodies)
    fig["chance"] = chance
    if flex.series and rigid.series:
        fig["flex_silhouette_joints"] = flex.series["silhouette_joints"].tolist()
        fig["rigid_silhouette_joints"] = rigid.series["silhouette_joints"].tolist()
        fig["time_s"] = flex.series["sample_time_s"].tolist()
    return _made(
        5,
        checks,
        {
            "chance": _r(chance),
            "bodies": _bodies_table(bodies),
            "grid_mean_hm_flexible": _r(grid_flex),
            "grid_mean_hm_rigid": _r(grid_rigid),
            "flex_cranial_mean_silhouette": _r(dur_c),
            "flex_caudal_mean_silhouette": _r(dur_k),
            "cranial_per_joint_hm_flex": _r(head_f),
            "cranial_per_joint_hm_rigid": _r(head_r),
        },
        fig,
        tuple(s.name for s in (bodies, grid) if s is not None),
    )


def _grid_mean_hm(grid: StudyResults) -> tuple[float, float]:
    """The input grid's mean HM at A = 90 deg, T = 1 s of the flexible designs (S < 2.77 Nm/rad)
    and of the rigid ones (S >= 2.77); NaN where there is none."""
    rows = grid.where(period=MAIN_PERIOD_S, amplitude=MAIN_AMPLITUDE_DEG)
    f = [_a(r, HM) for r in rows if r.params["stiffness"] < RIGID_STIFFNESS]
    g = [_a(r, HM) for r in rows if r.params["stiffness"] >= RIGID_STIFFNESS]
    return float(np.mean(f)) if f else float("nan"), float(np.mean(g)) if g else float("nan")


def _bodies_table(bodies: StudyResults) -> list[dict[str, Any]]:
    """Each body and input of the bodies study: HM (also before contact), LP, the collision time
    [s] and the share of the memory window in contact."""
    return [
        {
            "body": r.params.get("body"),
            "input": r.params.get("input"),
            "hm": _r(_a(r, HM)),
            "hm_precontact": _r(_a(r, HM_PRECONTACT)),
            "lp": _r(_a(r, LP)),
            "collision_time_s": _r(_a(r, COLLISION_TIME)),
            "memory_window_contact_fraction": _r(_a(r, CONTACT_FRACTION)),
        }
        for r in bodies.rows
    ]


def _accuracy_curves(bodies: StudyResults) -> list[dict[str, Any]]:
    """The accuracy curves (the paper's figure 5(a)) of the flex and the rigid body at each input,
    over the phase of the period, with the collision's phase."""
    curves = []
    for r in bodies.rows:
        if r.series and r.params.get("body") in ("flex", "rigid"):
            t = r.series["sample_time_s"].astype(float)
            period = float(t[-1] + t[1])  # n_sample / f_s [s]
            curves.append(
                {
                    "label": f"{r.params.get('body')}, {r.params.get('input')}",
                    "phase": (r.series["time_s"] / period).tolist(),
                    "accuracy": r.series["accuracy_mean"].tolist(),
                    "collision_phase": _a(r, COLLISION_TIME) / period,
                }
            )
    return curves


# --------------------------------------------------------------------------- claim 6: heterogeneity


def _uniform_ratios(row: Row) -> bool:
    """Cranial ratios 1, 1: the uniform body inside the two-region grid."""
    return bool(
        np.isclose(row.params["cranial_stiffness_ratio"], 1.0)
        and np.isclose(row.params["cranial_damping_ratio"], 1.0)
    )


def claim_6(two: StudyResults | None, three: StudyResults | None) -> Claim:
    """Two regions (caudal fixed, cranial as ratios): (a) the best HM overall has a cranial
    stiffness ratio < 1; (b) it exceeds the best uniform HM (ratios 1, 1) by MARGIN; (c) it lies
    at a caudal damping >= that of the best uniform HM. Three regions: (d) the best LP x HM with
    the caudal region fixed is no higher than with the cranial or middle region fixed. Reproduced
    when all hold; needs at least one of the two studies."""
    if two is None and three is None:
        return _missing(6, ["two_region", "three_region"])
    checks: dict[str, bool] = {}
    evidence: dict[str, Any] = {}
    fig: dict[str, Any] = {}
    if two is not None:
        checks, evidence["two_region"], fig["two_region"] = _two_region(two)
    if three is not None:
        by: dict[str, dict[str, float]] = {}
        for r in three.rows:
            region, cond = str(r.params["fixed"]).split("_", 1)
            by.setdefault(region, {})
            by[region][cond] = max(by[region].get(cond, -1.0), _a(r, OBJECTIVE))
        best_fixed = {k: max(v.values()) for k, v in by.items()}
        others = [best_fixed[k] for k in ("cranial", "middle") if k in best_fixed]
        cd = best_fixed.get("caudal", float("nan"))
        shown = ", ".join(f"{x:.3f}" for x in others)
        checks[f"best LP x HM with caudal fixed {cd:.3f} <= with cranial / middle fixed {shown}"] = (
            bool(others) and cd <= min(others) + 1e-12
        )
        evidence["three_region_best_lp_x_hm"] = {k: {c: _r(x) for c, x in v.items()} for k, v in by.items()}
        fig["three_region"] = by
    return _made(
        6,
        checks,
        evidence,
        fig,
        tuple(s.name for s in (two, three) if s is not None),
    )


def _two_region(two: StudyResults) -> tuple[dict[str, bool], dict[str, Any], dict[str, Any]]:
    """Claim 6's checks (a) to (c) on the two-region study, their evidence and the figure's data
    (HM over the cranial ratios at the paper's caudal damping, else the first)."""
    rows = two.rows
    best = max(rows, key=lambda r: _a(r, HM))
    uni = [r for r in rows if _uniform_ratios(r)]
    best_u = max(uni, key=lambda r: _a(r, HM)) if uni else None
    hm_b = _a(best, HM)
    hm_u = _a(best_u, HM) if best_u else float("nan")
    d_b = best.params["caudal_damping"]
    d_u = best_u.params["caudal_damping"] if best_u else float("nan")
    sr = best.params["cranial_stiffness_ratio"]
    checks = {
        f"best HM {hm_b:.3f} at cranial stiffness ratio {sr} (< 1)": sr < 1,
        f"best heterogeneous HM {hm_b:.3f} above best uniform {hm_u:.3f}": hm_b - hm_u
        >= _margin(best, best_u, HM),
        f"at caudal damping {d_b} >= uniform best's {d_u} Nms/rad": d_b >= d_u,
    }
    per_d = _best_by_caudal_damping(two)
    evidence = {
        "best": {**best.params, "hm": _r(hm_b), "lp": _r(_a(best, LP))},
        "best_uniform": {**best_u.params, "hm": _r(hm_u)} if best_u else None,
        "by_caudal_damping": per_d,
    }
    sr_v, dr_v = two.values("cranial_stiffness_ratio"), two.values("cranial_damping_ratio")
    z = np.full((len(sr_v), len(dr_v)), np.nan)
    shown_d = PAPER_DAMPING if two.where(caudal_damping=PAPER_DAMPING) else two.values("caudal_damping")[0]
    for r in two.where(caudal_damping=shown_d):
        z[sr_v.index(r.params["cranial_stiffness_ratio"]), dr_v.index(r.params["cranial_damping_ratio"])] = (
            _a(r, HM)
        )
    caudal = (two.base or {}).get("joints", {}).get("regions", {}).get("caudal", {})
    fig = {
        "caudal_damping": shown_d,
        "caudal_stiffness": caudal.get("stiffness_Nm_per_rad"),
        "stiffness_ratio": sr_v,
        "damping_ratio": dr_v,
        "hm": z.tolist(),
        "by_caudal_damping": per_d,
    }
    return checks, evidence, fig


def _best_by_caudal_damping(two: StudyResults) -> list[dict[str, Any]]:
    """At each caudal damping of the two-region study: the best HM, its cranial ratios, and the
    uniform body's HM there."""
    per_d = []
    for d in two.values("caudal_damping"):
        rr = two.where(caudal_damping=d)
        u = [r for r in rr if _uniform_ratios(r)]
        top = max(rr, key=lambda r: _a(r, HM))
        per_d.append(
            {
                "caudal_damping_Nms_per_rad": d,
                "best_hm": _r(_a(top, HM)),
                "best_stiffness_ratio": top.params["cranial_stiffness_ratio"],
                "best_damping_ratio": top.params["cranial_damping_ratio"],
                "uniform_hm": _r(_a(u[0], HM)) if u else None,
            }
        )
    return per_d


# --------------------------------------------------------------------------- claim 7: ligaments


def claim_7(lig: StudyResults | None) -> Claim:
    """Per-joint LP of the caudal joints (C14-C18) with and without ligaments, in the uniform and
    in the muscle body: (a) higher with ligaments in both; (b) the four conditions: muscle +
    ligament has HM at least MARGIN above uniform while its LP stays within MARGIN. Reproduced
    when both hold."""
    if lig is None:
        return _missing(7, ["ligaments"])
    get = {str(r.params["condition"]): r for r in lig.rows}
    needed = ("uniform", "ligament", "muscle", "muscle_ligament")
    if any(k not in get for k in needed):
        return _missing(7, ["ligaments (all four conditions)"])

    def caudal_lp(k: str) -> float:
        pj = get[k].attrs.get(PER_JOINT, {}).get(LP)
        return float(np.mean(pj[12:])) if pj else float("nan")

    c = {k: caudal_lp(k) for k in needed}
    lp = {k: _a(get[k], LP) for k in needed}
    hm = {k: _a(get[k], HM) for k in needed}
    caudal_up = c["ligament"] > c["uniform"] and c["muscle_ligament"] > c["muscle"]
    memory_up = hm["muscle_ligament"] - hm["uniform"] >= _margin(
        get["muscle_ligament"], get["uniform"], HM
    ) and lp["muscle_ligament"] >= lp["uniform"] - _margin(get["muscle_ligament"], get["uniform"], LP)
    checks = {
        f"caudal per-joint LP uniform {c['uniform']:.3f} -> ligament {c['ligament']:.3f}, "
        f"muscle {c['muscle']:.3f} -> muscle + ligament {c['muscle_ligament']:.3f} "
        "(higher with ligaments)": caudal_up,
        f"HM uniform {hm['uniform']:.3f} -> muscle + ligament {hm['muscle_ligament']:.3f} with LP "
        f"{lp['uniform']:.3f} -> {lp['muscle_ligament']:.3f}": memory_up,
    }
    fig = {k: get[k].attrs.get(PER_JOINT, {}).get(LP) for k in needed}
    return _made(
        7,
        checks,
        {
            "caudal_per_joint_lp": {k: _r(v) for k, v in c.items()},
            "lp": {k: _r(v) for k, v in lp.items()},
            "hm": {k: _r(v) for k, v in hm.items()},
        },
        {"per_joint_lp": fig, "lp": lp, "hm": hm, "joints": list(JOINT_NAMES)},
        (lig.name,),
    )


# --------------------------------------------------------------------------- claim 8: real time


def _n_classes(row: Row) -> int | None:
    """The plate classes of a trial, from the chance level it recorded (1 / n_class)."""
    chance = row.attrs.get(CHANCE)
    return round(1.0 / float(chance)) if chance else None


def _realtime_checks(rows: Sequence[Row]) -> tuple[dict[str, bool], list[dict[str, Any]], dict[str, Any]]:
    """Claim 8's checks, table and figure data over the trials of one class count."""
    table, holds, graceful = [], [], []
    fig: dict[str, Any] = {}
    for r in rows:
        info = r.attrs.get(REALTIME)
        if not info:
            continue
        w = list(info["windows"])
        acc = [float("nan") if a is None else a for a in info["accuracy_mean"]]
        rises = [acc[i] - acc[i + 1] for i in range(len(acc) - 1)]  # shrinking window: i+1 -> i
        at = acc[w.index(ROBOT_WINDOW)] if ROBOT_WINDOW in w else float("nan")
        keep = at / acc[-1] if acc[-1] else float("nan")
        hold = info.get("switching_hold")
        hold = float("nan") if hold is None else hold
        holds.append(hold >= HOLD_SHARE)
        graceful.append(max(rises, default=0.0) <= MARGIN and keep >= KEEP_SHARE)
        name = str(r.params.get("design", r.number))
        table.append(
            {
                "design": name,
                "windows": w,
                "accuracy": [_r(a) for a in acc],
                "full_window": w[-1] if w else None,
                "accuracy_at_robot_window": _r(at),
                "kept_at_robot_window": _r(keep),
                "switching_accuracy": _r(info.get("switching_accuracy") or float("nan")),
                "hold": _r(hold),
                "update": _r(info.get("switching_update") or float("nan")),
            }
        )
        fig[name] = {"windows": w, "accuracy": acc}
    win = f"Delta t' = {ROBOT_WINDOW}"
    checks = {
        f"previous class held until the next strike (>= {100 * HOLD_SHARE:.0f} %) in "
        f"{sum(holds)} of {len(holds)} designs ({', '.join(str(t['hold']) for t in table)})": all(holds),
        f"graceful degradation in {sum(graceful)} of {len(graceful)} designs (share of the full window's "
        f"accuracy kept at {win}: {', '.join(str(t['kept_at_robot_window']) for t in table)}; "
        f"accuracy there: {', '.join(str(t['accuracy_at_robot_window']) for t in table)})": all(graceful),
    }
    return checks, table, fig


def claim_8(rts: Sequence[StudyResults]) -> Claim:
    """Real-time inference, a robot result (ROBOT_CLASSES = 3 objects), measured on the trials of
    the realtime studies grouped by their plate classes. For each design: (a) D flip-flop: after
    a plate change, at least HOLD_SHARE (80 %) of the inferences before the first strike on the
    new plate still report the previous plate ("hold"); (b) graceful degradation: accuracy
    never rises by more than MARGIN as Delta t' shrinks, and at Delta t' = ROBOT_WINDOW (50) it
    keeps at least KEEP_SHARE (70 %) of the full window's accuracy (the robot: about 70 % at 50
    of 750). The verdict is that of the trials at the robot's class count where there are any
    (reproduced when both hold for every design), else of the most classes measured; every
    other class count is reported beside it, with its own verdict."""
    by: dict[int, list[Row]] = {}
    names: dict[int, list[str]] = {}
    for rt in rts:
        for r in rt.rows:
            n = _n_classes(r)
            if n is not None and r.attrs.get(REALTIME):
                by.setdefault(n, []).append(r)
                if rt.name not in names.setdefault(n, []):
                    names[n].append(rt.name)
    if not by:
        return _missing(8, ["realtime"])
    primary = ROBOT_CLASSES if ROBOT_CLASSES in by else max(by)
    per: dict[int, tuple[dict[str, bool], list[dict[str, Any]], dict[str, Any]]] = {
        n: _realtime_checks(by[n]) for n in sorted(by, key=lambda n: (n != primary, n))
    }
    checks = per[primary][0]
    robot = (
        f"the robot's {ROBOT_CLASSES} objects"
        if primary == ROBOT_CLASSES
        else f"not measured at the robot's {ROBOT_CLASSES}"
    )
    parts = [f"at {primary} classes ({robot}): {_reason(checks)}"]
    for n, (c, _, _) in per.items():
        if n != primary:
            parts.append(f"beside it, at {n} classes: {_verdict(c)}; {_reason(c)}")
    evidence = {
        "verdict_at_classes": primary,
        "robot": {"classes": ROBOT_CLASSES, "window_samples": ROBOT_WINDOW, "kept": KEEP_SHARE},
        "by_classes": {
            str(n): {"verdict": _verdict(c), "studies": names[n], "designs": t}
            for n, (c, t, _) in per.items()
        },
    }
    fig = {f"{name}, {n} classes": d for n, (_, _, f) in per.items() for name, d in f.items()}
    title, text = CLAIMS[8]
    studies = tuple(dict.fromkeys(x for n in per for x in names[n]))
    return Claim(8, title, text, _verdict(checks), " || ".join(parts), evidence, fig, studies)


def evaluate_claims(results: Sequence[StudyResults], setting: str = REALISTIC) -> list[Claim]:
    """Every claim in ``setting`` from whichever paper studies of that setting are given (by
    role; :attr:`StudyResults.setting`); missing ones are "not evaluated", never dropped, their
    reason naming where that setting's studies are. A study that has not finished its budget
    (:attr:`StudyResults.finished`: still running, or cut short) feeds no claim either: its
    claims are "not evaluated", their reason saying how many of its trials are stored."""
    given = [r for r in results if r.setting == setting]
    mine = [r for r in given if r.finished]
    unfinished = {
        r.role: f"{r.name} has {len(r.rows) + r.n_failed} of its {r.n_budget} trials"
        for r in given
        if not r.finished
    }
    by = {r.role: r for r in mine}
    g = by.get
    claims = [
        claim_1(g("input_grid")),
        claim_2(g("input_grid")),
        claim_3(g("input_grid")),
        claim_4(g("bodies")),
        claim_5(g("bodies"), g("input_grid")),
        claim_6(g("two_region"), g("three_region")),
        claim_7(g("ligaments")),
        claim_8([r for r in mine if r.role == "realtime"]),
    ]
    folder = SETTING_FOLDERS.get(setting, "")

    def missing(reason: str) -> str:
        # the roles a "needs the ... study" reason names, where that study is unfinished
        short = "".join(f"; {why}" for role, why in unfinished.items() if role in reason)
        return f"{reason} ({folder}{short})"

    return [
        c._replace(setting=setting, reason=missing(c.reason) if c.verdict == "not evaluated" else c.reason)
        for c in claims
    ]
