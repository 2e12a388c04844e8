from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import silhouette_score

from codesign.metrics import (
    accuracy_by_joint,
    chance_level,
    esp_index,
    esp_sigma,
    haptic_memory,
    haptic_memory_indices,
    learning_performance,
    objective,
    silhouette_by_channel,
    silhouette_series,
)
from codesign.readout import accuracy_curve

# ---------------------------------------------------------------------------------------------
# Learning performance, haptic memory, objective


def test_learning_performance_is_the_maximum_of_the_curve() -> None:
    assert learning_performance([0.1, 0.5, 0.3]) == 0.5
    np.testing.assert_array_equal(learning_performance([[0.1, 0.2], [0.4, 0.3]]), [0.2, 0.4])
    with pytest.raises(ValueError, match=r"p has shape \(0,\)"):
        learning_performance([])


def test_perfectly_separable_classes_give_learning_performance_one() -> None:
    rng = np.random.default_rng(0)
    level = np.arange(3)[:, None, None, None, None]
    rec = level + 0.05 * rng.normal(size=(3, 4, 3, 40, 5))
    assert learning_performance(accuracy_curve(rec, delta_t=10).mean) == 1.0


def test_haptic_memory_intervals_are_exactly_the_first_quarter() -> None:
    # T = 1 s, f_s = 700 Hz, Delta t = 10: t_17 = 0.243 s <= 0.25 s < t_18 = 0.257 s.
    np.testing.assert_array_equal(haptic_memory_indices(1.0, 10, 700.0), np.arange(18))
    # 800 samples: t_20 = 0.25 s exactly belongs to the quarter.
    np.testing.assert_array_equal(haptic_memory_indices(1.0, 10, 800.0), np.arange(21))
    np.testing.assert_array_equal(haptic_memory_indices(0.5, 10, 700.0), np.arange(9))


def test_haptic_memory_averages_only_the_first_quarter() -> None:
    inside = np.zeros(70)
    inside[:18] = 1.0
    assert haptic_memory(inside, 1.0, 10, 700.0) == 1.0
    outside = np.zeros(70)
    outside[18] = 1.0  # t = 0.257 s, after the collision window
    assert haptic_memory(outside, 1.0, 10, 700.0) == 0.0
    ramp = np.arange(70.0)
    assert haptic_memory(ramp, 1.0, 10, 700.0) == pytest.approx(np.mean(np.arange(18)))
    np.testing.assert_array_equal(
        haptic_memory(np.stack([inside, outside]), 1.0, 10, 700.0),
        [1, 0],
    )


def test_haptic_memory_refuses_short_curves_and_fractional_periods() -> None:
    with pytest.raises(ValueError, match="the first quarter needs at least 18 intervals"):
        haptic_memory(np.ones(10), 1.0, 10, 700.0)
    with pytest.raises(ValueError, match="must be a whole number of samples"):
        haptic_memory(np.ones(70), 1.0001, 10, 700.0)


def test_objective_and_chance() -> None:
    assert objective(0.9, 0.5) == pytest.approx(0.45)
    np.testing.assert_allclose(objective([0.9, 0.8], [0.5, 0.25]), [0.45, 0.2])
    assert chance_level(9) == pytest.approx(1 / 9)


# ---------------------------------------------------------------------------------------------
# Echo state property


def test_identical_trajectories_give_esp_index_zero() -> None:
    one = np.random.default_rng(0).normal(size=(1, 50, 17))
    x = np.repeat(one, 5, axis=0)
    np.testing.assert_array_equal(esp_sigma(x), 0.0)
    assert esp_index(x) == 0.0


def test_esp_sigma_known_answer() -> None:
    # Two states mirrored about 0: each is |x| from the mean (0), so sigma = |x|.
    x = np.linspace(-1, 1, 12).reshape(1, 4, 3)
    both = np.concatenate([x, -x])
    np.testing.assert_allclose(esp_sigma(both), np.abs(x[0]))
    assert esp_index(both) == pytest.approx(np.abs(x).mean())
    assert esp_sigma(both).shape == (4, 3)


# ---------------------------------------------------------------------------------------------
# Silhouette coefficient


def _clusters(n_feature: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(3), [1, 9, 10])  # a singleton cluster: coefficient 0 there
    trend = labels[:, None, None] * np.linspace(0, 2, 15)[:, None]
    x = rng.normal(size=(20, 15, n_feature)) + trend
    return np.round(x, 1), labels  # rounded: ties, like quantized sensors


@pytest.mark.parametrize("n_feature", [1, 2])
def test_silhouette_equals_sklearn_without_noise(n_feature: int) -> None:
    x, labels = _clusters(n_feature, seed=n_feature)
    series = silhouette_series(x, labels, noise_scale=0.0, seed=0, f_s=100.0)
    expected = [silhouette_score(x[:, t], labels) for t in range(x.shape[1])]
    np.testing.assert_allclose(series.values, expected, atol=1e-12)
    assert series.index_of_max == int(np.argmax(expected))
    assert series.time_of_max == pytest.approx(series.index_of_max / 100.0)
    assert series.value_of_max == pytest.approx(max(expected))


def test_silhouette_noise_is_seeded_and_makes_ties_defined() -> None:
    x = np.zeros((12, 6))  # all trials identical: undefined without noise (0 by convention)
    labels = np.arange(12) % 3
    np.testing.assert_array_equal(silhouette_series(x, labels, 0.0, seed=0).values, 0.0)
    a = silhouette_series(x, labels, 0.01, seed=3)
    b = silhouette_series(x, labels, 0.01, seed=3)
    c = silhouette_series(x, labels, 0.01, seed=4)
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.array_equal(a.values, c.values)
    with pytest.raises(ValueError, match="need 2 <= n_class <= n_trial - 1"):
        silhouette_series(x, np.zeros(12), 0.0, seed=0)


def test_silhouette_by_channel_force_together_and_each_joint_alone() -> None:
    rng = np.random.default_rng(5)
    rec = rng.normal(size=(3, 2, 2, 8, 19))
    rec += np.arange(3)[:, None, None, None, None] * np.linspace(0, 3, 19)  # joints differ
    out = silhouette_by_channel(rec, joint_noise=0.0, force_noise=0.0, seed=0, f_s=8.0)
    trials = rec.reshape(12, 8, 19)
    labels = np.repeat(np.arange(3), 4)
    assert out.joints.shape == (17, 8) and out.joints_value_of_max.shape == (17,)
    np.testing.assert_allclose(
        out.joints[4],
        [silhouette_score(trials[:, t, [4]], labels) for t in range(8)],
    )
    force = [silhouette_score(trials[:, t, 17:], labels) for t in range(8)]
    np.testing.assert_allclose(out.force.values, force)
    np.testing.assert_allclose(out.joints_time_of_max, out.joints_index_of_max / 8.0)


# ---------------------------------------------------------------------------------------------
# Accuracy distribution over the body


def test_accuracy_by_joint_finds_the_informative_joint_and_leaves_out_the_force() -> None:
    rng = np.random.default_rng(6)
    rec = rng.normal(size=(3, 4, 3, 30, 19))
    rec[..., 2] += 3.0 * np.arange(3)[:, None, None, None]  # joint 2 carries the class
    rec[..., 17:] += 5.0 * np.arange(3)[:, None, None, None, None]  # so does the force
    out = accuracy_by_joint(rec, delta_t=10, n_combinations=4)
    assert out.per_joint_mean.shape == (17, 3) and out.all_joints_mean.shape == (3,)
    assert out.per_joint_lp[2] == 1.0
    assert np.delete(out.per_joint_lp, 2).max() < 0.75
    joints_only = accuracy_curve(rec[..., :17], delta_t=10, n_combinations=4)
    np.testing.assert_array_equal(out.all_joints_mean, joints_only.mean)
    assert out.all_joints_lp == learning_performance(joints_only.mean)
