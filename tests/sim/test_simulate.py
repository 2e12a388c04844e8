from __future__ import annotations

import numpy as np
import pytest

from codesign.design.spec import default_morphology, morphology_from_dict
from codesign.exceptions import SimulationDiverged
from codesign.sim.model import SENSOR_LAYOUT, build
from codesign.sim.simulate import acquire, quantize, summarize


@pytest.fixture(scope="module")
def default_recording():
    return acquire(default_morphology(), n_classes=3, n_initial_states=2, n_periods=7, quantized=False)


def test_shape_time_axis_and_channels(default_recording) -> None:
    rec = default_recording
    assert rec.data.shape == (3, 2, 2, 700, 19)  # 7 periods - 5 washout
    assert rec.time_s[1] == pytest.approx(1 / 700) and len(rec.time_s) == 700
    assert rec.channels[0] == "C2" and rec.channels[-2:] == ("force_tangential", "force_vertical")
    assert rec.labels.shape == (3, 2, 2) and rec.labels[2, 1, 0] == 2


def test_default_design_pecks_once_per_period_with_a_slack_fall(default_recording) -> None:
    rec = default_recording
    s = summarize(rec)
    assert s["contacts_per_period"] == pytest.approx(1.0, abs=0.25)
    contact = rec.diagnostics["contact"] > 0
    slack = rec.diagnostics["tendon_slack"]
    # The beak leaves the plate: most of each period is contact-free.
    assert contact.mean() < 0.3
    # The tendon slacks during the fall: in the 50 ms before each first contact it is slack.
    for c in range(3):
        first = np.argmax(contact[c, 0, 0])
        assert first > 35 and slack[c, 0, 0, first - 35 : first].mean() > 0.9
    assert 0.2 < s["slack_fraction"] < 0.9
    # The beak never passes through the plate (a few mm of soft-contact penetration at most).
    assert s["max_penetration_m"] < 0.005
    tip_z = rec.diagnostics["beak_tip_m"][..., 1]
    assert tip_z.min() > default_morphology().environment.plate_z_m - 0.005


def test_the_true_peak_force_is_kept_per_period_at_physics_step_resolution(default_recording) -> None:
    rec = default_recording
    peak = rec.diagnostics["force_vertical_peak_N"]
    assert peak.shape == (3, 2, 2) and peak.dtype == np.float32  # one per period
    # The samples at f_s see at most the peak over every physics step of their period.
    at_samples = rec.diagnostics["force_vertical_N"].max(axis=3)
    assert np.all(peak >= at_samples) and np.all(peak > 1.0)
    s = summarize(rec)
    assert s["peak_force_exact_per_class"] == peak.max(axis=(1, 2)).astype(float).round(3).tolist()
    assert (
        s["peak_force_exact_at_samples_per_class"]
        == at_samples.max(axis=(1, 2)).astype(float).round(3).tolist()
    )


@pytest.fixture(scope="module")
def striking_recording():
    """The uniform body at the paper's best fixed value (S 0.633, D 0.0935): it strikes the plate
    every period (the default design's ligaments hold its head up: it grazes the plate at 3 N)."""
    proper = morphology_from_dict({"joints": {"stiffness_Nm_per_rad": 0.633, "damping_Nms_per_rad": 0.0935}})
    return acquire(proper, n_classes=3, n_initial_states=1, n_periods=6, quantized=False)


def test_beak_force_points_up_while_pressing_on_the_plate(striking_recording) -> None:
    rec = striking_recording
    contact = rec.diagnostics["contact"] > 0
    fz = rec.data[..., -1]
    assert fz[contact].mean() > 1.0 and np.abs(fz[~contact]).max() < 1e-9


def test_plate_classes_differ_after_impact(striking_recording) -> None:
    fz = striking_recording.data[:, 0, 0, :, -1]
    first = np.argmax(fz[0] > 0.5)
    window = slice(first, first + 70)  # 100 ms after the impact
    assert np.abs(fz[0, window] - fz[2, window]).max() > 1.0
    # ... but the plate's springs, and so its static stiffness, are the same for all classes.
    m = build(default_morphology()).models
    assert (
        len({tuple(mm.jnt_stiffness) for mm in m}) == 1 and len({tuple(mm.pair_solref[0]) for mm in m}) == 1
    )


def test_stiff_and_soft_bodies_behave_differently() -> None:
    soft = morphology_from_dict({"joints": {"stiffness_Nm_per_rad": 0.2, "damping_Nms_per_rad": 0.05}})
    stiff = morphology_from_dict({"joints": {"stiffness_Nm_per_rad": 10.0, "damping_Nms_per_rad": 1.0}})
    a = acquire(soft, n_classes=1, n_initial_states=1, n_periods=2, quantized=False).data
    b = acquire(stiff, n_classes=1, n_initial_states=1, n_periods=2, quantized=False).data
    range_soft = np.ptp(a[..., :17], axis=3).mean()
    range_stiff = np.ptp(b[..., :17], axis=3).mean()
    assert range_soft > 1.5 * range_stiff


def test_chunking_changes_nothing(monkeypatch) -> None:
    import codesign.sim.simulate as sim

    morph = morphology_from_dict({"acquisition": {"n_initial_states": 1, "n_periods": 3, "n_washout": 1}})
    whole = acquire(morph, n_classes=1, quantized=False).data
    monkeypatch.setattr(sim, "_CHUNK_BYTES", 1)  # one period per chunk
    chunked = acquire(morph, n_classes=1, quantized=False).data
    np.testing.assert_array_equal(whole, chunked)


def test_same_seed_same_numbers_other_seed_other_states() -> None:
    morph = morphology_from_dict({"acquisition": {"n_initial_states": 2, "n_periods": 2, "n_washout": 1}})
    a = acquire(morph, n_classes=1).data
    b = acquire(morph, n_classes=1).data
    np.testing.assert_array_equal(a, b)
    other = morphology_from_dict(
        {"acquisition": {"n_initial_states": 2, "n_periods": 2, "n_washout": 1, "seed": 7}}
    )
    assert not np.array_equal(
        acquire(other, n_classes=1).initial_qpos_rad, acquire(morph, n_classes=1).initial_qpos_rad
    )


def test_quantization_is_12_bit_over_the_declared_range() -> None:
    x = np.linspace(-2.0, 2.0, 10001)[:, None]
    q = quantize(x, np.array([-1.0]), np.array([1.0]), 12)
    assert len(np.unique(q)) == 4096
    assert q.min() == -1.0 and q.max() == 1.0
    assert np.abs(q - np.clip(x, -1, 1)).max() <= 1.0 / 4095 + 1e-12
    # The idealized sensors (noise off): 12 bits over the [sensors] ranges.
    ideal = morphology_from_dict({"noise": {"enabled": False}})
    rec = acquire(ideal, n_classes=1, n_initial_states=1, n_periods=2)
    step = np.radians(60.0) / 4095
    codes = (rec.data[..., :17] - np.radians(-30.0)) / step
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-6)


def test_divergence_raises_a_typed_error_naming_design_and_step() -> None:
    bad = morphology_from_dict(
        {
            "name": "unstable",
            "joints": {"stiffness_Nm_per_rad": 1.0e4, "damping_Nms_per_rad": 1e-6},
            "acquisition": {
                "substeps": 1,
                "integrator": "Euler",
                "n_initial_states": 1,
                "n_periods": 2,
                "n_washout": 0,
            },
        }
    )
    with pytest.raises(SimulationDiverged) as info:
        acquire(bad, n_classes=1)
    err = info.value
    assert err.design == "unstable" and err.step >= 0 and err.plate_class == 0
    assert "diverged at step" in str(err)


def test_sensor_layout_matches_the_channels() -> None:
    assert SENSOR_LAYOUT["contact"] == (17, 3)


def test_plate_switching_run_continues_the_neck_across_plate_changes() -> None:
    from codesign.readout import ReadoutSettings
    from codesign.readout.realtime import RealtimeReadout, plate_switching
    from codesign.sim.simulate import acquire_switching

    # Noise off: a switching run draws its disturbances apart from the per-class acquisition.
    morph = morphology_from_dict(
        {
            "environment": {"class_set": "three"},
            "acquisition": {"n_initial_states": 2, "n_periods": 4, "n_washout": 2},
            "noise": {"enabled": False},
        }
    )
    run = acquire_switching(morph, [0, 2, 1], periods_per_class=2)
    assert run.stream.shape == (2, 3 * 2 * 700, 19) and run.labels.shape == (3 * 2 * 700,)
    assert list(run.labels[[0, 1400, 2800]]) == [0, 2, 1]
    # Oracle: until the first change the run is exactly the class-0 acquisition.
    rec = acquire(morph)
    np.testing.assert_array_equal(run.stream[:, :1400], rec.data[0].reshape(2, 1400, 19))
    # ...and after the change it is not the class-0 trajectory any more.
    assert not np.array_equal(run.stream[:, 1400:2800], rec.data[0].reshape(2, 1400, 19))
    readout = RealtimeReadout(window=50, settings=ReadoutSettings(delta_t=10)).fit(rec.data)
    result = plate_switching(readout, run.stream[0], run.labels)
    assert result.inferred.shape == result.actual.shape and 0.0 <= result.accuracy <= 1.0


#: A stiff, damped body (the `high` body of studies/paper/bodies.toml): it forgets its initial
#: state within two periods, so an adaptive washout ends early.
STIFF = {"joints": {"stiffness_Nm_per_rad": 17.5, "damping_Nms_per_rad": 1.5}}


def _washout_run(tolerance: float, noise_seed: int = 0, periods: int = 7):
    acquisition = {
        "n_initial_states": 2,
        "n_periods": periods,
        "n_washout": 5,
        "washout_tolerance": tolerance,
    }
    morph = morphology_from_dict({**STIFF, "acquisition": acquisition, "noise": {"seed": noise_seed}})
    return acquire(morph, n_classes=2)


@pytest.fixture(scope="module")
def washout_runs():
    return {"fixed": _washout_run(0.0), "adaptive": _washout_run(0.1), "other_noise": _washout_run(0.0, 1)}


def test_adaptive_washout_ends_early_on_a_stiff_body_and_records_it(washout_runs) -> None:
    fixed, adaptive = washout_runs["fixed"], washout_runs["adaptive"]
    assert fixed.washout_periods == 5
    assert 2 <= adaptive.washout_periods < 5  # MIN_ADAPTIVE_WASHOUT <= w < n_washout
    assert adaptive.data.shape == fixed.data.shape  # the same kept periods
    np.testing.assert_array_equal(adaptive.data, _washout_run(0.1).data)  # same seed, same numbers


def test_adaptive_washout_keys_the_kept_periods_like_the_fixed_one(washout_runs) -> None:
    # Common random numbers: the kept periods see the disturbances of a full washout, so the
    # adaptive run is far closer to the fixed one than another noise draw of the fixed one is.
    fixed, adaptive, other = (washout_runs[k].data[..., :17] for k in ("fixed", "adaptive", "other_noise"))
    assert np.abs(adaptive - fixed).mean() < 0.5 * np.abs(other - fixed).mean()


def test_a_tolerance_never_met_is_the_fixed_washout_number_for_number(washout_runs) -> None:
    capped = _washout_run(1e-12)
    assert capped.washout_periods == 5
    np.testing.assert_array_equal(capped.data, washout_runs["fixed"].data)


def test_washout_converged_compares_strobes_to_the_trajectory_scale() -> None:
    from codesign.sim.simulate import washout_converged

    t = np.linspace(0, 2 * np.pi, 101)[1:]
    period = np.zeros((1, t.size, 3))
    period[0, :, 1] = np.sin(t)  # angle: swing 2 rad peak to peak
    period[0, :, 2] = np.cos(t)  # speed: scale 1 rad/s
    start = period[:, -1].copy()
    q, v = np.array([1]), np.array([2])
    assert washout_converged(start, period, q, v, 1e-9)
    start[0, 1] += 0.1  # the angle moved by 5 % of its swing between the strobes
    assert washout_converged(start, period, q, v, 0.06) and not washout_converged(start, period, q, v, 0.04)
    start[0, 1] -= 0.1
    start[0, 2] += 0.1  # the speed by 10 % of its scale
    assert washout_converged(start, period, q, v, 0.11) and not washout_converged(start, period, q, v, 0.09)


def test_bad_washout_tolerance_is_one_line() -> None:
    from codesign.exceptions import SpecError

    with pytest.raises(SpecError) as info:
        morphology_from_dict({"acquisition": {"washout_tolerance": 1.5}})
    assert str(info.value) == "<dict>: acquisition.washout_tolerance = 1.5: expected a number in [0.0, 1.0]"
