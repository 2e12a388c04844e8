"""The notebooks without a stored study: their first cell says which command makes one, in
lines and without a traceback, and prints no TqdmWarning (Optuna imports tqdm.auto)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import ROOT


def _first_cell(name: str) -> list:
    """The outputs of the notebook's first code cell, run in notebooks/ like Jupyter does."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    path = ROOT / "notebooks" / f"{name}.ipynb"
    nb = nbformat.read(path, as_version=4)
    nb.cells = [c for c in nb.cells if c.cell_type == "code"][:1]
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", allow_errors=True,
        resources={"metadata": {"path": str(path.parent)}},
    )  # fmt: skip
    client.execute()
    return nb.cells[0].outputs


@pytest.mark.parametrize("name", ["pareto_front", "heatmaps"])
def test_first_cell_without_a_stored_study_says_which_sweep_to_run(
    name: str, tmp_path: Path, monkeypatch
) -> None:
    missing = f"sqlite:///{tmp_path / 'nothing' / 'study.db'}"
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STUDY", str(ROOT / "studies/paper_grid_small.toml"))
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STORAGE", missing)
    outputs = _first_cell(name)
    assert [o.output_type for o in outputs] == ["error"], outputs  # no TqdmWarning stream before it
    (error,) = outputs
    assert error.traceback == [
        f"codesign: error: {ROOT / 'studies/paper_grid_small.toml'}: storage = '{missing}': "
        "no such study database; run codesign optimize or sweep, or pass --storage",
        f"Run `codesign sweep studies/paper_grid_small.toml --storage {missing}` from the repository root first.",
    ]


def test_first_cell_with_a_missing_study_file_says_so(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STUDY", str(tmp_path / "none.toml"))
    monkeypatch.delenv("CODESIGN_NOTEBOOK_STORAGE", raising=False)
    (error,) = _first_cell("heatmaps")
    assert error.traceback == [
        f"codesign: error: {tmp_path / 'none.toml'}: <file> = '{tmp_path / 'none.toml'}': file not found",
        "Point CODESIGN_NOTEBOOK_STUDY at a study TOML.",
    ]
