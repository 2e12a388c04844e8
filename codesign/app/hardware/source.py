"""Where the design to build comes from: a morphology file or a trial of a stored study."""

from __future__ import annotations

import dataclasses
from typing import Any

from codesign.design.changes import with_changes
from codesign.design.spec import Morphology, load_morphology
from codesign.exceptions import SpecError

__all__ = ["load_design", "load_part_build"]


def load_design(
    spec: str | None = None,
    study: str | None = None,
    storage: str | None = None,
    trial: int | None = None,
    best: bool = False,
) -> Morphology:
    """The design of a morphology file, or of trial ``trial`` (or the best feasible trial) of a
    study on its storage (default ``sqlite:///runs/<study>/study.db``); ``study`` is a study TOML
    or a study name, found as by every command (:func:`codesign.search.analysis.resolve_study`).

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
    assert study is not None  # exactly one of spec and study is given
    s, params, trial = _chosen_trial(study, storage, trial, best)
    morph: Morphology = s.morphology(params)
    # Renamed through with_changes, so that the name lives in the spec too: a later change (a
    # fidelity applied) parses the spec again and would bring the base's name back.
    return with_changes(morph, {"name": f"{s.name}_trial{trial}"})


def load_part_build(
    spec: str | None = None,
    study: str | None = None,
    storage: str | None = None,
    trial: int | None = None,
    best: bool = False,
) -> Any:
    """The :class:`codesign.parts.mapping.Build` of a trial of a study in part space (the parts
    it chose, the brakes' equivalent damping at the motion measured on its as-built design), or
    None for a morphology file or a study in spec space (whose design is mapped to parts).

    Raises:
      SpecError: as :func:`load_design`.
    """
    if spec is not None or study is None:
        return None
    s, params, number = _chosen_trial(study, storage, trial, best)
    if s.space != "parts":
        return None
    from codesign.parts.mapping import measure_motion

    build = s.build(params, measure_motion(s.morphology(params)))
    return dataclasses.replace(
        build, morphology=with_changes(build.morphology, {"name": f"{s.name}_trial{number}"})
    )


def _chosen_trial(
    study: str, storage: str | None, trial: int | None, best: bool
) -> tuple[Any, dict[str, Any], int]:
    """The study, the parameters and the number of trial ``trial`` (or the best feasible one)."""
    from optuna.trial import TrialState

    from codesign.search.analysis import load_results
    from codesign.search.optimize import best_summary

    ostudy, s = load_results(study, storage)  # the rule of every command (resolve_study)
    if s is None:
        raise SpecError(
            study, "--study", study,
            "a trial's design is rebuilt from its study file: give the study TOML (none named "
            f"{study!r} under studies/, and the stored study records none that exists)",
        )  # fmt: skip
    path = s.source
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
    return s, dict(trials[trial].params), trial
