"""codesign.sim.strikes on synthetic diagnostics with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from codesign.design.spec import default_morphology
from codesign.sim.simulate import Recording
from codesign.sim.strikes import STRIKE_GAP_S, strikes


def _recording(contact: np.ndarray, tip_z: np.ndarray, peak: np.ndarray) -> Recording:
    morph = default_morphology()
    c, n, p, s = contact.shape
    tip = np.stack([np.zeros_like(tip_z), tip_z], axis=-1)
    return Recording(
        morphology=morph,
        data=np.zeros((c, n, p, s, 1)),
        time_s=np.arange(s) / morph.sensors.sampling_rate_Hz,
        channels=("force_vertical",),
        initial_qpos_rad=np.zeros((n, 17)),
        diagnostics={
            "contact": contact.astype(np.int8),
            "beak_tip_m": tip.astype(np.float32),
            "force_vertical_N": np.zeros(contact.shape, dtype=np.float32),
            "force_vertical_peak_N": peak,
        },
    )


def test_a_strike_s_time_speed_duration_and_depth() -> None:
    morph = default_morphology()
    f_s = morph.sensors.sampling_rate_Hz
    s = morph.samples_per_period
    contact = np.zeros((1, 1, 2, s), dtype=bool)
    surface = morph.environment.plate_z_m + morph.geometry.beak_tip_radius_m
    # Period 0: the tip falls at 0.7 m/s onto the plate at sample 300, stays 21 samples 3 mm deep,
    # bounces off for 10 samples (less than the gap) and touches again for 5: one strike.
    z = np.full((1, 1, 2, s), surface + 0.05)
    z[0, 0, 0, :300] = surface + 0.7 * (300 - np.arange(300)) / f_s
    contact[0, 0, 0, 300:321] = True
    z[0, 0, 0, 300:321] = surface - 0.003
    contact[0, 0, 0, 331:336] = True
    z[0, 0, 0, 331:336] = surface - 0.001
    # Period 1: still in contact at its start (a strike carried over), no new strike.
    contact[0, 0, 1, :20] = True
    contact[0, 0, 0, -5:] = True
    peak = np.array([[[12.5, 3.0]]])
    st = strikes(_recording(contact, z, peak))
    assert st.first_contact_s[0, 0] == pytest.approx([300 / f_s, 0.0])
    assert st.onset_s[0, 0, 0] == pytest.approx(300 / f_s) and np.isnan(st.onset_s[0, 0, 1])
    assert st.contact_s[0, 0, 0] == pytest.approx(36 / f_s)
    assert st.impact_speed_m_s[0, 0, 0] == pytest.approx(0.7, rel=1e-3)
    assert st.indentation_m[0, 0, 0] == pytest.approx(0.003, abs=1e-6)
    assert st.peak_force_N[0, 0].tolist() == [12.5, 3.0]
    assert 10 / f_s < STRIKE_GAP_S  # the bounce above is within one strike


def test_a_period_without_contact_has_no_times() -> None:
    morph = default_morphology()
    s = morph.samples_per_period
    z = np.full((1, 1, 1, s), morph.environment.plate_z_m + 0.1)
    st = strikes(_recording(np.zeros((1, 1, 1, s), dtype=bool), z, np.zeros((1, 1, 1))))
    assert np.isnan(st.first_contact_s).all() and np.isnan(st.onset_s).all() and np.isnan(st.contact_s).all()
    assert st.indentation_m[0, 0, 0] == 0.0


def test_strikes_bench_summary_counts_the_designs_within_the_rating() -> None:
    from codesign.app.strikes_bench import grid_levels, summary

    row = {
        "first_contact_s": [0.3, 0.4],
        "contact_s": [0.02, 0.03],
        "impact_speed_m_s": [0.7, 0.8],
        "indentation_m": [0.004, 0.006],
    }
    rows = [
        {"design": "grid", **row, "peak_force_N": [12.0, 39.0]},
        {"design": "grid", **row, "peak_force_N": [30.0, 41.0]},
        {"design": "grid", "diverged": "NaN in the state"},
        {"design": "flex", **row, "peak_force_N": [5.0, 6.0]},
    ]
    out = summary(rows, period_s=1.0)
    assert out["diverged"] == 1 and out["grid"]["designs"] == 2
    assert out["grid"]["share_at_or_below_rating"] == 0.5 and out["grid"]["peak_force_N_max"] == 41.0
    assert out["grid"]["share_first_contact_after_quarter"] == 1.0
    assert out["bodies"]["flex"]["after_quarter"] and out["bodies"]["flex"]["indentation_mm"] == 6.0
    assert grid_levels(0.1, 17.5, 15)[5] == pytest.approx(0.633, abs=5e-4)  # the paper's S level 5


def test_strikes_bench_refuses_a_bad_change_in_one_line(tmp_path, capsys) -> None:
    from codesign.app.cli import main

    argv = ["--out", str(tmp_path / "o"), "--bodies-only", "--set", "environment.contact_model=spring"]
    assert main(["bench", "strikes", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected one of: foam, paper" in err[0] and not (tmp_path / "o").exists()


def test_plate_sensitivity_scales_every_class_dashpot() -> None:
    from codesign.app.plate_sensitivity import VARIANTS, _variant

    base = default_morphology()
    scaled = _variant(base, VARIANTS["dashpots x 5"])
    assert scaled.environment.class_damping == pytest.approx([5 * b for b in base.environment.class_damping])
    assert scaled.environment.plate_stiffness_N_per_m == base.environment.plate_stiffness_N_per_m
