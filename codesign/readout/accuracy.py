"""Readout of the physical reservoir: time multiplexing and the accuracy curve.

Paper: section "Accuracy Curve" (eq. ``from_zero_to_it`` and eq. ``accuracy``). The softmax classifier
itself (the supporting information's section "Softmax Classifier") is
:mod:`codesign.readout.solver`; its estimator :class:`SoftmaxReadout` is importable from here.

Recordings are float arrays of shape ``(n_class, n_initial_state, n_period, n_sample,
n_channel)``: ``n_sample = T f_s`` samples per pecking period, channels are the 17 joint angles
[rad] and then the 2 beak force components [N]; washout periods are already discarded. The
label of a trial is its class index. Every readout call takes its settings whole, one
:class:`codesign.readout.settings.ReadoutSettings` (``delta_t``, ``interval_samples``,
``n_train``, ``C``, ...).

Time multiplexing (the feature vector of ``x([0, i Delta t])``)
-----------------------------------------------------------------
A period is cut into ``L = ceil(n_sample / Delta t)`` intervals; interval ``i`` (``i = 0 .. L -
1``) ends at its boundary, sample ``i Delta t`` of the period, i.e. at ``t_i = i Delta t / f_s``.
Model ``sigma_i`` is trained on the data accumulated over ``[0, i Delta t]``: the sensor vectors
(all channels) of the samples the readout keeps there, concatenated in time order (sample-major,
channel-minor), so it only sees data up to ``t_i`` (causal). Each kept sample is a *virtual
node*. ``interval_samples`` says how many samples of each interval are kept
(:func:`samples_per_interval`):

- ``"last"`` (the default, 1): the interval's last sample, its boundary ``i Delta t``. Model
  ``sigma_i`` has ``(i + 1) n_channel`` features (1330 for 70 intervals x 19 channels).
- ``"all"`` (``Delta t``): every sample of ``[0, i Delta t]``, ``(i Delta t + 1) n_channel``
  features (13129 at the last interval for T f_s = 700, Delta t = 10, 19 channels).
- an integer ``k`` in ``[1, Delta t]``: ``k`` evenly spaced samples of each interval, the last
  one at its boundary (samples ``i Delta t - floor(m Delta t / k)``, ``m = 0 .. k - 1``), so
  ``(i k + 1) n_channel`` features.

One period is one trial (eq. ``accuracy`` counts one prediction per period and interval) and its samples
are features, as in the time multiplexing of Nakajima et al. 2013. The paper's storage sentences
("the T f_s = 750 points of the data are stored") read as ``"all"``; the default stays
``"last"`` because its text does not settle it (``docs/interval_samples/README.md``). ``p(0)``
uses the sample at the period start alone. The paper's ``i = L`` would be the first sample of
the next period and is left out. Every feature is standardized with the mean and standard
deviation of the training trials only (constant features get scale 1, as in scikit-learn's
``StandardScaler``).

Cost: the solver works in the span of the training trials (its kernel route once there are
more features than trials), so its size is set by the trials; ``"all"`` adds the kernel
updates of ``Delta t`` times the virtual nodes and a node bank ``Delta t`` times larger
(:func:`readout_memory_bytes`).

Beyond accuracy
---------------
The same held-out scores also give, per interval, the mean softmax probability of the true
class and the mean cross-entropy ``-log2 p(true class)`` [bit] (fields of
:class:`AccuracyCurve`): continuous companions of ``p(i)`` that keep ranking readouts whose
accuracy has saturated at 1 (see :func:`codesign.score.metrics.score_curve`).

The fit
-------
Each interval's model is a softmax regression solved by :mod:`codesign.readout.solver` (in an
orthogonal basis of the training data's span, warm-started from the previous interval); the
reference :func:`reference_accuracy_curve` fits scikit-learn's ``LogisticRegression`` instead,
to the same optimum.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from joblib import Parallel, delayed
from numpy.typing import ArrayLike, NDArray
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import threadpool_limits

from codesign.readout.settings import (
    DEFAULT_DELTA_T,
    DEFAULT_INTERVAL_SAMPLES,
    DEFAULT_READOUT_SETTINGS,
    IntervalSamples,
    ReadoutSettings,
    check_delta_t,
    samples_per_interval,
)
from codesign.readout.solver import (
    check_recordings,
    fit_node_sets,
)

__all__ = [
    "REFERENCE_MAX_ITER",
    "REFERENCE_TOL",
    "AccuracyCurve",
    "accuracy_curve",
    "accuracy_curve_from_bank",
    "check_delta_t",
    "check_readout_memory",
    "information_bits",
    "kept_samples",
    "multiplex_features",
    "node_indices",
    "node_sets_in_windows",
    "readout_memory_bytes",
    "reference_accuracy_curve",
    "reference_accuracy_curve_counted",
    "sample_indices",
    "samples_per_interval",
]

REFERENCE_TOL = 1e-4  # scikit-learn's default
REFERENCE_MAX_ITER = 1000  # scikit-learn's 100 stops far from the optimum on this problem

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


# ---------------------------------------------------------------------------------------------
# Time multiplexing


def interval_offsets(
    delta_t: int = DEFAULT_DELTA_T, interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES
) -> IntArray:
    """How many samples before an interval's boundary the kept samples of that interval lie,
    oldest first: ``floor(m Delta t / k)`` for ``m = k - 1 .. 0`` (``k`` from
    :func:`samples_per_interval`), so ``(k,)`` descending to 0 (``[0]`` for ``"last"``,
    ``Delta t - 1 .. 0`` for ``"all"``)."""
    k = samples_per_interval(interval_samples, delta_t)
    return (np.arange(k - 1, -1, -1, dtype=np.int64) * int(delta_t)) // k


def kept_samples(
    first: int,
    last: int,
    delta_t: int = DEFAULT_DELTA_T,
    interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES,
) -> IntArray:
    """The samples the readout keeps between ``first`` and ``last`` (both included), ascending.

    Positions are relative to a period start and may be negative (the previous period, for the
    windows of :mod:`codesign.readout.realtime`): every ``j Delta t - o`` for an integer ``j``
    and ``o`` in :func:`interval_offsets`.
    """
    offsets = interval_offsets(delta_t, interval_samples)
    d = int(delta_t)
    j = np.arange(first // d, last // d + 2, dtype=np.int64)
    every = (j[:, None] * d - offsets[None, :]).ravel()  # ascending: offsets < Delta t
    picked: IntArray = every[(every >= first) & (every <= last)]
    return picked


def sample_indices(
    n_sample: int,
    delta_t: int = DEFAULT_DELTA_T,
    interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES,
) -> IntArray:
    """The samples of one period that the accuracy curve's virtual nodes hold, ascending.

    Sample 0 (interval 0 is the period's first sample alone), then the kept samples of each
    interval ``((j - 1) Delta t, j Delta t]``, ``j = 1 .. L - 1``: ``1 + (L - 1) k`` samples
    (:func:`node_indices` for ``"last"``; ``0 .. (L - 1) Delta t`` for ``"all"``).
    """
    nodes = node_indices(n_sample, delta_t)
    return kept_samples(0, int(nodes[-1]), delta_t, interval_samples)


def node_indices(n_sample: int, delta_t: int = DEFAULT_DELTA_T) -> IntArray:
    """Sample indices of the virtual nodes of one period: ``0, Delta t, 2 Delta t, ...``.

    ``L = ceil(n_sample / Delta t)`` nodes; node ``i`` is at ``t_i = i Delta t / f_s`` [s].
    """
    check_delta_t(delta_t)
    if n_sample < 1:
        raise ValueError(f"n_sample = {n_sample}: must be >= 1")
    return np.arange(0, n_sample, delta_t, dtype=np.int64)


def multiplex_features(
    x: ArrayLike, i: int, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> FloatArray:
    """Feature vector of ``x([0, i Delta t])`` by time multiplexing (eq. ``from_zero_to_it``).

    ``x`` is ``(..., n_sample, n_channel)`` (one period per trial). Returns
    ``(..., n_node * n_channel)``: the sensor vectors of the kept samples
    (``settings.interval_samples``, :func:`sample_indices`) up to sample ``i Delta t``,
    concatenated in time order (``n_node = i k + 1``); with ``settings.max_nodes`` only those of
    the latest ``max_nodes`` intervals, samples ``(i - max_nodes) Delta t < s <= i Delta t``.
    Not standardized. Of ``settings`` only ``delta_t``, ``interval_samples`` and ``max_nodes``
    matter.
    """
    arr = np.asarray(x, dtype=float)
    nodes = node_indices(arr.shape[-2], settings.delta_t)
    if not 0 <= i < nodes.size:
        raise ValueError(f"i = {i}: must be in [0, {nodes.size - 1}] for {arr.shape[-2]} samples")
    samples = sample_indices(arr.shape[-2], settings.delta_t, settings.interval_samples)
    picked = arr[..., samples[_node_sets(samples, nodes.size, settings)[i]], :]
    return picked.reshape(*arr.shape[:-2], -1)


def _node_sets(samples: IntArray, n_interval: int, settings: ReadoutSettings) -> list[IntArray]:
    """Virtual nodes used by each interval's model: those of ``[0, i Delta t]``, or of the
    latest ``settings.max_nodes`` intervals (:func:`node_sets_in_windows` with ``max_nodes Delta t``)."""
    delta_t, max_nodes = settings.delta_t, settings.max_nodes
    window = None if max_nodes is None else max_nodes * int(delta_t)
    return node_sets_in_windows(samples, delta_t, n_interval, window)


def node_sets_in_windows(
    samples: IntArray, delta_t: int, n_interval: int, window: int | None = None
) -> list[IntArray]:
    """The virtual nodes of each interval's model, as indices into ``samples`` (the nodes'
    sample positions, ascending): model ``i`` (``i = 0 .. n_interval - 1``) takes those in
    ``(i Delta t - window, i Delta t]``, or with ``window`` None all up to ``i Delta t`` (the
    paper's accumulation)."""
    bounds = np.arange(n_interval, dtype=np.int64) * int(delta_t)
    hi = np.searchsorted(samples, bounds, side="right")
    lo = np.zeros_like(hi) if window is None else np.searchsorted(samples, bounds - window, side="right")
    return [np.arange(a, b) for a, b in zip(lo, hi, strict=True)]


def readout_memory_bytes(
    n_trial: int,
    n_train_trial: int,
    n_node: int,
    n_channel: int,
    n_jobs: int,
) -> int:
    """An upper estimate of the memory [bytes] the readout needs at its peak: the node bank
    ``(n_trial, n_node, n_channel)`` float64 and, in each of ``n_jobs`` parallel jobs (one per
    held-out combination at a time), its train and test split, their standardized copies and
    the trial kernels (``n_train_trial^2`` float64, three of them, and the test kernel).
    ``n_node`` is the virtual nodes of a trial (:func:`sample_indices`, or a real-time bank)."""
    bank = 8 * n_trial * n_node * n_channel
    n_test = n_trial - n_train_trial
    per_job = 3 * bank + 8 * (3 * n_train_trial * n_train_trial + n_test * n_train_trial)
    return bank + max(1, n_jobs) * per_job


def check_readout_memory(
    trials: tuple[int, int, int],
    n_node: int,
    n_channel: int,
    settings: ReadoutSettings,
    what: str,
) -> None:
    """Refuse a readout whose :func:`readout_memory_bytes` is above the memory limit
    (:func:`codesign.sim.simulate.check_memory`), before its bank is allocated.

    ``trials``: ``(n_class, n_initial_state, n_period)`` of the bank; ``n_node`` virtual nodes
    of ``n_channel`` channels per trial; of ``settings`` its ``n_train``, ``n_combinations`` and
    ``n_jobs`` matter; ``what`` names the readout in the message.

    Raises:
      ResourceLimitError: one line with the estimate, the trials, nodes, channels and jobs.
    """
    from codesign.sim.cpus import usable_cpus
    from codesign.sim.simulate import check_memory

    n_class, n_state, n_period = trials
    n_trial = n_class * n_state * n_period
    n_train_trial = n_class * _default_n_train(n_state, settings.n_train) * n_period
    n_jobs = settings.n_jobs
    jobs = min(usable_cpus() if n_jobs is None or n_jobs < 1 else n_jobs, settings.n_combinations)
    check_memory(
        readout_memory_bytes(n_trial, n_train_trial, n_node, n_channel, jobs),
        what,
        f"{n_trial} trials ({n_train_trial} train) x {n_node} virtual nodes x {n_channel} channels, "
        f"{jobs} jobs",
    )


# ---------------------------------------------------------------------------------------------
# The accuracy curve (eq. ``accuracy``) with generalization over initial states


def information_bits(cross_entropy_bits: ArrayLike, n_class: int) -> FloatArray | float:
    """Information [bit] the readout's held-out predictions carry about the class.

    ``cross_entropy_bits``: ``(...)`` held-out cross-entropy [bit] (mean of ``-log2 p(true
    class)``); ``n_class`` K. Returns ``(...)`` [bit] in ``[0, log2 K]`` (a float for a
    scalar): ``log2 K`` minus the cross-entropy, floored at 0 (a readout worse than the uniform
    guess carries no information, it does not carry negative information).
    """
    # I = max(0, log2 K - CE)
    if not (isinstance(n_class, int | np.integer) and n_class >= 1):
        raise ValueError(f"n_class = {n_class!r}: must be an integer >= 1")
    out = np.maximum(0.0, math.log2(n_class) - np.asarray(cross_entropy_bits, dtype=float))
    return float(out) if out.ndim == 0 else out


class AccuracyCurve(NamedTuple):
    """Accuracy curve p(i) (eq. ``accuracy``) over combinations of held-out initial states, and its
    continuous companions from the same held-out predictions.

    ``mean``, ``std``: ``(L,)``; ``per_combination``: ``(n_combination, L)``; ``held_out``:
    ``(n_combination, n_eval)`` indices of the initial states evaluated in each combination.
    ``probability_per_combination`` ``(n_combination, L)``: mean over the held-out trials of
    the softmax probability that model ``sigma_i`` gives the true class (in [0, 1]; 1 / K for
    a readout that knows nothing). ``cross_entropy_bits_per_combination`` ``(n_combination,
    L)``: mean over the held-out trials of ``-log2 p(true class)`` [bit], unclipped (a
    confidently wrong trial weighs a lot). Entry ``i`` belongs to the time
    ``t_i = i Delta t / f_s`` [s] of the period.
    """

    mean: FloatArray
    std: FloatArray
    per_combination: FloatArray
    held_out: IntArray
    probability_per_combination: FloatArray
    cross_entropy_bits_per_combination: FloatArray

    @property
    def probability(self) -> FloatArray:
        """``(L,)`` mean over combinations of the true-class probability."""
        mean: FloatArray = self.probability_per_combination.mean(axis=0)
        return mean

    @property
    def cross_entropy_bits(self) -> FloatArray:
        """``(L,)`` mean over combinations of the held-out cross-entropy [bit]."""
        mean: FloatArray = self.cross_entropy_bits_per_combination.mean(axis=0)
        return mean

    def information_bits(self, n_class: int) -> FloatArray:
        """``(L,)`` information [bit] about the class, ``max(0, log2 K - CE)`` of the mean
        cross-entropy (:func:`information_bits`), ``K = n_class``."""
        return np.asarray(information_bits(self.cross_entropy_bits, n_class), dtype=float)


def _make_curve(
    per: FloatArray, held: IntArray, probability: FloatArray, cross_entropy_bits: FloatArray
) -> AccuracyCurve:
    return AccuracyCurve(per.mean(axis=0), per.std(axis=0), per, held, probability, cross_entropy_bits)


def _default_n_train(n_initial_state: int, n_train: int | None) -> int:
    if n_initial_state < 2:
        raise ValueError(
            f"n_initial_state = {n_initial_state}: at least 2 are needed to hold one out",
        )
    if n_train is None:
        n_train = n_initial_state - max(1, n_initial_state // 5)
    if not 1 <= n_train < n_initial_state:
        raise ValueError(f"n_train = {n_train}: must be in [1, {n_initial_state - 1}]")
    return n_train


def held_out_combinations(
    n_initial_state: int,
    n_eval: int,
    n_combinations: int,
    seed: int,
) -> IntArray:
    """Seeded distinct combinations of held-out initial states, ``(n_comb, n_eval)``, sorted.

    All ``comb(n_initial_state, n_eval)`` of them when ``n_combinations`` is at least that many.
    """
    if n_combinations < 1:
        raise ValueError(f"n_combinations = {n_combinations}: must be >= 1")
    total = math.comb(n_initial_state, n_eval)
    rng = np.random.default_rng(seed)
    if total <= max(n_combinations, 100_000):
        every = np.array(list(itertools.combinations(range(n_initial_state), n_eval)))
        if n_combinations >= total:
            return every.astype(np.int64)
        pick = np.sort(rng.choice(total, size=n_combinations, replace=False))
        return every[pick].astype(np.int64)
    seen: set[tuple[int, ...]] = set()
    while len(seen) < n_combinations:
        seen.add(tuple(sorted(rng.choice(n_initial_state, n_eval, replace=False).tolist())))
    return np.array(sorted(seen), dtype=np.int64)


def _split(
    bank: FloatArray,
    held_out: IntArray,
) -> tuple[FloatArray, IntArray, FloatArray, IntArray]:
    """Trials of the kept and the held-out initial states.

    ``bank`` is ``(n_class, n_initial_state, n_period, n_node, n_channel)``; returns
    ``(x_train (n, n_node, n_channel), y_train, x_test, y_test)``.
    """
    n_class, n_state, n_period = bank.shape[:3]
    test_mask = np.zeros(n_state, dtype=bool)
    test_mask[held_out] = True

    def take(mask: NDArray[np.bool_]) -> tuple[FloatArray, IntArray]:
        part = bank[:, mask]
        labels = np.repeat(np.arange(n_class), part.shape[1] * n_period)
        return part.reshape(-1, *bank.shape[3:]), labels

    x_train, y_train = take(~test_mask)
    x_test, y_test = take(test_mask)
    return x_train, y_train, x_test, y_test


def _curve_one(
    bank: FloatArray,
    held_out: IntArray,
    node_sets: Sequence[IntArray],
    settings: ReadoutSettings,
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """On one held-out combination, per node set's model: the accuracy, the mean true-class
    probability and the mean cross-entropy [bit]; and how many fits stopped at ``max_iter``."""
    x_train, y_train, x_test, y_test = _split(bank, held_out)
    # Multithreaded BLAS is several times slower than one thread at these sizes (n ~ 600):
    # parallelism goes over combinations instead.
    with threadpool_limits(limits=1):
        fit = fit_node_sets(
            x_train,
            y_train,
            bank.shape[0],
            node_sets,
            x_test,
            settings.C,
            settings.tol,
            settings.max_iter,
            y_test=y_test,
        )
    hits = (np.asarray(fit.predictions) == y_test[None, :]).mean(axis=1)
    probability = np.asarray(fit.true_probability, dtype=float)
    cross_entropy = np.asarray(fit.cross_entropy_bits, dtype=float)
    return hits, probability, cross_entropy, int(np.sum(fit.n_iter >= settings.max_iter))


def _warn_not_converged(n_stopped: int, n_fit: int, max_iter: int) -> None:
    if n_stopped:
        warnings.warn(
            f"{n_stopped} of {n_fit} softmax fits stopped at max_iter = {max_iter} before "
            "reaching tol; raise max_iter",
            ConvergenceWarning,
            stacklevel=3,
        )


def accuracy_curve_from_bank(
    bank: FloatArray,
    node_sets: Sequence[IntArray],
    settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS,
) -> AccuracyCurve:
    """Accuracy curve of per-node-set models over held-out initial states, from a node bank.

    ``bank``: ``(n_class, n_initial_state, n_period, n_node, n_channel)`` virtual nodes of every
    trial; model ``i`` uses the nodes ``node_sets[i]`` (successive sets should overlap: growing
    as in :func:`accuracy_curve`, sliding as in
    :func:`codesign.readout.realtime.realtime_accuracy_curve`). Trials, combinations and the
    other settings as in :func:`accuracy_curve` (the bank and the node sets already hold
    ``settings.delta_t``, ``interval_samples`` and ``max_nodes``); entry ``i`` of the curve is
    model ``i``'s.
    """
    n_state = bank.shape[1]
    n_train = _default_n_train(n_state, settings.n_train)
    held = held_out_combinations(n_state, n_state - n_train, settings.n_combinations, settings.seed)
    if settings.n_jobs == 1 or held.shape[0] == 1:
        rows = [_curve_one(bank, h, node_sets, settings) for h in held]
    else:
        rows = Parallel(n_jobs=settings.n_jobs)(
            delayed(_curve_one)(bank, h, node_sets, settings) for h in held
        )
    per = np.asarray([row[0] for row in rows], dtype=float)
    probability = np.asarray([row[1] for row in rows], dtype=float)
    cross_entropy = np.asarray([row[2] for row in rows], dtype=float)
    _warn_not_converged(sum(row[3] for row in rows), per.size, settings.max_iter)
    return _make_curve(per, held, probability, cross_entropy)


def accuracy_curve(
    recordings: ArrayLike, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> AccuracyCurve:
    """Accuracy curve p(i) (eq. ``from_zero_to_it`` and eq. ``accuracy``), mean and std over held-out
    initial states.

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``. For each of
    ``settings.n_combinations`` seeded combinations, the softmax models ``sigma_i`` (``i = 0 ..
    L-1``, features as in :func:`multiplex_features`: the samples ``interval_samples`` keeps of
    each interval, see the module's docstring) are trained on every period of ``n_train``
    initial states (None: 80 %, at least one held out) and ``p(i)`` is the hit rate over every
    period of the others. ``max_nodes`` keeps only the latest ``max_nodes`` intervals (None:
    all, the paper's accumulation). ``n_jobs`` runs combinations in parallel (joblib; -1: all
    cores). Every setting is :class:`ReadoutSettings`'. Returns an :class:`AccuracyCurve` with
    ``L = ceil(n_sample / delta_t)`` entries.

    Raises:
      ValueError: bad recordings, or ``n_train`` not below the initial states.
      ResourceLimitError: the readout's memory (:func:`readout_memory_bytes`) is above the
        limit, checked before the bank is built.
    """
    arr = check_recordings(recordings)
    nodes = node_indices(arr.shape[3], settings.delta_t)
    samples = sample_indices(arr.shape[3], settings.delta_t, settings.interval_samples)
    check_readout_memory(
        arr.shape[:3],
        samples.size,
        arr.shape[4],
        settings,
        f"the readout (interval_samples = {settings.interval_samples!r})",
    )
    bank = np.ascontiguousarray(arr[:, :, :, samples, :])
    return accuracy_curve_from_bank(bank, _node_sets(samples, nodes.size, settings), settings)


def reference_accuracy_curve(
    recordings: ArrayLike, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> AccuracyCurve:
    """The slow, obvious accuracy curve: a plain scikit-learn pipeline per interval.

    Same trials, combinations and features as :func:`accuracy_curve`; for each interval
    ``StandardScaler`` then ``LogisticRegression(C=C, tol=tol, max_iter=max_iter)`` (lbfgs,
    multinomial) fitted from scratch, serially (``settings.n_jobs`` is not used). The default
    settings' ``tol`` and ``max_iter`` (1e-4, 1000) are also :data:`REFERENCE_TOL`
    (scikit-learn's) and :data:`REFERENCE_MAX_ITER` (raised from scikit-learn's 100 so that the
    reference is closer to the optimum), which a caller that changed them sets again with
    ``dataclasses.replace``; fits that still stop at ``max_iter`` are counted in one
    ``ConvergenceWarning`` instead of one each. The true-class probability and the cross-entropy come from
    ``predict_proba`` and ``predict_log_proba``. For 2 classes scikit-learn fits one binary model
    (another optimum than the symmetric softmax of :func:`accuracy_curve`); compare the two for
    3 classes or more.
    """
    curve, n_stopped = reference_accuracy_curve_counted(recordings, settings)
    _warn_not_converged(n_stopped, curve.per_combination.size, settings.max_iter)
    return curve


def reference_accuracy_curve_counted(
    recordings: ArrayLike, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> tuple[AccuracyCurve, int]:
    """:func:`reference_accuracy_curve` without the warning: the curve and the number of its
    scikit-learn fits that stopped at ``max_iter`` (out of ``curve.per_combination.size``)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    arr = check_recordings(recordings)
    n_state = arr.shape[1]
    n_train = _default_n_train(n_state, settings.n_train)
    held = held_out_combinations(n_state, n_state - n_train, settings.n_combinations, settings.seed)
    n_node = node_indices(arr.shape[3], settings.delta_t).size
    per = np.empty((held.shape[0], n_node))
    probability = np.empty_like(per)
    cross_entropy = np.empty_like(per)
    n_stopped = 0
    for row, h in enumerate(held):
        x_train, y_train, x_test, y_test = _split(arr, h)
        for i in range(n_node):
            model = make_pipeline(
                StandardScaler(),
                LogisticRegression(C=settings.C, tol=settings.tol, max_iter=settings.max_iter),
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                model.fit(multiplex_features(x_train, i, settings), y_train)
            n_stopped += int(model[-1].n_iter_.max() >= settings.max_iter)
            features = multiplex_features(x_test, i, settings)
            guess = model.predict(features)
            per[row, i] = np.mean(guess == y_test)
            # classes_ are 0 .. K - 1 (every class is in the training trials): column = label
            trials = np.arange(y_test.size)
            probability[row, i] = np.mean(model.predict_proba(features)[trials, y_test])
            log_p = model.predict_log_proba(features)[trials, y_test]
            cross_entropy[row, i] = -np.mean(log_p) / math.log(2.0)
    return _make_curve(per, held, probability, cross_entropy), n_stopped
