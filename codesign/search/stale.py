"""Stored trials this code would not give: the check behind every resumed or read study.

Every evaluated trial records its :func:`codesign.score.evaluate.evaluation_key` (the resolved
design, the fidelity, the analyses, the MuJoCo and NumPy versions and
:data:`~codesign.score.evaluate.EVALUATION_VERSION`). Recomputing it from the trial's parameters
with the study file and the code of now (no simulation: the design is built from the parameters,
under a millisecond a trial) tells whether a stored result is still what this code gives: a
changed default (``acquisition.substeps``), a changed study file, a raised
:data:`~codesign.score.evaluate.EVALUATION_VERSION` or another MuJoCo or NumPy make the keys
differ (a code change that leaves the version as it was does not: that is what it is for). A
trial stored before keys existed records none, and is not known to match either.

Such trials are kept (nothing finished is lost) and still count toward the budget: a resumed
grid evaluates no point again, and the key reuse of :mod:`codesign.search.optimize` never reuses
them (their key differs, or they have none). :func:`warn_stale` says so in one warning line, and
the commands that publish stored numbers carry the count (``stale_trials``) in their JSON; to
evaluate again, the user runs the study on a new storage. (Not Optuna's "stale" trials, whose
worker's heartbeat lapsed: those are failed and retried by :func:`codesign.search.optimize.run_worker`.)
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import NamedTuple

from optuna.trial import FrozenTrial, TrialState

from codesign.design.spec import Morphology
from codesign.exceptions import CodesignError
from codesign.score.evaluate import evaluation_key
from codesign.search.study import Study
from codesign.store.record import EVALUATION_KEY, fail_reason, pruned_at_rung

__all__ = ["StaleReport", "study_evaluation_key", "warn_stale"]

log = logging.getLogger(__name__)


def study_evaluation_key(study: Study, morph: Morphology) -> str:
    """The evaluation key a trial of ``study`` records for its design ``morph``: the design at
    the study's fidelity with its analyses and IPC settings (the fidelity's ``n_jobs``, which a
    worker sets, is no part of the key). The one derivation :func:`codesign.search.optimize` writes and
    :func:`stale_trials` checks."""
    return evaluation_key(morph, study.fidelity, study.analyses, study.ipc)


class StaleReport(NamedTuple):
    """What :func:`stale_trials` found among a study's stored results: ``checked`` results (COMPLETE
    trials, failures with a reason, trials pruned at a rung), the numbers of those whose stored
    key differs from the one their parameters give now (``other_key``; a design that no longer
    builds too) and of those without a key (``no_key``: stored before keys existed)."""

    checked: int
    other_key: tuple[int, ...]
    no_key: tuple[int, ...]

    @property
    def n_stale(self) -> int:
        """Results not known to be what this code gives: another key or none."""
        return len(self.other_key) + len(self.no_key)

    def message(self, where: str, name: str, url: str, *, resuming: bool) -> str:
        """The one warning line: ``where`` the study file, ``name`` the study, ``url`` its storage
        (passwords masked); ``resuming`` for ``optimize``/``sweep`` (they count toward the budget)
        else for a reader (its numbers are shown as stored)."""
        why = []
        if self.other_key:
            why.append(
                f"{len(self.other_key)} were evaluated under another evaluation (e.g. another default, "
                "study file, evaluation version, MuJoCo or NumPy)"
            )
        if self.no_key:
            why.append(f"{len(self.no_key)} record no evaluation key (stored before keys existed)")
        kept = "their numbers are shown as stored"
        if resuming:
            kept = "they are kept and count toward the budget"
        return (
            f"{where}: {self.n_stale} of {self.checked} stored trials of study {name!r} ({url}) are "
            f"not known to match what this code gives for their parameters: {'; '.join(why)}; {kept}; "
            "to evaluate them again, run the study on a new storage (--storage ...)"
        )


def _is_result(t: FrozenTrial) -> bool:
    """A trial that holds a result and uses budget: COMPLETE, a failure with its reason (a
    divergence, an unbuildable design) or stopped by the pruner at a rung."""
    if t.state == TrialState.COMPLETE:
        return True
    if t.state == TrialState.FAIL:
        return fail_reason(t) is not None
    return t.state == TrialState.PRUNED and pruned_at_rung(t) is not None


def stale_trials(study: Study, trials: Iterable[FrozenTrial]) -> StaleReport:
    """Which stored results of ``trials`` (``ostudy.get_trials(deepcopy=False)``; others are
    skipped) this code and ``study`` (its study file now) would not give: each result's
    evaluation key recomputed from its parameters (:func:`study_evaluation_key`; no simulation)
    against the one it recorded. A result whose parameters no longer make a design (a parameter
    renamed, a value the spec no longer accepts) counts as another key, unless it is a failure
    stored without a key (an unbuildable design, unbuildable still); a failure without a key whose
    design builds now counts as without a key."""
    checked, other, missing = 0, [], []
    for t in trials:
        if not _is_result(t):
            continue
        checked += 1
        stored = t.user_attrs.get(EVALUATION_KEY)
        try:
            key: str | None = study_evaluation_key(study, study.morphology(t.params))
        except (CodesignError, KeyError):
            key = None
        if stored is None:
            if key is not None or t.state != TrialState.FAIL:
                missing.append(t.number)
        elif key != stored:
            other.append(t.number)
    return StaleReport(checked, tuple(other), tuple(missing))


def warn_stale(
    study: Study, trials: Iterable[FrozenTrial], url: str, *, resuming: bool, name: str | None = None
) -> StaleReport:
    """:func:`stale_trials` of ``trials`` and, where any is stale, its one warning line
    (:meth:`StaleReport.message`) on this module's logger; ``url`` the storage as it may be shown
    (:func:`codesign.store.storage.redact_url`), ``name`` the stored study's name (default the
    study's)."""
    report = stale_trials(study, trials)
    if report.n_stale:
        log.warning(report.message(study.source, name or study.name, url, resuming=resuming))
    return report
