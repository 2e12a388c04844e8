"""Multi-fidelity search: rungs derived from a study's fidelity, Optuna's pruners on them, what a
pruned trial records, and the benchmarks ``codesign bench pruning`` / ``workers``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import optuna
import pytest
from optuna.trial import TrialState

from codesign.design.spec import load_morphology
from codesign.exceptions import SpecError
from codesign.score.evaluate import evaluate
from codesign.score.fidelity import FIDELITIES, apply_fidelity, max_rungs, rung_fidelities
from codesign.search import load_study, open_study, optimize
from codesign.search.adapter import first_pruning_step
from codesign.search.optimize import trial_counts
from codesign.sim.simulate import acquire
from codesign.store.record import TrialRecord, pruned_at_rung
from tests.conftest import ROOT, TINY
from tests.search.test_search import write_study

optuna.logging.set_verbosity(optuna.logging.WARNING)

S_AND_D_RANGE = """
[[parameters]]
name = "stiffness"
path = "joints.stiffness_Nm_per_rad"
low = 0.1
high = 17.5
log = true

[[parameters]]
name = "damping"
path = "joints.damping_Nms_per_rad"
low = 0.02
high = 1.5
log = true
"""


@pytest.fixture(autouse=True)
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # runs/ goes here


@pytest.mark.parametrize("preset", sorted(FIDELITIES))
@pytest.mark.parametrize("eta", [2, 3])
def test_rungs_rise_in_cost_to_the_study_fidelity(preset: str, eta: int) -> None:
    fid = FIDELITIES[preset]
    n_rungs = max_rungs(fid, eta)
    assert n_rungs >= 2
    rungs = rung_fidelities(fid, n_rungs, eta)
    assert rungs[-1] is fid  # the top rung IS the study's fidelity
    costs = [r.n_initial_states * r.n_periods for r in rungs]
    assert costs == sorted(set(costs))  # distinct, rising
    for r in rungs:
        assert 1 <= r.n_train < r.n_initial_states <= fid.n_initial_states
        assert r.n_washout == fid.n_washout < r.n_periods <= fid.n_periods
        assert (r.class_set, r.seed, r.delta_t, r.C) == (fid.class_set, fid.seed, fid.delta_t, fid.C)
    # Rung 0 aims at eta^-(R-1) of the cost: never above the next rung's aim.
    assert costs[0] <= costs[-1] * eta ** (2 - n_rungs) + 1e-9
    with pytest.raises(SpecError, match=f"expected at most {n_rungs} at fidelity"):
        rung_fidelities(fid, n_rungs + 1, eta)


def test_a_lower_rung_simulates_the_first_states_and_periods_of_the_top_rung() -> None:
    """Same initial states, same disturbances (noise on): a rung's recording is the top rung's
    first initial states and kept periods, so a rung's score is a subsample of the top's data."""
    morph = load_morphology(ROOT / "morphologies/uniform.toml")
    assert morph.noise.enabled
    fid = dataclasses.replace(FIDELITIES["quick"], n_periods=FIDELITIES["quick"].n_washout + 2)
    low, top = rung_fidelities(fid, 2, 3)
    assert (low.n_initial_states, low.n_periods - low.n_washout) == (2, 1)
    rec_low = acquire(apply_fidelity(morph, low), n_classes=2)
    rec_top = acquire(apply_fidelity(morph, top), n_classes=2)
    np.testing.assert_array_equal(rec_low.data, rec_top.data[:, :2, :1])


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        (
            '[pruner]\nname = "asha"\n',
            "pruner.name = 'asha': expected one of: successive_halving, hyperband, median",
        ),
        (
            '[pruner]\nname = "hyperband"\nn_warmup_steps = 1\n',
            "pruner.n_warmup_steps = 1: unknown option for hyperband; allowed: name, n_rungs, reduction_factor,"
            " bootstrap_count",
        ),
        (
            "pruner = 3\n",
            "pruner = 3: expected a pruner name (successive_halving, hyperband, median) or a table",
        ),
        (
            'objective = "pareto"\npruner = "median"\n',
            "pruner = 'median': Optuna prunes single-objective studies only; objective = 'pareto'",
        ),
        (
            '[sampler]\nname = "cmaes"\n[pruner]\nname = "hyperband"\n',
            "pruner = 'hyperband': CMA-ES ranks whole generations",
        ),
        (
            '[pruner]\nname = "hyperband"\nreduction_factor = 1\n',
            "pruner.reduction_factor = 1: expected an integer >= 2",
        ),
        (
            '[pruner]\nname = "successive_halving"\nn_rungs = 4\n',
            "pruner.n_rungs = 4: expected at most 2 at fidelity 'quick' (4 initial states, 3 kept periods) with "
            "reduction_factor = 3: rungs would repeat",
        ),
    ],
)
def test_bad_pruner_tables_are_one_line_errors(tmp_path: Path, body: str, expected: str) -> None:
    path = write_study(tmp_path, body + S_AND_D_RANGE)
    with pytest.raises(SpecError) as err:
        load_study(path)
    assert str(err.value).startswith(f"{path}: {expected}")
    assert "\n" not in str(err.value)


def test_a_pruner_name_alone_takes_the_defaults(tmp_path: Path) -> None:
    study = load_study(write_study(tmp_path, 'fidelity = "reduced"\npruner = "hyperband"\n' + S_AND_D_RANGE))
    assert study.pruner is not None and study.pruner.reduction_factor == 3
    assert study.pruner.rungs[-1] == study.fidelity and study.pruner.steps == (1, 3)
    shipped = load_study(ROOT / "studies/pruned.toml")
    assert shipped.pruner is not None and shipped.pruner.name == "hyperband" and shipped.sampler == "tpe"
    assert shipped.fidelity == FIDELITIES["reduced"]


def test_pruned_trials_record_their_rung_and_survivors_score_as_without_pruning(tmp_path: Path) -> None:
    body = "n_trials = 5\nseed = 1\n" + TINY + '[sampler]\nname = "random"\n'
    body += '[pruner]\nname = "successive_halving"\nreduction_factor = 2\n' + S_AND_D_RANGE
    study = load_study(write_study(tmp_path, body))
    assert study.pruner is not None
    low = study.pruner.rungs[0]
    summary = optimize(study)
    ostudy, _ = open_study(study)
    trials = ostudy.get_trials()
    pruned = [t for t in trials if t.state == TrialState.PRUNED]
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    assert pruned and done and len(pruned) + len(done) == len(trials) == 5
    counts = trial_counts(trials)
    assert (counts.pruned_at_rung, counts.pruned, counts.counted) == (len(pruned), 0, 5)
    assert summary["trials"]["pruned_at_rung"] == len(pruned)
    assert f"{len(pruned)} pruned at rung" in counts.describe()
    for t in pruned:
        record = TrialRecord.from_trial(t)
        assert pruned_at_rung(t) == 0 and record.rung_scores is not None and len(record.rung_scores) == 1
        assert t.intermediate_values == {1: record.rung_scores[0]["value"]}
        # A lower rung is never stored as a result.
        assert record.fidelity is None and record.learning_performance is None
    for t in done:
        record = TrialRecord.from_trial(t)
        assert pruned_at_rung(t) is None and set(t.intermediate_values) == {1, 2}
        assert record.rung_scores is not None and record.rung_scores[0]["n_initial_states"] == 2
    # The best is the best complete trial, never a pruned one.
    assert summary["best"]["number"] == max(done, key=lambda t: (t.values[0], -t.number)).number
    # A survivor's result is its evaluation at the study's fidelity, as without pruning; a rung's
    # score is the evaluation at the rung's fidelity.
    survivor, stopped = done[-1], pruned[0]
    full = evaluate(study.morphology(survivor.params), study.fidelity)
    assert survivor.values[0] == full.objective
    assert survivor.user_attrs["haptic_memory"] == full.haptic_memory
    rung = evaluate(study.morphology(stopped.params), low)
    assert stopped.intermediate_values[1] == rung.objective


def test_hyperband_bracket_read_from_optuna_matches_its_pruning() -> None:
    """HyperbandPruner._get_bracket_id, ._pruners, SuccessiveHalvingPruner._min_resource,
    ._reduction_factor, ._min_early_stopping_rate: a trial whose bracket starts at the top step
    is never pruned below it; one of the lowest bracket that is worse than the others is."""
    study = optuna.create_study(
        direction="maximize",
        pruner=optuna.pruners.HyperbandPruner(min_resource=1, max_resource=3, reduction_factor=3),
    )
    firsts = []
    for number in range(24):
        trial = study.ask()
        first = first_pruning_step(study, trial)
        trial.report(-float(number), 1)  # every trial worse than the ones before it
        prune = trial.should_prune()
        seen_in_bracket = firsts.count(first)
        firsts.append(first)
        assert first in (1, 3)
        assert prune == (first == 1 and seen_in_bracket > 0)
        study.tell(trial, state=TrialState.PRUNED) if prune else study.tell(trial, -float(number))
    assert set(firsts) == {1, 3}
    sh = optuna.create_study(
        pruner=optuna.pruners.SuccessiveHalvingPruner(
            min_resource=1, min_early_stopping_rate=1, reduction_factor=2
        )
    )
    assert first_pruning_step(sh, sh.ask()) == 2
    median = optuna.create_study(pruner=optuna.pruners.MedianPruner())
    assert first_pruning_step(median, median.ask()) == 0


@pytest.mark.slow
def test_the_pruning_benchmark_runs_both_arms_on_a_stored_grid(tmp_path: Path) -> None:
    from codesign.app.search_bench import pruning_efficiency

    body = 'fidelity = "quick"\nn_trials = 4\n' + TINY + '[sampler]\nname = "grid"\n'
    grid = write_study(tmp_path, body + S_AND_D_RANGE.replace("log = true", "log = true\nlevels = 2"), "g")
    optimize(load_study(grid))
    out = pruning_efficiency(str(grid), sampler="random", pruner="successive_halving", seeds=(0,), budget=4,
                             reduction_factor=2, target=0.5)  # fmt: skip
    assert out["grid_best_objective"] > 0 and out["target"] == 0.5 * out["grid_best_objective"]
    for arm in ("full", "pruned"):
        (run,) = out[arm]["runs"]
        assert run["complete"] >= 1 and run["cpu_seconds"] > 0
        assert run["cpu_seconds_to_target"] is not None and run["cpu_seconds_to_target"] <= run["cpu_seconds"]
    assert out["full"]["runs"][0]["pruned"] == 0
    json.dumps(out, allow_nan=False)


@pytest.mark.slow
def test_worker_scaling_on_a_throwaway_postgresql_server() -> None:
    from codesign.app.postgres import postgres_bin
    from codesign.app.search_bench import STORAGE_KINDS, worker_scaling

    if postgres_bin() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl, createdb) not found")
    out = worker_scaling((1, 2), trials_per_worker=1)
    one, two = out["runs"]
    assert (one["workers"], one["trials"], two["workers"], two["trials"]) == (1, 1, 2, 2)
    assert one["parallel_efficiency"] == pytest.approx(1.0)
    for row in (one, two):
        assert row["trials_per_hour"] > 0 and 0 < row["trials_span_seconds"] <= row["wall_seconds"]
        assert set(row["storage_seconds_per_trial"]) == set(STORAGE_KINDS)
        calls = row["storage_calls_per_trial"]
        assert calls["artifacts"] == 3 and calls["writes"] > 0 and calls["reads"] > 0  # MJCF (2) + metrics


def test_bench_throughput_options_refuse_bad_input_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from codesign.app.cli import main

    assert main(["bench", "pruning", "--pruner", "asha"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--pruner: pruner = 'asha': expected one of: successive_halving," in err
    with pytest.raises(SystemExit) as exc:
        main(["bench", "workers", "4,2"])
    assert exc.value.code == 2
    assert "'4,2': expected rising worker counts, e.g. 1,2,4" in capsys.readouterr().err


def test_worker_scaling_table_has_one_row_per_worker_count() -> None:
    from codesign.app.search_bench import STORAGE_KINDS, worker_scaling_table

    def row(k: int, tph: float) -> dict[str, object]:
        return {
            "workers": k, "trials": 4 * k, "trials_per_hour": tph, "parallel_efficiency": tph / (k * 1000.0),
            "seconds_trial_mean": 3.0 * k, "cpu_seconds_per_trial": 3.0,
            "storage_seconds_per_trial": {kind: 0.01 * k for kind in STORAGE_KINDS},
        }  # fmt: skip

    text = worker_scaling_table(
        {"fidelity": "quick", "cores": 2, "trials_per_worker": 4, "runs": [row(1, 1000.0), row(2, 1500.0)]}
    )
    lines = text.splitlines()
    assert lines[0] == "quick fidelity, 2 cores, 4 trials per worker"
    assert lines[1].split()[:4] == ["workers", "trials", "trials/h", "efficiency"]
    assert [line.split()[:4] for line in lines[3:]] == [["1", "4", "1000", "1"], ["2", "8", "1500", "0.75"]]
