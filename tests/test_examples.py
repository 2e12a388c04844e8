"""What a user who installs the wheel (not the repository) gets: the shipped examples through
``codesign examples DIR``, the wheel's contents, the ignored build outputs and the dashboard
command of the README."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from codesign.app.cli import main
from codesign.search import load_study
from tests.conftest import ROOT

SHIPPED = sorted(
    p.relative_to(ROOT).as_posix()
    for folder in ("morphologies", "studies")
    for p in (ROOT / folder).rglob("*.toml")
)


def _copied(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_examples_copies_every_shipped_file_and_the_studies_load_from_the_copy(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine"
    assert main(["examples", str(out)]) == 0
    assert _copied(out) == SHIPPED
    assert all((out / rel).read_bytes() == (ROOT / rel).read_bytes() for rel in SHIPPED)
    printed = capsys.readouterr().out.splitlines()
    n_morph = sum(rel.startswith("morphologies/") for rel in SHIPPED)
    assert n_morph == 6  # the five designs and the paper's setting (morphologies/paper_setting.toml)
    assert printed == [
        f"{out / 'morphologies'}: {n_morph} files",
        f"{out / 'studies'}: {len(SHIPPED) - n_morph} files",
    ]
    # Bases are relative to the study file ("../morphologies/uniform.toml"): valid in the copy.
    studies = sorted((out / "studies").rglob("*.toml"))
    assert studies and all(load_study(path).name for path in studies)
    shutil.rmtree(out / "morphologies")
    with pytest.raises(Exception, match="morphologies"):
        load_study(out / "studies/quickstart.toml")  # the copy's own morphologies, not the repo's


def test_examples_refuses_to_overwrite_unless_forced_and_keeps_other_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine"
    assert main(["examples", str(out)]) == 0
    edited = out / "studies/quickstart.toml"
    edited.write_text("# mine\n")
    own = out / "studies/my_study.toml"
    own.write_text("# my own study\n")
    capsys.readouterr()
    assert main(["examples", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"codesign: error: {out}: file = '{out / 'morphologies/cranial_caudal.toml'}': exists "
        f"(and {len(SHIPPED) - 1} more); expected a folder without the shipped examples, or --force "
        "to overwrite them\n"
    )
    assert edited.read_text() == "# mine\n"
    assert main(["examples", str(out), "--force"]) == 0
    assert edited.read_bytes() == (ROOT / "studies/quickstart.toml").read_bytes()
    assert own.read_text() == "# my own study\n"  # a folder is merged into, never replaced
    assert not list(tmp_path.rglob(".codesign-staging-*"))


def test_examples_into_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "f").write_text("")
    assert main(["examples", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("codesign: error: --out: out = ") and err.count("\n") == 1


def test_examples_interrupted_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from codesign.app import examples

    files = examples.example_files()
    last = list(files)[-1]

    class Interrupting:
        name = last.name

        def read_bytes(self) -> bytes:
            raise KeyboardInterrupt

    monkeypatch.setattr(examples, "example_files", lambda: {**files, last: Interrupting()})
    with pytest.raises(KeyboardInterrupt):
        examples.copy_examples(tmp_path / "mine")
    assert list(tmp_path.iterdir()) == []


def test_the_package_list_names_every_package() -> None:
    """``pyproject.toml`` lists the packages by name (the examples are mapped onto the top-level
    folders, which rules out ``packages.find``): a new package must be added there."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = sorted(
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "codesign").rglob("__init__.py")
    )
    listed = config["packages"]
    assert sorted(p for p in listed if not p.startswith("codesign.examples")) == found
    assert config["package-dir"] == {
        "codesign.examples.morphologies": "morphologies",
        "codesign.examples.studies": "studies",
    }


def _ignored(path: str) -> bool:
    result = subprocess.run(
        ["git", "-C", str(ROOT), "check-ignore", "--no-index", "-q", path], capture_output=True
    )
    assert result.returncode in (0, 1), result.stderr
    return result.returncode == 0


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_build_outputs_are_ignored() -> None:
    for path in (
        "build/lib/codesign/__init__.py",
        "dist/codesign-0.1.0-py3-none-any.whl",
        "codesign.egg-info/PKG-INFO",
    ):
        assert _ignored(path), path


def _setuptools_major() -> int:
    """The major version of this environment's setuptools, 0 when it has none."""
    try:
        return int(importlib.metadata.version("setuptools").split(".")[0])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return 0


def test_the_wheel_ships_the_examples_and_its_examples_command_copies_them(tmp_path: Path) -> None:
    """Build a wheel from a copy of the source, install it into a folder of its own and run
    ``codesign examples`` from there, outside any checkout (importlib.resources)."""
    src = tmp_path / "src"
    junk = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build", "dist")
    for name in ("codesign", "morphologies", "studies"):
        shutil.copytree(ROOT / name, src / name, ignore=junk)
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    before = set(os.listdir(src))
    # This environment's setuptools when it is new enough for pyproject.toml (PEP 639 license:
    # setuptools >= 77; a fresh venv's may be older), else pip fetches one for an isolated build.
    no_isolation = ["--no-build-isolation"] if _setuptools_major() >= 77 else []
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "-q", *no_isolation,
         "-w", str(tmp_path / "wheel")],
        cwd=src, capture_output=True, text=True,
    )  # fmt: skip
    assert built.returncode == 0, built.stderr
    made = set(os.listdir(src)) - before
    if shutil.which("git"):
        assert all(_ignored(f"{name}/x") for name in made), made  # build/, *.egg-info
    (wheel,) = (tmp_path / "wheel").glob("codesign-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"codesign/examples/{rel}" for rel in SHIPPED} <= names
    sources = {p.relative_to(ROOT).as_posix() for p in (ROOT / "codesign").rglob("*.py")}
    assert sources <= names  # every module, now that the packages are listed by name
    target = tmp_path / "site"
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target", str(target), str(wheel)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert installed.returncode == 0, installed.stderr
    run = subprocess.run(
        [sys.executable, "-c",
         "import sys, codesign; print(codesign.__file__, file=sys.stderr); "
         "from codesign.app.cli import main; sys.exit(main(['examples', 'copy']))"],
        cwd=tmp_path, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(target)},
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stderr.startswith(str(target))  # the installed wheel, not this checkout
    assert _copied(tmp_path / "copy") == SHIPPED


def test_the_guide_dashboard_command_names_the_artifact_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """optuna-dashboard answers HTTP 400 "Cannot access to the artifacts." without
    ``--artifact-dir``: the user guide's command (docs/guide/studies.md) gives the folder the trials
    write their artifacts to."""
    from codesign.store.storage import artifact_store, default_url

    guide = (ROOT / "docs/guide/studies.md").read_text()
    commands = re.findall(r"optuna-dashboard (sqlite:///\S+) --artifact-dir (\S+)", guide)
    assert commands, "no optuna-dashboard command with --artifact-dir in docs/guide/studies.md"
    monkeypatch.chdir(tmp_path)
    for url, folder in commands:
        assert url == default_url("quickstart")
        assert not Path(folder).exists()
        artifact_store(url)  # makes the folder the trials' artifacts go to
        assert Path(folder).is_dir(), (url, folder)
