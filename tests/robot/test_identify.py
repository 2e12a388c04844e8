"""Identifying the body from protocol logs (codesign.robot.identify, codesign.sim.replay,
codesign.robot.protocol, ``codesign logs identify``), at reduced size: one half-second run from
rest, region-level fits."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from codesign.app.cli import main
from codesign.design.changes import with_changes
from codesign.design.spec import JOINT_NAMES, Morphology, default_morphology, load_morphology
from codesign.exceptions import SpecError
from codesign.robot.identify import FitError, Identification, identify, read_log_folders
from codesign.robot.protocol import (
    COMMISSIONING,
    ProtocolStep,
    protocol_duration_s,
    protocol_rows,
    simulate_protocol,
)
from codesign.sim.model import build
from codesign.sim.replay import replay, rest_state
from codesign.sim.simulate import acquire

#: One run: a fast sweep of one period of 0.5 s from one posture, plate 0.
TINY = (ProtocolStep("tiny", "test", 60.0, 0.5, 1, 1, 1, 10.0, 7),)


@pytest.fixture(scope="module")
def design() -> Morphology:
    return with_changes(default_morphology(), {"environment.class_set": "three"})


@pytest.fixture(scope="module")
def truth(design: Morphology) -> Morphology:
    # A stiffer cranial and a softer caudal region than the sheet: what the fit must find.
    s = np.array(design.joints.stiffness_Nm_per_rad)
    s[:4] *= 1.2
    s[4:] *= 0.85  # the design's two regions: cranial C2-C5, caudal C6-C18
    d = np.array(design.joints.damping_Nms_per_rad) * 1.15
    return with_changes(
        design,
        {"joints": {"layout": "per_joint", "stiffness_Nm_per_rad": list(s), "damping_Nms_per_rad": list(d)}},
    )


@pytest.fixture(scope="module")
def logs(truth: Morphology, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    out = tmp_path_factory.mktemp("protocol")
    return simulate_protocol(truth, out, TINY, nthread=1)


def test_replay_of_the_exact_command_matches_the_acquisition(design: Morphology) -> None:
    """The fast path (replay of a sampled command from a rest state) against the acquisition
    itself: noise off, the same posture, the command eq. input sampled at f_s."""
    d = with_changes(
        design,
        {"noise.enabled": False, "acquisition.n_washout": 0, "acquisition.n_periods": 1,
         "acquisition.n_initial_states": 1, "acquisition.initial_angle_spread_deg": 8.0, "input.period_s": 0.5},
    )  # fmt: skip
    rec = acquire(d, n_classes=1, quantized=False, nthread=1)
    built = build(d)
    t = np.arange(d.samples_per_period) / d.sensors.sampling_rate_Hz
    from codesign.sim.simulate import control_signal

    u = control_signal(d, t)
    init = rest_state(built, rec.initial_qpos_rad[0], float(u[0]))
    out = replay(d, [built.models[0]], init[None], u[None], nthread=1)
    joints = slice(0, len(JOINT_NAMES))
    # The command is interpolated between samples (a cosine of 0.5 s: 1e-5 of its amplitude).
    assert np.abs(out[0, :, joints] - rec.data[0, 0, 0, :, joints]).max() < 2e-4


def test_the_protocol_is_what_the_sheet_prints(design: Morphology) -> None:
    rows = protocol_rows(design)
    assert [r["step"] for r in rows] == [s.name for s in COMMISSIONING]
    assert protocol_duration_s(design) == pytest.approx(sum(r["duration_s"] for r in rows))
    assert protocol_duration_s(design) == pytest.approx(13.0)


def test_logs_of_the_protocol_are_robot_logs(logs: list[Path]) -> None:
    (folder,) = logs
    assert sorted(p.name for p in Path(folder).iterdir()) == ["design.toml", "log.toml", "plate0_run0.csv"]
    (log,) = read_log_folders(logs)
    assert log.runs[0].time_s.size == 350


def _region_fit(design: Morphology, logs: list[Path], fit_start: bool = True) -> Identification:
    return identify(
        read_log_folders(logs), design, fit=("stiffness", "damping"), resolution="region", nthread=1,
        max_evaluations=20, fit_start=fit_start,
    )  # fmt: skip


@pytest.fixture(scope="module")
def region_fit(design: Morphology, logs: list[Path]) -> Identification:
    return _region_fit(design, logs)


def _z(ident: Identification, truth: Morphology) -> np.ndarray:
    """(estimate - truth) / SE of every joint's stiffness and damping."""
    by = {e.field: e for e in ident.estimates}
    return np.array(
        [
            (by[f"joints.{attr}[{j}]"].value - getattr(truth.joints, attr)[k]) / by[f"joints.{attr}[{j}]"].se
            for k, j in enumerate(JOINT_NAMES)
            for attr in ("stiffness_Nm_per_rad", "damping_Nms_per_rad")
        ]
    )


def test_the_standard_errors_cover_the_error(
    design: Morphology, truth: Morphology, logs: list[Path], region_fit: Identification
) -> None:
    """The start posture fitted alongside the body: every region's error within 3 SE and the
    residuals white. Replayed from the first logged row as it is (its encoder noise and 0.088 deg
    step), the same fit is biased by many SE and its residuals are correlated in time: what the
    check must catch (measured: |z| up to 15, lag-1 autocorrelation 0.19)."""
    assert np.abs(_z(region_fit, truth)).max() < 3
    assert region_fit.start_offset_rad.shape == (1, len(JOINT_NAMES))
    assert abs(region_fit.residual_autocorrelation[0]) < 0.1
    assert region_fit.reduced_chi2 == pytest.approx(1, abs=0.05)
    from_row = _region_fit(design, logs, fit_start=False)
    assert np.abs(_z(from_row, truth)).max() > 5
    assert from_row.residual_autocorrelation[0] > 0.1
    assert from_row.start_offset_rad.size == 0


def test_a_region_fit_recovers_the_true_body(
    design: Morphology, truth: Morphology, logs: list[Path], region_fit: Identification
) -> None:
    ident = region_fit
    by = {e.field: e for e in ident.estimates}
    for k, j in enumerate(JOINT_NAMES):
        for attr in ("stiffness_Nm_per_rad", "damping_Nms_per_rad"):
            e = by[f"joints.{attr}[{j}]"]
            true = getattr(truth.joints, attr)[k]
            assert e.resolution.startswith("region")
            assert abs(e.value / true - 1) < 0.10, (j, attr, e.value, true)
            assert 0 < e.se < 0.1 * e.value
    assert ident.chi2 < 0.1 * ident.chi2_start
    assert ident.measured.joints.layout == "per_joint"
    # Same logs, same numbers.
    again = _region_fit(design, logs)
    assert [e.value for e in again.estimates] == [e.value for e in ident.estimates]


def test_a_fit_without_the_budget_to_converge_is_refused(design: Morphology, logs: list[Path]) -> None:
    with pytest.raises(FitError, match="did not converge within 1 evaluations"):
        identify(
            read_log_folders(logs),
            design,
            fit=("stiffness",),
            resolution="region",
            nthread=1,
            max_evaluations=1,
        )


def test_too_little_data_names_the_field(design: Morphology, logs: list[Path], tmp_path: Path) -> None:
    # The first 12 rows of the run (17 ms) cannot give a region's stiffness to 0.1 %.
    src = Path(logs[0])
    short = tmp_path / "short"
    short.mkdir()
    for name in ("log.toml", "design.toml"):
        (short / name).write_text((src / name).read_text())
    lines = (src / "plate0_run0.csv").read_text().splitlines()
    (short / "plate0_run0.csv").write_text("\n".join(lines[:13]) + "\n")
    with pytest.raises(FitError, match=r"joints\.stiffness_Nm_per_rad\[.*\]: not determined by these logs"):
        identify(
            read_log_folders([short]), design, fit=("stiffness",), resolution="region", nthread=1, max_se=1e-3
        )


def test_logs_without_joint_angles_are_refused(design: Morphology, logs: list[Path], tmp_path: Path) -> None:
    src = Path(logs[0])
    bad = tmp_path / "forces"
    bad.mkdir()
    (bad / "log.toml").write_text((src / "log.toml").read_text())
    lines = (src / "plate0_run0.csv").read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, h in enumerate(header) if not h.endswith("_deg") or h == "motor_deg"]
    (bad / "run.csv").write_text("\n".join(",".join(r.split(",")[i] for i in keep) for r in lines) + "\n")
    with pytest.raises(SpecError, match="expected the 17 joint angles"):
        identify(read_log_folders([bad]), design, fit=("stiffness",), nthread=1)


def test_the_cli_writes_a_spec_every_command_takes(
    design: Morphology, logs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "design.toml"
    from codesign.serialize import dump_toml

    spec.write_text(dump_toml(dict(design.raw)))
    out = tmp_path / "measured.toml"
    args = ["logs", "identify", str(logs[0]), "--design", str(spec), "--out", str(out), "--fit", "stiffness",
            "--resolution", "region", "--no-force"]  # fmt: skip
    assert main(args) == 0
    measured = load_morphology(out)
    assert measured.name == f"{design.name}_measured"
    assert "joints.stiffness_Nm_per_rad[C2]" in capsys.readouterr().out
    text = out.read_text()
    assert text.startswith("# Identified by codesign logs identify")
    # A bad kind: one line, exit 2, nothing written.
    out2 = tmp_path / "never.toml"
    assert main([*args[:6], str(out2), "--fit", "elasticity"]) == 2
    assert "expected some of stiffness" in capsys.readouterr().err
    assert not out2.exists()


def test_identify_refuses_a_folder_as_output(
    logs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["logs", "identify", str(logs[0]), "--design", str(Path(logs[0]) / "design.toml"), "--out",
                 str(tmp_path)]) == 2  # fmt: skip
    assert "is a folder" in capsys.readouterr().err


def test_the_true_body_is_drawn_per_joint_from_the_parts_bands(design: Morphology) -> None:
    from codesign.app.hardware.commissioning import draw_true_body
    from codesign.parts.mapping import given_motion, map_design

    b = map_design(design, given_motion(design, 0.1), mould_policy="joint")
    a, c = draw_true_body(b, 1), draw_true_body(b, 1)
    assert a.joints == c.joints  # same seed, same body
    ratio = np.array(a.joints.stiffness_Nm_per_rad) / [j.predicted_stiffness for j in b.joints]
    assert np.ptp(ratio) > 0.05  # every pad its own cast
    assert all(math.isfinite(x) and x > 0 for x in a.joints.friction_Nm if x)


def test_a_replay_states_its_memory_before_allocating(monkeypatch: pytest.MonkeyPatch) -> None:
    from codesign.exceptions import ResourceLimitError
    from codesign.sim.replay import replay_memory_bytes
    from codesign.sim.simulate import MEMORY_LIMIT_ENV

    morph = default_morphology()
    built = build(morph)
    n_sample = 10**6  # 24 min of logs at 700 Hz for 4 candidates: about 1.2 GB of channels
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(10**9))
    assert replay_memory_bytes(4, n_sample, 19) > 10**9
    with pytest.raises(
        ResourceLimitError,
        match="the replay of 4 logged trajectories of design 'paper_best' needs about 1.35 GB",
    ):
        replay(morph, [built.models[0]] * 4, np.zeros((4, 1)), np.zeros((4, n_sample)))


def test_the_plate_and_the_servo_are_recovered_from_a_strike(design: Morphology, tmp_path: Path) -> None:
    # The tiny run strikes plate 0: its foam's stiffness and the tendon servo's, both off the
    # sheet (measured: 1954.8 +- 2.7 N/m for 1950, 15996 +- 11 N/m for 16000).
    env, tendon = design.environment, design.tendon
    truth = with_changes(
        design,
        {
            "environment.plate_stiffness_N_per_m": env.plate_stiffness_N_per_m * 1.3,
            "tendon.servo_stiffness_N_per_m": tendon.servo_stiffness_N_per_m * 0.8,
        },
    )
    logs = simulate_protocol(truth, tmp_path, TINY, nthread=1)
    ident = identify(
        read_log_folders(logs),
        design,
        fit=("plate_stiffness", "servo_stiffness"),
        nthread=1,
        max_evaluations=20,
    )
    by = {e.field: e for e in ident.estimates}
    for field, true in (
        ("environment.plate_stiffness_N_per_m", truth.environment.plate_stiffness_N_per_m),
        ("tendon.servo_stiffness_N_per_m", truth.tendon.servo_stiffness_N_per_m),
    ):
        e = by[field]
        assert abs(e.value / true - 1) < 0.02 and abs(e.value - true) < 3 * e.se, (field, e.value, e.se, true)
    assert not ident.not_determined
