"""Trials run again (``codesign.search.retry``) and the place a retry takes in the sequence
(``codesign.search.adapter.sequence_index``): after any interruption, one worker proposes what
an uninterrupted run of the same seed proposes. In process, with a cheap objective in place of
an evaluation; ``tests/search/test_reliability.py`` shows the same on real processes and signals.
"""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Callable
from pathlib import Path

import optuna
import pytest
from optuna.trial import FrozenTrial, TrialState

from codesign.search.adapter import sequence_index
from codesign.search.optimize import make_sampler, search_space, suggest
from codesign.search.retry import WORKER, orphans, retry_later, retry_orphans, tag, this_process
from codesign.search.study import Study, load_study
from tests.conftest import S_AND_D, TINY
from tests.search.test_search import write_study

optuna.logging.set_verbosity(optuna.logging.WARNING)

SAMPLERS = {
    "random": '[sampler]\nname = "random"\n' + S_AND_D,
    "tpe": '[sampler]\nname = "tpe"\nn_startup_trials = 2\n' + S_AND_D,
    "nsga2": '[sampler]\nname = "nsga2"\npopulation_size = 2\n' + S_AND_D,
    "grid": '[sampler]\nname = "grid"\n' + S_AND_D.replace("levels = 2", "levels = 3"),
    "cmaes": '[sampler]\nname = "cmaes"\npopsize = 3\n' + S_AND_D,
}
N = 7  # trials in the sequence; the interruption is at trial 3


def load(tmp_path: Path, sampler: str) -> Study:
    return load_study(write_study(tmp_path, f"n_trials = {N}\nseed = 11\n" + TINY + SAMPLERS[sampler]))


def new_study(study: Study) -> optuna.Study:
    return optuna.create_study(sampler=make_sampler(study), directions=study.directions)


def objective(study: Study) -> Callable[[optuna.Trial], float]:
    dists = search_space(study)

    def f(trial: optuna.Trial) -> float:
        p = {name: suggest(trial, name, dist) for name, dist in dists.items()}
        return -((math.log(p["stiffness"]) - 1.0) ** 2) - math.log(p["damping"] / 0.3) ** 2

    return f


def complete(ostudy: optuna.Study) -> list[tuple[dict, float]]:
    """The sequence of results: (parameters, value) of each COMPLETE trial, by number."""
    return [(t.params, t.value) for t in ostudy.get_trials(states=(TrialState.COMPLETE,))]


def interrupt_in_objective(study: Study, ostudy: optuna.Study) -> None:
    """Ctrl-C in a trial: the worker queues it again and Optuna fails it."""
    trial = ostudy.ask()
    for name, dist in search_space(study).items():
        suggest(trial, name, dist)
    retry_later(ostudy, trial.number)
    ostudy.tell(trial, state=TrialState.FAIL)


def interrupt_before_parameters(study: Study, ostudy: optuna.Study) -> None:
    """Ctrl-C once the trial is open but before it has a parameter."""
    trial = ostudy.ask()
    retry_later(ostudy, trial.number)
    ostudy.tell(trial, state=TrialState.FAIL)


def worker_ended(study: Study, ostudy: optuna.Study) -> None:
    """kill -9 in a trial: it stays RUNNING, tagged with a process that has ended (this one, told
    so), and the next worker retries it."""
    trial = ostudy.ask()
    tag(ostudy, trial)
    for name, dist in search_space(study).items():
        suggest(trial, name, dist)
    assert retry_orphans(ostudy, ended={os.getpid()}) == [trial.number]


def heartbeat_lapsed(study: Study, ostudy: optuna.Study) -> None:
    """A worker elsewhere died in a trial: Optuna fails it and its heartbeat's callback queues it."""
    trial = ostudy.ask()
    for name, dist in search_space(study).items():
        suggest(trial, name, dist)
    (frozen,) = ostudy.get_trials(states=(TrialState.RUNNING,))
    ostudy.tell(trial, state=TrialState.FAIL)
    with pytest.warns(optuna.exceptions.ExperimentalWarning):
        optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3)(ostudy, frozen)


INTERRUPTIONS = {
    "sigint": interrupt_in_objective,
    "sigint-before-parameters": interrupt_before_parameters,
    "kill-9": worker_ended,
    "heartbeat": heartbeat_lapsed,
}


@pytest.mark.parametrize("how", list(INTERRUPTIONS))
@pytest.mark.parametrize("sampler", list(SAMPLERS))
def test_a_resumed_sequence_is_the_uninterrupted_one(tmp_path: Path, sampler: str, how: str) -> None:
    study = load(tmp_path, sampler)
    reference = new_study(study)
    reference.optimize(objective(study), n_trials=N)

    resumed = new_study(study)
    resumed.optimize(objective(study), n_trials=3)
    INTERRUPTIONS[how](study, resumed)  # trial 3, queued again as trial 4
    resumed.optimize(objective(study), n_trials=N - 3)
    (retry,) = [t for t in resumed.get_trials() if t.system_attrs.get("failed_trial") == 3]
    assert retry.number == 4 and retry.state == TrialState.COMPLETE
    assert complete(resumed) == complete(reference)


def frozen(number: int, retried: int | None = None) -> FrozenTrial:
    attrs = {} if retried is None else {"failed_trial": retried, "retry_history": [retried]}
    trial = optuna.trial.create_trial(state=TrialState.WAITING, system_attrs=attrs)
    trial.number = number
    return trial


def test_a_retry_takes_the_place_of_the_trial_it_runs_again() -> None:
    # 0, 1, 2; 3 interrupted and retried as 4; 5 killed and retried as 7 after 6 began.
    trials = [frozen(n) for n in range(4)] + [frozen(4, 3), frozen(5), frozen(6), frozen(7, 5), frozen(8)]
    places = [sequence_index(trials, t) for t in trials]
    assert places == [0, 1, 2, 3, 3, 4, 5, 4, 6]
    # The trials that are not retries never share a place.
    originals = [p for t, p in zip(trials, places, strict=True) if "failed_trial" not in t.system_attrs]
    assert len(set(originals)) == len(originals)


def test_a_trial_is_an_orphan_only_when_its_process_here_has_ended() -> None:
    ostudy = optuna.create_study()
    mine, other, inherited = ostudy.ask(), ostudy.ask(), ostudy.ask()
    tag(ostudy, mine)
    me = this_process()
    assert me is not None and me["pid"] == os.getpid()
    elsewhere = {**me, "machine": "another-boot/1", "trial": other.number}
    ostudy._storage.set_trial_system_attr(other._trial_id, WORKER, elsewhere)
    # A retry inherits its original's tag until its own worker tags it: not its own, not an orphan.
    ostudy._storage.set_trial_system_attr(inherited._trial_id, WORKER, {**me, "pid": 1, "trial": 0})
    trials = ostudy.get_trials()
    assert orphans(trials) == []  # this process runs: nothing has ended
    assert [t.number for t in orphans(trials, ended={os.getpid()})] == [mine.number]
    ended = {**me, "pid": 2**22 + 1, "trial": other.number}  # above Linux's largest pid
    ostudy._storage.set_trial_system_attr(other._trial_id, WORKER, ended)
    assert [t.number for t in orphans(ostudy.get_trials())] == [other.number]


def test_an_orphan_is_queued_once_even_if_its_worker_queued_it_before_it_ended() -> None:
    # A worker killed between queueing its interrupted trial and failing it (joblib stopping
    # --n-jobs workers): the sweep fails it and queues nothing more.
    ostudy = optuna.create_study()
    trial = ostudy.ask()
    trial.suggest_float("x", 0.0, 1.0)
    tag(ostudy, trial)
    retry_later(ostudy, trial.number)
    assert retry_orphans(ostudy, ended={os.getpid()}) == [trial.number]
    assert retry_orphans(ostudy, ended={os.getpid()}) == []
    states = [t.state for t in ostudy.get_trials()]
    assert states == [TrialState.FAIL, TrialState.WAITING]


def test_ctrl_c_between_two_trials_interrupts_the_next_one_before_its_parameters(tmp_path: Path) -> None:
    # The signal arrives while Optuna's loop reports trial 1 (in a callback): it is held, then
    # interrupts trial 2 as soon as it opens. Trial 2 is queued again without parameters and
    # nothing is left RUNNING; the rerun draws trial 2's point in its place, as an uninterrupted
    # run does.
    from codesign.search.optimize import run_worker

    body = "n_trials = 3\nseed = 9\n" + TINY + SAMPLERS["random"]
    (tmp_path / "a").mkdir()
    reference = load_study(write_study(tmp_path / "a", body))
    run_worker(reference, f"sqlite:///{tmp_path / 'a' / 'study.db'}")
    expected = complete(optuna.load_study(study_name="s", storage=f"sqlite:///{tmp_path / 'a' / 'study.db'}"))

    (tmp_path / "b").mkdir()
    study = load_study(write_study(tmp_path / "b", body))
    url = f"sqlite:///{tmp_path / 'b' / 'study.db'}"

    def ctrl_c_after_trial_1(s: optuna.Study, t: FrozenTrial) -> None:
        if t.number == 1:
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        run_worker(study, url, callbacks=(ctrl_c_after_trial_1,))
    ts = optuna.load_study(study_name="s", storage=url).get_trials()
    assert [t.state for t in ts] == [TrialState.COMPLETE] * 2 + [TrialState.FAIL, TrialState.WAITING]
    assert ts[2].params == {} == ts[3].params and ts[3].system_attrs["failed_trial"] == 2
    run_worker(study, url)
    assert complete(optuna.load_study(study_name="s", storage=url)) == expected
