"""``codesign optimize``: run a study to its trial budget on any Optuna storage.

Every evaluation is an Optuna trial: parameters, then LP, HM, objective, ESP index,
silhouette max, timings and the fidelity as user attributes, the MJCF and the metrics JSON as
artifacts (a file-system artifact store beside the SQLite file). A diverging simulation is a
FAIL trial with its reason, and the study goes on. The budget is a total: a finished study
evaluates nothing more, an interrupted one only what is missing. A trial interrupted by Ctrl-C
(or SIGTERM through the CLI) is queued again with its parameters (:func:`retry_later`), by its
worker or, with ``--n-jobs``, by the parent that stopped its workers; a trial left RUNNING by a
killed worker is failed and retried at once by the next worker on the same machine, elsewhere
when its heartbeat lapses (:mod:`codesign.search.retry`). A retry takes the place of the trial it
runs again, so one worker proposes the same trials for the same seed whether or not it was
interrupted (:func:`codesign.search.adapter.sequence_index`). A trial whose
design, fidelity, seeds and analyses (its :func:`codesign.score.evaluate.evaluation_key`) were
already evaluated in the study, by a COMPLETE trial (a grid replayed, a restart, CMA-ES
resampling a point, another worker), reuses that result and records ``reused_trial``. Stored
results whose key differs from the one their parameters give now (another default, study file
or code version; or no key at all) are kept and count toward the budget, are never reused, and
are named in one warning line when the study is resumed (:mod:`codesign.search.stale`). Several
``codesign optimize`` processes (on one machine with ``--n-jobs``, or on many machines through one
PostgreSQL URL) share a study.

The storage, its heartbeat (every 10 s, a silent trial failed after 30 s; the variables
``CODESIGN_HEARTBEAT_S`` and ``CODESIGN_GRACE_S`` override both) and the artifact store are
:mod:`codesign.store.storage`'s; what a trial records is :class:`codesign.store.record.TrialRecord`.

For tests of interruptions, ``CODESIGN_HOLD_DIR`` and ``CODESIGN_HOLD_FROM`` (a trial number)
hold every trial numbered at least that once its parameters are set: it writes the file
``<dir>/<number>`` and waits there until a signal ends the wait (:func:`_hold`), so that a test
signals a worker known to be inside a trial instead of guessing when it is.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import optuna
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.trial import FrozenTrial, TrialState

from codesign.exceptions import CodesignError
from codesign.score.evaluate import evaluate
from codesign.score.registry import score
from codesign.search.adapter import SeededPerTrial, first_pruning_step, grid_point, seeded_grid_sampler
from codesign.search.cmaes import PycmaSampler, distributions
from codesign.search.retry import retry_later, retry_orphans, tag
from codesign.search.stale import study_evaluation_key, warn_stale
from codesign.search.study import HARDWARE_METRICS, OBJECTIVE_KEYS, OBJECTIVE_TERMS, Study
from codesign.serialize import json_ready
from codesign.store.record import (
    ESP_INDEX,
    EVALUATION_KEY,
    HARDWARE_PAD_STRAIN,
    HM,
    LP,
    PAD_STRAIN,
    SILHOUETTE_MAX,
    STUDY_FILE_ATTR,
    TrialRecord,
    fail_reason,
    pruned_at_rung,
)
from codesign.store.storage import (
    artifact_store,
    default_url,
    grace_s,
    heartbeat_s,
    open_storage,
    read_storage,
    redact_url,
)

__all__ = [
    "open_study",
    "run_worker",
    "optimize",
    "best_summary",
    "summary_scores",
    "TrialProgress",
    "search_space",
    "make_sampler",
    "suggest",
]


def _default_storage(study: Study) -> str:
    """``sqlite:///runs/<name>/study.db``, its folder made."""
    return default_url(study.name, create=True)


def search_space(study: Study) -> dict[str, BaseDistribution]:
    """The Optuna distribution of every parameter of the study, in the study's order."""
    out: dict[str, BaseDistribution] = {}
    numeric = [p for p in study.parameters if p.kind != "categorical"]
    out.update(distributions(numeric))
    for p in study.parameters:
        if p.kind == "categorical":
            out[p.name] = CategoricalDistribution(list(p.choices))
    return {p.name: out[p.name] for p in study.parameters}


def make_sampler(study: Study) -> optuna.samplers.BaseSampler:
    """The study's sampler with its options. Each trial draws its random numbers from (study
    seed, its place in the sequence: its number less the retries before it)
    (:class:`~codesign.search.adapter.SeededPerTrial`), so workers sharing a study do not propose
    the same points and one worker is reproducible, interrupted or not. The grid sampler keeps
    the study seed's order of the grid (the trial at place k gets its k-th point) and picks a free
    point by (study seed, place); CMA-ES replays its run from the storage with the study seed
    (a retry keeps the interrupted trial's slot of its generation)."""
    o, seed = dict(study.sampler_options), study.seed
    if study.sampler == "grid":
        return seeded_grid_sampler({p.name: p.grid() for p in study.parameters}, seed)
    if study.sampler == "cmaes":
        return PycmaSampler(study.parameters, seed=seed, **o)
    samplers: dict[str, Callable[[int], optuna.samplers.BaseSampler]] = {
        "tpe": lambda s: optuna.samplers.TPESampler(seed=s, **o),
        "nsga2": lambda s: optuna.samplers.NSGAIISampler(seed=s, **o),
        "gp": lambda s: optuna.samplers.GPSampler(seed=s, **o),
        "random": lambda s: optuna.samplers.RandomSampler(seed=s),
    }
    return SeededPerTrial(samplers[study.sampler], seed)


def _make_pruner(study: Study) -> optuna.pruners.BasePruner:
    """Optuna's pruner of the study's ``[pruner]`` (:class:`codesign.search.study.Pruner`) on its
    rung steps (1, eta, eta^2, ...): successive halving from resource 1 with the study's reduction
    factor, Hyperband from 1 to the top rung's step, or the median rule; ``NopPruner`` without one."""
    p = study.pruner
    if p is None:
        return optuna.pruners.NopPruner()
    options: dict[str, Any] = dict(p.options)
    if p.name == "successive_halving":
        return optuna.pruners.SuccessiveHalvingPruner(
            min_resource=1, reduction_factor=p.reduction_factor, **options
        )
    if p.name == "hyperband":
        return optuna.pruners.HyperbandPruner(
            min_resource=1, max_resource=p.steps[-1], reduction_factor=p.reduction_factor, **options
        )
    return optuna.pruners.MedianPruner(**options)


def open_study(
    study: Study, storage_url: str | None = None, *, announce: bool = True
) -> tuple[optuna.Study, str]:
    """Create or load the Optuna study (same name, same storage); ``announce`` logs (INFO) the
    storage and how many trials it holds (a worker and a reopening leave that to the opener)."""
    url = storage_url or _default_storage(study)
    storage = open_storage(url)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    ostudy = optuna.create_study(
        study_name=study.name,
        storage=storage,
        sampler=make_sampler(study),
        pruner=_make_pruner(study),
        directions=study.directions,
        load_if_exists=True,
    )
    keys = OBJECTIVE_KEYS[study.objective]
    ostudy.set_metric_names(list(keys) if len(keys) > 1 else [study.objective])
    ostudy.set_user_attr(STUDY_FILE_ATTR, str(Path(study.source).resolve()))  # for names elsewhere
    if announce and log.isEnabledFor(logging.INFO):  # counting the trials reads them all
        log.info(
            "study %r on %s: %d trials stored",
            study.name,
            redact_url(url),
            len(ostudy.get_trials(deepcopy=False)),
        )
    return ostudy, url


def suggest(trial: optuna.Trial, name: str, dist: BaseDistribution) -> Any:
    """Ask ``trial`` for parameter ``name`` from its distribution ``dist`` (see :func:`search_space`)."""
    if isinstance(dist, FloatDistribution):
        return trial.suggest_float(name, dist.low, dist.high, log=dist.log, step=dist.step)
    if isinstance(dist, IntDistribution):
        return trial.suggest_int(name, dist.low, dist.high, log=dist.log)
    assert isinstance(dist, CategoricalDistribution)
    return trial.suggest_categorical(name, dist.choices)


class TrialCounts(NamedTuple):
    """The trials of a study by what they mean, the one count every output uses (the progress
    line, the summary's ``trials``, the CLI's text): ``complete``; ``failed``, FAIL with a
    ``fail_reason`` (a diverged simulation or an unbuildable design: a result, it uses budget);
    ``retried``, FAIL without one (interrupted, or failed by the heartbeat after its worker died:
    queued again with its parameters, no budget used); ``running``; ``waiting`` (queued); ``pruned``
    (a worker that found the budget used up or its grid point taken: nothing evaluated);
    ``pruned_at_rung``, stopped by the study's pruner after a lower rung (a result: it uses budget,
    is never a best)."""

    complete: int = 0
    failed: int = 0
    retried: int = 0
    running: int = 0
    waiting: int = 0
    pruned: int = 0
    pruned_at_rung: int = 0

    @property
    def counted(self) -> int:
        """Trials that use up the budget: finished with a result (a pruned one too), or in flight."""
        return self.complete + self.failed + self.running + self.pruned_at_rung

    def describe(self) -> str:
        """``"3 complete, 1 failed"``, then each other count that is not zero."""
        words = [f"{self.complete} complete", f"{self.failed} failed"]
        words += [
            f"{v} {k.replace('_', ' ')}"
            for k, v in self._asdict().items()
            if k not in ("complete", "failed") and v
        ]
        return ", ".join(words)


def trial_counts(trials: list[FrozenTrial]) -> TrialCounts:
    """The :class:`TrialCounts` of ``trials`` (``ostudy.get_trials(deepcopy=False)``)."""
    n = dict.fromkeys(TrialCounts._fields, 0)
    for t in trials:
        if t.state == TrialState.FAIL:
            n["failed" if fail_reason(t) is not None else "retried"] += 1
        elif t.state == TrialState.COMPLETE:
            n["complete"] += 1
        elif t.state == TrialState.RUNNING:
            n["running"] += 1
        elif t.state == TrialState.WAITING:
            n["waiting"] += 1
        elif t.state == TrialState.PRUNED:
            n["pruned" if pruned_at_rung(t) is None else "pruned_at_rung"] += 1
    return TrialCounts(**n)


class TrialProgress(NamedTuple):
    """What a worker reports after each trial it finished (to ``progress``): the study's budget
    used (``done`` of ``total``), its :class:`TrialCounts`, the best value so far (or the size
    of the Pareto set), the trial's time and, for a failed trial, its number and reason.
    ``str()`` is the one progress line."""

    done: int
    total: int
    counts: TrialCounts
    best: str
    seconds: float
    number: int
    failure: str | None = None

    def note(self) -> str:
        """What follows the bar: best, the counts that are not complete, seconds per trial."""
        return f"{self.best}, {self._failures()}, {self.seconds:.1f} s/trial"

    def _failures(self) -> str:
        words = [f"{self.counts.failed} failed"]
        if self.counts.retried:
            words.append(f"{self.counts.retried} retried")
        if self.counts.pruned_at_rung:
            words.append(f"{self.counts.pruned_at_rung} pruned")
        return ", ".join(words)

    def __str__(self) -> str:
        width = 24
        filled = int(width * self.done / self.total)
        bar = "#" * filled + "." * (width - filled)
        line = f"[{bar}] {self.done}/{self.total} trials, {self.note()}"
        return line if self.failure is None else f"{line}; trial {self.number} failed: {self.failure}"


def _counted(trials: list[FrozenTrial]) -> int:
    """Trials that use up the budget (:attr:`TrialCounts.counted`): finished ones (a divergence
    is a result too) and ones in flight. Stale or interrupted trials (FAIL without a
    ``fail_reason``) are retried, so they do not count; neither do trials pruned because the
    budget was already used."""
    return trial_counts(trials).counted


def _values(study: Study, ev: Any) -> list[float]:
    return [float(getattr(ev, key)) for key in OBJECTIVE_KEYS[study.objective]]


def _reusable(trials: list[FrozenTrial], key: str) -> FrozenTrial | None:
    """The first COMPLETE trial of ``trials`` whose ``evaluation_key`` is ``key``; never a failed,
    pruned, running or waiting one."""
    return next(
        (t for t in trials if t.state == TrialState.COMPLETE and t.user_attrs.get(EVALUATION_KEY) == key),
        None,
    )


def _reuse(
    study: Study,
    trial: optuna.Trial,
    source: FrozenTrial,
    store: optuna.artifacts.FileSystemArtifactStore,
    storage: optuna.storages.BaseStorage,
) -> list[float]:
    """Give ``trial`` the stored result of ``source`` (same evaluation key): its record (not its
    sampler's attributes, timing or key), its constraints and a copy of its artifacts;
    ``reused_trial`` names the trial that was evaluated. Returns the study's objective values
    read from the record (NaN where it stored none)."""
    record = TrialRecord.from_trial(source)
    origin = source.number if record.reused_trial is None else record.reused_trial
    replace(record, other={}, seconds_trial=None, evaluation_key=None, reused_trial=origin).write(trial)
    for i, v in enumerate(record.constraint_violations or ()):
        trial.set_constraint(str(i), v)
    with tempfile.TemporaryDirectory() as tmp:
        for meta in optuna.artifacts.get_all_artifact_meta(source, storage=storage):
            path = Path(tmp) / meta.filename
            optuna.artifacts.download_artifact(
                artifact_store=store, file_path=str(path), artifact_id=meta.artifact_id
            )
            optuna.artifacts.upload_artifact(artifact_store=store, file_path=str(path), study_or_trial=trial)
    log.debug("trial %d: reused the result of trial %d", trial.number, origin)
    return [
        math.nan if record.get(k) is None else float(record.get(k)) for k in OBJECTIVE_KEYS[study.objective]
    ]


def _evaluate_trial(
    study: Study,
    trial: optuna.Trial,
    store: optuna.artifacts.FileSystemArtifactStore,
    nthread_jobs: int,
    trials: list[FrozenTrial] | None = None,
    storage: optuna.storages.BaseStorage | None = None,
) -> list[float]:
    """Evaluate the trial's design and record it; where ``trials`` (the study's, read when the
    trial started) hold a COMPLETE trial of the same evaluation key, reuse its result instead."""
    from codesign.sim.model import export_mjcf

    morph = study.morphology(trial.params)
    fidelity = replace(study.fidelity, n_jobs=nthread_jobs)
    key = study_evaluation_key(study, morph)  # n_jobs is no part of it
    TrialRecord(evaluation_key=key).write(trial)
    source = None if trials is None or storage is None else _reusable(trials, key)
    if source is not None and storage is not None:
        return _reuse(study, trial, source, store, storage)  # its full result is known: no rungs
    _run_rungs(study, trial, morph, nthread_jobs)
    ev = evaluate(morph, fidelity, analyses=study.analyses, ipc=study.ipc)
    summary = ev.to_json()
    hardware = any(c.metric in HARDWARE_METRICS for c in study.constraints)
    if hardware:
        from codesign.parts.mapping import buildability

        # Map the design to real parts (codesign.parts); the as-built strain costs one more simulation.
        as_built = any(c.metric == HARDWARE_PAD_STRAIN for c in study.constraints)
        summary.update(buildability(morph, as_built=as_built))
    parts = None
    if study.space == "parts":  # the parts the trial chose (the design is their as-built one)
        from codesign.search.parts_space import pad_strain_pct, parts_record, recorded_motion

        # The pads' strain at the peak angles the evaluation recorded (no extra simulation);
        # without joint angles recorded, the reference motion and no strain (unless bounded).
        bounded = any(c.metric == PAD_STRAIN for c in study.constraints)
        recorded = len(ev.peak_joint_angle_rad) > 0 or bounded
        motion = recorded_motion(morph, ev.peak_joint_angle_rad) if recorded else None
        built = study.build(trial.params, motion)
        parts = TrialRecord(
            parts=parts_record(built), pad_strain_pct=pad_strain_pct(built) if recorded else None
        )
        summary[PAD_STRAIN] = parts.pad_strain_pct
    violations = [c.violation(summary[c.metric]) for c in study.constraints] if study.constraints else None
    TrialRecord.of_evaluation(summary, ev.extras, hardware, violations).write(trial)
    if parts is not None:
        parts.write(trial)
    for i, v in enumerate(violations or ()):
        trial.set_constraint(str(i), v)  # what the samplers read (<= 0 feasible)
    with tempfile.TemporaryDirectory() as tmp:
        paths = export_mjcf(morph, Path(tmp) / "mjcf")
        metrics = Path(tmp) / "metrics.json"
        metrics.write_text(json.dumps(json_ready(summary, digits=None), allow_nan=False))  # valid JSON
        extra = []
        if "series" in study.analyses:
            extra.append(Path(tmp) / "series.npz")
            np.savez_compressed(extra[0], **ev.series())  # type: ignore[arg-type]  # numpy's stub: **kwds as allow_pickle
        for p in (*paths, metrics, *extra):
            optuna.artifacts.upload_artifact(artifact_store=store, file_path=str(p), study_or_trial=trial)
    values = _values(study, ev)
    if study.pruner is not None:
        trial.report(values[0], study.pruner.steps[-1])  # the top rung: the trial's own result
    return values


def _run_rungs(study: Study, trial: optuna.Trial, morph: Any, nthread_jobs: int) -> None:
    """The study pruner's lower rungs of ``trial`` (none without a pruner): each evaluated at its
    fidelity, its objective reported at its step and recorded in ``rung_scores``; raises
    ``optuna.TrialPruned`` (the trial then records ``pruned_at_rung``) when the pruner says so.
    Rungs below the first step the pruner checks for this trial (a higher Hyperband bracket)
    are skipped. Lower rungs are never recorded as the trial's result (only the top rung is)."""
    pruner = study.pruner
    if pruner is None:
        return
    key = OBJECTIVE_KEYS[study.objective][0]
    first = first_pruning_step(trial.study, trial)
    scores: list[dict[str, Any]] = []
    for k, (fid, step) in enumerate(zip(pruner.rungs[:-1], pruner.steps, strict=False)):
        if step < first:
            continue
        t0 = time.perf_counter()
        ev = evaluate(morph, replace(fid, n_jobs=nthread_jobs))
        value = float(getattr(ev, key))
        scores.append(
            {
                "rung": k,
                "step": step,
                "n_initial_states": fid.n_initial_states,
                "n_periods": fid.n_periods,
                "n_train": fid.n_train,
                "value": value,
                "value_se": float(getattr(ev, f"{key}_se")),
                LP: ev.learning_performance,
                HM: ev.haptic_memory,
                "seconds": time.perf_counter() - t0,
            }
        )
        TrialRecord(rung_scores=tuple(json_ready(scores, digits=None))).write(trial)
        trial.report(value, step)
        if trial.should_prune():
            TrialRecord(pruned_at_rung=k).write(trial)
            raise optuna.TrialPruned(f"pruned at rung {k} (step {step}): {key} = {value:.4g}")


def run_worker(
    study: Study,
    storage_url: str | None = None,
    *,
    n_jobs_readout: int = 1,
    progress: Callable[[TrialProgress], None] | None = None,
    reuse: bool = True,
    callbacks: tuple[Callable[[optuna.Study, FrozenTrial], None], ...] = (),
) -> int:
    """Evaluate trials until the study's total budget is used up; returns how many trials this
    worker ran (a reused result, a failed and a pruned trial each count one). Runs Optuna's own
    ``Study.optimize`` loop, which keeps the heartbeat of each running trial and fails (then
    retries) trials whose worker died. ``reuse`` False simulates every trial, even one whose
    evaluation key a COMPLETE trial holds (benchmarks). ``callbacks`` run after each trial as
    Optuna's (a benchmark's clock, a stop rule), after the budget's."""
    ostudy, url = open_study(study, storage_url, announce=False)  # optimize() said which
    store = artifact_store(url)
    storage = read_storage(url)  # where a reused trial's artifacts are listed
    dists = search_space(study)
    done_here = 0

    signals = _SignalsInTrials()

    def objective(trial: optuna.Trial) -> list[float] | float:
        tag(ostudy, trial)  # a worker on this machine retries it at once if this process ends
        try:
            with signals.let_through():
                return evaluate_trial(trial)
        except CodesignError:
            quiet.numbers.add(trial.number)  # reported in one progress line instead
            raise
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through the CLI: run it again later
            quiet.numbers.add(trial.number)
            retry_later(ostudy, trial.number)  # a second signal is held meanwhile
            raise

    def evaluate_trial(trial: optuna.Trial) -> list[float] | float:
        nonlocal done_here
        trials = ostudy.get_trials(deepcopy=False)
        # The budget is a total over every worker: this trial counts itself as RUNNING.
        if _counted(trials) > study.n_trials:
            ostudy.stop()
            raise optuna.TrialPruned("budget used up by other workers")
        if study.sampler == "grid" and _grid_point_taken(trials, trial.number):
            raise optuna.TrialPruned("grid point taken by another worker")
        with _deferred_signals():  # an interrupted trial is retried with all its parameters
            for name, dist in dists.items():
                suggest(trial, name, dist)
        log.debug("trial %d: %s", trial.number, trial.params)
        _hold(trial.number)
        t0 = time.perf_counter()
        try:
            values = _evaluate_trial(study, trial, store, n_jobs_readout, trials if reuse else None, storage)
        except CodesignError as exc:  # a diverged simulation or an unbuildable design
            TrialRecord(fail_reason=str(exc)).write(trial)
            raise
        finally:
            done_here += 1
            TrialRecord(seconds_trial=time.perf_counter() - t0).write(trial)
        return values if len(values) > 1 else values[0]

    def used_up(trials: list[FrozenTrial]) -> bool:
        n = _counted(trials)
        return n >= study.n_trials or (study.sampler == "grid" and n >= _grid_size(study))

    def stop_at_budget(s: optuna.Study, t: FrozenTrial) -> None:
        trials = s.get_trials(deepcopy=False)
        if progress is not None and (t.state != TrialState.PRUNED or pruned_at_rung(t) is not None):
            progress(_progress(study, s, t, trials))
        if used_up(trials):
            s.stop()

    with _quiet_failures() as quiet:
        try:
            _optimize_to_budget(ostudy, objective, used_up, [stop_at_budget, *callbacks], signals)
        except KeyboardInterrupt:
            # A trial this process left open (a second signal cut its retry short, or outside
            # the main thread nothing is held) is queued again too.
            with _deferred_signals():
                retry_orphans(ostudy, ended={os.getpid()})
            raise
    return done_here


def _optimize_to_budget(
    ostudy: optuna.Study,
    objective: Callable[[optuna.Trial], list[float] | float],
    used_up: Callable[[list[FrozenTrial]], bool],
    callbacks: list[Callable[[optuna.Study, FrozenTrial], None]],
    signals: _SignalsInTrials,
) -> None:
    """Run Optuna's loop on ``objective`` (with ``callbacks``) until ``used_up`` says the budget
    is, then until no trial is RUNNING or a heartbeat and a grace period have passed.

    Trials RUNNING when the budget looks used up may belong to a dead worker (kill -9): wait
    until they finish or their heartbeat lapses (then they are failed, retried and run here).
    Trials of live workers keep their heartbeat; after one grace period they are left to them.
    A trial whose worker on this machine has ended is retried at once (retry_orphans)."""
    heartbeat, grace = heartbeat_s(), grace_s()
    deadline = None
    while True:
        retry_orphans(ostudy)
        trials = ostudy.get_trials(deepcopy=False)
        if not used_up(trials):
            with signals.held():  # let through only inside a trial: it is queued again
                ostudy.optimize(objective, callbacks=callbacks, catch=(CodesignError,), gc_after_trial=False)
            deadline = None
            continue
        if not any(t.state == TrialState.RUNNING for t in trials):
            break
        if deadline is None:
            deadline = time.monotonic() + grace + heartbeat
        if time.monotonic() > deadline:
            break
        time.sleep(1.0)
        optuna.storages.fail_stale_trials(ostudy)


@contextmanager
def _deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block is done (a second Ctrl-C must not cut the retry
    short); the held signal's handler runs after it. Only the main thread can do this."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: held.append(signum)) for sig in _SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        for signum in held[:1]:
            signal.raise_signal(signum)


class _SignalsInTrials:
    """SIGINT and SIGTERM held while Optuna's loop opens, closes and reports trials
    (:meth:`held`) and let through only while a trial is evaluated (:meth:`let_through`), so that
    an interruption lands inside a trial, which its worker then queues again: a signal between
    two trials interrupts the next one as soon as it opens (before its parameters are drawn),
    or ends the loop if there is none. A second signal while one is held acts at once (a storage
    that hangs must not make Ctrl-C useless). Only the main thread can hold signals; elsewhere
    both are no-ops."""

    def __init__(self) -> None:
        self._held: list[int] = []
        self._handlers: dict[int, Any] = {}

    def _hold(self, signum: int, frame: object) -> None:
        if self._held:  # the user insists
            self._restore()
            signal.raise_signal(signum)
        else:
            self._held.append(signum)

    def _restore(self) -> None:
        for sig, handler in self._handlers.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)

    def _take(self) -> list[int]:
        held, self._held = self._held[:1], []
        return held

    @contextmanager
    def held(self) -> Iterator[None]:
        """Hold both signals for the block; one held at its end acts then (unless the block
        raised: it is unwinding already)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        self._handlers = {sig: signal.getsignal(sig) for sig in _SIGNALS}
        self._held = []
        for sig in _SIGNALS:
            signal.signal(sig, self._hold)
        try:
            yield
        except BaseException:
            self._restore()
            self._handlers, self._held = {}, []
            raise
        self._restore()
        self._handlers, held = {}, self._take()
        for signum in held:
            signal.raise_signal(signum)

    @contextmanager
    def let_through(self) -> Iterator[None]:
        """Inside :meth:`held`: the signals' own handlers for the block, a held signal acting
        at its start."""
        if not self._handlers:
            yield
            return
        self._restore()
        try:
            for signum in self._take():
                signal.raise_signal(signum)
            yield
        finally:
            for sig in _SIGNALS:
                signal.signal(sig, self._hold)


def _hold(number: int) -> None:
    """The test hook of the module docstring: where ``$CODESIGN_HOLD_DIR`` is set and ``number``
    is at least ``$CODESIGN_HOLD_FROM``, write ``<dir>/<number>`` (this process's pid) and wait
    until a signal ends the wait (SIGINT, SIGTERM through the CLI, or SIGKILL)."""
    folder, first = os.environ.get("CODESIGN_HOLD_DIR"), os.environ.get("CODESIGN_HOLD_FROM", "0")
    if not folder or number < int(first):
        return
    marker = Path(folder) / str(number)
    staging = marker.with_name(f".{number}.tmp")
    staging.write_text(str(os.getpid()))
    staging.replace(marker)  # the marker appears whole, and only once the trial is held
    while True:
        time.sleep(3600)


log = logging.getLogger(__name__)
_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_FAILED_TRIAL = re.compile(r"Trial (\d+) failed")


class _QuietFailures(logging.Filter):
    """Drops Optuna's log (a warning and a traceback) of the trials in ``numbers``: failures this
    worker reports itself, in one progress line, or an interruption the CLI reports."""

    def __init__(self) -> None:
        super().__init__()
        self.numbers: set[int] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        m = _FAILED_TRIAL.match(record.getMessage())
        return m is None or int(m[1]) not in self.numbers


@contextmanager
def _quiet_failures() -> Iterator[_QuietFailures]:
    """A :class:`_QuietFailures` on the handlers of Optuna's logger while the block runs."""
    quiet = _QuietFailures()
    handlers = list(logging.getLogger("optuna").handlers)
    for handler in handlers:
        handler.addFilter(quiet)
    try:
        yield quiet
    finally:
        for handler in handlers:
            handler.removeFilter(quiet)


def _grid_point_taken(trials: list[FrozenTrial], number: int) -> bool:
    """Whether a trial numbered below ``number`` holds the same grid point and counts (finished
    with a result, or running). Optuna's grid sampler gives trial k the k-th point, but two workers
    that start trials at the same moment near the end of the grid may both be handed the last
    point; the later trial then gives way."""
    mine = next((t for t in trials if t.number == number), None)
    point = None if mine is None else grid_point(mine)
    if point is None:
        return False
    return any(t.number < number and grid_point(t) == point and _counted([t]) for t in trials)


def _grid_size(study: Study) -> int:
    """The number of points of a grid study's grid."""
    return math.prod(len(p.grid()) for p in study.parameters)


def _progress(study: Study, ostudy: optuna.Study, t: FrozenTrial, trials: list[FrozenTrial]) -> TrialProgress:
    """The :class:`TrialProgress` after trial ``t`` finished; ``trials``: the study's trials now."""
    counts = trial_counts(trials)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    if len(study.directions) > 1:
        best = f"Pareto set {len(ostudy.best_trials)}" if complete else "no result yet"
    else:
        best = f"best {max(t.values[0] for t in complete):.4f}" if complete else "no result yet"
    seconds = TrialRecord.from_trial(t).seconds_trial or 0.0
    reason = fail_reason(t) if t.state == TrialState.FAIL else None
    done = min(counts.counted, study.n_trials)
    return TrialProgress(done, study.n_trials, counts, best, seconds, t.number, reason)


#: The scores :func:`best_summary` shows of each best trial, each with its standard error: by
#: the name it has in the summary, the trial attribute that records it. LP and HM keep their
#: stored names; LP x HM and its information companion go by their short names (the stored
#: ``objective`` is LP x HM, whatever the study maximizes).
SUMMARY_SCORES: dict[str, str] = {
    score(short).output: score(short).key for short in ("lp", "hm", "lp_x_hm", "info_lp_x_hm")
}


def summary_scores(objective: str) -> dict[str, str]:
    """:data:`SUMMARY_SCORES`, then the terms of the study's ``objective`` that are not among them
    (the information in bits of ``info_lp``, ``info_hm``, ``info_pareto``) by their short names."""
    extra = {
        score(term).output: score(term).key
        for term in OBJECTIVE_TERMS[objective]
        if score(term).key not in SUMMARY_SCORES.values()
    }
    return {**SUMMARY_SCORES, **extra}


def best_summary(study: Study, ostudy: optuna.Study) -> dict[str, Any]:
    """The best trial (single objective) or the Pareto set, as a JSON-ready dict: ``objective``
    names what the study maximizes, and each row's ``values`` holds it by its terms' names
    (:data:`codesign.search.study.OBJECTIVE_TERMS`, e.g. ``{"info_lp_x_hm": 0.95}``), beside
    the scores of :func:`summary_scores` with their standard errors (``<name>_se``), the ESP
    index and the silhouette maximum."""
    complete = ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    counts = trial_counts(ostudy.get_trials(deepcopy=False))._asdict()
    terms = OBJECTIVE_TERMS[study.objective]
    scores = summary_scores(study.objective)

    def row(t: FrozenTrial) -> dict[str, Any]:
        record = TrialRecord.from_trial(t)
        out: dict[str, Any] = {
            "number": t.number,
            "params": t.params,
            "values": dict(zip(terms, t.values, strict=True)),
        }
        for name, key in scores.items():
            out[name] = record.get(key)
            out[f"{name}_se"] = record.get(f"{key}_se")
        out[ESP_INDEX] = record.esp_index
        out[SILHOUETTE_MAX] = record.silhouette_max
        if record.pad_strain_pct is not None:
            out[PAD_STRAIN] = record.pad_strain_pct
        return out

    # Only feasible trials (every constraint violation <= 0) can be best or on the front.
    feasible = [t for t in complete if TrialRecord.from_trial(t).feasible]
    out: dict[str, Any] = {"study": study.name, "objective": study.objective, "trials": counts}
    if study.constraints:
        out["feasible"] = len(feasible)
    if not feasible:
        out["best"] = None
    elif len(study.directions) > 1:

        def dominated(t: FrozenTrial) -> bool:
            return any(
                u.values != t.values and all(a >= b for a, b in zip(u.values, t.values, strict=True))
                for u in feasible
            )

        front = [t for t in feasible if not dominated(t)]
        out["pareto"] = [row(t) for t in sorted(front, key=lambda t: t.number)]
    else:
        out["best"] = row(max(feasible, key=lambda t: (t.values[0], -t.number)))
    return out


def optimize(
    study: Study,
    storage_url: str | None = None,
    n_jobs: int = 1,
    progress: Callable[[TrialProgress], None] | None = None,
    counted: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Run ``n_jobs`` workers (processes) on the study until its budget is used; summary, with
    ``stale_trials``: the stored results this code would not give (:mod:`codesign.search.stale`;
    one warning line where there are any), of them ``stale_trials_without_key``. They are kept and
    count toward the budget (a grid evaluates no point of theirs again) and are never reused.
    ``progress`` gets each finished trial of this process's worker; ``counted`` how much of the
    budget the stored trials use (at most ``n_trials``), before the workers start and after they
    end, so that a resumed or finished study's bar starts at its stored count."""
    url = storage_url or _default_storage(study)
    ostudy, _ = open_study(study, url)  # create it once before workers race to
    trials = ostudy.get_trials(deepcopy=False)
    stale = warn_stale(study, trials, redact_url(url), resuming=True)
    retry_orphans(ostudy)  # once here, before workers that start together would race to
    if counted is not None:
        counted(min(_counted(ostudy.get_trials(deepcopy=False)), study.n_trials))
    if n_jobs <= 1:
        run_worker(study, url, n_jobs_readout=-1, progress=progress)
    else:
        from joblib import Parallel, delayed

        # One process per job; each keeps MuJoCo's rollout and the readout to its share of cores.
        cores = max(1, (os.cpu_count() or 1) // n_jobs)
        previous = os.environ.get("CODESIGN_NTHREAD")
        os.environ["CODESIGN_NTHREAD"] = str(cores)  # inherited by the worker processes
        try:
            Parallel(n_jobs=n_jobs, backend="loky")(
                delayed(run_worker)(study, url, n_jobs_readout=1, progress=_stderr if progress else None)
                for _ in range(n_jobs)
            )
        except KeyboardInterrupt:
            # Ctrl-C or SIGTERM: joblib has killed the workers (and waited for them), leaving
            # their trials RUNNING; queue them again now, as one job does, not after the grace.
            with _deferred_signals():
                retry_orphans(ostudy)
            raise
        finally:
            if previous is None:
                os.environ.pop("CODESIGN_NTHREAD", None)
            else:
                os.environ["CODESIGN_NTHREAD"] = previous
    ostudy, _ = open_study(study, url, announce=False)
    if counted is not None:
        counted(min(_counted(ostudy.get_trials(deepcopy=False)), study.n_trials))
    summary = best_summary(study, ostudy)
    summary["stale_trials"] = stale.n_stale
    summary["stale_trials_without_key"] = len(stale.no_key)
    return summary


def _stderr(p: TrialProgress) -> None:
    """The progress of a worker process: its one line per trial (no bar across processes)."""
    print(p, file=sys.stderr, flush=True)
