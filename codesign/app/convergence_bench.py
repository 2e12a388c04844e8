"""``codesign bench convergence``: time-step and integrator convergence of the scores.

Every body of the ``bodies`` study (``studies/paper/bodies.toml``: low, flex, proper, rigid,
high viscoelasticity, at the rapid input A = 90 deg, T = 1 s) is evaluated
(:func:`codesign.score.evaluate.evaluate`) at each physics setting, a number of
``acquisition.substeps`` (physics steps per sensor sample, timestep ``1 / (f_s substeps)`` [s])
and a MuJoCo integrator, for several noise seeds (``noise.seed``: independent draws of every
sensor and actuation disturbance, the same draws for every setting: common random numbers).
Each setting is compared with a finer reference setting on the same bodies and seeds.

The criterion (:func:`summarize`): for every body and score, the difference between the mean
over seeds of a setting and that of the reference must not exceed the reference's *spread*, the
larger of its seed-to-seed standard deviation (ddof = 1, over the noise seeds) and the mean of
the standard error the evaluator reports for that score (over held-out combinations). The ESP
index has no reported standard error: its spread is the seed-to-seed one alone. A setting whose
simulation diverges fails. The chosen setting is the cheapest (fewest substeps, then the
fewest measured seconds per design) that passes on every body and score.

With the noise model off (``noise=False``) the same comparison shows the raw convergence of the
idealized simulation; there is no seed-to-seed spread then (every seed gives the same numbers
up to the initial states, which do not depend on ``noise.seed``), so one seed is enough and the
spread is the reported standard error alone.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from codesign.design.changes import with_changes
from codesign.design.spec import Morphology, morphology_from_dict
from codesign.exceptions import SimulationDiverged
from codesign.score.evaluate import evaluate
from codesign.score.fidelity import resolve_fidelity

__all__ = [
    "BODIES",
    "CONVERGENCE_SCORES",
    "REFERENCE",
    "convergence_bench",
    "run_label",
    "convergence_study",
    "setting_label",
    "summarize",
    "uniform_base",
]

#: A physics setting: (``acquisition.substeps``, ``acquisition.integrator``).
Setting = tuple[int, str]

#: The five bodies of ``studies/paper/bodies.toml`` (S [Nm/rad], D [Nms/rad]), uniform joints.
BODIES: dict[str, tuple[float, float]] = {
    "low": (0.1, 0.02),
    "flex": (0.3024, 0.0504),
    "proper": (0.6325, 0.0935),
    "rigid": (2.7666, 0.3209),
    "high": (17.5, 1.5),
}
#: The input of the study's rapid preset: A = 90 deg, T = 1 s.
INPUT: dict[str, float] = {"amplitude_deg": 90.0, "period_s": 1.0}

#: Settings compared with the noise model on: implicitfast at 2, 4, 8 (the default before the foam
#: plate) and 16 substeps; MuJoCo's ``discrete`` integrator (implicit in the joints' stiffness
#: and damping, 4.x) at 2 and 4; semi-implicit Euler at 4 (the same cost per step). RK4 left the
#: study with the paper's contact (it diverged at once at 4 substeps, docs/convergence.md).
SETTINGS: tuple[Setting, ...] = (
    (2, "implicitfast"),
    (4, "implicitfast"),
    (8, "implicitfast"),
    (16, "implicitfast"),
    (2, "discrete"),
    (4, "discrete"),
    (4, "Euler"),
)
#: The finer reference of the noise-on study.
REFERENCE: Setting = (16, "implicitfast")
#: Settings of the raw (noise off) study; its reference is the last, 16 substeps.
RAW_SETTINGS: tuple[Setting, ...] = (
    (2, "implicitfast"),
    (4, "implicitfast"),
    (8, "implicitfast"),
    (16, "implicitfast"),
)

#: The scores compared (an :class:`codesign.score.evaluate.Evaluation` attribute each; all but
#: the ESP index also have ``<name>_se``).
CONVERGENCE_SCORES: tuple[str, ...] = (
    "learning_performance",
    "haptic_memory",
    "learning_probability",
    "haptic_probability",
    "learning_information_bits",
    "haptic_information_bits",
    "esp_index",
)


def setting_label(setting: Setting) -> str:
    """``"4 implicitfast"``: the substeps and the integrator of a setting."""
    return f"{setting[0]} {setting[1]}"


def _check(settings: Sequence[Setting], reference: Setting, seeds: Sequence[int]) -> None:
    if not settings:
        raise ValueError("settings: at least one is needed")
    for sub, integ in [*settings, reference]:
        if not (isinstance(sub, int) and sub >= 1) or not isinstance(integ, str):
            raise ValueError(f"setting ({sub!r}, {integ!r}): expected (substeps >= 1, integrator name)")
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"noise seeds {list(seeds)}: expected at least one, all different")


def convergence_study(
    morph: Morphology,
    *,
    fidelity: str = "reduced",
    overrides: Mapping[str, Any] | None = None,
    settings: Sequence[Setting] = SETTINGS,
    reference: Setting = REFERENCE,
    bodies: Mapping[str, tuple[float, float]] | None = None,
    seeds: Sequence[int] = (0, 1, 2),
    noise: bool = True,
    on_run: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Evaluate every body x noise seed x setting (and the reference) and compare.

    Args:
      morph: the base design (its joints are replaced by each body's uniform S, D and its input
        by A = 90 deg, T = 1 s).
      fidelity, overrides: the fidelity preset of :func:`codesign.score.evaluate.evaluate` and
        its field overrides.
      settings: the (substeps, integrator) settings to compare; reference: the finer one they
        are compared with (run too if it is not among them).
      bodies: name to (S [Nm/rad], D [Nms/rad]); default :data:`BODIES`.
      seeds: ``noise.seed`` values (common random numbers across settings).
      noise: the noise model on (the realistic evaluation) or off (the idealized one).
      on_run: called with each run's row as soon as it is done (progress, logs).

    Returns:
      ``{"fidelity", "noise_enabled", "seeds", "reference", "bodies", "runs", "summary"}``:
      ``runs`` one row per evaluation (body, setting, seed, the scores and their standard errors,
      ``seconds_simulation`` and ``seconds_readout`` [s], ``diverged``: the error or None), and
      ``summary`` :func:`summarize` of the runs.
    """
    bodies = dict(BODIES if bodies is None else bodies)
    settings = list(dict.fromkeys(settings))
    _check(settings, reference, seeds)
    if reference not in settings:
        settings.append(reference)
    fid = resolve_fidelity(fidelity, overrides)
    runs: list[dict[str, Any]] = []
    for seed in seeds:  # seed-major: an interrupted study has every body of the first seeds
        for name, (stiffness, damping) in bodies.items():
            joints = {"layout": "uniform", "stiffness_Nm_per_rad": stiffness, "damping_Nms_per_rad": damping}
            for sub, integ in settings:
                design = with_changes(
                    morph,
                    {
                        "joints": joints,
                        "input": INPUT,
                        "noise.enabled": noise,
                        "noise.seed": seed,
                        "acquisition.substeps": sub,
                        "acquisition.integrator": integ,
                    },
                    f"<{name}>",
                )
                row: dict[str, Any] = {"body": name, "setting": setting_label((sub, integ)), "seed": seed}
                start = time.perf_counter()
                try:
                    ev = evaluate(design, fid)
                except SimulationDiverged as err:
                    row.update({k: math.nan for k in CONVERGENCE_SCORES})
                    row.update({f"{k}_se": math.nan for k in CONVERGENCE_SCORES})
                    row.update(seconds_simulation=time.perf_counter() - start, seconds_readout=0.0)
                    row["diverged"] = str(err)
                else:
                    for key in CONVERGENCE_SCORES:
                        row[key] = float(getattr(ev, key))
                        row[f"{key}_se"] = float(getattr(ev, f"{key}_se", math.nan))
                    row.update(seconds_simulation=ev.seconds_simulation, seconds_readout=ev.seconds_readout)
                    row["diverged"] = None
                runs.append(row)
                if on_run is not None:
                    on_run(row)
    return {
        "fidelity": fid.name,
        "noise_enabled": noise,
        "seeds": list(seeds),
        "reference": setting_label(reference),
        "bodies": {k: list(v) for k, v in bodies.items()},
        "runs": runs,
        "summary": summarize(runs, setting_label(reference)),
    }


def _sort_key(label: str, seconds: float) -> tuple[int, float]:
    return int(label.split()[0]), seconds


def summarize(runs: Sequence[Mapping[str, Any]], reference: str) -> dict[str, Any]:
    """Compare every setting of ``runs`` (rows of :func:`convergence_study`) with ``reference``.

    Returns ``{"settings": {label: {...}}, "chosen": label or None, "reference": label}``. Per
    setting: ``seconds_per_design`` (mean simulation + readout [s] over its runs),
    ``seconds_simulation`` (mean [s]), ``cost_vs_reference`` (ratio of the mean seconds per
    design), ``diverged`` (runs that diverged), ``passes`` (every body and score within the
    spread) and ``bodies``: per body and score ``mean`` (over seeds), ``difference`` (mean minus
    the reference's mean over the same seeds: a setting run on fewer seeds is compared paired;
    ``relative_difference`` the same over that mean),
    ``spread`` (the reference's: the larger of its seed-to-seed
    standard deviation and its mean reported standard error), ``seed_std`` (this setting's own
    seed-to-seed standard deviation, NaN for one seed) and ``within`` (``|difference| <=
    spread``). ``chosen`` is the passing setting with the fewest substeps, then the fewest seconds.
    """
    labels = list(dict.fromkeys(r["setting"] for r in runs))
    if reference not in labels:
        raise ValueError(f"reference {reference!r} is not among the runs' settings {labels}")
    bodies = list(dict.fromkeys(r["body"] for r in runs))

    def rows(label: str, body: str | None = None) -> list[Mapping[str, Any]]:
        return [r for r in runs if r["setting"] == label and (body is None or r["body"] == body)]

    def seconds(label: str) -> float:
        return float(np.mean([r["seconds_simulation"] + r["seconds_readout"] for r in rows(label)]))

    def std(values: list[float]) -> float:
        return float(np.std(values, ddof=1)) if len(values) > 1 else math.nan

    ref_seconds = seconds(reference)
    out: dict[str, Any] = {}
    for label in labels:
        per_body: dict[str, dict[str, dict[str, Any]]] = {}
        passes = True
        for body in bodies:
            mine, ref = rows(label, body), rows(reference, body)
            per_body[body] = {}
            for key in CONVERGENCE_SCORES:
                values = [float(r[key]) for r in mine]
                ref_values = [float(r[key]) for r in ref]
                # Paired: the difference is taken against the reference on this setting's seeds
                # (common random numbers); the spread is the reference's over all of its seeds.
                paired = [float(r[key]) for r in ref if r["seed"] in {m["seed"] for m in mine}]
                ref_se = [float(r[f"{key}_se"]) for r in ref if math.isfinite(float(r[f"{key}_se"]))]
                candidates = [std(ref_values), float(np.mean(ref_se)) if ref_se else math.nan]
                finite = [c for c in candidates if math.isfinite(c)]
                spread = max(finite) if finite else math.nan
                mean = float(np.mean(values))
                difference = mean - float(np.mean(paired)) if paired else math.nan
                within = bool(
                    math.isfinite(difference) and math.isfinite(spread) and abs(difference) <= spread
                )
                passes &= within or (label == reference)
                ref_mean = float(np.mean(paired)) if paired else math.nan
                per_body[body][key] = {
                    "mean": mean,
                    "difference": difference,
                    # relative to the reference's mean: the ESP index [rad] is small (1e-4 ... 1e-2)
                    "relative_difference": difference / abs(ref_mean) if ref_mean else math.nan,
                    "spread": spread,
                    "seed_std": std(values),
                    "within": within or label == reference,
                }
        diverged = sum(r["diverged"] is not None for r in rows(label))
        out[label] = {
            "seconds_per_design": seconds(label),
            "seconds_simulation": float(np.mean([r["seconds_simulation"] for r in rows(label)])),
            "cost_vs_reference": seconds(label) / ref_seconds if ref_seconds > 0 else math.nan,
            "diverged": diverged,
            "passes": bool(passes and diverged == 0),
            "bodies": per_body,
        }
    passing = [label for label in labels if out[label]["passes"]]
    chosen = min(passing, key=lambda lb: _sort_key(lb, out[lb]["seconds_per_design"])) if passing else None
    return {"reference": reference, "chosen": chosen, "settings": out}


def uniform_base() -> Morphology:
    """The base design of ``studies/paper/bodies.toml``: ``morphologies/uniform.toml``, every
    default of :data:`codesign.design.spec.DEFAULTS` (uniform joints, no ligaments)."""
    return morphology_from_dict({"name": "uniform"}, "<uniform>")


def run_label(row: Mapping[str, Any]) -> str:
    """The progress line of one finished run of :func:`convergence_bench` (its ``on_run`` row)."""
    return f"convergence: {row['body']} {row['setting']} seed {row['seed']}"


def convergence_bench(
    morph: Morphology | None = None,
    *,
    fidelity: str = "reduced",
    n_seeds: int = 3,
    raw: bool = False,
    on_run: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """The study of ``codesign bench convergence`` on ``morph`` (default :func:`uniform_base`):
    noise on over seeds ``0 .. n_seeds - 1``
    (:data:`SETTINGS` against :data:`REFERENCE`) and, with ``raw``, noise off on seed 0
    (:data:`RAW_SETTINGS` against 16 substeps). Returns ``{"noise": study, "raw": study or
    None}`` (:func:`convergence_study`)."""
    if not (isinstance(n_seeds, int) and n_seeds >= 1):
        raise ValueError(f"n_seeds = {n_seeds!r}: must be an integer >= 1")
    morph = uniform_base() if morph is None else morph
    noisy = convergence_study(morph, fidelity=fidelity, seeds=tuple(range(n_seeds)), on_run=on_run)
    quiet = None
    if raw:
        quiet = convergence_study(
            morph,
            fidelity=fidelity,
            settings=RAW_SETTINGS,
            reference=RAW_SETTINGS[-1],
            seeds=(0,),
            noise=False,
            on_run=on_run,
        )
    return {"noise": noisy, "raw": quiet}
