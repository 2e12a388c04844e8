"""Reliability of ``codesign optimize`` shown on real processes: kill -9 in the middle of a study and
rerun, Ctrl-C and SIGTERM in a trial and rerun, two workers on one SQLite storage, and a grid
shared by two workers.

The heartbeat is shortened through ``CODESIGN_HEARTBEAT_S`` / ``CODESIGN_GRACE_S`` so that a
killed worker's trial goes stale in seconds instead of 30 s.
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
from datetime import datetime
from pathlib import Path

import optuna
import pytest
import sqlalchemy.exc
from optuna.trial import FrozenTrial, TrialState

from tests.conftest import ROOT
from tests.test_search import S_AND_D, TINY, write_study

HEARTBEAT = {"CODESIGN_HEARTBEAT_S": "1", "CODESIGN_GRACE_S": "3"}
GRID_3X3 = S_AND_D.replace("levels = 2", "levels = 3")


def command(path: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "codesign.app.cli", "optimize", str(path), *args]


def environment() -> dict[str, str]:
    """The heartbeat shortened, and this checkout's ``codesign`` imported (not an installed one)."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, **HEARTBEAT, "PYTHONPATH": path}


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


def kill_while_running(tmp_path: Path, path: Path, n_complete: int) -> list[FrozenTrial]:
    """Start a worker, SIGKILL it as soon as ``n_complete`` trials are COMPLETE and the next one has
    just started (so it dies inside a trial), and return the trials as the kill left them."""
    returncode, _ = signal_while_running(tmp_path, path, n_complete, signal.SIGKILL)
    assert returncode == -signal.SIGKILL
    return trials(tmp_path)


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


def signal_while_running(tmp_path: Path, path: Path, n_complete: int, sig: int) -> tuple[int, str]:
    """Start a worker, send it ``sig`` as soon as ``n_complete`` trials are COMPLETE and the next one
    has just started (so it arrives inside a trial); its exit status and stderr."""
    with _sigint_not_ignored():
        proc = subprocess.Popen(
            command(path), cwd=tmp_path, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert proc.poll() is None, f"worker ended before the signal: {proc.stderr.read().decode()}"
            ts = trials(tmp_path)
            fresh = [
                t
                for t in of(TrialState.RUNNING, ts)
                if (datetime.now() - t.datetime_start).total_seconds() < 0.4
            ]
            if len(of(TrialState.COMPLETE, ts)) >= n_complete and fresh:
                break
            time.sleep(0.05)
        else:
            raise AssertionError("the worker never reached the point to signal it")
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stderr.close()
    return proc.returncode, err.decode()


def check_rerun_after_kill(tmp_path: Path, path: Path, budget: int, n_complete: int) -> None:
    before = kill_while_running(tmp_path, path, n_complete)
    done = {t.number: (t.params, t.values) for t in of(TrialState.COMPLETE, before)}
    (killed,) = of(TrialState.RUNNING, before)  # one worker, one trial in flight when it died
    assert len(done) >= n_complete

    rerun = subprocess.run(
        command(path, "--json"), cwd=tmp_path, env=environment(), capture_output=True, text=True, timeout=180
    )  # the same command, started at once
    assert rerun.returncode == 0, rerun.stderr
    assert json.loads(rerun.stdout)["trials"]["complete"] == budget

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
    # The trial the kill left RUNNING was failed by the heartbeat and retried with its parameters.
    assert by_number[killed.number].state == TrialState.FAIL
    assert "fail_reason" not in by_number[killed.number].user_attrs
    (retry,) = [t for t in complete if t.system_attrs.get("failed_trial") == killed.number]
    # The kill can land between two suggestions: the retry keeps every parameter the killed trial had.
    assert killed.params.items() <= retry.params.items() and retry.number > killed.number


def test_kill_9_mid_study_then_rerun_continues(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 6\nseed = 1\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    check_rerun_after_kill(tmp_path, path, budget=6, n_complete=2)


def test_kill_9_in_the_last_trial_then_rerun_finishes_it(tmp_path: Path) -> None:
    # The rerun starts while the dead trial's heartbeat is still fresh and it seems to fill the
    # budget: the worker must wait for its heartbeat to lapse, then retry it (not exit at once).
    path = write_study(tmp_path, "n_trials = 3\nseed = 2\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    check_rerun_after_kill(tmp_path, path, budget=3, n_complete=2)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_trial_runs_again_with_its_parameters(tmp_path: Path, sig: int, status: int) -> None:
    # Ctrl-C (or SIGTERM) inside a trial: one line and exit 130 (143), the trial queued again with
    # its parameters; the rerun evaluates it and reaches exactly the budget.
    path = write_study(tmp_path, "n_trials = 5\nseed = 3\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    returncode, err = signal_while_running(tmp_path, path, 2, sig)
    assert returncode == status, err
    lines = [line for line in err.splitlines() if not line.startswith("[")]  # progress bars aside
    assert lines == [
        f"codesign: interrupted ({signal.Signals(sig).name}): "
        "the trial in flight runs again when the same command is run again"
    ]
    before = trials(tmp_path)
    (interrupted,) = of(TrialState.FAIL, before)
    assert "fail_reason" not in interrupted.user_attrs
    (queued,) = of(TrialState.WAITING, before)
    assert queued.params == interrupted.params and queued.system_attrs["failed_trial"] == interrupted.number
    assert not of(TrialState.RUNNING, before)

    rerun = subprocess.run(
        command(path, "--json"), cwd=tmp_path, env=environment(), capture_output=True, text=True, timeout=180
    )
    assert rerun.returncode == 0, rerun.stderr
    after = trials(tmp_path)
    complete = of(TrialState.COMPLETE, after)
    assert len(complete) == 5 and len({point(t) for t in complete}) == 5
    assert not of(TrialState.RUNNING, after) and not of(TrialState.WAITING, after)
    (retry,) = [t for t in complete if t.system_attrs.get("failed_trial") == interrupted.number]
    assert retry.params == interrupted.params


def run_two_workers(tmp_path: Path, path: Path) -> None:
    procs = [
        subprocess.Popen(command(path), cwd=tmp_path, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]  # fmt: skip
    for proc in procs:
        _, err = proc.communicate(timeout=180)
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
