"""Trials to run again: one interrupted in its worker, and one whose worker has ended.

A trial interrupted by Ctrl-C or SIGTERM is queued again by its worker (:func:`retry_later`):
a WAITING trial with its parameters, its attributes and Optuna's ``failed_trial`` and
``retry_history``, as Optuna's ``RetryHeartbeatStaleTrialCallback`` queues a trial whose
heartbeat lapsed; the interrupted trial is failed without a ``fail_reason`` and uses no budget.
The retry takes the interrupted trial's place in the study's sequence
(:func:`codesign.search.adapter.sequence_index`), so one worker proposes after it what an
uninterrupted run proposes.

A worker that ended without doing so (kill -9, the out-of-memory killer, a ``--n-jobs`` worker
that its parent stopped) leaves its trial RUNNING. Optuna fails it when its heartbeat lapses
(30 s), and until then every worker proposes new points without its result. So each worker tags
the trial it runs with its process (:func:`tag`, the system attribute :data:`WORKER`: the host,
this kernel's boot and pid namespace, the pid and the process's start time), and
:func:`retry_orphans` fails and queues again, at once, every RUNNING trial whose process ran
on this machine (same boot, same pid namespace) and has ended. A trial run elsewhere, or where
``/proc`` cannot tell (not Linux), is left to the heartbeat.
"""

from __future__ import annotations

import os
import socket
import warnings
from collections.abc import Collection
from functools import cache
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from codesign.search.adapter import set_trial_system_attr
from codesign.store.storage import MAX_RETRIES

__all__ = ["tag", "retry_later", "retry_orphans"]

#: The system attribute in which a worker names its process on the trial it runs.
WORKER = "codesign:worker"


@cache
def _machine() -> str | None:
    """This kernel's boot and this process's pid namespace (a pid means one process within
    both), or None where ``/proc`` does not tell."""
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        namespace = os.stat("/proc/self/ns/pid").st_ino
    except OSError:
        return None
    return f"{boot}/{namespace}"


def _started(pid: int) -> int | None:
    """When process ``pid`` started (clock ticks since boot), None if there is none (a zombie
    counts as none)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()  # after the command name, which may hold spaces
    return None if fields[0] in ("Z", "X") else int(fields[19])


def this_process() -> dict[str, Any] | None:
    """The tag of this process: host, machine (:func:`_machine`), pid and start; None where
    ``/proc`` does not tell."""
    machine = _machine()
    started = _started(os.getpid())
    if machine is None or started is None:
        return None
    return {"host": socket.gethostname(), "machine": machine, "pid": os.getpid(), "started": started}


def tag(ostudy: optuna.Study, trial: optuna.Trial) -> None:
    """Name this process on ``trial``, which it runs (nothing where it cannot be named). The tag
    names the trial too: the copy a retry inherits with the other system attributes is not its."""
    process = this_process()
    if process is not None:
        set_trial_system_attr(ostudy, trial, WORKER, {**process, "trial": trial.number})


def _ended(t: FrozenTrial, ended: Collection[int]) -> bool:
    """Whether the process that runs RUNNING trial ``t`` is known to have ended: it ran on this
    machine and has no process of its pid and start now, or its pid is in ``ended``."""
    worker = t.system_attrs.get(WORKER)
    if not isinstance(worker, dict) or worker.get("trial") != t.number:
        return False  # not tagged (yet), or a retry's inherited tag
    if worker.get("machine") != _machine() or _machine() is None:
        return False  # another machine: its heartbeat tells
    return worker["pid"] in ended or _started(worker["pid"]) != worker["started"]


def orphans(trials: list[FrozenTrial], ended: Collection[int] = ()) -> list[FrozenTrial]:
    """The RUNNING trials of ``trials`` whose worker is known to have ended (on this machine;
    ``ended``: pids that have, e.g. this process once its loop is done)."""
    return [t for t in trials if t.state == TrialState.RUNNING and _ended(t, ended)]


def _queue_again(ostudy: optuna.Study, trial: FrozenTrial) -> None:
    """Optuna's own retry of ``trial`` (its heartbeat's, with the storage's limit of retries)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRIES)(ostudy, trial)


def retry_later(ostudy: optuna.Study, number: int) -> None:
    """Queue trial ``number`` of ``ostudy`` (an interrupted trial, still RUNNING) to run again:
    a WAITING trial with its parameters, as Optuna's ``RetryHeartbeatStaleTrialCallback`` queues
    a trial whose worker died (its user and system attributes, the grid point among them, and
    ``failed_trial``). The interrupted trial is then failed by Optuna without a ``fail_reason``:
    it uses no budget."""
    (trial,) = (t for t in ostudy.get_trials(deepcopy=False) if t.number == number)
    _queue_again(ostudy, trial)


def retry_orphans(ostudy: optuna.Study, ended: Collection[int] = ()) -> list[int]:
    """Fail every :func:`orphans` trial of ``ostudy`` (no ``fail_reason``: it uses no budget) and
    queue it again unless its worker did so before it ended; returns their numbers. Where two
    processes find the same orphan, the one whose fail is stored first queues it."""
    trials = ostudy.get_trials(deepcopy=False)
    queued = {n for t in trials for n in t.system_attrs.get("retry_history", ())}
    done = []
    for t in orphans(trials, ended):
        try:
            ostudy.tell(t.number, state=TrialState.FAIL)
        except (ValueError, optuna.exceptions.UpdateFinishedTrialError):
            continue  # finished meanwhile, or another process failed it first
        if t.number not in queued:
            _queue_again(ostudy, t)
        done.append(t.number)
    return done
