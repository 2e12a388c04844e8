"""with_changes: the one owner of the rules of changing a design (codesign.design.changes)."""

from __future__ import annotations

import copy

import pytest

from codesign.design.changes import changed_spec, parse_assignment, with_changes
from codesign.design.spec import (
    Morphology,
    deep_merge,
    default_morphology,
    load_morphology,
    morphology_from_dict,
)
from codesign.exceptions import SpecError
from codesign.score.fidelity import FIDELITIES, apply_fidelity
from tests.conftest import ROOT

S, D = "stiffness_Nm_per_rad", "damping_Nms_per_rad"
TWO_REGIONS = {
    "caudal": {S: 1.0, D: 0.1},
    "cranial": {"relative_to": "caudal", "stiffness_ratio": 0.5, "damping_ratio": 0.5},
}


def uniform() -> Morphology:
    return load_morphology(ROOT / "morphologies/uniform.toml")


def test_switching_to_per_joint_drops_the_regions() -> None:
    best = default_morphology()  # two regions
    per = with_changes(best, {"joints.layout": "per_joint"})
    assert per.joints.layout == "per_joint"
    assert "regions" not in per.raw["joints"]
    assert per.joints.stiffness_Nm_per_rad == (0.633,) * 17  # the uniform default again
    assert per.joints.regions["C5"] == ("C5",)


def test_switching_to_regions_drops_the_uniform_values() -> None:
    two = with_changes(uniform(), {"joints.layout": "two_region", "joints.regions": TWO_REGIONS})
    assert two.joints.layout == "two_region"
    assert S not in two.raw["joints"] and D not in two.raw["joints"]
    assert two.joints.stiffness_Nm_per_rad[0] == 0.5 and two.joints.stiffness_Nm_per_rad[-1] == 1.0


def test_a_uniform_value_given_with_a_region_layout_is_still_refused() -> None:
    with pytest.raises(SpecError) as info:
        with_changes(uniform(), {"joints.layout": "two_region", "joints.regions": TWO_REGIONS, S: 1.0}, "<c>")
    assert str(info.value).startswith("<c>: ")
    with pytest.raises(SpecError) as info:
        with_changes(uniform(), {"joints": {"layout": "two_region", "regions": TWO_REGIONS, S: 1.0}}, "<c>")
    assert (
        str(info.value)
        == "<c>: joints.stiffness_Nm_per_rad = 1.0: not allowed with layout 'two_region'; give it per region"
    )


def test_region_change_on_a_region_body_and_on_a_uniform_body() -> None:
    best = with_changes(default_morphology(), {"joints.regions.cranial.stiffness_ratio": 0.25})
    assert best.joints.stiffness_Nm_per_rad[0] == pytest.approx(0.25 * 0.633)
    assert best.joints.stiffness_Nm_per_rad[-1] == pytest.approx(0.633)
    with pytest.raises(SpecError) as info:
        with_changes(uniform(), {"joints.regions.cranial.stiffness_ratio": 0.5}, "<c>")
    assert (
        str(info.value)
        == "<c>: joints.regions = {'cranial': {'stiffness_ratio': 0.5}}: not allowed with layout 'uniform'"
    )


def test_a_joints_table_naming_its_layout_replaces_the_joints() -> None:
    braked = with_changes(default_morphology(), {"joints.friction_Nm": 0.01})
    assert braked.joints.friction_Nm == (0.01,) * 17 and braked.joints.layout == "two_region"  # merged
    body = with_changes(braked, {"joints": {"layout": "uniform", S: 2.0, D: 0.2}})
    assert body.joints.layout == "uniform" and "regions" not in body.raw["joints"]
    assert body.joints.stiffness_Nm_per_rad == (2.0,) * 17
    assert body.joints.friction_Nm == (0.0,) * 17  # replaced whole: the default again
    merged = with_changes(braked, {"joints": {"friction_Nm": 0.002}})  # no layout: merged
    assert merged.joints.layout == "two_region" and merged.joints.friction_Nm == (0.002,) * 17


def test_indexed_joint_path_switches_uniform_to_per_joint() -> None:
    one = with_changes(uniform(), {"joints.stiffness_Nm_per_rad[C5]": 2.0})
    assert one.joints.layout == "per_joint"
    assert one.joints.stiffness_Nm_per_rad[3] == 2.0
    assert one.joints.stiffness_Nm_per_rad[:3] + one.joints.stiffness_Nm_per_rad[4:] == (0.633,) * 16
    by_position = with_changes(uniform(), {"joints.stiffness_Nm_per_rad[3]": 2.0})
    assert by_position == one
    twice = with_changes(one, {"joints.damping_Nms_per_rad[C18]": 0.5})
    assert twice.joints.stiffness_Nm_per_rad == one.joints.stiffness_Nm_per_rad
    assert twice.joints.damping_Nms_per_rad[-1] == 0.5


def test_index_into_any_list() -> None:
    m = with_changes(uniform(), {"geometry.joint_range_deg[1]": 20.0})
    assert m.geometry.joint_range_deg[0] == (-25.0, 20.0)


def test_a_fixed_class_set_drops_the_custom_damping() -> None:
    custom = with_changes(
        uniform(), {"environment": {"class_set": "custom", "plate_damping_Ns_per_m": [50.0, 100.0]}}
    )
    assert custom.environment.plate_damping_Ns_per_m == (50.0, 100.0) == custom.environment.class_damping
    three = with_changes(custom, {"environment.class_set": "three"})
    assert three.environment.n_classes == 3 and "plate_damping_Ns_per_m" not in three.raw["environment"]
    assert apply_fidelity(custom, FIDELITIES["quick"]) == with_changes(
        custom,
        {
            "environment.class_set": FIDELITIES["quick"].class_set,
            "sensors.sampling_rate_Hz": FIDELITIES["quick"].sampling_rate_Hz,
            "sensors.bits": FIDELITIES["quick"].bits,
            "acquisition.n_initial_states": FIDELITIES["quick"].n_initial_states,
            "acquisition.n_periods": FIDELITIES["quick"].n_periods,
            "acquisition.n_washout": FIDELITIES["quick"].n_washout,
        },  # fmt: skip
    )
    with pytest.raises(SpecError) as info:  # given together: the reader reports the conflict
        with_changes(
            custom, {"environment.class_set": "three", "environment.plate_damping_Ns_per_m": [1.0, 2.0]}
        )
    assert (
        'environment.plate_damping_Ns_per_m = [1.0, 2.0]: only allowed with class_set = "custom" and contact_model = "foam"'
        in str(info.value)
    )


@pytest.mark.parametrize(
    ("path", "allowed"),
    [
        ("joints.stiffness_Nm_per_rad[C19]", "expected a joint C2 ... C18 or a position 0 ... 16"),
        ("joints.stiffness_Nm_per_rad[17]", "expected a joint C2 ... C18 or a position 0 ... 16"),
        ("input.period_s.x", "input.period_s is not a table"),
        ("joints.stiffness_Nm_per_rad[C5].x", "an index [C5] or [0] is only allowed on the last field"),
        (
            "joints.stiffness Nm",
            "'stiffness Nm' is not a field name (ASCII letters, digits, '_'; then [C5] or [0])",
        ),
        ("", "expected a dotted spec field, e.g. joints.stiffness_Nm_per_rad"),
    ],
)
def test_bad_path_is_a_one_line_spec_error(path: str, allowed: str) -> None:
    with pytest.raises(SpecError) as info:
        with_changes(uniform(), {path: 1.0}, "study.toml")
    assert str(info.value) == f"study.toml: {path} = 1.0: {allowed}"
    assert info.value.field == path and info.value.allowed == allowed


def test_errors_name_the_design_source_by_default() -> None:
    with pytest.raises(SpecError) as info:
        with_changes(uniform(), {"input.period_s": -1.0})
    assert (
        str(info.value)
        == f"{ROOT / 'morphologies/uniform.toml'}: input.period_s = -1.0: expected a number > 0"
    )


def test_the_original_design_is_left_untouched() -> None:
    best = default_morphology()
    before = copy.deepcopy(dict(best.raw))
    changes = {"joints": {"layout": "uniform", S: 2.0, D: 0.2}, "sensors.channels": ["joint_angles"]}
    with_changes(best, changes)
    with_changes(best, {"joints.regions.cranial.stiffness_ratio": 0.25, "environment.class_set": "three"})
    assert best.raw == before and best == default_morphology()
    assert changes["joints"] == {"layout": "uniform", S: 2.0, D: 0.2}


def test_equal_to_parsing_the_merged_dict_by_hand() -> None:
    best = default_morphology()
    tables = {"sensors": {"bits": 10, "channels": ["joint_angles"]}, "input": {"period_s": 2.0}}
    by_hand = morphology_from_dict(deep_merge(best.raw, tables), "<hand>")
    assert with_changes(best, tables, "<hand>") == by_hand
    assert (
        with_changes(best, {"sensors.bits": 10, "sensors.channels": ["joint_angles"], "input.period_s": 2.0})
        == by_hand
    )
    assert changed_spec(best.raw, tables, "<hand>") == deep_merge(best.raw, tables)


def test_reading_a_region_file_drops_the_uniform_defaults() -> None:
    m = morphology_from_dict({"joints": {"layout": "two_region", "regions": TWO_REGIONS}})
    assert S not in m.raw["joints"] and D not in m.raw["joints"]
    assert with_changes(m, {"input.period_s": 2.0}).joints == m.joints  # its raw is a valid spec


def test_a_loaded_design_changes_like_any_other() -> None:
    path = ROOT / "morphologies/paper_best.toml"
    m = with_changes(
        load_morphology(path), {"joints.layout": "per_joint", "joints.stiffness_Nm_per_rad[C2]": 0.1}
    )
    assert m.joints.layout == "per_joint" and m.joints.stiffness_Nm_per_rad[:2] == (0.1, 0.633)
    assert m.source == str(path)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("acquisition.substeps=4", ("acquisition.substeps", 4)),
        ("joints.stiffness_Nm_per_rad=[0.5, 1.0]", ("joints.stiffness_Nm_per_rad", [0.5, 1.0])),
        ("environment.contact_model=paper", ("environment.contact_model", "paper")),
        ('environment.contact_model="foam"', ("environment.contact_model", "foam")),
        ("noise.enabled=false", ("noise.enabled", False)),
        ("a.b=x=y", ("a.b", "x=y")),
    ],
)
def test_parse_assignment_reads_toml_values_and_bare_words(text, expected):
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["substeps", "=4", ""])
def test_parse_assignment_refuses_a_missing_key_or_equals_sign(text):
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        parse_assignment(text)


def test_with_acquisition_sets_the_counts_and_never_shortens_the_washout() -> None:
    from codesign.design.changes import with_acquisition

    morph = uniform()  # 9 periods, 5 of them washout
    assert with_acquisition(morph) == morph
    changed = with_acquisition(morph, n_periods=4, n_washout=1, n_initial_states=2)
    assert (changed.acquisition.n_periods, changed.acquisition.n_washout) == (4, 1)
    assert changed.acquisition.n_initial_states == 2
    cases = [
        ({"n_classes": 12}, "--classes: classes = 12: the spec defines 9 plate classes"),
        ({"n_periods": 0}, "--periods: periods = 0: expected an integer >= 1"),
        ({"n_washout": 9}, "--washout: washout = 9: expected fewer than the spec's 9 periods "
         "(acquisition.n_periods; set --periods)"),
        ({"n_periods": 5}, "--periods: periods = 5: expected more than the spec's 5 washout periods "
         "(acquisition.n_washout; set --washout)"),
        ({"n_periods": 3, "n_washout": 3}, "--periods: periods = 3: expected more than the 3 washout "
         "periods of --washout"),
    ]  # fmt: skip
    for counts, message in cases:
        with pytest.raises(SpecError) as err:
            with_acquisition(morph, **counts)
        assert str(err.value).startswith(message), (counts, str(err.value))
    # Other callers name their own options.
    options = {"n_classes": ("c", "c"), "n_periods": ("p", "p"), "n_washout": ("w", "w"),
               "n_initial_states": ("i", "i")}  # fmt: skip
    with pytest.raises(SpecError, match="set p"):
        with_acquisition(morph, n_washout=9, options=options)
