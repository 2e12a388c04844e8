"""The sensing and disturbance model (codesign.sim.noise) and its place in the acquisition."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codesign.design.spec import deep_merge, morphology_from_dict
from codesign.exceptions import SpecError
from codesign.sim import noise
from codesign.sim.model import build
from codesign.sim.simulate import acquire, control_signal, initial_states, raw_channels, simulate_reference

DATA = Path(__file__).parent / "data"
SMALL = {
    "environment": {"class_set": "three"},
    # 8 substeps: the step these tests of the sensor's filter and output clock were written at.
    "acquisition": {"n_initial_states": 2, "n_periods": 3, "n_washout": 2, "substeps": 8},
}


def _morph(extra: dict | None = None, **noise_fields: object):
    return morphology_from_dict(deep_merge(deep_merge(SMALL, extra or {}), {"noise": noise_fields}))


def test_noise_off_reproduces_the_idealized_acquisition_bit_for_bit() -> None:
    # Oracle: the 12-bit codes of this recording, written by the acquisition as it was before
    # the noise model existed (commit 78e5e8b). It pins the physics it was recorded at: 4
    # substeps, the paper's contact and the 10 g / 30 g neck of that time (issue 24 made the foam
    # plate and the as-built masses the defaults).
    then = {
        "acquisition": {"substeps": 4},
        "environment": {"contact_model": "paper"},
        "geometry": {"link_mass_kg": 0.01, "head_mass_kg": 0.03},
    }
    rec = acquire(_morph(then, enabled=False))
    lo = np.array([np.radians(-30.0)] * 17 + [-50.0, -10.0])
    hi = np.array([np.radians(30.0)] * 17 + [50.0, 150.0])
    codes = np.rint((rec.data - lo) / ((hi - lo) / 4095)).astype(np.int16)
    np.testing.assert_array_equal(codes, np.load(DATA / "idealized_codes.npz")["codes"])


def test_noise_is_on_by_default_with_the_robots_sensors() -> None:
    m = morphology_from_dict({})
    assert m.noise.enabled
    values = m.noise.kind_values
    assert values["joint_resolution_deg"] == pytest.approx(360 / 4096)
    assert values["force_noise_rms_N"] == (0.04, 0.06) and values["force_range_N"] == (-40.0, 40.0)
    rec = acquire(_morph())
    # Joint angles sit on the AS5600's 0.088 deg grid, forces on the 0.01 N grid, within +-40 N.
    codes = np.degrees(rec.data[..., :17]) / (360 / 4096)
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-6)
    f_codes = (rec.data[..., 17:] + 40.0) / 0.01
    np.testing.assert_allclose(f_codes, np.rint(f_codes), atol=1e-6)
    assert np.abs(rec.data[..., 17:]).max() <= 40.0


def test_same_seed_same_numbers_other_seed_other_draws() -> None:
    a = acquire(_morph()).data
    np.testing.assert_array_equal(a, acquire(_morph()).data)
    assert not np.array_equal(a, acquire(_morph(seed=1)).data)


def test_draws_are_common_random_numbers_independent_of_the_design_and_the_batch() -> None:
    soft = _morph({"joints": {"stiffness_Nm_per_rad": 0.2, "damping_Nms_per_rad": 0.05}})
    stiff = _morph({"joints": {"stiffness_Nm_per_rad": 10.0, "damping_Nms_per_rad": 1.0}})
    zeros = np.zeros((2, 3, 700, 19))
    # The sensor noise a trajectory gets depends on (seed, class, state, period) only.
    np.testing.assert_array_equal(
        noise.sense(soft, zeros, [0, 2], [1, 0], 2), noise.sense(stiff, zeros, [0, 2], [1, 0], 2)
    )
    np.testing.assert_array_equal(
        noise.sense(soft, zeros, [0, 2], [1, 0], 2)[1], noise.sense(soft, zeros[:1], [2], [0], 2)[0]
    )
    # Later periods of the same trajectory: the same draws, shifted (first_period keys them).
    np.testing.assert_array_equal(
        noise.sense(soft, zeros, [0], [1], 2)[0, 1:], noise.sense(soft, zeros[:, :2], [0], [1], 3)[0]
    )
    k1 = noise.motor_knots(soft.noise, [0, 1], [0, 0], 4)
    k2 = noise.motor_knots(stiff.noise, [1], [0], 9)
    np.testing.assert_array_equal(k1.amplitude[1], k2.amplitude[0, :5])
    # In the acquisition: fewer classes give the same data for the classes kept.
    full = acquire(soft).data
    np.testing.assert_array_equal(full[:2], acquire(soft, n_classes=2).data)


def test_sensor_model_quantizes_saturates_and_adds_the_stated_noise() -> None:
    m = _morph(joint_noise_rms_deg=0.0, force_noise_rms_N=[0.0, 0.0])
    x = np.zeros((1, 1, 700, 19))
    x[..., :17] = np.radians(np.linspace(-200, 200, 700))[:, None]
    x[..., 17:] = np.linspace(-60, 60, 700)[:, None]
    out = noise.sense(m, x, [0], [0], 0)
    step = np.radians(360 / 4096)
    np.testing.assert_allclose(
        out[..., :17], np.clip(np.rint(x[..., :17] / step) * step, -np.pi, np.pi), atol=1e-12
    )
    assert out[..., 17:].min() == -40.0 and out[..., 17:].max() == 40.0
    # With noise, for values spread over many steps: the error's RMS is sqrt(rms^2 + step^2 / 12)
    # (white noise, then rounding).
    big = np.random.default_rng(0).uniform(-0.3, 0.3, (4, 8, 700, 19))
    err = noise.sense(_morph(), big, [0, 1, 2, 0], [0, 0, 0, 1], 0) - big
    j_expected = np.sqrt(np.radians(0.021) ** 2 + step**2 / 12)
    assert err[..., :17].std() == pytest.approx(j_expected, rel=0.05)
    assert err[..., 18].std() == pytest.approx(np.sqrt(0.06**2 + 0.01**2 / 12), rel=0.05)
    assert err[..., 17].std() == pytest.approx(np.sqrt(0.04**2 + 0.01**2 / 12), rel=0.05)


def test_bias_drift_is_a_random_walk_continuous_across_periods() -> None:
    m = _morph(joint_noise_rms_deg=0.0, joint_bias_drift_deg_per_sqrt_s=1.0, joint_resolution_deg=1e-4)
    out = noise.sense(m, np.zeros((3, 8, 700, 19)), [0, 1, 2], [0, 0, 0], 0)
    walk = np.degrees(out[..., 0].reshape(3, -1))
    # Var of a random walk after t seconds: rate^2 t (8 s here), over 3 walks x 17 joints.
    end = np.degrees(out[..., -1, :17].reshape(3, 8, 17)[:, -1])
    assert 2.0 < end.var() * 1.0 < 16.0
    assert np.abs(np.diff(walk, axis=1)).max() < 0.3  # no jump at the period boundaries


def test_motor_jitter_is_continuous_and_exact_when_off() -> None:
    m = _morph(motor_amplitude_rms=0.05, motor_timing_rms_s=0.01, motor_drift_rms_m=0.001)
    knots = noise.motor_knots(m.noise, [0, 1], [0, 0], 3)
    t = np.arange(3 * 2800) / 2800.0
    u = noise.control_sequence(m, knots, t)
    assert u.shape == (2, t.size)
    assert np.abs(np.diff(u, axis=1)).max() < 1e-4  # continuous: no jump at a boundary
    exact = control_signal(m, t)
    assert 1e-4 < np.abs(u - exact).max() < 0.01
    # At each boundary the command is eq. ``input`` with that boundary's amplitude, delay and drift.
    a, tau, d = knots.amplitude[0, 1], knots.timing_s[0, 1], knots.drift_m[0, 1]
    scale = np.radians(m.input.amplitude_deg) * m.tendon.pulley_radius_m
    assert u[0, 2800] == pytest.approx(a * scale * np.cos(2 * np.pi * (1.0 - tau)) + m.input.drift_m + d)
    off = _morph(enabled=False)
    np.testing.assert_array_equal(noise.control_sequence(off, knots, t)[0], control_signal(off, t))


@pytest.mark.parametrize(
    "disturbances",
    [{}, {"motor_amplitude_rms": 0.05}, {"motor_amplitude_rms": 0.05, "plate_height_rms_m": 0.003}],
    ids=["default", "motor", "motor_and_plate"],
)
def test_rollout_path_equals_the_plain_mj_step_loop(disturbances: dict) -> None:
    # The reference applies the disturbances of trajectory (class c, initial state n) itself.
    morph = _morph({"acquisition": {"n_periods": 2, "n_washout": 0}}, **disturbances)
    built = build(morph)
    rec = acquire(morph, n_classes=2, quantized=False, built=built)
    states, _ = initial_states(built)
    steps = 2 * 700 * morph.acquisition.substeps
    for c, n in ((0, 1), (1, 0)):
        ref = simulate_reference(built, c, states[n], steps, n)[:: morph.acquisition.substeps]
        np.testing.assert_allclose(
            rec.data[c, n].reshape(-1, 19), raw_channels(morph, ref), rtol=0, atol=1e-10
        )


def test_a_moving_plate_moves_the_strike() -> None:
    still = acquire(_morph(), n_classes=1, quantized=False)
    m = _morph(plate_height_rms_m=0.005)
    moving = acquire(m, n_classes=1, quantized=False)
    offset = noise.plate_offsets_m(m.noise, [0], [0], 3)[0, 2]  # the kept period (2 washout)

    def tip_z_at_contact(r):
        k = (r.diagnostics["contact"][0, 0, 0] > 0).argmax()
        return r.diagnostics["beak_tip_m"][0, 0, 0, k, 1]

    assert abs(offset) > 1e-3
    assert tip_z_at_contact(moving) - tip_z_at_contact(still) == pytest.approx(offset, abs=0.5e-3)
    assert build(_morph(plate_height_rms_m=0.005)).models[0].nmocap == 1
    assert build(_morph()).models[0].nmocap == 0


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"joint_noise_rms_deg": -1.0}, "noise.joint_noise_rms_deg = -1.0: expected a number >= 0"),
        (
            {"force_noise_rms_N": [0.04]},
            "noise.force_noise_rms_N = [0.04]: expected 2 numbers >= 0 [N] (tangential, vertical)",
        ),
        ({"force_range_N": [1.0, 40.0]}, "noise.force_range_N = [1.0, 40.0]: expected min < 0 < max"),
        (
            {"joint_resolution_deg": 1e-9},
            "noise.joint_resolution_deg = 1e-09: expected at most 16777216 steps over the range",
        ),
        (
            {"motor_timing_rms_s": 0.5},
            "noise.motor_timing_rms_s = 0.5: expected at most a tenth of the period (0.1 s)",
        ),
        ({"bogus": 1}, "noise.bogus = 1: unknown key; allowed:"),
    ],
)
def test_bad_noise_values_are_one_line_errors(fields: dict, message: str) -> None:
    with pytest.raises(SpecError) as info:
        morphology_from_dict({"noise": fields}, "spec.toml")
    text = str(info.value)
    assert "\n" not in text and text.startswith("spec.toml: ") and message in text


# --------------------------------------------------------------------------- the force sensor


def _pulse(width: int, at: int, peak: float = 1.0, n: int = 1400, nbatch: int = 1) -> np.ndarray:
    """A half-sine force pulse on the vertical component, ``width`` physics steps long from
    step ``at``, (nbatch, n, 2) [N]."""
    t = np.arange(n) - at
    f = np.where((t >= 0) & (t < width), peak * np.sin(np.pi * (t + 0.5) / width), 0.0)
    x = np.zeros((nbatch, n, 2))
    x[:, :, 1] = f
    return x


def _recorded_peaks(sensor: noise.ForceSensor | None, width: int, substeps: int = 8) -> np.ndarray:
    """The recorded peak of one pulse at every phase relative to the samples at f_s and to the
    sensor's output words: 280 steps is the least common multiple of the 8 steps per sample and
    the 35 / 8 steps per word (5600 Hz physics, 1280 Hz words). ``sensor`` None: the old plain
    sampling of the exact force at every ``substeps``-th step."""
    peaks = []
    for phase in range(280):
        x = _pulse(width, 300 + phase)
        if sensor is None:
            peaks.append(x[0, ::substeps, 1].max())
        else:
            peaks.append(noise.sense_force(sensor, x, 0, sensor.start(1))[0][0, :, 1].max())
    return np.array(peaks)


def test_force_sensor_defaults_are_the_mms101_s_with_a_stated_filter() -> None:
    nz = morphology_from_dict({}).noise.kind_values
    assert nz["force_output_rate_Hz"] == 1280.0  # a new word every 781 us
    # sinc3 at 1280 Hz: 0.262 x 1280
    assert (nz["force_bandwidth_Hz"], nz["force_filter_order"]) == (335.0, 2)
    assert nz["force_front_end_range_N"] == (-200.0, 200.0)  # the capacity; the rating is force_range_N
    sensor = noise.force_sensor(morphology_from_dict({}))
    assert sensor is not None and sensor.steps_per_output == pytest.approx(2800 / 1280)  # 4 substeps
    assert sensor.sos is not None and sensor.sos.shape == (1, 6)  # order 2: one section
    # A cutoff the physics steps cannot resolve (at or above their Nyquist rate) leaves the filter out.
    coarse = noise.force_sensor(morphology_from_dict({"noise": {"force_bandwidth_Hz": 1400.0}}))
    assert coarse is not None and coarse.sos is None


def test_force_filter_is_a_butterworth_3_dB_down_at_its_cutoff() -> None:
    from scipy import signal

    for order, cutoff in ((2, 335.0), (4, 200.0), (1, 500.0)):
        sensor = noise.force_sensor(_morph(force_filter_order=order, force_bandwidth_Hz=cutoff))
        assert sensor is not None and sensor.sos is not None
        _, h = signal.sosfreqz(sensor.sos, worN=[0.0, cutoff, 2 * cutoff], fs=5600.0)
        gain_dB = 20 * np.log10(np.abs(h))
        assert gain_dB[0] == pytest.approx(0.0, abs=1e-9)  # a static force passes unchanged
        assert gain_dB[1] == pytest.approx(-3.0103, abs=1e-3)
        # An octave above: at least the analog Butterworth's -10 log10(1 + 2^(2n)) dB (the bilinear
        # transform, matched at the cutoff, only steepens it below the physics Nyquist rate).
        assert gain_dB[2] <= -10 * np.log10(1 + 4.0**order)
    # Through the sensor's path: a sine at the cutoff, read at every step (a word per step), comes
    # out at 1 / sqrt(2) of its amplitude once the filter has settled; both components alike.
    sensor = noise.force_sensor(_morph())
    assert sensor is not None
    every_step = sensor._replace(steps_per_output=1.0, substeps=1)
    t = np.arange(5600) / 5600.0
    x = np.broadcast_to(np.sin(2 * np.pi * 335.0 * t)[None, :, None], (1, 5600, 2)).copy()
    y = noise.sense_force(every_step, x, 0, every_step.start(1))[0][0, 2800:]
    basis = np.stack([np.sin(2 * np.pi * 335.0 * t[2800:]), np.cos(2 * np.pi * 335.0 * t[2800:])], axis=1)
    for k in range(2):
        coef = np.linalg.lstsq(basis, y[:, k], rcond=None)[0]
        assert np.hypot(*coef) == pytest.approx(1 / np.sqrt(2), rel=1e-3)


def test_a_short_pulse_is_recorded_alike_at_every_phase_through_a_sensor_s_bandwidth() -> None:
    # The old recording, the exact force at every 8th step: a 1 ms spike (6 steps) is caught at
    # its full height at one phase and missed entirely at another.
    plain = _recorded_peaks(None, 6)
    assert plain.max() > 0.95 and plain.min() == 0.0
    # Through a sensor whose bandwidth lies well below f_s / 2 = 350 Hz, the recorded peak
    # hardly depends on where the samples and the sensor's words fall in the spike.
    slow = noise.force_sensor(_morph(force_bandwidth_Hz=100.0, force_filter_order=4))
    peaks = _recorded_peaks(slow, 6)
    assert peaks.min() > 0.15 and peaks.max() / peaks.min() < 1.1
    # The MMS101 as assumed (335 Hz, order 2, a word every 781 us) is about as wide as f_s / 2:
    # a 700 Hz reading of it aliases a 1 ms spike, as the robot's would. The spike is never
    # missed, but the recorded peak still spans a factor of about 3 (measured 0.18 ... 0.58).
    mms101 = noise.force_sensor(_morph())
    peaks = _recorded_peaks(mms101, 6)
    assert 0.15 < peaks.min() and peaks.max() < 0.65 and 2.5 < peaks.max() / peaks.min() < 4.0
    # A 7 ms strike (39 steps, the contact's duration) is recorded within 7 % at every phase.
    peaks = _recorded_peaks(mms101, 39)
    assert peaks.max() / peaks.min() < 1.07 and peaks.max() == pytest.approx(1.0, abs=0.01)


def test_force_sensor_in_chunks_gives_the_numbers_of_one_piece() -> None:
    sensor = noise.force_sensor(_morph())
    assert sensor is not None
    force = np.random.default_rng(3).normal(0.0, 50.0, (3, 11200, 2))  # 2 s of 3 trajectories
    whole, end = noise.sense_force(sensor, force, 0, sensor.start(3))
    # Chunk edges at whole samples (multiples of 8 steps) that split the sensor's words.
    parts, state = [], sensor.start(3)
    for a, b in ((0, 1600), (1600, 1608), (1608, 5600), (5600, 11200)):
        out, state = noise.sense_force(sensor, force[:, a:b], a, state)
        parts.append(out)
    np.testing.assert_array_equal(np.concatenate(parts, axis=1), whole)
    np.testing.assert_array_equal(state.zi, end.zi)
    np.testing.assert_array_equal(state.held, end.held)
    # Each sample reads the latest word: word k, taken at k / 1280 s = 35 k / 8 steps, holds
    # the force after the last step that ends by then (step floor(35 k / 8) - 1). A ramp that
    # reads its own step index, no filter: the samples after steps 0, 8, ..., 72 (words 0, 2,
    # 3, 5, 6, 8, 10, 13, 14, 16) read steps -1 (the initial 0 N), 7, 12, 20, 29, 38, 47, 55,
    # 60, 69 (word 16 at exactly step 70's start: the step ending then).
    every = sensor._replace(sos=None)
    ramp = np.broadcast_to(np.arange(80.0)[None, :, None], (1, 80, 2)).copy()
    read = noise.sense_force(every, ramp, 0, every.start(1))[0][0, :, 0]
    np.testing.assert_array_equal(read, [0.0, 7.0, 12.0, 20.0, 29.0, 38.0, 47.0, 55.0, 60.0, 69.0])


def test_force_front_end_saturates_before_the_filter_and_the_rated_range_after() -> None:
    narrow = noise.force_sensor(_morph(force_front_end_range_N=[-60.0, 60.0]))
    wide = noise.force_sensor(_morph())
    assert narrow is not None and wide is not None
    for phase in (0, 3, 5):
        spike = _pulse(6, 300 + phase, peak=100.0)  # a 1 ms, 100 N spike
        clipped_first = noise.sense_force(narrow, spike, 0, narrow.start(1))[0]
        # The same as the spike cut at 60 N, filtered: the front end clips before the filter ...
        np.testing.assert_array_equal(
            clipped_first, noise.sense_force(wide, np.clip(spike, -60, 60), 0, wide.start(1))[0]
        )
        # ... which records less than the filtered spike cut at 60 N afterwards would.
        filtered_first = np.minimum(noise.sense_force(wide, spike, 0, wide.start(1))[0], 60.0)
        assert clipped_first[..., 1].max() < 0.8 * filtered_first[..., 1].max()
    # A long push at 100 N: the front end holds 60 N (the filter's overshoot at most 4.3 %), and
    # the sensor model then saturates at the rated range, 40 N.
    push = _pulse(112, 300, peak=100.0)
    through = noise.sense_force(narrow, push, 0, narrow.start(1))[0]
    assert 60.0 <= through[..., 1].max() <= 60.0 * 1.043
    m = _morph(force_noise_rms_N=[0.0, 0.0])
    channels = np.zeros((1, 1, 175, 19))
    channels[0, 0, :, 17:] = through[0]
    assert noise.sense(m, channels, [0], [0], 0)[..., 18].max() == 40.0


def test_sensed_force_equals_the_plain_mj_step_loop_through_the_sensor(monkeypatch) -> None:
    import codesign.sim.simulate as sim

    # The batched path, one period per chunk (the sensor's state carried over), against the
    # reference run in one piece through the same sensor, then the same noise.
    monkeypatch.setattr(sim, "_CHUNK_BYTES", 1)
    morph = _morph({"acquisition": {"n_periods": 2, "n_washout": 0}})
    built = build(morph)
    rec = acquire(morph, n_classes=2, built=built)
    states, _ = initial_states(built)
    sub, spp = morph.acquisition.substeps, morph.samples_per_period
    sensor = noise.force_sensor(morph)
    assert sensor is not None
    c0 = 17  # SENSOR_LAYOUT["contact"]: the force on the beak (x, y, z)
    for c, n in ((0, 1), (1, 0)):
        ref = simulate_reference(built, c, states[n], 2 * spp * sub, n)
        channels = raw_channels(morph, ref[::sub])
        channels[:, -2:] = noise.sense_force(sensor, ref[None, :, [c0, c0 + 2]], 0, sensor.start(1))[0][0]
        expected = noise.sense(morph, channels.reshape(1, 2, spp, 19), [c], [n], 0)[0]
        np.testing.assert_allclose(rec.data[c, n], expected, rtol=0, atol=1e-9)
        # The per-period peak at physics-step resolution, whatever the samples caught.
        peaks = ref[:, c0 + 2].reshape(2, -1).max(axis=1).astype(np.float32)
        np.testing.assert_array_equal(rec.diagnostics["force_vertical_peak_N"][c, n], peaks)
        assert np.all(peaks >= rec.diagnostics["force_vertical_N"][c, n].max(axis=1))
    # Chunking changes no number of the sensed acquisition either.
    monkeypatch.setattr(sim, "_CHUNK_BYTES", 2**40)
    np.testing.assert_array_equal(acquire(morph, n_classes=2, built=built).data, rec.data)


def test_without_filter_words_or_front_end_the_sensor_is_the_old_plain_sampling() -> None:
    # Order 0, a word after every physics step (5600 Hz) and a front end wider than any strike
    # (the widest a spec allows, 5 times the MMS101's 200 N capacity): each sample reads the
    # exact force of its step, as every recording did before this path.
    morph = _morph(force_filter_order=0, force_output_rate_Hz=5600.0, force_front_end_range_N=[-1e3, 1e3])
    built = build(morph)
    exact = acquire(morph, n_classes=2, quantized=False, built=built).data
    sensed = acquire(morph, n_classes=2, built=built).data
    old = noise.sense(morph, exact.reshape(4, 1, 700, 19), [0, 0, 1, 1], [0, 1, 0, 1], 2)
    np.testing.assert_array_equal(sensed, old.reshape(sensed.shape))


def test_noise_off_records_the_exact_force_without_the_sensor_s_filter() -> None:
    off = _morph(enabled=False)
    assert noise.force_sensor(off) is None
    # A bandwidth the physics steps cannot carry is refused only where the filter runs ...
    fast = _morph({"acquisition": {"substeps": 1}}, enabled=False, force_bandwidth_Hz=3000.0)
    # ... and with noise off it changes nothing: the paper's idealized recording.
    base = _morph({"acquisition": {"substeps": 1}}, enabled=False)
    np.testing.assert_array_equal(
        acquire(fast, n_classes=1, n_initial_states=1).data,
        acquire(base, n_classes=1, n_initial_states=1).data,
    )


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"force_bandwidth_Hz": 0.0}, "noise.force_bandwidth_Hz = 0.0: expected a number > 0"),
        ({"force_filter_order": 9}, "noise.force_filter_order = 9: expected an integer >= 0 and <= 8"),
        ({"force_filter_order": 2.0}, "noise.force_filter_order = 2.0: expected an integer"),
        ({"force_output_rate_Hz": -1.0}, "noise.force_output_rate_Hz = -1.0: expected a number > 0"),
        (
            {"force_front_end_range_N": [0.0, 200.0]},
            "noise.force_front_end_range_N = [0.0, 200.0]: expected min < 0 < max",
        ),
        (
            {"force_front_end_range_N": 200.0},
            "noise.force_front_end_range_N = 200.0: expected a pair [min, max]",
        ),
    ],
)
def test_bad_force_sensor_values_are_one_line_errors_word_for_word(fields: dict, message: str) -> None:
    with pytest.raises(SpecError) as info:
        morphology_from_dict({"noise": fields}, "spec.toml")
    assert str(info.value) == f"spec.toml: {message}"
