"""The paper report: preset parameters, extends, analyses, the claim rules on synthetic
results with known verdicts, and one end-to-end report from tiny stored studies."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from codesign.app.report import claims as C
from codesign.app.report.results import (
    OTHER_SETTING,
    PAPER_SETTING,
    REALISTIC,
    ROLES,
    Row,
    StudyResults,
    role_of,
    setting_of,
)
from codesign.app.report.strikes import first_strikes
from codesign.design.changes import with_changes
from codesign.design.spec import load_morphology
from codesign.exceptions import SpecError
from codesign.score.evaluate import evaluate, evaluation_key
from codesign.score.fidelity import resolve_fidelity
from codesign.search import load_study, run_worker
from tests.conftest import ROOT, TINY

PAPER_STUDIES = sorted((ROOT / "studies/paper").rglob("*.toml"))
UNIFORM = (ROOT / "morphologies/uniform.toml").as_posix()

PRESETS = """
[[parameters]]
name = "body"
[parameters.presets.soft]
joints = { stiffness_Nm_per_rad = 0.3, damping_Nms_per_rad = 0.05 }
[parameters.presets.muscle.joints]
layout = "two_region"
regions.caudal = { stiffness_Nm_per_rad = 0.633, damping_Nms_per_rad = 0.0935 }
regions.cranial = { relative_to = "caudal", stiffness_ratio = 0.5, damping_ratio = 0.5 }
"""


def this_checkout() -> dict[str, str]:
    """The environment of a ``python -m codesign`` that imports this checkout's code."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


@pytest.fixture(autouse=True)
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)


def study_file(tmp_path: Path, body: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\nbase = "{UNIFORM}"\n' + body)
    return path


@pytest.mark.parametrize(
    "path", PAPER_STUDIES, ids=[str(p.relative_to(ROOT / "studies/paper")) for p in PAPER_STUDIES]
)
def test_paper_studies_load_and_are_known_to_the_report(path: Path) -> None:
    study = load_study(path)
    assert study.sampler == "grid"
    assert role_of(study.name) in set(ROLES.values())


def test_every_claim_study_has_its_twin_in_the_papers_setting() -> None:
    """studies/paper/ideal/X.toml is studies/paper/X.toml (or the study its name says, for
    realtime_three) with noise off and the paper's contact: the same designs, the same fidelity,
    the same key once both are switched; and the report sees the setting from the base alone."""
    claim_roles = {"input_grid", "bodies", "two_region", "three_region", "ligaments", "realtime"}
    realistic = [
        p
        for p in sorted((ROOT / "studies/paper").glob("*.toml"))
        if role_of(load_study(p).name) in claim_roles
    ]
    ideal = sorted((ROOT / "studies/paper/ideal").glob("*.toml"))
    assert [p.name for p in ideal] == [p.name for p in realistic]
    for twin, path in zip(ideal, realistic, strict=True):
        a, b = load_study(path), load_study(twin)
        assert b.name == a.name + "_ideal" and role_of(b.name) == role_of(a.name)
        assert a.fidelity == b.fidelity and a.n_trials == b.n_trials and a.analyses == b.analyses
        assert a.base.noise.enabled and not b.base.noise.enabled
        contact = b.base.raw["environment"].get("contact_model")
        assert setting_of([b.base.noise.enabled], contact) == PAPER_SETTING
        assert setting_of([a.base.noise.enabled], a.base.raw["environment"].get("contact_model")) == REALISTIC
        point = {p.name: (p.choices or p.grid())[0] for p in a.parameters}
        off = with_changes(
            a.morphology(point),
            {"noise": {"enabled": False}, "environment.contact_model": "paper", "acquisition.substeps": 8},
        )
        assert evaluation_key(off, a.fidelity, a.analyses) == evaluation_key(
            b.morphology(point), b.fidelity, b.analyses
        )
    three = load_study(ROOT / "studies/paper/realtime_three.toml")
    assert (
        three.fidelity.class_set == "three"
        and load_study(ROOT / "studies/paper/realtime.toml").fidelity.class_set == "nine"
    )


def test_setting_of_a_study() -> None:
    assert setting_of([False, False], None) == PAPER_SETTING  # no contact option: the paper's contact
    assert setting_of([False], "paper") == PAPER_SETTING
    assert setting_of([True, True], None) == REALISTIC
    assert setting_of([True], "plate") == REALISTIC
    assert setting_of([False], "plate") == OTHER_SETTING  # noise off on the model's own contact
    assert setting_of([True], "paper") == OTHER_SETTING  # the paper's contact with noise on
    assert setting_of([True, False], None) == OTHER_SETTING  # the sensors check mixes them
    assert setting_of([], None) == OTHER_SETTING


def test_full_study_extends_the_reduced_one() -> None:
    full = load_study(ROOT / "studies/paper/full/input_grid.toml")
    reduced = load_study(ROOT / "studies/paper/input_grid.toml")
    assert full.name == "paper_input_grid_full" and full.fidelity.name == "paper"
    assert [len(p.grid()) for p in full.parameters] == [15, 15, 3, 4]
    assert full.base == reduced.base  # the base stays relative to the extended file
    assert role_of(full.name) == role_of(reduced.name) == "input_grid"


def test_presets_set_whole_tables(tmp_path: Path) -> None:
    study = load_study(study_file(tmp_path, '[sampler]\nname = "grid"\n' + PRESETS))
    assert study.parameters[0].choices == ("soft", "muscle")
    soft = study.morphology({"body": "soft"})
    assert set(soft.joints.stiffness_Nm_per_rad) == {0.3}
    muscle = study.morphology({"body": "muscle"})
    assert muscle.joints.layout == "two_region"
    assert muscle.joints.stiffness_Nm_per_rad[0] == pytest.approx(0.3165)  # cranial C2 = 0.5 x 0.633
    assert muscle.joints.stiffness_Nm_per_rad[-1] == pytest.approx(0.633)


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        (
            '[[parameters]]\nname = "b"\nlow = 1\n[parameters.presets.a]\nx = 1\n',
            "parameters[0].low = 1: not allowed with presets; allowed: name",
        ),
        (
            '[[parameters]]\nname = "b"\n[parameters.presets.a]\njoints = { stiffness_Nm_per_rad = -1.0 }\n',
            "parameters[0].presets = \"b = 'a'\": not a valid design",
        ),
        (
            'analyses = ["spectra"]\n' + PRESETS,
            "analyses = ['spectra']: expected a list of: series, per_joint, realtime, modes",
        ),
        ('extends = "nope.toml"\n' + PRESETS, "extends = 'nope.toml': no such study file"),
        (
            '[[parameters]]\npath = "input.period_s"\nvalues = [1.0]\n',
            "parameters[0].values = [1.0]: expected at least two",
        ),
    ],
)
def test_bad_paper_study_fields(tmp_path: Path, body: str, expected: str) -> None:
    with pytest.raises(SpecError) as err:
        load_study(study_file(tmp_path, body))
    assert str(err.value).startswith(f"{tmp_path / 's.toml'}: {expected}")


def test_extends_chained_is_refused(tmp_path: Path) -> None:
    a = study_file(tmp_path, PRESETS, "a")
    (tmp_path / "b.toml").write_text(f'extends = "{a.name}"\n')
    (tmp_path / "c.toml").write_text('extends = "b.toml"\n')
    assert load_study(tmp_path / "b.toml").name == "b"
    with pytest.raises(SpecError, match="extends does not chain"):
        load_study(tmp_path / "c.toml")


def test_evaluate_analyses_add_per_joint_and_realtime() -> None:
    morph = load_morphology(ROOT / "morphologies/paper_best.toml")
    fid = resolve_fidelity(
        "quick", {"n_initial_states": 3, "n_periods": 3, "n_washout": 1, "n_train": 2, "n_combinations": 1}
    )
    ev = evaluate(morph, fid, analyses=("per_joint", "realtime", "modes"))
    pj = ev.extras["per_joint"]
    assert len(pj["learning_performance"]) == 17 and pj["joints"][0] == "C2"
    assert all(0 <= x <= 1 for x in pj["learning_performance"])
    rt = ev.extras["realtime"]
    assert list(rt["windows"]) == [10, 20, 50, 100, 200, 350, 700]
    assert 0 <= rt["switching_hold"] <= 1 and 0 <= rt["switching_update"] <= 1
    assert 0 <= ev.memory_window_contact_fraction <= 1
    modes = ev.extras["modes"]
    assert modes["decay_time_s"][0] == max(modes["decay_time_s"])  # slowest first
    assert 0 < modes["memory_after_washout"] <= modes["memory_after_one_period"] < 1  # washout 1 here
    assert modes["settled_speed_rad_per_s"] < 1e-3
    js = json.loads(json.dumps(ev.to_json()))  # JSON-ready, NaN as null
    assert js["per_joint"]["joints"][-1] == "C18" and "realtime" in js
    series = ev.series()
    assert series["silhouette_joints"].shape == (17, 700) and series["force_mean"].shape == (3, 700, 2)
    assert series["beak_tip_m"].shape == (3, 700, 2) and series["contact"].shape == (3, 700)  # the strikes
    with pytest.raises(SpecError, match="analyses"):
        evaluate(morph, fid, analyses=("spectra",))


# --------------------------------------------------------------------------- claim rules


def grid_results(lp: Callable[..., float], esp: Callable[..., float] = lambda s, d: 1e-4) -> StudyResults:
    rows = []
    n = 0
    for T in (0.5, 1.0, 2.0):
        for A in (30.0, 60.0, 90.0, 120.0):
            for s in (0.1, 1.0, 10.0):
                for d in (0.02, 0.2, 1.5):
                    v = lp(A / T, s, d)
                    attrs = {"learning_performance": v, "haptic_memory": v / 2, "objective": v * v / 2,
                             "esp_index": esp(s, d), "chance": 1 / 9}  # fmt: skip
                    rows.append(
                        Row(n, {"stiffness": s, "damping": d, "period": T, "amplitude": A}, attrs, {})
                    )
                    n += 1
    return StudyResults("paper_input_grid", "input_grid", "reduced", rows, 0, 0.0)


def test_claims_1_and_2_on_a_grid_built_to_reproduce_them() -> None:
    # LP peaks at 45-90 deg/s; the best stiffness falls with speed (10 at <= 45, 1 at 60-90, 0.1 above).
    def lp(speed: float, s: float, d: float) -> float:
        best_s = 10.0 if speed <= 45 else (1.0 if speed <= 90 else 0.1)
        peak = 0.9 if 45 <= speed <= 90 else 0.5
        return peak if s == best_s else 0.2

    grid = grid_results(lp)
    c1, c2 = C.claim_1(grid), C.claim_2(grid)
    assert c1.verdict == "reproduced"
    assert c1.evidence["best_lp_by_speed_deg_per_s"]["15.0"] == 0.5
    assert c1.evidence["best_lp_45_to_90"] == 0.9
    assert c2.verdict == "reproduced" and c2.evidence["spearman_all"] < 0
    flat = grid_results(lambda speed, s, d: 1.0)
    assert C.claim_1(flat).verdict == "partly"  # >= 0.8 but no drop at either end
    assert C.claim_2(flat).verdict == "not reproduced"  # ties: every input has the same best S


def test_claim_3_esp_rules() -> None:
    # ESP breaks at both damping ends; the best LP sits next to the broken cells.
    grid = grid_results(
        lambda speed, s, d: 0.9 if d == 0.2 else 0.3,
        lambda s, d: 1e-4 if d == 0.2 else 1e-2,
    )
    c = C.claim_3(grid)
    assert c.verdict == "reproduced", c.reason
    assert c.evidence["steps_to_esp_boundary"] == 1
    holds_everywhere = grid_results(lambda speed, s, d: 0.9 if d == 0.2 else 0.3)
    assert C.claim_3(holds_everywhere).verdict == "partly"


def test_claims_7_and_8_rules() -> None:
    def row(n: int, cond: str, lp: float, hm: float, caudal: float) -> Row:
        pj = [0.5] * 12 + [caudal] * 5
        return Row(n, {"condition": cond}, {"learning_performance": lp, "haptic_memory": hm,
                                              "per_joint": {"learning_performance": pj}}, {})  # fmt: skip

    lig = StudyResults("paper_ligaments", "ligaments", "reduced", [
        row(0, "uniform", 0.9, 0.5, 0.4), row(1, "ligament", 0.9, 0.6, 0.7),
        row(2, "muscle", 0.9, 0.6, 0.4), row(3, "muscle_ligament", 0.92, 0.8, 0.8)], 0, 0.0)  # fmt: skip
    assert C.claim_7(lig).verdict == "reproduced"
    worse = lig._replace(rows=[*lig.rows[:3], row(3, "muscle_ligament", 0.7, 0.8, 0.3)])
    assert C.claim_7(worse).verdict == "not reproduced"

    def rt(
        hold: float, acc: list[float], n_class: int = 3, name: str = "paper_realtime_three"
    ) -> StudyResults:
        info = {"windows": [10, 50, 100, 700], "accuracy_mean": acc, "switching_hold": hold,
                "switching_update": 0.9, "switching_accuracy": 0.8}  # fmt: skip
        row = Row(0, {"design": "x"}, {"realtime": info, "chance": 1 / n_class}, {})
        return StudyResults(name, "realtime", "reduced", [row], 0, 0.0)

    assert C.claim_8([rt(0.9, [0.5, 0.8, 0.9, 1.0])]).verdict == "reproduced"
    assert C.claim_8([rt(0.5, [0.5, 0.8, 0.9, 1.0])]).verdict == "partly"
    assert C.claim_8([rt(0.5, [0.9, 0.3, 0.9, 1.0])]).verdict == "not reproduced"  # not graceful, no hold
    assert C.claim_8([]).verdict == "not evaluated"


def test_claim_8_is_judged_at_the_robots_three_classes_beside_nine() -> None:
    """The robot pecked 3 objects: the verdict is the 3-class one, the 9-class one beside it."""

    def rt(hold: float, n_class: int, name: str) -> StudyResults:
        info = {"windows": [10, 50, 700], "accuracy_mean": [0.5, 0.69, 0.9], "switching_hold": hold,
                "switching_update": 0.9, "switching_accuracy": 0.8}  # fmt: skip
        rows = [
            Row(k, {"design": d}, {"realtime": info, "chance": 1 / n_class}, {}) for k, d in enumerate("ab")
        ]
        return StudyResults(name, "realtime", "reduced", rows, 0, 0.0)

    three, nine = rt(0.9, 3, "paper_realtime_three"), rt(0.3, 9, "paper_realtime")
    for given in ([nine, three], [three, nine]):
        c = C.claim_8(given)
        assert c.verdict == "reproduced", c.reason  # the 3-class hold passes; the 9-class one fails
        assert c.evidence["verdict_at_classes"] == 3
        by = c.evidence["by_classes"]
        assert list(by) == ["3", "9"] and by["9"]["verdict"] == "partly"
        assert by["3"]["studies"] == ["paper_realtime_three"] and by["9"]["studies"] == ["paper_realtime"]
        assert by["3"]["designs"][0]["accuracy_at_robot_window"] == 0.69
        assert by["3"]["designs"][0]["kept_at_robot_window"] == pytest.approx(0.767, abs=1e-3)
        assert c.reason.startswith("at 3 classes (the robot's 3 objects): holds:")
        assert "beside it, at 9 classes: partly" in c.reason
        assert set(c.figure) == {"a, 3 classes", "b, 3 classes", "a, 9 classes", "b, 9 classes"}
        assert set(c.studies) == {"paper_realtime_three", "paper_realtime"}
    alone = C.claim_8([nine])
    assert alone.verdict == "partly" and alone.evidence["verdict_at_classes"] == 9
    assert alone.reason.startswith("at 9 classes (not measured at the robot's 3)")


def test_first_strikes_on_trajectories_with_known_answers() -> None:
    f_s, n = 700.0, 700
    k = np.arange(n)
    tip = np.zeros((5, n, 2))
    contact = np.zeros((5, n))
    # 0: falls at (0.2, -0.6) m/s from z = 0.2 m and touches at sample 175 (t = 0.25 s), then rests.
    tip[0, :, 0] = 0.2 * np.minimum(k, 175) / f_s
    tip[0, :, 1] = 0.2 - 0.6 * np.minimum(k, 175) / f_s
    contact[0, 175:] = 1
    # 1: rests on the plate at t = 0 (the previous strike), lifts at sample 10, strikes at 300
    # falling straight down at 1.2 m/s.
    tip[1, :, 1] = -1.2 * k / f_s
    contact[1, :10] = 2
    contact[1, 300:320] = 1
    # 2: never touches. 3: touches at sample 1: no free interval before it to time the speed.
    contact[3, 1:] = 1
    # 4: rests at t = 0 and chatters (free for one sample at 5: the same contact), lifts at 20
    # and strikes at sample 200.
    contact[4, :5] = contact[4, 6:20] = contact[4, 200:] = 1
    tip[4, :, 1] = -0.7 * k / f_s
    s = first_strikes(tip, contact, f_s)
    assert s.time_s[0] == pytest.approx(0.25) and s.time_s[1] == pytest.approx(300 / f_s)
    assert np.isnan(s.time_s[2]) and s.time_s[3] == pytest.approx(1 / f_s)
    assert s.time_s[4] == pytest.approx(200 / f_s) and s.vertical_speed_m_per_s[4] == pytest.approx(0.7)
    # Without a free flight asked of a strike, the chatter counts as one (at sample 6).
    assert first_strikes(tip[4], contact[4], f_s, min_free_s=0.0).time_s == pytest.approx(6 / f_s)
    assert s.speed_m_per_s[0] == pytest.approx(np.hypot(0.2, 0.6)) and s.vertical_speed_m_per_s[
        0
    ] == pytest.approx(0.6)
    assert s.speed_m_per_s[1] == pytest.approx(1.2) and s.vertical_speed_m_per_s[1] == pytest.approx(1.2)
    assert np.isnan(s.speed_m_per_s[2]) and np.isnan(s.speed_m_per_s[3])
    assert s.in_contact_at_start.tolist() == [False, True, False, False, True]
    # Batch-first: one trajectory alone gives the same answer, with shape ().
    one = first_strikes(tip[0], contact[0], f_s)
    assert one.time_s.shape == () and float(one.speed_m_per_s) == pytest.approx(s.speed_m_per_s[0])
    with pytest.raises(ValueError, match="must be contact"):
        first_strikes(tip[:, :-1], contact, f_s)


def test_strike_note_states_each_bodys_collision_against_t_over_4() -> None:
    """The collision time, T/4 and impact speed of the table come from the stored trajectory."""
    from codesign.app.report.investigation import findings

    f_s, n = 700.0, 700
    k = np.arange(n)

    def row(number: int, body: str, strikes_at: list[int], peak: float) -> Row:
        tip = np.zeros((len(strikes_at), n, 2))
        tip[..., 1] = -0.5 * k / f_s  # falling at 0.5 m/s
        contact = np.zeros((len(strikes_at), n))
        for c, at in enumerate(strikes_at):
            contact[c, at : at + 5] = 1
        series = {"beak_tip_m": tip, "contact": contact, "sample_time_s": k / f_s}
        attrs = {"haptic_memory": 0.5, "peak_force_vertical_N": peak, "noise_enabled": False}
        return Row(number, {"body": body, "input": "rapid"}, attrs, series)

    rows = [row(0, "rigid", [210, 280], 55.0), row(1, "flex", [140, 350], 20.0)]  # T/4 = 175 samples
    bodies = StudyResults("paper_bodies_ideal", "bodies", "reduced", rows, 0, 0.0, setting=PAPER_SETTING)
    (note,) = [f for f in findings([bodies]) if f["title"].startswith("The paper bodies' strikes")]
    assert note["title"].endswith("(paper's setting)")
    rigid, flex = note["table"]
    assert (rigid["first_collision_after_t0_s"], rigid["last_class_first_collision_s"]) == (0.3, 0.4)
    assert rigid["collision_after_T/4"] is True and flex["collision_after_T/4"] is False
    assert rigid["quarter_period_s"] == 0.25 and rigid["impact_speed_m_per_s"] == 0.5
    assert rigid["above_rating"] is True and flex["above_rating"] is False
    assert "1 of 2 designs with a stored trajectory strike after T/4 in every class" in note["text"]
    assert "rigid, rapid 0.5 m/s; flex, rapid 0.5 m/s" in note["text"]
    assert "1 of 2 above the MMS101's 40 N rating, largest 55 N" in note["text"]


# Numbers a report sentence may not type in: a digit next to a unit (or a count of classes,
# periods, samples) in any string literal of the report package, docstrings and the paper's own
# claim texts (CLAIMS, quoted from the paper) and the page's CSS aside.
_NUMBER_AND_UNIT = re.compile(
    r"\d(?:[\d.]*\d)?(?:e-?\d+)?\s?(?:%|m/s|N|Hz|ms|s|deg|rad|Nm|Nms|mm|m|kg|g|bits|periods|samples|classes|"
    r"designs|min|deg/s|1/s\^2)(?![A-Za-z0-9_])"
)


def typed_in_numbers(source: str) -> list[str]:
    """The string literals of ``source`` (a module's text) that state a number with a unit."""
    tree = ast.parse(source)
    skip: set[int] = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            if isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
                skip.add(id(body[0].value))  # a docstring
        targets = [t.id for t in getattr(node, "targets", []) if isinstance(t, ast.Name)]
        target = getattr(node, "target", None)
        if isinstance(target, ast.Name):
            targets.append(target.id)
        if {"CLAIMS", "_CSS"} & set(targets):
            skip.update(id(n) for n in ast.walk(node))
        if isinstance(node, ast.FormattedValue) and node.format_spec is not None:
            skip.update(id(n) for n in ast.walk(node.format_spec))  # ".3g" formats, it states nothing
    return [
        n.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in skip
        and _NUMBER_AND_UNIT.search(n.value)
    ]  # fmt: skip


def test_no_report_sentence_types_in_a_number() -> None:
    # The scan finds what it is for: the old fixed impact speed, a count, a rating.
    bad = (
        'def f(x):\n    """Docstrings may say 1.6 m/s."""\n'
        '    return f"paper_best strikes at about 1.6 m/s; {x} of 40 N" + "at 9 classes"\n'
        'CLAIMS = {1: ("t", "low at 240 deg/s")}\n'
    )
    assert sorted(typed_in_numbers(bad)) == [
        " of 40 N",
        "at 9 classes",
        "paper_best strikes at about 1.6 m/s; ",
    ]
    assert typed_in_numbers('x = f"{speed:.3g} m/s, {n} of {total} designs above {RATING:g} N"\n') == []
    modules = sorted((ROOT / "codesign/app/report").glob("*.py"))
    assert {"investigation.py", "claims.py", "html.py", "figures.py"} <= {m.name for m in modules}
    found = {m.name: typed_in_numbers(m.read_text()) for m in modules}
    assert not any(found.values()), found


def test_spearman_matches_a_hand_computed_case() -> None:
    # x = 1..5, y with one tie: ranks y = [0, 1.5, 1.5, 3, 4]; Pearson of the ranks = 0.9747 (by hand).
    assert C.spearman(np.arange(5), np.array([1.0, 2.0, 2.0, 5.0, 9.0])) == pytest.approx(0.97468, abs=1e-5)
    assert C.spearman(np.arange(4), -np.arange(4)) == pytest.approx(-1.0)
    assert C.spearman(np.arange(4), np.ones(4)) == 0.0


def test_every_claim_is_listed_even_without_its_study() -> None:
    claims = C.evaluate_claims([])
    assert [c.number for c in claims] == list(range(1, 9))
    assert {c.verdict for c in claims} == {"not evaluated"}
    assert claims[0].reason == "needs the input_grid study (studies/paper/)"
    paper = C.evaluate_claims([], PAPER_SETTING)
    assert {c.setting for c in paper} == {PAPER_SETTING}
    assert paper[0].reason == "needs the input_grid study (studies/paper/ideal/)"


def test_a_study_that_has_not_finished_its_budget_feeds_no_claim() -> None:
    # A sweep still running (or cut short) holds part of its grid: a claim from it would be
    # measured on the designs that happened to run first.
    grid = grid_results(lambda speed, s, d: 0.9 if 45 <= speed <= 90 else 0.5)
    n = len(grid.rows)
    done, running = grid._replace(n_budget=n), grid._replace(n_budget=n + 5)
    assert done.finished and not running.finished and grid.finished  # no study file: no budget
    assert C.evaluate_claims([done])[0].verdict != "not evaluated"
    cut = C.evaluate_claims([running])
    assert [c.verdict for c in cut[:3]] == ["not evaluated"] * 3
    assert (
        cut[0].reason
        == f"needs the input_grid study (studies/paper/; paper_input_grid has {n} of its {n + 5} trials)"
    )
    assert cut[3].reason == "needs the bodies study (studies/paper/)"  # another study's claim: as before
    failed = grid._replace(rows=grid.rows[:-2], n_failed=2, n_budget=n)  # diverged designs end a trial
    assert failed.finished


def test_each_setting_measures_its_own_studies() -> None:
    def lp(speed: float, s: float, d: float) -> float:
        return 0.9 if 45 <= speed <= 90 else 0.5

    realistic = grid_results(lp)
    paper = grid_results(lambda speed, s, d: 1.0)._replace(
        name="paper_input_grid_ideal", setting=PAPER_SETTING
    )
    both = [paper, realistic]
    a, b = C.evaluate_claims(both, REALISTIC)[0], C.evaluate_claims(both, PAPER_SETTING)[0]
    assert a.studies == ("paper_input_grid",) and a.evidence["best_lp_45_to_90"] == 0.9
    assert b.studies == ("paper_input_grid_ideal",) and b.evidence["best_lp_45_to_90"] == 1.0
    assert (a.setting, b.setting) == (REALISTIC, PAPER_SETTING)
    other = realistic._replace(setting=OTHER_SETTING)
    assert {c.verdict for c in C.evaluate_claims([other], REALISTIC)} == {"not evaluated"}
    from codesign.app.report.html import _html

    by = {s: C.evaluate_claims([other], s) for s in (PAPER_SETTING, REALISTIC)}
    assert "<b>1 claim studies ran in neither setting</b> and measure no claim: paper_input_grid" in _html(
        by, {}, [other], [], ""
    )


def test_unknown_study_is_refused() -> None:
    with pytest.raises(SpecError, match="the report reads the studies of studies/paper/"):
        role_of("quickstart")


# --------------------------------------------------------------------------- end to end


def test_report_from_tiny_stored_studies(tmp_path: Path) -> None:
    """Both settings side by side: the bodies study as it is and in the paper's setting (the
    shipped morphologies/paper_setting.toml), each claim with a verdict per setting."""
    bodies = tmp_path / "paper_bodies.toml"
    bodies.write_text(
        f'name = "paper_bodies"\nbase = "{UNIFORM}"\nn_trials = 2\nanalyses = ["series", "per_joint"]\n'
        + TINY
        + '[sampler]\nname = "grid"\n'
        + '[[parameters]]\nname = "body"\n'
        + "[parameters.presets.flex]\njoints = { stiffness_Nm_per_rad = 0.3024, damping_Nms_per_rad = 0.0504 }\n"
        + "[parameters.presets.rigid]\njoints = { stiffness_Nm_per_rad = 2.7666, damping_Nms_per_rad = 0.3209 }\n"
        + '[[parameters]]\nname = "input"\n[parameters.presets.rapid]\ninput = { period_s = 1.0 }\n'
    )
    ideal = tmp_path / "paper_bodies_ideal.toml"
    setting = (ROOT / "morphologies/paper_setting.toml").as_posix()
    ideal.write_text(
        f'extends = "paper_bodies.toml"\nname = "paper_bodies_ideal"\nbase_changes = "{setting}"\n'
    )
    assert run_worker(load_study(bodies)) == 2 and run_worker(load_study(ideal)) == 2
    out = tmp_path / "report"
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "report", str(bodies), str(ideal), "--out", str(out), "--json"],
        capture_output=True, text=True, cwd=tmp_path, env=this_checkout(),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    printed = json.loads(result.stdout)
    saved = json.loads((out / "claims.json").read_text())
    assert printed == saved
    assert [c["claim"] for c in saved] == list(range(1, 9))
    settings = (PAPER_SETTING, REALISTIC)
    for c in saved:
        assert "verdict" not in c and "evidence" not in c  # no verdict that names no setting
        assert {"claim", "title", "text", "verdict_paper_setting", "verdict_realistic", *settings} <= set(c)
        for name in settings:
            assert c[name]["setting"] == name and c[f"verdict_{name}"] == c[name]["verdict"]
            assert {"verdict", "reason", "evidence", "studies", "stale_trials"} <= set(c[name])
    for k in (3, 4):  # claims 4 and 5, in both settings, each on its own study
        assert (
            saved[k]["verdict_paper_setting"] != "not evaluated"
            and saved[k]["verdict_realistic"] != "not evaluated"
        )
        assert saved[k]["paper_setting"]["studies"] == ["paper_bodies_ideal"]
        assert saved[k]["realistic"]["studies"] == ["paper_bodies"]
    assert saved[0]["verdict_realistic"] == saved[0]["verdict_paper_setting"] == "not evaluated"
    for name in settings:  # claim 5 without an input grid says which half it did not check
        reason = saved[4][name]["reason"]
        assert "not checked (no finished input_grid study)" in reason and "nan" not in reason
    assert saved[0]["paper_setting"]["reason"].endswith("(studies/paper/ideal/)")
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4 and "Claim 8" in html
    assert "<th>paper&#x27;s setting</th><th>realistic</th>" in html
    assert "noise off (idealized sensors)" in html and "noise on (the robot&#x27;s sensors" in html
    for name in settings:
        assert (out / f"figures/claim_5_{name}.png").is_file()
    # Each paper body's strike, in each setting, from its stored trajectory.
    assert (
        html.count("The paper bodies&#x27; strikes") == 2
        and "first_<wbr>collision_<wbr>after_<wbr>t0_<wbr>s" in html
    )
    from codesign.app.report.investigation import findings
    from codesign.app.report.results import load_study_results

    results = [load_study_results(str(p)) for p in (bodies, ideal)]
    assert [r.setting for r in results] == [REALISTIC, PAPER_SETTING]
    notes = {n["title"]: n for n in findings(results)}
    strikes = notes["The paper bodies' strikes: collision time, impact speed, force (paper's setting)"][
        "table"
    ]
    assert sorted(t["design"] for t in strikes) == ["flex, rapid", "rigid, rapid"]
    for t in strikes:
        assert t["period_s"] == 1.0 and t["quarter_period_s"] == 0.25
        assert 0 < t["first_collision_after_t0_s"] < 1 and 0 < t["impact_speed_m_per_s"] < 10
        assert t["collision_after_T/4"] == (
            t["first_collision_after_t0_s"] > 0.25 and t["last_class_first_collision_s"] > 0.25
        )
        assert t["above_rating"] == (t["peak_force_vertical_N"] > 40)


def test_report_of_a_missing_study_writes_nothing(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "report", "paper_bodies", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, cwd=tmp_path, env=this_checkout(),
    )  # fmt: skip
    assert result.returncode == 2
    assert result.stderr.startswith("codesign: error: paper_bodies: storage = 'sqlite:///")
    assert "\n" not in result.stderr.rstrip("\n")
    assert not (tmp_path / "r").exists()


def test_series_round_trip_through_the_artifact_store(tmp_path: Path) -> None:
    from codesign.app.report.results import load_study_results

    path = tmp_path / "paper_realtime.toml"
    path.write_text(
        f'name = "paper_realtime"\nbase = "{UNIFORM}"\nn_trials = 1\nanalyses = ["series"]\n' + TINY
        + '[sampler]\nname = "grid"\n[[parameters]]\nname = "design"\n[parameters.presets.uniform]\n'
    )  # fmt: skip
    run_worker(load_study(path))
    res = load_study_results(str(path))
    assert res.role == "realtime" and len(res.rows) == 1
    s = res.rows[0].series
    assert s["accuracy_mean"].dtype == np.float32 and s["esp_sigma"].shape[1] == 17
    assert s["beak_tip_m"].shape[-1] == 2 and s["contact"].shape == s["beak_tip_m"].shape[:-1]


def test_a_gap_inside_the_standard_errors_is_not_a_difference() -> None:
    a = Row(0, {}, {"haptic_memory": 0.56, "haptic_memory_se": 0.03}, {})
    b = Row(1, {}, {"haptic_memory": 0.50, "haptic_memory_se": 0.04}, {})
    assert C._margin(a, b, "haptic_memory") == pytest.approx(0.1)  # 2 sqrt(0.03^2 + 0.04^2)
    assert C._margin(Row(2, {}, {}, {}), None, "haptic_memory") == C.MARGIN  # no SE recorded

    # Claim 7: muscle + ligament 0.3 above uniform in HM counts with small errors, not with large.
    def row(n: int, cond: str, hm: float, se: float, caudal: float) -> Row:
        pj = [0.5] * 12 + [caudal] * 5
        attrs = {"learning_performance": 0.9, "haptic_memory": hm, "haptic_memory_se": se,
                 "per_joint": {"learning_performance": pj}}  # fmt: skip
        return Row(n, {"condition": cond}, attrs, {})

    def lig(se: float) -> StudyResults:
        rows = [row(0, "uniform", 0.5, se, 0.4), row(1, "ligament", 0.6, se, 0.7),
                row(2, "muscle", 0.6, se, 0.4), row(3, "muscle_ligament", 0.8, se, 0.8)]  # fmt: skip
        return StudyResults("paper_ligaments", "ligaments", "reduced", rows, 0, 0.0)

    assert C.claim_7(lig(0.01)).verdict == "reproduced"
    assert C.claim_7(lig(0.15)).verdict != "reproduced"


def test_findings_show_the_noise_model_and_its_sensitivity_checks() -> None:
    from codesign.app.report.investigation import findings
    from codesign.app.report.results import role_of

    assert role_of("noise_motor_sensitivity") == "check_motor_jitter"
    assert role_of("noise_sensors_sensitivity") == "check_sensors"
    rows = [
        Row(
            k,
            {"body": body, "motor": motor},
            {
                "learning_performance": 0.9,
                "haptic_memory": hm,
                "objective": 0.9 * hm,
                "objective_se": 0.02,
                "information_objective": hm / 2,
            },
            {},
        )  # fmt: skip
        for k, (body, motor, hm) in enumerate(
            [
                ("flex", "none", 0.5),
                ("flex", "assumed", 0.45),
                ("rigid", "none", 0.4),
                ("rigid", "assumed", 0.38),
            ]
        )
    ]
    motor = StudyResults("noise_motor_sensitivity", "check_motor_jitter", "reduced", rows, 0, 0.0)
    out = findings([motor])
    titles = [f["title"] for f in out]
    assert any(t.startswith("Motor jitter") for t in titles)
    assert any(t.startswith("Changed: the robot's sensors") for t in titles)
    table = next(f for f in out if f["title"].startswith("Motor jitter"))["table"]
    assert [(r["body"], r["motor"], r["HM"]) for r in table] == [
        ("flex", "assumed", 0.45), ("flex", "none", 0.5), ("rigid", "assumed", 0.38), ("rigid", "none", 0.4)
    ]  # fmt: skip
    assert table[0]["LP_x_HM_se"] == 0.02
    assert not any(t.startswith("Beak force") for t in titles)  # no design recorded its force
    hard = motor._replace(
        rows=[r._replace(attrs={**r.attrs, "peak_force_vertical_N": 30.0 + 10 * r.number}) for r in rows]
    )
    force = next(f for f in findings([hard]) if f["title"].startswith("Beak force"))
    assert force["text"].startswith("2 of 4 designs strike harder than the sensor's 40 N load rating")
    assert force["table"][0]["peak_force_vertical_N"] == 60.0


def test_a_model_note_table_may_wrap_its_headers():
    """The free-modes note has 15 snake_case columns; its headers may break after each "_" so
    the table fits the page (it was 1706 px wide in a 1280 px window)."""
    from codesign.app.report.html import _html

    note = {"title": "t", "text": "x", "table": [{"slowest_mode_Hz": 0.6, "left_after_one_period": 0.2}]}
    page = _html({}, {}, [], [note], "")
    assert "<th>slowest_<wbr>mode_<wbr>Hz</th>" in page and "th { overflow-wrap: anywhere; }" in page


def _log_axis_labels_overlap(fig) -> list[tuple[str, str]]:
    """The pairs of tick labels (major and minor) of a log axis of ``fig`` that overlap as drawn."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    pairs = []
    for ax in fig.axes:
        frame = ax.get_window_extent(renderer)
        for axis, along in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            if axis.get_scale() != "log":
                continue
            lo, hi = (frame.x0, frame.x1) if along == "x" else (frame.y0, frame.y1)
            boxes = []
            for label in axis.get_ticklabels(which="both"):
                box = label.get_window_extent(renderer)
                middle = (box.x0 + box.x1) / 2 if along == "x" else (box.y0 + box.y1) / 2
                if label.get_visible() and label.get_text() and lo - 1 <= middle <= hi + 1:
                    boxes.append((label.get_text(), box))
            pairs += [(a, b) for i, (a, p) in enumerate(boxes) for b, q in boxes[i + 1 :] if p.overlaps(q)]
    return pairs


def test_the_reports_log_axes_never_overlap_their_tick_labels() -> None:
    """The issue: on a log axis shorter than a decade or two, matplotlib labels the minor ticks
    (2 x 10^1, 3 x 10^1, 4 x 10^1, ...) and they overlap; the report's figures label 1-2-5 ticks
    in plain numbers instead."""
    from codesign.app.plotting import pyplot
    from codesign.app.report.figures import FIGURES

    def lp(speed: float, s: float, d: float) -> float:
        return (0.9 if 45 <= speed <= 90 else 0.5) if s == (10.0 if speed <= 45 else 0.1) else 0.2

    grid = grid_results(lp)  # input speeds 15 ... 240 deg/s, as the paper's grid
    windows = {"paper_best": {"windows": [10, 20, 50, 100, 200, 350, 700], "accuracy": [0.5] * 7}}
    two = {"hm": [[0.5, 0.6], [0.7, 0.8]], "damping_ratio": [0.5, 2.0], "stiffness_ratio": [0.5, 2.0],
           "caudal_damping": 0.09, "by_caudal_damping": [
               {"caudal_damping_Nms_per_rad": d, "best_hm": 0.6, "uniform_hm": 0.5} for d in (0.03, 0.09, 0.3)]}  # fmt: skip
    claims = [C.claim_1(grid), C.claim_2(grid), C.claim_8([]), C.claim_6(None, None)]
    claims[2] = claims[2]._replace(verdict="partly", figure=windows)
    claims[3] = claims[3]._replace(verdict="partly", figure={"two_region": two})
    plt = pyplot()
    for claim in claims:
        fig = FIGURES[claim.number](claim)
        assert any(a.get_xscale() == "log" or a.get_yscale() == "log" for a in fig.axes)
        assert _log_axis_labels_overlap(fig) == [], f"claim {claim.number}"
        plt.close(fig)


def test_log_tick_values_are_1_2_5_on_short_axes_and_decades_on_long_ones() -> None:
    from codesign.app.plotting import log_tick_values

    assert log_tick_values(15.0, 250.0) == [20.0, 50.0, 100.0, 200.0]  # claim 1's input speeds
    assert log_tick_values(0.15, 0.6) == [0.2, 0.3, 0.5]
    assert log_tick_values(0.1, 17.5) == [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]  # the S range
    assert log_tick_values(0.05, 500.0) == [0.1, 1.0, 10.0, 100.0]
    assert log_tick_values(1e-4, 1e4) == [1e-4, 1e-2, 1.0, 1e2, 1e4]  # every other decade
    assert log_tick_values(0.3, 0.45) == [0.3, 0.4] and log_tick_values(1.0, 1.01) == [1.0, 1.01]
    with pytest.raises(ValueError, match="expected 0 < low < high"):
        log_tick_values(0.0, 1.0)


def test_provenance_counts_an_interrupted_trial_apart(tmp_path: Path) -> None:
    """docs/reproduction/provenance.py: a trial interrupted by a shut-down machine (FAIL without a
    reason; the resume ran its point again) is named apart and left out of the compute, whose
    span would run to the resume; a recorded failure (a reason) is one of the ended trials."""
    import optuna
    from optuna.trial import TrialState

    from codesign.store.record import FAIL_REASON

    path = study_file(tmp_path, "n_trials = 1\n" + TINY + '[sampler]\nname = "grid"\n' + PRESETS)
    assert run_worker(load_study(path)) == 1
    ostudy = optuna.load_study(study_name="s", storage="sqlite:///runs/s/study.db")
    interrupted = ostudy.ask()
    ostudy.tell(interrupted, state=TrialState.FAIL)
    diverged = ostudy.ask()
    diverged.set_user_attr(FAIL_REASON, "diverged")
    ostudy.tell(diverged, state=TrialState.FAIL)
    script = ROOT / "docs/reproduction/provenance.py"
    result = subprocess.run(
        [sys.executable, str(script), str(path)], capture_output=True, text=True, cwd=tmp_path, env=this_checkout()
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    row = next(line for line in result.stdout.splitlines() if line.startswith(f"| `{path}`"))
    assert "| 1 of 2 (1 interrupted, run again) |" in row
