"""Designs per hour: the benchmark of whole trials before and after the savings (adaptive
washout, reuse of stored results), and its command line."""

from __future__ import annotations

import json
import math

import pytest

from codesign.app.bench import SCORE_CHECK_KEYS, designs_per_hour, designs_per_hour_tables
from codesign.app.cli import main

#: A tiny evaluation whose washout can still end early (n_washout > 2).
SMALL = {"n_initial_states": 2, "n_periods": 4, "n_washout": 3, "n_train": 1, "n_combinations": 1}


@pytest.fixture(scope="module")
def small_result():
    return designs_per_hour(("quick",), bodies=("high",), overrides=SMALL)


def test_designs_per_hour_measures_both_columns_in_one_run(small_result) -> None:
    r = small_result["quick"]
    before, after = r["before"], r["after"]
    assert before["washout_periods"] == 3  # fixed
    assert after["washout_periods"] == 2  # the stiff body forgets its start early
    for c in (before, after):
        parts = c["simulation_washout_s"] + c["simulation_kept_s"] + c["readout_s"] + c["rest_s"]
        assert parts == pytest.approx(c["seconds_per_design"])
        assert c["designs_per_hour"] == pytest.approx(3600 / c["seconds_per_design"])
        assert c["rest_s"] > 0 and c["simulation_kept_s"] > 0
    assert r["ratio_designs_per_hour"] == pytest.approx(
        after["designs_per_hour"] / before["designs_per_hour"]
    )
    # The repeated designs: simulated again before, reused after. What the reuse saves in time is
    # the benchmark's result (repeat_seconds), not a unit test's: the cores may be shared.
    assert before["repeats_reused"] == 0 and after["repeats_reused"] == 1
    assert after["repeat_seconds"] > 0 and before["repeat_seconds"] > 0
    rows = r["scores"]
    assert [row["metric"] for row in rows] == list(SCORE_CHECK_KEYS)
    assert all(row["washout_before"] == 3 and row["washout_after"] == 2 for row in rows)


def test_designs_per_hour_tables_show_the_ratio_and_the_scores(small_result) -> None:
    text = designs_per_hour_tables(json.loads(json.dumps(small_result)))
    assert "quick   ratio" in text and "scores at quick" in text
    assert sum(line.startswith("high ") for line in text.splitlines()) == len(SCORE_CHECK_KEYS)


def test_saving_switched_off_is_the_before_column() -> None:
    r = designs_per_hour(("quick",), bodies=("high",), overrides=SMALL, adaptive_washout=False, cache=False)
    q = r["quick"]
    assert q["after"]["washout_periods"] == 3 and q["after"]["repeats_reused"] == 0
    for row in q["scores"]:  # same design, seeds and fidelity: the same numbers
        assert row["before"] == row["after"] or (math.isnan(row["before"]) and math.isnan(row["after"]))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--presets", "quick,fast"], "codesign: error: --fidelity: fidelity = 'fast': expected one of"),
        (
            ["--washout-tolerance", "2"],
            "codesign: error: --washout-tolerance: washout_tolerance = 2.0: expected",
        ),
    ],
)
def test_bad_designs_per_hour_options_are_one_line(argv: list[str], message: str, capsys) -> None:
    assert main(["bench", "designs-per-hour", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_evaluate_records_the_washout_it_used() -> None:
    from codesign.design.spec import morphology_from_dict
    from codesign.score.evaluate import evaluate

    stiff = morphology_from_dict({"joints": {"stiffness_Nm_per_rad": 17.5, "damping_Nms_per_rad": 1.5}})
    ev = evaluate(stiff, "quick", {**SMALL, "washout_tolerance": 0.1})
    assert ev.washout_periods == 2 and ev.to_json()["washout_periods"] == 2


def test_the_evaluation_key_holds_what_makes_the_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    import mujoco

    from codesign.design.changes import with_changes
    from codesign.design.spec import default_morphology
    from codesign.score.evaluate import evaluation_key
    from codesign.score.fidelity import resolve_fidelity

    morph = default_morphology()
    key = evaluation_key(morph, "reduced")
    assert len(key) == 64 and key == evaluation_key(morph, "reduced")
    same = [
        evaluation_key(dataclasses.replace(morph, name="other name"), "reduced"),
        evaluation_key(morph, resolve_fidelity("reduced", {"n_jobs": 1})),  # parallelism only
    ]
    assert same == [key, key]
    other = [
        evaluation_key(morph, "quick"),
        evaluation_key(morph, resolve_fidelity("reduced", {"seed": 1})),
        evaluation_key(morph, resolve_fidelity("reduced", {"n_periods": 9})),  # a rung of other fidelity
        evaluation_key(morph, resolve_fidelity("reduced", {"washout_tolerance": 0.1})),
        evaluation_key(with_changes(morph, {"noise.seed": 1}), "reduced"),
        evaluation_key(with_changes(morph, {"acquisition.seed": 1}), "reduced"),
        evaluation_key(with_changes(morph, {"input.period_s": 2.0}), "reduced"),
        evaluation_key(morph, "reduced", ("modes",)),
    ]
    assert len({key, *other}) == len(other) + 1
    monkeypatch.setattr(mujoco, "__version__", "0.0.0")  # another engine: not reused
    assert evaluation_key(morph, "reduced") != key
