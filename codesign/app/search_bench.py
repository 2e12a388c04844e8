"""Search benchmarks (``codesign bench search``): sample efficiency of each sampler against
the paper's 15 x 15 grid as ground truth, and parallel efficiency of ``--n-jobs 2``; and
(``codesign bench pruning``) the CPU-seconds a sampler needs to reach the grid's target with
and without a multi-fidelity pruner; (``codesign bench workers 1,2,4``) the trials per hour of
1, 2, 4 worker processes on one PostgreSQL server and the time each spends in the storage path.

The problem is the uniform body's (S, D) at quick fidelity (LP x HM), the grid the paper's
log-spaced S in [0.1, 17.5] Nm/rad x D in [0.02, 1.5] Nms/rad. Everything runs in a temporary
folder with SQLite storages; evaluation counts, not seconds, measure sample efficiency.
"""

from __future__ import annotations

import importlib.util
import json
import math
import multiprocessing
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from optuna.trial import TrialState

from codesign.exceptions import SpecError
from codesign.score.fidelity import resolve_fidelity
from codesign.search.optimize import open_study, optimize, run_worker
from codesign.search.study import PRUNERS, SAMPLERS, load_study
from codesign.store.record import OBJECTIVE, TrialRecord

__all__ = [
    "check_pruning_choices",
    "search_benchmarks",
    "pruning_efficiency",
    "worker_scaling",
    "worker_scaling_table",
]

_ROOT = Path(__file__).resolve().parents[2]


def _study_text(
    name: str, sampler: str, n_trials: int, seed: int, levels: int, extra: str = "", fidelity: str = "quick"
) -> str:
    base = (_ROOT / "morphologies" / "uniform.toml").as_posix()
    return f"""name = "{name}"
base = "{base}"
objective = "lp_x_hm"
fidelity = "{fidelity}"
n_trials = {n_trials}
seed = {seed}
{extra}
[sampler]
name = "{sampler}"

[[parameters]]
name = "stiffness"
path = "joints.stiffness_Nm_per_rad"
low = 0.1
high = 17.5
log = true
levels = {levels}

[[parameters]]
name = "damping"
path = "joints.damping_Nms_per_rad"
low = 0.02
high = 1.5
log = true
levels = {levels}
"""


def _trials(study: Any) -> list[Any]:
    """The study's trials in trial order."""
    ostudy, _ = open_study(study)
    return sorted(ostudy.get_trials(deepcopy=False), key=lambda t: t.number)


def _value(t: Any, value: str) -> float:
    """A complete trial's ``value``: its objective value, or a recorded user attribute."""
    if t.state != TrialState.COMPLETE:
        return float("nan")
    v = t.values[0] if value == OBJECTIVE else TrialRecord.from_trial(t).get(value)
    return float(v) if v is not None else float("nan")


def _values(trials: list[Any], value: str = "objective") -> list[float]:
    return [_value(t, value) for t in trials]


def _lookup(grid: Any, trials: list[Any], value: str = "objective") -> Any:
    """The grid's value at the grid point nearest (in each parameter's scale) to a suggestion."""
    table = {
        tuple(t.params[p.name] for p in grid.parameters): _value(t, value)
        for t in trials
        if t.state == TrialState.COMPLETE
    }
    axes = [np.array(p.grid(), dtype=float) for p in grid.parameters]
    logs = [p.log for p in grid.parameters]

    def lookup(params: dict[str, float]) -> float:
        key = []
        for p, ax, log in zip(grid.parameters, axes, logs, strict=True):
            x = float(params[p.name]) if p.name in params else float(ax[0])  # a fixed setting
            dist = np.abs(np.log(ax) - np.log(x)) if log else np.abs(ax - x)
            key.append(float(ax[int(np.argmin(dist))]))
        return float(table.get(tuple(key), float("nan")))

    return lookup


def _replay(study: Any, value: Any, budget: int) -> list[float]:
    """Run ``study``'s sampler in memory for ``budget`` trials on a tabulated objective."""
    import optuna

    from codesign.search.optimize import make_sampler, search_space, suggest

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    ostudy = optuna.create_study(direction="maximize", sampler=make_sampler(study))
    dists = search_space(study)

    def objective(trial: optuna.Trial) -> float:
        return float(value({name: suggest(trial, name, d) for name, d in dists.items()}))

    ostudy.optimize(objective, n_trials=budget)
    return [float(t.values[0]) for t in sorted(ostudy.trials, key=lambda t: t.number)]


def _stored_grid(grid_study: str) -> tuple[Any, list[Any], int | None]:
    """A stored grid study (its TOML), its trials in trial order and the count of its stored
    results this code would not give (None: none stored; a stale grid: one warning line)."""
    from codesign.search.analysis import check_stale, load_results

    grid = load_study(grid_study)
    ostudy, _ = load_results(grid_study)
    stale = check_stale(ostudy, grid)  # a stored grid of another evaluation: one warning
    n_stale = None if stale is None else stale.n_stale
    grid_trials = sorted(ostudy.get_trials(deepcopy=False), key=lambda t: t.number)
    return grid, grid_trials, n_stale


def _new_grid(tmp: Path, levels: int, fidelity: str) -> tuple[Any, list[Any]]:
    """A ``levels`` x ``levels`` grid study of the uniform S-D problem at ``fidelity``, evaluated
    here (its storage in the current folder), and its trials in trial order."""
    grid_path = tmp / "grid.toml"
    grid_path.write_text(_study_text("grid", "grid", levels * levels, 0, levels, fidelity=fidelity))
    grid = load_study(grid_path)
    run_worker(grid, n_jobs_readout=-1)
    return grid, _trials(grid)


def _evaluations_to_target(
    sampler: str, seeds: tuple[int, ...], goal: float, lookup: Any, *, tmp: Path, budget: int, levels: int,
    fidelity: str, live: bool, value: str,
) -> dict[str, Any]:  # fmt: skip
    """One sampler's entry of :func:`sample_efficiency`: for each seed, the evaluations until
    ``value`` reaches ``goal`` (None: not within ``budget``), live or replayed on ``lookup``;
    their median and how many reached it. A GP sampler without PyTorch is skipped, saying why."""
    if sampler == "gp" and importlib.util.find_spec("torch") is None:
        return {"skipped": "needs PyTorch (pip install 'codesign[gp]')"}
    reached = []
    for seed in seeds:
        path = tmp / f"{sampler}_{seed}.toml"
        path.write_text(_study_text(f"{sampler}_{seed}", sampler, budget, seed, levels, fidelity=fidelity))
        study = load_study(path)
        if live:
            run_worker(study, n_jobs_readout=-1)
            vals = _values(_trials(study), value)
        else:
            vals = _replay(study, lookup, budget)
        reached.append(next((i + 1 for i, v in enumerate(vals) if v == v and v >= goal), None))
    ok = sorted(r for r in reached if r is not None)
    return {
        "evaluations_to_target": reached,
        # A seed that never reached the target counts as the largest (it was None
        # as soon as one seed missed, although the median was reached).
        "median": _median(reached),
        "reached": f"{len(ok)}/{len(reached)}",
    }


def sample_efficiency(
    samplers: tuple[str, ...] = ("tpe", "gp", "cmaes", "random"),
    seeds: tuple[int, ...] = (0, 1),
    budget: int = 45,
    levels: int = 15,
    target: float = 0.95,
    fidelity: str = "quick",
    live: bool = False,
    grid_study: str | None = None,
    value: str = "objective",
) -> dict[str, Any]:
    """Evaluations each sampler needs to reach ``target`` x the grid's best LP x HM, on the
    uniform (S, D) problem at ``fidelity`` (``reduced``: 9 classes, where LP x HM does not
    saturate at 1.0 as it does for many bodies with the 3 classes of ``quick``).

    The ``levels`` x ``levels`` grid is evaluated once as ground truth. By default each sampler
    then runs on that table (a suggestion scores the value of the nearest grid point, in log
    scale), so many seeds cost no simulation; ``live=True`` evaluates every suggestion instead.

    ``grid_study`` (the TOML of a stored uniform S-D grid study, e.g.
    ``studies/noise/grid.toml`` after ``codesign sweep``) replays the samplers on that grid
    instead of evaluating a new one; ``value`` is the trial attribute maximized (``objective``:
    the grid study's own, LP x HM; or e.g. ``information_objective``); ``grid_stale_trials``
    counts its stored results this code would not give (:mod:`codesign.search.stale`)."""
    if grid_study is not None and live:
        raise ValueError("a stored grid is replayed: give grid_study or live, not both")
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        n_stale = None  # stored results of the grid this code would not give (None: none stored)
        if grid_study is not None:
            grid, grid_trials, n_stale = _stored_grid(grid_study)
            fidelity = grid.fidelity.name
        os.chdir(tmp)
        try:
            if grid_study is None:
                grid, grid_trials = _new_grid(Path(tmp), levels, fidelity)
            grid_values = _values(grid_trials, value)
            best = max(v for v in grid_values if v == v)
            lookup = _lookup(grid, grid_trials, value)
            out: dict[str, Any] = {
                "fidelity": fidelity,
                "grid_study": grid.name if grid_study is not None else None,
                "value": value,
                "mode": "live" if live else "tabular",
                # complete trials only: a stored grid may also hold an interrupted (FAIL) one
                "grid_evaluations": sum(1 for t in grid_trials if t.state == TrialState.COMPLETE),
                "grid_stale_trials": n_stale,
                "grid_best_objective": best,
                "grid_points_within_target": sum(1 for v in grid_values if v == v and v >= target * best),
                "grid_seconds": time.perf_counter() - t0,
                "target": target * best,
                "budget": budget,
                "samplers": {},
            }
            for sampler in samplers:
                out["samplers"][sampler] = _evaluations_to_target(
                    sampler, seeds, target * best, lookup, tmp=Path(tmp), budget=budget, levels=levels,
                    fidelity=fidelity, live=live, value=value,
                )  # fmt: skip
            return out
        finally:
            os.chdir(old)


def search_benchmarks(
    *,
    seeds: tuple[int, ...],
    fidelity: str = "quick",
    live: bool = False,
    grid_study: str | None = None,
    value: str = "objective",
    budget: int = 45,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """``codesign bench search``: ``sample_efficiency`` (:func:`sample_efficiency` at the preset
    ``fidelity``, checked first) and, on a new grid (no ``grid_study``), the keys of
    :func:`parallel_efficiency`. ``progress`` is called with the name of each stage."""
    say = progress or (lambda text: None)
    name = resolve_fidelity(fidelity).name
    say("search: sample efficiency")
    result: dict[str, Any] = {
        "sample_efficiency": sample_efficiency(
            seeds=seeds, fidelity=name, live=live, grid_study=grid_study, value=value, budget=budget
        )
    }
    if grid_study is None:
        say("search: parallel efficiency")
        result.update(parallel_efficiency())
    return result


def parallel_efficiency(n_trials: int = 8) -> dict[str, float]:
    """Wall time of ``n_trials`` quick trials: one worker on one core, one worker on every core
    (the default: MuJoCo's rollout threads and the readout's processes), and ``--n-jobs 2``.

    ``parallel_efficiency_n_jobs_2`` = t(1 job, 1 core) / (2 t(2 jobs)), the usual definition;
    ``speedup_n_jobs_2_vs_default`` = t(1 job, all cores) / t(2 jobs)."""
    old = os.getcwd()
    previous = os.environ.get("CODESIGN_NTHREAD")
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            times = {}
            for label in ("single_core", "n_jobs_1", "n_jobs_2"):
                path = Path(tmp) / f"{label}.toml"
                path.write_text(_study_text(label, "random", n_trials, 0, 15))
                study = load_study(path)
                t0 = time.perf_counter()
                if label == "single_core":
                    os.environ["CODESIGN_NTHREAD"] = "1"
                    run_worker(study, n_jobs_readout=1)
                    os.environ.pop("CODESIGN_NTHREAD")
                else:
                    optimize(study, n_jobs=1 if label == "n_jobs_1" else 2)
                times[label] = time.perf_counter() - t0
            return {
                "seconds_one_job_one_core": times["single_core"],
                "seconds_n_jobs_1": times["n_jobs_1"],
                "seconds_n_jobs_2": times["n_jobs_2"],
                "parallel_efficiency_n_jobs_2": times["single_core"] / (2 * times["n_jobs_2"]),
                "speedup_n_jobs_2_vs_default": times["n_jobs_1"] / times["n_jobs_2"],
            }
        finally:
            if previous is not None:
                os.environ["CODESIGN_NTHREAD"] = previous
            os.chdir(old)


def cpu_seconds() -> float:
    """CPU time [s] of this process (every thread) and of its children that have ended."""
    import resource

    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


class _TargetReached(Exception):
    """Raised by the benchmark's callback to end a run at the first trial on target."""


def _median(values: Sequence[float | None]) -> float | None:
    """The (upper) median of ``values``, ``sorted(values)[n // 2]``, a run that never reached the
    target (None) counting as the largest; None when such a run is the median."""
    ranked = sorted(values, key=lambda v: math.inf if v is None else v)
    return ranked[len(ranked) // 2]


def _spearman(a: list[float], b: list[float]) -> float | None:
    if len(a) < 3:
        return None
    from scipy.stats import spearmanr

    rho = float(spearmanr(a, b).statistic)
    return None if rho != rho else rho


#: The samplers the pruning benchmark may run: each of the study file's but the two that keep
#: their own order (the grid, CMA-ES's generations).
PRUNING_SAMPLERS = tuple(s for s in SAMPLERS if s not in ("grid", "cmaes"))


def check_pruning_choices(sampler: str, pruner: str) -> None:
    """Refuse, before anything runs, a ``pruner`` not in :data:`codesign.search.study.PRUNERS` or a
    ``sampler`` not in :data:`PRUNING_SAMPLERS` (``codesign bench pruning``'s ``--pruner`` and
    ``--sampler``).

    Raises:
      SpecError: the first one not allowed, on one line."""
    if pruner not in PRUNERS:
        raise SpecError("--pruner", "pruner", pruner, f"expected one of: {', '.join(PRUNERS)}")
    if sampler not in PRUNING_SAMPLERS:
        raise SpecError("--sampler", "sampler", sampler, f"expected one of: {', '.join(PRUNING_SAMPLERS)}")


def _grid_goal(grid_study: str, storage: str | None, target: float) -> tuple[Any, int | None, float, float]:
    """A stored grid study, the count of its stored results this code would not give (None: none
    stored; a stale grid: one warning line, its target another evaluation's than live runs'),
    its best objective and ``target`` x that."""
    from codesign.search.analysis import check_stale, load_results

    grid = load_study(grid_study)
    ostudy, _ = load_results(grid_study, storage)
    stale = check_stale(ostudy, grid, storage)
    grid_values = [t.values[0] for t in ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    best = max(grid_values)
    return grid, None if stale is None else stale.n_stale, best, target * best


def _pruning_arms(grid: Any, pruner: str, n_rungs: int, reduction_factor: int) -> dict[str, str]:
    """The study-file text each arm adds: the grid's own fidelity overrides for both, and
    ``pruner`` over ``n_rungs`` rungs for ``pruned``."""
    overrides = "".join(f"{k} = {json.dumps(v)}\n" for k, v in grid.raw.get("fidelity_overrides", {}).items())
    common = f"[fidelity_overrides]\n{overrides}" if overrides else ""
    return {
        "full": common,
        "pruned": f'{common}[pruner]\nname = "{pruner}"\nn_rungs = {n_rungs}\n'
        f"reduction_factor = {reduction_factor}\n",
    }


def _clocked_run(study: Any, goal: float, cpu_budget_s: float | None) -> list[tuple[int, str, float]]:
    """Run ``study`` (the readout in process) until a COMPLETE trial reaches ``goal``, its budget
    of trials or ``cpu_budget_s`` CPU-seconds is spent; each trial's number, state and CPU-seconds
    [s] since the start, as it ended."""
    trace: list[tuple[int, str, float]] = []
    start = cpu_seconds()

    def clock(s: Any, t: Any) -> None:
        trace.append((t.number, t.state.name, cpu_seconds() - start))
        if t.state == TrialState.COMPLETE and t.values[0] >= goal:
            raise _TargetReached
        if cpu_budget_s is not None and trace[-1][2] >= cpu_budget_s:
            raise _TargetReached  # the CPU budget is spent: stop here, not reached

    try:
        run_worker(study, n_jobs_readout=1, callbacks=(clock,))
    except _TargetReached:
        pass
    return trace


def _run_row(
    seed: int, trace: list[tuple[int, str, float]], trials: list[Any], goal: float
) -> dict[str, Any]:
    """One run of :func:`pruning_efficiency`: the CPU-seconds to its first COMPLETE trial on
    ``goal`` (None: never), its CPU-seconds, trials (all, complete, pruned) and best objective."""
    values = [t.values[0] for t in trials if t.state == TrialState.COMPLETE]
    hit = next((c for n, st, c in trace if st == "COMPLETE" and _by_number(trials, n) >= goal), None)
    return {
        "seed": seed,
        "cpu_seconds_to_target": hit,
        "cpu_seconds": trace[-1][2] if trace else 0.0,
        "trials": len(trace),
        "complete": len(values),
        "pruned": sum(1 for _, st, _ in trace if st == "PRUNED"),
        "best": max(values) if values else None,
    }


def _add_rung_pairs(rung_pairs: dict[int, tuple[list[float], list[float]]], trials: list[Any]) -> None:
    """Append, per rung, each COMPLETE trial's score at that rung and its full score."""
    for t in trials:
        if t.state != TrialState.COMPLETE:
            continue
        for r in TrialRecord.from_trial(t).rung_scores or ():
            xs, ys = rung_pairs.setdefault(int(r["rung"]), ([], []))
            xs.append(float(r["value"]))
            ys.append(float(t.values[0]))


def pruning_efficiency(
    grid_study: str = "studies/noise/grid.toml",
    sampler: str = "gp",
    pruner: str = "hyperband",
    seeds: tuple[int, ...] = (0, 1, 2),
    budget: int = 40,
    target: float = 0.95,
    cpu_budget_s: float | None = None,
    n_rungs: int = 2,
    reduction_factor: int = 3,
    storage: str | None = None,
    progress: Any = None,
) -> dict[str, Any]:
    """CPU-seconds ``sampler`` needs to reach ``target`` x the best objective of a stored
    uniform S-D grid study (``studies/noise/grid.toml``: 15 x 15 at A = 90 deg, T = 1 s, reduced
    fidelity, noise on), evaluating live at the grid's fidelity, without a pruner and with
    ``pruner`` over ``n_rungs`` rungs (:class:`codesign.search.study.Pruner`), each for every seed.

    CPU-seconds are this process's CPU time (all threads: MuJoCo's rollout threads, the
    sampler's fit) and its ended children's, from the start of a run to the end of the first
    COMPLETE trial (a pruned one never counts) whose objective is on target; the readout runs
    in the process (``n_jobs`` 1) so no worker process's time escapes. A run that does not get
    there within ``budget`` trials, or within ``cpu_budget_s`` CPU-seconds where given (the fair
    cap when a pruned trial costs less than a full one), counts as not reached (``None``; the
    median treats it as the largest). Also the rank agreement (Spearman) of each lower rung's
    score with the full score over the pruned runs' trials that ran to the top. The grid's stored
    results this code would not give (``grid_stale_trials``; :mod:`codesign.search.stale`) make
    its target another evaluation's than the live runs': one warning line says so.

    ``progress`` is called with a short line after each finished run."""
    grid, n_stale, best, goal = _grid_goal(grid_study, storage, target)
    arms = _pruning_arms(grid, pruner, n_rungs, reduction_factor)
    runs: dict[str, list[dict[str, Any]]] = {arm: [] for arm in arms}
    rung_pairs: dict[int, tuple[list[float], list[float]]] = {}
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for seed in seeds:
                for arm, extra in arms.items():
                    name = f"{arm}_{sampler}_{seed}"
                    path = Path(tmp) / f"{name}.toml"
                    path.write_text(
                        _study_text(name, sampler, budget, seed, 15, extra=extra, fidelity=grid.fidelity.name)
                    )
                    study = load_study(path)
                    trace = _clocked_run(study, goal, cpu_budget_s)
                    trials = _trials(study)
                    runs[arm].append(_run_row(seed, trace, trials, goal))
                    if study.pruner is not None:
                        _add_rung_pairs(rung_pairs, trials)
                    if progress is not None:
                        progress(f"{arm} seed {seed}: {runs[arm][-1]}")
        finally:
            os.chdir(old)
    summary = {arm: _arm_summary(rows) for arm, rows in runs.items()}
    full, pruned = (
        summary["full"]["median_cpu_seconds_to_target"],
        summary["pruned"]["median_cpu_seconds_to_target"],
    )
    return {
        "grid_study": grid.name,
        "fidelity": grid.fidelity.name,
        "grid_best_objective": best,
        "grid_stale_trials": n_stale,
        "target": goal,
        "sampler": sampler,
        "pruner": pruner,
        "n_rungs": n_rungs,
        "reduction_factor": reduction_factor,
        "budget": budget,
        "cpu_budget_s": cpu_budget_s,
        "seeds": list(seeds),
        **summary,
        "ratio_pruned_vs_full": None if full is None or pruned is None else pruned / full,
        "rung_spearman_vs_full": {
            str(k): {"n": len(xs), "rho": _spearman(xs, ys)} for k, (xs, ys) in sorted(rung_pairs.items())
        },
    }


def _by_number(trials: list[Any], number: int) -> float:
    t = next(t for t in trials if t.number == number)
    return float(t.values[0])


def _arm_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    hits = [r["cpu_seconds_to_target"] for r in rows]
    reached = [h for h in hits if h is not None]
    return {
        "runs": rows,
        "reached": f"{len(reached)}/{len(rows)}",
        "median_cpu_seconds_to_target": _median(hits),
        "min_cpu_seconds_to_target": min(reached) if reached else None,
        "max_cpu_seconds_to_target": max(reached) if len(reached) == len(rows) else None,
        "cpu_seconds_per_trial": sum(r["cpu_seconds"] for r in rows) / max(1, sum(r["trials"] for r in rows)),
    }


#: What the worker benchmark times in each worker: the RDB storage's calls by kind (a method
#: name with ``heartbeat`` or ``stale``: the heartbeat; ``get_``: reads; the rest: writes) and
#: the artifact uploads.
STORAGE_KINDS = ("reads", "writes", "heartbeat", "artifacts")


def _storage_kind(name: str) -> str:
    if "heartbeat" in name or "stale" in name:
        return "heartbeat"
    return "reads" if name.startswith("get_") else "writes"


def _time_storage() -> dict[str, list[float]]:
    """Wrap every public method of Optuna's ``RDBStorage`` and ``optuna.artifacts.upload_artifact``
    in this process with a clock; returns ``{kind: [seconds, calls]}``, updated as they run (a
    lock: the heartbeat runs in a thread of its own)."""
    import threading
    from functools import wraps

    import optuna

    totals: dict[str, list[float]] = {k: [0.0, 0] for k in STORAGE_KINDS}
    lock = threading.Lock()

    def timed(fn: Any, kind: str) -> Any:
        @wraps(fn)
        def call(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                with lock:
                    totals[kind][0] += time.perf_counter() - t0
                    totals[kind][1] += 1

        return call

    cls = optuna.storages.RDBStorage
    for name in dir(cls):
        if name.startswith(("get_", "set_", "create_", "delete_", "record_", "check_", "fail_")):
            setattr(cls, name, timed(getattr(cls, name), _storage_kind(name)))
    optuna.artifacts.upload_artifact = timed(optuna.artifacts.upload_artifact, "artifacts")
    return totals


def _scaling_worker(study_path: str, url: str, out: str) -> None:
    """One worker process of :func:`worker_scaling`: ``run_worker`` with its storage timed, the
    totals written to ``out`` as JSON."""
    totals = _time_storage()
    start = cpu_seconds()
    n = run_worker(load_study(study_path), url, n_jobs_readout=1)
    Path(out).write_text(json.dumps({"trials": n, "cpu_seconds": cpu_seconds() - start, "storage": totals}))


def _run_workers(k: int, study_path: Path, url: str, outs: list[str]) -> float:
    """Start ``k`` worker processes (spawned: :func:`_scaling_worker`, one report file of ``outs``
    each) on the study at ``url`` and wait for them; the wall time [s] from start to the last
    one done.

    Raises:
      RuntimeError: a worker failed (the exit codes)."""
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_scaling_worker, args=(str(study_path), url, out)) for out in outs]
    t0 = time.perf_counter()
    for proc in procs:
        proc.start()
    for proc in procs:
        proc.join()
    wall = time.perf_counter() - t0
    if any(proc.exitcode != 0 for proc in procs):
        raise RuntimeError(
            f"a worker of the {k}-worker run failed (exit codes {[p.exitcode for p in procs]})"
        )
    return wall


def _scaling_row(k: int, study: Any, url: str, outs: list[str], wall: float) -> dict[str, Any]:
    """The row of ``k`` workers of :func:`worker_scaling` (without its parallel efficiency), from
    the study's COMPLETE trials at ``url`` and the workers' report files ``outs``."""
    reports = [json.loads(Path(out).read_text()) for out in outs]
    ostudy, _ = open_study(study, url)
    done = ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    n = len(done)
    evaluation = [TrialRecord.from_trial(t).seconds_trial or 0.0 for t in done]
    storage = {kind: sum(r["storage"][kind][0] for r in reports) / max(1, n) for kind in STORAGE_KINDS}
    # From the first trial's start to the last one's end: the workers' start-up
    # (imports, opening the storage) is not throughput.
    ends = [t.datetime_complete for t in done if t.datetime_complete is not None]
    starts = [t.datetime_start for t in done if t.datetime_start is not None]
    span = (max(ends) - min(starts)).total_seconds() if ends and starts else wall
    return {
        "workers": k,
        "trials": n,
        "wall_seconds": wall,
        "trials_span_seconds": span,
        "trials_per_hour": 3600.0 * n / span,
        "seconds_trial_mean": sum(evaluation) / max(1, n),
        "cpu_seconds_per_trial": sum(r["cpu_seconds"] for r in reports) / max(1, n),
        "storage_seconds_per_trial": storage,
        "storage_calls_per_trial": {
            kind: sum(r["storage"][kind][1] for r in reports) / max(1, n) for kind in STORAGE_KINDS
        },
    }


def _restore_environment(previous: Mapping[str, str | None]) -> None:
    """Set each variable back to its ``previous`` value (None: unset)."""
    for key, value in previous.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def worker_scaling(
    workers: tuple[int, ...] = (1, 2, 4),
    trials_per_worker: int = 4,
    fidelity: str = "quick",
    progress: Any = None,
) -> dict[str, Any]:
    """Trials per hour of one study run by K worker processes (each ``K`` of ``workers``) on one
    PostgreSQL server (:func:`codesign.app.postgres.temporary_postgres`, a fresh database per K),
    each worker with one rollout thread (``CODESIGN_NTHREAD=1``) and the readout in process,
    ``trials_per_worker * K`` trials of the uniform S-D problem (random sampler) at ``fidelity``.

    For each K: the wall time from starting the workers to the last one done, trials per hour
    (over the span from the first trial's start to the last one's end, start-up excluded),
    the parallel efficiency ``tph(K) / (K tph(K_min))`` (K_min the smallest K run), the mean
    evaluation time of a trial (``seconds_trial``; on a machine with fewer cores than K workers it
    grows with K), and the seconds per trial each worker spent in the storage path: reads,
    writes, heartbeats (a thread of its own, beside the trial) and artifact uploads; where these
    grow with K while the evaluation does not, the storage serializes the workers.
    ``progress`` is called with a line after each K."""
    from codesign.app.postgres import temporary_postgres

    fidelity = resolve_fidelity(fidelity).name  # before the server starts
    rows: list[dict[str, Any]] = []
    previous = {k: os.environ.get(k) for k in ("CODESIGN_NTHREAD", "CODESIGN_ARTIFACTS")}
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp, temporary_postgres() as database:
        os.chdir(tmp)
        try:
            for k in workers:
                name = f"workers_{k}"
                url = database(name)
                path = Path(tmp) / f"{name}.toml"
                path.write_text(_study_text(name, "random", trials_per_worker * k, 0, 15, fidelity=fidelity))
                study = load_study(path)
                open_study(study, url)  # the schema and the study, before the workers race to
                os.environ["CODESIGN_NTHREAD"] = "1"  # inherited by the workers
                os.environ["CODESIGN_ARTIFACTS"] = str(Path(tmp) / f"artifacts_{k}")
                outs = [str(Path(tmp) / f"{name}_{i}.json") for i in range(k)]
                wall = _run_workers(k, path, url, outs)
                rows.append(_scaling_row(k, study, url, outs, wall))
                if progress is not None:
                    progress(f"{k} workers: {rows[-1]['trials']} trials in {wall:.1f} s")
        finally:
            os.chdir(old)
            _restore_environment(previous)
    base = rows[0]["trials_per_hour"] / rows[0]["workers"]
    for row in rows:
        row["parallel_efficiency"] = row["trials_per_hour"] / (row["workers"] * base)
    return {
        "fidelity": fidelity,
        "cores": os.cpu_count(),
        "trials_per_worker": trials_per_worker,
        "runs": rows,
    }


def worker_scaling_table(result: Mapping[str, Any]) -> str:
    """The text of :func:`worker_scaling`'s ``result``: one row per worker count (trials per
    hour, parallel efficiency, evaluation and CPU seconds per trial, and the storage path's
    seconds per trial by kind)."""
    from codesign.app.tables import table

    header = ["workers", "trials", "trials/h", "efficiency", "s/trial", "CPU s/trial"]
    header += [f"{kind} s/trial" for kind in STORAGE_KINDS]
    rows = [
        [r["workers"], r["trials"], round(r["trials_per_hour"]), round(r["parallel_efficiency"], 2)]
        + [round(r["seconds_trial_mean"], 2), round(r["cpu_seconds_per_trial"], 2)]
        + [round(r["storage_seconds_per_trial"][kind], 4) for kind in STORAGE_KINDS]
        for r in result["runs"]
    ]
    title = (
        f"{result['fidelity']} fidelity, {result['cores']} cores, "
        f"{result['trials_per_worker']} trials per worker"
    )
    return f"{title}\n{table(header, rows)}"
