from __future__ import annotations

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from codesign.app.readout_bench import synthetic_recordings
from codesign.readout import ReadoutSettings
from codesign.readout.realtime import (
    RealtimeReadout,
    _window_bank,
    accuracy_vs_window,
    plate_switching,
    realtime_accuracy_curve,
    switching_labels,
    window_nodes,
)


def test_window_nodes_and_the_window_reaching_into_the_previous_period() -> None:
    assert window_nodes(1, 10) == 1 and window_nodes(10, 10) == 1 and window_nodes(50, 10) == 5
    # value = global sample index of the continuous recording, 2 periods of 40 samples
    rec = np.arange(80.0).reshape(1, 1, 2, 40, 1).repeat(2, axis=0)
    bank, node_sets = _window_bank(rec, window=30, delta_t=10, first_period=1)  # 3 nodes
    assert len(node_sets) == 4  # phases 0, 10, 20, 30
    trial = bank[0, 0, 0, :, 0]
    # phase 0 of period 1 (sample 40): the window holds samples 20, 30 (previous period), 40
    np.testing.assert_array_equal(trial[node_sets[0]], [20, 30, 40])
    np.testing.assert_array_equal(trial[node_sets[3]], [50, 60, 70])


def test_realtime_curve_with_a_full_period_window_sees_at_least_the_period_so_far() -> None:
    rec = synthetic_recordings(4, 4, 4, 60, 6, f_s=60.0, seed=1)
    curve = realtime_accuracy_curve(rec, 60, ReadoutSettings(n_combinations=4))
    assert curve.mean.shape == (6,) and curve.per_combination.shape == (4, 6)
    assert curve.mean.min() > 0.25  # above chance at every phase


def test_accuracy_vs_window_uses_the_same_trials_for_every_window() -> None:
    rec = synthetic_recordings(3, 4, 4, 50, 5, f_s=50.0, seed=2)
    out = accuracy_vs_window(rec, [1, 20, 50], ReadoutSettings(n_combinations=2))
    assert out.mean.shape == (3,) and out.per_combination.shape == (2, 3)
    np.testing.assert_array_equal(out.windows, [1, 20, 50])
    alone = realtime_accuracy_curve(rec, 20, ReadoutSettings(n_combinations=2), first_period=1)
    assert out.per_combination[:, 1] == pytest.approx(alone.per_combination.mean(axis=1))


def test_plate_switching_with_a_level_code_is_inferred_exactly() -> None:
    # The class sets a constant level: the current sample alone (window 1) tells the plate.
    rng = np.random.default_rng(3)
    n_sample = 40
    rec = np.arange(3)[:, None, None, None, None] + 0.05 * rng.normal(size=(3, 3, 3, n_sample, 2))
    model = RealtimeReadout(window=1, settings=ReadoutSettings(delta_t=10)).fit(rec)
    sequence = [0, 2, 1, 0]
    labels = switching_labels(sequence, k=2, n_sample=n_sample)
    stream = np.concatenate([c + 0.05 * rng.normal(size=(2 * n_sample, 2)) for c in sequence])
    result = plate_switching(model, stream, labels)
    np.testing.assert_array_equal(result.sample_index, np.arange(0, 8 * n_sample, 10))
    np.testing.assert_array_equal(result.inferred, result.actual)
    assert result.accuracy == 1.0
    half = np.zeros(labels.size, dtype=bool)
    half[: labels.size // 2] = True
    assert plate_switching(model, stream, labels, exclude=half).accuracy == 1.0


def test_predict_stream_skips_steps_whose_window_starts_before_the_stream() -> None:
    rec = synthetic_recordings(3, 2, 3, 40, 4, f_s=40.0, seed=4)
    model = RealtimeReadout(window=25, settings=ReadoutSettings(delta_t=10))
    with pytest.raises(NotFittedError):
        model.predict_stream(np.zeros((80, 4)))
    model.fit(rec)
    assert model.coef_.shape == (4, 3 * 4, 3) and model.n_node_ == 3
    out = model.predict_stream(rec[0, 0].reshape(-1, 4))
    assert out.sample_index[0] == 20  # 2 nodes of look-back at 10 samples each
    np.testing.assert_array_equal(out.phase, (out.sample_index % 40) // 10)
    with pytest.raises(ValueError, match=r"stream has shape \(80, 3\): expected \(n_time, 4\)"):
        model.predict_stream(np.zeros((80, 3)))


def test_windows_hold_the_samples_interval_samples_keeps() -> None:
    from codesign.readout.realtime import window_offsets

    np.testing.assert_array_equal(window_offsets(25, 10), [-20, -10, 0])
    np.testing.assert_array_equal(window_offsets(25, 10, "all"), np.arange(-24, 1))
    np.testing.assert_array_equal(window_offsets(25, 10, 2), [-20, -15, -10, -5, 0])
    assert window_nodes(50, 10, "all") == 50 and window_nodes(1, 10, "all") == 1
    rec = np.arange(80.0).reshape(1, 1, 2, 40, 1).repeat(2, axis=0)
    bank, node_sets = _window_bank(rec, 12, 10, 1, "all")
    trial = bank[0, 0, 0, :, 0]
    # phase 0 of period 1 (sample 40): the 12 samples 29 ... 40, 11 of them in period 0
    np.testing.assert_array_equal(trial[node_sets[0]], np.arange(29, 41))
    np.testing.assert_array_equal(trial[node_sets[3]], np.arange(59, 71))


def test_realtime_readout_with_every_sample_sees_what_falls_between_the_boundaries() -> None:
    # The class shows only at samples 5, 15, ...: a window of Delta t' = 10 holds one of them
    # with "all", none with "last" (the boundary alone, the same for every class).
    rng = np.random.default_rng(0)
    rec = np.repeat(rng.normal(size=(1, 4, 3, 40, 2)), 3, axis=0)
    rec[:, :, :, 5::10, :] = np.arange(3)[:, None, None, None, None]
    last = realtime_accuracy_curve(rec, 10, ReadoutSettings(n_combinations=4))
    every = realtime_accuracy_curve(rec, 10, ReadoutSettings(n_combinations=4, interval_samples="all"))
    np.testing.assert_allclose(last.mean, 1 / 3)
    np.testing.assert_array_equal(every.mean, 1.0)
    # The stream inference uses the same window: a plate-switching run is inferred exactly.
    model = RealtimeReadout(window=10, settings=ReadoutSettings(delta_t=10, interval_samples="all")).fit(rec)
    assert model.n_node_ == 10 and model.coef_.shape == (4, 10 * 2, 3)
    np.testing.assert_array_equal(model.offsets_, np.arange(-9, 1))
    sequence = [0, 2, 1]
    labels = switching_labels(sequence, k=1, n_sample=40)
    stream = rng.normal(size=(labels.size, 2))
    stream[5::10] = labels[5::10, None]
    result = plate_switching(model, stream, labels)
    assert result.sample_index[0] == 10  # 9 samples of look-back
    # Each step's window ends at its boundary and holds the sample 5 before it, of the same plate.
    np.testing.assert_array_equal(result.inferred, labels[result.sample_index - 5])


def test_the_real_time_readout_refuses_max_nodes_its_window_replaces() -> None:
    rec = synthetic_recordings(3, 3, 3, 40, 4, f_s=40.0, seed=4)
    message = "max_nodes = 2: the real-time readout's window sets its nodes; expected None"
    with pytest.raises(ValueError, match=message):
        realtime_accuracy_curve(rec, 20, ReadoutSettings(max_nodes=2))
    with pytest.raises(ValueError, match=message):
        RealtimeReadout(window=20, settings=ReadoutSettings(max_nodes=2)).fit(rec)
