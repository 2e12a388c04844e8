"""Where the design to build comes from: a morphology file or a trial of a stored study."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from codesign.design.spec import Morphology, load_morphology
from codesign.exceptions import SpecError

__all__ = ["load_design"]


def _study_file(ref: str) -> str:
    """A study TOML path, or ``studies/<name>.toml`` for a bare name."""
    if ref.endswith(".toml") or Path(ref).is_file():
        return ref
    candidate = Path("studies") / f"{ref}.toml"
    if candidate.is_file():
        return str(candidate)
    raise SpecError(
        ref, "--study", ref, f"expected a study TOML or the name of one in studies/ (no {candidate})"
    )


def load_design(
    spec: str | None = None,
    study: str | None = None,
    storage: str | None = None,
    trial: int | None = None,
    best: bool = False,
) -> Morphology:
    """The design of a morphology file, or of trial ``trial`` (or the best feasible trial) of a
    study on its storage (default ``sqlite:///runs/<study>/study.db``).

    Raises:
      SpecError: both or neither of spec and study, a trial that does not exist or did not
        complete, a Pareto study without ``trial``.
    """
    if (spec is None) == (study is None):
        raise SpecError(
            "<arguments>", "SPEC | --study", spec or study, "give a morphology file or --study, not both"
        )
    if spec is not None:
        if trial is not None or best:
            raise SpecError(spec, "--trial/--best", trial, "only with --study")
        return load_morphology(spec)
    from optuna.trial import TrialState

    from codesign.search.analysis import load_results
    from codesign.search.optimize import best_summary

    assert study is not None  # exactly one of spec and study is given
    path = _study_file(study)
    ostudy, s = load_results(path, storage)
    assert s is not None
    if trial is None:
        if len(s.directions) > 1:
            raise SpecError(
                path, "--best", s.objective, "a Pareto study has no single best trial; pick --trial N"
            )
        chosen = best_summary(s, ostudy)["best"]
        if chosen is None:
            raise SpecError(path, "--best", None, "the study has no complete feasible trial yet")
        trial = int(chosen["number"])
    trials = {t.number: t for t in ostudy.get_trials(deepcopy=False)}
    if trial not in trials or trials[trial].state != TrialState.COMPLETE:
        done = sorted(n for n, t in trials.items() if t.state == TrialState.COMPLETE)
        raise SpecError(path, "--trial", trial, f"expected a complete trial: {done[:20]}")
    morph = s.morphology(trials[trial].params)
    return dataclasses.replace(morph, name=f"{s.name}_trial{trial}")
