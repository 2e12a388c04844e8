"""Files a user names and files codesign writes: unreadable inputs are one line and exit 2, an
output folder that cannot be one is refused before any work, writers stage their files and a
crash (an error, Ctrl-C, kill -9) leaves no half-written file and no debris after the next run,
and a diverging design is one line with no MuJoCo log in the working folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from codesign.app.cli import main
from codesign.app.staging import PREFIX, staged, stale_staging
from codesign.design.spec import load_morphology, read_toml
from codesign.exceptions import SpecError
from tests.conftest import ROOT, S_AND_D, TINY

UNIFORM = ROOT / "morphologies/uniform.toml"


def environment() -> dict[str, str]:
    """This checkout's ``codesign`` for a subprocess started in another folder."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], code: int = 2) -> str:
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("codesign: error: "), err
    return err.strip()


# --- files read -------------------------------------------------------------------------------


def test_binary_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "binary.toml"
    path.write_bytes(b"name = 'x'\n\xff\xfe\x00garbage")
    with pytest.raises(SpecError, match="not UTF-8 text; expected a UTF-8 TOML file"):
        read_toml(path)
    assert one_line_error(capsys, ["simulate", str(path)]) == (
        f"codesign: error: {path}: <file> = 'byte 0xff at offset 11': not UTF-8 text; "
        "expected a UTF-8 TOML file"
    )
    assert one_line_error(capsys, ["optimize", str(path)]).endswith("expected a UTF-8 TOML file")


def test_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "spec.toml"
    folder.mkdir()
    assert one_line_error(capsys, ["export-mjcf", str(folder), "--out", str(tmp_path / "o")]) == (
        f"codesign: error: {folder}: <file> = '{folder}': is a folder; expected a TOML file"
    )
    assert one_line_error(capsys, ["optimize", str(folder)]).endswith("is a folder; expected a TOML file")
    assert not (tmp_path / "o").exists()


def test_study_whose_base_is_not_text_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "base.toml").write_bytes(b"\x80\x81")
    study = tmp_path / "s.toml"
    study.write_text('name = "s"\nbase = "base.toml"\n')
    message = one_line_error(capsys, ["optimize", str(study)])
    assert "base.toml" in message and message.endswith("not UTF-8 text; expected a UTF-8 TOML file")
    assert not (tmp_path / "runs").exists()


def test_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + UNIFORM.read_bytes())
    assert load_morphology(path).raw == load_morphology(UNIFORM).raw
    study = tmp_path / "s.toml"
    body = f'name = "s"\nbase = "{UNIFORM.as_posix()}"\n' + S_AND_D
    study.write_bytes(b"\xef\xbb\xbf" + body.encode())
    from codesign.search.study import load_study

    assert load_study(study).name == "s"


def test_a_springs_catalogue_that_is_not_text_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    binary = tmp_path / "springs.csv"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    err = one_line_error(
        capsys, ["build-sheet", str(UNIFORM), "--springs", str(binary), "--out", str(tmp_path / "o")]
    )
    assert "not UTF-8 text; expected a UTF-8 CSV file" in err
    err = one_line_error(
        capsys, ["build-sheet", str(UNIFORM), "--springs", str(tmp_path), "--out", str(tmp_path / "o")]
    )
    assert "is a folder; expected a CSV file" in err
    assert not (tmp_path / "o").exists()


def test_a_full_disk_is_one_line_and_leaves_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    import codesign.sim.model

    def full(morph: object, folder: Path, plate_class: int = 0) -> list[Path]:
        (Path(folder) / "robot.xml").write_text("<mujoco")  # half written, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(Path(folder) / "scene.xml"))

    monkeypatch.setattr(codesign.sim.model, "export_mjcf", full)
    out = tmp_path / "mjcf"
    err = one_line_error(capsys, ["export-mjcf", str(UNIFORM), "--out", str(out)], code=1)
    assert err.startswith("codesign: error: No space left on device: ") and err.endswith("scene.xml")
    assert not out.exists() or not any(out.iterdir())
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(PREFIX)]


def test_a_failing_database_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sqlalchemy.exc

    import codesign.search

    def full(*args: object, **kwargs: object) -> None:
        orig = Exception("database or disk is full")
        raise sqlalchemy.exc.OperationalError("INSERT INTO trials VALUES (?)", ("secret",), orig)

    monkeypatch.setattr(codesign.search, "optimize", full)
    study = tmp_path / "s.toml"
    study.write_text(f'name = "s"\nbase = "{UNIFORM.as_posix()}"\n' + S_AND_D)
    err = one_line_error(
        capsys, ["optimize", str(study), "--storage", f"sqlite:///{tmp_path / 's.db'}"], code=1
    )
    assert err == "codesign: error: the storage failed: database or disk is full"


def test_a_bad_thread_count_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CODESIGN_NTHREAD", "lots")
    err = one_line_error(
        capsys, ["simulate", str(UNIFORM), "--classes", "1", "--initial-states", "1", "--periods", "6"]
    )
    assert "CODESIGN_NTHREAD = 'lots': expected a whole number of threads >= 1" in err


# --- output folders ---------------------------------------------------------------------------

#: Every command that writes a folder, with what it needs before its output option.
WRITERS = [
    ["simulate", str(UNIFORM), "--out"],
    ["evaluate", str(UNIFORM), "--plots"],
    ["plot", "nosuchstudy", "--out"],
    ["export-mjcf", str(UNIFORM), "--out"],
    ["report", "nosuchstudy", "--out"],
    ["build-sheet", str(UNIFORM), "--out"],
    ["transfer-gap", str(UNIFORM), "--out"],
]


@pytest.mark.parametrize("argv", WRITERS, ids=lambda a: a[0])
def test_output_folder_that_is_a_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    file = tmp_path / "taken"
    file.write_text("mine\n")
    option = argv[-1]
    assert one_line_error(capsys, [*argv, str(file)]) == (
        f"codesign: error: {option}: {option[2:]} = '{file}': is a file; expected a folder (made if missing)"
    )
    assert one_line_error(capsys, [*argv, str(file / "sub")]) == (
        f"codesign: error: {option}: {option[2:]} = '{file / 'sub'}': {file} is a file; "
        "expected a folder (made if missing)"
    )
    assert file.read_text() == "mine\n"


# --- staging ----------------------------------------------------------------------------------


def debris(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith((PREFIX, ".tmp", ".report")))


def test_staged_moves_files_in_and_replaces_old_ones(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old")
    (out / "keep.txt").write_text("other")
    with staged(out) as stage:
        assert stage.parent == tmp_path and stage.name.startswith(PREFIX)
        (stage / "a.txt").write_text("new")
        (stage / "figures").mkdir()
        (stage / "figures" / "f.png").write_bytes(b"png")
        assert (out / "a.txt").read_text() == "old"  # nothing lands before the block ends
    assert (out / "a.txt").read_text() == "new" and (out / "keep.txt").read_text() == "other"
    assert (out / "figures" / "f.png").read_bytes() == b"png"
    assert debris(tmp_path) == [] and debris(out) == []


def test_staged_leaves_nothing_when_the_writer_fails(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), staged(out) as stage:
        (stage / "half.npz").write_bytes(b"\0" * 10)
        raise RuntimeError("crash mid-way")
    assert not out.exists() and debris(tmp_path) == []
    out.mkdir()
    (out / "a.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt), staged(out) as stage:
        (stage / "a.txt").write_text("ne")
        raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "old" and debris(tmp_path) == []


WRITER = """
import sys, time
from pathlib import Path
from codesign.app.staging import staged
with staged(Path(sys.argv[1])) as stage:
    with open(stage / "recording.npz", "wb") as f:
        f.write(b"\\0" * 4096)
        f.flush()
        print("writing", flush=True)
        time.sleep(60)
"""


def test_kill_9_while_writing_leaves_no_file_and_the_next_run_cleans_up(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(out)], env=environment(), stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "writing\n"
        # A live writer's staging is not stale: another writer beside it leaves it alone.
        assert stale_staging(tmp_path) == []
        with staged(tmp_path / "other") as stage:
            (stage / "x").write_text("x")
        assert debris(tmp_path) != []
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
    # What the kill leaves: one hidden staging folder, no file under its final name.
    assert not out.exists()
    (left,) = stale_staging(tmp_path)
    assert left.name.startswith(PREFIX) and (left / "recording.npz").stat().st_size == 4096
    # The next writer beside it removes it.
    assert main(["export-mjcf", str(UNIFORM), "--out", str(out)]) == 0
    assert debris(tmp_path) == [] and sorted(p.name for p in out.iterdir()) == ["robot.xml", "scene.xml"]


@pytest.mark.slow
def test_simulate_killed_while_writing_never_leaves_a_truncated_recording(tmp_path: Path) -> None:
    # A real command killed at random moments while it writes: the final names only ever hold
    # whole files, and the next run leaves no staging behind.
    out = tmp_path / "sim"
    argv = [sys.executable, "-m", "codesign.app.cli", "simulate", str(UNIFORM), "--classes", "2"]
    argv += ["--initial-states", "2", "--periods", "3", "--washout", "2", "--out", str(out)]
    for delay in (2.0, 2.5, 3.0):
        proc = subprocess.Popen(argv, cwd=tmp_path, env=environment(), stdout=subprocess.DEVNULL)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        if out.exists():
            import numpy as np

            with np.load(out / "recording.npz") as z:
                assert z["data"].shape == (2, 2, 1, 700, 19)
    subprocess.run(argv, cwd=tmp_path, env=environment(), check=True, capture_output=True)
    assert debris(tmp_path) == [] and sorted(p.name for p in out.iterdir()) == [
        "recording.npz",
        "summary.json",
    ]


# --- divergence -------------------------------------------------------------------------------


def test_diverging_design_is_one_line_and_no_mujoco_log(tmp_path: Path) -> None:
    (tmp_path / "unstable.toml").write_text('[acquisition]\nintegrator = "Euler"\n')
    study = tmp_path / "div.toml"
    study.write_text(
        'name = "div"\nbase = "unstable.toml"\nn_trials = 2\n'
        + TINY
        + textwrap.dedent(
            """
            [sampler]
            name = "grid"
            [[parameters]]
            path = "joints.stiffness_Nm_per_rad"
            values = [1.0e4, 0.633]
            low = 0.1
            high = 1.0e4
            """
        )
    )
    run = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "optimize", str(study)],
        cwd=tmp_path,
        env=environment(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stderr.splitlines()
    assert len(lines) == 2, run.stderr  # one per trial
    (failed,) = [line for line in lines if "failed:" in line]
    assert "trial 1 failed: design 'unstable' diverged at step 3 (plate class 0, initial state 0)" in failed
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    # The same design simulated alone: one line, exit status 1, no log either.
    (tmp_path / "stiff.toml").write_text(
        '[acquisition]\nintegrator = "Euler"\n[joints]\nstiffness_Nm_per_rad = 1.0e4\n'
    )
    run = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "simulate", "stiff.toml", "--classes", "1"],
        cwd=tmp_path,
        env=environment(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 1
    assert run.stderr.count("\n") == 1 and "diverged at step" in run.stderr, run.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
