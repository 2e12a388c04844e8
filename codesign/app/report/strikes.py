"""The beak's strikes as the stored data give them: when the beak first touches the plate in a
period, how fast it strikes, and how hard (pure functions of arrays and trial rows; no I/O).

:func:`first_strikes` reads the beak tip's trajectory and its contacts, one value per sample
(the ``beak_tip_m`` and ``contact`` series of :meth:`codesign.score.evaluate.Evaluation.series`,
the recording's diagnostics); :func:`peak_vertical_force_N` is the one reader of a trial's peak
beak force, so that a finer record of it is one edit here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from codesign.app.report.results import Row
from codesign.sim.simulate import STRIKE_GAP_S
from codesign.store.record import PEAK_FORCE

__all__ = [
    "FORCE_CAPACITY_N",
    "FORCE_RATING_N",
    "PEAK_FORCE_RESOLUTION",
    "peak_vertical_force_N",
    "row_period_s",
    "row_strikes",
]

#: The MMS101's load rating per force axis [N] (MinebeaMitsumi datasheet).
FORCE_RATING_N = 40.0
#: The MMS101's capacity per force axis [N] (same datasheet).
FORCE_CAPACITY_N = 200.0
#: What :func:`peak_vertical_force_N` gives, as the report states it beside the number.
PEAK_FORCE_RESOLUTION = (
    "the exact vertical contact force (before the sensor) at every physics step, the largest over "
    "every class, initial state and kept period"
)


class Strikes(NamedTuple):
    """The first strike of each trajectory, shape ``(...)`` of the leading dimensions given.

    ``time_s`` the first contact onset after t = 0 [s] (NaN where the beak never touches down
    within the period); ``speed_m_per_s`` the beak tip's speed over the last sampling interval
    before that onset [m/s] and ``vertical_speed_m_per_s`` its downward component, the impact
    speed on a level plate (NaN where there is no such interval); ``in_contact_at_start``
    whether the beak already touches the plate at t = 0 (resting on it, or the end of the
    previous period's contact)."""

    time_s: np.ndarray
    speed_m_per_s: np.ndarray
    vertical_speed_m_per_s: np.ndarray
    in_contact_at_start: np.ndarray


def first_strikes(
    beak_tip_m: np.ndarray, contact: np.ndarray, f_s: float, min_free_s: float = STRIKE_GAP_S
) -> Strikes:
    """Collision time and impact speed of each trajectory.

    Args:
      beak_tip_m: (..., n_sample, 2) the beak tip's (x, z) [m] at every sample of a period,
        sample k at t = k / f_s.
      contact: (..., n_sample) beak-plate contacts (count; > 0 touching) at the same samples.
      f_s: sampling rate [Hz].
      min_free_s: the free flight [s] a strike needs before it: a contact that resumes sooner
        is the same contact (a beak resting, chattering or bouncing on the plate), not a
        collision. Default :data:`codesign.sim.simulate.STRIKE_GAP_S` (0.05 s), the gap by
        which :mod:`codesign.sim.strikes` and the evaluation count strikes, so that the report's
        collision times are the evaluation's.

    The onset is the first sample k >= 1 in contact after ceil(min_free_s f_s) samples (at
    least one) without; the speed is |x(k-1) - x(k-2)| f_s, the last interval the beak flies
    freely (one sample before the touch, so the contact's own deceleration is not in it; gravity
    adds about g / f_s to it).
    """
    tip = np.asarray(beak_tip_m, dtype=float)
    touch = np.asarray(contact) > 0
    if tip.shape[:-1] != touch.shape or tip.shape[-1] != 2:
        raise ValueError(f"beak_tip_m {tip.shape} must be contact {touch.shape} + (2,)")
    gap = max(1, math.ceil(min_free_s * f_s - 1e-9))
    n = touch.shape[-1]
    # Contacts among the `gap` samples before each sample k: cs[k] - cs[max(0, k - gap)].
    cs = np.concatenate([np.zeros((*touch.shape[:-1], 1), dtype=int), np.cumsum(touch, axis=-1)], axis=-1)
    k_all = np.arange(1, n)
    before = cs[..., k_all] - cs[..., np.maximum(0, k_all - gap)]
    onset = touch[..., 1:] & (before == 0)  # onset[..., k - 1]: a strike starts at sample k
    hit = onset.any(axis=-1)
    k = onset.argmax(axis=-1) + 1
    time_s = np.where(hit, k / f_s, np.nan)
    flies = hit & (k >= 2)
    kk = np.where(flies, k, 2)[..., None, None]  # any valid index where there is no interval
    if tip.shape[-2] >= 2:
        before = np.take_along_axis(tip, kk - 1, axis=-2)[..., 0, :]
        earlier = np.take_along_axis(tip, kk - 2, axis=-2)[..., 0, :]
        v = (before - earlier) * f_s
    else:
        v = np.full((*touch.shape[:-1], 2), np.nan)
    speed = np.where(flies, np.hypot(v[..., 0], v[..., 1]), np.nan)
    vertical = np.where(flies, -v[..., 1], np.nan)
    start = touch[..., 0] if touch.shape[-1] else np.zeros(touch.shape[:-1], dtype=bool)
    return Strikes(time_s, speed, vertical, start)


def row_strikes(row: Row) -> Strikes | None:
    """The first strike of each class's stored trajectory (``beak_tip_m`` and ``contact`` of the
    trial's series; f_s from its ``sample_time_s``), shape (n_class,); None where the trial kept
    no trajectory (a study without ``analyses = ["series"]``, or stored before series had it)."""
    s = row.series
    if not {"beak_tip_m", "contact", "sample_time_s"} <= set(s) or s["contact"].size == 0:
        return None
    t = s["sample_time_s"].astype(float)
    f_s = 1.0 / float(t[1] - t[0])
    return first_strikes(s["beak_tip_m"], s["contact"], f_s)


def row_period_s(row: Row) -> float:
    """The trial's period T [s] from its stored sample times (n_sample / f_s); NaN without series."""
    t = row.series.get("sample_time_s")
    if t is None or len(t) < 2:
        return math.nan
    return float(len(t) * (float(t[1]) - float(t[0])))


def peak_vertical_force_N(row: Row) -> float:
    """The trial's peak vertical beak force [N] as its record holds it (what
    :data:`PEAK_FORCE_RESOLUTION` says); NaN where it recorded none. The one reader of it: a
    finer record (per period, at physics-step resolution) is one edit here and in that text."""
    v = row.attrs.get(PEAK_FORCE)
    return math.nan if v is None else float(v)
