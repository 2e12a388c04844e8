"""The Optuna adapter: what it relies on in Optuna fails here, loudly, when a release changes it.

``codesign.search.adapter`` is the one module that reads Optuna's private attributes; the
samplers are told the constraints through the public ``Trial.set_constraint`` only. Each test
names the internal it guards.
"""

from __future__ import annotations

import warnings

import numpy as np
import optuna
import pytest
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState

from codesign.search.adapter import (
    RETRIED,
    SeededPerTrial,
    grid_point,
    seeded_grid_sampler,
    sequence_index,
    set_trial_system_attr,
    set_trial_user_attr,
    trial_seed,
)

optuna.logging.set_verbosity(optuna.logging.WARNING)
X = FloatDistribution(0.0, 1.0)


def test_optuna_major_version_is_the_pinned_one() -> None:
    # pyproject.toml pins optuna>=5.1,<6: the adapter was checked against Optuna 5.
    assert int(optuna.__version__.split(".")[0]) == 5, optuna.__version__


def test_a_sampler_can_record_a_user_attribute_on_the_running_trial() -> None:
    """Study._storage and FrozenTrial._trial_id (used by the CMA-ES sampler's tag)."""
    study = optuna.create_study()
    trial = study.ask()
    frozen = study.get_trials(deepcopy=False)[0]
    assert frozen.state == TrialState.RUNNING
    set_trial_user_attr(study, frozen, "cma", [0, 1, 2])
    assert study.get_trials()[0].user_attrs == {"cma": [0, 1, 2]}
    study.tell(trial, 1.0)


def test_a_worker_can_record_a_system_attribute_on_the_running_trial() -> None:
    """Study._storage and Trial._trial_id (the worker's tag, codesign.search.retry)."""
    study = optuna.create_study()
    trial = study.ask()
    set_trial_system_attr(study, trial, "codesign:worker", {"pid": 1})
    assert study.get_trials()[0].system_attrs == {"codesign:worker": {"pid": 1}}
    study.tell(trial, 1.0)


def test_optunas_retry_names_the_trial_it_runs_again_in_failed_trial() -> None:
    """RetryHeartbeatStaleTrialCallback's retry carries ``failed_trial`` (the first trial of a
    chain of retries), which sequence_index reads."""
    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # pytest resets it after
    study = optuna.create_study()
    retry = optuna.storages.RetryHeartbeatStaleTrialCallback()
    first = study.ask()
    first.suggest_float("x", 0.0, 1.0)
    retry(study, study.get_trials()[0])
    study.tell(first, state=TrialState.FAIL)
    second = study.ask()  # the retry of trial 0, itself retried
    retry(study, study.get_trials()[1])
    study.tell(second, state=TrialState.FAIL)
    ts = study.get_trials()
    assert [t.system_attrs.get(RETRIED) for t in ts] == [None, 0, 0]
    assert optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number(ts[2]) == 0
    assert [sequence_index(ts, t) for t in ts] == [0, 0, 0]


def test_grid_point_reads_the_grid_samplers_system_attribute() -> None:
    """GridSampler keeps each trial's point as the system attribute ``grid_id``."""
    study = optuna.create_study(sampler=optuna.samplers.GridSampler({"x": [0.0, 0.5, 1.0]}, seed=0))
    study.optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=3)
    points = [grid_point(t) for t in study.trials]
    assert sorted(points) == [0, 1, 2]
    assert grid_point(optuna.trial.create_trial(params={}, distributions={}, value=0.0)) is None


def test_grid_sampler_keeps_the_seeds_order_and_picks_free_points_per_trial() -> None:
    """GridSampler holds its random state as ``_rng.rng`` (a RandomState); the adapter reseeds
    it per trial. Trial k gets the k-th point of the study seed's shuffle; points left free (here
    by three enqueued trials) are picked by (seed, trial number): the same on a rerun."""
    assert isinstance(optuna.samplers.GridSampler({"x": [0.0]})._rng.rng, np.random.RandomState)
    space = {"x": [0.0, 0.25, 0.5, 0.75, 1.0]}
    plain = optuna.create_study(sampler=optuna.samplers.GridSampler(space, seed=3))
    plain.optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=5)
    ours = optuna.create_study(sampler=seeded_grid_sampler(space, 3))
    ours.optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=5)
    assert [t.params["x"] for t in ours.trials] == [t.params["x"] for t in plain.trials]

    def run() -> list[float]:
        study = optuna.create_study(sampler=seeded_grid_sampler(space, 3))
        for x in (0.1, 0.2, 0.3):
            study.enqueue_trial({"x": x})
        study.optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=8)
        return [t.params["x"] for t in study.trials]

    first = run()
    assert sorted(first[3:]) == space["x"] and first == run()


def test_trial_seed_depends_on_seed_and_number() -> None:
    assert trial_seed(0, 0) == trial_seed(0, 0)
    assert len({trial_seed(s, n) for s in range(3) for n in range(3)}) == 9
    assert 0 <= trial_seed(7, 11) < 2**32


def _run(make, seed: int, n: int = 8) -> list[float]:
    study = optuna.create_study(sampler=SeededPerTrial(make, seed))
    study.optimize(lambda t: (t.suggest_float("x", 0.0, 1.0) - 0.3) ** 2, n_trials=n)
    return [t.params["x"] for t in study.trials]


SAMPLERS = {
    "random": lambda s: optuna.samplers.RandomSampler(seed=s),
    "tpe": lambda s: optuna.samplers.TPESampler(seed=s, n_startup_trials=3),
    "nsga2": lambda s: optuna.samplers.NSGAIISampler(seed=s, population_size=2),
}


@pytest.mark.parametrize("name", list(SAMPLERS))
def test_same_seed_same_trials_other_seed_other_trials(name: str) -> None:
    make = SAMPLERS[name]
    assert _run(make, 1) == _run(make, 1)
    assert _run(make, 1) != _run(make, 2)


def test_gp_sampler_is_seeded_per_trial_too() -> None:
    pytest.importorskip("torch")
    make = lambda s: optuna.samplers.GPSampler(seed=s, n_startup_trials=2)  # noqa: E731
    assert _run(make, 3, n=4) == _run(make, 3, n=4)


def test_two_workers_on_one_storage_do_not_propose_the_same_point() -> None:
    """Two processes start from the same seed: a per-process stream gives both the same first
    point; seeding by trial number does not."""
    storage = optuna.storages.InMemoryStorage()
    make = SAMPLERS["random"]

    def first_points(name: str, sampler_a, sampler_b) -> tuple[float, float]:
        a = optuna.create_study(study_name=name, storage=storage, sampler=sampler_a)
        b = optuna.load_study(study_name=name, storage=storage, sampler=sampler_b)
        ta, tb = a.ask({"x": X}), b.ask({"x": X})
        return ta.params["x"], tb.params["x"]

    same = first_points("per process", make(0), make(0))
    assert same[0] == same[1]  # what per-process seeding did
    xa, xb = first_points("per trial", SeededPerTrial(make, 0), SeededPerTrial(make, 0))
    assert xa != xb


def test_samplers_read_constraints_set_through_the_trial() -> None:
    """TPE, NSGA-II and GP read the violations a trial set with ``Trial.set_constraint`` (no
    ``constraints_func``): ``FrozenTrial.constraints`` and the helpers each sampler uses."""
    from optuna.samplers._gp.sampler import _get_constraint_vals_and_feasibility
    from optuna.samplers._tpe.sampler import _get_infeasible_trial_score
    from optuna.samplers.nsgaii._constraints_evaluation import _constrained_dominates

    study = optuna.create_study()
    for x, violation in ((0.1, 0.5), (0.2, -1.0)):
        trial = study.ask({"x": X})
        trial.set_constraint("0", violation)
        study.tell(trial, x)
    bad, good = study.get_trials()
    assert bad.constraints == {"0": 0.5} and good.constraints == {"0": -1.0}
    assert _get_infeasible_trial_score(bad) == 0.5 and _get_infeasible_trial_score(good) == 0.0
    assert _constrained_dominates(good, bad, study.directions)
    vals, feasible = _get_constraint_vals_and_feasibility([bad, good])
    assert vals.tolist() == [[0.5], [-1.0]] and feasible.tolist() == [False, True]
