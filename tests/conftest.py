from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MORPHOLOGIES = sorted((ROOT / "morphologies").glob("*.toml"))


@pytest.fixture
def write_toml(tmp_path: Path):
    """Write a spec file from text and return its path."""

    def write(text: str, name: str = "spec.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
