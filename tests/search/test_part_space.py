"""Studies in part space (issue 14, section 2): real parts as parameters, every trial as built."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from codesign.design.spec import JOINT_NAMES
from codesign.exceptions import SpecError
from codesign.search.study import load_study
from tests.conftest import TINY

ROOT = Path(__file__).resolve().parents[2]
REGIONS = (ROOT / "morphologies/cranial_caudal.toml").as_posix()
LIGAMENTS = (ROOT / "morphologies/paper_best.toml").as_posix()

#: A complete two-region part space: a silicone per region, one pad for the neck, a brake per region.
PARTS = """
[[parameters]]
name = "cranial_silicone"
part = "silicone"
region = "cranial"
choices = ["ecoflex_00_30", "dragon_skin_10"]

[[parameters]]
name = "caudal_silicone"
part = "silicone"
region = "caudal"
choices = ["dragon_skin_30", "mold_star_30"]

[[parameters]]
name = "pad"
part = "mould"
choices = ["d8_t8_r8", "d6_t6_r7"]

[[parameters]]
name = "cranial_brake"
part = "brake_Nm"
region = "cranial"
low = 0.0
high = 0.1

[[parameters]]
name = "caudal_brake"
part = "brake_Nm"
region = "caudal"
low = 0.0
high = 0.1
"""
CHOSEN = {
    "cranial_silicone": "dragon_skin_10",
    "caudal_silicone": "mold_star_30",
    "pad": "d8_t8_r8",
    "cranial_brake": 0.02,
    "caudal_brake": 0.0,
}


def write_study(tmp_path: Path, body: str, base: str = REGIONS, space: str = 'space = "parts"\n') -> Path:
    path = tmp_path / "p.toml"
    path.write_text(f'name = "p"\nbase = "{base}"\n{space}fidelity = "quick"\n' + body)
    return path


def _replace_param(body: str, name: str, new: str) -> str:
    """``body`` with the [[parameters]] table named ``name`` replaced by ``new``."""
    tables = body.split("[[parameters]]")
    return "[[parameters]]".join(new if f'name = "{name}"' in t else t for t in tables)


BRAKE_C = 'name = "cranial_brake"\npart = "brake_Nm"\nregion = "cranial"\n'


@pytest.mark.parametrize(
    ("space", "body", "expected"),
    [
        ("", PARTS, "parameters[0].part = 'silicone': a part parameter needs space = \"parts\""),
        ('space = "part"\n', PARTS, "space = 'part': expected one of: spec, parts"),
        (None, PARTS.replace('part = "silicone"', 'part = "glue"', 1), "parameters[0].part = 'glue': expected one of"),
        (None, PARTS.replace('"ecoflex_00_30"', '"sorta_clear_40"'),
         "parameters[0].choices = 'sorta_clear_40': expected a castable silicone of the library"),
        (None, PARTS.replace('region = "cranial"', 'region = "tail"', 1),
         "parameters[0].region = 'tail': expected a region of the base: caudal, cranial"),
        (None, PARTS.replace('"d6_t6_r7"', '"d9_t6_r7"'), "parameters[2].choices = 'd9_t6_r7': not a catalogue pad"),
        (None, PARTS.replace('"d6_t6_r7"', '"big"'), "parameters[2].choices = 'big': expected a pad geometry"),
        (None, _replace_param(PARTS, "cranial_brake", f"\n{BRAKE_C}low = 0.0\nhigh = 3.0\n"),
         "parameters[3].high = 3.0: expected a torque within the Tsubakimoto MK08 friction brake's range 0-2 Nm"),
        (None, _replace_param(PARTS, "cranial_brake", f"\n{BRAKE_C}low = 0.0\nhigh = 0.09\nstep = 0.003\n"),
         "parameters[3].step = 0.003: expected a multiple of the brake's resolution 0.005 Nm"),
        (None, _replace_param(PARTS, "cranial_brake", '\nname = "x"\nlow = 0.0\nhigh = 0.1\n'),
         "parameters[3].path = None: expected part = silicone, mould, brake_Nm"),
        (None, _replace_param(PARTS, "cranial_brake", '\nname = "b2"\npart = "brake_Nm"\nregion = "caudal"\n'),
         "parameters[4] = 'caudal_brake': C6 already gets its brake from parameters[3] ('b2')"),
        (None, PARTS.split("[[parameters]]\nname = \"cranial_brake\"")[0] + "\n[[parameters]]\n" + BRAKE_C
         + "low = 0.0\nhigh = 0.1\n",
         "parameters = 'brake for C6, C7"),
        (None, PARTS + '\n[[parameters]]\nname = "k"\npart = "spring"\nchoices = ["Lee EIM 025A 01"]\n',
         "parameters[5].part = 'spring': the base morphology has no ligaments"),
        (None, PARTS + '\n[[parameters]]\nname = "S"\npath = "joints.stiffness_Nm_per_rad"\nlow = 0.1\nhigh = 1.0\n',
         "parameters[5].path = 'joints.stiffness_Nm_per_rad': in part space the parts give the joints"),
    ],
)  # fmt: skip
def test_part_parameters_are_checked_at_load(
    tmp_path: Path, space: str | None, body: str, expected: str
) -> None:
    path = write_study(tmp_path, body) if space is None else write_study(tmp_path, body, space=space)
    with pytest.raises(SpecError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {expected}"), message


def test_cli_refuses_a_bad_part_study_in_one_line_with_exit_2(tmp_path: Path, capsys) -> None:
    from codesign.app.cli import main

    path = write_study(tmp_path, PARTS.replace('"d6_t6_r7"', '"d9_t6_r7"'))
    db = tmp_path / "x.db"
    assert main(["optimize", str(path), "--storage", f"sqlite:///{db}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"codesign: error: {path}: parameters[2].choices")
    assert not db.exists()


def test_a_trial_is_the_as_built_design_of_its_parts_and_maps_back_unflagged(tmp_path: Path) -> None:
    from codesign.parts.brakes import load_brakes
    from codesign.parts.electronics import load_fixed_parts, load_structure
    from codesign.parts.mapping import map_design
    from codesign.parts.materials import load_materials, tan_delta

    study = load_study(write_study(tmp_path, PARTS))
    morph = study.morphology(CHOSEN)
    # Independently of the build: the pad physics (two discs at +-r, Gent-Lindley, their tilt),
    # the loss factor at the pecking frequency, the brakes as friction, the masses on the vertebrae.
    lib, w = load_materials(), 2 * math.pi / study.base.input.period_s
    d = t = r = 8e-3
    brake = load_brakes()["mk08"]
    per_joint = sum(p.quantity * p.mass_kg for p in load_fixed_parts() if p.per == "joint")
    vertebra = sum(p.quantity * p.mass_kg for p in load_structure() if p.per == "joint")
    for k, j in enumerate(JOINT_NAMES):
        cranial = j in study.base.joints.regions["cranial"]
        mat = lib["dragon_skin_10" if cranial else "mold_star_30"]
        s_f = d / (4 * t)
        E = mat.nominal_modulus_Pa
        k_pad = 2 * E * (1 + 2 * s_f**2) * math.pi * d**2 / 4 * r**2 / t
        k_pad += 2 * E * (1 + 2 / 3 * s_f**2) * math.pi * d**4 / (64 * t)
        assert morph.joints.stiffness_Nm_per_rad[k] == pytest.approx(k_pad, rel=1e-9)
        c_pad = k_pad * tan_delta(mat, w / (2 * math.pi)) / w
        assert morph.joints.damping_Nms_per_rad[k] == pytest.approx(c_pad, rel=1e-9)
        tau = 0.02 if cranial else 0.0
        assert morph.joints.friction_Nm[k] == pytest.approx(tau)
        pads = 2 * math.pi * d**2 / 4 * t * 1000 * mat.get("specific_gravity")
        added = (brake.mass_kg if tau > 0 else 0.0) + per_joint + pads
        # The vertebra's structure plus its parts (not the base's mass plus the parts: issue 24).
        assert morph.geometry.link_mass_kg[k] == pytest.approx(vertebra + added)
    # Buildable by construction: the default mapping of the build's target (S and the
    # equivalent D of those parts) meets every joint with the same silicones.
    build = study.build(CHOSEN)
    assert build.unreachable == []
    back = map_design(build.morphology, build.motion, materials=["dragon_skin_10", "mold_star_30"])
    assert back.unreachable == [] and back.max_error_pct < 1.0
    assert [j.parts["brake"].fields["brake_torque_Nm"] for j in back.joints] == pytest.approx(
        [j.parts["brake"].fields["brake_torque_Nm"] for j in build.joints]
    )


def test_stock_springs_side_by_side_set_the_ligament_rates(tmp_path: Path) -> None:
    from codesign.parts.springs import load_springs

    body = PARTS.replace('region = "cranial"', 'region = "cranial"', 1) + (
        '\n[[parameters]]\nname = "cranial_springs"\npart = "spring"\nregion = "cranial"\n'
        'choices = ["Lee EIM 025A 01 x2", "Lee EIM 020A 01"]\n'
        '\n[[parameters]]\nname = "caudal_spring"\npart = "custom_spring_N_per_m"\nregion = "caudal"\n'
        "low = 5000.0\nhigh = 8000.0\n"
    )
    # 6000 N/m: with the as-built masses (issue 24) the caudal pretension reaches 55 N at C18; a
    # softer made-to-order spring would have to stretch beyond its span to carry it (2500 N/m,
    # the rate of this test before, no longer fits from C14 on, 5000 N/m from C17).
    study = load_study(write_study(tmp_path, body, base=LIGAMENTS))
    morph = study.morphology({**CHOSEN, "cranial_springs": "Lee EIM 025A 01 x2", "caudal_spring": 6000.0})
    rate = {s.part: s.rate_N_per_m for s in load_springs()}["Lee EIM 025A 01"]
    rates = np.array(morph.ligaments.stiffness_N_per_m)
    assert rates[:4] == pytest.approx(2 * rate)
    assert rates[4:] == pytest.approx(6000.0, rel=0.05)  # the made-to-order springs' own rates
    record = study.build({**CHOSEN, "cranial_springs": "Lee EIM 025A 01 x2", "caudal_spring": 6000.0})
    assert (
        all(j.parts["spring"].fields["spring_custom"] for j in record.joints[4:])
        and not record.joints[0].parts["spring"].fields["spring_custom"]
    )


def _optimize(path: Path, storage: str):
    from codesign.search import optimize

    return optimize(load_study(path), storage)


def test_same_seed_same_trials_and_the_sheet_lists_the_chosen_parts(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    import optuna

    from codesign.app.cli import main

    monkeypatch.chdir(tmp_path)
    path = write_study(tmp_path, 'n_trials = 2\nseed = 4\n[sampler]\nname = "random"\n' + TINY + PARTS)
    first, second = (f"sqlite:///{tmp_path / f'{i}.db'}" for i in (1, 2))
    _optimize(path, first)
    _optimize(path, second)
    trials = [optuna.load_study(study_name="p", storage=s).trials for s in (first, second)]
    assert [t.params for t in trials[0]] == [t.params for t in trials[1]]
    assert [t.values for t in trials[0]] == [t.values for t in trials[1]]
    for t in trials[0]:  # the record of the parts chosen
        parts = t.user_attrs["parts"]
        assert parts["mould"] == [t.params["pad"]] * 17
        assert parts["brake_Nm"][0] == pytest.approx(t.params["cranial_brake"])
        assert parts["silicone"][-1] == t.params["caudal_silicone"]
    best = max(trials[0], key=lambda t: (t.values[0], -t.number))
    out = tmp_path / "sheet"
    capsys.readouterr()
    assert (
        main(["build-sheet", "--study", str(path), "--storage", first, "--best", "--out", str(out), "--json"])
        == 0
    )
    joints = json.loads(capsys.readouterr().out)
    cranial = set(load_study(path).base.joints.regions["cranial"])
    for row in joints:
        region = "cranial" if row["joint"] in cranial else "caudal"
        assert row["material"] == best.params[f"{region}_silicone"]
        assert row["brake_torque_Nm"] == pytest.approx(best.params[f"{region}_brake"])
        assert row["stiffness_error"] == 0 and row["damping_error"] == 0
        d, t_, r = (float(x[1:]) * 1e-3 for x in best.params["pad"].split("_"))
        assert (row["pad_diameter_m"], row["pad_thickness_m"], row["pad_offset_m"]) == pytest.approx(
            (d, t_, r)
        )
    assert (out / "as_built.toml").is_file()
    # Its parts are its parameters: nothing may choose them again.
    for option, value in (("--pads", "d4_t10_r6"), ("--materials", "dragon_skin_30")):
        argv = ["build-sheet", "--study", str(path), "--storage", first, "--best", option, value]
        assert main([*argv, "--out", str(tmp_path / "again")]) == 2
        assert capsys.readouterr().err.strip() == (
            f"codesign: error: {option}: {option[2:]} = ['{value}']: not for a trial of a study in part "
            "space: its parts are given"
        )
    assert not (tmp_path / "again").exists()


def test_the_recorded_peak_angles_set_the_pad_strain_and_flag_the_joints_past_the_limit(
    tmp_path: Path,
) -> None:
    from codesign.parts.pads import load_pad_catalog
    from codesign.search.parts_space import pad_strain_pct, recorded_motion

    study = load_study(write_study(tmp_path, PARTS))
    limit = load_pad_catalog().max_strain
    peak = np.linspace(0.05, 0.5, 17)  # [rad]; d8_t8_r8: strain = r theta / t = theta
    build = study.build(CHOSEN, recorded_motion(study.base, peak))
    assert [j.peak_angle_rad for j in build.joints] == pytest.approx(peak)
    assert pad_strain_pct(build) == pytest.approx(100 * 8e-3 * 0.5 / 8e-3)
    over = {j for j, p in zip(JOINT_NAMES, peak, strict=True) if p > limit}
    assert over and set(build.unreachable) == over  # only the strain breaks these joints
    assert {j.joint for j in build.joints if any("strain" in f for f in j.flags)} == over
    with pytest.raises(SpecError, match="peak_joint_angle_rad"):
        recorded_motion(study.base, np.zeros(0))  # nothing recorded


def test_the_evaluation_records_each_joints_peak_angle_of_its_own_recording() -> None:
    from codesign.design.spec import load_morphology
    from codesign.score.evaluate import evaluate_recording
    from codesign.score.fidelity import apply_fidelity, resolve_fidelity
    from codesign.sim.simulate import acquire

    fid = resolve_fidelity("quick", {"n_initial_states": 3, "n_periods": 2, "n_washout": 1, "n_train": 2})
    morph = apply_fidelity(load_morphology(REGIONS), fid)
    rec = acquire(morph)
    ev = evaluate_recording(rec, fid)
    cols = [rec.channels.index(j) for j in JOINT_NAMES]
    expected = np.abs(rec.data[..., cols]).max(axis=(0, 1, 2, 3))
    assert ev.peak_joint_angle_rad.shape == (17,) and np.all(ev.peak_joint_angle_rad > 0)
    assert ev.peak_joint_angle_rad == pytest.approx(expected)


#: Two pads of very different strain per radian (r / t = 0.7 and 5): with the limit between the
#: strains they reach, one is feasible, the other not.
STRAINED = PARTS.replace('choices = ["d8_t8_r8", "d6_t6_r7"]', 'choices = ["d4_t10_r7", "d4_t2_r10"]')


def test_a_trial_past_the_strain_limit_is_infeasible_and_the_best_is_feasible(tmp_path: Path) -> None:
    import optuna

    from codesign.search.optimize import best_summary

    body = (
        'n_trials = 4\nseed = 1\n[sampler]\nname = "tpe"\n' + TINY + STRAINED
        + '\n[[constraints]]\nmetric = "pad_strain_pct"\nmax = 100.0\n'
    )  # fmt: skip
    path = write_study(tmp_path, body)
    storage = f"sqlite:///{tmp_path / 'c.db'}"
    summary = _optimize(path, storage)
    trials = optuna.load_study(study_name="p", storage=storage).trials
    feasible = []
    for t in trials:
        parts, strain = t.user_attrs["parts"], t.user_attrs["pad_strain_pct"]
        d, th, r = (float(x[1:]) * 1e-3 for x in t.params["pad"].split("_"))
        # The strain at the peak angles the trial's own evaluation recorded, no extra simulation.
        assert strain == pytest.approx(100 * r / th * max(parts["peak_angle_rad"]))
        assert parts["pad_strain_pct"] == pytest.approx([100 * r / th * p for p in parts["peak_angle_rad"]])
        assert t.user_attrs["constraint_violations"] == pytest.approx([max(0.0, strain - 100.0)])
        assert list(t.constraints.values()) == pytest.approx([max(0.0, strain - 100.0)])  # what TPE reads
        if strain <= 100.0:
            feasible.append(t)
    assert 0 < len(feasible) < len(trials)  # both kinds, so the check below can fail
    best = max(feasible, key=lambda t: (t.values[0], -t.number))
    assert summary["feasible"] == len(feasible)
    assert summary["best"]["number"] == best.number and summary["best"]["pad_strain_pct"] <= 100.0
    assert (
        best_summary(load_study(path), optuna.load_study(study_name="p", storage=storage))["best"]
        == (summary["best"])
    )
    # The peak angles are those of the trial's evaluation (the same design at the same fidelity).
    from codesign.score.evaluate import evaluate

    study = load_study(path)
    again = evaluate(study.morphology(best.params), study.fidelity)
    assert again.objective == pytest.approx(best.values[0])
    assert best.user_attrs["parts"]["peak_angle_rad"] == pytest.approx(again.peak_joint_angle_rad, abs=1e-8)


def test_a_strain_constraint_needs_a_part_space_study(tmp_path: Path) -> None:
    from tests.conftest import S_AND_D

    body = S_AND_D + '\n[[constraints]]\nmetric = "pad_strain_pct"\nmax = 30.0\n'
    path = write_study(tmp_path, body, space="")
    with pytest.raises(
        SpecError, match=r"constraints\[0\]\.metric = 'pad_strain_pct': only a study with space"
    ):
        load_study(path)


def test_the_shipped_part_space_study_bounds_the_pad_strain() -> None:
    import math

    from codesign.parts.mapping import mould_labels, parse_mould_label
    from codesign.parts.pads import load_pad_catalog

    study = load_study(ROOT / "studies/part_space.toml")
    limit = load_pad_catalog().max_strain
    bounds = [(c.metric, c.max) for c in study.constraints]
    assert bounds == [("pad_strain_pct", 100 * limit)]
    # Its pads are exactly those of the catalogue that stay inside the limit at the joints' stops.
    stop = max(math.radians(max(-lo, hi)) for lo, hi in study.base.geometry.joint_range_deg)
    survive = []
    for label in mould_labels(study.base):
        _, t, r = parse_mould_label(label) or (0.0, 1.0, 0.0)
        if r * stop / t <= limit:
            survive.append(label)
    pad = next(p for p in study.parameters if p.part == "mould")
    assert survive and list(pad.choices) == survive


def test_the_monte_carlo_is_centred_on_the_nominal_build(tmp_path: Path) -> None:
    """The samples of the as-built joints scatter around the nominal build (their median is the
    nominal), so that the nominal as-built score is a point of the samples' distribution."""
    from codesign.parts.mapping import monte_carlo
    from codesign.parts.materials import load_materials, sample_tan_delta, tan_delta

    study = load_study(write_study(tmp_path, PARTS))
    build = study.build({**CHOSEN, "caudal_brake": 0.05})
    mc = monte_carlo(build, 4000, seed=0)
    nominal = {
        "stiffness": [j.predicted_stiffness for j in build.joints],
        "pad_damping": [j.parts["pad"].fields["pad_damping"] for j in build.joints],
        "brake_torque_Nm": [j.parts["brake"].fields["brake_torque_Nm"] for j in build.joints],
    }
    for name, values in nominal.items():
        assert np.median(getattr(mc, name), axis=0) == pytest.approx(values, rel=0.03), name
    # The loss factor's band is not symmetric about its value (0.05-0.2 around 0.1): drawn with
    # its median at the value, and still covering the band.
    mat = load_materials()["dragon_skin_10"]
    lo, hi = mat.tan_delta_band
    x = sample_tan_delta(mat, 2.0, np.random.default_rng(1), 4000)
    assert np.median(x) == pytest.approx(tan_delta(mat, 2.0), rel=0.02)
    assert lo <= x.min() < 1.05 * lo and 0.95 * hi < x.max() <= hi


def test_the_comparison_summary_counts_the_seeds_b_wins_and_skips_an_unbuildable_side() -> None:
    from codesign.app.hardware.part_space import summary

    def row(side: str, seed: int, nominal: float | None, mc: float = 0.5) -> dict:
        if nominal is None:
            return {"side": side, "seed": seed, "search_best": None}
        return {"side": side, "seed": seed, "search_best": 1.0, "as_built": nominal, "mc_mean": mc,
                "mc_p5": mc - 0.1, "mc_p95": mc + 0.1, "flagged": ["C2"] * (side == "a")}  # fmt: skip

    rows = [row("a", 0, 0.2, 0.6), row("a'", 0, 0.1, 0.2), row("b", 0, 0.5, 0.4), row("a", 1, 0.7, 0.6),
            row("a'", 1, 0.7, 0.8), row("b", 1, 0.6, 0.7), row("a", 2, 0.3), row("a'", 2, 0.3),
            row("b", 2, None)]  # fmt: skip
    out = {r["side"]: r for r in summary(rows)}
    assert list(out)[:4] == ["a", "a'", "a''", "b"] and out["a''"]["seeds"] == 0
    assert out["a"]["seeds"] == 3 and out["a'"]["seeds"] == 3 and out["b"]["seeds"] == 2
    assert out["a"]["as_built"] == pytest.approx((0.2 + 0.7 + 0.3) / 3)
    assert (
        out["b"]["mc_mean"] == pytest.approx(0.55) and out["a"]["flagged"] == 1 and out["b"]["flagged"] == 0
    )
    # Seed 2 has no buildable (b): only seeds 0 and 1 are compared. Against (a'), the optimum of
    # (a) mapped onto (b)'s pads, (b) wins seed 0 on both scores and seed 1 on neither.
    for other in ("a", "a'"):
        for key in ("as_built", "mc_mean"):
            side = f"b > {other} on {key}"
            assert out[side] == {"side": side, "seeds": 2, "wins": 1, "only_b_buildable": 0}


def test_the_comparison_merges_runs_of_separate_seeds_and_refuses_a_repeat(tmp_path: Path, capsys) -> None:
    from codesign.app.hardware.part_space import main, merge

    def row(side: str, seed: int, value: float) -> dict:
        return {"side": side, "study": "x", "seed": seed, "n_trials": 2, "feasible": 2, "search_best": value,
                "as_built": value, "mc_mean": value, "mc_p5": value, "mc_p95": value, "flagged": [],
                "pad_strain_pct": 20.0, "as_built_pad_strain_pct": 25.0, "as_built_strained": [],
                "region_material": {"caudal": "dragon_skin_30"}, "brake_Nm": [0.1]}  # fmt: skip

    nothing = {"side": "a''", "study": "x", "seed": 2, "n_trials": 2, "search_best": None, "feasible": 0,
               "closest": {"trial": 1, "value": 0.9, "violation": 5.4, "hardware_pad_strain_pct": 35.4}}  # fmt: skip
    runs = {
        "s0": [row("b", 0, 0.6), row("a", 0, 0.5)],
        "s1": [row("a''", 1, 0.4), row("b", 1, 0.3), nothing, row("b", 2, 0.2)],
    }
    for name, rows in runs.items():
        (tmp_path / name).mkdir()
        sens = [{"brake_mass_kg": 0.015, "lp": 1.0, "hm": 1.0, "objective": 1.0}] if name == "s0" else []
        (tmp_path / name / "part_space.json").write_text(json.dumps({"comparison": rows, "brake_mass": sens}))
    rows, sens = merge([tmp_path / "s0", tmp_path / "s1"])
    assert [(r["side"], r["seed"]) for r in rows] == [
        ("a", 0),
        ("b", 0),
        ("a''", 1),
        ("b", 1),
        ("a''", 2),
        ("b", 2),
    ]
    assert sens[0]["brake_mass_kg"] == 0.015
    assert main(["--merge", str(tmp_path / "s0"), str(tmp_path / "s1"), "--out", str(tmp_path / "all")]) == 0
    joined = json.loads((tmp_path / "all" / "part_space.json").read_text())
    wins = {r["side"]: r for r in joined["summary"] if "wins" in r}
    assert wins["b > a on mc_mean"] == {
        "side": "b > a on mc_mean",
        "seeds": 1,
        "wins": 1,
        "only_b_buildable": 0,
    }
    assert wins["b > a'' on mc_mean"] == {
        "side": "b > a'' on mc_mean",
        "seeds": 1,
        "wins": 0,
        "only_b_buildable": 1,
    }
    printed = capsys.readouterr().out
    assert "b > a on mc_mean: 1 of 1 seeds\n" in printed
    assert "b > a'' on mc_mean: 0 of 1 seeds (and 1 where only (b) found a buildable design)" in printed
    assert (
        "a'' seed 2: no feasible trial of 2; nearest: trial 1 (LP x HM 0.900), hardware_pad_strain_pct 35.4"
        in printed
    )
    with pytest.raises(SpecError, match=r"side b seed 0 is in .*s0 too"):
        merge([tmp_path / "s0", tmp_path / "s0"])
    with pytest.raises(SpecError, match=r"expected a folder holding part_space.json"):
        merge([tmp_path])
    capsys.readouterr()
    assert main(["--merge", str(tmp_path), "--out", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"python -m codesign.app.hardware.part_space: error: --merge: merge = '{tmp_path}': "
        "expected a folder holding part_space.json"
    )
    assert not (tmp_path / "none").exists()


def test_the_brake_mass_sensitivity_changes_what_the_vertebrae_weigh() -> None:
    # The brake's mass sits on each joint's brake choice (what the as-built vertebra carries),
    # not only on the library's brake: setting the latter alone changed nothing (issue 24's
    # rerun gave the same LP x HM at 5, 15 and 25 g).
    from codesign.app.hardware.part_space import with_brake_mass
    from codesign.design.spec import default_morphology
    from codesign.parts.mapping import given_motion, map_design, part_masses

    morph = default_morphology()
    build = map_design(morph, given_motion(morph, 0.1))
    fitted = np.array([j.parts["brake"].fields["brake_torque_Nm"] > 0 for j in build.joints])
    assert fitted.any()
    base = part_masses(build).vertebra_kg
    heavier = with_brake_mass(build, build.brake.mass_kg + 0.010)
    assert heavier.brake.mass_kg == pytest.approx(build.brake.mass_kg + 0.010)
    np.testing.assert_allclose(
        part_masses(heavier).vertebra_kg - base, np.where(fitted, 0.010, 0.0), atol=1e-12
    )
