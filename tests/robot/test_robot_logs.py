"""Robot logs (codesign.robot): the round trip export -> read, scoring, calibration, validation."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from codesign.app.cli import main
from codesign.design.changes import with_changes
from codesign.design.channels import CHANNEL_KINDS, ChannelKind, channel_kind
from codesign.design.spec import default_morphology, load_morphology, morphology_from_dict, read_toml
from codesign.exceptions import SpecError
from codesign.robot import export as robot_export
from codesign.robot import logs as robot_logs
from codesign.robot.calibrate import calibrate, fragment_toml
from codesign.robot.export import export_recording
from codesign.robot.logs import read_logs, to_recording
from codesign.score.evaluate import SCORE_KEYS, evaluate, evaluate_recording
from codesign.score.fidelity import apply_fidelity, resolve_fidelity
from codesign.serialize import dump_toml
from codesign.sim import noise as noise_model
from codesign.sim.simulate import acquire
from tests.conftest import ROOT

#: Known, non-default noise levels (the defaults: joints 0.021 deg, forces 0.04 / 0.06 N, no
#: bias drift, motor 1 % and 1 ms, no drift).
TRUTH = {
    "joint_noise_rms_deg": 0.15,
    "force_noise_rms_N": [0.08, 0.12],
    "force_bias_drift_N_per_sqrt_s": 0.05,
    "motor_amplitude_rms": 0.03,
    "motor_timing_rms_s": 0.004,
    "motor_drift_rms_m": 0.0005,
}
EXAMPLE = ROOT / "docs" / "logs" / "example"


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    """3 plates x 4 runs x 9 kept periods of T = 0.5 s at the TRUTH levels, exported as logs."""
    morph = with_changes(
        default_morphology(),
        {
            **{f"noise.{k}": v for k, v in TRUTH.items()},
            "input.period_s": 0.5,
            "environment.class_set": "three",
            "acquisition.n_initial_states": 4,
            "acquisition.n_periods": 10,
            "acquisition.n_washout": 1,
        },
    )
    rec = acquire(morph)
    out = tmp_path_factory.mktemp("noisy")
    export_recording(rec, out)
    return rec, out


def test_round_trip_reproduces_the_recording_to_the_logs_precision(noisy) -> None:
    rec, out = noisy
    logged = to_recording(read_logs([out]), 700.0)
    got = logged.recording
    assert got.data.shape == rec.data.shape and got.channels == rec.channels
    # 4 decimals of deg and N: at most half the last decimal.
    err = np.abs(got.data - rec.data)
    assert err[..., :17].max() <= math.radians(0.5e-4) * 1.0001
    assert err[..., 17:].max() <= 0.5e-4 * 1.0001
    assert logged.dropped == () and logged.period_s == 0.5
    # The design of the sidecar, with the log's counts.
    assert got.morphology.noise == rec.morphology.noise and got.morphology.joints == rec.morphology.joints


def test_periods_from_the_motor_signal_alone(noisy, tmp_path) -> None:
    # Without period_s, period_start_s and the design (the default's T is 1 s), T and the phase
    # come from the motor signal: the same cut.
    rec, out = noisy
    for f in out.iterdir():
        text = f.read_text()
        if f.name == "log.toml":
            text = "\n".join(
                line
                for line in text.splitlines()
                if not line.startswith(("period_s", "period_start_s", "design"))
            )
        (tmp_path / f.name).write_text(text)
    logged = to_recording(read_logs([tmp_path]), 700.0)
    assert "motor signal" in logged.period_source and logged.period_s == 0.5
    # The fitted phase averages the timing jitter of a run's 10 boundaries (4 ms RMS): within
    # 4 ms / sqrt(10) x 3 of the true start 0, so a period may start a sample early or late.
    phase = (np.asarray(logged.run_phases_s) + 0.25) % 0.5 - 0.25
    assert np.abs(phase).max() < 3 * 0.004 / math.sqrt(10)
    # Each period is the logged samples from its start on, as they were simulated.
    flat = rec.data.reshape(3, 4, -1, 19)
    for c, n, k in np.ndindex(logged.recording.data.shape[:3]):
        i = int(round(logged.period_starts_s[c, n, k] * 700))
        assert np.abs(logged.recording.data[c, n, k] - flat[c, n, i : i + 350]).max() < 1e-6
    assert logged.recording.data.shape[2] >= 8


def test_logs_score_equals_evaluate_on_the_same_data(tmp_path, capsys) -> None:
    overrides = {"n_initial_states": 3, "n_periods": 3, "n_washout": 1, "n_train": 2, "n_combinations": 2}
    fid = resolve_fidelity("quick", overrides)
    ev = evaluate(default_morphology(), fid).to_json()
    rec = acquire(apply_fidelity(default_morphology(), fid))  # evaluate's data: same seed, same numbers
    # Enough digits that no held-out prediction can flip on the rounding (4, the default, is the
    # sensors' precision; a prediction on the decision boundary may flip there). The continuous
    # scores then agree to the readout solver's tolerance (its L-BFGS stops at a gradient tol).
    export_recording(rec, tmp_path / "logs", digits={"joint": 10, "force": 10})
    sets = [
        a for k, v in overrides.items() if k in ("n_train", "n_combinations") for a in ("--set", f"{k}={v}")
    ]
    assert main(["logs", "score", str(tmp_path / "logs"), *sets, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    for key in (*SCORE_KEYS, "esp_index", "silhouette_max", "silhouette_max_time_s", "chance"):
        if key in ("learning_performance", "haptic_memory", "objective") or key.endswith("_se"):
            assert got[key] == pytest.approx(ev[key], abs=1e-4), key  # counts of correct predictions
        else:
            assert got[key] == pytest.approx(ev[key], rel=1e-5, abs=1e-9), key
    assert (
        got["learning_performance"] == ev["learning_performance"]
        and got["haptic_memory"] == ev["haptic_memory"]
    )
    np.testing.assert_array_equal(got["accuracy_curve"]["mean"], ev["accuracy_curve"]["mean"])
    assert got["realtime"]["windows"] == [10, 20, 50, 100, 200, 350, 700]
    assert got["logs"]["runs_per_plate"] == 3 and got["logs"]["periods_per_run"] == 2


def test_logs_score_trains_on_all_runs_but_one_when_the_preset_needs_more(capsys, caplog) -> None:
    """The shipped example holds 3 runs per plate; quick trains on 3: the default command
    trains on 2 (with a warning) and gives what --set n_train=2 gives; an explicit
    --set n_train=3 is refused, not changed."""
    assert resolve_fidelity("quick").n_train == 3
    assert main(["logs", "score", str(EXAMPLE), "--json"]) == 0
    captured = capsys.readouterr()
    adapted = json.loads(captured.out)
    assert "n_train 3 -> 2" in captured.err + caplog.text
    assert main(["logs", "score", str(EXAMPLE), "--set", "n_train=2", "--json"]) == 0
    explicit = json.loads(capsys.readouterr().out)
    for key in SCORE_KEYS:
        assert adapted[key] == explicit[key], key
    assert main(["logs", "score", str(EXAMPLE), "--set", "n_train=3"]) != 0
    assert "n_train = 3" in capsys.readouterr().err


def test_the_training_runs_follow_the_runs_the_logs_hold(caplog) -> None:
    """codesign.robot.scoring.training_fidelity, the rule behind the test above: all runs but one
    where the preset needs more, unless n_train is given; logs of one run are left to the readout."""
    from codesign.robot.scoring import training_fidelity

    quick = resolve_fidelity("quick")  # trains on 3
    with caplog.at_level("WARNING", logger="codesign.robot.scoring"):
        assert training_fidelity(quick, {}, 3).n_train == 2
    assert "n_train 3 -> 2: the logs hold 3 runs per plate" in caplog.text
    assert training_fidelity(quick, {}, 4) is quick
    assert training_fidelity(quick, {}, 1) is quick
    given = resolve_fidelity("quick", {"n_train": 3})
    assert training_fidelity(given, {"n_train": 3}, 3) is given


def test_calibrate_recovers_known_noise_levels(noisy, tmp_path) -> None:
    """Tolerance: each estimate within 3 of its own standard errors of the true level, and the
    sensor noise within 5 % (their SE is under 1 %). The motor jitter is 120 knots: the draws'
    own RMS scatters by 1 / sqrt(2 x 108) = 6.8 % about the level, so against the level only 3 SE
    is defensible (about 20 %); against the realized draws the fit is within 1 %."""
    rec, out = noisy
    log = read_logs([out])
    logged = to_recording(log, 700.0)
    cal = calibrate(log, logged.recording.morphology, logged.period_s, logged.run_phases_s)
    got = {e.field: e for e in cal.estimates}
    for key, true in TRUTH.items():
        e = got[key]
        assert e.determined, key
        for value, se, t in zip(
            np.atleast_1d(e.value), np.atleast_1d(e.se), np.atleast_1d(true), strict=True
        ):
            assert abs(value - t) <= 3 * se, (key, value, se, t)
            if key.startswith(("joint", "force_noise")):
                assert abs(value / t - 1) < 0.05, (key, value, t)
    # The realized motor draws of the kept boundaries (knots 1 ... 10), about each run's mean.
    n_class, n_state = rec.data.shape[:2]
    classes, states = (
        np.repeat(np.arange(n_class), n_state).tolist(),
        np.tile(np.arange(n_state), n_class).tolist(),
    )
    knots = noise_model.motor_knots(rec.morphology.noise, classes, states, 10)
    for key, x in (
        ("motor_amplitude_rms", knots.amplitude[:, 1:] - 1),
        ("motor_timing_rms_s", knots.timing_s[:, 1:]),
        ("motor_drift_rms_m", knots.drift_m[:, 1:]),
    ):
        xc = x - x.mean(axis=1, keepdims=True)
        realized = math.sqrt((xc**2).sum() / (x.size - x.shape[0]))
        assert got[key].value == pytest.approx(realized, rel=0.01), key
    assert not got["plate_height_rms_m"].determined and not got["joint_bias_drift_deg_per_sqrt_s"].determined
    # The fragment is a [noise] section a morphology takes as it is.
    import tomllib

    text = fragment_toml(cal, str(out))
    merged = morphology_from_dict({"noise": tomllib.loads(text)["noise"]}, "fragment")
    assert merged.noise.kind_values["joint_noise_rms_deg"] == pytest.approx(
        TRUTH["joint_noise_rms_deg"], rel=0.05
    )
    assert "# plate_height_rms_m: not determined" in text


def test_calibrate_command_writes_the_fragment(tmp_path, capsys) -> None:
    out = tmp_path / "noise.toml"
    assert main(["logs", "calibrate", str(EXAMPLE), "--out", str(out), "--json"]) == 0
    estimates = {e["field"]: e for e in json.loads(capsys.readouterr().out)["estimates"]}
    noise = read_toml(out)["noise"]
    assert noise["joint_noise_rms_deg"] == pytest.approx(estimates["joint_noise_rms_deg"]["value"], rel=1e-3)
    assert "plate_height_rms_m" not in noise


def test_the_shipped_example_is_small_and_reads(tmp_path) -> None:
    assert sum(f.stat().st_size for f in EXAMPLE.iterdir()) < 1_000_000
    log = read_logs([EXAMPLE])
    rec = to_recording(log, 700.0).recording
    assert rec.data.shape == (3, 3, 3, 700, 19) and log.plates == ("plate0", "plate1", "plate2")
    assert load_morphology(EXAMPLE / "design.toml").noise.kind_values["joint_noise_rms_deg"] == 0.15


def test_simulate_export_csv(tmp_path, capsys) -> None:
    out = tmp_path / "logs"
    args = ["simulate", "--classes", "1", "--initial-states", "1", "--periods", "2", "--washout", "1"]
    assert main([*args, "--export-csv", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["export_csv"] == str(out)
    assert sorted(p.name for p in out.iterdir()) == ["design.toml", "log.toml", "plate0_run0.csv"]
    assert read_logs([out]).runs[0].time_s.size == 700


# --------------------------------------------------------------------------- malformed logs

HEADER = "time_s,force_tangential_N,force_vertical_N,motor_deg,plate"


def _tiny_log(folder: Path, rows: list[str] | None = None, sidecar: str = "", header: str = HEADER) -> Path:
    """Two periods of T = 0.1 s at 100 Hz on plate soft, then two on hard: forces and the motor
    angle only."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run0.csv").write_text("\n".join([header, *(_default_rows() if rows is None else rows)]) + "\n")
    (folder / "log.toml").write_text('period_s = 0.1\nplates = ["soft", "hard"]\n' + sidecar)
    return folder


def _default_rows() -> list[str]:
    t = np.arange(40) / 100
    plate = ["soft"] * 20 + ["hard"] * 20
    return [
        f"{x:.2f},0.0,0.0,{90 * math.cos(2 * math.pi * x / 0.1):.4f},{p}"
        for x, p in zip(t, plate, strict=True)
    ]


def _edit(k: int, column: int, value: str) -> list[str]:
    rows = _default_rows()
    cells = rows[k].split(",")
    cells[column] = value
    rows[k] = ",".join(cells)
    return rows


MALFORMED = {
    "missing column": (
        {
            "header": "time_s,force_tangential_N,motor_deg,plate",
            "rows": [r.split(",", 2)[0] + "," + r.split(",", 2)[2] for r in _default_rows()],
        },
        "run0.csv: line 1, header = 'time_s,force_tangential_N,motor_deg,plate': missing column force_vertical_N: both forces or none",
    ),
    "unknown column": (
        {"header": HEADER.replace("force_tangential_N", "force_lateral_N")},
        "run0.csv: line 1, header = 'force_lateral_N': unknown column; expected time_s, C2_deg ... C18_deg (or _rad), "
        "force_tangential_N, force_vertical_N, motor_deg (or motor_rad), plate",
    ),
    "time going back": (
        {"rows": _edit(5, 0, "0.03")},
        "run0.csv: line 7, column time_s = 0.03: expected increasing time (the row before has 0.04 s)",
    ),
    "irregular time": (
        {"rows": _edit(5, 0, "0.052")},
        "run0.csv: line 7, column time_s = 0.052: irregular time: a step of 0.012 s, expected 0.01 s +- 5 % (the median step)",
    ),
    "gap": (
        {"rows": _default_rows()[:5] + _default_rows()[7:]},
        "run0.csv: line 7, column time_s = 0.07: a gap of 0.03 s after 0.04 s: expected steps of 0.01 s (the median step)",
    ),
    "NaN": (
        {"rows": _edit(3, 2, "nan")},
        "run0.csv: line 5, column force_vertical_N = 'nan': expected a finite number (no NaN or inf)",
    ),
    "not a number": (
        {"rows": _edit(3, 1, "")},
        "run0.csv: line 5, column force_tangential_N = '': expected a number",
    ),
    "out of range": (
        {"rows": _edit(8, 2, "55.0")},
        "run0.csv: line 10, column force_vertical_N = 55.0: expected -40 ... 40 [N] (the sensor's full scale, sidecar)",
    ),
    "unknown plate": (
        {"rows": _edit(0, 4, "medium")},
        "run0.csv: line 2, column plate = 'medium': expected one of the sidecar's plates: soft, hard",
    ),
    "too few periods": (
        {"sidecar": "washout_periods = 2\n"},
        "run0.csv: line 2, plate soft = '2 whole periods': expected more than the 2 washout periods "
        "(period 0.1 s from {dir}/log.toml: period_s)",
    ),
    "bad sidecar value": (
        {"sidecar": "sampling_rate_Hz = -100\n"},
        "log.toml: sampling_rate_Hz = -100: expected a number > 0 and <= 10000 [Hz]",
    ),
    "unknown sidecar field": (
        {"sidecar": "rate = 100\n"},
        "log.toml: rate = 100: unknown field; allowed: sampling_rate_Hz, period_s, period_start_s, washout_periods, "
        "plates, design, joint_full_scale_deg, force_full_scale_N, joint_resolution_deg, force_resolution_N, simulated",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_logs_give_one_line_and_write_nothing(case, tmp_path, capsys) -> None:
    edits, message = MALFORMED[case]
    folder = _tiny_log(tmp_path / "log", **edits)
    plots = tmp_path / "plots"
    design = tmp_path / "design.toml"
    design.write_text("[input]\nperiod_s = 0.1\n[sensors]\nsampling_rate_Hz = 100.0\n")
    args = ["logs", "score", str(folder), "--design", str(design), "--rate", "100", "--set", "delta_t=2"]
    assert main([*args, "--plots", str(plots)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err == f"codesign: error: {folder}/{message.format(dir=folder)}\n"
    assert not plots.exists()


def test_the_tiny_log_itself_is_valid(tmp_path) -> None:
    # The malformed cases fail for their edit alone: the unedited log reads and cuts.
    log = read_logs([_tiny_log(tmp_path / "log")])
    design = morphology_from_dict({"input": {"period_s": 0.1}, "sensors": {"sampling_rate_Hz": 100.0}})
    assert to_recording(log, 100.0, design).recording.data.shape == (2, 1, 2, 10, 2)


@pytest.mark.slow
def test_a_750_Hz_export_scores_within_two_standard_errors_of_the_700_Hz_original(tmp_path) -> None:
    fid = resolve_fidelity(
        "quick", {"n_initial_states": 4, "n_periods": 8, "n_train": 3, "n_combinations": 4}
    )
    base = apply_fidelity(default_morphology(), fid)
    original = evaluate_recording(acquire(base), fid)
    fast = with_changes(base, {"sensors.sampling_rate_Hz": 750.0})
    export_recording(acquire(fast), tmp_path)
    logged = to_recording(read_logs([tmp_path]), 700.0)
    assert logged.log.sampling_rate_Hz == pytest.approx(750.0) and logged.recording.data.shape[3] == 700
    resampled = evaluate_recording(logged.recording, fid)
    for key in (
        "learning_performance",
        "haptic_memory",
        "information_objective",
        "learning_information_bits",
    ):
        a, b = getattr(original, key), getattr(resampled, key)
        se = math.hypot(getattr(original, f"{key}_se"), getattr(resampled, f"{key}_se"))
        # Two estimates, each with its standard error: within twice the standard error of their
        # difference (about 95 % for independent errors; one SE holds only about 68 % of the
        # time). At 8 substeps learning_information_bits differs by 1.1 SE (1.5686 vs 1.5707 bits,
        # SE 0.0020): the 750 Hz run is also another time step (1 / (750 x 8) s).
        assert abs(a - b) <= 2.0 * se or a == b, (key, a, b, se)


def _toy_torque_kind() -> ChannelKind:
    """A channel kind of no module: a beak torque [Nm], one channel."""
    return dataclasses.replace(
        channel_kind("beak_force"),
        name="beak_torque",
        group="torque",
        stem="torque",
        channels=("torque",),
        unit="Nm",
        spec_unit="Nm",
        log_units=("Nm",),
        quantizer_range=lambda s: ((-2.0, 2.0),),
        sensor_model=lambda nz: ((0.01, 0.0, -2.5, 2.5, 0.005),),
        what="the torque",
        traced=("torque",),
        full_scale=(-3.0, 3.0),
    )


def test_a_new_channel_kind_gets_its_sidecar_fields(monkeypatch, tmp_path) -> None:
    kinds = (*CHANNEL_KINDS, _toy_torque_kind())
    monkeypatch.setattr(robot_logs, "CHANNEL_KINDS", kinds)
    monkeypatch.setattr(robot_export, "CHANNEL_KINDS", kinds)
    fields = list(robot_logs.sidecar_fields())
    assert fields[6:] == [
        "joint_full_scale_deg",
        "force_full_scale_N",
        "torque_full_scale_Nm",
        "joint_resolution_deg",
        "force_resolution_N",
        "torque_resolution_Nm",
        "simulated",
    ]
    sidecar = tmp_path / "log.toml"
    # Its defaults where the sidecar gives none.
    sidecar.write_text("period_s = 1.0\n")
    meta = robot_logs.read_sidecar(sidecar)
    assert meta.full_scale == {
        "joint_angles": (-180.0, 180.0),
        "beak_force": (-40.0, 40.0),
        "beak_torque": (-3.0, 3.0),
    }
    assert meta.resolution == {"joint_angles": None, "beak_force": None, "beak_torque": None}
    # The exporter writes its fields (noise on: [noise]; off: the [sensors] quantizer) and the
    # reader reads them back.
    morph = default_morphology()
    ranges = robot_export.log_ranges(morph)
    assert (ranges["torque_full_scale_Nm"], ranges["torque_resolution_Nm"]) == ([-2.5, 2.5], 0.005)
    quiet = robot_export.log_ranges(with_changes(morph, {"noise.enabled": False}))
    assert quiet["torque_full_scale_Nm"] == [-2.0, 2.0]
    assert quiet["torque_resolution_Nm"] == pytest.approx(4.0 / (2**morph.sensors.bits - 1))
    sidecar.write_text(dump_toml(ranges))
    meta = robot_logs.read_sidecar(sidecar)
    assert (meta.full_scale["beak_torque"], meta.resolution["beak_torque"]) == ((-2.5, 2.5), 0.005)
    assert meta.full_scale["beak_force"] == tuple(ranges["force_full_scale_N"])
    # It is validated like every kind's.
    for text, allowed in (
        ("torque_full_scale_Nm = [1.0, 5.0]", "expected [min, max] with min < 0 < max [Nm]"),
        ("torque_resolution_Nm = -0.01", "expected a number > 0 [Nm]"),
    ):
        sidecar.write_text(text + "\n")
        with pytest.raises(SpecError) as err:
            robot_logs.read_sidecar(sidecar)
        assert str(err.value) == f"{sidecar}: {text}: {allowed}"
