"""Hardware transfer end to end: build sheets, the transfer gap and buildable studies."""

from __future__ import annotations

import json
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from codesign.app.cli import main
from codesign.app.hardware.build_sheet import FILES, dump_toml
from codesign.app.hardware.transfer_gap import PLOTTED, SCORES, gap_plot_data, transfer_gap
from codesign.design.spec import JOINT_NAMES, load_morphology, morphology_from_dict
from codesign.parts.mapping import check_strain_as_built, given_motion, map_design, measure_motion
from codesign.parts.pads import load_pad_catalog
from codesign.score.fidelity import FIDELITIES
from tests.conftest import ROOT, TINY

PAPER_BEST = str(ROOT / "morphologies/paper_best.toml")


def test_dump_toml_round_trips_a_spec():
    data = {
        "name": "x",
        "joints": {"layout": "per_joint", "friction_Nm": [0.0, 0.5]},
        "a": {"b": {"c": True}},
    }
    assert tomllib.loads(dump_toml(data)) == data


def test_build_sheet_cli_writes_every_file_and_prints_the_rows(tmp_path, capsys):
    out = tmp_path / "sheet"
    assert main(["build-sheet", PAPER_BEST, "--out", str(out), "--json", "--mc-samples", "200"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["joint"] for r in rows] == list(JOINT_NAMES)
    for key in ("joint", "material", "target_stiffness", "predicted_stiffness", "stiffness_error",
                "target_damping", "predicted_damping", "damping_error", "stiffness_p5", "stiffness_p95"):  # fmt: skip
        assert key in rows[0]
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    as_built = load_morphology(out / "as_built.toml")
    assert as_built.joints.friction_Nm == pytest.approx([r["brake_torque_Nm"] for r in rows], abs=1e-6)
    assert as_built.ligaments.stiffness_N_per_m == pytest.approx(
        [r["predicted_ligament_N_per_m"] for r in rows], abs=1e-5
    )
    html = (out / "build_sheet.html").read_text()
    assert "<table>" in html and "http" not in html and "src=" not in html  # self-contained
    md = (out / "build_sheet.md").read_text()
    for section in ("## Joints", "## Bill of materials: pads", "## Bill of materials: silicone", "## Casting plan",
                    "## Springs", "## Brake settings"):  # fmt: skip
        assert section in md
    assert "UNSOURCED ASSUMPTION" in md
    assert (out / "build_sheet.csv").read_text().splitlines()[0].startswith("joint,region,material,")


def test_the_sheet_flags_pads_past_the_strain_limit_at_the_as_built_necks_motion(tmp_path, capsys):
    # paper_best with the 10 g vertebrae and 30 g head of the model before issue 24 (at the
    # as-built default masses its ligaments cannot carry the heavier neck within their span and
    # one shared pad that C6's larger swing allows is too soft: every joint misses, the rule
    # below would have nothing to show). At the motion of its target every pad is inside the
    # limit and every joint meets the tolerance, but the neck as built (brakes as friction, its
    # structure and parts' masses) swings further and strains some pads past it. The sheet
    # used to pass them (exit 0 with --strict).
    light = tmp_path / "paper_best.toml"
    light.write_text(
        (ROOT / "morphologies/paper_best.toml").read_text()
        + "\n[geometry]\nlink_mass_kg = 0.01\nhead_mass_kg = 0.03\n"
    )
    out = tmp_path / "sheet"
    argv = ["build-sheet", str(light), "--out", str(out), "--json", "--mc-samples", "20", "--strict"]
    assert main(argv) == 1
    captured = capsys.readouterr()
    rows = json.loads(captured.out)
    limit = load_pad_catalog().max_strain
    assert all(r["pad_strain"] <= limit for r in rows)  # the target's motion passes every pad
    # The as-built motion, measured here independently on the as_built.toml the sheet wrote.
    peak = measure_motion(load_morphology(out / "as_built.toml")).peak_angle_rad
    assert [r["as_built_peak_angle_rad"] for r in rows] == pytest.approx(peak, abs=1e-6)
    strain = [r["pad_offset_m"] / r["pad_thickness_m"] * p for r, p in zip(rows, peak, strict=True)]
    assert [r["as_built_pad_strain"] for r in rows] == pytest.approx(strain, abs=1e-6)
    over = [r["joint"] for r, x in zip(rows, strain, strict=True) if x > limit]
    assert over and [r["joint"] for r in rows if not r["reachable"]] == over
    for r in rows:
        assert ("as built > 30 %" in r["flags"]) == (r["joint"] in over)
    assert f"{len(over)} past the pad strain limit as built" in captured.err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["build-sheet", "nope.toml"], "codesign: error: nope.toml: <file> = 'nope.toml': file not found"),
        (
            ["build-sheet", PAPER_BEST, "--study", "quickstart"],
            f"codesign: error: <arguments>: SPEC | --study = '{PAPER_BEST}': give a morphology file or --study, not both",
        ),
        (
            ["build-sheet", PAPER_BEST, "--trial", "3"],
            f"codesign: error: {PAPER_BEST}: --trial/--best = 3: only with --study",
        ),
        (
            ["build-sheet", "--study", "no_such_study"],
            "codesign: error: no_such_study: storage = 'sqlite:///runs/no_such_study/study.db': no such study "
            "database; run codesign optimize or sweep, or pass --storage",
        ),
        (
            ["transfer-gap", PAPER_BEST, "--fidelity", "slow"],
            f"codesign: error: --fidelity: fidelity = 'slow': expected one of: {', '.join(FIDELITIES)}",
        ),
        (
            ["build-sheet", PAPER_BEST, "--amplitude-rad", "0"],
            "codesign: error: --amplitude-rad: amplitude_rad = 0.0: expected a number > 0 [rad]",
        ),
        (
            ["transfer-gap", PAPER_BEST, "--pads", "d4_t10_r6", "--pads", "d4_t99_r6"],
            "codesign: error: --pads: pads = 'd4_t99_r6': expected a pad geometry of data/pads.toml "
            '"dD_tT_rR" in mm (210), e.g. d4_t10_r6',
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, message, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == message
    assert not out.exists()


def test_pads_confine_the_sheet_to_the_named_geometries(tmp_path, capsys):
    argv = ["build-sheet", PAPER_BEST, "--amplitude-rad", "0.1", "--mc-samples", "20", "--json"]
    assert main([*argv, "--pads", "d4_t10_r6", "--out", str(tmp_path / "a")]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {(r["pad_diameter_m"], r["pad_thickness_m"], r["pad_offset_m"]) for r in rows} == {
        (0.004, 0.01, 0.006)
    }
    # The softest pad of the catalogue cannot give paper_best's stiffness: every joint is flagged.
    assert all(r["stiffness_error"] < -10 and "stiffness off by" in r["flags"] for r in rows)


def test_bad_spring_catalogue_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "vendor.csv"
    bad.write_text("part,source\n")
    out = tmp_path / "out"
    assert main(["build-sheet", PAPER_BEST, "--springs", str(bad), "--out", str(out)]) == 2
    assert capsys.readouterr().err.startswith(
        f"codesign: error: {bad}: rows = 0: expected at least one spring"
    )
    assert not out.exists()


def _tiny_fidelity():
    return replace(
        FIDELITIES["quick"], n_initial_states=3, n_periods=3, n_washout=1, n_train=2, n_combinations=1
    )


def test_transfer_gap_of_the_fixed_value_at_a_tiny_fidelity():
    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    gap = transfer_gap(build, _tiny_fidelity(), n_samples=2, seed=1)
    js = gap.to_json()
    assert js["n_samples"] + len(js["failures"]) == 2
    for part in ("target", "as_built", "as_built_viscous"):
        # Each score by its name: LP x HM is lp_x_hm, never "objective" (its stored name).
        assert list(js[part]) == list(SCORES) == [
            "learning_performance", "haptic_memory", "lp_x_hm", "info_lp_x_hm", "info_lp", "info_hm"
        ]  # fmt: skip
        assert all(0.0 <= js[part][k] <= 1.0 for k in PLOTTED)
        assert js[part]["lp_x_hm"] == pytest.approx(
            js[part]["learning_performance"] * js[part]["haptic_memory"], abs=1e-5
        )
    assert js["objective"] is None  # a design file: no study's objective
    assert "as_measured" not in js and "measured_gap" not in js  # no measured body given
    data = gap_plot_data(gap)
    assert data.scores == PLOTTED and data.target.shape == (4,)
    assert data.samples.shape == (js["n_samples"], 4) and gap.samples.shape == (js["n_samples"], 6)
    st = gap.stats()
    assert st["lp_x_hm"]["p5"] <= st["lp_x_hm"]["mean"] <= st["lp_x_hm"]["p95"]
    assert js["gap"]["lp_x_hm"] == pytest.approx(
        js["as_built"]["lp_x_hm"] - js["target"]["lp_x_hm"], abs=1e-5
    )


def test_plots_of_the_transfer_gap(tmp_path):
    from codesign.app.hardware.plots import plot_joint_targets, plot_transfer_gap
    from codesign.app.hardware.transfer_gap import TransferGap
    from codesign.parts.mapping import monte_carlo

    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    s = {"learning_performance": 0.9, "haptic_memory": 0.8, "lp_x_hm": 0.72, "info_lp_x_hm": 0.5,
         "info_lp": 1.2, "info_hm": 1.1}  # fmt: skip
    samples = np.array([[0.9, 0.8, 0.72, 0.5, 1.2, 1.1], [0.8, 0.7, 0.56, 0.4, 1.0, 1.0]])
    gap = TransferGap("fixed", "quick", 0, s, s, s, samples, objective="lp_x_hm")
    plot_transfer_gap(gap_plot_data(gap), tmp_path / "gap.png")
    plot_joint_targets(build, monte_carlo(build, 100, 0), tmp_path / "joints.png")
    assert (tmp_path / "gap.png").stat().st_size > 1000 and (tmp_path / "joints.png").stat().st_size > 1000


def test_buildable_study_records_the_hardware_constraint_and_builds_its_best(tmp_path, monkeypatch, capsys):
    from codesign.search import load_study, optimize

    text = (ROOT / "studies/buildable.toml").read_text()
    text = text.replace('base = "../morphologies/', f'base = "{(ROOT / "morphologies").as_posix()}/')
    text = text.replace("n_trials = 30", "n_trials = 3").replace(
        "n_startup_trials = 8", "n_startup_trials = 2"
    )
    # The pads' strain at the motion of the neck as built, bounded too (one more simulation each).
    strain = '\n[[constraints]]\nmetric = "hardware_pad_strain_pct"\nmax = 30.0\n'
    path = tmp_path / "buildable.toml"
    path.write_text(text + strain + TINY)
    study = load_study(path)
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    monkeypatch.chdir(tmp_path)
    summary = optimize(study, storage)
    assert summary["trials"]["complete"] == 3 and "feasible" in summary
    from codesign.search.analysis import load_results

    ostudy, _ = load_results(str(path), storage)
    for t in ostudy.trials:
        a = t.user_attrs
        assert a["hardware_error_pct"] >= 0 and a["hardware_pad_strain_pct"] > 0
        assert a["constraint_violations"] == [
            pytest.approx(a["hardware_error_pct"] - 10.0),
            pytest.approx(a["hardware_pad_strain_pct"] - 30.0),
        ]
    # The strain recorded is the build sheet's as-built check of the same design.
    t = ostudy.trials[0]
    checked = check_strain_as_built(map_design(study.morphology(t.params)))
    assert t.user_attrs["hardware_pad_strain_pct"] == pytest.approx(
        100.0 * max(j.parts["pad"].fields["as_built_pad_strain"] for j in checked.joints)
    )
    feasible = [t for t in ostudy.trials if max(t.user_attrs["constraint_violations"]) <= 0.0]
    if feasible:
        out = tmp_path / "sheet"
        assert (
            main(["build-sheet", "--study", str(path), "--storage", storage, "--best", "--out", str(out)])
            == 0
        )
        assert (out / "as_built.toml").is_file()
    else:  # no buildable trial in 3: --best says so
        assert (
            main(["build-sheet", "--study", str(path), "--storage", storage, "--out", str(tmp_path / "x")])
            == 2
        )
        assert "no complete feasible trial" in capsys.readouterr().err


def test_a_rounded_negative_zero_reads_as_zero_on_the_sheet():
    from codesign.parts.kind import cell as _fmt

    assert _fmt(-0.0) == "0" and _fmt(-0.04) == "-0.04" and _fmt(float("nan")) == "n/a"


def test_transfer_gap_scores_the_measured_body_beside_target_and_as_built():
    # The measured body (codesign logs identify's spec) is evaluated like the target: given the
    # target itself, its column is the target's and its gap 0.
    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    js = transfer_gap(build, _tiny_fidelity(), n_samples=1, seed=1, measured=morph).to_json()
    assert list(js["as_measured"]) == list(SCORES)
    assert js["as_measured"] == pytest.approx(js["target"], abs=1e-12)
    assert all(v == pytest.approx(0.0, abs=1e-12) for v in js["measured_gap"].values())


def test_a_trial_s_design_keeps_its_name_through_a_later_change(monkeypatch):
    # build-sheet / transfer-gap --study name the design <study>_trial<N>; a fidelity applied
    # afterwards parses the spec again, so the name must be in the spec, not only on the object.
    from codesign.app.hardware import source
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity

    class _Study:
        name = "grid"

        def morphology(self, params):
            return morphology_from_dict({"name": "uniform"})

    monkeypatch.setattr(source, "_chosen_trial", lambda study, storage, trial, best: (_Study(), {}, 3))
    morph = source.load_design(study="grid")
    assert morph.name == "grid_trial3"
    assert apply_fidelity(morph, resolve_fidelity("quick")).name == "grid_trial3"
