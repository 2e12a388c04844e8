"""What happens at the plate, period by period: when the beak first touches it, how fast, how
deep, for how long and how hard. Pure functions of a :class:`~codesign.sim.simulate.Recording`'s
diagnostics (no simulation here).

A *strike* is a run of contact samples; contacts less than :data:`STRIKE_GAP_S` apart belong to
one strike (bounces). Times are within the period (t = 0 at the cosine's peak of eq. ``input``, where
the tendon is pulled furthest), so a period's collision time is directly comparable with the
haptic-memory window 0 <= t <= T/4 (eq. ``memory``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from codesign.sim.simulate import STRIKE_GAP_S, Recording

__all__ = ["strikes"]


class Strikes(NamedTuple):
    """Per (class, initial state, kept period), shape ``(C, N, P)``.

    ``first_contact_s``: the first sample in contact within the period [s] (0 when the beak still
    touches the plate at the period's start; NaN when it never does); ``onset_s``: the start of
    the period's first strike [s] (a strike that began in the previous period does not count;
    NaN if none); ``contact_s``: that strike's duration [s], from its onset to its last contact
    before a gap of :data:`STRIKE_GAP_S`; ``impact_speed_m_s``: the beak tip's downward speed
    [m/s] between the two samples before the onset; ``indentation_m``: the beak tip's deepest point
    below the plate's rest surface in the period [m] (the object's deflection and the local
    contact together); ``peak_force_N``: the largest vertical force of the plate on the beak in
    the period [N], before any sensor, at physics-step resolution (diagnostic
    ``force_vertical_peak_N``)."""

    first_contact_s: np.ndarray
    onset_s: np.ndarray
    contact_s: np.ndarray
    impact_speed_m_s: np.ndarray
    indentation_m: np.ndarray
    peak_force_N: np.ndarray


def strikes(rec: Recording) -> Strikes:
    """The :class:`Strikes` of a recording."""
    morph = rec.morphology
    diag = rec.diagnostics
    f_s = morph.sensors.sampling_rate_Hz
    contact = diag["contact"] > 0  # (C, N, P, S)
    c, n, p, s = contact.shape
    tip_z = diag["beak_tip_m"][..., 1].astype(float)
    gap = max(1, int(round(STRIKE_GAP_S * f_s)))
    first = np.full((c, n, p), np.nan)
    onset = np.full((c, n, p), np.nan)
    duration = np.full((c, n, p), np.nan)
    speed = np.full((c, n, p), np.nan)
    flat = contact.reshape(c, n, p * s)
    z = tip_z.reshape(c, n, p * s)
    for ci in range(c):
        for ni in range(n):
            on = np.flatnonzero(flat[ci, ni])
            if on.size == 0:
                continue
            # Strike starts: contacts after at least `gap` free samples (or the recording's start).
            starts = on[np.concatenate([[True], np.diff(on) > gap])]
            ends = on[np.concatenate([np.diff(on) > gap, [True]])]
            for pi in range(p):
                lo, hi = pi * s, (pi + 1) * s
                inside = on[(on >= lo) & (on < hi)]
                if inside.size:
                    first[ci, ni, pi] = (inside[0] - lo) / f_s
                k = np.flatnonzero((starts >= lo) & (starts < hi) & (starts > 1))
                if k.size:
                    j = int(k[0])
                    onset[ci, ni, pi] = (starts[j] - lo) / f_s
                    duration[ci, ni, pi] = (ends[j] - starts[j] + 1) / f_s
                    speed[ci, ni, pi] = (z[ci, ni, starts[j] - 2] - z[ci, ni, starts[j] - 1]) * f_s
    env, g = morph.environment, morph.geometry
    indentation = env.plate_z_m + g.beak_tip_radius_m - tip_z.min(axis=-1)
    peak = np.asarray(diag["force_vertical_peak_N"], dtype=float)
    return Strikes(first, onset, duration, speed, np.maximum(indentation, 0.0), peak)
