"""How much the scores depend on the foam plate's assumed values (issue 24, part 1).

Every value of the foam plate (``environment.plate_*``) is an assumption with a range
(``morphologies/uniform.toml``, docs/plate.md). This varies one at a time to the ends of its
range, on the five bodies of ``studies/paper/bodies.toml`` (uniform joints, A = 90 deg, T = 1 s),
and records LP, HM, LP x HM with their standard errors and the peak vertical beak force. Run::

    codesign bench plate-sensitivity --out docs/plate/sensitivity [--fidelity reduced]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from codesign.serialize import json_ready, json_text

__all__ = ["VARIANTS", "run", "sensitivity_json"]

#: One assumption at a time, at the ends of its range (docs/plate.md), beside the default.
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "stiffness 500 N/m": {"environment.plate_stiffness_N_per_m": 500.0},
    "stiffness 5000 N/m": {"environment.plate_stiffness_N_per_m": 5000.0},
    "instant ratio 1.5": {"environment.plate_instant_stiffness_ratio": 1.5},
    "instant ratio 5": {"environment.plate_instant_stiffness_ratio": 5.0},
    "sheet 5 g": {"environment.plate_surface_mass_kg": 0.005},
    "sheet 40 g": {"environment.plate_surface_mass_kg": 0.04},
    "local contact 1e4 N/m": {"environment.plate_contact_stiffness_N_per_m": 1.0e4},
    "local contact 5e4 N/m": {"environment.plate_contact_stiffness_N_per_m": 5.0e4},
    "dashpots x 0.2": {"environment.class_set": "custom", "scale_damping": 0.2},
    "dashpots x 5": {"environment.class_set": "custom", "scale_damping": 5.0},
}


def _variant(base: Any, changes: dict[str, Any]) -> Any:
    from codesign.design.changes import with_changes

    changes = dict(changes)
    scale = changes.pop("scale_damping", None)
    if scale is not None:
        changes["environment.plate_damping_Ns_per_m"] = [scale * b for b in base.environment.class_damping]
    return with_changes(base, changes)


def run(root: Path, fidelity: str, variants: list[str]) -> list[dict[str, Any]]:
    """Evaluate every body under every variant (see the module docstring)."""
    from codesign.app.convergence_bench import BODIES
    from codesign.design.changes import with_changes
    from codesign.design.spec import load_morphology
    from codesign.exceptions import SimulationDiverged
    from codesign.score.evaluate import evaluate_recording
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity
    from codesign.sim.model import build
    from codesign.sim.simulate import acquire

    base = load_morphology(root / "morphologies" / "uniform.toml")
    base = with_changes(base, {"input.amplitude_deg": 90.0, "input.period_s": 1.0})
    fid = resolve_fidelity(fidelity)
    rows = []
    for label in variants:
        for body, (s, d) in BODIES.items():
            body_morph = with_changes(
                base, {"joints.stiffness_Nm_per_rad": s, "joints.damping_Nms_per_rad": d}
            )
            # The variant after the fidelity: the fidelity names its class set, which would drop
            # a custom (scaled) list of dashpots.
            morph = _variant(apply_fidelity(body_morph, fid), VARIANTS[label])
            t0 = time.perf_counter()
            row: dict[str, Any] = {"variant": label, "body": body}
            try:
                ev = evaluate_recording(acquire(morph), fid, built=build(morph))
            except SimulationDiverged as exc:
                row["diverged"] = str(exc)
            else:
                for score in ("learning_performance", "haptic_memory", "objective"):
                    row.update({k: getattr(ev, k) for k in (score, f"{score}_se")})
                row["peak_force_vertical_N"] = ev.peak_force_vertical_N
            row["seconds"] = round(time.perf_counter() - t0, 1)
            rows.append(row)
            print(json.dumps(json_ready(row)), file=sys.stderr, flush=True)
    return rows


def sensitivity_json(fidelity: str, rows: list[dict[str, Any]]) -> str:
    """``sensitivity.json``'s text: the fidelity and :func:`run`'s rows, 6 digits, NaN as null."""
    return json_text(json_ready({"fidelity": fidelity, "rows": rows}), indent=2)
