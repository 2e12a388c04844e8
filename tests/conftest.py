from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MORPHOLOGIES = sorted((ROOT / "morphologies").glob("*.toml"))

# Study-file pieces for tiny, fast studies: a reduced fidelity and a 2 x 2 (S, D) space.
TINY = """
[fidelity_overrides]
n_initial_states = 3
n_periods = 3
n_washout = 1
n_train = 2
n_combinations = 1
"""
S_AND_D = """
[[parameters]]
name = "stiffness"
path = "joints.stiffness_Nm_per_rad"
low = 0.1
high = 17.5
log = true
levels = 2

[[parameters]]
name = "damping"
path = "joints.damping_Nms_per_rad"
low = 0.02
high = 1.5
log = true
levels = 2
"""


@pytest.fixture
def write_toml(tmp_path: Path):
    """Write a spec file from text and return its path."""

    def write(text: str, name: str = "spec.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
