"""Parts that cover the designs (made-to-order springs, sourced casting data, as-built masses)
and a build sheet a technician can follow (part rows, units, --strict). No simulation: the
mappings use a given joint amplitude."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest

from codesign.app.cli import main
from codesign.app.hardware.build_sheet import (
    bill_of_materials,
    csv_columns,
    joint_rows,
    mass_table,
    parts_list,
    summary,
    write_build_sheet,
)
from codesign.design.changes import with_changes
from codesign.design.spec import JOINT_NAMES, load_morphology
from codesign.parts.brakes import load_brakes
from codesign.parts.electronics import load_fixed_parts, load_structure
from codesign.parts.mapping import (
    as_built_changes,
    as_built_morphology,
    check_strain_as_built,
    given_motion,
    map_design,
    part_masses,
)
from codesign.parts.materials import load_materials
from codesign.parts.pad_kind import casting_plan
from codesign.parts.pads import load_pad_catalog
from codesign.parts.springs import (
    design_custom_spring,
    initial_tension_range_N,
    load_custom_limits,
    load_wire,
    music_wire_tensile_strength_Pa,
    shear_stress_Pa,
    spring_rate_N_per_m,
)
from tests.conftest import ROOT

PAPER_BEST = str(ROOT / "morphologies/paper_best.toml")
#: The sheet's rules are tested on paper_best with the 10 g vertebrae and 30 g head the model had
#: before issue 24. At the as-built default masses (28.4 g, 33 g) the ligaments' pretension (half
#: the gravity torque, 2.3 times the old one) needs a stretch (F - initial tension) / k longer
#: than the span between their anchors at C7-C17 for paper_best's rates, which were sized for the
#: lighter neck: no spring fits there (physics of the heavier neck, not a rule of the sheet), and
#: a sheet with every joint mapped would have nothing left to test.
LIGHT_NECK = "\n[geometry]\nlink_mass_kg = 0.01\nhead_mass_kg = 0.03\n"


@pytest.fixture(scope="module")
def paper_best_light(tmp_path_factory) -> str:
    """``morphologies/paper_best.toml`` with the lighter neck (:data:`LIGHT_NECK`), as a file."""
    path = tmp_path_factory.mktemp("light") / "paper_best.toml"
    path.write_text((ROOT / "morphologies/paper_best.toml").read_text() + LIGHT_NECK)
    return str(path)


@pytest.fixture(scope="module")
def paper_best_build(paper_best_light):
    morph = load_morphology(paper_best_light)
    return map_design(morph, given_motion(morph, 0.1))


# --------------------------------------------------------------------------- made-to-order springs


@pytest.mark.parametrize("rate, pretension, stretch", [(1238.0, 11.5, 0.0065), (900.0, 6.0, 0.004)])
def test_custom_spring_meets_rate_index_stress_tension_and_length(rate, pretension, stretch):
    span = 0.025
    s = design_custom_spring(rate, pretension, stretch, 0.024, span)
    assert s is not None and s.custom and s.part == "custom"
    lim = load_custom_limits()
    wires, tol = load_wire()
    wire = wires["music_wire"]
    extra = float(tol["active_coils_extra"].value)
    # the rate follows from the specification, k = G d^4 / (8 D^3 N_a), and is near the target
    assert s.rate_N_per_m == pytest.approx(
        spring_rate_N_per_m(wire.shear_modulus_Pa, s.wire_m, s.mean_coil_m, s.body_coils + extra)
    )
    assert abs(s.rate_N_per_m / rate - 1.0) < 0.02
    assert lim.index_min - 1e-9 <= s.index <= lim.index_max + 1e-9
    assert s.body_coils >= lim.min_body_coils and s.body_coils == int(s.body_coils)
    # the Wahl-corrected stress at the peak force stays below the allowable share of S_ut
    peak = pretension + s.rate_N_per_m * stretch
    s_ut = music_wire_tensile_strength_Pa(s.wire_m, wire.tensile_A_MPa_mm_m, wire.tensile_m)
    assert shear_stress_Pa(peak, s.mean_coil_m, s.wire_m) <= wire.allowable_torsion_share * s_ut
    assert s.max_load_N >= peak
    # the initial tension is in the usual range for the index and below the pretension
    lo, hi = initial_tension_range_N(s.wire_m, s.mean_coil_m, lim)
    assert lo <= s.initial_tension_N <= min(hi, pretension)
    # free length of a full-loop spring, installed length inside the span
    assert s.free_length_m == pytest.approx(2 * (s.mean_coil_m - s.wire_m) + (s.body_coils + 1) * s.wire_m)
    assert s.free_length_m + (pretension - s.initial_tension_N) / s.rate_N_per_m <= span + 1e-12
    assert s.mass_kg > 0


def test_initial_tension_range_is_shigleys_preferred_stress():
    lim = load_custom_limits()
    d, D = 1e-3, 8e-3  # C = 8
    lo, hi = initial_tension_range_N(d, D, lim)
    mid = 231.0 / math.exp(0.105 * 8) * 1e6 * math.pi * d**3 / (8 * D)
    half = 6.9 * (4 - 5 / 6.5) * 1e6 * math.pi * d**3 / (8 * D)
    assert (lo, hi) == pytest.approx((mid - half, mid + half))


def test_no_custom_spring_when_nothing_fits():
    assert design_custom_spring(3000.0, 20.0, 0.006, 0.001, 0.025) is None  # 1 mm OD: too thin
    assert design_custom_spring(3000.0, 20.0, 0.006, 0.024, 0.002) is None  # 2 mm span: too short


def test_paper_best_springs_are_all_within_tolerance_custom_where_stock_misses(paper_best_build):
    b = paper_best_build
    assert not [j.joint for j in b.joints if any("ligament" in f or "spring" in f for f in j.flags)]
    for j in b.joints:
        assert abs(j.parts["spring"].fields["ligament_error"]) <= b.tolerance_pct
        assert j.parts["spring"].part is not None
        assert j.parts["spring"].fields["spring_custom"] == j.parts["spring"].fields[
            "spring_part"
        ].startswith("custom")
    custom = [j.joint for j in b.joints if j.parts["spring"].fields["spring_custom"]]
    assert custom and set(custom) <= {"C11", "C12", "C13", "C14", "C15", "C16", "C17"}


# --------------------------------------------------------------------------- sourced data


def test_every_castable_material_has_casting_values_and_sorta_clear_is_not_chosen_by_default(
    paper_best_build,
):
    lib = load_materials()
    assert not lib["sorta_clear_40"].castable
    for key in ("dragon_skin_30", "mold_star_16_fast", "mold_star_30"):
        m = lib[key]
        assert m.castable
        for field in ("mix_ratio", "pot_life_min", "cure_time_h", "demould_time_h", "specific_gravity"):
            assert m.datasheet[field].source
    assert lib["mold_star_16_fast"].datasheet["pot_life_min"].status == "quoted"
    assert lib["mold_star_16_fast"].datasheet["specific_gravity"].status == "assumed"
    assert lib["dragon_skin_30"].datasheet["mix_ratio"].status == "datasheet"
    ds30 = lib["dragon_skin_30"]
    for field in ("pot_life_min", "cure_time_h"):  # a lab's guide giving Smooth-On's values (issue 14)
        assert ds30.datasheet[field].status == "quoted" and "sav_gripper" in ds30.datasheet[field].source
    assert ds30.get("pot_life_min") == 45.0 and ds30.get("cure_time_h") == 16.0
    uniform = load_morphology(ROOT / "morphologies/uniform.toml")
    motion = given_motion(uniform, 0.1)
    assert "sorta_clear_40" not in map_design(uniform, motion).region_material.values()
    named = map_design(uniform, motion, materials=["sorta_clear_40"])
    assert set(named.region_material.values()) == {"sorta_clear_40"}


def test_brake_and_electronics_carry_their_sources():
    brake = load_brakes()["mk08"]
    assert brake.maker == "Tsubakimoto Chain Co." and "MK08" in brake.part_number
    assert not brake.verified  # the torque range and mass stay marked assumptions
    assert brake.provenance["mass_kg"].status == "assumed"
    parts = {p.key: p for p in load_fixed_parts()}
    mms = parts["mms101"]
    assert mms.per == "head" and mms.mass_kg == 0.003 and mms.mass.status == "datasheet"
    # The encoder magnet: ams's recommended 6 mm x 2.5 mm NdFeB disc at ams's 7.5 g/cm^3 (issue 14).
    magnet = parts["encoder_magnet"]
    assert magnet.mass.status == "derived" and "7.5 g/cm3" in magnet.mass.source
    disc = magnet.provenance["dimensions"]
    assert disc.status == "datasheet" and "6mm x 2.5mm" in disc.source
    disc_kg = math.pi * 3.0**2 * 2.5 * 7.5e-6  # mm^3 x kg/mm^3
    assert magnet.mass_kg == pytest.approx(disc_kg, rel=0.01)


# --------------------------------------------------------------------------- as-built masses


def test_as_built_vertebrae_carry_the_parts(paper_best_build):
    b = paper_best_build
    pm = part_masses(b)
    k = JOINT_NAMES.index("C18")
    j = b.joints[k]
    volume = (
        2
        * math.pi
        * j.parts["pad"].fields["pad_diameter_m"] ** 2
        / 4
        * j.parts["pad"].fields["pad_thickness_m"]
    )  # two discs [m^3]
    sg = load_materials()[j.parts["pad"].fields["material"]].get("specific_gravity")
    assert pm.kinds_kg["pads"][k] == pytest.approx(volume * 1000.0 * sg) and pm.kinds_kg["pads"][k] > 0
    electronics = sum(p.quantity * p.mass_kg for p in load_fixed_parts() if p.per == "joint")
    brake = load_brakes()["mk08"].mass_kg
    expected = (
        pm.kinds_kg["pads"]
        + pm.kinds_kg["springs"]
        + electronics
        + np.where([j.parts["brake"].fields["brake_torque_Nm"] > 0 for j in b.joints], brake, 0)
    )
    assert pm.joint_kg == pytest.approx(expected)
    # The vertebra as built is its structure (structure.toml) plus its parts, the head its
    # structure plus the MMS101; the target's own masses are replaced, not added to (issue 24:
    # the spec's defaults already are the default design as built, and adding the parts to
    # them counted every part twice).
    structure = {p.key: p.mass_kg for p in load_structure()}
    assert pm.structure_kg == pytest.approx(np.full(17, structure["vertebra"]))
    built = as_built_morphology(b)
    assert np.array(built.geometry.link_mass_kg) == pytest.approx(structure["vertebra"] + pm.joint_kg)
    assert built.geometry.head_mass_kg == pytest.approx(structure["head"] + 0.003)
    lighter = dataclasses.replace(
        b,
        morphology=with_changes(
            b.morphology, {"geometry.link_mass_kg": 0.001, "geometry.head_mass_kg": 0.001}
        ),
    )
    assert as_built_morphology(lighter).geometry.link_mass_kg == pytest.approx(built.geometry.link_mass_kg)
    assert as_built_morphology(lighter).geometry.head_mass_kg == pytest.approx(built.geometry.head_mass_kg)
    assert "geometry.link_mass_kg" not in as_built_changes(b, masses=False)
    rows = mass_table(b)
    model = np.array(b.morphology.geometry.link_mass_kg)
    assert rows[k]["model_vertebra_g"] == pytest.approx(1e3 * model[k], abs=1e-3)
    assert rows[k]["structure_g"] == pytest.approx(1e3 * structure["vertebra"], abs=1e-3)
    assert rows[k]["as_built_vertebra_g"] == pytest.approx(
        1e3 * (structure["vertebra"] + pm.joint_kg[k]), abs=1e-3
    )


# --------------------------------------------------------------------------- the sheet


def test_part_rows_bom_and_casting_plan(paper_best_build):
    b = paper_best_build
    rows = parts_list(b)
    assert all(r["maker"] and r["part"] and r["quantity"] > 0 and r["source"] for r in rows)
    custom = [r for r in rows if r["kind"] == "spring (custom)"]
    assert custom
    for r in custom:
        for word in (
            "wire",
            "OD",
            "mean",
            "body coils",
            "active",
            "free length",
            "initial tension",
            "rate",
            "max load",
        ):
            assert word in r["dimensions"]
    bom = bill_of_materials(b)
    used = {load_materials()[m].name for m in b.region_material.values()}
    assert set(bom["silicone_g"]) == used and len(used) == 2
    for name, grams in bom["silicone_g"].items():
        assert grams > 0 and bom["silicone_to_mix_g"][name] == pytest.approx(
            grams * bom["waste_factor"], abs=1e-3
        )
    assert bom["waste_factor_source"]
    plan = casting_plan(b)
    assert [c["material"] for c in plan][0] == "Mold Star 16 Fast"  # shortest pot life (6 min) first
    assert sorted(c["pot_life_min"] for c in plan) == [c["pot_life_min"] for c in plan]
    for c in plan:
        for field in ("mix_ratio", "pot_life_min", "cure_time_h", "demould_time_h"):
            assert c[f"{field}_status"] != "missing" and c[f"{field}_source"]


def test_csv_has_units_the_sheets_material_names_and_no_negative_zero(paper_best_build, tmp_path):
    b = paper_best_build
    rows = joint_rows(b)
    header = csv_columns(rows)
    plain = {"joint", "region", "material", "ligament", "spring_part", "flags", "reachable", "spring_custom"}
    units = ("_m", "_Nm", "_N", "_rad", "_pct", "_per_rad", "_per_m", "_kg", "_1")
    assert [h for h in header if h not in plain and not h.endswith(units)] == []
    write_build_sheet(b, tmp_path)
    text = (tmp_path / "build_sheet.csv").read_text()
    assert "-0," not in text and "-0.0," not in text and not any(c == "-0" for c in text.split(","))
    table = list(csv.DictReader(io.StringIO(text)))
    names = {r["material"] for r in table}
    assert names == {load_materials()[m].name for m in b.region_material.values()}
    md = (tmp_path / "build_sheet.md").read_text()
    html = (tmp_path / "build_sheet.html").read_text()
    for name in names:
        assert name in md and name in html
    for section in ("## Parts to order or make", "## Masses", "demould time [h]"):
        assert section in md


def test_strict_exits_1_with_one_line_and_the_default_stays_0(tmp_path, capsys, paper_best_light):
    argv = [
        "build-sheet",
        paper_best_light,
        "--amplitude-rad",
        "0.1",
        "--mc-samples",
        "20",
        "--tolerance",
        "0",
    ]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    assert main([*argv, "--out", str(tmp_path / "b"), "--strict"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "codesign: build-sheet: 17 of 17 joints miss the 0 % tolerance"
    )
    assert (tmp_path / "b" / "build_sheet.csv").exists()  # the sheet is still written
    assert main(["build-sheet", paper_best_light, "--amplitude-rad", "0.1", "--mc-samples", "20",
                 "--out", str(tmp_path / "c"), "--strict"]) == 0  # fmt: skip


# --------------------------------------------------------------------------- pad strain as built


def test_pads_past_the_strain_limit_at_the_as_built_motion_are_flagged_and_on_the_sheet(
    paper_best_build, tmp_path
):
    b = paper_best_build  # mapped at 0.1 rad: every pad well inside the limit
    limit = load_pad_catalog().max_strain
    assert b.unreachable == [] and max(j.parts["pad"].fields["pad_strain"] for j in b.joints) <= limit
    # The neck as built moves further at two joints (a motion given here: no simulation).
    peak = np.full(len(JOINT_NAMES), 0.1)
    peak[[3, 4]] = [0.45, 0.6]  # C5, C6 [rad]
    as_built = dataclasses.replace(b.motion, peak_angle_rad=peak, how="as built (given)")
    checked = check_strain_as_built(b, as_built)
    ratio = np.array(
        [j.parts["pad"].fields["pad_offset_m"] / j.parts["pad"].fields["pad_thickness_m"] for j in b.joints]
    )
    expected = ratio * peak
    assert [j.as_built_peak_angle_rad for j in checked.joints] == pytest.approx(peak)
    assert [j.parts["pad"].fields["as_built_pad_strain"] for j in checked.joints] == pytest.approx(expected)
    assert [j.parts["pad"].fields["pad_strain"] for j in checked.joints] == [
        j.parts["pad"].fields["pad_strain"] for j in b.joints
    ]  # target's kept
    over = [j for j, x in zip(JOINT_NAMES, expected, strict=True) if x > limit]
    assert over == ["C5", "C6"] and checked.strained_as_built == over and checked.unreachable == over
    for k in (3, 4):
        assert checked.joints[k].flags == (f"pad strain {100 * expected[k]:.1f} % as built > 30 %",)
    # The parts are the same; a re-check replaces the flag (here: clears it).
    assert [j.parts["pad"].fields["pad_thickness_m"] for j in checked.joints] == [
        j.parts["pad"].fields["pad_thickness_m"] for j in b.joints
    ]
    assert check_strain_as_built(checked, b.motion).unreachable == []
    # On the sheet: both strains per joint, the note, the CSV columns, the JSON summary.
    write_build_sheet(checked, tmp_path)
    table = list(csv.DictReader(io.StringIO((tmp_path / "build_sheet.csv").read_text())))
    assert [float(r["as_built_pad_strain_1"]) for r in table] == pytest.approx(expected, abs=1e-6)
    assert [float(r["pad_strain_1"]) for r in table] == pytest.approx(
        [j.parts["pad"].fields["pad_strain"] for j in b.joints]
    )
    assert [r["joint"] for r in table if r["reachable"] == "False"] == over
    md = (tmp_path / "build_sheet.md").read_text()
    assert "| strain % | strain as built % | brake [Nm] |" in md  # the pads' columns, then the brake's
    assert "past the limit as built (flagged, outside the tolerance): C5, C6." in md
    assert "## Pad strain (r theta_peak / t) at the target's motion and as built" in md
    html = (tmp_path / "build_sheet.html").read_text()
    assert html.count("<tr class=flag>") == 2
    s = summary(checked)
    assert s["unreachable"] == over and s["pad_strain"]["over_limit_as_built"] == over
    assert s["pad_strain"]["worst_as_built_pct"] == pytest.approx(100 * expected.max(), abs=1e-3)
    # Not checked: the sheet says so and nothing is flagged for it.
    write_build_sheet(b, tmp_path / "unchecked")
    assert "-- not checked for this sheet." in (tmp_path / "unchecked" / "build_sheet.md").read_text()


def test_with_a_given_amplitude_the_as_built_check_uses_it_and_simulates_nothing(
    tmp_path, capsys, monkeypatch, paper_best_light
):
    import codesign.parts.mapping as mapping

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated")

    monkeypatch.setattr(mapping, "measure_motion", no_simulation)
    argv = [
        "build-sheet",
        paper_best_light,
        "--amplitude-rad",
        "0.1",
        "--mc-samples",
        "20",
        "--json",
        "--strict",
    ]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["as_built_peak_angle_rad"] for r in rows] == pytest.approx([0.1] * len(JOINT_NAMES))
    assert [r["as_built_pad_strain"] for r in rows] == pytest.approx([r["pad_strain"] for r in rows])
    md = (tmp_path / "a" / "build_sheet.md").read_text()
    assert "not simulated: the motion given by hand stands for it" in md
