"""The paper report: preset parameters, extends, analyses, the claim rules on synthetic
results with known verdicts, and one end-to-end report from tiny stored studies."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from codesign.app.report import claims as C
from codesign.app.report.results import ROLES, Row, StudyResults, role_of
from codesign.design.spec import load_morphology
from codesign.exceptions import SpecError
from codesign.score.evaluate import evaluate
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

    def rt(hold: float, acc: list[float]) -> StudyResults:
        info = {"windows": [10, 50, 100, 700], "accuracy_mean": acc, "switching_hold": hold,
                "switching_update": 0.9, "switching_accuracy": 0.8}  # fmt: skip
        return StudyResults(
            "paper_realtime", "realtime", "reduced", [Row(0, {"design": "x"}, {"realtime": info}, {})], 0, 0.0
        )

    assert C.claim_8(rt(0.9, [0.5, 0.8, 0.9, 1.0])).verdict == "reproduced"
    assert C.claim_8(rt(0.5, [0.5, 0.8, 0.9, 1.0])).verdict == "partly"
    assert C.claim_8(rt(0.5, [0.9, 0.3, 0.9, 1.0])).verdict == "not reproduced"  # not graceful, no hold


def test_spearman_matches_a_hand_computed_case() -> None:
    # x = 1..5, y with one tie: ranks y = [0, 1.5, 1.5, 3, 4]; Pearson of the ranks = 0.9747 (by hand).
    assert C.spearman(np.arange(5), np.array([1.0, 2.0, 2.0, 5.0, 9.0])) == pytest.approx(0.97468, abs=1e-5)
    assert C.spearman(np.arange(4), -np.arange(4)) == pytest.approx(-1.0)
    assert C.spearman(np.arange(4), np.ones(4)) == 0.0


def test_every_claim_is_listed_even_without_its_study() -> None:
    claims = C.evaluate_claims([])
    assert [c.number for c in claims] == list(range(1, 9))
    assert {c.verdict for c in claims} == {"not evaluated"}


def test_unknown_study_is_refused() -> None:
    with pytest.raises(SpecError, match="the report reads the studies of studies/paper/"):
        role_of("quickstart")


# --------------------------------------------------------------------------- end to end


def test_report_from_tiny_stored_studies(tmp_path: Path) -> None:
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
    assert run_worker(load_study(bodies)) == 2
    out = tmp_path / "report"
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "report", str(bodies), "--out", str(out), "--json"],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    printed = json.loads(result.stdout)
    saved = json.loads((out / "claims.json").read_text())
    assert [c["claim"] for c in saved] == list(range(1, 9))
    assert all({"claim", "verdict", "evidence"} <= set(c) for c in saved)
    assert [c["verdict"] for c in printed] == [c["verdict"] for c in saved]
    assert saved[3]["verdict"] != "not evaluated" and saved[4]["verdict"] != "not evaluated"
    assert saved[0]["verdict"] == "not evaluated"
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 2 and "Claim 8" in html
    assert (out / "figures/claim_5.png").is_file()


def test_report_of_a_missing_study_writes_nothing(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "report", "paper_bodies", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, cwd=tmp_path,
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
    page = _html([], {}, [], [note], "")
    assert "<th>slowest_<wbr>mode_<wbr>Hz</th>" in page and "th { overflow-wrap: anywhere; }" in page
