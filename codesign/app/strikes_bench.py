"""How hard, how deep and when the beak strikes, over the uniform S-D grid and the paper's bodies.

What the MMS101 at the beak would see (issue 24): the peak vertical force of the plate on the
beak at physics-step resolution against the sensor's 40 N rating, the object's indentation, the
strikes' contact times and the collision time within the period against T/4 (the haptic-memory
window). Run::

    codesign bench strikes --out docs/plate/strikes [--levels 15] [--initial-states 1]
        [--periods 1] [--set environment.contact_model=paper ...]

It simulates the uniform body (``morphologies/uniform.toml``) at A = 90 deg, T = 1 s on the
paper's log grid of S (0.1-17.5 Nm/rad) and D (0.02-1.5 Nms/rad), the spec's 9 plate classes,
noise as in the spec (the force is taken before the sensor), and the five bodies of
``studies/paper/bodies.toml``; writes ``strikes.json`` and prints the tables.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from codesign.app.report.strikes import FORCE_RATING_N
from codesign.serialize import json_ready, json_text

__all__ = ["run", "strikes_json"]


def grid_levels(low: float, high: float, levels: int) -> list[float]:
    """``levels`` values from ``low`` to ``high``, geometric (the paper's 15-level grids)."""
    return [float(x) for x in np.geomspace(low, high, levels)]


def design_strikes(morph: Any) -> dict[str, Any]:
    """Simulate ``morph`` and reduce its :func:`codesign.sim.strikes.strikes` per class: the peak
    force [N] (max over initial states and kept periods), median first-contact and onset times
    [s], median contact time [s], median impact speed [m/s], deepest indentation [m]."""
    from codesign.sim.simulate import acquire
    from codesign.sim.strikes import strikes

    t0 = time.perf_counter()
    rec = acquire(morph, quantized=False)
    st = strikes(rec)

    def per_class(x: np.ndarray, how: str) -> list[float]:
        flat = x.reshape(x.shape[0], -1)
        with np.errstate(all="ignore"):
            if how == "max":
                return [float(v) for v in np.nanmax(flat, axis=1)]
            return [float(v) for v in np.nanmedian(flat, axis=1)]

    return {
        "peak_force_N": per_class(st.peak_force_N, "max"),
        "first_contact_s": per_class(st.first_contact_s, "median"),
        "onset_s": per_class(st.onset_s, "median"),
        "contact_s": per_class(st.contact_s, "median"),
        "impact_speed_m_s": per_class(st.impact_speed_m_s, "median"),
        "indentation_m": per_class(st.indentation_m, "max"),
        "seconds": round(time.perf_counter() - t0, 2),
    }


def _base(root: Path, changes: Mapping[str, Any], n_states: int, n_periods: int) -> Any:
    from codesign.design.changes import with_changes
    from codesign.design.spec import WASHOUT_PERIODS, load_morphology

    base = load_morphology(root / "morphologies" / "uniform.toml")
    acq = {
        "input.amplitude_deg": 90.0,
        "input.period_s": 1.0,
        "acquisition.n_initial_states": n_states,
        "acquisition.n_washout": WASHOUT_PERIODS,
        "acquisition.n_periods": WASHOUT_PERIODS + n_periods,
    }
    return with_changes(base, {**acq, **changes})


def run(
    root: Path,
    levels: int,
    n_states: int,
    n_periods: int,
    changes: Mapping[str, Any],
    bodies_only: bool = False,
) -> dict[str, Any]:
    """Every grid design and paper body (see the module docstring); ``changes`` apply to all."""
    from codesign.app.convergence_bench import BODIES
    from codesign.design.changes import with_changes
    from codesign.exceptions import SimulationDiverged

    base = _base(root, changes, n_states, n_periods)
    designs: list[tuple[str, float, float]] = [(name, s, d) for name, (s, d) in BODIES.items()]
    if not bodies_only:
        designs += [
            ("grid", s, d) for s in grid_levels(0.1, 17.5, levels) for d in grid_levels(0.02, 1.5, levels)
        ]
    rows = []
    for name, s, d in designs:
        morph = with_changes(base, {"joints.stiffness_Nm_per_rad": s, "joints.damping_Nms_per_rad": d})
        try:
            row = {"design": name, "S_Nm_per_rad": s, "D_Nms_per_rad": d, **design_strikes(morph)}
        except SimulationDiverged as exc:  # recorded, never a crash of the sweep
            row = {"design": name, "S_Nm_per_rad": s, "D_Nms_per_rad": d, "diverged": str(exc)}
        rows.append(row)
        print(f"{name:7s} S {s:7.3f} D {d:6.3f}: " + _row_text(row), file=sys.stderr, flush=True)
    env = base.environment
    return {
        "settings": {
            "contact_model": env.contact_model,
            "class_damping": list(env.class_damping),
            "class_damping_unit": env.class_damping_unit,
            "substeps": base.acquisition.substeps,
            "integrator": base.acquisition.integrator,
            "n_initial_states": n_states,
            "kept_periods": n_periods,
            "link_mass_kg": list(base.geometry.link_mass_kg)[:1],
            "head_mass_kg": base.geometry.head_mass_kg,
            "plate_z_m": env.plate_z_m,
            "changes": dict(changes),
        },
        "designs": rows,
        "summary": summary(rows, base.input.period_s),
    }


def _row_text(row: Mapping[str, Any]) -> str:
    if "diverged" in row:
        return f"diverged: {row['diverged']}"
    return (
        f"peak {max(row['peak_force_N']):6.1f} N, first contact {np.nanmin(row['first_contact_s']):.3f} s, "
        f"contact {np.nanmedian(row['contact_s']) * 1e3:5.1f} ms, indentation "
        f"{max(row['indentation_m']) * 1e3:5.1f} mm ({row['seconds']} s)"
    )


def summary(rows: Sequence[Mapping[str, Any]], period_s: float) -> dict[str, Any]:
    """The grid's distribution of each design's peak force (max over its classes), the share at
    or below :data:`FORCE_RATING_N`, contact times and indentations; the paper bodies' rows."""
    grid = [r for r in rows if r["design"] == "grid" and "diverged" not in r]
    out: dict[str, Any] = {"diverged": sum("diverged" in r for r in rows)}
    if grid:
        peaks = np.array([max(r["peak_force_N"]) for r in grid])
        contact = np.array([np.nanmedian(r["contact_s"]) for r in grid])
        indent = np.array([max(r["indentation_m"]) for r in grid])
        first = np.array([np.nanmin(r["first_contact_s"]) for r in grid])
        pct = [5, 25, 50, 75, 95]
        out["grid"] = {
            "designs": len(grid),
            "share_at_or_below_rating": float((peaks <= FORCE_RATING_N).mean()),
            "peak_force_N_percentiles": dict(
                zip(map(str, pct), np.percentile(peaks, pct).tolist(), strict=True)
            ),
            "peak_force_N_max": float(peaks.max()),
            "contact_s_percentiles": dict(
                zip(map(str, pct), np.nanpercentile(contact, pct).tolist(), strict=True)
            ),
            "indentation_m_percentiles": dict(
                zip(map(str, pct), np.percentile(indent, pct).tolist(), strict=True)
            ),
            "share_first_contact_after_quarter": float(np.mean(first > period_s / 4)),
        }
    out["bodies"] = {
        r["design"]: {
            "peak_force_N": max(r["peak_force_N"]),
            "first_contact_s": float(np.nanmin(r["first_contact_s"])),
            "after_quarter": bool(np.nanmin(r["first_contact_s"]) > period_s / 4),
            "contact_ms": float(np.nanmedian(r["contact_s"]) * 1e3),
            "impact_speed_m_s": float(np.nanmedian(r["impact_speed_m_s"])),
            "indentation_mm": float(max(r["indentation_m"]) * 1e3),
        }
        for r in rows
        if r["design"] != "grid" and "diverged" not in r
    }
    return out


def strikes_json(value: Any) -> str:
    """``strikes.json``'s text (and the summary printed): 6 digits, NaN as null, indented."""
    return json_text(json_ready(value), indent=2)
