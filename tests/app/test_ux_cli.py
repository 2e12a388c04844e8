"""Command-line conventions (issue 15): --version, python -m codesign, -v/-q and logging, tables
for a terminal, no silent change to what a user asked for, one rule for study names."""

from __future__ import annotations

import json
import logging
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import codesign
from codesign.app.cli import log_level, main
from codesign.app.tables import cell, fields, table
from tests.conftest import ROOT, S_AND_D, TINY

# The stiffest joint a spec allows (1e4 Nm/rad), explicit Euler: it diverges at once.
STIFF = '[acquisition]\nintegrator = "Euler"\n[joints]\nstiffness_Nm_per_rad = 1.0e4\n'


def test_version_and_python_m_codesign() -> None:
    for argv in (["-m", "codesign", "--version"], ["-m", "codesign.app.cli", "--version"]):
        run = subprocess.run([sys.executable, *argv], capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert (run.returncode, run.stdout, run.stderr) == (0, f"codesign {codesign.__version__}\n", "")
    run = subprocess.run([sys.executable, "-m", "codesign"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2 and "required: COMMAND" in run.stderr  # the CLI itself answers


def test_verbosity_levels() -> None:
    assert [log_level(v) for v in (-1, 0, 1, 2, 3)] == [
        logging.ERROR, logging.WARNING, logging.INFO, logging.DEBUG, logging.DEBUG,
    ]  # fmt: skip


def test_verbose_shows_the_memory_estimate_and_mujoco_warnings(tmp_path: Path, capsys) -> None:
    (tmp_path / "stiff.toml").write_text(STIFF)
    argv = [
        "simulate",
        str(tmp_path / "stiff.toml"),
        "--classes",
        "1",
        "--initial-states",
        "1",
        "--periods",
        "6",
    ]
    assert main(argv) == 1
    quiet_default = capsys.readouterr().err
    assert quiet_default.count("\n") == 1 and "diverged at step" in quiet_default  # unchanged
    assert main(["-v", *argv]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(
        "codesign: INFO: codesign.sim.simulate: the acquisition of design 'stiff': needs about"
    )
    assert any(line.startswith("codesign: WARNING: codesign.sim.mujoco: MuJoCo: Nan, Inf") for line in err)
    assert err[-1] == quiet_default.rstrip("\n")
    assert main(["-q", *argv]) == 1
    assert capsys.readouterr().err == quiet_default  # errors stay
    assert logging.getLogger("codesign").handlers == []  # nothing left behind


@pytest.mark.parametrize(
    "args, message",
    [
        (["--periods", "1"], "--periods: periods = 1: expected more than the spec's 5 washout periods "
         "(acquisition.n_washout; set --washout)"),
        (["--periods", "5"], "--periods: periods = 5: expected more than the spec's 5 washout periods "
         "(acquisition.n_washout; set --washout)"),
        (["--periods", "3", "--washout", "3"], "--periods: periods = 3: expected more than the 3 washout "
         "periods of --washout"),
        (["--washout", "9"], "--washout: washout = 9: expected fewer than the spec's 9 periods "
         "(acquisition.n_periods; set --periods)"),
    ],
)  # fmt: skip
def test_simulate_never_shortens_the_washout(tmp_path: Path, capsys, args: list[str], message: str) -> None:
    out = tmp_path / "sim"
    assert main(["simulate", *args, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"codesign: error: {message}\n"
    assert not out.exists()


def test_simulate_with_a_shorter_washout_keeps_what_was_asked(capsys) -> None:
    argv = [
        "simulate",
        "--classes",
        "1",
        "--initial-states",
        "1",
        "--periods",
        "3",
        "--washout",
        "1",
        "--json",
    ]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["shape"] == [1, 1, 2, 700, 19]


def test_tables() -> None:
    assert cell(None) == cell(float("nan")) == "-" and cell(True) == "yes" and cell(-0.0) == "0"
    assert cell(0.123456) == "0.1235" and cell({"a": 1, "b": [1.5, 2]}) == "a=1, b=1.5, 2"
    assert table(["name", "x"], [["a", 1.0], ["bb", 12.5]]).splitlines() == [
        "name     x", "----  ----", "a        1", "bb    12.5",
    ]  # fmt: skip
    assert fields({"a": 1, "long": "x"}).splitlines() == ["a     1", "long  x"]


def test_simulate_and_build_sheet_print_tables_not_reprs(tmp_path: Path, capsys) -> None:
    assert main(["simulate", "--classes", "1", "--initial-states", "1", "--periods", "6"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^shape +1, 1, 1, 700, 19$", out, re.MULTILINE) and "[" not in out
    assert main(["build-sheet", str(ROOT / "morphologies/paper_best.toml"), "--out", str(tmp_path / "b"),
                 "--mc-samples", "20"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "{" not in out and "'" not in out  # no Python reprs
    lines = out.splitlines()
    # The materials line and the joints' table (which material the mapping picks is physics).
    materials = re.fullmatch(r"materials      caudal=(\w+), cranial=(\w+)", lines[1])
    assert materials
    header = next(i for i, line in enumerate(lines) if line.startswith("joint  region  "))
    assert lines[header + 2].startswith(f"C2     cranial  {materials.group(2)}")
    assert lines[-1] == str(tmp_path / "b" / "as_built.toml")


def _gap(objective: str | None = None):
    import codesign.app.hardware.transfer_gap as tg

    s = {"learning_performance": 0.9, "haptic_memory": 0.8, "lp_x_hm": 0.72, "info_lp_x_hm": 0.5,
         "info_lp": 1.2, "info_hm": 1.1}  # fmt: skip
    samples = np.array([[0.9, 0.8, 0.72, 0.5, 1.2, 1.1], [0.8, 0.7, 0.56, 0.4, 1.0, 1.0]])
    return tg.TransferGap("fixed", "quick", 0, s, s, s, samples, objective=objective)


def test_transfer_gap_prints_a_table(tmp_path: Path, capsys, monkeypatch) -> None:
    import codesign.app.hardware.transfer_gap as tg

    gap = _gap()
    paths = [tmp_path / "transfer_gap.json"]
    monkeypatch.setattr(tg, "map_and_measure", lambda morph, out, **kw: (gap.to_json(), paths))
    assert main(["transfer-gap", str(ROOT / "morphologies/paper_best.toml"), "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["score", "target", "as", "built", "viscous", "gap", "MC", "mean", "(n=2)",
                                "MC", "5", "%", "MC", "95", "%"]  # fmt: skip
    # LP x HM by its name, never as "objective" (the stored attribute's name).
    assert [line.split()[0] for line in lines[2:8]] == list(tg.SCORES)
    assert lines[4].split() == ["lp_x_hm", "0.72", "0.72", "0.72", "0", "0.64", "0.568", "0.712"]
    assert lines[8:] == ["failed samples: 0", "", str(paths[0])]


def test_transfer_gap_of_a_study_marks_its_objective(tmp_path: Path, capsys, monkeypatch) -> None:
    import codesign.app.hardware.transfer_gap as tg

    gap = _gap("info_lp_x_hm")
    assert gap.to_json()["objective"] == "info_lp_x_hm"
    monkeypatch.setattr(tg, "map_and_measure", lambda morph, out, **kw: (gap.to_json(), []))
    assert main(["transfer-gap", str(ROOT / "morphologies/paper_best.toml"), "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "study objective: info_lp_x_hm (info_lp_x_hm)"
    assert lines[6].split() == ["info_lp_x_hm", "(objective)", "0.5", "0.5", "0.5", "0", "0.45", "0.405",
                                "0.495"]  # fmt: skip
    assert tg.objective_scores("pareto") == ("learning_performance", "haptic_memory")
    assert tg.objective_scores("info_pareto") == ("info_lp", "info_hm")
    assert tg.objective_scores("lp_x_hm") == ("lp_x_hm",) and tg.objective_scores(None) == ()
    assert tg.gap_plot_data(gap).objective == ("info_lp_x_hm",)


def test_a_study_name_means_the_same_to_every_command(tmp_path: Path, monkeypatch, capsys) -> None:
    """From a folder holding runs/<name>/study.db: plot, discrimination and build-sheet --study all
    take the name (the issue: build-sheet said "no studies/<name>.toml")."""
    src = tmp_path / "elsewhere"
    src.mkdir()
    study = src / "tiny.toml"
    base = (ROOT / "morphologies/uniform.toml").as_posix()
    study.write_text(f'name = "tiny"\nbase = "{base}"\nsampler = {{ name = "grid" }}\n{TINY}{S_AND_D}')
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["-q", "sweep", str(study)]) == 0  # default storage runs/tiny/study.db
    captured = capsys.readouterr()
    assert captured.err == ""  # -q: no progress lines
    assert captured.out.splitlines()[:3] == [
        "study      tiny",
        "objective  lp_x_hm (maximized)",
        "trials     complete=4",
    ]
    assert "best: trial " in captured.out
    # The study's objective first under its name, then the other scores, each with its SE column.
    best = captured.out.split("best: trial ", 1)[1].splitlines()
    names = [line.split()[0] for line in best[3:]]
    assert names == ["stiffness", "damping", "lp_x_hm", "learning_performance", "haptic_memory",
                     "info_lp_x_hm", "esp_index", "silhouette_max"]  # fmt: skip
    assert best[5].split()[:2] == ["lp_x_hm", "(objective)"] and "objective" not in names[3:]
    assert main(["plot", "tiny", "--out", "plots"]) == 0
    assert main(["discrimination", "tiny"]) == 0
    assert capsys.readouterr().out.splitlines()[-2].startswith("lp_x_hm ")
    assert main(["build-sheet", "--study", "tiny", "--out", "sheet", "--mc-samples", "10"]) == 0
    assert (work / "sheet" / "as_built.toml").is_file()
    capsys.readouterr()
    # The study file moved under studies/ with another file name: found by its study name.
    (work / "studies" / "sub").mkdir(parents=True)
    study.rename(work / "studies" / "sub" / "other.toml")
    assert main(["build-sheet", "--study", "tiny", "--trial", "0", "--out", "sheet2", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 17
    # No study file anywhere: the name still reads the stored study; building needs the file.
    (work / "studies" / "sub" / "other.toml").unlink()
    assert main(["discrimination", "tiny", "--json"]) == 0
    capsys.readouterr()
    assert main(["build-sheet", "--study", "tiny", "--out", "sheet3"]) == 2
    assert capsys.readouterr().err == (
        "codesign: error: tiny: --study = 'tiny': a trial's design is rebuilt from its study file: give the "
        "study TOML (none named 'tiny' under studies/, and the stored study records none that exists)\n"
    )
