"""The transfer gap: how much of the design's computation survives being built.

The target design, the as-built design (silicone pads, brakes simulated as they are, with
MuJoCo's joint friction ``frictionloss``, stock springs), the as-built design with the brakes as
their equivalent viscous damping (separates the brakes' Coulomb nature from the parts'
rounding), and Monte Carlo samples of the as-built design (material spread and part tolerances,
:func:`codesign.parts.mapping.monte_carlo`) are each evaluated at one fidelity; LP, HM and
LP x HM are compared (mean and 5-95 % over the samples).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from codesign.design.changes import with_changes
from codesign.exceptions import CodesignError
from codesign.parts.mapping import Build, as_built_changes, monte_carlo
from codesign.serialize import json_ready

__all__ = ["TransferGap", "GapPlotData", "transfer_gap", "gap_plot_data", "SCORES"]

SCORES = ("learning_performance", "haptic_memory", "objective")


@dataclass(frozen=True)
class TransferGap:
    """Scores of each variant: ``target``, ``as_built``, ``as_built_viscous`` (dicts of
    :data:`SCORES`), ``samples`` (n_ok, 3) in :data:`SCORES` order, ``failures`` the messages of
    samples that could not be simulated."""

    design: str
    fidelity: str
    seed: int
    target: dict[str, float]
    as_built: dict[str, float]
    as_built_viscous: dict[str, float]
    samples: np.ndarray
    failures: list[str] = field(default_factory=list)

    def stats(self) -> dict[str, dict[str, float]]:
        """Mean, 5 % and 95 % of each score over the Monte Carlo samples (NaN without any)."""
        out = {}
        for i, name in enumerate(SCORES):
            x = self.samples[:, i] if len(self.samples) else np.array([np.nan])
            out[name] = {
                "mean": float(np.mean(x)),
                "p5": float(np.percentile(x, 5)),
                "p95": float(np.percentile(x, 95)),
            }
        return out

    def to_json(self) -> dict[str, Any]:
        return {
            "design": self.design,
            "fidelity": self.fidelity,
            "seed": self.seed,
            "n_samples": int(len(self.samples)),
            "target": json_ready(self.target),
            "as_built": json_ready(self.as_built),
            "as_built_viscous": json_ready(self.as_built_viscous),
            "monte_carlo": json_ready(self.stats()),
            "gap": json_ready({k: self.as_built[k] - self.target[k] for k in SCORES}),
            "samples": json_ready(self.samples),
            "failures": self.failures,
        }


def _scores(ev: Any) -> dict[str, float]:
    return {k: float(getattr(ev, k)) for k in SCORES}


def transfer_gap(build: Build, fidelity: str = "quick", n_samples: int = 8, seed: int = 0) -> TransferGap:
    """Evaluate target, as-built (friction brakes), as-built (viscous brakes) and ``n_samples``
    Monte Carlo samples of the as-built design at ``fidelity``.

    Raises:
      CodesignError: the target or the nominal as-built design cannot be simulated (a sample
        that fails is recorded in ``failures`` instead).
    """
    from codesign.app.progress import Progress
    from codesign.score.evaluate import evaluate

    src = f"{build.morphology.name} (as built)"
    viscous = as_built_changes(
        build,
        pad_damping=[j.predicted_damping for j in build.joints],
        brake_torque_Nm=[0.0] * len(build.joints),
        name=f"{build.morphology.name}_as_built_viscous",
    )
    mc = monte_carlo(build, n_samples, seed)
    rows, failures = [], []
    # On a terminal, a bar over the evaluations: target, as built, viscous, then each sample.
    with Progress(f"transfer gap of {build.morphology.name}", 3 + n_samples, unit="evaluation") as bar:
        bar.stage("target")
        target = _scores(evaluate(build.morphology, fidelity))
        bar.stage("as built")
        nominal = _scores(evaluate(with_changes(build.morphology, as_built_changes(build), src), fidelity))
        bar.stage("as built, viscous brakes")
        visc = _scores(evaluate(with_changes(build.morphology, viscous, src), fidelity))
        for i in range(n_samples):
            bar.stage(f"Monte Carlo sample {i + 1}/{n_samples}")
            changes = as_built_changes(
                build, mc.stiffness[i], mc.pad_damping[i], mc.brake_torque_Nm[i], mc.ligament_N_per_m[i],
                name=f"{build.morphology.name}_as_built_mc{i}",
            )  # fmt: skip
            try:
                ev = evaluate(with_changes(build.morphology, changes, src), fidelity)
            except CodesignError as exc:
                failures.append(f"sample {i}: {exc}")
                continue
            rows.append([float(getattr(ev, k)) for k in SCORES])
        bar.advance()  # the last one done
    samples = np.array(rows).reshape(-1, len(SCORES))
    return TransferGap(build.morphology.name, str(fidelity), seed, target, nominal, visc, samples, failures)


class GapPlotData(NamedTuple):
    """What the transfer-gap figure draws: per score (rows of :data:`SCORES`) the target, the
    as-built values, the samples' mean and 5-95 % band, and the samples themselves."""

    scores: tuple[str, ...]
    target: np.ndarray  # (3,)
    as_built: np.ndarray
    as_built_viscous: np.ndarray
    mc_mean: np.ndarray
    mc_p5: np.ndarray
    mc_p95: np.ndarray
    samples: np.ndarray  # (n, 3)
    title: str


def gap_plot_data(gap: TransferGap) -> GapPlotData:
    st = gap.stats()
    return GapPlotData(
        SCORES,
        np.array([gap.target[k] for k in SCORES]),
        np.array([gap.as_built[k] for k in SCORES]),
        np.array([gap.as_built_viscous[k] for k in SCORES]),
        np.array([st[k]["mean"] for k in SCORES]),
        np.array([st[k]["p5"] for k in SCORES]),
        np.array([st[k]["p95"] for k in SCORES]),
        gap.samples,
        f"Transfer gap of {gap.design} ({gap.fidelity} fidelity, {len(gap.samples)} samples, "
        f"seed {gap.seed})",
    )


def map_and_measure(
    morph: Any,
    out: Any,
    *,
    fidelity: str = "quick",
    n_samples: int = 8,
    seed: int = 0,
    tolerance_pct: float = 10.0,
    mould_policy: str = "shared",
    springs: tuple[str, ...] = (),
    amplitude_rad: float | None = None,
    pads: tuple[str, ...] | None = None,
    build: Any = None,
) -> tuple[dict[str, Any], list[Any]]:
    """Map ``morph``, measure its transfer gap and write ``transfer_gap.json``,
    ``transfer_gap.png`` and ``joints.png`` into ``out``; returns the JSON and the paths. A
    ``build`` given (the parts a trial in part space chose) is measured as it is, unmapped;
    ``pads`` confines the mapping to those pad geometries (``map_design``'s ``pads``)."""
    import json
    from pathlib import Path

    from codesign.app.hardware.plots import plot_joint_targets, plot_transfer_gap
    from codesign.app.staging import staged
    from codesign.parts.mapping import given_motion, map_design
    from codesign.parts.springs import load_springs

    if build is None:
        catalogue = load_springs(springs)
        motion = None if amplitude_rad is None else given_motion(morph, amplitude_rad)
        build = map_design(
            morph, motion, tolerance_pct=tolerance_pct, springs=catalogue, mould_policy=mould_policy,
            pads=pads,
        )  # fmt: skip
    gap = transfer_gap(build, fidelity, n_samples, seed)
    result = gap.to_json()
    result["region_material"] = dict(build.region_material)
    result["unreachable"] = build.unreachable
    with staged(out) as tmp:
        plot_transfer_gap(gap_plot_data(gap), tmp / "transfer_gap.png")
        plot_joint_targets(build, monte_carlo(build, 1000, seed), tmp / "joints.png")
        (tmp / "transfer_gap.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    return result, [Path(out) / name for name in ("transfer_gap.json", "transfer_gap.png", "joints.png")]
