"""``codesign sweep``: run a study's full grid with Optuna's grid sampler, every point once.

The budget of a sweep is the grid's size (the product of every parameter's points), whatever
``n_trials`` the study file says; the grid sampler and the shared-budget check of
:func:`~codesign.search.optimize.run_worker` keep any point from being evaluated twice, across
reruns and parallel workers alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from codesign.exceptions import SpecError
from codesign.search.optimize import TrialProgress, optimize
from codesign.search.study import Study

__all__ = ["grid_study", "sweep"]


def grid_size(study: Study) -> int:
    """Number of grid points: the product over parameters of ``len(Parameter.grid())``."""
    return math.prod(len(p.grid()) for p in study.parameters)


def grid_study(study: Study) -> Study:
    """The study with its budget set to its grid's size.

    Raises:
      SpecError: the study's sampler is not ``grid``.
    """
    if study.sampler != "grid":
        raise SpecError(
            study.source,
            "sampler.name",
            study.sampler,
            'codesign sweep runs grid studies only: set [sampler] name = "grid" and give every '
            "parameter levels or values, or run this study with codesign optimize",
        )
    return replace(study, n_trials=grid_size(study))


def sweep(
    study: Study,
    storage_url: str | None = None,
    n_jobs: int = 1,
    progress: Callable[[TrialProgress], None] | None = None,
    counted: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Evaluate every grid point not yet evaluated; the summary of
    :func:`~codesign.search.optimize.best_summary` plus ``grid_size`` (``progress`` and
    ``counted`` as :func:`~codesign.search.optimize.optimize` takes them)."""
    gstudy = grid_study(study)
    summary = optimize(gstudy, storage_url, n_jobs, progress=progress, counted=counted)
    summary["grid_size"] = gstudy.n_trials
    return summary
