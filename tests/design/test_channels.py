"""The sensor-channel registry (codesign.design.channels) and the physics every kind has in sim;
a new kind, registered in the registry and the model's sensor table only, end to end."""

from __future__ import annotations

import dataclasses
import sys

import mujoco
import numpy as np
import pytest

from codesign.design import spec as spec_module
from codesign.design.channels import (
    ALL_GROUP,
    CHANNEL_KINDS,
    JOINT_NAMES,
    LOG_UNITS,
    SENSOR_CHANNELS,
    ChannelKind,
    SpecField,
    channel_groups,
    channel_kind,
    channel_names,
    kind_of_channel,
    kind_slices,
    log_column,
)
from codesign.design.spec import default_morphology, morphology_from_dict
from codesign.exceptions import SpecError
from codesign.robot.calibrate import calibrate
from codesign.robot.export import export_recording
from codesign.robot.logs import read_logs, to_recording
from codesign.score.capacity import GROUPS
from codesign.score.evaluate import evaluate
from codesign.score.fidelity import resolve_fidelity
from codesign.score.metrics import FORCE_CHANNELS, JOINT_CHANNELS
from codesign.sim.model import (
    CHANNEL_SENSORS,
    NSENSORDATA,
    SENSOR_LAYOUT,
    ChannelSensors,
    build,
    channel_rows,
    sensor_layout,
)
from codesign.sim.noise import STEP_SENSORS
from codesign.sim.simulate import acquire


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


def _spec_field_problems(kinds: tuple[ChannelKind, ...]) -> list[str]:
    """What is wrong with the kinds' ``[sensors]`` / ``[noise]`` fields: a TOML key two kinds
    declare, or that a section's own field holds (``table_fields`` and the evaluation key would
    merge them silently), a ``steps_over`` naming no pair of its table, and a kind without the
    four standard ``[noise]`` fields that ``sensor_rows`` and ``codesign logs calibrate`` read."""
    problems = []
    for table, section in (("sensors", spec_module.Sensors), ("noise", spec_module.Noise)):
        common = {f.name for f in dataclasses.fields(section)} - {"kind_values"}
        fields = [f for k in kinds for f in k.spec_fields(table)]
        keys = [f.key for f in fields]
        problems += [
            f"{table}.{key}: declared twice" for key in sorted({k for k in keys if keys.count(k) > 1})
        ]
        problems += [f"{table}.{key}: a field of the table itself" for key in sorted(common & set(keys))]
        pairs = {f.key for f in fields if f.form == "pair"}
        problems += [
            f"{table}.{f.key}: steps over no pair" for f in fields if f.steps_over not in (None, *pairs)
        ]
    for k in kinds:
        noise_keys = {f.key for f in k.noise_fields}
        standard = (k.noise_rms_field, k.bias_drift_field, k.range_field, k.resolution_field)
        problems += [f"{k.name}: no [noise] {key}" for key in standard if key not in noise_keys]
    return problems


def test_every_kind_s_spec_fields_are_distinct_and_hold_its_sensor_model() -> None:
    assert _spec_field_problems(CHANNEL_KINDS) == []
    assert _spec_field_problems((*CHANNEL_KINDS, TENSION)) == []  # the toy kind below
    # A kind that reuses a key, shadows a common field and lacks its standard fields is caught.
    joints = CHANNEL_KINDS[0]
    bad = dataclasses.replace(
        joints,
        name="bad",
        stem="bad",
        sensor_fields=(),
        noise_fields=(SpecField("joint_noise_rms_deg", 0.1, "number"), SpecField("seed", 1, "integer")),
    )
    assert _spec_field_problems((*CHANNEL_KINDS, bad)) == [
        "noise.joint_noise_rms_deg: declared twice",
        "noise.seed: a field of the table itself",
        "bad: no [noise] bad_noise_rms_deg",
        "bad: no [noise] bad_bias_drift_deg_per_sqrt_s",
        "bad: no [noise] bad_range_deg",
        "bad: no [noise] bad_resolution_deg",
    ]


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


# --------------------------------------------------------------------------- a new kind, end to end


def _tension_model(nz):
    return channel_kind("tendon_tension").sensor_rows(nz)  # its standard [noise] fields


#: A channel kind of no module: the motor's force on the tendon [N], one channel. What a new kind
#: writes in codesign/design/channels.py (an entry of CHANNEL_KINDS).
TENSION = ChannelKind(
    name="tendon_tension",
    group="tension",
    stem="tension",
    channels=("tendon_tension",),
    unit="N",
    spec_unit="N",
    log_units=("N",),
    quantizer_range=lambda s: (s.kind_values["tension_quantizer_range_N"],),
    sensor_model=_tension_model,
    all_or_none="the tension or none",
    what="the tendon tension",
    traced=("tendon_tension",),
    full_scale=(-500.0, 500.0),
    sensor_fields=(SpecField("tension_quantizer_range_N", (-300.0, 300.0), "pair", "N", 1000.0),),
    noise_fields=(
        SpecField(
            "tension_resolution_N", 0.05, "number", "N", 1000.0, positive=True, steps_over="tension_range_N"
        ),
        SpecField("tension_noise_rms_N", 0.5, "number", "N", 1000.0),
        SpecField("tension_bias_drift_N_per_sqrt_s", 0.0, "number", "N/sqrt(s)", 1000.0),
        SpecField("tension_range_N", (-500.0, 500.0), "pair", "N", 1000.0, zero_inside=True),
    ),
    white_noise_what="third differences of the tendon tension at {rate_Hz:g} Hz, {runs} runs, 3-sigma clipped",
    recorded_by_default=False,
)


def _add_tension_sensor(spec: mujoco.MjSpec) -> None:
    spec.add_sensor(
        name="tension",
        type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
        objname="motor",
    )


#: Its physics: what a new kind writes in codesign/sim/model.py (an entry of CHANNEL_SENSORS).
TENSION_SENSORS = ChannelSensors((("tension", 1),), slice(0, 1), _add_tension_sensor)


@pytest.fixture
def with_tension(monkeypatch):
    """TENSION registered as if written into the two tables: CHANNEL_KINDS (every module that
    imported it by name holds the new tuple) and CHANNEL_SENSORS. DEFAULTS, built from the
    registry at import, gets the kind's fields as a fresh import would give them."""
    kinds = (*CHANNEL_KINDS, TENSION)
    for module in [m for name, m in sys.modules.items() if name.startswith("codesign")]:
        if getattr(module, "CHANNEL_KINDS", None) is CHANNEL_KINDS:
            monkeypatch.setattr(module, "CHANNEL_KINDS", kinds)
    monkeypatch.setitem(CHANNEL_SENSORS, TENSION.name, TENSION_SENSORS)
    for table in ("sensors", "noise"):
        for f in TENSION.spec_fields(table):
            monkeypatch.setitem(spec_module.DEFAULTS[table], f.key, f.default_value())
    return TENSION


def _tension_spec(**noise: object) -> dict:
    return {
        "sensors": {"channels": ["joint_angles", "beak_force", "tendon_tension"]},
        # The motor exact, so that noise on and off share the physics.
        "noise": {"motor_amplitude_rms": 0.0, "motor_timing_rms_s": 0.0, **noise},
        "environment": {"class_set": "three"},
        "acquisition": {"n_initial_states": 2, "n_periods": 7, "n_washout": 5},
    }


def test_a_new_kind_s_spec_fields_take_defaults_and_are_checked(with_tension) -> None:
    m = morphology_from_dict(_tension_spec())
    assert m.sensors.channels == ("joint_angles", "beak_force", "tendon_tension")
    assert m.sensors.kind_values["tension_quantizer_range_N"] == (-300.0, 300.0)
    assert m.noise.kind_values["tension_noise_rms_N"] == 0.5
    assert m.noise.kind_values["tension_range_N"] == (-500.0, 500.0)
    assert m.raw["noise"]["tension_resolution_N"] == 0.05  # the serialized spec holds it
    # Not recorded unless listed: the default design's channels are unchanged.
    assert morphology_from_dict({}).sensors.channels == ("joint_angles", "beak_force")
    for table, value, allowed in (
        (
            "noise",
            {"tension_range_N": [1.0, 5.0]},
            "noise.tension_range_N = [1.0, 5.0]: expected min < 0 < max",
        ),
        ("noise", {"tension_noise_rms_N": -1.0}, "noise.tension_noise_rms_N = -1.0: expected a number >= 0"),
        (
            "noise",
            {"tension_resolution_N": 1e-6},
            "noise.tension_resolution_N = 1e-06: expected at most 16777216 steps over the range",
        ),
        (
            "sensors",
            {"tension_quantizer_range_N": [0.0, 2000.0]},
            "sensors.tension_quantizer_range_N = [0.0, 2000.0]: expected a pair within [-1000, 1000] [N]",
        ),
    ):
        with pytest.raises(SpecError) as err:
            morphology_from_dict({table: value}, "FILE")
        assert str(err.value) == f"FILE: {allowed}"
    with pytest.raises(SpecError) as err:
        morphology_from_dict({"noise": {"bogus": 1}}, "FILE")
    assert str(err.value).endswith(
        "plate_height_rms_m, tension_resolution_N, tension_noise_rms_N, "
        "tension_bias_drift_N_per_sqrt_s, tension_range_N"
    )


def test_a_new_kind_is_built_simulated_sensed_read_out_logged_and_calibrated(with_tension, tmp_path) -> None:
    on = morphology_from_dict(_tension_spec())
    # Its sensor sits after the other kinds', before the probes.
    layout = sensor_layout()
    assert layout["tension"] == (20, 1) and layout["contact_found"] == (21, 1)
    assert channel_rows("tendon_tension") == slice(20, 21, 1)
    model = build(on).models[0]
    assert model.nsensordata == 27 and int(model.sensor("tension").adr[0]) == 20
    rec = acquire(on)
    assert rec.channels[-1] == "tendon_tension" and rec.data.shape[-1] == 20
    tension = rec.data[..., -1]
    assert np.all(np.isfinite(tension)) and np.ptp(tension) > 1.0  # the motor pulls and eases
    # Noise on: its [noise] model (0.5 N RMS on the 0.05 N grid from -500 N); off: [sensors] bits.
    codes = (tension + 500.0) / 0.05
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-6)
    off = acquire(morphology_from_dict(_tension_spec(enabled=False)))
    np.testing.assert_array_equal(rec.data[..., :17].shape, off.data[..., :17].shape)
    diff = tension - off.data[..., -1]
    assert 0.45 < float(np.std(diff)) < 0.55
    # The readout's groups see it: its own group, and every channel's.
    groups = channel_groups(rec.channels)
    assert groups["tension"] == [19] and groups[ALL_GROUP] == list(range(20))
    counts = {"n_initial_states": 2, "n_periods": 7, "n_washout": 5, "n_train": 1, "n_combinations": 2}
    ev = evaluate(on, resolve_fidelity("quick", counts))
    assert ev.channels == rec.channels and np.all(np.isfinite(ev.accuracy_mean))
    # The logs' columns: the exporter writes it, the reader reads it back, calibrate estimates it.
    written = export_recording(rec, tmp_path)
    header = written[0].read_text().splitlines()[0].split(",")
    assert "tendon_tension_N" in header
    sidecar = (tmp_path / "log.toml").read_text()
    assert "tension_full_scale_N = [-500.0, 500.0]" in sidecar and "tension_resolution_N = 0.05" in sidecar
    log = read_logs([tmp_path])
    assert log.channels[-1] == "tendon_tension"
    logged = to_recording(log, 700.0)
    np.testing.assert_allclose(logged.recording.data[..., -1], tension, atol=0.5e-4 * 1.0001)
    cal = calibrate(log, logged.recording.morphology, logged.period_s, logged.run_phases_s)
    got = {e.field: e for e in cal.estimates}
    assert got["tension_noise_rms_N"].unit == "N" and got["tension_noise_rms_N"].source.startswith(
        "third differences of the tendon tension at 700 Hz, 6 runs"
    )
    assert got["tension_noise_rms_N"].value == pytest.approx(0.5, rel=0.05)  # 0.505 +- 0.005
    # One call estimates every recorded kind's white noise, in registry order.
    noise_fields = [e.field for e in cal.estimates if e.field.endswith(("_noise_rms_deg", "_noise_rms_N"))]
    assert noise_fields == ["joint_noise_rms_deg", "force_noise_rms_N", "tension_noise_rms_N"]
    drift = got["tension_bias_drift_N_per_sqrt_s"]
    assert not drift.determined and (drift.value, drift.unit) == (0.0, "N/sqrt(s)")
    assert drift.source == "not determined: no estimate of its drift from pecking logs (the design's value)"
    assert cal.sensor_fields["tension_resolution_N"] == 0.05
