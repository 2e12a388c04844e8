from __future__ import annotations

from pathlib import Path

import pytest

from codesign.design.spec import (
    DEFAULTS,
    JOINT_NAMES,
    PAPER_BEST,
    default_morphology,
    load_morphology,
    morphology_from_dict,
)
from codesign.exceptions import SpecError
from tests.conftest import MORPHOLOGIES, ROOT


def test_shipped_morphologies_are_there_and_load() -> None:
    names = {p.stem for p in MORPHOLOGIES}
    assert {"uniform", "cranial_caudal", "cranial_middle_caudal", "ligaments", "paper_best"} <= names
    for path in MORPHOLOGIES:
        m = load_morphology(path)
        assert len(m.joints.stiffness_Nm_per_rad) == 17
        assert m.name == path.stem


def test_uniform_file_spells_out_the_defaults() -> None:
    assert load_morphology(ROOT / "morphologies/uniform.toml") == morphology_from_dict({"name": "uniform"})
    assert set(load_morphology(ROOT / "morphologies/uniform.toml").raw) >= set(DEFAULTS)


def test_paper_best_file_is_the_embedded_default() -> None:
    from_file = load_morphology(ROOT / "morphologies/paper_best.toml")
    assert from_file == default_morphology()
    assert PAPER_BEST["name"] == "paper_best"


def test_joint_names_and_regions() -> None:
    assert JOINT_NAMES[0] == "C2" and JOINT_NAMES[-1] == "C18" and len(JOINT_NAMES) == 17
    m = load_morphology(ROOT / "morphologies/cranial_caudal.toml")
    assert m.joints.regions["cranial"] == ("C2", "C3", "C4", "C5")
    assert m.joints.stiffness_Nm_per_rad[:4] == (0.633 * 0.5,) * 4
    assert m.joints.stiffness_Nm_per_rad[4:] == (0.633,) * 13
    m3 = load_morphology(ROOT / "morphologies/cranial_middle_caudal.toml")
    assert m3.joints.regions["middle"] == tuple(f"C{k}" for k in range(6, 14))
    assert m3.joints.damping_Nms_per_rad[-1] == pytest.approx(0.0935 * 2)


def test_custom_regions_and_per_joint() -> None:
    per = morphology_from_dict(
        {
            "joints": {
                "layout": "per_joint",
                "stiffness_Nm_per_rad": [float(k + 1) for k in range(17)],
                "damping_Nms_per_rad": 0.1,
            }
        }
    )
    assert per.joints.stiffness_Nm_per_rad[16] == 17.0
    custom = morphology_from_dict(
        {
            "joints": {
                "layout": "custom",
                "regions": {
                    "head": {"joints": "C2-C8", "stiffness_Nm_per_rad": 0.2, "damping_Nms_per_rad": 0.05},
                    "base": {
                        "joints": "C9-C18",
                        "relative_to": "head",
                        "stiffness_ratio": 10.0,
                        "damping_Nms_per_rad": 0.3,
                    },
                },
            }
        }
    )
    assert custom.joints.stiffness_Nm_per_rad[8] == pytest.approx(2.0)
    assert custom.joints.damping_Nms_per_rad[8] == 0.3


def test_ligament_stiffness_rises_geometrically() -> None:
    m = load_morphology(ROOT / "morphologies/ligaments.toml")
    k = m.ligaments.stiffness_N_per_m
    assert k[0] == 200.0 and k[1] == pytest.approx(240.0) and k[16] == pytest.approx(200.0 * 1.2**16)


def _error(write_toml, text: str) -> str:
    path = write_toml(text)
    with pytest.raises(SpecError) as info:
        load_morphology(path)
    message = str(info.value)
    assert "\n" not in message
    return message.replace(str(path), "FILE")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "[joints]\nstifness_Nm_per_rad = 1.0\n",
            "FILE: joints.stifness_Nm_per_rad = 1.0: unknown key; allowed: layout, stiffness_Nm_per_rad, damping_Nms_per_rad, friction_Nm, regions",
        ),
        (
            '[geometry]\nlink_mass_kg = "heavy"\n',
            "FILE: geometry.link_mass_kg = 'heavy': expected a finite number",
        ),
        (
            "[joints]\nstiffness_Nm_per_rad = -0.5\n",
            "FILE: joints.stiffness_Nm_per_rad = -0.5: expected a number > 0",
        ),
        (
            "[joints]\ndamping_Nms_per_rad = 0\n",
            "FILE: joints.damping_Nms_per_rad = 0: expected a number > 0",
        ),
        ("[input]\nperiod_s = 0.0\n", "FILE: input.period_s = 0.0: expected a number > 0"),
        (
            "[geometry]\njoint_range_deg = [20.0, -20.0]\n",
            "FILE: geometry.joint_range_deg = [20.0, -20.0]: expected min < max",
        ),
        (
            "[sensors]\nforce_vertical_range_N = [5.0, 5.0]\n",
            "FILE: sensors.force_vertical_range_N = [5.0, 5.0]: expected min < max",
        ),
        (
            "colour = 1\n",
            "FILE: colour = 1: unknown key; allowed: name, description, geometry, tendon, joints, ligaments, input, environment, sensors, noise, acquisition",
        ),
        ("[ligaments]\nenabled = 1\n", "FILE: ligaments.enabled = 1: expected true or false"),
        (
            "[acquisition]\nn_periods = 3\nn_washout = 3\n",
            "FILE: acquisition.n_washout = 3: expected fewer washout periods than n_periods = 3",
        ),
        (
            '[tendon]\nend_vertebra = "C1"\n',
            "FILE: tendon.end_vertebra = 'C1': expected one of: C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12, C13, C14, C15, C16, C17, C18",
        ),
        (
            '[joints]\nlayout = "two_region"\n[joints.regions.cranial]\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n',
            "FILE: joints.regions.caudal = None: layout 'two_region' needs region 'caudal'",
        ),
        (
            '[joints]\nlayout = "custom"\n[joints.regions.a]\njoints = "C2-C9"\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n'
            '[joints.regions.b]\njoints = "C11-C18"\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n',
            "FILE: joints.regions = ['a', 'b']: regions must partition C2 ... C18; no region holds C10",
        ),
        (
            '[joints]\nlayout = "custom"\n[joints.regions.a]\njoints = "C2-C9"\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n'
            '[joints.regions.b]\njoints = "C9-C18"\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n',
            "FILE: joints.regions.b.joints = ['C9', 'C10', 'C11', 'C12', 'C13', 'C14', 'C15', 'C16', 'C17', 'C18']: joint C9 is also in region 'a'; regions must partition C2 ... C18",
        ),
        (
            '[joints]\nlayout = "two_region"\n[joints.regions.caudal]\nstiffness_Nm_per_rad = 1.0\ndamping_Nms_per_rad = 0.1\n'
            "[joints.regions.cranial]\nstiffness_ratio = 0.5\ndamping_Nms_per_rad = 0.1\n",
            "FILE: joints.regions.cranial.stiffness_ratio = 0.5: a ratio needs relative_to = <a region with an absolute value>",
        ),
        (
            '[joints]\nlayout = "two_region"\n[joints.regions.caudal]\nrelative_to = "cranial"\nstiffness_ratio = 2.0\ndamping_Nms_per_rad = 0.1\n'
            '[joints.regions.cranial]\nrelative_to = "caudal"\nstiffness_ratio = 0.5\ndamping_Nms_per_rad = 0.1\n',
            "FILE: joints.regions.caudal.relative_to = 'cranial': region 'cranial' must give stiffness_Nm_per_rad itself (ratios do not chain)",
        ),
        (
            "[joints]\nstiffness_Nm_per_rad = [1.0, 2.0]\n",
            "FILE: joints.stiffness_Nm_per_rad = [1.0, 2.0]: expected a number or a list of 17 numbers (C2 ... C18)",
        ),
        (
            '[environment]\nclass_set = "five"\n',
            "FILE: environment.class_set = 'five': expected one of: nine, three, custom",
        ),
        (
            '[environment]\ncontact_model = "spring"\n',
            "FILE: environment.contact_model = 'spring': expected one of: foam, paper",
        ),
        (
            '[environment]\nclass_set = "custom"\n',
            'FILE: environment.plate_damping_Ns_per_m = None: class_set = "custom" with contact_model = "foam" needs a list of damping values [N s/m]',
        ),
        (
            '[environment]\nclass_set = "custom"\ncontact_damping_per_s = [10.0, 20.0]\n',
            'FILE: environment.contact_damping_per_s = [10.0, 20.0]: only allowed with class_set = "custom" and contact_model = "paper"',
        ),
        (
            '[environment]\ncontact_model = "paper"\nclass_set = "custom"\ncontact_damping_per_s = [10.0]\n',
            "FILE: environment.contact_damping_per_s = [10.0]: expected a list of at least 2 numbers > 0 [1/s]",
        ),
        (
            "[environment]\nplate_instant_stiffness_ratio = 1.0\n",
            "FILE: environment.plate_instant_stiffness_ratio = 1.0: expected a number > 1 and <= 100",
        ),
        (
            "[environment]\nplate_stiffness_N_per_m = 1e9\n",
            "FILE: environment.plate_stiffness_N_per_m = 1000000000.0: expected a number > 0 and <= 1e+07 [N/m]",
        ),
        (
            "[environment]\nplate_surface_mass_kg = 0\n",
            "FILE: environment.plate_surface_mass_kg = 0: expected a number > 0",
        ),
        (
            "[input]\nperiod_s = 0.3333\n",
            "FILE: input.period_s = 0.3333: expected a whole number of samples per period at 700 Hz",
        ),
        ("[joints\n", None),
    ],
)
def test_bad_specs_give_one_line_naming_file_field_value(write_toml, text: str, expected: str | None) -> None:
    message = _error(write_toml, text)
    if expected is None:
        assert message.startswith("FILE: <file> = ") and message.endswith("expected valid TOML")
    else:
        assert message == expected


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # The sensors and the physics bound what a spec may ask (issue 16): 1e12 Hz or a period of
        # 1e12 s passed and died in numpy asking for 19 PiB.
        (
            "[sensors]\nsampling_rate_Hz = 1e12\n",
            "FILE: sensors.sampling_rate_Hz = 1000000000000.0: expected a number > 0 and <= 10000 [Hz]",
        ),
        (
            "[input]\nperiod_s = 1e12\n",
            "FILE: input.period_s = 1000000000000.0: expected a number > 0 and <= 60 [s]",
        ),
        (
            "[input]\namplitude_deg = 400.0\n",
            "FILE: input.amplitude_deg = 400.0: expected a number >= 0 and <= 360 [deg]",
        ),
        ("[input]\namplitude_deg = -1.0\n", "FILE: input.amplitude_deg = -1.0: expected a number >= 0"),
        (
            "[acquisition]\nsubsteps = 1000\n",
            "FILE: acquisition.substeps = 1000: expected an integer >= 1 and <= 100",
        ),
        (
            "[acquisition]\nn_periods = 100000\n",
            "FILE: acquisition.n_periods = 100000: expected an integer >= 1 and <= 1000",
        ),
        (
            "[acquisition]\nn_initial_states = 5000\n",
            "FILE: acquisition.n_initial_states = 5000: expected an integer >= 1 and <= 1000",
        ),
        (
            "[acquisition]\ninitial_angle_spread_deg = 120.0\n",
            "FILE: acquisition.initial_angle_spread_deg = 120.0: expected a number >= 0 and <= 90 [deg]",
        ),
    ],
)
def test_spec_values_have_physical_upper_bounds(write_toml, text: str, expected: str) -> None:
    assert _error(write_toml, text) == expected


def test_every_shipped_spec_is_inside_the_bounds() -> None:
    from codesign.search import load_study

    for path in sorted((ROOT / "morphologies").glob("*.toml")):
        load_morphology(path)
    # A study checks each parameter's bounds (low, high, values, presets) against its base.
    studies = sorted((ROOT / "studies").rglob("*.toml"))
    assert len(studies) >= 40 and all(load_study(path).name for path in studies)
    load_morphology(ROOT / "docs/logs/example/design.toml")


# Issue 28, point 4: link_mass_kg = 1e30 was accepted and scored (peak force 6e19 N).
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "[geometry]\nlink_mass_kg = 1e30\n",
            "FILE: geometry.link_mass_kg = 1e+30: expected a number > 0 and <= 1 [kg]",
        ),
        (
            "[geometry]\nlink_length_m = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 2.0, 0.05, 0.05, "
            "0.05, 0.05, 0.05, 0.05, 0.05, 0.05]\n",
            "FILE: geometry.link_length_m[8] = 2.0: expected a number > 0 and <= 0.5 [m]",
        ),
        (
            "[geometry]\nhead_mass_kg = 50.0\n",
            "FILE: geometry.head_mass_kg = 50.0: expected a number > 0 and <= 1 [kg]",
        ),
        (
            "[tendon]\nspool_mass_kg = 3.0\n",
            "FILE: tendon.spool_mass_kg = 3.0: expected a number > 0 and <= 1 [kg]",
        ),
        (
            "[joints]\nstiffness_Nm_per_rad = 1e5\n",
            "FILE: joints.stiffness_Nm_per_rad = 100000.0: expected a number > 0 and <= 10000 [Nm/rad]",
        ),
        (
            "[joints]\nfriction_Nm = 25.0\n",
            "FILE: joints.friction_Nm = 25.0: expected a number >= 0 and <= 20 [Nm]",
        ),
        (
            '[joints]\nlayout = "two_region"\n[joints.regions.caudal]\nstiffness_Nm_per_rad = 17.5\n'
            'damping_Nms_per_rad = 1.5\n[joints.regions.cranial]\nrelative_to = "caudal"\n'
            "stiffness_ratio = 1000.0\ndamping_ratio = 1.0\n",
            "FILE: joints.regions.cranial.stiffness_ratio = 1000.0: expected stiffness_ratio x region "
            "'caudal''s stiffness_Nm_per_rad <= 10000 [Nm/rad]",
        ),
        (
            "[ligaments]\nfirst_stiffness_N_per_m = 2000.0\nratio = 3.0\n",
            "FILE: ligaments.ratio = 3.0: expected first_stiffness_N_per_m x ratio^16 (C18's) <= 1e+07 [N/m]",
        ),
        (
            "[environment]\nplate_x_m = -40.0\n",
            "FILE: environment.plate_x_m = -40.0: expected a number in [-10.0, 10.0] [m]",
        ),
        (
            '[environment]\nclass_set = "custom"\nplate_damping_Ns_per_m = [5.0, 1e6]\n',
            "FILE: environment.plate_damping_Ns_per_m[1] = 1000000.0: expected a number > 0 and <= 100000 [N s/m]",
        ),
        (
            "[sensors]\nforce_vertical_range_N = [-10.0, 5000.0]\n",
            "FILE: sensors.force_vertical_range_N = [-10.0, 5000.0]: expected a pair within [-1000, 1000] [N]",
        ),
        (
            "[noise]\nforce_bandwidth_Hz = 1e9\n",
            "FILE: noise.force_bandwidth_Hz = 1000000000.0: expected a number > 0 and <= 1e+06 [Hz]",
        ),
    ],
)
def test_physical_quantities_have_bounds_a_robot_can_have(write_toml, text: str, expected: str) -> None:
    assert _error(write_toml, text) == expected


def _huge(value: object) -> object:
    """A value of the same shape as ``value`` (a default) far beyond any bound, or None."""
    if isinstance(value, float):
        return 1e30
    if isinstance(value, list) and value and all(isinstance(x, float) for x in value):
        return [-1e30, 1e30] if len(value) == 2 and value[0] < 0 else [1e30] * len(value)
    return None


def test_no_physical_quantity_of_the_spec_is_unbounded() -> None:
    """Every number of DEFAULTS (and the values given only by a region, a spring list or a
    custom class list) is refused at 1e30, with its field named."""
    cases = [
        ({section: {key: _huge(v)}}, f"{section}.{key}")
        for section, table in DEFAULTS.items()
        for key, v in table.items()
        if _huge(v) is not None
    ]
    cases += [
        (
            {"joints": {"layout": "two_region", "regions": {
                "caudal": {"stiffness_Nm_per_rad": 1.0, "damping_Nms_per_rad": 1e30},
                "cranial": {"stiffness_Nm_per_rad": 1.0, "damping_Nms_per_rad": 1.0}}}},
            "joints.regions.caudal.damping_Nms_per_rad",
        ),
        ({"ligaments": {"stiffness_N_per_m": [1e30] * 17}}, "ligaments.stiffness_N_per_m[0]"),
        ({"environment": {"contact_model": "paper", "class_set": "custom", "contact_damping_per_s": [1.0, 1e30]}},
         "environment.contact_damping_per_s[1]"),
    ]  # fmt: skip
    assert len(cases) > 50
    for spec, field in cases:
        with pytest.raises(SpecError) as info:
            morphology_from_dict(spec)
        assert info.value.field.startswith(field), (spec, str(info.value))


def test_a_1e30_kg_vertebra_is_one_line_and_exit_2(write_toml, capsys: pytest.CaptureFixture[str]) -> None:
    from codesign.app.cli import main

    path = write_toml("[geometry]\nlink_mass_kg = 1e30\n")
    assert main(["evaluate", str(path), "--json"]) == 2
    assert capsys.readouterr() == (
        "",
        f"codesign: error: {path}: geometry.link_mass_kg = 1e+30: expected a number > 0 and <= 1 [kg]\n",
    )


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="file not found"):
        load_morphology(tmp_path / "nope.toml")


def test_specs_are_immutable() -> None:
    m = default_morphology()
    with pytest.raises(AttributeError):
        m.name = "x"  # type: ignore[misc]
