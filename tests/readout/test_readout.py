from __future__ import annotations

import dataclasses
import math
import re
import warnings

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning, NotFittedError
from sklearn.linear_model import LogisticRegression

import codesign.readout.solver as solver_module
from codesign.app.readout_bench import benchmark_readout, synthetic_recordings
from codesign.exceptions import SpecError
from codesign.readout import DEFAULT_READOUT_SETTINGS, ReadoutSettings
from codesign.readout.accuracy import (
    AccuracyCurve,
    accuracy_curve,
    held_out_combinations,
    multiplex_features,
    node_indices,
    reference_accuracy_curve,
    samples_per_interval,
)
from codesign.readout.solver import SoftmaxReadout, true_class_scores


def _blobs(n: int, d: int, n_class: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.arange(n) % n_class
    centers = rng.normal(size=(n_class, d))
    return centers[y] + 1.5 * rng.normal(size=(n, d)), y


# ---------------------------------------------------------------------------------------------
# SoftmaxReadout against scikit-learn


def _objective(
    coef: np.ndarray,
    intercept: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    c: float,
) -> float:
    """scikit-learn's multinomial objective: mean cross-entropy + ||W||^2 / (2 C n)."""
    s = x @ coef.T + intercept
    s = s - s.max(axis=1, keepdims=True)
    log_p = s - np.log(np.exp(s).sum(axis=1, keepdims=True))
    return float(-log_p[np.arange(y.size), y].mean() + (coef**2).sum() / (2 * c * y.size))


@pytest.mark.parametrize(("n", "d"), [(120, 8), (40, 90)])  # primal and kernel route
def test_softmax_readout_matches_sklearn_logistic_regression(n: int, d: int) -> None:
    x, y = _blobs(n, d, 4, seed=1)
    x = x + 3.0  # uncentered: the intercept must come out right
    ours = SoftmaxReadout(C=0.7, tol=1e-10, max_iter=10_000).fit(x, y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ref = LogisticRegression(C=0.7, tol=1e-10, max_iter=10_000).fit(x, y)
    # The same optimum: scikit-learn stops on its ftol a little before it (~1e-12 higher).
    assert (
        _objective(ours.coef_, ours.intercept_, x, y, 0.7)
        <= _objective(ref.coef_, ref.intercept_, x, y, 0.7) + 1e-13
    )
    np.testing.assert_allclose(ours.predict_proba(x), ref.predict_proba(x), atol=1e-5)
    np.testing.assert_allclose(ours.coef_, ref.coef_, atol=1e-3)
    assert ours.score(x, y) == ref.score(x, y)


def test_softmax_readout_estimator_contract() -> None:
    x, y = _blobs(60, 5, 3, seed=2)
    labels = np.array(["soft", "mid", "hard"])[y]
    model = SoftmaxReadout()
    assert model.get_params() == {"C": 1.0, "tol": 1e-4, "max_iter": 1000}
    with pytest.raises(NotFittedError):
        model.predict(x)
    assert model.fit(x, labels) is model
    assert list(model.classes_) == ["hard", "mid", "soft"]
    assert model.coef_.shape == (3, 5) and model.intercept_.shape == (3,)
    assert model.n_features_in_ == 5
    proba = model.predict_proba(x)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert set(model.predict(x)) <= set(labels)
    np.testing.assert_array_equal(model.predict(x), model.classes_[proba.argmax(axis=1)])


def test_warm_start_from_the_solution_needs_few_iterations() -> None:
    x, y = _blobs(80, 30, 4, seed=3)
    cold = SoftmaxReadout(tol=1e-8).fit(x, y)
    warm = SoftmaxReadout(tol=1e-8).fit(x, y, coef_init=cold.coef_, intercept_init=cold.intercept_)
    assert warm.n_iter_ <= 3 < cold.n_iter_
    np.testing.assert_allclose(warm.predict_proba(x), cold.predict_proba(x), atol=1e-6)


def test_softmax_readout_refuses_bad_input_with_clear_messages() -> None:
    x, y = _blobs(20, 3, 2, seed=4)
    with pytest.raises(ValueError, match=r"X has shape \(20,\): expected \(n_sample, n_feature\)"):
        SoftmaxReadout().fit(x[:, 0], y)
    with pytest.raises(ValueError, match="y has 1 class: at least 2 are needed"):
        SoftmaxReadout().fit(x, np.zeros(20))
    with pytest.raises(ValueError, match="C = -1.0: must be a positive finite number"):
        SoftmaxReadout(C=-1.0).fit(x, y)
    with pytest.raises(ValueError, match=r"coef_init has shape \(2, 4\): expected \(2, 3\)"):
        SoftmaxReadout().fit(x, y, coef_init=np.zeros((2, 4)))
    model = SoftmaxReadout().fit(x, y)
    with pytest.raises(ValueError, match=r"X has shape \(5, 4\): expected \(n_sample, 3\)"):
        model.predict(np.zeros((5, 4)))


# ---------------------------------------------------------------------------------------------
# Time multiplexing


def test_multiplex_features_concatenates_the_boundary_samples_node_major() -> None:
    t = np.arange(35)[:, None]
    ch = np.arange(3)[None, :]
    x = (100 * t + ch).astype(float)  # value = 100 * sample + channel
    np.testing.assert_array_equal(node_indices(35, 10), [0, 10, 20, 30])
    np.testing.assert_array_equal(multiplex_features(x, 0, ReadoutSettings(10)), [0, 1, 2])
    np.testing.assert_array_equal(
        multiplex_features(x, 2, ReadoutSettings(10)),
        [0, 1, 2, 1000, 1001, 1002, 2000, 2001, 2002],
    )
    np.testing.assert_array_equal(
        multiplex_features(x, 3, ReadoutSettings(10, max_nodes=2)), [2000, 2001, 2002, 3000, 3001, 3002]
    )
    batch = np.stack([x, x + 1])
    assert multiplex_features(batch, 3, ReadoutSettings(10)).shape == (2, 12)
    with pytest.raises(ValueError, match=r"i = 4: must be in \[0, 3\] for 35 samples"):
        multiplex_features(x, 4, ReadoutSettings(10))


def test_held_out_combinations_are_distinct_seeded_and_complete_when_asked() -> None:
    a = held_out_combinations(10, 2, 5, seed=7)
    assert a.shape == (5, 2) and len({tuple(r) for r in a}) == 5
    np.testing.assert_array_equal(a, held_out_combinations(10, 2, 5, seed=7))
    every = held_out_combinations(5, 2, 100, seed=0)
    assert every.shape == (math.comb(5, 2), 2)


# ---------------------------------------------------------------------------------------------
# Accuracy curve: known answers


def _separable(n_class: int = 3, n_state: int = 4, n_period: int = 3, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = (n_class, n_state, n_period, 40, 5)
    level = np.arange(n_class)[:, None, None, None, None]
    return level + 0.05 * rng.normal(size=shape)


def test_perfectly_separable_classes_are_always_recognised() -> None:
    curve = accuracy_curve(_separable(), ReadoutSettings(delta_t=10, n_combinations=10))
    np.testing.assert_array_equal(curve.mean, 1.0)
    np.testing.assert_array_equal(curve.std, 0.0)
    assert curve.per_combination.shape == (4, 4)  # all comb(4, 1) held-out states, L = 4
    assert curve.held_out.shape == (4, 1)


def test_identical_classes_give_exactly_chance() -> None:
    # Every class has the same trials: any classifier is right for exactly 1 of the n copies.
    one = np.random.default_rng(0).normal(size=(1, 4, 3, 30, 4))
    rec = np.repeat(one, 3, axis=0)
    curve = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4))
    np.testing.assert_allclose(curve.mean, 1 / 3)


def test_class_independent_noise_gives_accuracy_near_chance() -> None:
    rec = np.random.default_rng(1).normal(size=(4, 6, 5, 40, 3))
    curve = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=15))
    assert abs(curve.mean.mean() - 0.25) < 0.06


def test_same_seed_same_curve_and_parallel_equals_serial() -> None:
    rec = synthetic_recordings(3, 4, 3, 60, 6, f_s=60.0, seed=2)
    a = accuracy_curve(rec, ReadoutSettings(n_combinations=3, seed=5))
    b = accuracy_curve(rec, ReadoutSettings(n_combinations=3, seed=5, n_jobs=2))
    np.testing.assert_array_equal(a.per_combination, b.per_combination)
    np.testing.assert_array_equal(a.held_out, b.held_out)


# ---------------------------------------------------------------------------------------------
# Continuous companions: true-class probability and cross-entropy


def test_curve_fields_and_their_summaries() -> None:
    curve = accuracy_curve(_separable(), ReadoutSettings(delta_t=10, n_combinations=4))
    assert AccuracyCurve._fields[-2:] == (
        "probability_per_combination",
        "cross_entropy_bits_per_combination",
    )
    assert curve.probability_per_combination.shape == curve.per_combination.shape == (4, 4)
    assert curve.cross_entropy_bits_per_combination.shape == (4, 4)
    np.testing.assert_allclose(curve.probability, curve.probability_per_combination.mean(axis=0))
    np.testing.assert_allclose(
        curve.cross_entropy_bits, curve.cross_entropy_bits_per_combination.mean(axis=0)
    )
    np.testing.assert_allclose(
        curve.information_bits(3), np.maximum(0.0, math.log2(3) - curve.cross_entropy_bits)
    )


def test_separable_classes_large_c_give_full_information_and_certainty() -> None:
    rec = _separable()
    sharp = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4, C=1e4))
    np.testing.assert_array_equal(sharp.mean, 1.0)
    assert sharp.probability.min() > 0.999
    np.testing.assert_allclose(sharp.information_bits(3), math.log2(3), atol=2e-3)
    # At C = 1 the accuracy is saturated too, the continuous scores are not.
    soft = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4, C=1.0))
    np.testing.assert_array_equal(soft.mean, 1.0)
    assert soft.probability.max() < 0.98
    assert np.all(soft.information_bits(3) < sharp.information_bits(3) - 0.03)


def test_identical_classes_give_probability_exactly_one_over_k_and_no_information() -> None:
    # The K copies of a trial get the same K probabilities, one per true class: their mean
    # is 1 / K, and the mean of -log2 is >= log2 K (Jensen).
    one = np.random.default_rng(0).normal(size=(1, 4, 3, 30, 4))
    curve = accuracy_curve(np.repeat(one, 3, axis=0), ReadoutSettings(delta_t=10, n_combinations=4))
    np.testing.assert_allclose(curve.probability_per_combination, 1 / 3, atol=1e-12)
    assert np.all(curve.cross_entropy_bits_per_combination >= math.log2(3) - 1e-12)
    np.testing.assert_array_equal(curve.information_bits(3), 0.0)


def test_class_independent_noise_gives_chance_probability_and_floored_information() -> None:
    rec = np.random.default_rng(1).normal(size=(4, 6, 5, 40, 3))
    curve = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=15))
    np.testing.assert_allclose(curve.probability, 0.25, atol=0.02)
    assert np.all(curve.cross_entropy_bits > 2.0)  # worse than the uniform guess ...
    np.testing.assert_array_equal(curve.information_bits(4), 0.0)  # ... floored, not negative


def test_true_class_scores_are_stable_and_match_the_softmax() -> None:
    rng = np.random.default_rng(8)
    scores = 3.0 * rng.normal(size=(50, 4))
    y = rng.integers(0, 4, size=50)
    p = np.exp(scores) / np.exp(scores).sum(axis=1, keepdims=True)
    prob, bits = true_class_scores(scores, y)
    assert prob == pytest.approx(p[np.arange(50), y].mean(), rel=1e-12)
    assert bits == pytest.approx(-np.log2(p[np.arange(50), y]).mean(), rel=1e-12)
    # A confidently wrong trial: p(true) = e^-1000 underflows, its cross-entropy does not.
    prob, bits = true_class_scores(np.array([[1000.0, 0.0, 0.0]]), np.array([1]))
    assert prob == 0.0
    assert bits == pytest.approx(1000.0 / math.log(2.0), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Fast path against the slow, obvious reference


def test_fast_probability_and_cross_entropy_match_sklearn_reference(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rec = synthetic_recordings(4, 4, 3, 60, 19, f_s=60.0, seed=7)  # d up to 114 > n = 36
    kw = {"delta_t": 10, "n_combinations": 4, "seed": 0, "tol": 1e-8, "max_iter": 20_000}
    fast = accuracy_curve(rec, ReadoutSettings(**kw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        slow = reference_accuracy_curve(rec, ReadoutSettings(**kw))
    np.testing.assert_array_equal(fast.per_combination, slow.per_combination)
    assert np.ptp(slow.probability_per_combination) > 0.3  # far from constant: a real check
    # The fast curve's float32 inner products limit the agreement (~2e-4 here) ...
    np.testing.assert_allclose(fast.probability_per_combination, slow.probability_per_combination, atol=1e-3)
    np.testing.assert_allclose(
        fast.cross_entropy_bits_per_combination, slow.cross_entropy_bits_per_combination, atol=1e-2
    )
    # ... in float64 the two optima are the same.
    monkeypatch.setattr(solver_module, "CURVE_DTYPE", np.float64)
    exact = accuracy_curve(rec, ReadoutSettings(**kw))
    np.testing.assert_allclose(exact.probability_per_combination, slow.probability_per_combination, atol=1e-5)
    np.testing.assert_allclose(
        exact.cross_entropy_bits_per_combination,
        slow.cross_entropy_bits_per_combination,
        atol=1e-4,
    )


def test_fast_curve_equals_sklearn_reference_when_both_converge() -> None:
    rec = synthetic_recordings(4, 4, 4, 60, 19, f_s=60.0, seed=3)  # d up to 114 > n = 48
    kw = {"delta_t": 10, "n_combinations": 4, "seed": 0, "tol": 1e-8, "max_iter": 20_000}
    fast = accuracy_curve(rec, ReadoutSettings(**kw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        slow = reference_accuracy_curve(rec, ReadoutSettings(**kw))
    np.testing.assert_array_equal(fast.per_combination, slow.per_combination)


def test_fast_curve_within_0_01_of_sklearn_reference_at_default_settings() -> None:
    rec = synthetic_recordings(5, 5, 6, 100, 19, f_s=100.0, seed=0)
    fast = accuracy_curve(rec, ReadoutSettings(n_combinations=5))
    slow = reference_accuracy_curve(rec, ReadoutSettings(n_combinations=5))
    assert np.max(np.abs(fast.mean - slow.mean)) <= 0.01
    assert fast.mean.max() > 0.8  # a meaningful comparison, far above chance (0.2)


def test_max_nodes_limits_the_features_like_the_reference() -> None:
    rec = synthetic_recordings(3, 3, 3, 50, 4, f_s=50.0, seed=4)
    kw = {"delta_t": 10, "n_combinations": 3, "tol": 1e-9, "max_iter": 20_000, "max_nodes": 2}
    fast = accuracy_curve(rec, ReadoutSettings(**kw))
    slow = reference_accuracy_curve(rec, ReadoutSettings(**kw))
    np.testing.assert_array_equal(fast.per_combination, slow.per_combination)


def test_benchmark_reports_times_and_difference() -> None:
    rec = synthetic_recordings(3, 3, 2, 40, 4, f_s=40.0, seed=5)
    out = benchmark_readout(rec, ReadoutSettings(n_combinations=2, n_jobs=1))
    assert set(out) >= {
        "seconds_readout",
        "seconds_readout_reference",
        "accuracy_difference_vs_reference",
    }
    assert out["seconds_readout"] > 0 and out["seconds_readout_reference"] > 0
    assert 0 <= out["accuracy_difference_vs_reference"] <= 1
    quick = benchmark_readout(rec, ReadoutSettings(n_combinations=2, n_jobs=1), reference=False)
    assert math.isnan(quick["seconds_readout_reference"])


def test_accuracy_curve_refuses_bad_recordings() -> None:
    with pytest.raises(ValueError, match="expected \\(n_class, n_initial_state, n_period"):
        accuracy_curve(np.zeros((2, 3, 40, 5)))
    with pytest.raises(ValueError, match=r"n_train = 3: must be in \[1, 2\]"):
        accuracy_curve(_separable(n_state=3), ReadoutSettings(n_train=3))
    bad = _separable()
    bad[0, 0, 0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="recordings contain NaN or infinity"):
        accuracy_curve(bad)


def test_fits_that_stop_at_max_iter_are_reported_once() -> None:
    rec = synthetic_recordings(3, 3, 2, 40, 4, f_s=40.0, seed=6)
    with pytest.warns(ConvergenceWarning, match=r"of 12 softmax fits stopped at max_iter = 1 "):
        accuracy_curve(rec, ReadoutSettings(n_combinations=3, max_iter=1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reference_accuracy_curve(rec, ReadoutSettings(n_combinations=3, max_iter=1))
    assert [str(w.message) for w in caught] == [
        "12 of 12 softmax fits stopped at max_iter = 1 before reaching tol; raise max_iter"
    ]


def test_one_delta_t_check_for_the_readout_the_real_time_readout_and_the_metrics() -> None:
    from codesign.readout.realtime import window_nodes
    from codesign.score.metrics import haptic_memory_indices

    message = "delta_t = 0: must be an integer >= 1 (samples)"
    for call in (
        lambda: node_indices(10, 0),
        lambda: window_nodes(10, 0),
        lambda: haptic_memory_indices(1.0, 0, 700.0),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            call()
    with pytest.raises(ValueError, match=r"delta_t = 2.5: must be an integer"):
        node_indices(10, 2.5)  # type: ignore[arg-type]


def test_kernel_basis_is_the_kernel_route_of_orthogonal_basis() -> None:
    rng = np.random.default_rng(3)
    x = rng.standard_normal((12, 30))
    x -= x.mean(axis=0)
    z, lam, v, q_scaled = solver_module.orthogonal_basis(x)  # d > n: the kernel route
    z2, lam2, v2, q2 = solver_module.kernel_basis(x @ x.T)
    assert v is None and v2 is None
    np.testing.assert_array_equal(lam, lam2)
    np.testing.assert_array_equal(z, z2)
    np.testing.assert_array_equal(q_scaled, q2)
    np.testing.assert_allclose(z.T @ z, np.diag(lam), atol=1e-9 * lam.max())
    assert lam.size == 11  # centered: rank n - 1


def test_fit_node_sets_same_numbers_with_and_without_coefficients() -> None:
    """The kernel route copies a node set's features only for the coefficients: asking for them
    must not change a prediction or a score."""
    rec = synthetic_recordings(3, 3, 2, 60, 5, f_s=60.0, seed=8)
    bank = rec[:, :, :, ::4, :]  # 15 nodes x 5 channels: 75 > 8 training trials from node 2 on
    x_train = bank[:, :2].reshape(-1, *bank.shape[3:])
    x_test = bank[:, 2:].reshape(-1, *bank.shape[3:])
    y_train = np.repeat(np.arange(3), 4)
    y_test = np.repeat(np.arange(3), 2)
    sets = [np.arange(i + 1) for i in range(bank.shape[3])]
    args = (x_train, y_train, 3, sets, x_test, 1.0, 1e-6, 1000)
    lean = solver_module.fit_node_sets(*args, y_test=y_test)
    full = solver_module.fit_node_sets(*args, return_coef=True, y_test=y_test)
    np.testing.assert_array_equal(lean.predictions, full.predictions)
    np.testing.assert_array_equal(lean.cross_entropy_bits, full.cross_entropy_bits)
    np.testing.assert_array_equal(lean.n_iter, full.n_iter)
    # The coefficients reproduce the test predictions (standardized features, node-major).
    xs_test = (x_test - full.mean) / full.scale
    for i, nodes in enumerate(sets):
        scores = xs_test[:, nodes, :].reshape(len(y_test), -1) @ full.coefs[i] + full.intercepts[i]
        np.testing.assert_array_equal(np.argmax(scores, axis=1), full.predictions[i])


def test_benchmark_exact_reports_the_distance_to_the_optimum() -> None:
    rec = synthetic_recordings(3, 3, 2, 40, 4, f_s=40.0, seed=5)
    out = benchmark_readout(rec, ReadoutSettings(n_combinations=2, n_jobs=1), exact=True)
    assert out["seconds_readout_exact"] > 0
    for key in ("accuracy_difference_vs_exact", "reference_difference_vs_exact"):
        assert 0 <= out[key] <= 1
    # The triangle inequality between the three curves (max over the intervals).
    assert out["accuracy_difference_vs_reference"] <= (
        out["accuracy_difference_vs_exact"] + out["reference_difference_vs_exact"] + 1e-12
    )
    assert "reference_difference_vs_exact" not in benchmark_readout(
        rec, ReadoutSettings(n_combinations=2, n_jobs=1), reference=False, exact=True
    )


# ---------------------------------------------------------------------------------------------
# Samples per interval (interval_samples)


def test_interval_samples_keep_the_samples_they_name() -> None:
    from codesign.readout.accuracy import interval_offsets, sample_indices, samples_per_interval

    assert [samples_per_interval(v, 10) for v in ("last", "all", 1, 3, 10)] == [1, 10, 1, 3, 10]
    np.testing.assert_array_equal(interval_offsets(10, 3), [6, 3, 0])
    np.testing.assert_array_equal(sample_indices(35, 10), node_indices(35, 10))  # "last"
    np.testing.assert_array_equal(sample_indices(35, 10, "all"), np.arange(31))  # 0 .. (L - 1) Delta t
    np.testing.assert_array_equal(sample_indices(35, 10, 2), [0, 5, 10, 15, 20, 25, 30])
    np.testing.assert_array_equal(sample_indices(35, 10, 3), [0, 4, 7, 10, 14, 17, 20, 24, 27, 30])
    t = np.arange(35)[:, None]
    x = (100 * t + np.arange(2)[None, :]).astype(float)  # value = 100 * sample + channel
    np.testing.assert_array_equal(
        multiplex_features(x, 0, ReadoutSettings(10, interval_samples="all")), [0, 1]
    )
    all_2 = multiplex_features(
        x, 2, ReadoutSettings(10, interval_samples="all")
    )  # x([0, 20]): 21 samples x 2 channels
    np.testing.assert_array_equal(all_2, (100 * np.arange(21)[:, None] + np.arange(2)).ravel())
    # The latest 2 intervals: samples 11 ... 30, a window of 2 Delta t.
    np.testing.assert_array_equal(
        multiplex_features(x, 3, ReadoutSettings(10, max_nodes=2, interval_samples="all"))[::2],
        100 * np.arange(11, 31),
    )
    np.testing.assert_array_equal(
        multiplex_features(x, 3, ReadoutSettings(10, max_nodes=2, interval_samples=2))[::2],
        [1500, 2000, 2500, 3000],
    )


def _between_boundaries(n_class: int = 3, n_state: int = 4, n_period: int = 3) -> np.ndarray:
    """Recordings whose class shows only at samples 5, 15, 25, ... (between the interval
    boundaries of Delta t = 10): every other sample is the same for every class."""
    rng = np.random.default_rng(0)
    rec = np.repeat(rng.normal(size=(1, n_state, n_period, 40, 3)), n_class, axis=0)
    level = np.arange(n_class)[:, None, None, None, None]
    rec[:, :, :, 5::10, :] = level + 0.01 * rng.normal(size=rec[:, :, :, 5::10, :].shape)
    return rec


def test_interval_samples_see_the_class_only_where_they_keep_its_samples() -> None:
    # Known answers: the boundaries alone ("last", and 3 samples per interval: 4, 7, 10) are the
    # same for every class, so exactly chance; "all" and 2 per interval (5, 10) hold sample 5
    # from interval 1 on, so every held-out period is recognised there.
    rec = _between_boundaries()
    for setting, expected in (
        ("last", [1 / 3] * 4),
        (3, [1 / 3] * 4),
        ("all", [1 / 3, 1, 1, 1]),
        (2, [1 / 3, 1, 1, 1]),
    ):
        curve = accuracy_curve(rec, ReadoutSettings(delta_t=10, n_combinations=4, interval_samples=setting))
        np.testing.assert_allclose(curve.mean, expected, err_msg=str(setting))


def test_last_is_the_readout_on_the_boundary_samples_number_for_number() -> None:
    # The readout before interval_samples existed: virtual node k = sample k Delta t, model i on
    # nodes 0 .. i. "last" (the default) and 1 give exactly its numbers.
    from codesign.readout.accuracy import accuracy_curve_from_bank

    rec = synthetic_recordings(3, 4, 3, 60, 6, f_s=60.0, seed=2)
    nodes = node_indices(60, 10)
    before = accuracy_curve_from_bank(
        np.ascontiguousarray(rec[:, :, :, nodes, :]),
        [np.arange(i + 1) for i in range(nodes.size)],
        ReadoutSettings(n_combinations=3, seed=5),
    )
    for setting in ({}, {"interval_samples": "last"}, {"interval_samples": 1}):
        now = accuracy_curve(rec, ReadoutSettings(n_combinations=3, seed=5, **setting))
        for a, b in zip(before, now, strict=True):
            np.testing.assert_array_equal(a, b)


def test_all_samples_match_the_sklearn_reference_on_the_same_features() -> None:
    rec = synthetic_recordings(3, 3, 3, 30, 3, f_s=30.0, seed=4)
    kw = {"delta_t": 5, "n_combinations": 3, "tol": 1e-9, "max_iter": 20_000, "interval_samples": "all"}
    fast = accuracy_curve(rec, ReadoutSettings(**kw))
    slow = reference_accuracy_curve(rec, ReadoutSettings(**kw))
    np.testing.assert_array_equal(fast.per_combination, slow.per_combination)
    np.testing.assert_allclose(fast.probability_per_combination, slow.probability_per_combination, atol=1e-4)


def test_bad_interval_samples_are_refused_with_what_is_allowed() -> None:
    allowed = "'last', 'all' or an integer in [1, 10] (samples kept per interval of delta_t = 10)"
    for bad, shown in (("every", "'every'"), (0, "0"), (11, "11"), (True, "True"), (2.0, "2.0")):
        with pytest.raises(ValueError) as info:
            samples_per_interval(bad, 10)
        assert str(info.value) == f"interval_samples = {shown}: must be {allowed}"
        with pytest.raises(SpecError) as info:
            ReadoutSettings(delta_t=10, interval_samples=bad)
        assert str(info.value) == f"readout: interval_samples = {shown}: expected {allowed}"


def test_the_readout_refuses_to_allocate_past_the_memory_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    from codesign.exceptions import ResourceLimitError
    from codesign.readout.accuracy import readout_memory_bytes

    # 36 trials (27 train) x 31 nodes x 5 channels, one job: the bank and one job's copies.
    bank = 8 * 36 * 31 * 5
    assert readout_memory_bytes(36, 27, 31, 5, 1) == bank + 3 * bank + 8 * (3 * 27 * 27 + 9 * 27)
    monkeypatch.setenv("CODESIGN_MEMORY_LIMIT_BYTES", "100000")
    rec = _separable()  # (3, 4, 3, 40, 5)
    accuracy_curve(rec, ReadoutSettings(delta_t=10, n_jobs=1))  # 4 nodes: 42 kB
    with pytest.raises(ResourceLimitError) as info:
        accuracy_curve(rec, ReadoutSettings(delta_t=10, n_jobs=1, interval_samples="all"))
    assert str(info.value) == (
        "the readout (interval_samples = 'all') needs about 198 kB of memory (36 trials (27 train) x "
        "31 virtual nodes x 5 channels, 1 jobs); the limit is 100 kB (CODESIGN_MEMORY_LIMIT_BYTES)"
    )


# ---------------------------------------------------------------------------------------------
# The readout's settings, one object


def test_readout_settings_defaults_are_the_readouts_own() -> None:
    from codesign.readout import (
        DEFAULT_C,
        DEFAULT_DELTA_T,
        DEFAULT_INTERVAL_SAMPLES,
        DEFAULT_MAX_ITER,
        DEFAULT_N_COMBINATIONS,
        DEFAULT_TOL,
        REFERENCE_MAX_ITER,
        REFERENCE_TOL,
    )

    assert DEFAULT_READOUT_SETTINGS == ReadoutSettings(
        delta_t=DEFAULT_DELTA_T,
        n_train=None,
        n_combinations=DEFAULT_N_COMBINATIONS,
        seed=0,
        C=DEFAULT_C,
        tol=DEFAULT_TOL,
        max_iter=DEFAULT_MAX_ITER,
        max_nodes=None,
        n_jobs=1,
        interval_samples=DEFAULT_INTERVAL_SAMPLES,
    )
    # The reference's tolerance is the default one: the default settings read out the reference
    # as it read out before it took settings.
    assert (DEFAULT_TOL, DEFAULT_MAX_ITER) == (REFERENCE_TOL, REFERENCE_MAX_ITER)
    with pytest.raises(AttributeError):
        DEFAULT_READOUT_SETTINGS.C = 2.0  # type: ignore[misc]  # frozen: replace() makes another


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"delta_t": 0}, "readout: delta_t = 0: expected an integer >= 1 [samples]"),
        ({"delta_t": 2.5}, "readout: delta_t = 2.5: expected an integer >= 1 [samples]"),
        ({"delta_t": True}, "readout: delta_t = True: expected an integer >= 1 [samples]"),
        (
            {"n_train": 0},
            "readout: n_train = 0: expected None (80 % of the initial states) or an integer >= 1",
        ),
        ({"n_combinations": 0}, "readout: n_combinations = 0: expected an integer >= 1"),
        ({"seed": -1}, "readout: seed = -1: expected an integer >= 0"),
        ({"C": 0.0}, "readout: C = 0.0: expected a finite number > 0"),
        ({"C": float("inf")}, "readout: C = inf: expected a finite number > 0"),
        ({"C": "1"}, "readout: C = '1': expected a finite number > 0"),
        ({"tol": -1e-4}, "readout: tol = -0.0001: expected a finite number > 0"),
        ({"max_iter": 0}, "readout: max_iter = 0: expected an integer >= 1"),
        ({"max_nodes": 0}, "readout: max_nodes = 0: expected None (every interval) or an integer >= 1"),
        ({"n_jobs": 0}, "readout: n_jobs = 0: expected None (1), -1 (every CPU) or an integer >= 1"),
        ({"n_jobs": -2}, "readout: n_jobs = -2: expected None (1), -1 (every CPU) or an integer >= 1"),
        ({"n_jobs": -1.0}, "readout: n_jobs = -1.0: expected None (1), -1 (every CPU) or an integer >= 1"),
        (
            {"delta_t": 5, "interval_samples": 6},
            "readout: interval_samples = 6: expected 'last', 'all' or an integer in [1, 5] "
            "(samples kept per interval of delta_t = 5)",
        ),
    ],
)
def test_readout_settings_refuse_a_bad_field_naming_it_and_what_is_allowed(
    changes: dict, message: str
) -> None:
    with pytest.raises(SpecError) as info:
        ReadoutSettings(**changes)
    assert str(info.value) == message
    assert info.value.source == "readout"
    with pytest.raises(SpecError, match=re.escape(message)):  # replace() checks alike
        dataclasses.replace(DEFAULT_READOUT_SETTINGS, **changes)


def test_readout_settings_accept_numpy_numbers_and_the_optional_fields() -> None:
    ok = ReadoutSettings(delta_t=np.int64(5), n_train=None, C=np.float64(0.5), n_jobs=None, max_nodes=3)
    assert ok.delta_t == 5 and ok.max_nodes == 3
    assert ReadoutSettings(n_jobs=-1, interval_samples="all").n_jobs == -1


def test_one_changed_setting_changes_the_curve_as_the_loose_setting_did() -> None:
    # replace() is how a caller changes one setting: the same numbers as settings built whole.
    rec = synthetic_recordings(3, 4, 3, 60, 6, f_s=60.0, seed=2)
    base = ReadoutSettings(n_combinations=3, seed=5)
    a = accuracy_curve(rec, dataclasses.replace(base, C=1e3))
    b = accuracy_curve(rec, ReadoutSettings(n_combinations=3, seed=5, C=1e3))
    np.testing.assert_array_equal(a.cross_entropy_bits_per_combination, b.cross_entropy_bits_per_combination)
    assert not np.array_equal(
        a.cross_entropy_bits_per_combination, accuracy_curve(rec, base).cross_entropy_bits_per_combination
    )
