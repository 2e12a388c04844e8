"""The scores a design gets, declared once: what each is called where, its unit and whether it has
a standard error; and the study objectives made of them.

Every layer above reads its names from here: the evaluation's scalar keys (:data:`SCORE_KEYS`,
the ``evaluate --json`` and trial-record order), the study objectives and the trial attribute of
each term (:mod:`codesign.search.study`), axis labels (:mod:`codesign.search.analysis`), the
summary's and the transfer gap's names. A score is computed where its physics or statistics live
(:mod:`codesign.score.metrics` for the readout's, :mod:`codesign.score.capacity` for the IPC's)
and stored as the :class:`codesign.score.evaluate.Evaluation` attribute and trial attribute
``key``; tests check that every entry here has those attributes (and ``key_se`` where
``has_se``), so adding a score is: compute it, declare its fields, add it here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "OBJECTIVES",
    "SCORES",
    "SCORE_KEYS",
    "ScoreKind",
    "objective_analyses",
    "objective_keys",
    "score",
]


@dataclass(frozen=True)
class ScoreKind:
    """One score. ``key``: its stored name (the Evaluation attribute, the trial attribute and the
    evaluation JSON's key; never changes: stored studies hold it). ``short``: its name in study
    objectives and in outputs that go by short names (``lp_x_hm``). ``output``: its name in the
    optimize summary and the transfer gap (LP and HM keep their stored names there). ``label``:
    an axis label with its unit. ``unit``: ``""`` (dimensionless) or ``"bit"``. ``has_se``: a
    standard error ``<key>_se`` is recorded beside it. ``objective``: a study may maximize it.
    ``analysis``: None where every evaluation computes it, else the analysis that does
    (:data:`codesign.score.evaluate.ANALYSES`), which a study maximizing it runs."""

    key: str
    short: str
    output: str
    label: str
    unit: str = ""
    has_se: bool = True
    objective: bool = True
    analysis: str | None = None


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
)

_BY_SHORT: Mapping[str, ScoreKind] = {s.short: s for s in SCORES}


def score(short: str) -> ScoreKind:
    """The score of short name ``short`` (KeyError for an unknown one)."""
    return _BY_SHORT[short]


#: Every scalar score every evaluation computes, each followed by its standard error, in the
#: order ``evaluate --json`` and a trial record list them (the scores of an analysis are its own).
SCORE_KEYS: tuple[str, ...] = tuple(
    k for s in SCORES if s.analysis is None for k in ((s.key, f"{s.key}_se") if s.has_se else (s.key,))
)

#: Study objectives by name, each with its terms (Optuna's values, in order) by short names: the
#: paper's accuracy scores (LP x HM, LP, HM, the Pareto pair LP and HM), their information
#: companions (which do not saturate), and the body's task-independent capacity (the total IPC,
#: the memory capacity, and the Pareto pair LP x HM and IPC).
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
}


def objective_keys(objective: str) -> tuple[str, ...]:
    """The stored keys of the terms of ``objective`` (KeyError for an unknown one)."""
    return tuple(score(term).key for term in OBJECTIVES[objective])


def objective_analyses(objective: str) -> tuple[str, ...]:
    """The analyses a study maximizing ``objective`` must run for its terms (``("ipc",)``)."""
    return tuple(dict.fromkeys(a for t in OBJECTIVES[objective] if (a := score(t).analysis) is not None))
