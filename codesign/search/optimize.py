"""``codesign optimize``: run a study to its trial budget on any Optuna storage.

Every evaluation is an Optuna trial: parameters, then LP, HM, objective, ESP index,
silhouette max, timings and the fidelity as user attributes, the MJCF and the metrics JSON as
artifacts (a file-system artifact store beside the SQLite file). A diverging simulation is a
FAIL trial with its reason, and the study goes on. The budget is a total: a finished study
evaluates nothing more, an interrupted one only what is missing; trials left RUNNING by a killed
worker are failed by the heartbeat and retried. Several ``codesign optimize`` processes (on one
machine with ``--n-jobs``, or on many machines through one PostgreSQL URL) share a study.

The heartbeat of a running trial is written every ``HEARTBEAT_S`` = 10 s; a trial whose
heartbeat is older than ``GRACE_S`` = 30 s is failed and retried by the next worker. The
environment variables ``CODESIGN_HEARTBEAT_S`` and ``CODESIGN_GRACE_S`` (seconds, read when the
storage is opened) override both, e.g. for tests that kill a worker.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.trial import FrozenTrial, TrialState

from codesign.exceptions import CodesignError
from codesign.score.evaluate import SCORE_KEYS, evaluate
from codesign.search.cmaes import PycmaSampler, distributions
from codesign.search.study import HARDWARE_METRICS, OBJECTIVE_KEYS, Study

__all__ = ["default_storage", "open_study", "run_worker", "optimize", "best_summary", "RUNS_DIR"]

RUNS_DIR = Path("runs")
HEARTBEAT_S = 10
GRACE_S = 30


def default_storage(study: Study) -> str:
    folder = RUNS_DIR / study.name
    folder.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{folder / 'study.db'}"


def _seconds(variable: str, default: int) -> int:
    value = os.environ.get(variable, "")
    if not value:
        return default
    try:
        seconds = int(value)
    except ValueError:
        seconds = 0
    if seconds < 1:
        raise CodesignError(f"{variable}={value!r}: expected a whole number of seconds >= 1")
    return seconds


def _storage(url: str) -> optuna.storages.BaseStorage:
    import sqlalchemy.exc

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # Workers started at the same moment on a new database race to create its tables ("already
    # exists" or a unique constraint fails in one of them); the loser finds them made next time.
    for attempt in range(5):
        try:
            return optuna.storages.RDBStorage(
                url,
                engine_kwargs={"connect_args": {"timeout": 60}} if url.startswith("sqlite") else None,
                heartbeat_interval=_seconds("CODESIGN_HEARTBEAT_S", HEARTBEAT_S),
                grace_period=_seconds("CODESIGN_GRACE_S", GRACE_S),
                heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3),
            )
        except (
            sqlalchemy.exc.IntegrityError,
            sqlalchemy.exc.OperationalError,
            sqlalchemy.exc.ProgrammingError,
        ):
            if attempt == 4:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def _distributions(study: Study) -> dict[str, BaseDistribution]:
    out: dict[str, BaseDistribution] = {}
    numeric = [p for p in study.parameters if p.kind != "categorical"]
    out.update(distributions(numeric))
    for p in study.parameters:
        if p.kind == "categorical":
            out[p.name] = CategoricalDistribution(list(p.choices))
    return {p.name: out[p.name] for p in study.parameters}


def _sampler(study: Study) -> optuna.samplers.BaseSampler:
    o, seed = dict(study.sampler_options), study.seed
    if study.constraints:
        o["constraints_func"] = _constraints_func
    if study.sampler == "tpe":
        sampler: optuna.samplers.BaseSampler = optuna.samplers.TPESampler(seed=seed, **o)
    elif study.sampler == "nsga2":
        sampler = optuna.samplers.NSGAIISampler(seed=seed, **o)
    elif study.sampler == "gp":
        sampler = optuna.samplers.GPSampler(seed=seed, **o)
    elif study.sampler == "random":
        sampler = optuna.samplers.RandomSampler(seed=seed)
    elif study.sampler == "grid":
        sampler = optuna.samplers.GridSampler({p.name: p.grid() for p in study.parameters}, seed=seed)
    else:
        sampler = PycmaSampler(study.parameters, seed=seed, **o)
    return _seeded_per_trial(sampler, seed)


def _constraints_func(trial: FrozenTrial) -> list[float]:
    """The violations each trial recorded (<= 0 is feasible); unevaluated trials violate."""
    return list(trial.user_attrs.get("constraint_violations", [1.0]))


def _reseed(obj: Any, entropy: list[int], seen: set[int]) -> None:
    """Reseed every random state held by a sampler (and by the samplers it holds)."""
    if id(obj) in seen:
        return
    seen.add(id(obj))
    for i, value in enumerate(vars(obj).values()):
        state = int(np.random.SeedSequence([*entropy, i]).generate_state(1)[0])
        if isinstance(value, np.random.RandomState):
            value.seed(state)
        elif isinstance(value, optuna.samplers.BaseSampler):
            _reseed(value, [*entropy, i], seen)
        elif isinstance(getattr(value, "rng", None), np.random.RandomState):  # Optuna's LazyRandomState
            value.rng.seed(state)


def _seeded_per_trial(sampler: optuna.samplers.BaseSampler, seed: int) -> optuna.samplers.BaseSampler:
    """Draw each trial's random numbers from (study seed, trial number), not from a per-process
    stream: every worker starts from the same seed, so per-process streams would make two workers
    propose the same points (each point evaluated once per worker). One worker stays reproducible:
    the same seed gives the same trials."""
    before_trial = sampler.before_trial

    def seeded_before_trial(ostudy: optuna.Study, trial: FrozenTrial) -> None:
        _reseed(sampler, [seed, trial.number], set())
        before_trial(ostudy, trial)

    sampler.before_trial = seeded_before_trial  # type: ignore[method-assign]
    return sampler


def open_study(study: Study, storage_url: str | None = None) -> tuple[optuna.Study, str]:
    """Create or load the Optuna study (same name, same storage)."""
    url = storage_url or default_storage(study)
    storage = _storage(url)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    ostudy = optuna.create_study(
        study_name=study.name,
        storage=storage,
        sampler=_sampler(study),
        directions=study.directions,
        load_if_exists=True,
    )
    keys = OBJECTIVE_KEYS[study.objective]
    ostudy.set_metric_names(list(keys) if len(keys) > 1 else [study.objective])
    return ostudy, url


def _suggest(trial: optuna.Trial, name: str, dist: BaseDistribution) -> Any:
    if isinstance(dist, FloatDistribution):
        return trial.suggest_float(name, dist.low, dist.high, log=dist.log)
    if isinstance(dist, IntDistribution):
        return trial.suggest_int(name, dist.low, dist.high, log=dist.log)
    assert isinstance(dist, CategoricalDistribution)
    return trial.suggest_categorical(name, dist.choices)


def _counted(trials: list[FrozenTrial]) -> int:
    """Trials that use up the budget: finished ones (a divergence is a result too) and ones in
    flight. Stale trials failed by the heartbeat (no ``fail_reason``) are retried, so they do not
    count; neither do trials pruned because the budget was already used."""
    n = 0
    for t in trials:
        if t.state in (TrialState.COMPLETE, TrialState.RUNNING):
            n += 1
        elif t.state == TrialState.FAIL and "fail_reason" in t.user_attrs:
            n += 1
    return n


def _values(study: Study, ev: Any) -> list[float]:
    return [float(getattr(ev, key)) for key in OBJECTIVE_KEYS[study.objective]]


def _artifact_store(url: str) -> optuna.artifacts.FileSystemArtifactStore | None:
    if url.startswith("sqlite:///"):
        folder = Path(url.removeprefix("sqlite:///")).parent / "artifacts"
    else:
        folder = Path(os.environ.get("CODESIGN_ARTIFACTS", RUNS_DIR / "artifacts"))
    folder.mkdir(parents=True, exist_ok=True)
    return optuna.artifacts.FileSystemArtifactStore(str(folder))


def _evaluate_trial(
    study: Study, ostudy: optuna.Study, trial: optuna.Trial, store: Any, nthread_jobs: int
) -> list[float]:
    from codesign.sim.model import export_mjcf

    morph = study.morphology(trial.params)
    fidelity = replace(study.fidelity, n_jobs=nthread_jobs)
    ev = evaluate(morph, fidelity, analyses=study.analyses)
    summary = ev.to_json()
    for key in (*SCORE_KEYS, "esp_index", "silhouette_max", "noise_enabled", "peak_force_vertical_N",
                "chance", "collision_time_s", "haptic_memory_precontact", "memory_window_contact_fraction",
                "seconds_simulation", "seconds_readout", *ev.extras):  # fmt: skip
        trial.set_user_attr(key, summary[key])
    trial.set_user_attr("fidelity", summary["fidelity"])
    if any(c.metric in HARDWARE_METRICS for c in study.constraints):
        from codesign.parts.mapping import buildability

        summary.update(buildability(morph))  # map the design to real parts (codesign.parts)
        for key in HARDWARE_METRICS:
            trial.set_user_attr(key, summary[key])
    if study.constraints:
        trial.set_user_attr(
            "constraint_violations", [c.violation(summary[c.metric]) for c in study.constraints]
        )
    if store is not None:
        with tempfile.TemporaryDirectory() as tmp:
            paths = export_mjcf(morph, Path(tmp) / "mjcf")
            metrics = Path(tmp) / "metrics.json"
            metrics.write_text(json.dumps(summary))
            extra = []
            if "series" in study.analyses:
                extra.append(Path(tmp) / "series.npz")
                np.savez_compressed(extra[0], **ev.series())
            for p in (*paths, metrics, *extra):
                optuna.artifacts.upload_artifact(artifact_store=store, file_path=str(p), study_or_trial=trial)
    return _values(study, ev)


def run_worker(
    study: Study,
    storage_url: str | None = None,
    *,
    n_jobs_readout: int = 1,
    progress: Callable[[str], None] | None = None,
) -> int:
    """Evaluate trials until the study's total budget is used up; returns how many this worker
    evaluated. Runs Optuna's own ``Study.optimize`` loop, which keeps the heartbeat of each
    running trial and fails (then retries) trials whose worker died."""
    ostudy, url = open_study(study, storage_url)
    store = _artifact_store(url)
    dists = _distributions(study)
    done_here = 0

    def objective(trial: optuna.Trial) -> list[float] | float:
        nonlocal done_here
        trials = ostudy.get_trials(deepcopy=False)
        # The budget is a total over every worker: this trial counts itself as RUNNING.
        if _counted(trials) > study.n_trials:
            ostudy.stop()
            raise optuna.TrialPruned("budget used up by other workers")
        if study.sampler == "grid" and _grid_point_taken(trials, trial.number):
            raise optuna.TrialPruned("grid point taken by another worker")
        for name, dist in dists.items():
            _suggest(trial, name, dist)
        t0 = time.perf_counter()
        try:
            values = _evaluate_trial(study, ostudy, trial, store, n_jobs_readout)
        except CodesignError as exc:  # a diverged simulation or an unbuildable design
            trial.set_user_attr("fail_reason", str(exc))
            raise
        finally:
            done_here += 1
            trial.set_user_attr("seconds_trial", time.perf_counter() - t0)
        return values if len(values) > 1 else values[0]

    def used_up(trials: list[FrozenTrial]) -> bool:
        return _counted(trials) >= study.n_trials or (
            study.sampler == "grid" and _grid_exhausted(study, trials)
        )

    def stop_at_budget(s: optuna.Study, t: FrozenTrial) -> None:
        trials = s.get_trials(deepcopy=False)
        if progress is not None and t.state != TrialState.PRUNED:
            progress(_progress_line(study, s, t.user_attrs.get("seconds_trial", 0.0)))
        if used_up(trials):
            s.stop()

    # Trials RUNNING when the budget looks used up may belong to a dead worker (kill -9): wait
    # until they finish or their heartbeat lapses (then they are failed, retried and run here).
    # Trials of live workers keep their heartbeat; after one grace period they are left to them.
    heartbeat, grace = _seconds("CODESIGN_HEARTBEAT_S", HEARTBEAT_S), _seconds("CODESIGN_GRACE_S", GRACE_S)
    deadline = None
    while True:
        trials = ostudy.get_trials(deepcopy=False)
        if not used_up(trials):
            ostudy.optimize(
                objective, callbacks=[stop_at_budget], catch=(CodesignError,), gc_after_trial=False
            )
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
    return done_here


def _grid_point_taken(trials: list[FrozenTrial], number: int) -> bool:
    """Whether a trial numbered below ``number`` holds the same grid point and counts (finished
    with a result, or running). Optuna's grid sampler gives trial k the k-th point, but two workers
    that start trials at the same moment near the end of the grid may both be handed the last
    point; the later trial then gives way."""
    mine = next((t for t in trials if t.number == number), None)
    if mine is None or "grid_id" not in mine.system_attrs:
        return False
    return any(
        t.number < number and t.system_attrs.get("grid_id") == mine.system_attrs["grid_id"] and _counted([t])
        for t in trials
    )


def _grid_exhausted(study: Study, trials: list[FrozenTrial]) -> bool:
    size = 1
    for p in study.parameters:
        size *= len(p.grid())
    return _counted(trials) >= size


def _progress_line(study: Study, ostudy: optuna.Study, seconds: float) -> str:
    trials = ostudy.get_trials(deepcopy=False)
    n = _counted(trials)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    if len(study.directions) > 1:
        best = f"Pareto set {len(ostudy.best_trials)}" if complete else "no result yet"
    else:
        best = f"best {max(t.values[0] for t in complete):.4f}" if complete else "no result yet"
    failed = sum(1 for t in trials if t.state == TrialState.FAIL and "fail_reason" in t.user_attrs)
    width = 24
    filled = int(width * min(n, study.n_trials) / study.n_trials)
    bar = "#" * filled + "." * (width - filled)
    done = min(n, study.n_trials)
    return f"[{bar}] {done}/{study.n_trials} trials, {best}, {failed} failed, {seconds:.1f} s/trial"


def best_summary(study: Study, ostudy: optuna.Study) -> dict[str, Any]:
    """The best trial (single objective) or the Pareto set, as a JSON-ready dict."""
    complete = ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    counts = {
        s.name.lower(): sum(1 for t in ostudy.get_trials(deepcopy=False) if t.state == s) for s in TrialState
    }

    def row(t: FrozenTrial) -> dict[str, Any]:
        keep = (
            *("learning_performance", "haptic_memory", "objective", "objective_se"),
            *("information_objective", "information_objective_se", "esp_index", "silhouette_max"),
        )
        return {
            "number": t.number,
            "params": t.params,
            "values": t.values,
            **{k: t.user_attrs.get(k) for k in keep},
        }

    # Only feasible trials (every constraint violation <= 0) can be best or on the front.
    feasible = [t for t in complete if all(v <= 0 for v in t.user_attrs.get("constraint_violations", []))]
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
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run ``n_jobs`` workers (processes) on the study until its budget is used; summary."""
    url = storage_url or default_storage(study)
    open_study(study, url)  # create it once before workers race to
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
                delayed(run_worker)(study, url, n_jobs_readout=1, progress=_stderr) for _ in range(n_jobs)
            )
        finally:
            if previous is None:
                os.environ.pop("CODESIGN_NTHREAD", None)
            else:
                os.environ["CODESIGN_NTHREAD"] = previous
    ostudy, _ = open_study(study, url)
    return best_summary(study, ostudy)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
