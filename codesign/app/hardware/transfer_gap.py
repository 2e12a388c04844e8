"""The transfer gap: how much of the design's computation survives being built.

The target design, the as-built design (silicone pads, brakes simulated as they are, with
MuJoCo's joint friction ``frictionloss``, stock springs), the as-built design with the brakes as
their equivalent viscous damping (separates the brakes' Coulomb nature from the parts'
rounding), and Monte Carlo samples of the as-built design (material spread and part tolerances,
:func:`codesign.parts.mapping.monte_carlo`) are each evaluated at one fidelity; LP, HM,
LP x HM and their information companions are compared (mean and 5-95 % over the samples), each
under its own name (:data:`SCORES`; never the stored name ``objective`` for LP x HM).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from codesign.design.changes import with_changes
from codesign.design.spec import Morphology
from codesign.exceptions import CodesignError
from codesign.parts.mapping import Build, as_built_changes, monte_carlo_bands, monte_carlo_chunks
from codesign.score.registry import score
from codesign.search.study import OBJECTIVE_KEYS
from codesign.serialize import json_ready

__all__ = ["GapPlotData", "transfer_gap", "objective_scores", "map_and_measure"]

#: The scores compared, by their names in the output, and the evaluation attribute of each: LP,
#: HM, LP x HM (``lp_x_hm``), its information companion (``info_lp_x_hm``), all dimensionless in
#: [0, 1], then the information of LP and HM [bits] (``info_lp``, ``info_hm``), so that a study's
#: objective, whichever it is, is among them under its name.
SCORES: dict[str, str] = {
    score(short).output: score(short).key
    for short in ("lp", "hm", "lp_x_hm", "info_lp_x_hm", "info_lp", "info_hm")
}

#: What each Monte Carlo sample adds to a run's peak memory [bytes]: its scores (8 B each of
#: :data:`SCORES`), their JSON-ready lists, ``json.dumps``'s pieces of them and its points in the
#: figure: 946 B at the six scores, measured with tracemalloc (Python 3.11; the test
#: ``test_the_transfer_gap_estimate_bounds_its_scores_json_and_figure`` measures it again), with a
#: margin.
_BYTES_PER_SAMPLE = 1500


def transfer_gap_memory_bytes(n_samples: int) -> int:
    """An upper estimate [bytes] of what ``n_samples`` add to a transfer gap's memory: the
    samples' scores, ``transfer_gap.json`` and the figure hold each sample; the samples are drawn
    a chunk at a time and each evaluation checks its own memory."""
    return n_samples * _BYTES_PER_SAMPLE


def _check_transfer_gap_memory(n_samples: int) -> None:
    """Refuse a transfer gap of ``n_samples`` whose estimate is above the memory limit.

    Raises:
      ResourceLimitError: one line with the estimate and the limit.
    """
    from codesign.sim.simulate import check_memory

    check_memory(
        transfer_gap_memory_bytes(n_samples), "the transfer gap", f"{n_samples} Monte Carlo samples' scores"
    )


@dataclass(frozen=True)
class TransferGap:
    """Scores of each variant: ``target``, ``as_built``, ``as_built_viscous`` (dicts of
    :data:`SCORES` by name), ``samples`` (n_ok, len(SCORES)) in :data:`SCORES` order,
    ``failures`` the messages of samples that could not be simulated; ``objective``, the
    objective of the study the design came from (None: a design file)."""

    design: str
    fidelity: str
    seed: int
    target: dict[str, float]
    as_built: dict[str, float]
    as_built_viscous: dict[str, float]
    samples: np.ndarray
    failures: list[str] = field(default_factory=list)
    objective: str | None = None
    #: The scores of the body identified from the built robot's logs (``codesign logs identify``),
    #: None without one.
    as_measured: dict[str, float] | None = None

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
            "objective": self.objective,
            "n_samples": int(len(self.samples)),
            "target": json_ready(self.target),
            "as_built": json_ready(self.as_built),
            "as_built_viscous": json_ready(self.as_built_viscous),
            "monte_carlo": json_ready(self.stats()),
            "gap": json_ready({k: self.as_built[k] - self.target[k] for k in SCORES}),
            "samples": json_ready(self.samples),
            "failures": self.failures,
            **(
                {}
                if self.as_measured is None
                else {
                    "as_measured": json_ready(self.as_measured),
                    "measured_gap": json_ready({k: self.as_measured[k] - self.target[k] for k in SCORES}),
                }
            ),
        }


def _scores(ev: Any) -> dict[str, float]:
    return {name: float(getattr(ev, attr)) for name, attr in SCORES.items()}


def transfer_gap(
    build: Build,
    fidelity: str = "quick",
    n_samples: int = 8,
    seed: int = 0,
    objective: str | None = None,
    measured: Morphology | None = None,
) -> TransferGap:
    """Evaluate target, as-built (friction brakes), as-built (viscous brakes) and ``n_samples``
    Monte Carlo samples of the as-built design at ``fidelity``; ``objective``: the objective of
    the study the design came from (its name, one of :data:`SCORES`' or a Pareto pair of them);
    ``measured``: the body identified from the built robot's logs, evaluated too (``as_measured``).

    Raises:
      ResourceLimitError: :func:`transfer_gap_memory_bytes` is above the memory limit, checked
        before anything is simulated.
      CodesignError: the target or the nominal as-built design cannot be simulated (a sample
        that fails is recorded in ``failures`` instead).
    """
    _check_transfer_gap_memory(n_samples)
    return _measure(build, fidelity, n_samples, seed, objective, measured)


def _measure(
    build: Build,
    fidelity: str,
    n_samples: int,
    seed: int,
    objective: str | None,
    measured: Morphology | None = None,
) -> TransferGap:
    """:func:`transfer_gap`, its memory already checked."""
    from codesign.app.progress import Progress
    from codesign.score.evaluate import evaluate

    src = f"{build.morphology.name} (as built)"
    viscous = as_built_changes(
        build,
        pad_damping=[j.predicted_damping for j in build.joints],
        brake_torque_Nm=[0.0] * len(build.joints),
        name=f"{build.morphology.name}_as_built_viscous",
    )
    scores, failures = np.empty((n_samples, len(SCORES))), []
    n_ok = 0
    # On a terminal, a bar over the evaluations: target, as built, viscous, then each sample.
    # Elsewhere (a pipe, a log file), one line per evaluation on stderr.
    desc = f"transfer gap of {build.morphology.name}"
    with Progress(desc, 3 + n_samples + (measured is not None), unit="evaluation", lines=True) as bar:
        bar.stage("target")
        target = _scores(evaluate(build.morphology, fidelity))
        bar.stage("as built")
        nominal = _scores(evaluate(with_changes(build.morphology, as_built_changes(build), src), fidelity))
        bar.stage("as built, viscous brakes")
        visc = _scores(evaluate(with_changes(build.morphology, viscous, src), fidelity))
        as_measured = None
        if measured is not None:
            bar.stage("as measured")
            as_measured = _scores(evaluate(measured, fidelity))
        i = 0
        for mc in monte_carlo_chunks(build, n_samples, seed):  # a chunk of samples at a time
            for row in range(mc.n):
                bar.stage(f"Monte Carlo sample {i + 1}/{n_samples}")
                changes = as_built_changes(
                    build, mc.stiffness[row], mc.pad_damping[row], mc.brake_torque_Nm[row],
                    mc.ligament_N_per_m[row], name=f"{build.morphology.name}_as_built_mc{i}",
                )  # fmt: skip
                i += 1
                try:
                    ev = evaluate(with_changes(build.morphology, changes, src), fidelity)
                except CodesignError as exc:
                    failures.append(f"sample {i - 1}: {exc}")
                    continue
                scores[n_ok] = list(_scores(ev).values())
                n_ok += 1
        bar.advance()  # the last one done
    samples = scores[:n_ok].copy()
    return TransferGap(
        build.morphology.name, str(fidelity), seed, target, nominal, visc, samples, failures, objective,
        as_measured,
    )  # fmt: skip


#: The scores the figure draws: those in [0, 1], on one axis (the information in bits is not).
PLOTTED = ("learning_performance", "haptic_memory", "lp_x_hm", "info_lp_x_hm")


class GapPlotData(NamedTuple):
    """What the transfer-gap figure draws: per score (:data:`PLOTTED`, in order) the target, the
    as-built values, the samples' mean and 5-95 % band, and the samples themselves; ``objective``
    those of the scores the study maximized (:func:`objective_scores`)."""

    scores: tuple[str, ...]
    target: np.ndarray  # (n_scores,)
    as_built: np.ndarray
    as_built_viscous: np.ndarray
    mc_mean: np.ndarray
    mc_p5: np.ndarray
    mc_p95: np.ndarray
    samples: np.ndarray  # (n_samples, n_scores)
    title: str
    objective: tuple[str, ...] = ()


def objective_scores(objective: str | None) -> tuple[str, ...]:
    """The names in :data:`SCORES` of what ``objective`` (a study's) maximizes: ``("lp_x_hm",)``,
    ``("learning_performance", "haptic_memory")`` for ``pareto``, ...; ``()`` for None."""
    if objective is None:
        return ()
    keys = OBJECTIVE_KEYS[objective]
    return tuple(name for name, attr in SCORES.items() if attr in keys)


def gap_plot_data(gap: TransferGap) -> GapPlotData:
    st = gap.stats()
    columns = [list(SCORES).index(k) for k in PLOTTED]
    return GapPlotData(
        PLOTTED,
        np.array([gap.target[k] for k in PLOTTED]),
        np.array([gap.as_built[k] for k in PLOTTED]),
        np.array([gap.as_built_viscous[k] for k in PLOTTED]),
        np.array([st[k]["mean"] for k in PLOTTED]),
        np.array([st[k]["p5"] for k in PLOTTED]),
        np.array([st[k]["p95"] for k in PLOTTED]),
        gap.samples[:, columns],
        f"Transfer gap of {gap.design} ({gap.fidelity} fidelity, {len(gap.samples)} samples, "
        f"seed {gap.seed})",
        tuple(k for k in objective_scores(gap.objective) if k in PLOTTED),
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
    objective: str | None = None,
    measured: Morphology | None = None,
) -> tuple[dict[str, Any], list[Any]]:
    """Map ``morph``, measure its transfer gap and write ``transfer_gap.json``,
    ``transfer_gap.png`` and ``joints.png`` into ``out``; returns the JSON and the paths. A
    ``build`` given (the parts a trial in part space chose) is measured as it is, unmapped;
    ``pads`` confines the mapping to those pad geometries (``map_design``'s ``pads``);
    ``objective`` and ``measured`` as :func:`transfer_gap` takes them.

    Raises:
      ResourceLimitError: ``n_samples`` would not fit the memory limit, refused before mapping.
    """
    import json
    from pathlib import Path

    from codesign.app.hardware.plots import plot_joint_targets, plot_transfer_gap
    from codesign.app.staging import staged
    from codesign.parts.mapping import given_motion, map_design
    from codesign.parts.springs import load_springs

    _check_transfer_gap_memory(n_samples)  # before the mapping's simulation
    if build is None:
        catalogue = load_springs(springs)
        motion = None if amplitude_rad is None else given_motion(morph, amplitude_rad)
        build = map_design(
            morph, motion, tolerance_pct=tolerance_pct, springs=catalogue, mould_policy=mould_policy,
            pads=pads,
        )  # fmt: skip
    gap = _measure(build, fidelity, n_samples, seed, objective, measured)
    result = gap.to_json()
    result["region_material"] = dict(build.region_material)
    result["unreachable"] = build.unreachable
    with staged(out) as tmp:
        plot_transfer_gap(gap_plot_data(gap), tmp / "transfer_gap.png")
        plot_joint_targets(build, monte_carlo_bands(build, 1000, seed), tmp / "joints.png")
        (tmp / "transfer_gap.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    return result, [Path(out) / name for name in ("transfer_gap.json", "transfer_gap.png", "joints.png")]
