from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from codesign.app.cli import main
from tests.conftest import ROOT


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", *args], capture_output=True, text=True, cwd=ROOT
    )


def test_simulate_json_and_npz(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sim"
    code = main(
        [
            "simulate",
            str(ROOT / "morphologies/uniform.toml"),
            "--classes",
            "2",
            "--initial-states",
            "2",
            "--periods",
            "3",
            "--washout",
            "2",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("contacts_per_period", "slack_fraction", "peak_force_per_class", "seconds"):
        assert key in summary
    assert len(summary["peak_force_per_class"]) == 2
    with np.load(out / "recording.npz") as z:
        assert z["data"].shape == (2, 2, 1, 700, 19)
        assert list(z["channels"][-2:]) == ["force_tangential", "force_vertical"]
    assert json.loads((out / "summary.json").read_text())["shape"] == [2, 2, 1, 700, 19]


def test_bad_spec_exits_2_with_one_line_and_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[joints]\nstiffness_Nm_per_rad = -1.0\n")
    out = tmp_path / "never"
    result = run_cli("simulate", str(bad), "--out", str(out))
    assert result.returncode == 2
    assert (
        result.stderr
        == f"codesign: error: {bad}: joints.stiffness_Nm_per_rad = -1.0: expected a number > 0\n"
    )
    assert not out.exists()
    result = run_cli("export-mjcf", str(bad), "-o", str(out))
    assert result.returncode == 2 and not out.exists()


def test_too_many_classes_is_a_usage_error(capsys) -> None:
    assert main(["simulate", str(ROOT / "morphologies/uniform.toml"), "--classes", "12"]) == 2
    assert "the spec defines 9 plate classes" in capsys.readouterr().err


def test_export_mjcf_command(tmp_path: Path, capsys) -> None:
    assert main(["export-mjcf", str(ROOT / "morphologies/paper_best.toml"), "-o", str(tmp_path)]) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / "robot.xml"), str(tmp_path / "scene.xml")]
    mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))


def test_every_command_has_help_with_an_example() -> None:
    for cmd in ("simulate", "evaluate", "export-mjcf", "bench"):
        result = run_cli(cmd, "--help")
        assert result.returncode == 0 and "example: codesign " + cmd in result.stdout


def test_bench_alone_lists_every_benchmark_and_each_has_help_with_an_example(capsys) -> None:
    from codesign.app.cli import BENCHMARKS

    assert main(["bench"]) == 0
    listing = capsys.readouterr().out
    assert listing.startswith("usage: codesign bench")
    for benchmark in BENCHMARKS:
        assert f"    {benchmark.name}" in listing
        with pytest.raises(SystemExit) as exc:
            main(["bench", benchmark.name, "--help"])
        assert exc.value.code == 0
        text = capsys.readouterr().out
        assert f"usage: codesign bench {benchmark.name}" in text
        assert f"example: codesign bench {benchmark.name}" in text


def test_bench_takes_no_flags_of_a_benchmark_without_its_subcommand(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--pruning"])
    assert exc.value.code == 2 and "unrecognized arguments: --pruning" in capsys.readouterr().err


def test_export_mjcf_refuses_a_plate_class_the_design_lacks(tmp_path: Path, capsys) -> None:
    argv = ["export-mjcf", str(ROOT / "morphologies/uniform.toml"), "-o", str(tmp_path / "o")]
    assert main([*argv, "--plate-class", "9"]) == 2
    err = capsys.readouterr().err
    assert err == "codesign: error: --plate-class: plate_class = 9: expected 0 ... 8\n"
    assert not (tmp_path / "o").exists()


def test_bench_json_keys(capsys, monkeypatch) -> None:
    import codesign.app.bench as bench

    real = bench.bench_simulation
    monkeypatch.setattr(
        bench, "bench_simulation", lambda m, repeat: real(m, n_classes=1, n_periods=1, repeat=1)
    )
    assert main(["bench", "simulation", "--json", "--repeat", "1"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in (
        "steps_per_second_acquisition",
        "steps_per_second_python_loop",
        "steps_per_second_bare_rollout",
    ):
        assert result[key] > 0


def test_bench_readout_keys_at_quick_fidelity() -> None:
    from codesign.app.bench import bench_readout
    from codesign.design.spec import default_morphology

    result = bench_readout(default_morphology(), "quick")
    for key in ("seconds_simulation", "seconds_readout", "seconds_readout_reference"):
        assert result[key] > 0
    # At quick fidelity one combination holds 9 held-out predictions per interval: a trial near a
    # decision boundary that flips between the two solvers moves that interval by 1/9 (at 8
    # substeps 2 of the 70 intervals do). The curves must agree but for such flips.
    assert 0 <= result["accuracy_difference_vs_reference"] <= 1 / 9 + 1e-9
    assert result["accuracy_difference_mean_vs_reference"] <= 0.01
