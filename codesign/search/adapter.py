"""The one place that knows more of Optuna than its public API (``optuna>=5.1,<6``).

Everything here either uses Optuna's public API in a way the rest of the package should not
repeat (:class:`SeededPerTrial`), or reaches into what Optuna keeps private because no public
call does the job (:func:`set_trial_user_attr`, :func:`grid_point`). ``tests/search/test_adapter.py``
fails loudly when an Optuna release changes what these rely on; no other module reads a private
attribute of an Optuna object (``tests/test_architecture.py``).
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import optuna
from optuna.distributions import BaseDistribution
from optuna.trial import FrozenTrial, TrialState

__all__ = [
    "SeededPerTrial",
    "trial_seed",
    "seeded_grid_sampler",
    "set_trial_user_attr",
    "set_trial_system_attr",
    "grid_point",
    "first_pruning_step",
]


def trial_seed(seed: int, number: int) -> int:
    """The seed of trial ``number`` of a study seeded ``seed`` (a 32-bit integer)."""
    return int(np.random.SeedSequence([seed, number]).generate_state(1)[0])


#: Optuna's system attribute naming the trial a retry runs again (the first of a chain), set by
#: ``RetryHeartbeatStaleTrialCallback`` (its ``retried_trial_number`` reads it).
RETRIED = "failed_trial"


def sequence_index(trials: Sequence[FrozenTrial], trial: FrozenTrial) -> int:
    """The place of ``trial`` in its study's sequence of proposals; ``trials``: the study's trials.

    It is the trial's number less the retries numbered below it, and a retry (a trial with
    :data:`RETRIED`) takes the place of the trial it runs again. Without retries it is the trial
    number. After an interrupted trial is queued again (it runs as a new trial with its
    parameters), each later trial keeps the place it has in an uninterrupted run, so a sampler
    seeded by the place proposes what that run proposes. Two trials that are not retries never
    share a place: between them lie fewer retries than trials. The place depends only on trials
    created before ``trial`` (a retry is created with its attribute), not on when it is read.
    """
    number = int(trial.system_attrs.get(RETRIED, trial.number))
    return number - sum(1 for t in trials if t.number < number and RETRIED in t.system_attrs)


class SeededPerTrial(optuna.samplers.BaseSampler):
    """A sampler whose random numbers for a trial come from (study seed, the trial's place in
    the study's sequence, :func:`sequence_index`), not from a per-process stream.

    Every worker starts from the same seed, so per-process streams would make two workers
    propose the same points (each point evaluated once per worker); one worker stays
    reproducible: the same seed gives the same trials, also after an interrupted trial was run
    again (its retry takes its place, so the trials after it keep theirs). Each trial gets a fresh
    sampler from ``make(trial_seed(seed, place))``, which is equivalent to one long-lived sampler
    for Optuna's samplers (TPE, NSGA-II, GP, random): they keep their state in the storage (GP's
    cache of kernel parameters only warm-starts its fit).

    Args:
      make: builds the inner sampler from a seed.
      seed: the study's seed.
    """

    def __init__(self, make: Callable[[int], optuna.samplers.BaseSampler], seed: int) -> None:
        self._make = make
        self._seed = seed
        self._inner: dict[int, optuna.samplers.BaseSampler] = {}
        self._lock = threading.Lock()

    def _sampler(self, study: optuna.Study, trial: FrozenTrial) -> optuna.samplers.BaseSampler:
        with self._lock:
            inner = self._inner.get(trial.number)
        if inner is None:  # read outside the lock: the storage may be slow
            place = sequence_index(study.get_trials(deepcopy=False), trial)
            inner = self._make(trial_seed(self._seed, place))
            with self._lock:
                inner = self._inner.setdefault(trial.number, inner)
        return inner

    def before_trial(self, study: optuna.Study, trial: FrozenTrial) -> None:
        self._sampler(study, trial).before_trial(study, trial)

    def infer_relative_search_space(
        self, study: optuna.Study, trial: FrozenTrial
    ) -> dict[str, BaseDistribution]:
        return self._sampler(study, trial).infer_relative_search_space(study, trial)

    def sample_relative(
        self, study: optuna.Study, trial: FrozenTrial, search_space: dict[str, BaseDistribution]
    ) -> dict[str, Any]:
        return self._sampler(study, trial).sample_relative(study, trial, search_space)

    def sample_independent(
        self, study: optuna.Study, trial: FrozenTrial, param_name: str, param_distribution: BaseDistribution
    ) -> Any:
        return self._sampler(study, trial).sample_independent(study, trial, param_name, param_distribution)

    def after_trial(
        self, study: optuna.Study, trial: FrozenTrial, state: TrialState, values: Sequence[float] | None
    ) -> None:
        sampler = self._sampler(study, trial)
        with self._lock:
            self._inner.pop(trial.number, None)
        sampler.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        """Nothing to reseed: each trial's seed is fixed by its place."""


class _PlacedGrid(optuna.samplers.GridSampler):
    """Optuna's ``GridSampler`` giving the trial at place k (:func:`sequence_index`) the k-th
    point, where Optuna's gives it to trial number k: a retry does not shift the points of the
    trials after it."""

    def before_trial(self, study: optuna.Study, trial: FrozenTrial) -> None:
        placed = copy.copy(trial)
        placed.number = sequence_index(study.get_trials(deepcopy=False), trial)  # the trial id stays
        super().before_trial(study, placed)


def seeded_grid_sampler(search_space: dict[str, list[Any]], seed: int) -> SeededPerTrial:
    """Optuna's ``GridSampler`` with the grid shuffled by the study ``seed`` (the trial at place k,
    :func:`sequence_index`, gets the k-th point of that order) and, per trial, its pick among the
    points still free (after the grid's first pass, or when workers collide) drawn from (study
    seed, place).

    The grid sampler draws both from one random state, which it seeds at construction only;
    the per-trial pick reseeds that state (``GridSampler._rng``; no public call takes a seed).
    """

    def make(choice_seed: int) -> optuna.samplers.BaseSampler:
        sampler = _PlacedGrid(search_space, seed=seed)
        sampler._rng.rng.seed(choice_seed)
        return sampler

    return SeededPerTrial(make, seed)


def set_trial_user_attr(study: optuna.Study, trial: FrozenTrial, key: str, value: Any) -> None:
    """Record a user attribute on a running trial from inside a sampler, which is handed a
    ``FrozenTrial`` (Optuna has no public call for it; its own samplers do the same)."""
    study._storage.set_trial_user_attr(trial._trial_id, key, value)


def set_trial_system_attr(
    study: optuna.Study, trial: FrozenTrial | optuna.Trial, key: str, value: Any
) -> None:
    """Record a system attribute on a running trial (Optuna's ``Trial`` has no public call for
    it since 3.0; its samplers and callbacks keep their state there, as the worker's tag does)."""
    study._storage.set_trial_system_attr(trial._trial_id, key, value)


def grid_point(trial: FrozenTrial) -> int | None:
    """The index of the grid point Optuna's ``GridSampler`` gave ``trial`` (its system
    attribute ``grid_id``), None before the sampler gave one."""
    return trial.system_attrs.get("grid_id")


def first_pruning_step(study: optuna.Study, trial: optuna.Trial) -> int:
    """The first intermediate step at which the study's pruner may stop ``trial``; 0 for any
    step. Successive halving checks from ``min_resource * reduction_factor **
    min_early_stopping_rate`` on; Hyperband hands each trial to one bracket (a successive halving
    with its own early-stopping rate, picked from a hash of the study name and trial number), so
    a trial of a higher bracket is never checked below that bracket's first rung: a
    multi-fidelity search skips the rungs below it. Optuna keeps the bracket and the rates private
    (``HyperbandPruner._get_bracket_id``, ``._pruners``, ``SuccessiveHalvingPruner._min_resource``,
    ``._reduction_factor``, ``._min_early_stopping_rate``)."""
    pruner = study.pruner
    if isinstance(pruner, optuna.pruners.HyperbandPruner):
        if not pruner._pruners:
            pruner._try_initialization(study)
        pruner = pruner._pruners[pruner._get_bracket_id(study, trial)]  # type: ignore[arg-type]
    if not isinstance(pruner, optuna.pruners.SuccessiveHalvingPruner) or pruner._min_resource is None:
        return 0
    return int(pruner._min_resource * pruner._reduction_factor**pruner._min_early_stopping_rate)
