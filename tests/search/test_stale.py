"""Stored trials this code would not give (codesign.search.stale): found by their evaluation key,
named in one warning line by the commands that resume or read a study, counted in their JSON.
No simulation: the trials are written into a temporary SQLite study with the keys an evaluation
would have recorded, then the study's base changes (a default: acquisition.substeps 4 -> 8)."""

from __future__ import annotations

import importlib
import itertools
import json
import logging
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState, create_trial

from codesign.app.cli import main
from codesign.search import load_study, open_study
from codesign.search.optimize import _reusable, search_space
from codesign.search.stale import StaleReport, stale_trials, study_evaluation_key, warn_stale
from codesign.search.study import Study
from tests.conftest import ROOT, S_AND_D, TINY

GRID = 'objective = "lp_x_hm"\nn_trials = 4\n[sampler]\nname = "grid"\n' + TINY + S_AND_D


@pytest.fixture(autouse=True)
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # runs/ goes here


def write_base(folder: Path, substeps: int) -> Path:
    """morphologies/uniform.toml (every default spelled out) with its ``substeps``."""
    text = (ROOT / "morphologies/uniform.toml").read_text()
    assert "\nsubsteps = 4 " in text
    path = folder / "base.toml"
    path.write_text(text.replace("\nsubsteps = 4 ", f"\nsubsteps = {substeps} "))
    return path


def write_grid(folder: Path, name: str = "g", substeps: int = 4) -> Path:
    """A 2 x 2 S-D grid study on base.toml (``substeps`` there)."""
    write_base(folder, substeps)
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\nbase = "base.toml"\n' + GRID)
    return path


def points(study: Study) -> list[dict[str, object]]:
    names = [p.name for p in study.parameters]
    grid = itertools.product(*(p.grid() for p in study.parameters))
    return [dict(zip(names, v, strict=True)) for v in grid]


def store(study: Study, keyed: bool = True, attrs: dict[str, dict[str, object]] | None = None) -> None:
    """Every grid point of ``study`` as a COMPLETE trial with the key its evaluation would have
    recorded now (``keyed``), LP x HM (and the information objective, HM) 0.5 ... 0.8 and the
    ``attrs`` of its first parameter's value."""
    ostudy, _ = open_study(study)
    dists = search_space(study)
    for i, params in enumerate(points(study)):
        v = 0.5 + 0.1 * i
        extra = (attrs or {}).get(str(next(iter(params.values()))), {})
        user: dict[str, object] = {"objective": v, "objective_se": 0.01, "information_objective": v,
                                   "learning_performance": 0.9, "haptic_memory": v, "esp_index": 1e-4,
                                   **extra}  # fmt: skip
        if keyed:
            user["evaluation_key"] = study_evaluation_key(study, study.morphology(params))
        ostudy.add_trial(create_trial(params=params, distributions=dists, value=v, user_attrs=user))


def trials_of(study: Study) -> list[optuna.trial.FrozenTrial]:
    return open_study(study)[0].get_trials(deepcopy=False)


def warnings_in(err: str) -> list[str]:
    return [line for line in err.splitlines() if "stored trials of study" in line]


def test_a_changed_default_of_the_base_makes_every_stored_trial_stale(tmp_path: Path) -> None:
    path = write_grid(tmp_path, substeps=4)
    store(load_study(path))
    now = load_study(path)
    assert stale_trials(now, trials_of(now)) == StaleReport(4, (), ())  # the same spec: current
    write_base(tmp_path, 8)  # the default changed: the base now resolves to 8 substeps
    now = load_study(path)
    assert stale_trials(now, trials_of(now)) == StaleReport(4, (0, 1, 2, 3), ())
    # The fidelity (not its n_jobs) is part of it too.
    path.write_text(path.read_text().replace("n_periods = 3", "n_periods = 4"))
    write_base(tmp_path, 4)
    assert stale_trials(load_study(path), trials_of(now)).other_key == (0, 1, 2, 3)


def test_only_results_are_checked_and_a_trial_without_a_key_is_not_known_to_match(tmp_path: Path) -> None:
    study = load_study(write_grid(tmp_path))
    ostudy, _ = open_study(study)
    dists = search_space(study)
    good, other = points(study)[:2]
    key = study_evaluation_key(study, study.morphology(good))
    bad = {"stiffness": 0.1}  # no design now: the study's parameter "damping" is missing (renamed)

    def add(state: TrialState, params: dict[str, object], **attrs: object) -> None:
        value = 0.5 if state == TrialState.COMPLETE else None
        used = {k: dists[k] for k in params}
        trial = create_trial(state=state, params=params, distributions=used, value=value, user_attrs=attrs)
        ostudy.add_trial(trial)

    add(TrialState.COMPLETE, good, evaluation_key=key)  # 0: current
    add(TrialState.COMPLETE, other)  # 1: stored before keys existed
    add(TrialState.FAIL, other, fail_reason="diverged")  # 2: a result without a key
    add(TrialState.FAIL, bad, fail_reason="unbuildable")  # 3: no design then and now: current
    add(TrialState.COMPLETE, bad, evaluation_key=key)  # 4: no design now: stale
    add(TrialState.FAIL, good)  # 5: interrupted (retried): no result
    add(TrialState.PRUNED, good)  # 6: gave way to the budget: no result
    add(TrialState.PRUNED, good, pruned_at_rung=0, evaluation_key="0" * 64)  # 7: a result, another key
    add(TrialState.WAITING, good)  # 8: queued
    report = stale_trials(study, ostudy.get_trials(deepcopy=False))
    assert report == StaleReport(6, (4, 7), (1, 2)) and report.n_stale == 4


def test_the_key_reuse_never_reuses_a_stale_trial(tmp_path: Path) -> None:
    path = write_grid(tmp_path, substeps=4)
    store(load_study(path))
    write_base(tmp_path, 8)
    now = load_study(path)
    trials = trials_of(now)
    for t in trials:  # the same parameters, evaluated now, give another key: nothing to reuse
        key = study_evaluation_key(now, now.morphology(t.params))
        assert key != t.user_attrs["evaluation_key"] and _reusable(trials, key) is None
    assert _reusable(trials, trials[0].user_attrs["evaluation_key"]) is trials[0]


def test_warn_stale_is_silent_for_a_fresh_or_current_study(tmp_path: Path, caplog) -> None:
    path = write_grid(tmp_path)
    study = load_study(path)
    caplog.set_level(logging.WARNING, logger="codesign.search.stale")
    assert warn_stale(study, [], "sqlite:///x.db", resuming=True) == StaleReport(0, (), ())
    store(study)
    assert warn_stale(study, trials_of(study), "sqlite:///x.db", resuming=True).n_stale == 0
    assert not caplog.records
    write_base(tmp_path, 8)
    warn_stale(load_study(path), trials_of(study), "sqlite:///x.db", resuming=True)
    (record,) = caplog.records
    assert record.levelno == logging.WARNING and record.getMessage() == (
        f"{path}: 4 of 4 stored trials of study 'g' (sqlite:///x.db) are not known to match what this "
        "code gives for their parameters: 4 were evaluated under another evaluation (e.g. another "
        "default, study file, evaluation version, MuJoCo or NumPy); they are kept and count toward the "
        "budget; to evaluate them again, run the study on a new storage (--storage ...)"
    )


@pytest.mark.parametrize("command", ["sweep", "optimize"])
def test_resuming_a_stale_study_warns_once_evaluates_nothing_and_keeps_every_trial(
    command: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    optimize_module = importlib.import_module("codesign.search.optimize")

    def no_simulation(*args: object, **kwargs: object) -> None:
        raise AssertionError("a stored grid point was evaluated again")

    monkeypatch.setattr(optimize_module, "evaluate", no_simulation)
    path = write_grid(tmp_path, substeps=4)
    store(load_study(path))
    before = [(t.number, t.params, t.values, t.user_attrs) for t in trials_of(load_study(path))]
    assert main([command, str(path), "--json"]) == 0  # the current spec: no warning
    out, err = capsys.readouterr()
    assert not warnings_in(err) and json.loads(out)["stale_trials"] == 0
    write_base(tmp_path, 8)
    assert main([command, str(path), "--json"]) == 0
    out, err = capsys.readouterr()
    (line,) = warnings_in(err)
    assert line.startswith(f"codesign: WARNING: codesign.search.stale: {path}: 4 of 4 stored trials of ")
    assert "study 'g' (sqlite:///runs/g/study.db)" in line and "count toward the budget" in line
    summary = json.loads(out)
    assert summary["stale_trials"] == 4 and summary["stale_trials_without_key"] == 0
    assert summary["trials"]["complete"] == 4 and summary["best"]["number"] == 3
    after = [(t.number, t.params, t.values, t.user_attrs) for t in trials_of(load_study(path))]
    assert after == before  # nothing lost, nothing evaluated again
    assert main([command, str(path)]) == 0  # the text summary shows the count
    assert "stale_trials" in capsys.readouterr().out
    assert main(["-q", command, str(path)]) == 0  # -q: no warnings
    assert not warnings_in(capsys.readouterr().err)


def test_discrimination_warns_per_study_and_counts_in_its_json(tmp_path: Path, capsys) -> None:
    path = write_grid(tmp_path, "g", substeps=4)
    store(load_study(path))
    (tmp_path / "h").mkdir()
    other = write_grid(tmp_path / "h", "h", substeps=8)
    store(load_study(other), keyed=False)  # stored before keys existed
    write_base(tmp_path, 8)
    assert main(["discrimination", str(path), str(other), "--json"]) == 0
    out, err = capsys.readouterr()
    first, second = warnings_in(err)
    assert f"{path}: 4 of 4 stored trials of study 'g'" in first
    assert "4 were evaluated under another evaluation" in first
    assert f"{other}: 4 of 4 stored trials of study 'h'" in second
    assert "4 record no evaluation key (stored before keys existed)" in second
    assert "their numbers are shown as stored" in second
    data = json.loads(out)
    assert data["lp_x_hm"]["n_designs"] == 4 and data["lp_x_hm"]["best"] == pytest.approx(0.8)
    for value in ("lp_x_hm", "info_lp_x_hm"):
        assert data[value]["stale_trials"] == 4 and data[value]["other_stale_trials"] == 4
    write_base(tmp_path, 4)  # current again; a study alone
    assert main(["discrimination", str(path), "--json"]) == 0
    out, err = capsys.readouterr()
    assert not warnings_in(err)
    alone = json.loads(out)["lp_x_hm"]
    assert alone["stale_trials"] == 0 and alone["other_stale_trials"] is None
    path.unlink()  # a stored study without its study file: nothing to check it by
    assert main(["discrimination", "g", "--json"]) == 0
    out, err = capsys.readouterr()
    assert not warnings_in(err) and json.loads(out)["lp_x_hm"]["stale_trials"] is None


def test_plot_warns_of_a_stale_study(tmp_path: Path, capsys) -> None:
    path = write_grid(tmp_path, substeps=4)
    store(load_study(path))
    write_base(tmp_path, 8)
    assert main(["plot", str(path), "--out", "plots"]) == 0
    (line,) = warnings_in(capsys.readouterr().err)
    assert "4 of 4 stored trials of study 'g'" in line


def test_report_warns_and_counts_stale_trials_per_claim(tmp_path: Path, capsys) -> None:
    # The ligaments study of claim 7, its four conditions stored under 4 substeps.
    write_base(tmp_path, 4)
    text = (ROOT / "studies/paper/ligaments.toml").read_text()
    path = tmp_path / "ligaments.toml"
    path.write_text(text.replace('base = "../../morphologies/uniform.toml"', 'base = "base.toml"'))
    pj = {"learning_performance": [0.5] * 17}
    attrs = {c: {"learning_performance": 0.9, "haptic_memory": 0.5, "per_joint": pj} for c in ("uniform",
             "ligament", "muscle", "muscle_ligament")}  # fmt: skip
    store(load_study(path), attrs=attrs)
    assert main(["report", str(path), "--out", "r1", "--json"]) == 0
    out, err = capsys.readouterr()
    assert not warnings_in(err)
    claims = {c["claim"]: c for c in json.loads(out)}
    assert (
        claims[7]["realistic"]["stale_trials"] == 0 and claims[1]["realistic"]["stale_trials"] is None
    )  # 1: none
    assert claims[7]["paper_setting"]["stale_trials"] is None  # no study of the paper's setting
    write_base(tmp_path, 8)
    assert main(["report", str(path), "--out", "r2", "--json"]) == 0
    out, err = capsys.readouterr()
    (line,) = warnings_in(err)
    assert "4 of 4 stored trials of study 'paper_ligaments'" in line
    claims = {c["claim"]: c for c in json.loads(out)}
    assert claims[7]["verdict_realistic"] != "not evaluated" and claims[7]["realistic"]["stale_trials"] == 4
    written = {c["claim"]: c for c in json.loads((tmp_path / "r2/claims.json").read_text())}
    assert written[7]["realistic"]["stale_trials"] == 4
    html = (tmp_path / "r2/report.html").read_text()
    assert "<th>stale</th>" in html and "<b>4 stored trials are stale</b>" in html
    assert "stored trials are stale" not in (tmp_path / "r1/report.html").read_text()
