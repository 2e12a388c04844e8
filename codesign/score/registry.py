"""The scores a design gets, declared once: what each is called where, its unit, whether it has
a standard error and what computes it; and the study objectives made of them.

Every layer above reads its names from here: the evaluation's scalar keys (:data:`SCORE_KEYS`,
the ``evaluate --json`` and trial-record order), the study objectives and the trial attribute of
each term (:mod:`codesign.search.study`), axis labels (:mod:`codesign.search.analysis`), the
summary's and the transfer gap's names. A score is computed where its physics or statistics live
(:mod:`codesign.score.metrics` for the readout's, :mod:`codesign.score.capacity` for the IPC's)
and stored as the :class:`codesign.score.evaluate.Evaluation` attribute and trial attribute
``key`` (and ``key_se`` where ``has_se``), which both derive from this registry: adding a score
is a pure function where its statistics live and an entry here whose ``compute`` calls it on
the evaluation's :class:`ScoreContext` (ARCHITECTURE.md, "Where to add / A score").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

from codesign.readout import AccuracyCurve, ReadoutSettings
from codesign.score import metrics
from codesign.sim import Recording

__all__ = [
    "OBJECTIVES",
    "SCORES",
    "SCORE_ANALYSES",
    "SCORE_KEYS",
    "ScoreContext",
    "is_score_key",
    "objective_analyses",
    "objective_keys",
    "score",
    "stored_keys",
]


class ScoreValue(NamedTuple):
    """A score and its standard error (same unit; NaN where none is defined)."""

    value: float
    se: float = math.nan


class ScoreContext(NamedTuple):
    """What an evaluation has when it computes its scores, for a :attr:`ScoreKind.compute`:
    ``recording`` (its ``data`` (n_class, n_initial_state, n_period, n_sample, n_channel), the
    first noise draw's), ``curve`` the accuracy curve read out of it (the mean over the noise
    draws where there are several) and ``settings`` the readout's settings it was read with."""

    recording: Recording
    curve: AccuracyCurve
    settings: ReadoutSettings


@dataclass(frozen=True)
class ScoreKind:
    """One score. ``key``: its stored name (the Evaluation attribute, the trial attribute and the
    evaluation JSON's key; never changes: stored studies hold it). ``short``: its name in study
    objectives and in outputs that go by short names (``lp_x_hm``). ``output``: its name in the
    optimize summary and the transfer gap (LP and HM keep their stored names there). ``label``:
    an axis label with its unit. ``unit``: ``""`` (dimensionless) or ``"bit"``. ``has_se``: a
    standard error ``<key>_se`` is recorded beside it. ``objective``: a study may maximize it.
    ``analysis``: None where every evaluation computes it, else the analysis that does
    (:data:`codesign.score.evaluate.ANALYSES`), which a study maximizing it runs. ``compute``:
    the function that computes it from the evaluation's :class:`ScoreContext`; None for a
    score of the accuracy curve (a field ``key`` of :class:`codesign.score.metrics.Scores`,
    :func:`codesign.score.metrics.score_curve`'s) or of an analysis that writes it into
    ``Evaluation.extras`` itself (the IPC's). A score with ``compute`` and an ``analysis``
    names a new analysis (:data:`SCORE_ANALYSES`): evaluations that do not ask for it keep
    their numbers and their evaluation key."""

    key: str
    short: str
    output: str
    label: str
    unit: str = ""
    has_se: bool = True
    objective: bool = True
    analysis: str | None = None
    compute: Callable[[ScoreContext], ScoreValue] | None = None


def _effective_rank(ctx: ScoreContext) -> ScoreValue:
    """The effective rank of the readout's last feature matrix (one value: no standard error)."""
    return ScoreValue(metrics.readout_effective_rank(ctx.recording.data, ctx.settings))


#: Every score, in the order outputs list them.
SCORES: tuple[ScoreKind, ...] = (
    ScoreKind("learning_performance", "lp", "learning_performance", "learning performance LP (accuracy)"),
    ScoreKind("haptic_memory", "hm", "haptic_memory", "haptic memory HM (accuracy)"),
    ScoreKind("objective", "lp_x_hm", "lp_x_hm", "LP x HM (accuracy)"),
    ScoreKind(
        "learning_probability",
        "lp_probability",
        "learning_probability",
        "learning probability (mean true-class probability)",
        objective=False,
    ),  # fmt: skip
    ScoreKind(
        "haptic_probability",
        "hm_probability",
        "haptic_probability",
        "haptic probability (mean true-class probability)",
        objective=False,
    ),  # fmt: skip
    ScoreKind(
        "learning_information_bits",
        "info_lp",
        "info_lp",
        "learning information [bits] (LP's companion)",
        "bit",
    ),
    ScoreKind(
        "haptic_information_bits", "info_hm", "info_hm", "haptic information [bits] (HM's companion)", "bit"
    ),
    ScoreKind(
        "information_objective", "info_lp_x_hm", "info_lp_x_hm", "information LP x HM (of log2 K each)"
    ),
    ScoreKind("ipc_total", "ipc", "ipc", "total IPC of the body (capacities)", has_se=False, analysis="ipc"),
    ScoreKind(
        "memory_capacity",
        "memory_capacity",
        "memory_capacity",
        "memory capacity (IPC of degree 1)",
        has_se=False,
        analysis="ipc",
    ),  # fmt: skip
    ScoreKind(
        "effective_rank",
        "effective_rank",
        "effective_rank",
        "effective rank of the readout's features (of at most min(trials, features))",
        has_se=False,
        analysis="rank",
        compute=_effective_rank,
    ),
)

_BY_SHORT: Mapping[str, ScoreKind] = {s.short: s for s in SCORES}


def stored_keys(s: ScoreKind) -> tuple[str, ...]:
    """The names ``s`` is stored under: ``(key, key_se)``, or ``(key,)`` without a standard error."""
    return (s.key, f"{s.key}_se") if s.has_se else (s.key,)


_STORED: Mapping[str, ScoreKind] = {k: s for s in SCORES for k in stored_keys(s)}


def is_score_key(name: str) -> bool:
    """Whether ``name`` is a stored name of a score of :data:`SCORES` (its key or ``_se``)."""
    return name in _STORED


def score(short: str) -> ScoreKind:
    """The score of short name ``short`` (KeyError for an unknown one)."""
    return _BY_SHORT[short]


#: Every scalar score every evaluation computes, each followed by its standard error, in the
#: order ``evaluate --json`` and a trial record list them (the scores of an analysis are its own).
SCORE_KEYS: tuple[str, ...] = tuple(k for s in SCORES if s.analysis is None for k in stored_keys(s))


def analysis_score_keys(analysis: str) -> tuple[str, ...]:
    """The stored names of the scores the analysis ``analysis`` computes (empty for one that
    computes none)."""
    return tuple(k for s in SCORES if s.analysis == analysis for k in stored_keys(s))


#: The analyses that exist only to compute a score of :data:`SCORES` through its ``compute``
#: (``"rank"``); :data:`codesign.score.evaluate.ANALYSES` lists them after its own.
SCORE_ANALYSES: tuple[str, ...] = tuple(
    dict.fromkeys(s.analysis for s in SCORES if s.analysis is not None and s.compute is not None)
)

#: Study objectives by name, each with its terms (Optuna's values, in order) by short names: the
#: paper's accuracy scores (LP x HM, LP, HM, the Pareto pair LP and HM), their information
#: companions (which do not saturate), and the body's task-independent capacity (the total IPC,
#: the memory capacity, the Pareto pair LP x HM and IPC, and the effective rank of the readout's
#: features).
OBJECTIVES: Mapping[str, tuple[str, ...]] = {
    "lp_x_hm": ("lp_x_hm",),
    "lp": ("lp",),
    "hm": ("hm",),
    "pareto": ("lp", "hm"),
    "info_lp_x_hm": ("info_lp_x_hm",),
    "info_lp": ("info_lp",),
    "info_hm": ("info_hm",),
    "info_pareto": ("info_lp", "info_hm"),
    "ipc": ("ipc",),
    "memory_capacity": ("memory_capacity",),
    "ipc_pareto": ("lp_x_hm", "ipc"),
    "effective_rank": ("effective_rank",),
}


def objective_keys(objective: str) -> tuple[str, ...]:
    """The stored keys of the terms of ``objective`` (KeyError for an unknown one)."""
    return tuple(score(term).key for term in OBJECTIVES[objective])


def objective_analyses(objective: str) -> tuple[str, ...]:
    """The analyses a study maximizing ``objective`` must run for its terms (``("ipc",)``)."""
    return tuple(dict.fromkeys(a for t in OBJECTIVES[objective] if (a := score(t).analysis) is not None))
