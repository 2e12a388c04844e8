from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from sklearn.metrics import silhouette_score

from codesign.readout import ReadoutSettings
from codesign.readout.accuracy import AccuracyCurve, accuracy_curve
from codesign.score.metrics import (
    Scores,
    accuracy_by_joint,
    chance_level,
    combine_draws,
    effective_rank,
    esp_by_class,
    esp_index,
    esp_sigma,
    esp_standard_error,
    haptic_memory,
    haptic_memory_indices,
    information_bits,
    learning_performance,
    objective,
    readout_effective_rank,
    score_curve,
    silhouette_by_channel,
    silhouette_series,
)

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
    assert learning_performance(accuracy_curve(rec, ReadoutSettings(delta_t=10)).mean) == 1.0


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
# Continuous companions and standard errors


def test_information_bits_is_log2k_minus_cross_entropy_floored_at_zero() -> None:
    np.testing.assert_allclose(information_bits([0.0, 0.5, 2.0, 3.0], 4), [2.0, 1.5, 0.0, 0.0])
    assert information_bits(1.0, 2) == 0.0
    assert information_bits(0.25, 8) == pytest.approx(2.75)
    with pytest.raises(ValueError, match="n_class = 0: must be an integer >= 1"):
        information_bits(1.0, 0)


def _hand_curve(n_comb: int = 3) -> AccuracyCurve:
    """Three combinations, L = 5; with T = 1 s, f_s = 8 Hz, Delta t = 1 the first quarter
    is i = 0, 1, 2."""
    per = np.array(
        [
            [0.5, 0.75, 1.0, 0.875, 0.25],
            [0.25, 0.5, 0.75, 1.0, 0.5],
            [0.75, 1.0, 1.0, 0.875, 0.5],
        ]
    )[:n_comb]
    # mean curve [1/2, 3/4, 11/12, 11/12, 5/12]: a tie, the first arg max (i = 2) counts
    ce = np.array(
        [
            [3.0, 1.0, 0.5, 1.5, 2.5],
            [2.5, 1.5, 1.0, 0.5, 2.0],
            [1.0, 0.5, 0.0, 1.0, 3.0],
        ]
    )[:n_comb]
    held = np.arange(n_comb)[:, None]
    return AccuracyCurve(per.mean(axis=0), per.std(axis=0), per, held, 0.5 * per + 0.25, ce)


def test_score_curve_known_answers() -> None:
    s = score_curve(_hand_curve(), n_class=4, period_s=1.0, delta_t=1, f_s=8.0)
    # LP = 11/12 at i* = 2, x_c[2] = (1, 3/4, 1): SE = 1/12 (i = 3 would give 1/24).
    assert s.learning_performance == pytest.approx(11 / 12)
    assert s.learning_performance_se == pytest.approx(1 / 12)
    # HM: window means (3/4, 1/2, 11/12), mean 13/18, SE = sqrt(19) / 36.
    assert s.haptic_memory == pytest.approx(13 / 18)
    assert s.haptic_memory_se == pytest.approx(math.sqrt(19) / 36)
    # LP x HM; per-combination products (3/4, 3/8, 11/12): SE = sqrt(133) / 72.
    assert s.objective == pytest.approx(143 / 216)
    assert s.objective_se == pytest.approx(math.sqrt(133) / 72)
    # Probability = accuracy / 2 + 1/4 here: the same, scaled.
    assert s.learning_probability == pytest.approx(17 / 24)
    assert s.learning_probability_se == pytest.approx(1 / 24)
    assert s.haptic_probability == pytest.approx(11 / 18)
    assert s.haptic_probability_se == pytest.approx(math.sqrt(19) / 72)
    np.testing.assert_allclose(s.probability_curve, [0.5, 0.625, 17 / 24, 17 / 24, 11 / 24])
    # Mean CE (13/6, 1, 1/2, 1, 5/2) -> information 2 - CE floored: (0, 1, 3/2, 1, 0).
    np.testing.assert_allclose(s.information_curve_bits, [0.0, 1.0, 1.5, 1.0, 0.0])
    assert s.learning_information_bits == pytest.approx(1.5)
    assert s.learning_information_bits_se == pytest.approx(0.5 / math.sqrt(3))  # (3/2, 1, 2)
    assert s.haptic_information_bits == pytest.approx(5 / 6)
    # Floored per-combination window means (5/6, 1/2, 3/2), SE = sqrt(7) / 9 (unfloored
    # (1/2, 1/3, 3/2) would give another value).
    assert s.haptic_information_bits_se == pytest.approx(math.sqrt(7) / 9)
    assert s.information_objective == pytest.approx((1.5 / 2) * (5 / 6 / 2))
    # Products (5/16, 1/8, 3/4): SE = sqrt(79) / 48.
    assert s.information_objective_se == pytest.approx(math.sqrt(79) / 48)


def test_score_curve_with_one_combination_has_nan_standard_errors() -> None:
    s = score_curve(_hand_curve(1), n_class=4, period_s=1.0, delta_t=1, f_s=8.0)
    assert s.learning_performance == 1.0 and s.haptic_memory == 0.75
    assert s.learning_information_bits == 1.5  # 2 - 0.5 at i = 2
    assert s.haptic_information_bits == pytest.approx(5 / 6)  # (0, 1, 3/2): 2 - 3 floored
    for name in Scores._fields:
        if name.endswith("_se"):
            assert math.isnan(getattr(s, name)), name
    with pytest.raises(ValueError, match="n_class = 1: must be an integer >= 2"):
        score_curve(_hand_curve(), n_class=1, period_s=1.0, delta_t=1, f_s=8.0)


def test_score_curve_ranks_readouts_whose_accuracy_has_saturated() -> None:
    rng = np.random.default_rng(0)
    rec = np.arange(3)[:, None, None, None, None] + 0.05 * rng.normal(size=(3, 4, 3, 40, 5))
    window = {"period_s": 1.0, "delta_t": 10, "f_s": 40.0}
    soft = score_curve(accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4)), 3, **window)
    sharp = score_curve(
        accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4, C=1e4)), 3, **window
    )
    assert soft.objective == sharp.objective == 1.0
    assert soft.learning_performance_se == 0.0
    assert soft.haptic_probability < sharp.haptic_probability - 0.01
    assert soft.information_objective < sharp.information_objective - 0.03
    assert 0.99 < sharp.information_objective <= 1.0


def _uniform_scores(value: float, se: float, curve: float) -> Scores:
    out: dict[str, Any] = {}
    for name in Scores._fields:
        if name in ("probability_curve", "information_curve_bits"):
            out[name] = np.full(3, curve)
        else:
            out[name] = se if name.endswith("_se") else value
    return Scores(**out)


def test_combine_draws_adds_within_and_between_draw_variance() -> None:
    a = _uniform_scores(0.5, 0.1, 0.0)
    b = _uniform_scores(0.8, 0.2, 1.0)._replace(haptic_memory=0.2, haptic_memory_se=0.0)
    both = combine_draws([a, b])
    # mean 0.65; SE^2 = (0.1^2 + 0.2^2) / 2 / 2 + var(0.5, 0.8) / 2 = 0.0125 + 0.0225
    assert both.learning_performance == pytest.approx(0.65)
    assert both.learning_performance_se == pytest.approx(math.sqrt(0.035))
    assert both.information_objective_se == pytest.approx(math.sqrt(0.035))
    # mean 0.35; SE^2 = 0.1^2 / 2 / 2 + var(0.5, 0.2) / 2 = 0.0025 + 0.0225
    assert both.haptic_memory == pytest.approx(0.35)
    assert both.haptic_memory_se == pytest.approx(math.sqrt(0.025))
    np.testing.assert_allclose(both.probability_curve, 0.5)
    np.testing.assert_allclose(both.information_curve_bits, 0.5)
    # One draw: its own scores and SEs.
    one = combine_draws([b])
    assert one.haptic_memory == 0.2 and one.haptic_memory_se == 0.0
    assert one.objective_se == pytest.approx(0.2)
    assert math.isnan(combine_draws([a._replace(objective_se=math.nan)]).objective_se)
    with pytest.raises(ValueError, match="scores is empty"):
        combine_draws([])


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


def test_esp_by_class_averages_the_classes_and_folds_sigma_onto_one_period() -> None:
    # Class 0: two states mirrored about 0 on joint channel 1 (sigma = |x|); class 1: identical
    # states (sigma = 0). Channel 0 is not a joint and is left out.
    x = np.linspace(-1, 1, 2 * 3).reshape(2, 3)  # (n_period, n_sample)
    rec = np.zeros((2, 2, 2, 3, 2))
    rec[0, 0, :, :, 1], rec[0, 1, :, :, 1] = x, -x
    rec[..., 0] = 5.0 * np.random.default_rng(0).normal(size=rec.shape[:-1])
    index, sigma = esp_by_class(rec, [1])
    assert index == pytest.approx(np.abs(x).mean() / 2)
    np.testing.assert_allclose(sigma, np.abs(x).mean(axis=0)[:, None] / 2)
    assert sigma.shape == (3, 1)
    # Nothing to compare: NaN and zeros.
    index, sigma = esp_by_class(rec[:, :1], [1])
    assert math.isnan(index) and sigma.shape == (3, 1) and not sigma.any()
    assert esp_by_class(rec, [])[1].shape == (3, 0)
    # Its standard error over the classes: indices |x|.mean() and 0, spread ddof 1 over sqrt(2).
    assert esp_standard_error(rec, [1]) == pytest.approx(np.std([np.abs(x).mean(), 0.0], ddof=1) / np.sqrt(2))
    assert math.isnan(esp_standard_error(rec[:1], [1])) and math.isnan(esp_standard_error(rec, []))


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
    # A recording of the force alone (logs without joint angles): no joint rows, the force's same.
    alone = silhouette_by_channel(
        rec[..., 17:],
        joint_noise=0.0,
        force_noise=0.0,
        seed=0,
        f_s=8.0,
        joint_channels=(),
        force_channels=(0, 1),
    )
    assert alone.joints.shape == (0, 8) and alone.joints_value_of_max.shape == (0,)
    np.testing.assert_allclose(alone.force.values, force)


# ---------------------------------------------------------------------------------------------
# Accuracy distribution over the body


def test_accuracy_by_joint_finds_the_informative_joint_and_leaves_out_the_force() -> None:
    rng = np.random.default_rng(6)
    rec = rng.normal(size=(3, 4, 3, 30, 19))
    rec[..., 2] += 3.0 * np.arange(3)[:, None, None, None]  # joint 2 carries the class
    rec[..., 17:] += 5.0 * np.arange(3)[:, None, None, None, None]  # so does the force
    out = accuracy_by_joint(rec, ReadoutSettings(delta_t=10, n_combinations=4))
    assert out.per_joint_mean.shape == (17, 3) and out.all_joints_mean.shape == (3,)
    assert out.per_joint_lp[2] == 1.0
    assert np.delete(out.per_joint_lp, 2).max() < 0.75
    joints_only = accuracy_curve(rec[..., :17], ReadoutSettings(delta_t=10, n_combinations=4))
    np.testing.assert_array_equal(out.all_joints_mean, joints_only.mean)
    assert out.all_joints_lp == learning_performance(joints_only.mean)


# ---------------------------------------------------------------------------------------------
# Effective rank (Roy & Vetterli 2007)


def _orthogonal(n: int, rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return q


def test_effective_rank_of_known_singular_values_is_the_analytic_value() -> None:
    # Singular values 3, 2, 1, 0: p = (1/2, 1/3, 1/6), erank = exp(-sum p ln p) = 2.7495...
    p = np.array([1 / 2, 1 / 3, 1 / 6])
    analytic = math.exp(-sum(q * math.log(q) for q in p))
    assert analytic == pytest.approx(2.749459, abs=1e-6)
    assert effective_rank(np.diag([3.0, 2.0, 1.0, 0.0])) == pytest.approx(analytic, rel=1e-12)
    # The same singular values behind two rotations (the value depends on them alone).
    rng = np.random.default_rng(0)
    sigma = np.zeros((6, 4))
    sigma[:3, :3] = np.diag([3.0, 2.0, 1.0])
    rotated = _orthogonal(6, rng) @ sigma @ _orthogonal(4, rng).T
    assert effective_rank(rotated) == pytest.approx(analytic, rel=1e-10)
    assert effective_rank(np.eye(5)) == pytest.approx(5.0)  # r equal singular values: r
    assert effective_rank(7 * np.eye(3)) == pytest.approx(3.0)


def test_effective_rank_of_a_rank_deficient_matrix_is_at_most_its_rank() -> None:
    rng = np.random.default_rng(1)
    rank_two = rng.normal(size=(10, 2)) @ rng.normal(size=(2, 6))
    assert 1 < effective_rank(rank_two) <= 2 + 1e-9
    assert effective_rank(np.outer(rng.normal(size=8), rng.normal(size=5))) == pytest.approx(1.0)
    full = rng.normal(size=(10, 6))
    assert 2 < effective_rank(full) <= 6


@pytest.mark.parametrize(
    ("x", "message"),
    [
        (np.zeros((3, 3)), "x is zero"),
        (np.ones(4), r"x of shape \(4,\): expected a finite, non-empty \(n_row, n_col\) matrix"),
        (np.array([[1.0, np.nan]]), r"x of shape \(1, 2\): expected a finite"),
    ],
)
def test_effective_rank_refuses_what_has_none(x: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        effective_rank(x)


def _slow_readout_effective_rank(data: np.ndarray, delta_t: int) -> float:
    """The reference: the last model's features trial by trial (every delta_t-th sample of the
    period, all channels, sample-major), each column standardised, and exp of the entropy of
    the normalised singular values."""
    c, n, p, n_sample, _ = data.shape
    rows = [data[i, j, k, ::delta_t, :].ravel() for i in range(c) for j in range(n) for k in range(p)]
    x = np.array(rows)
    std = x.std(axis=0)
    x = (x - x.mean(axis=0)) / np.where(std == 0, 1.0, std)
    s = np.linalg.svd(x, compute_uv=False)
    q = s[s > 1e-12 * s.max()] / s.sum()
    return float(np.exp(-np.sum(q * np.log(q))))


def test_readout_effective_rank_matches_the_slow_reference_and_ignores_units() -> None:
    rng = np.random.default_rng(2)
    data = rng.normal(size=(3, 4, 2, 50, 3))
    data[..., 2] = 0.0  # a constant channel adds nothing
    settings = ReadoutSettings(delta_t=10)
    value = readout_effective_rank(data, settings)
    assert value == pytest.approx(_slow_readout_effective_rank(data, 10), rel=1e-9)
    assert 1 <= value <= min(3 * 4 * 2, 5 * 3)
    scaled = data * np.array([1.0, 1000.0, 1.0])  # a channel in mN instead of N: same rank
    assert readout_effective_rank(scaled, settings) == pytest.approx(value, rel=1e-9)


def test_readout_effective_rank_of_trials_along_one_direction_is_one() -> None:
    rng = np.random.default_rng(3)
    pattern = rng.normal(size=(50, 2))
    data = rng.normal(size=(2, 3, 2, 1, 1)) * pattern  # every trial a multiple of one pattern
    assert readout_effective_rank(data, ReadoutSettings(delta_t=10)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="x is zero"):
        readout_effective_rank(np.ones((2, 3, 2, 50, 2)), ReadoutSettings(delta_t=10))
    with pytest.raises(ValueError, match=r"recordings of shape \(3, 50\): expected"):
        readout_effective_rank(np.ones((3, 50)))
