"""``codesign bench simulation``: throughput of the acquisition path against its two yardsticks.

All three run the same design for the same simulated time in one process: the acquisition
(:func:`codesign.sim.simulate.acquire`), a plain Python ``mj_step`` loop recording the same sensors,
and one bare :func:`mujoco.rollout` call with nothing around it (the practical limit).
:func:`designs_per_hour` measures what a user waits for: whole trials of a study, before and
after the savings (adaptive washout, reuse of stored results), in one run.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.app.convergence_bench import CONVERGENCE_SCORES
from codesign.design.changes import with_changes
from codesign.design.spec import Morphology, read_number
from codesign.sim.model import BuiltModel, build
from codesign.sim.simulate import acquire, control_signal, initial_states

if TYPE_CHECKING:
    from optuna.trial import FrozenTrial

__all__ = [
    "bench_simulation",
    "bench_readout",
    "readout_strength",
    "designs_per_hour",
    "designs_per_hour_tables",
]

#: Bodies of the readout-strength sweep (S [Nm/rad], D [Nms/rad]): flex, proper, rigid and
#: high viscoelasticity of the paper's grid (levels 3/3, 5/5, 9/8, 14/14).
STRENGTH_BODIES: dict[str, tuple[float, float]] = {
    "flex": (0.3024, 0.0504),
    "proper": (0.6325, 0.0935),
    "rigid": (2.7666, 0.3209),
    "high": (17.5, 1.5),
}
#: Inverse L2 strengths C of the sweep (scikit-learn's convention).
STRENGTH_C: tuple[float, ...] = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)


#: What the acquisition rolls out, for its yardsticks: one model per class-state (nbatch,), the
#: initial states (nbatch x nstate) and the control signal (1 x nstep x 1).
_RolloutBatch = tuple[list[mujoco.MjModel], np.ndarray, np.ndarray]


def _best_seconds(fn: Callable[[], object], n: int) -> float:
    """The shortest wall time [s] of ``n`` calls of ``fn``."""
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _rollout_inputs(morph: Morphology, built: BuiltModel, n_classes: int, n_periods: int) -> _RolloutBatch:
    """The :data:`_RolloutBatch` of ``n_classes`` x the spec's initial states, ``n_periods``
    periods without washout."""
    n_states = morph.acquisition.n_initial_states
    steps = n_periods * morph.samples_per_period * morph.acquisition.substeps
    states, _ = initial_states(built, replace(morph.acquisition, n_periods=n_periods, n_washout=0))
    init = np.tile(states, (n_classes, 1))
    models = [built.models[c] for c in range(n_classes) for _ in range(n_states)]
    control = control_signal(morph, np.arange(steps) * built.models[0].opt.timestep).reshape(1, steps, 1)
    return models, init, control


def _acquisition_and_rollout_seconds(
    morph: Morphology, built: BuiltModel, n_classes: int, n_periods: int, repeat: int, nthread: int,
    batch: _RolloutBatch,
) -> tuple[float, float, float]:  # fmt: skip
    """Best of ``repeat`` wall times [s] of the acquisition, of the same with the noise model off
    (the paper's idealized sensors, exact input) and of one bare rollout of ``batch`` (its
    :func:`_rollout_inputs`) on ``nthread`` threads."""
    models, init, control = batch
    nbatch, steps = len(models), control.shape[1]
    datas = [mujoco.MjData(built.models[0]) for _ in range(nthread)]
    state = np.empty((nbatch, steps, init.shape[1]))
    sensordata = np.empty((nbatch, steps, built.models[0].nsensordata))
    acq_times, bare_times, quiet_times = [], [], []
    quiet = with_changes(morph, {"noise.enabled": False})
    quiet_built = replace(built, morphology=quiet)
    with mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0) as runner:
        # Interleaved rounds, so that a slow spell of this shared machine hits both alike.
        for _ in range(repeat):
            acq_times.append(
                _best_seconds(
                    lambda: acquire(morph, n_classes=n_classes, n_periods=n_periods, built=built), 1
                )
            )
            quiet_times.append(
                _best_seconds(
                    lambda: acquire(quiet, n_classes=n_classes, n_periods=n_periods, built=quiet_built), 1
                )
            )
            bare_times.append(
                _best_seconds(
                    lambda: runner.rollout(models, datas, init, control, state=state, sensordata=sensordata),
                    1,
                )
            )
    return min(acq_times), min(quiet_times), min(bare_times)


def _python_loop_seconds(batch: _RolloutBatch, repeat: int) -> float:
    """Best of ``repeat`` wall times [s] of a plain Python ``mj_step`` loop over ``batch`` (its
    :func:`_rollout_inputs`), one trajectory per class-state serially (as a plain script would),
    recording the sensors; timed on two trajectories at most and scaled to the batch."""
    models, init, control = batch
    nbatch, steps = len(models), control.shape[1]
    loop_batches = min(nbatch, 2)

    def python_loop() -> None:
        for b in range(loop_batches):
            m = models[b]
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, init[b], mujoco.mjtState.mjSTATE_FULLPHYSICS)
            out = np.empty((steps, m.nsensordata))
            u = control[0, :, 0]
            for k in range(steps):
                d.ctrl[0] = u[k]
                mujoco.mj_step(m, d)
                out[k] = d.sensordata

    return _best_seconds(python_loop, repeat) * nbatch / loop_batches


def bench_simulation(
    morph: Morphology, *, n_classes: int = 3, n_periods: int = 4, repeat: int = 3
) -> dict[str, float]:
    """Steps per second of acquisition, Python loop and bare rollout (best of ``repeat``).

    The batch is ``n_classes`` x the spec's initial states, ``n_periods`` periods each."""
    built = build(morph)
    nbatch = n_classes * morph.acquisition.n_initial_states
    steps = n_periods * morph.samples_per_period * morph.acquisition.substeps
    total = nbatch * steps
    nthread = os.cpu_count() or 1
    batch = _rollout_inputs(morph, built, n_classes, n_periods)
    t_acq, t_quiet, t_bare = _acquisition_and_rollout_seconds(
        morph, built, n_classes, n_periods, repeat, nthread, batch
    )
    t_loop = _python_loop_seconds(batch, repeat)
    return {
        "steps_per_second_acquisition": total / t_acq,
        "steps_per_second_python_loop": total / t_loop,
        "steps_per_second_bare_rollout": total / t_bare,
        "ratio_acquisition_vs_bare_rollout": t_bare / t_acq,
        "ratio_acquisition_vs_python_loop": t_loop / t_acq,
        # > 0.95: the noise model costs less than 5 % of the acquisition.
        "ratio_noise_on_vs_off": t_quiet / t_acq,
        "noise_enabled": morph.noise.enabled,
        "n_steps": total,
        "n_threads": nthread,
    }


def bench_readout(
    morph: Morphology, fidelity: str = "paper", n_reference_combinations: int = 1
) -> dict[str, Any]:
    """Readout time vs simulation time of one evaluation, and vs a plain scikit-learn reference.

    The simulation and the fast readout run exactly as :func:`codesign.score.evaluate.evaluate` does.
    The reference (a ``StandardScaler`` + ``LogisticRegression`` pipeline fitted per interval)
    runs ``n_reference_combinations`` held-out combinations; its time is scaled to the full count,
    and the accuracy difference is the largest gap between its mean curve and the fast readout's
    on the same combinations (``accuracy_difference_vs_reference``; its mean over the intervals
    ``accuracy_difference_mean_vs_reference``): one held-out trial near a decision boundary
    that flips between the two solvers moves one interval by one prediction."""
    from codesign.readout import accuracy as readout
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity

    fid = resolve_fidelity(fidelity)
    m = apply_fidelity(morph, fid)
    t = time.perf_counter()
    rec = acquire(m)
    seconds_simulation = time.perf_counter() - t
    t = time.perf_counter()
    readout.accuracy_curve(rec.data, fid.readout)  # timed only: the full evaluation readout
    seconds_readout = time.perf_counter() - t
    k = min(n_reference_combinations, fid.n_combinations)
    # Same k combinations for both (the seeded draw depends on the count, so draw k for both).
    settings_k = replace(fid.readout, n_combinations=k)
    t = time.perf_counter()
    ref = readout.reference_accuracy_curve(
        rec.data, replace(settings_k, tol=readout.REFERENCE_TOL, max_iter=readout.REFERENCE_MAX_ITER)
    )
    seconds_reference = (time.perf_counter() - t) * fid.n_combinations / k
    fast_k = readout.accuracy_curve(rec.data, settings_k)
    gap = np.abs(fast_k.mean - ref.mean)
    diff = float(gap.max())
    return {
        "readout_fidelity": fid.name,
        "seconds_simulation": seconds_simulation,
        "seconds_readout": seconds_readout,
        "seconds_readout_reference": seconds_reference,
        "ratio_readout_vs_simulation": seconds_readout / seconds_simulation,
        "accuracy_difference_vs_reference": diff,
        "accuracy_difference_mean_vs_reference": float(gap.mean()),
        "reference_combinations_run": k,
    }


def readout_strength(
    morph: Morphology,
    fidelity: str = "reduced",
    strengths: tuple[float, ...] = STRENGTH_C,
    bodies: dict[str, tuple[float, float]] | None = None,
) -> dict[str, object]:
    """The readout's L2 strength against the scores: one recording per body, every C on it.

    ``morph`` is the base design; each body sets its joints uniform at (S, D). For every body
    and C the scores of :func:`codesign.score.metrics.score_curve` (LP, HM, LP x HM, their information
    companions and standard errors). ``best_C`` maximizes the information objective averaged
    over the bodies (the held-out cross-entropy is what an L2 strength trades: overconfident
    models lose information, underfit ones accuracy); ``best_C_accuracy`` maximizes mean LP x HM.
    """
    from codesign.design.changes import with_changes
    from codesign.readout import accuracy as readout
    from codesign.score import metrics
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity

    fid = resolve_fidelity(fidelity)
    bodies = STRENGTH_BODIES if bodies is None else bodies
    rows: dict[str, list[dict[str, float]]] = {}
    for name, (stiffness, damping) in bodies.items():
        joints = {"layout": "uniform", "stiffness_Nm_per_rad": stiffness, "damping_Nms_per_rad": damping}
        body = apply_fidelity(with_changes(morph, {"joints": joints}, f"<{name}>"), fid)
        rec = acquire(body)
        rows[name] = []
        for c in strengths:
            curve = readout.accuracy_curve(rec.data, replace(fid.readout, C=c))
            sc = metrics.score_curve(
                curve, rec.data.shape[0], body.input.period_s, fid.delta_t, body.sensors.sampling_rate_Hz
            )
            rows[name].append({"C": c, **{k: float(getattr(sc, k)) for k in sc._fields if "curve" not in k}})

    def mean_of(key: str) -> list[float]:
        return [float(np.mean([rows[b][i][key] for b in rows])) for i in range(len(strengths))]

    info, acc = mean_of("information_objective"), mean_of("objective")
    return {
        "fidelity": fid.name,
        "noise_enabled": morph.noise.enabled,
        "bodies": {k: list(v) for k, v in bodies.items()},
        "C": list(strengths),
        "mean_information_objective": info,
        "mean_objective": acc,
        "best_C": strengths[int(np.argmax(info))],
        "best_C_accuracy": strengths[int(np.argmax(acc))],
        "rows": rows,
    }


#: The study whose five bodies (low, flex, proper, rigid, high; A = 90 deg, T = 1 s) the
#: designs-per-hour benchmark evaluates: a mix from the flexible bodies, which never forget
#: their initial state within the washout, to the stiff ones, which do within two periods.
DESIGNS_STUDY = Path(__file__).resolve().parents[2] / "studies/paper/bodies.toml"
DESIGNS_BODIES: tuple[str, ...] = ("low", "flex", "proper", "rigid", "high")
DESIGNS_INPUT = "rapid"
#: What the scores table compares between the two columns (each with its standard error): the
#: scores the time-step study compares too.
SCORE_CHECK_KEYS: tuple[str, ...] = CONVERGENCE_SCORES


def _bench_study(
    folder: Path, preset: str, column: str, tolerance: float, n_trials: int, overrides: dict[str, Any]
) -> Path:
    """A study file extending :data:`DESIGNS_STUDY` at ``preset`` with the washout ``tolerance``
    and the fidelity ``overrides`` (numbers)."""
    path = folder / f"dph_{preset}_{column}.toml"
    more = "".join(f"{k} = {v!r}\n" for k, v in overrides.items())
    path.write_text(
        f'extends = "{DESIGNS_STUDY.as_posix()}"\nfidelity = "{preset}"\nn_trials = {n_trials}\n'
        f"analyses = []\n[fidelity_overrides]\nwashout_tolerance = {tolerance!r}\n{more}"
    )
    return path


def _trial_row(t: FrozenTrial) -> dict[str, Any]:
    """What the benchmark reads of one finished trial: its wall time [s] (Optuna's start to
    complete: the evaluation, the record, the artifacts and every storage write of the trial),
    the simulation split into washout and kept periods (in proportion to the periods simulated:
    every period costs the rollout the same), the readout, the rest, and the scores."""
    from codesign.store.record import TrialRecord

    record = TrialRecord.from_trial(t)
    assert t.datetime_start is not None and t.datetime_complete is not None
    seconds = (t.datetime_complete - t.datetime_start).total_seconds()
    fid = record.fidelity or {}
    washout = int(record.washout_periods or 0)
    n_keep = int(fid.get("n_periods", 0)) - int(fid.get("n_washout", 0))
    reused = record.reused_trial is not None
    simulation = 0.0 if reused else float(record.seconds_simulation or 0.0)
    readout = 0.0 if reused else float(record.seconds_readout or 0.0)
    share = washout / (washout + n_keep) if washout + n_keep else 0.0
    return {
        "body": t.params.get("body"),
        "seconds": seconds,
        "simulation_washout_s": simulation * share,
        "simulation_kept_s": simulation * (1 - share),
        "readout_s": readout,
        "rest_s": seconds - simulation - readout,
        "washout_periods": washout,
        "reused": reused,
        **{k: record.get(k) for k in SCORE_CHECK_KEYS},
        **{f"{k}_se": record.get(f"{k}_se") for k in SCORE_CHECK_KEYS},
    }


def _column(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Designs per hour and the mean split [s] of a pass over the bodies."""
    n = len(rows)
    total = sum(r["seconds"] for r in rows)
    out: dict[str, Any] = {"designs_per_hour": 3600.0 * n / total, "seconds_per_design": total / n}
    for key in ("simulation_washout_s", "simulation_kept_s", "readout_s", "rest_s", "washout_periods"):
        out[key] = sum(r[key] for r in rows) / n
    return out


def designs_per_hour(
    presets: tuple[str, ...] = ("quick", "reduced", "paper"),
    *,
    bodies: tuple[str, ...] = DESIGNS_BODIES,
    overrides: dict[str, Any] | None = None,
    adaptive_washout: bool = True,
    cache: bool = True,
    washout_tolerance: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Designs per hour at each fidelity preset, before (fixed washout, every trial simulated)
    and after (the savings: adaptive washout, reuse of a stored result), in one run.

    Each column is a real study through the optimize path (:func:`codesign.search.optimize.run_worker`,
    the readout on every core) on a temporary SQLite storage: the five bodies of
    :data:`DESIGNS_STUDY` at A = 90 deg, T = 1 s, each proposed twice (enqueued: the second pass
    is a grid replayed, a restart, CMA-ES resampling a point). The two columns run trial by
    trial in turn, so that a slow spell of a shared machine hits both alike. ``designs_per_hour``
    is the first pass (every design new), ``trials_per_hour_with_repeats`` both passes.
    ``adaptive_washout`` / ``cache`` False turn one saving off in the "after" column;
    ``washout_tolerance`` is the adaptive washout's (default: the preset's if it has one, else
    :data:`codesign.score.fidelity.ADAPTIVE_WASHOUT_TOLERANCE`). ``scores`` compares the first
    pass's scores of the two columns, with the "before" column's standard errors. ``bodies``
    (names of the study's ``body`` presets) and fidelity ``overrides`` (numbers) shrink the
    benchmark for tests.

    Raises:
      SpecError: an unknown preset, a ``washout_tolerance`` outside [0, 1], before anything runs."""
    import tempfile

    import optuna

    from codesign.score.fidelity import ADAPTIVE_WASHOUT_TOLERANCE, resolve_fidelity
    from codesign.search.optimize import open_study, run_worker
    from codesign.search.study import load_study

    presets = tuple(resolve_fidelity(p).name for p in presets)  # every name checked first
    if washout_tolerance is not None:
        read_number("--washout-tolerance", "washout_tolerance", washout_tolerance, low=0.0, high=1.0)
    say = progress or (lambda text: None)
    n = len(bodies)
    result: dict[str, Any] = {
        "bodies": list(bodies),
        "adaptive_washout": adaptive_washout,
        "cache": cache,
    }
    with tempfile.TemporaryDirectory(prefix="codesign-bench-") as tmp:
        folder = Path(tmp)
        for preset in presets:
            fid = resolve_fidelity(preset, overrides)
            tolerance = washout_tolerance or fid.washout_tolerance or ADAPTIVE_WASHOUT_TOLERANCE
            columns = {
                "before": (0.0, False),
                "after": (tolerance if adaptive_washout else 0.0, cache),
            }
            studies = {}
            for column, (tol, _) in columns.items():
                path = _bench_study(folder, preset, column, tol, 2 * n, dict(overrides or {}))
                url = f"sqlite:///{(folder / f'{preset}_{column}.db').as_posix()}"
                ostudy, _ = open_study(load_study(path), url)
                for _ in range(2):
                    for body in bodies:
                        ostudy.enqueue_trial({"body": body, "input": DESIGNS_INPUT})
                studies[column] = (path, url)
            for k in range(1, 2 * n + 1):
                for column, (_, reuse) in columns.items():
                    path, url = studies[column]
                    say(f"{preset}: {column}, trial {k} of {2 * n}")
                    run_worker(load_study(path, n_trials=k), url, n_jobs_readout=-1, reuse=reuse)
            rows = {}
            for column, (path, url) in studies.items():
                ostudy, _ = open_study(load_study(path), url)
                trials = sorted(
                    ostudy.get_trials(states=(optuna.trial.TrialState.COMPLETE,)), key=lambda t: t.number
                )
                rows[column] = [_trial_row(t) for t in trials]
            out: dict[str, Any] = {"washout_tolerance": columns["after"][0], "n_washout": fid.n_washout}
            out.update(_compare_columns(rows, n))
            result[preset] = out
    return result


def _compare_columns(rows: dict[str, list[dict[str, Any]]], n: int) -> dict[str, Any]:
    """The two columns of one preset from their trials' rows (``n`` bodies, each twice): each
    column's :func:`_column` of the first pass with the trials per hour over both passes and the
    mean seconds of a repeated design, how many repeated designs reused a stored result, the
    after/before ratios and the scores table."""
    out: dict[str, Any] = {}
    for column, r in rows.items():
        out[column] = _column(r[:n])
        out[column]["trials_per_hour_with_repeats"] = 3600.0 * len(r) / sum(x["seconds"] for x in r)
        out[column]["repeat_seconds"] = sum(x["seconds"] for x in r[n:]) / max(1, len(r) - n)
        out[column]["repeats_reused"] = sum(bool(x["reused"]) for x in r[n:])
    out["ratio_designs_per_hour"] = out["after"]["designs_per_hour"] / out["before"]["designs_per_hour"]
    out["ratio_trials_per_hour_with_repeats"] = (
        out["after"]["trials_per_hour_with_repeats"] / out["before"]["trials_per_hour_with_repeats"]
    )
    out["scores"] = _score_table(rows["before"][:n], rows["after"][:n])
    return out


def _score_table(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per body and score: the two columns' values, the "before" column's standard error, and
    whether the difference is within it."""
    table = []
    for b, a in zip(before, after, strict=True):
        for key in SCORE_CHECK_KEYS:
            fixed, adaptive, se = b[key], a[key], b[f"{key}_se"]
            within = None if None in (fixed, adaptive, se) else abs(adaptive - fixed) <= se
            table.append(
                {
                    "body": b["body"],
                    "metric": key,
                    "before": fixed,
                    "after": adaptive,
                    "se": se,
                    "within_se": within,
                    "washout_before": b["washout_periods"],
                    "washout_after": a["washout_periods"],
                }
            )
    return table


def designs_per_hour_tables(result: dict[str, Any]) -> str:
    """The text of :func:`designs_per_hour`'s ``result``: per preset the two columns and their
    ratio (designs per hour, seconds per design and its split, mean washout, trials per hour with
    every design proposed twice and the seconds of a repeated one), then each preset's scores."""
    from codesign.app.tables import table

    split = ("simulation_washout_s", "simulation_kept_s", "readout_s", "rest_s", "washout_periods")
    header = ["preset", "column", "designs/h", "s/design", "washout s", "kept s", "readout s", "rest s"]
    header += ["washout", "trials/h (x2)", "repeat s"]
    presets = [k for k in result if isinstance(result[k], dict) and "before" in result[k]]
    rows: list[list[object]] = []
    for preset in presets:
        r = result[preset]
        for column in ("before", "after"):
            c = r[column]
            rows.append(
                [preset, column, round(c["designs_per_hour"]), round(c["seconds_per_design"], 2)]
                + [round(c[k], 2) for k in split]
                + [round(c["trials_per_hour_with_repeats"]), round(c["repeat_seconds"], 2)]
            )
        ratio = [preset, "ratio", round(r["ratio_designs_per_hour"], 2)] + ["-"] * (len(header) - 5)
        rows.append([*ratio, round(r["ratio_trials_per_hour_with_repeats"], 2), "-"])
    parts = [table(header, rows)]
    for preset in presets:
        parts.append(f"scores at {preset}: before (fixed washout) and after, the standard error of before")
        parts.append(
            table(
                ["body", "metric", "before", "after", "SE", "within SE", "washout before", "after"],
                [
                    [s["body"], s["metric"], s["before"], s["after"], s["se"], s["within_se"]]
                    + [s["washout_before"], s["washout_after"]]
                    for s in result[preset]["scores"]
                ],
            )
        )
    return "\n\n".join(parts)
