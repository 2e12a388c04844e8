"""Validate the identification without a robot: a known body, its protocol logs, the fit, the truth.

The design is mapped onto parts (:func:`codesign.parts.mapping.map_design`); the *as sheeted*
design is its nominal build (the build sheet's ``as_built.toml``). The *true* body is one as-built
draw from the parts' bands, per joint: every pad cast on its own (its modulus and loss factor
drawn from its material's band, :func:`codesign.parts.materials.sample_moduli_Pa`,
:func:`~codesign.parts.materials.sample_tan_delta`) and every brake set within its spread.
The springs stay at their nominal rate: a spring's rate error acts on its joint like a pad's
(parallel springs on one joint while the ligament is taut; the data determine only their sum),
so the fit's joint stiffness would carry it. The commissioning protocol of the true body is
simulated with the noise model on and written as logs, the as-sheeted design is fitted to them
(:func:`codesign.robot.identify.identify`), and each joint's estimate is compared with the
truth; the scores of the true, the identified and the as-sheeted bodies are evaluated at one
fidelity with their standard errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from codesign.design.spec import JOINT_NAMES, Morphology
from codesign.parts import KINDS, Build, as_built_morphology, map_design, total
from codesign.robot.identify import Identification, identify, measured_toml, read_log_folders
from codesign.robot.protocol import COMMISSIONING, ProtocolStep, simulate_protocol
from codesign.serialize import dump_toml, json_text

__all__ = ["draw_true_body", "validate_identification", "write_validation", "COMPARED_SCORES"]

#: The goal on each determined joint's stiffness and damping: 10 %.
TOLERANCE = 0.10
#: The scores compared between the true and the identified body (with their ``_se``).
COMPARED_SCORES = ("learning_performance", "haptic_memory", "objective", "information_objective")


def draw_true_body(build: Build, seed: int) -> Morphology:
    """One as-built body drawn from the parts' bands, joint by joint and, at each joint, kind by
    kind of :data:`codesign.parts.KINDS` (:meth:`PartKind.draw_one`; see the module's docstring)."""
    rng = np.random.default_rng(seed)
    drawn = [
        total([KINDS[name].draw_one(c, build, rng) for name, c in j.parts.items()]) for j in build.joints
    ]
    return as_built_morphology(
        build,
        stiffness=[float(c.stiffness_Nm_per_rad) for c in drawn],
        pad_damping=[float(c.damping_Nms_per_rad) for c in drawn],
        brake_torque_Nm=[float(c.friction_Nm) for c in drawn],
        name=f"{build.morphology.name}_true_seed{seed}",
    )


@dataclass(frozen=True)
class Validation:
    """The outcome: the three bodies, the fit, the per-joint comparison rows and the scores."""

    target: Morphology
    sheeted: Morphology
    truth: Morphology
    identification: Identification
    joints: list[dict[str, Any]]
    scores: dict[str, dict[str, float]]
    summary: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "target": self.target.name,
            "as_sheeted": self.sheeted.name,
            "truth": self.truth.name,
            "identification": self.identification.to_json(),
            "joints": self.joints,
            "scores": self.scores,
            "summary": self.summary,
        }


_FIELDS = {
    "stiffness": "stiffness_Nm_per_rad",
    "damping": "damping_Nms_per_rad",
    "friction": "friction_Nm",
}


def _compare(ident: Identification, truth: Morphology, sheeted: Morphology) -> list[dict[str, Any]]:
    rows = []
    by_field = {e.field: e for e in ident.estimates}
    for kind, attr in _FIELDS.items():
        for k, j in enumerate(JOINT_NAMES):
            e = by_field.get(f"joints.{attr}[{j}]")
            if e is None:
                continue
            true = float(getattr(truth.joints, attr)[k])
            sheet = float(getattr(sheeted.joints, attr)[k])
            err = (e.value - true) / true if true else math.nan
            rows.append(
                {
                    "joint": j,
                    "kind": kind,
                    "unit": e.unit,
                    "true": true,
                    "as_sheeted": sheet,
                    "estimate": e.value,
                    "se": e.se,
                    "resolution": e.resolution,
                    "error": err,
                    "sheet_error": (sheet - true) / true if true else math.nan,
                    "within_tolerance": bool(abs(err) <= TOLERANCE) if math.isfinite(err) else None,
                    "z": (e.value - true) / e.se if e.se and math.isfinite(e.se) else None,
                }
            )
    return rows


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for kind in _FIELDS:
        sel = [r for r in rows if r["kind"] == kind and r["resolution"] != "not determined"]
        errs = np.array([abs(r["error"]) for r in sel if math.isfinite(r["error"])])
        sheet = np.array([abs(r["sheet_error"]) for r in sel if math.isfinite(r["sheet_error"])])
        z = np.array([abs(r["z"]) for r in sel if r["z"] is not None])
        out[kind] = {
            "determined": len(sel),
            "per_joint": sum(r["resolution"] == "joint" for r in sel),
            "within_10_percent": int(np.sum(errs <= TOLERANCE)),
            "median_abs_error": float(np.median(errs)) if errs.size else math.nan,
            "max_abs_error": float(errs.max()) if errs.size else math.nan,
            "median_abs_error_as_sheeted": float(np.median(sheet)) if sheet.size else math.nan,
            # Whether the standard errors are honest: about 68 % within 1 SE, 95 % within 2 and
            # a median |error| / SE of about 0.67 (the normal distribution's) if they are.
            "within_1_se": int(np.sum(z <= 1)) if z.size else 0,
            "within_2_se": int(np.sum(z <= 2)) if z.size else 0,
            "median_abs_z": float(np.median(z)) if z.size else math.nan,
        }
    return out


def validate_identification(
    target: Morphology,
    out: str | Path,
    *,
    seed: int = 1,
    steps: tuple[ProtocolStep, ...] = COMMISSIONING,
    mould_policy: str = "joint",
    fit: tuple[str, ...] | None = None,
    fidelity: str = "quick",
    max_evaluations: int = 30,
    max_se: float = 0.1,
    nthread: int | None = None,
    allow_undetermined: bool = True,
) -> Validation:
    """Run the validation of the module's docstring; the logs go to ``out/logs/<step>/`` (the
    caller stages ``out``). Scores at ``fidelity`` (None-free: always evaluated)."""
    from codesign.robot.identify import KINDS
    from codesign.score.evaluate import evaluate

    build = map_design(target, mould_policy=mould_policy)
    sheeted = as_built_morphology(build)
    truth = draw_true_body(build, seed)
    folders = simulate_protocol(truth, Path(out) / "logs", steps, nthread=nthread)
    ident = identify(
        read_log_folders(folders),
        sheeted,
        fit=tuple(KINDS) if fit is None else fit,
        max_evaluations=max_evaluations,
        max_se=max_se,
        nthread=nthread,
        allow_undetermined=allow_undetermined,
        name=f"{target.name}_measured",
    )
    rows = _compare(ident, truth, sheeted)
    scores: dict[str, dict[str, float]] = {}
    for label, body in (
        ("target", target),
        ("as_sheeted", sheeted),
        ("true", truth),
        ("measured", ident.measured),
    ):
        ev = evaluate(body, fidelity).to_json()
        scores[label] = {k: ev[k] for s in COMPARED_SCORES for k in (s, f"{s}_se")}
    summary = _summary(rows)
    summary["scores_within_se"] = {
        s: bool(
            abs(scores["measured"][s] - scores["true"][s])
            <= math.hypot(scores["measured"][f"{s}_se"], scores["true"][f"{s}_se"])
        )
        for s in COMPARED_SCORES
    }
    return Validation(target, sheeted, truth, ident, rows, scores, summary)


#: What :func:`write_validation` writes beside the logs, in this order.
VALIDATION_FILES = ("as_sheeted.toml", "truth.toml", "measured.toml", "validation.json")


def write_validation(v: Validation, folder: str | Path) -> list[Path]:
    """Write the validation into ``folder`` (the caller stages it), beside its ``logs/``: the
    as-sheeted and the true design, the measured design (:func:`~codesign.robot.identify.measured_toml`)
    and ``validation.json`` (:meth:`Validation.to_json`). Returns the paths, as
    :data:`VALIDATION_FILES`."""
    folder = Path(folder)
    texts = (
        dump_toml(dict(v.sheeted.raw)),
        dump_toml(dict(v.truth.raw)),
        measured_toml(v.identification, v.sheeted),
        json_text(v.to_json(), indent=1),
    )
    paths = [folder / name for name in VALIDATION_FILES]
    for path, text in zip(paths, texts, strict=True):
        path.write_text(text)
    return paths
