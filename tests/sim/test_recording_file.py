"""The recording folder ``codesign simulate --out`` writes (codesign.sim.recording_file)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from codesign.design.changes import with_acquisition
from codesign.design.spec import load_morphology
from codesign.sim.recording_file import RECORDING_FILE, SUMMARY_FILE, read_recording, write_recording
from codesign.sim.simulate import acquire, summarize
from tests.conftest import ROOT


def test_a_recording_reads_back_as_written(tmp_path: Path) -> None:
    morph = with_acquisition(
        load_morphology(ROOT / "morphologies/uniform.toml"), n_periods=2, n_washout=1, n_initial_states=2
    )
    rec = acquire(morph, n_classes=2)
    summary = summarize(rec)
    paths = write_recording(tmp_path / "sim", rec, summary)
    assert [p.name for p in paths] == [RECORDING_FILE, SUMMARY_FILE]
    back = read_recording(tmp_path / "sim")
    np.testing.assert_array_equal(back.data, rec.data)
    np.testing.assert_array_equal(back.time_s, rec.time_s)
    np.testing.assert_array_equal(back.labels, rec.labels)
    np.testing.assert_array_equal(back.initial_qpos_rad, rec.initial_qpos_rad)
    assert back.channels == rec.channels
    assert back.contact_damping_per_s.tolist() == list(morph.environment.contact_damping_per_s[:2])
    assert set(back.diagnostics) == set(rec.diagnostics)
    for name, values in rec.diagnostics.items():
        np.testing.assert_array_equal(back.diagnostics[name], values)
    assert back.summary == json.loads(json.dumps(back.summary)) and back.summary["shape"] == list(
        rec.data.shape
    )
