"""The sensor-channel registry (codesign.design.channels) and the physics every kind has in sim."""

from __future__ import annotations

import numpy as np
import pytest

from codesign.design.channels import (
    ALL_GROUP,
    CHANNEL_KINDS,
    JOINT_NAMES,
    LOG_UNITS,
    SENSOR_CHANNELS,
    channel_groups,
    channel_kind,
    channel_names,
    kind_of_channel,
    kind_slices,
    log_column,
)
from codesign.design.spec import default_morphology
from codesign.score.capacity import GROUPS
from codesign.score.metrics import FORCE_CHANNELS, JOINT_CHANNELS
from codesign.sim.model import CHANNEL_SENSORS, NSENSORDATA, SENSOR_LAYOUT, build, channel_rows
from codesign.sim.noise import STEP_SENSORS


def test_kinds_and_their_channels() -> None:
    assert SENSOR_CHANNELS == ("joint_angles", "beak_force")
    assert channel_kind("joint_angles").channels == JOINT_NAMES
    assert channel_kind("beak_force").channels == ("force_tangential", "force_vertical")
    assert channel_names(["beak_force", "joint_angles"]) == (
        *JOINT_NAMES,
        "force_tangential",
        "force_vertical",
    )
    assert channel_names(["beak_force"]) == ("force_tangential", "force_vertical")
    assert kind_of_channel("C7").name == "joint_angles"
    assert kind_slices(["joint_angles", "beak_force"]) == {
        "joint_angles": slice(0, 17),
        "beak_force": slice(17, 19),
    }
    assert kind_slices(["beak_force"]) == {"beak_force": slice(0, 2)}
    with pytest.raises(KeyError):
        channel_kind("temperature")


def test_groups_every_reader_uses() -> None:
    every = channel_names(SENSOR_CHANNELS)
    groups = channel_groups(every)
    assert list(groups) == ["joints", "force", ALL_GROUP] == list(GROUPS)
    assert groups["joints"] == list(range(17)) == list(JOINT_CHANNELS)
    assert groups["force"] == [17, 18] == list(FORCE_CHANNELS)
    assert groups[ALL_GROUP] == list(range(19))
    only_force = channel_groups(("force_tangential", "force_vertical"))
    assert only_force == {"joints": [], "force": [0, 1], ALL_GROUP: [0, 1]}
    # A name of no kind is only in "all".
    assert channel_groups(("x", "C2")) == {"joints": [1], "force": [], ALL_GROUP: [0, 1]}


def test_log_columns_and_units() -> None:
    joints, force = CHANNEL_KINDS
    assert joints.log_columns() == tuple(f"{j}_deg" for j in JOINT_NAMES)
    assert joints.log_columns("rad")[0] == "C2_rad"
    assert force.log_columns() == ("force_tangential_N", "force_vertical_N")
    assert log_column("C2", "deg") == "C2_deg"
    assert (joints.full_scale_field, joints.resolution_field) == (
        "joint_full_scale_deg",
        "joint_resolution_deg",
    )
    assert (force.full_scale_field, force.resolution_field) == ("force_full_scale_N", "force_resolution_N")
    for unit in {u for k in CHANNEL_KINDS for u in k.log_units}:
        assert unit in LOG_UNITS
    assert float(joints.to_data(180.0)) == float(np.radians(180.0))
    assert float(force.to_data(3.5)) == 3.5


def test_every_kind_reads_the_spec() -> None:
    morph = default_morphology()
    for kind in CHANNEL_KINDS:
        assert len(kind.quantizer_range(morph.sensors)) == len(kind.channels)
        assert len(kind.sensor_model(morph.noise)) == len(kind.channels)
        assert set(kind.traced) <= set(kind.channels)


def test_every_kind_is_measured_in_the_model() -> None:
    # The sensordata layout of before the registry, unchanged.
    assert SENSOR_LAYOUT == {
        **{f"q_{j}": (i, 1) for i, j in enumerate(JOINT_NAMES)},
        "contact": (17, 3),
        "contact_found": (20, 1),
        "penetration": (21, 1),
        "tendon_length": (22, 1),
        "beak_tip": (23, 3),
    }
    assert NSENSORDATA == 26
    assert set(CHANNEL_SENSORS) == set(SENSOR_CHANNELS)
    assert set(STEP_SENSORS) <= set(SENSOR_CHANNELS)
    for kind in CHANNEL_KINDS:
        assert len(range(NSENSORDATA)[channel_rows(kind.name)]) == len(kind.channels)
    assert channel_rows("joint_angles") == slice(0, 17, 1)
    assert channel_rows("beak_force") == slice(17, 20, 2)
    model = build(default_morphology()).models[0]
    assert model.nsensordata == NSENSORDATA
    for name, (start, size) in SENSOR_LAYOUT.items():
        assert (int(model.sensor(name).adr[0]), int(model.sensor(name).dim[0])) == (start, size)
