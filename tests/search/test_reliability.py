"""Reliability of ``codesign optimize`` shown on real processes: kill -9 in the middle of a study and
rerun, Ctrl-C and SIGTERM in a trial and rerun (with one job and with ``--n-jobs 2``), the same
trials after a rerun as without an interruption, a trial whose worker died elsewhere, two workers
on one SQLite storage, and a grid shared by two workers.

Every test synchronises on events it controls, never on time: a worker is signalled while a trial
is held (``CODESIGN_HOLD_DIR`` / ``CODESIGN_HOLD_FROM``: the trial writes a marker file once its
parameters are set, then waits for the signal), and everything else waits for a process to end.
:data:`DEADLINE_S` only bounds how long a broken run may hang. The heartbeat is shortened
(``CODESIGN_HEARTBEAT_S`` / ``CODESIGN_GRACE_S``) so that a trial of a worker that died elsewhere
goes stale in seconds instead of 30 s.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import optuna
import pytest
import sqlalchemy.exc
from optuna.trial import FrozenTrial, TrialState

from tests.conftest import ROOT
from tests.search.test_search import S_AND_D, TINY, write_study

HEARTBEAT = {"CODESIGN_HEARTBEAT_S": "1", "CODESIGN_GRACE_S": "3"}
GRID_3X3 = S_AND_D.replace("levels = 2", "levels = 3")
#: A failure deadline [s] for anything a test waits for; on a healthy machine nothing comes near.
DEADLINE_S = 300
HOLD = ("CODESIGN_HOLD_DIR", "CODESIGN_HOLD_FROM")


def command(path: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "codesign.app.cli", "optimize", str(path), *args]


def environment(hold: Path | None = None, hold_from: int = 0) -> dict[str, str]:
    """The heartbeat shortened, and this checkout's ``codesign`` imported (not an installed one);
    with ``hold``, every trial numbered ``hold_from`` or more is held, its marker in ``hold``."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    env = {k: v for k, v in os.environ.items() if k not in HOLD}
    env.update(HEARTBEAT, PYTHONPATH=path)
    if hold is not None:
        hold.mkdir(exist_ok=True)
        env.update(CODESIGN_HOLD_DIR=str(hold), CODESIGN_HOLD_FROM=str(hold_from))
    return env


def trials(tmp_path: Path, name: str = "s") -> list[FrozenTrial]:
    """Every trial of the study, read straight from its SQLite file ([] before it exists)."""
    url = f"sqlite:///{tmp_path / 'runs' / name / 'study.db'}"
    if not (tmp_path / "runs" / name / "study.db").exists():
        return []
    try:
        storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
    except sqlalchemy.exc.SQLAlchemyError:  # the worker is still creating the schema: read later
        return []
    try:
        return optuna.load_study(study_name=name, storage=storage).get_trials(deepcopy=False)
    except KeyError:  # the file exists, the study not yet
        return []
    finally:
        storage.remove_session()
        storage.engine.dispose()


def of(state: TrialState, ts: list[FrozenTrial]) -> list[FrozenTrial]:
    return [t for t in ts if t.state == state]


def point(t: FrozenTrial) -> tuple:
    return tuple(sorted(t.params.items()))


def sequence(ts: list[FrozenTrial]) -> list[tuple[dict, list[float] | None]]:
    """What a study found, in order: (parameters, values) of each COMPLETE trial by number."""
    return [(t.params, t.values) for t in sorted(of(TrialState.COMPLETE, ts), key=lambda t: t.number)]


@contextmanager
def _sigint_not_ignored() -> Iterator[None]:
    """While starting the worker, SIGINT handled here rather than ignored, so that the worker
    starts with it at its default (exec resets a handled signal, not an ignored one). A shell
    without job control starts a background command (``.ci/run &``) with SIGINT ignored, every
    child inherits that, and Python then leaves it ignored: the worker would never see the
    test's Ctrl-C."""
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def wait_until_held(proc: subprocess.Popen, hold: Path, n: int) -> list[int]:
    """The numbers of the trials held in ``hold`` once there are ``n``; fails if the worker ends
    first (with its stderr) or :data:`DEADLINE_S` passes."""
    deadline = time.monotonic() + DEADLINE_S
    while True:
        held = sorted(int(p.name) for p in hold.iterdir() if p.name.isdigit())
        if len(held) >= n:
            return held
        if proc.poll() is not None:
            raise AssertionError(f"worker ended before the signal: {proc.communicate()[1]}")
        if time.monotonic() > deadline:
            raise AssertionError(f"no {n} trials held within {DEADLINE_S} s")
        time.sleep(0.05)  # a poll interval: the marker, not the time, says when


def signal_in_trial(
    tmp_path: Path,
    path: Path,
    number: int,
    sig: int,
    *args: str,
    held: int = 1,
    group: bool = False,
) -> tuple[int, str, list[int]]:
    """Start a worker (``codesign optimize path *args``) that holds every trial numbered
    ``number`` or more, send it ``sig`` once ``held`` trials are held (inside a trial, its
    parameters set; with ``group``, to its whole process group, as a terminal's Ctrl-C); its exit
    status, stderr and the held trials' numbers."""
    hold = tmp_path / "held"
    with _sigint_not_ignored():
        proc = subprocess.Popen(
            command(path, *args),
            cwd=tmp_path,
            env=environment(hold, number),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=group,
        )
    try:
        numbers = wait_until_held(proc, hold, held)
        if group:
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    for marker in hold.iterdir():
        marker.unlink()
    return proc.returncode, err, numbers


def rerun(tmp_path: Path, path: Path, *args: str) -> dict:
    """The same command run again to its end (no trial held); its JSON summary."""
    result = subprocess.run(
        command(path, "--json", *args),
        cwd=tmp_path,
        env=environment(),
        capture_output=True,
        text=True,
        timeout=DEADLINE_S,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def kill_while_running(tmp_path: Path, path: Path, n_complete: int) -> list[FrozenTrial]:
    """Start a worker, SIGKILL it inside trial ``n_complete`` (the trials before it COMPLETE), and
    return the trials as the kill left them."""
    returncode, err, _ = signal_in_trial(tmp_path, path, n_complete, signal.SIGKILL)
    assert returncode == -signal.SIGKILL, err
    return trials(tmp_path)


def check_rerun_after_kill(tmp_path: Path, path: Path, budget: int, n_complete: int) -> None:
    before = kill_while_running(tmp_path, path, n_complete)
    done = {t.number: (t.params, t.values) for t in of(TrialState.COMPLETE, before)}
    (killed,) = of(TrialState.RUNNING, before)  # one worker, one trial in flight when it died
    assert killed.number == n_complete and len(done) == n_complete

    assert rerun(tmp_path, path)["trials"]["complete"] == budget  # the same command, started at once

    after = trials(tmp_path)
    by_number = {t.number: t for t in after}
    complete = of(TrialState.COMPLETE, after)
    # Nothing lost, nothing changed: the trials completed before the kill are there as they were.
    for number, (params, values) in done.items():
        assert by_number[number].state == TrialState.COMPLETE
        assert (by_number[number].params, by_number[number].values) == (params, values)
    # Exactly the budget, no point evaluated twice, and nothing left in flight.
    assert len(complete) == budget
    assert len({point(t) for t in complete}) == budget
    assert not of(TrialState.RUNNING, after) and not of(TrialState.WAITING, after)
    # The trial the kill left RUNNING was failed (its worker had ended) and retried next, with
    # its parameters.
    assert by_number[killed.number].state == TrialState.FAIL
    assert "fail_reason" not in by_number[killed.number].user_attrs
    (retry,) = [t for t in complete if t.system_attrs.get("failed_trial") == killed.number]
    assert retry.params == killed.params and retry.number == killed.number + 1


def test_kill_9_mid_study_then_rerun_continues(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 6\nseed = 1\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    check_rerun_after_kill(tmp_path, path, budget=6, n_complete=2)


def test_kill_9_in_the_last_trial_then_rerun_finishes_it(tmp_path: Path) -> None:
    # The rerun starts while the dead trial's heartbeat is still fresh and it seems to fill the
    # budget: the worker must see that the trial's process has ended and retry it (not exit).
    path = write_study(tmp_path, "n_trials = 3\nseed = 2\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    check_rerun_after_kill(tmp_path, path, budget=3, n_complete=2)


DIE_IN_A_TRIAL = """
import os, sys
from codesign.search import load_study, open_study
from codesign.search.optimize import search_space, suggest

study = load_study(sys.argv[1])
ostudy, _ = open_study(study)

def die(trial):
    for name, dist in search_space(study).items():
        suggest(trial, name, dist)
    ostudy._storage.record_heartbeat(trial._trial_id)  # as its heartbeat thread would, surely once
    os._exit(0)

ostudy.optimize(die)
"""


def test_a_trial_left_by_a_worker_elsewhere_is_retried_when_its_heartbeat_lapses(tmp_path: Path) -> None:
    # A worker that cannot be seen to have ended (another machine; here plain Optuna, which tags
    # no trial) dies inside trial 0: the rerun leaves it to its heartbeat, then retries it.
    path = write_study(tmp_path, "n_trials = 3\nseed = 6\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    died = subprocess.run(
        [sys.executable, "-c", DIE_IN_A_TRIAL, str(path)],
        cwd=tmp_path, env=environment(), capture_output=True, text=True, timeout=DEADLINE_S,
    )  # fmt: skip
    assert died.returncode == 0, died.stderr
    (dead,) = trials(tmp_path)
    assert dead.state == TrialState.RUNNING and dead.params
    assert rerun(tmp_path, path)["trials"]["complete"] == 3
    after = trials(tmp_path)
    assert len(of(TrialState.COMPLETE, after)) == 3
    assert not of(TrialState.RUNNING, after) and not of(TrialState.WAITING, after)
    assert after[0].state == TrialState.FAIL and "fail_reason" not in after[0].user_attrs
    (retry,) = [t for t in after if t.system_attrs.get("failed_trial") == 0]
    assert retry.state == TrialState.COMPLETE and retry.params == dead.params


INTERRUPTED = "the trial in flight runs again when the same command is run again"


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_trial_runs_again_with_its_parameters(tmp_path: Path, sig: int, status: int) -> None:
    # Ctrl-C (or SIGTERM) inside a trial: one line and exit 130 (143), the trial queued again with
    # its parameters; the rerun evaluates it and reaches exactly the budget.
    path = write_study(tmp_path, "n_trials = 5\nseed = 3\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    returncode, err, _ = signal_in_trial(tmp_path, path, 2, sig)
    assert returncode == status, err
    lines = [line for line in err.splitlines() if not line.startswith("[")]  # progress bars aside
    assert lines == [f"codesign: interrupted ({signal.Signals(sig).name}): {INTERRUPTED}"]
    before = trials(tmp_path)
    (interrupted,) = of(TrialState.FAIL, before)
    assert "fail_reason" not in interrupted.user_attrs
    (queued,) = of(TrialState.WAITING, before)
    assert queued.params == interrupted.params and queued.system_attrs["failed_trial"] == interrupted.number
    assert not of(TrialState.RUNNING, before)

    rerun(tmp_path, path)
    after = trials(tmp_path)
    complete = of(TrialState.COMPLETE, after)
    assert len(complete) == 5 and len({point(t) for t in complete}) == 5
    assert not of(TrialState.RUNNING, after) and not of(TrialState.WAITING, after)
    (retry,) = [t for t in complete if t.system_attrs.get("failed_trial") == interrupted.number]
    assert retry.params == interrupted.params


TPE_STUDY = "n_trials = 5\nseed = 5\n" + TINY + '[sampler]\nname = "tpe"\nn_startup_trials = 2\n' + S_AND_D


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[dict, list[float] | None]]:
    """The sequence of :data:`TPE_STUDY` run to its end without an interruption."""
    folder = tmp_path_factory.mktemp("uninterrupted")
    rerun(folder, write_study(folder, TPE_STUDY))
    return sequence(trials(folder))


# SIGTERM takes SIGINT's path (the CLI raises it as a KeyboardInterrupt): slow only.
SIGNALS = [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow), signal.SIGKILL]


@pytest.mark.parametrize("sig", SIGNALS, ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_a_resumed_study_gives_the_trials_of_an_uninterrupted_one(
    tmp_path: Path, sig: int, uninterrupted: list[tuple[dict, list[float] | None]]
) -> None:
    # One worker, the same seed: interrupted in trial 3 then run again, the study evaluates the
    # same designs in the same order, bit for bit, as a run never interrupted (TPE after two
    # random trials: later proposals depend on every earlier result and on each trial's seed).
    path = write_study(tmp_path, TPE_STUDY)
    returncode, err, held = signal_in_trial(tmp_path, path, 3, sig)
    assert held == [3] and returncode in (-signal.SIGKILL, 130, 143), err
    rerun(tmp_path, path)
    after = trials(tmp_path)
    assert after[3].state == TrialState.FAIL and after[4].system_attrs["failed_trial"] == 3
    assert sequence(after) == uninterrupted


@pytest.mark.parametrize(
    "group", [pytest.param(False, marks=pytest.mark.slow), True], ids=["parent", "process-group"]
)
def test_ctrl_c_with_two_jobs_queues_both_trials_in_flight_at_once(tmp_path: Path, group: bool) -> None:
    # SIGINT to `optimize --n-jobs 2` (to the parent alone, or to the whole process group as a
    # terminal's Ctrl-C) while both workers are inside a trial: both trials are failed and queued
    # again before it exits, none is left RUNNING for the heartbeat; the rerun reaches the budget.
    path = write_study(tmp_path, "n_trials = 6\nseed = 8\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    returncode, err, held = signal_in_trial(
        tmp_path, path, 2, signal.SIGINT, "--n-jobs", "2", held=2, group=group
    )
    assert returncode == 130, err
    assert err.splitlines()[-1] == f"codesign: interrupted (SIGINT): {INTERRUPTED}"
    before = trials(tmp_path)
    assert not of(TrialState.RUNNING, before)
    by_number = {t.number: t for t in before}
    for number in held:
        assert (
            by_number[number].state == TrialState.FAIL and "fail_reason" not in by_number[number].user_attrs
        )
        (queued,) = [t for t in before if t.system_attrs.get("failed_trial") == number]
        assert queued.state == TrialState.WAITING and queued.params == by_number[number].params

    assert rerun(tmp_path, path)["trials"]["complete"] == 6
    after = trials(tmp_path)
    assert len({point(t) for t in of(TrialState.COMPLETE, after)}) == 6
    assert not of(TrialState.RUNNING, after) and not of(TrialState.WAITING, after)


def run_two_workers(tmp_path: Path, path: Path) -> None:
    procs = [
        subprocess.Popen(command(path), cwd=tmp_path, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]  # fmt: skip
    for proc in procs:
        _, err = proc.communicate(timeout=DEADLINE_S)
        assert proc.returncode == 0, err


def test_two_workers_on_one_sqlite_storage_finish_with_exactly_the_budget(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 6\nseed = 4\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    run_two_workers(tmp_path, path)
    ts = trials(tmp_path)
    complete = of(TrialState.COMPLETE, ts)
    assert len(complete) == 6
    assert len({t.number for t in complete}) == 6
    # Both workers start from the study's seed, yet they never propose the same point.
    assert len({point(t) for t in complete}) == 6
    # Any extra trial a worker opened at the very end was pruned before it evaluated anything.
    assert {t.state for t in ts} <= {TrialState.COMPLETE, TrialState.PRUNED}
    assert all("learning_performance" not in t.user_attrs for t in of(TrialState.PRUNED, ts))


def test_grid_run_by_two_workers_evaluates_each_point_once(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 20\n" + TINY + '[sampler]\nname = "grid"\n' + GRID_3X3)
    run_two_workers(tmp_path, path)
    ts = trials(tmp_path)
    evaluated = [t for t in ts if "learning_performance" in t.user_attrs or "fail_reason" in t.user_attrs]
    assert len(of(TrialState.COMPLETE, ts)) == 9
    assert len(evaluated) == 9 and len({point(t) for t in evaluated}) == 9  # the whole 3 x 3 grid, once
    assert {t.state for t in ts} <= {TrialState.COMPLETE, TrialState.PRUNED}
