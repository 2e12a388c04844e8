from __future__ import annotations

import importlib
import json
import re
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from codesign.exceptions import SpecError
from codesign.search import load_study, open_study, optimize, run_worker
from tests.conftest import ROOT, S_AND_D, TINY

STUDIES = sorted((ROOT / "studies").glob("*.toml")) + sorted((ROOT / "studies/noise").glob("*.toml"))


def write_study(tmp_path: Path, body: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    base = (ROOT / "morphologies/uniform.toml").as_posix()
    path.write_text(f'name = "{name}"\nbase = "{base}"\n' + body)
    return path


@pytest.fixture(autouse=True)
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # runs/ goes here


def complete(study) -> list[optuna.trial.FrozenTrial]:
    ostudy, _ = open_study(study)
    return ostudy.get_trials(states=(TrialState.COMPLETE,))


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_shipped_studies_load(path: Path) -> None:
    study = load_study(path)
    assert study.parameters and study.n_trials >= 1


def test_required_studies_are_shipped() -> None:
    names = {p.stem for p in STUDIES}
    assert {
        "quickstart",
        "uniform",
        "two_region",
        "three_region",
        "ligaments",
        "pareto",
        "per_joint_cmaes",
    } <= names
    assert load_study(ROOT / "studies/pareto.toml").directions == ["maximize", "maximize"]
    assert load_study(ROOT / "studies/per_joint_cmaes.toml").sampler == "cmaes"


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("n_trails = 3\n" + S_AND_D, "n_trails = 3: unknown key; allowed: name, description, base,"),
        (
            '[sampler]\nname = "anneal"\n' + S_AND_D,
            "sampler.name = 'anneal': expected one of: tpe, nsga2, gp, random, grid, cmaes",
        ),
        (
            '[sampler]\nname = "tpe"\npopsize = 4\n' + S_AND_D,
            "sampler.popsize = 4: unknown option for tpe; allowed: n_startup_trials, multivariate",
        ),
        (
            '[[parameters]]\npath = "joints.stifness"\nlow = 0.1\nhigh = 1.0\n',
            "parameters[0].path = 'joints.stifness': not a valid field of the base morphology (joints.stifness: unknown key; allowed: layout,",
        ),
        (
            '[[parameters]]\npath = "joints.damping_Nms_per_rad"\nlow = 1.0\nhigh = 0.5\n',
            "parameters[0].low = 1.0: expected low < high = 0.5",
        ),
        (
            '[[parameters]]\npath = "joints.damping_Nms_per_rad"\nlow = 0.0\nhigh = 0.5\nlog = true\n',
            "parameters[0].low = 0.0: expected low > 0 on a log scale",
        ),
        ('objective = "speed"\n' + S_AND_D, "objective = 'speed': expected one of: lp_x_hm, lp, hm, pareto"),
        ("n_trials = 0\n" + S_AND_D, "n_trials = 0: expected an integer >= 1"),
        (
            "[fidelity_overrides]\nn_trian = 2\n" + S_AND_D,
            "fidelity_overrides.n_trian = 2: unknown field; allowed:",
        ),
        (
            'objective = "pareto"\n[sampler]\nname = "cmaes"\n' + S_AND_D,
            "sampler.name = 'cmaes': a single-objective sampler",
        ),
    ],
)
def test_bad_study_files_give_one_line(tmp_path: Path, body: str, expected: str) -> None:
    path = write_study(tmp_path, body)
    with pytest.raises(SpecError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path)) and expected in message


ONE_PARAMETER = '[[parameters]]\nname = "S"\npath = "joints.stiffness_Nm_per_rad"\nlow = 0.1\nhigh = 1.0\n'


def test_base_changes_change_the_base_before_the_parameters(tmp_path: Path) -> None:
    inline = load_study(
        write_study(tmp_path, "[base_changes]\nnoise = { enabled = false }\n" + ONE_PARAMETER)
    )
    assert not inline.base.noise.enabled and not inline.morphology({"S": 0.5}).noise.enabled
    assert inline.morphology({"S": 0.5}).joints.stiffness_Nm_per_rad[0] == 0.5
    (tmp_path / "setting.toml").write_text('name = "x"\n[noise]\nenabled = false\n')
    from_file = load_study(write_study(tmp_path, 'base_changes = "setting.toml"\n' + ONE_PARAMETER, "f"))
    assert from_file.base == inline.base  # the file's tables, its name aside
    # A study that extends it reads the file relative to the extended study, not to itself.
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub/e.toml").write_text('extends = "../f.toml"\n')
    assert not load_study(tmp_path / "sub/e.toml").base.noise.enabled


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ('base_changes = "nope.toml"\n', "base_changes = 'nope.toml': no such spec file"),
        ("base_changes = 3\n", "base_changes = 3: expected a table of spec tables, or a spec file's path"),
        (
            "[base_changes]\nnoise = { enabled = 1.5 }\n",
            "base_changes = {'noise': {'enabled': 1.5}}: not a valid design (noise.enabled:",
        ),
    ],
)
def test_bad_base_changes(tmp_path: Path, body: str, expected: str) -> None:
    path = write_study(tmp_path, body + ONE_PARAMETER)
    with pytest.raises(SpecError) as info:
        load_study(path)
    assert str(info.value).startswith(f"{path}: {expected}")


@pytest.mark.parametrize(("field", "kind"), [("base", "morphology"), ("extends", "study"),
                                             ("base_changes", "spec")])  # fmt: skip
def test_a_folder_named_as_a_file_is_called_a_folder(tmp_path: Path, field: str, kind: str) -> None:
    path = tmp_path / "s.toml"
    path.write_text(f'{field} = "{tmp_path.as_posix()}"\n' + ONE_PARAMETER)  # e.g. base = "/tmp"
    with pytest.raises(SpecError) as info:
        load_study(path)
    assert str(info.value) == (
        f"{path}: {field} = '{tmp_path.as_posix()}': is a folder ({tmp_path}); expected a {kind} file"
    )
    path.write_text(f'{field} = "nope.toml"\n' + ONE_PARAMETER)
    with pytest.raises(SpecError) as info:
        load_study(path)
    assert str(info.value) == f"{path}: {field} = 'nope.toml': no such {kind} file ({tmp_path / 'nope.toml'})"


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        # Issue 16: each of these used to fail at the first trial (an 84-line traceback for the
        # seed), or silently.
        (
            "[fidelity_overrides]\nseed = -1\n" + ONE_PARAMETER,
            "fidelity_overrides.seed = -1: expected an integer >= 0",
        ),
        (
            "[fidelity_overrides]\nn_jobs = 0\n" + ONE_PARAMETER,
            "fidelity_overrides.n_jobs = 0: expected -1 (every CPU) or 1 ...",
        ),
        (
            "[fidelity_overrides]\nforce_noise_N = inf\n" + ONE_PARAMETER,
            "fidelity_overrides.force_noise_N = inf: expected a finite number",
        ),
        (
            "[fidelity_overrides]\njoint_noise_rad = -1.0\n" + ONE_PARAMETER,
            "fidelity_overrides.joint_noise_rad = -1.0: expected a number >= 0",
        ),
        (
            "[fidelity_overrides]\ndelta_t = 100000\n" + ONE_PARAMETER,
            "fidelity_overrides.delta_t = 100000: expected at most the 700 samples of one period (1 s at 700 Hz)",
        ),
        (
            '[fidelity_overrides]\ninterval_samples = "every"\n' + ONE_PARAMETER,
            "fidelity_overrides.interval_samples = 'every': expected 'last', 'all' or an integer in [1, 10] "
            "(samples kept per interval of delta_t = 10)",
        ),
        # A bad bound is named as the bound, not as the path.
        (
            '[[parameters]]\npath = "joints.stiffness_Nm_per_rad"\nlow = 0.0\nhigh = 1.0\n',
            "parameters[0].low = 0.0: not a valid value of joints.stiffness_Nm_per_rad "
            "(joints.stiffness_Nm_per_rad: expected a number > 0)",
        ),
        (
            '[[parameters]]\npath = "ligaments.gravity_compensation"\nlow = 0.5\nhigh = 3.0\n',
            "parameters[0].high = 3.0: not a valid value of ligaments.gravity_compensation "
            "(ligaments.gravity_compensation: expected a number in [0.0, 2.0])",
        ),
        # Two parameters on one field: the first would have no effect.
        (
            ONE_PARAMETER
            + '[[parameters]]\nname = "S2"\npath = "joints.stiffness_Nm_per_rad"\nlow = 2.0\nhigh = 3.0\n',
            "parameters[1].path = 'joints.stiffness_Nm_per_rad': the same field as parameters[0] "
            "('S', path 'joints.stiffness_Nm_per_rad'): 'S2' would override it; search each field once",
        ),
        (
            '[[parameters]]\nname = "a"\npath = "joints.stiffness_Nm_per_rad[C5]"\nlow = 0.1\nhigh = 1.0\n'
            '[[parameters]]\nname = "b"\npath = "joints.stiffness_Nm_per_rad[3]"\nlow = 0.1\nhigh = 1.0\n',
            "parameters[1].path = 'joints.stiffness_Nm_per_rad[3]': the same field as parameters[0] "
            "('a', path 'joints.stiffness_Nm_per_rad[C5]')",
        ),
    ],
)
def test_study_values_are_checked_at_load(tmp_path: Path, body: str, expected: str) -> None:
    path = write_study(tmp_path, body)
    with pytest.raises(SpecError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {expected}")


def test_distinct_joints_of_one_field_are_two_parameters(tmp_path: Path) -> None:
    body = (
        '[[parameters]]\nname = "a"\npath = "joints.stiffness_Nm_per_rad[C5]"\nlow = 0.1\nhigh = 1.0\n'
        '[[parameters]]\nname = "b"\npath = "joints.stiffness_Nm_per_rad[C6]"\nlow = 0.1\nhigh = 1.0\n'
    )
    assert len(load_study(write_study(tmp_path, body)).parameters) == 2


def test_cli_study_with_a_bad_fidelity_override_exits_2_before_any_trial(tmp_path: Path) -> None:
    from codesign.app.cli import main

    path = write_study(tmp_path, "[fidelity_overrides]\nseed = -1\n" + ONE_PARAMETER)
    db = tmp_path / "x.db"
    assert main(["optimize", str(path), "--storage", f"sqlite:///{db}"]) == 2
    assert not db.exists() and not (tmp_path / "runs").exists()


def test_cli_bad_study_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = -1\n" + S_AND_D)
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "optimize", str(path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert result.returncode == 2
    assert result.stderr == f"codesign: error: {path}: n_trials = -1: expected an integer >= 1\n"
    assert not (tmp_path / "runs").exists()


def test_budget_is_a_total_and_reruns_resume(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 2\nseed = 3\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    study = load_study(path)
    assert run_worker(study) == 2
    assert run_worker(study) == 0  # finished: evaluates nothing
    assert len(complete(study)) == 2
    bigger = load_study(path, n_trials=3)
    assert run_worker(bigger) == 1
    trials = complete(bigger)
    assert len(trials) == 3
    t = trials[0]
    for key in (
        "learning_performance",
        "haptic_memory",
        "objective",
        "esp_index",
        "silhouette_max",
        "seconds_simulation",
        "fidelity",
    ):
        assert key in t.user_attrs
    assert t.values[0] == pytest.approx(t.user_attrs["objective"])
    # Artifacts: the MJCF and the metrics of every trial, beside the SQLite file.
    assert len(list((tmp_path / "runs/s/artifacts").iterdir())) == 3 * 3
    assert Path("runs/s/study.db").is_file()


def test_same_seed_same_trials(tmp_path: Path) -> None:
    body = "n_trials = 2\nseed = 5\n" + TINY + '[sampler]\nname = "tpe"\n' + S_AND_D
    a = load_study(write_study(tmp_path, body, "a"))
    b = load_study(write_study(tmp_path, body, "b"))
    run_worker(a)
    run_worker(b)
    assert [t.params for t in complete(a)] == [t.params for t in complete(b)]
    assert [t.values for t in complete(a)] == [t.values for t in complete(b)]


def test_grid_is_never_evaluated_twice(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 10\n" + TINY + '[sampler]\nname = "grid"\n' + S_AND_D)
    study = load_study(path)
    run_worker(study)
    params = [tuple(sorted(t.params.items())) for t in complete(study)]
    assert len(params) == 4 and len(set(params)) == 4


def test_diverging_simulation_is_a_failed_trial_and_the_study_goes_on(tmp_path: Path) -> None:
    unstable = tmp_path / "unstable.toml"
    unstable.write_text('[acquisition]\nintegrator = "Euler"\n')
    path = tmp_path / "div.toml"
    path.write_text(
        f'name = "div"\nbase = "{unstable.as_posix()}"\nn_trials = 2\n' + TINY
        + '[sampler]\nname = "grid"\n[[parameters]]\npath = "joints.stiffness_Nm_per_rad"\nvalues = [1.0e4, 0.633]\nlow = 0.1\nhigh = 1.0e4\n'
    )  # fmt: skip
    study = load_study(path)
    assert run_worker(study) == 2
    ostudy, _ = open_study(study)
    states = sorted(t.state.name for t in ostudy.get_trials())
    assert states == ["COMPLETE", "FAIL"]
    failed = [t for t in ostudy.get_trials() if t.state == TrialState.FAIL][0]
    assert "diverged at step" in failed.user_attrs["fail_reason"]


def test_pareto_study_reports_the_front(tmp_path: Path) -> None:
    path = write_study(
        tmp_path,
        'objective = "pareto"\nn_trials = 3\n'
        + TINY
        + '[sampler]\nname = "nsga2"\npopulation_size = 2\n'
        + S_AND_D,
    )
    summary = optimize(load_study(path))
    assert summary["pareto"] and all(list(row["values"]) == ["lp", "hm"] for row in summary["pareto"])
    stored = {t.number: t.user_attrs for t in complete(load_study(path))}
    for row in summary["pareto"]:  # the values are LP and HM, named; their SEs beside them
        assert row["values"] == {"lp": row["learning_performance"], "hm": row["haptic_memory"]}
        attrs = stored[row["number"]]
        assert row["learning_performance_se"] == attrs.get("learning_performance_se")
        assert row["haptic_memory_se"] == attrs.get("haptic_memory_se")


def test_cmaes_rerun_continues_where_it_stopped(tmp_path: Path) -> None:
    body = TINY + '[sampler]\nname = "cmaes"\npopsize = 3\n' + S_AND_D
    whole = load_study(write_study(tmp_path, "n_trials = 7\n" + body, "whole"))
    run_worker(whole)
    parts = write_study(tmp_path, "n_trials = 7\n" + body, "parts")
    run_worker(load_study(parts, n_trials=4))  # interrupted after 4 trials (mid-generation)
    run_worker(load_study(parts))
    a = [t.params for t in complete(whole)]
    b = [t.params for t in complete(load_study(parts))]
    assert len(a) == len(b) == 7 and a == b
    tags = [t.user_attrs["cma"] for t in complete(whole)]
    assert tags[:4] == [[0, 0, 0], [0, 0, 1], [0, 0, 2], [0, 1, 0]]


def test_two_jobs_finish_with_exactly_the_budget(tmp_path: Path) -> None:
    path = write_study(tmp_path, "n_trials = 4\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "optimize", str(path), "--n-jobs", "2", "--json"],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["trials"]["complete"] == 4 and summary["best"] is not None


def test_gp_sampler_needs_torch_and_says_so(tmp_path: Path) -> None:
    import importlib.util

    path = write_study(tmp_path, '[sampler]\nname = "gp"\n' + S_AND_D)
    if importlib.util.find_spec("torch") is not None:
        assert load_study(path).sampler == "gp"
        return
    with pytest.raises(
        SpecError,
        match=r"sampler.name = 'gp': Optuna's GP sampler needs PyTorch: pip install 'codesign\[gp\]'",
    ):
        load_study(path)


def test_constraints_steer_tpe_and_filter_the_best(tmp_path: Path) -> None:
    body = (
        "n_trials = 4\n" + TINY + '[sampler]\nname = "tpe"\nn_startup_trials = 2\n' + S_AND_D
        + '[[constraints]]\nmetric = "collision_time_s"\nmax = 0.3\n'
    )  # fmt: skip
    study = load_study(write_study(tmp_path, body))
    assert (
        study.constraints[0].violation(0.5) == pytest.approx(0.2)
        and study.constraints[0].violation(0.1) == 0.0
    )
    assert study.constraints[0].violation(None) == 1.0
    summary = optimize(study)
    ostudy, _ = open_study(study)
    trials = ostudy.get_trials(states=(TrialState.COMPLETE,))
    feasible = [
        t
        for t in trials
        if t.user_attrs["collision_time_s"] is not None and t.user_attrs["collision_time_s"] <= 0.3
    ]
    assert summary["feasible"] == len(feasible)
    if feasible:
        assert summary["best"]["number"] in {t.number for t in feasible}
    else:
        assert summary["best"] is None
    # TPE received the constraint values (set through Trial.set_constraint, read as trial.constraints).
    assert all(list(t.constraints.values()) == t.user_attrs["constraint_violations"] for t in trials)


def test_bad_constraints(tmp_path: Path) -> None:
    path = write_study(tmp_path, S_AND_D + '[[constraints]]\nmetric = "speed"\nmax = 1\n')
    with pytest.raises(
        SpecError, match=r"constraints\[0\].metric = 'speed': expected one of: learning_performance"
    ):
        load_study(path)
    path = write_study(
        tmp_path,
        '[sampler]\nname = "random"\n' + S_AND_D + '[[constraints]]\nmetric = "objective"\nmin = 0.5\n',
    )
    with pytest.raises(SpecError, match="the random sampler ignores constraints"):
        load_study(path)


@pytest.mark.slow
def test_sample_efficiency_benchmark_runs_on_a_tiny_grid(tmp_path: Path) -> None:
    from codesign.app.search_bench import sample_efficiency

    out = sample_efficiency(samplers=("random", "tpe"), seeds=(0, 1), budget=2, levels=2, fidelity="reduced")
    assert out["fidelity"] == "reduced" and out["grid_evaluations"] == 4 and out["mode"] == "tabular"
    assert 1 <= out["grid_points_within_target"] <= 4
    again = sample_efficiency(
        samplers=("random", "tpe"), seeds=(0, 1), budget=2, levels=2, fidelity="reduced"
    )
    assert again["samplers"] == out["samplers"]  # same seeds, same numbers
    assert 0 < out["grid_best_objective"] <= 1 and out["target"] == pytest.approx(
        0.95 * out["grid_best_objective"]
    )
    hit = out["samplers"]["random"]["evaluations_to_target"][0]
    assert hit is None or 1 <= hit <= 2


@pytest.mark.parametrize(
    ("reached", "median"),
    [
        ([17, 20, 27, 36, 42, 54, 63, 82, None, None], 54),  # 8 of 10: the median is reached
        ([11, None, 37, None, 85, None, None, 65, 134, None], None),  # 5 of 10: it is not
        ([3, 1, 2], 2),
        ([None], None),
    ],
)
def test_sample_efficiency_median_counts_a_miss_as_the_largest(reached, median) -> None:
    """The README's rule: a seed that never reaches the target counts as the largest; the median
    was None as soon as one seed missed."""
    from codesign.app.search_bench import _median

    assert _median(reached) == median


def test_the_effective_rank_objective_runs_its_analysis_and_stores_the_value(tmp_path: Path) -> None:
    path = write_study(
        tmp_path,
        'objective = "effective_rank"\nn_trials = 2\n' + TINY + '[sampler]\nname = "random"\n' + S_AND_D,
    )
    study = load_study(path)
    assert study.analyses == ("rank",) and study.directions == ["maximize"]
    summary = optimize(study)
    trials = complete(study)
    assert len(trials) == 2
    for t in trials:  # the objective's value is the stored attribute, every digit
        assert t.values[0] == t.user_attrs["effective_rank"] and 1 < t.values[0] <= 3 * 3 * 2
        assert "rank" not in t.user_attrs  # the analysis stores its score, nothing under its own name
    assert summary["best"]["values"] == {"effective_rank": max(t.values[0] for t in trials)}
    pruned = write_study(tmp_path, 'objective = "effective_rank"\n[pruner]\nname = "median"\n' + S_AND_D, "p")
    message = (
        "pruner = 'median': objective 'effective_rank' is computed by the analysis 'rank', which the lower"
    )
    with pytest.raises(SpecError, match=re.escape(message)):
        load_study(pruned)


def test_information_objectives_are_study_objectives(tmp_path: Path) -> None:
    two = TINY.replace("n_combinations = 1", "n_combinations = 2")  # two combinations: an SE
    single = write_study(
        tmp_path,
        'objective = "info_lp_x_hm"\nn_trials = 2\n' + two + '[sampler]\nname = "random"\n' + S_AND_D,
        "info",
    )
    summary = optimize(load_study(single))
    trials = complete(load_study(single))
    assert all(t.values[0] == t.user_attrs["information_objective"] for t in trials)
    # The summary names each value for what it is: the study's objective under its own name,
    # LP x HM as lp_x_hm (the stored attribute "objective" is LP x HM, not this study's objective).
    best = summary["best"]
    (chosen,) = (t for t in trials if t.number == best["number"])
    assert summary["objective"] == "info_lp_x_hm"
    assert best["values"] == {"info_lp_x_hm": max(t.values[0] for t in trials)}
    assert best["info_lp_x_hm"] == best["values"]["info_lp_x_hm"]
    assert "objective" not in best and "information_objective" not in best
    stored = chosen.user_attrs
    assert (best["lp_x_hm"], best["lp_x_hm_se"]) == (stored["objective"], stored["objective_se"])
    assert best["info_lp_x_hm_se"] == stored["information_objective_se"]
    assert best["learning_performance_se"] == stored["learning_performance_se"] is not None
    assert best["haptic_memory_se"] == stored["haptic_memory_se"] is not None
    pareto = write_study(
        tmp_path,
        'objective = "info_pareto"\nn_trials = 2\n' + TINY + '[sampler]\nname = "random"\n' + S_AND_D,
        "infop",
    )
    front = optimize(load_study(pareto))["pareto"]
    ostudy, _ = open_study(load_study(pareto))
    assert ostudy.metric_names == ["learning_information_bits", "haptic_information_bits"]
    stored = {t.number: t.user_attrs for t in ostudy.get_trials(states=(TrialState.COMPLETE,))}
    for row in front:  # the information pair, by its names, with its SEs
        assert row["values"] == {"info_lp": row["info_lp"], "info_hm": row["info_hm"]}
        assert row["info_lp_se"] == stored[row["number"]].get("learning_information_bits_se")
    for t in ostudy.get_trials(states=(TrialState.COMPLETE,)):
        assert t.values == [
            t.user_attrs["learning_information_bits"],
            t.user_attrs["haptic_information_bits"],
        ]
    with pytest.raises(SpecError, match="a single-objective sampler"):
        load_study(
            write_study(tmp_path, 'objective = "info_pareto"\n[sampler]\nname = "cmaes"\n' + S_AND_D, "bad")
        )


@pytest.mark.slow
def test_sample_efficiency_replays_a_stored_grid_on_any_value(tmp_path: Path) -> None:
    from codesign.app.search_bench import sample_efficiency

    grid = write_study(
        tmp_path, 'fidelity = "quick"\nn_trials = 4\n' + TINY + '[sampler]\nname = "grid"\n' + S_AND_D, "g"
    )
    optimize(load_study(grid))
    ostudy, _ = open_study(load_study(grid))
    ostudy.add_trial(optuna.trial.create_trial(state=TrialState.FAIL))  # an interrupted trial
    out = sample_efficiency(
        samplers=("random",),
        seeds=(0, 1),
        budget=3,
        levels=2,
        grid_study=str(grid),
        value="information_objective",
    )
    best = max(
        t.user_attrs["information_objective"] for t in ostudy.get_trials(states=(TrialState.COMPLETE,))
    )
    assert (
        out["grid_study"] == "g"
        and out["value"] == "information_objective"
        and out["grid_best_objective"] == best
    )
    assert out["grid_evaluations"] == 4 and out["grid_stale_trials"] == 0  # evaluated by this code


def test_failed_and_retried_trials_are_counted_the_same_way_in_the_progress_and_the_summary(
    tmp_path: Path,
) -> None:
    """An interrupted trial (FAIL without a reason, queued again) is "retried", a diverged one
    (FAIL with its reason) "failed": the progress line and the summary say the same counts."""
    from codesign.search.optimize import TrialCounts, trial_counts

    unstable = tmp_path / "unstable.toml"
    unstable.write_text('[acquisition]\nintegrator = "Euler"\n')
    path = tmp_path / "cnt.toml"
    path.write_text(
        f'name = "cnt"\nbase = "{unstable.as_posix()}"\nn_trials = 2\n' + TINY
        + '[sampler]\nname = "grid"\n[[parameters]]\npath = "joints.stiffness_Nm_per_rad"\nvalues = [1.0e4, 0.633]\nlow = 0.1\nhigh = 1.0e4\n'
    )  # fmt: skip
    study = load_study(path)
    ostudy, _ = open_study(study)
    # What an interruption leaves: a FAIL trial without a fail_reason (it uses no budget).
    dist = optuna.distributions.FloatDistribution(0.1, 1.0e4)
    ostudy.add_trial(
        optuna.trial.create_trial(
            state=TrialState.FAIL,
            params={"stiffness_Nm_per_rad": 0.633},
            distributions={"stiffness_Nm_per_rad": dist},
        )
    )
    seen: list = []
    summary = optimize(study, progress=seen.append)
    assert summary["trials"] == {
        "complete": 1,
        "failed": 1,
        "retried": 1,
        "running": 0,
        "waiting": 0,
        "pruned": 0,
        "pruned_at_rung": 0,
    }
    last = seen[-1]
    assert last.counts == TrialCounts(**summary["trials"])
    assert "1 failed, 1 retried" in str(last) and str(last).startswith("[") and "2/2 trials" in str(last)
    assert trial_counts(ostudy.get_trials()).describe() == "1 complete, 1 failed, 1 retried"


ONE_POINT = """
[sampler]
name = "random"

[[parameters]]
name = "stiffness"
path = "joints.stiffness_Nm_per_rad"
choices = [0.633]
"""


def test_a_point_proposed_twice_is_evaluated_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    optimize_module = importlib.import_module("codesign.search.optimize")  # the package exports optimize()

    calls = []
    real = optimize_module.evaluate

    def counted(*args, **kwargs):
        calls.append(args[0].joints)
        return real(*args, **kwargs)

    monkeypatch.setattr(optimize_module, "evaluate", counted)
    study = load_study(write_study(tmp_path, "n_trials = 3\n" + TINY + ONE_POINT))
    assert run_worker(study) == 3
    trials = complete(study)
    assert len(trials) == 3 and len(calls) == 1
    first, *reused = trials
    assert first.user_attrs.get("reused_trial") is None
    assert [t.user_attrs["reused_trial"] for t in reused] == [first.number] * 2
    key = first.user_attrs["evaluation_key"]
    assert len(key) == 64 and all(t.user_attrs["evaluation_key"] == key for t in reused)
    for t in reused:
        assert t.values == first.values
        assert t.user_attrs["objective"] == first.user_attrs["objective"]
        assert t.user_attrs["fidelity"] == first.user_attrs["fidelity"]
    # Every trial has its artifacts (the reused ones a copy): 3 files each.
    assert len(list((tmp_path / "runs/s/artifacts").iterdir())) == 3 * 3
    # The study's seed only steers the sampler: the 4th trial reuses too. The fidelity's seed
    # is another evaluation.
    run_worker(load_study(write_study(tmp_path, "n_trials = 4\nseed = 9\n" + TINY + ONE_POINT)))
    assert len(calls) == 1
    run_worker(load_study(write_study(tmp_path, "n_trials = 5\n" + TINY + "seed = 1\n" + ONE_POINT)))
    assert len(calls) == 2
    last = max(complete(study), key=lambda t: t.number)
    assert last.user_attrs.get("reused_trial") is None and last.user_attrs["evaluation_key"] != key


def test_failed_trials_are_never_reused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    optimize_module = importlib.import_module("codesign.search.optimize")  # the package exports optimize()
    from codesign.exceptions import SimulationDiverged

    calls = []

    def diverging(morph, *args, **kwargs):
        calls.append(morph.name)
        raise SimulationDiverged(morph.name, "NaN or Inf in the state", 3, 0, 0)

    monkeypatch.setattr(optimize_module, "evaluate", diverging)
    study = load_study(write_study(tmp_path, "n_trials = 2\n" + TINY + ONE_POINT))
    run_worker(study)
    ostudy, _ = open_study(study)
    states = [t.state for t in ostudy.get_trials()]
    assert states == [TrialState.FAIL, TrialState.FAIL] and len(calls) == 2
    assert all("evaluation_key" in t.user_attrs for t in ostudy.get_trials())
