"""Metrics of the reservoir: pure functions from arrays to numbers or arrays.

Paper: eq. ``max_pi`` (learning performance), eq. ``memory`` (haptic memory), eq.
``esp_index`` (echo state property), section "Silhouette Coefficient" (separability), the
accuracy distribution over the body (section "Haptic Memory") and the supporting
information's combined objective LP x HM, with continuous companions (true-class
probability, information in bits) and standard errors over held-out combinations. No I/O, no
global state; every random piece takes a seed.

Shapes: accuracy curves are ``(..., L)`` with entry ``i`` at ``t_i = i Delta t / f_s`` [s]
(see :mod:`codesign.readout.accuracy`); recordings are ``(n_class, n_initial_state, n_period,
n_sample, n_channel)`` with the 17 joint angles [rad] first, then the 2 beak force
components [N].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits

from codesign.design.channels import SENSOR_CHANNELS, channel_groups, channel_names
from codesign.readout import DEFAULT_READOUT_SETTINGS, ReadoutSettings
from codesign.readout import accuracy as readout
from codesign.readout.accuracy import check_delta_t, information_bits

__all__ = [
    "ChannelSilhouette",
    "Scores",
    "accuracy_by_joint",
    "chance_level",
    "combine_draws",
    "esp_by_class",
    "esp_standard_error",
    "haptic_memory",
    "readout_effective_rank",
    "score_curve",
    "silhouette_by_channel",
    "spearman",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: The channel groups of a recording of every kind (codesign.design.channels): the joint angles
#: x_c2 ... x_c18, head to base (0 ... 16), and the beak force, tangential and vertical (17, 18).
_EVERY_GROUP = channel_groups(channel_names(SENSOR_CHANNELS))
JOINT_CHANNELS: tuple[int, ...] = tuple(_EVERY_GROUP["joints"])
FORCE_CHANNELS: tuple[int, ...] = tuple(_EVERY_GROUP["force"])


# ---------------------------------------------------------------------------------------------
# Accuracy curve summaries


def chance_level(n_class: int) -> float:
    """Accuracy of guessing, ``1 / n_class``."""
    if n_class < 1:
        raise ValueError(f"n_class = {n_class}: must be >= 1")
    return 1.0 / n_class


def learning_performance(p: ArrayLike) -> FloatArray | float:
    """Learning performance, the maximum of the accuracy curve.

    ``p``: ``(..., L)`` accuracy curve(s) p(i), dimensionless in [0, 1]. Returns ``(...)``
    (a float for one curve).
    """
    # eq. ``max_pi``: Accuracy = max_{0 <= i <= L} p(i)
    arr = np.asarray(p, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] == 0:
        raise ValueError(f"p has shape {arr.shape}: expected (..., L) with L >= 1")
    out = arr.max(axis=-1)
    return float(out) if out.ndim == 0 else out


def haptic_memory_indices(period_s: float, delta_t: int, f_s: float) -> IntArray:
    """Intervals ``i`` of the accuracy curve before the collision, ``0 <= t_i <= T / 4``.

    ``t_i = i Delta t / f_s`` [s], ``T = period_s`` [s], ``Delta t`` [samples], ``f_s`` [Hz].
    ``T f_s`` must be a whole number of samples; the test ``4 i Delta t <= T f_s`` is done in
    integers, so ``t_i = T / 4`` exactly is included. For T = 1 s, f_s = 700 Hz and
    Delta t = 10: i = 0 .. 17 (t_17 = 0.243 s; t_18 = 0.257 s is after T / 4).
    """
    n_sample = _samples_per_period(period_s, f_s)
    check_delta_t(delta_t)
    return np.arange(n_sample // (4 * int(delta_t)) + 1, dtype=np.int64)


def haptic_memory(p: ArrayLike, period_s: float, delta_t: int, f_s: float) -> FloatArray | float:
    """Haptic memory, the mean accuracy over the data before the collision (0 <= t <= T/4).

    ``p``: ``(..., L)`` accuracy curve(s); ``period_s`` T [s]; ``delta_t`` [samples];
    ``f_s`` [Hz]. Averages ``p(i)`` over :func:`haptic_memory_indices`. Returns ``(...)``.
    """
    # eq. ``memory``: Accuracy = (1/L) sum_{i=0}^{L} p(i), L = T f_s / (4 Delta t). The paper's
    # sum has L + 1 terms over 1/L; its text says "the average value", so this is the mean
    # over the L + 1 intervals i = 0 .. floor(T f_s / (4 Delta t)).
    arr = np.asarray(p, dtype=float)
    idx = haptic_memory_indices(period_s, delta_t, f_s)
    if arr.ndim == 0 or arr.shape[-1] <= idx[-1]:
        raise ValueError(
            f"p has shape {arr.shape}: the first quarter needs at least {idx[-1] + 1} intervals",
        )
    out = arr[..., idx].mean(axis=-1)
    return float(out) if out.ndim == 0 else out


def objective(lp: ArrayLike, hm: ArrayLike) -> FloatArray | float:
    """Combined objective of the supporting information, element-wise ``LP x HM``."""
    out = np.asarray(lp, dtype=float) * np.asarray(hm, dtype=float)
    return float(out) if out.ndim == 0 else out


class Scores(NamedTuple):
    """Scores of one accuracy curve (or of several noise draws, :func:`combine_draws`).

    Accuracy based, dimensionless in [0, 1], saturating at 1: ``learning_performance`` (eq.
    ``max_pi``), ``haptic_memory`` (eq. ``memory``), ``objective`` = LP x HM. Their continuous
    companions from the same held-out predictions: ``learning_probability`` and
    ``haptic_probability`` (max and first-quarter mean of the mean true-class probability
    curve, in [0, 1], about 1 / K for a readout that knows nothing);
    ``learning_information_bits`` and ``haptic_information_bits``
    [bit] in [0, log2 K] (max and first-quarter mean of the information curve);
    ``information_objective`` = (learning / log2 K) x (haptic / log2 K), dimensionless in
    [0, 1]. Each ``*_se`` is the standard error of the score before it (same unit; NaN with
    a single held-out combination). ``probability_curve`` ``(L,)`` and
    ``information_curve_bits`` ``(L,)`` [bit] are the curves behind them.
    """

    learning_performance: float
    learning_performance_se: float
    haptic_memory: float
    haptic_memory_se: float
    objective: float
    objective_se: float
    learning_probability: float
    learning_probability_se: float
    haptic_probability: float
    haptic_probability_se: float
    learning_information_bits: float
    learning_information_bits_se: float
    haptic_information_bits: float
    haptic_information_bits_se: float
    information_objective: float
    information_objective_se: float
    probability_curve: FloatArray
    information_curve_bits: FloatArray


def _standard_error(values: FloatArray) -> float:
    """``std(ddof=1) / sqrt(n)`` of ``values (n,)``; NaN for ``n < 2``."""
    n = values.size
    if n < 2:
        return math.nan
    return float(np.std(values, ddof=1) / math.sqrt(n))


def _max_and_mean_scores(
    curve: FloatArray,
    per: FloatArray,
    idx: IntArray,
    period_s: float,
    delta_t: int,
    f_s: float,
) -> tuple[float, float, float, float, FloatArray, FloatArray]:
    """Max-type and first-quarter scores of ``curve (L,)`` with SEs from ``per (n_c, L)``.

    Also returns the per-combination values ``per[:, i*]`` and window means behind the SEs.
    """
    peak = int(np.argmax(curve))  # first arg max of the mean curve
    at_peak = per[:, peak]
    window = per[:, idx].mean(axis=1)
    best = float(learning_performance(curve))
    memory = float(haptic_memory(curve, period_s, delta_t, f_s))
    return (
        best,
        _standard_error(at_peak),
        memory,
        _standard_error(window),
        at_peak,
        window,
    )


def score_curve(
    curve: readout.AccuracyCurve,
    n_class: int,
    period_s: float,
    delta_t: int,
    f_s: float,
) -> Scores:
    """Accuracy scores, their continuous companions and standard errors of one curve.

    ``curve``: an :class:`~codesign.readout.accuracy.AccuracyCurve` with ``n_c`` held-out combinations
    and ``L`` intervals; ``n_class`` K >= 2; ``period_s`` T [s], ``delta_t`` [samples], ``f_s``
    [Hz] set the first-quarter window (:func:`haptic_memory_indices`).

    - LP, HM, LP x HM from ``curve.mean`` as :func:`learning_performance`,
      :func:`haptic_memory` and :func:`objective`.
    - Probability curve = mean over combinations of ``probability_per_combination``;
      ``learning_probability`` its max, ``haptic_probability`` its first-quarter mean.
    - Information curve = :func:`information_bits` of the mean over combinations of
      ``cross_entropy_bits_per_combination``; ``learning_information_bits`` its max,
      ``haptic_information_bits`` its first-quarter mean, ``information_objective`` their
      product divided by ``(log2 K)^2``.

    Standard errors over the combinations: for a max, at the interval ``i*`` where the mean
    curve peaks (first arg max), ``std_c(x_c[i*], ddof=1) / sqrt(n_c)``; for a first-quarter
    mean, the same of the per-combination window means; for a product, the same of the
    per-combination products (``x_c[i*]`` times the window mean of combination c). The
    per-combination information is ``max(0, log2 K - CE_c)``. NaN when ``n_c == 1``. The
    combinations share training states (each is trained on most of the same initial states),
    so they are not independent: these SEs are approximate and understate the uncertainty
    (they ignore the positive correlation between combinations).
    """
    # SE(score) = std_c(score_c, ddof=1) / sqrt(n_c)
    if not (isinstance(n_class, int | np.integer) and n_class >= 2):
        raise ValueError(f"n_class = {n_class!r}: must be an integer >= 2")
    per = np.asarray(curve.per_combination, dtype=float)
    prob = np.asarray(curve.probability_per_combination, dtype=float)
    ce = np.asarray(curve.cross_entropy_bits_per_combination, dtype=float)
    if per.ndim != 2 or prob.shape != per.shape or ce.shape != per.shape:
        raise ValueError(
            f"per_combination {per.shape}, probability_per_combination {prob.shape} and "
            f"cross_entropy_bits_per_combination {ce.shape}: expected one (n_combination, L)"
        )
    idx = haptic_memory_indices(period_s, delta_t, f_s)
    window = (period_s, delta_t, f_s)
    mean = np.asarray(curve.mean, dtype=float)
    lp, lp_se, hm, hm_se, lp_c, hm_c = _max_and_mean_scores(mean, per, idx, *window)
    prob_curve = prob.mean(axis=0)
    lpr, lpr_se, hpr, hpr_se, _, _ = _max_and_mean_scores(prob_curve, prob, idx, *window)
    bits = math.log2(n_class)
    info_c = np.asarray(information_bits(ce, n_class), dtype=float)
    info_curve = np.asarray(information_bits(ce.mean(axis=0), n_class), dtype=float)
    li, li_se, hi, hi_se, li_c, hi_c = _max_and_mean_scores(info_curve, info_c, idx, *window)
    return Scores(
        learning_performance=lp,
        learning_performance_se=lp_se,
        haptic_memory=hm,
        haptic_memory_se=hm_se,
        objective=float(objective(lp, hm)),
        objective_se=_standard_error(lp_c * hm_c),
        learning_probability=lpr,
        learning_probability_se=lpr_se,
        haptic_probability=hpr,
        haptic_probability_se=hpr_se,
        learning_information_bits=li,
        learning_information_bits_se=li_se,
        haptic_information_bits=hi,
        haptic_information_bits_se=hi_se,
        information_objective=(li / bits) * (hi / bits),
        information_objective_se=_standard_error((li_c / bits) * (hi_c / bits)),
        probability_curve=prob_curve,
        information_curve_bits=info_curve,
    )


_CURVE_FIELDS = ("probability_curve", "information_curve_bits")


def combine_draws(scores: Sequence[Scores]) -> Scores:
    """Scores of one design under ``n`` independent noise draws, from each draw's scores.

    Each scalar score is the mean over the draws (so a max-type score is the mean of the
    per-draw maxima, not the maximum of a mean curve); its standard error adds the within-draw
    and the between-draw parts,

        SE = sqrt( mean_k(se_k^2) / n + var_k(x_k, ddof=1) / n ),

    the between-draw part only when ``n >= 2`` (the spread of the draws also holds part of the
    within-draw error, so this errs on the large side). A NaN ``se_k`` (one combination) gives
    a NaN SE. The curves are averaged over the draws.
    """
    # x = mean_k x_k;  SE^2 = mean_k(se_k^2) / n + [n >= 2] var_k(x_k, ddof=1) / n
    draws = list(scores)
    n = len(draws)
    if n == 0:
        raise ValueError("scores is empty: give at least one draw")
    out: dict[str, Any] = {}
    for name in Scores._fields:
        if name in _CURVE_FIELDS:
            out[name] = np.mean([np.asarray(getattr(d, name), dtype=float) for d in draws], axis=0)
        elif not name.endswith("_se"):
            x = np.array([float(getattr(d, name)) for d in draws])
            se = np.array([float(getattr(d, name + "_se")) for d in draws])
            var = float(np.mean(se**2)) / n
            if n >= 2:
                var += float(np.var(x, ddof=1)) / n
            out[name] = float(x.mean())
            out[name + "_se"] = math.sqrt(var)
    return Scores(**out)


def _samples_per_period(period_s: float, f_s: float) -> int:
    if not (period_s > 0 and f_s > 0):
        raise ValueError(f"period_s = {period_s}, f_s = {f_s}: both must be > 0")
    n = period_s * f_s
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise ValueError(f"period_s * f_s = {n}: must be a whole number of samples")
    return int(round(n))


# ---------------------------------------------------------------------------------------------
# Echo state property


def esp_sigma(x: ArrayLike) -> FloatArray:
    """Deviation between initial states at each time, per joint.

    ``x``: ``(n_initial_state, n_time, n_joint)`` joint angles [rad] from N initial states under
    the same input. Returns sigma ``(n_time, n_joint)`` [rad]: the mean over states of the
    distance of each state's angle to the mean over states (for one joint the norm is the
    absolute value).
    """
    # eq. ``esp_index``: sigma(t) = (1/N) sum_n || x^n(t) - (1/N) sum_n x^n(t) ||
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 3 or arr.shape[0] < 1:
        raise ValueError(f"x has shape {arr.shape}: expected (n_initial_state, n_time, n_joint)")
    dev = arr - arr[:1]  # relative to one state: exactly 0 for identical trajectories
    sigma: FloatArray = np.abs(dev - dev.mean(axis=0)).mean(axis=0)
    return sigma


def esp_index(x: ArrayLike) -> float:
    """ESP index I: time average of the joint average of sigma(t) [rad]; 0 when the echo state
    property holds exactly. ``x``: ``(n_initial_state, n_time, n_joint)``."""
    # eq. ``esp_index``: I = < overline{sigma(t)} >
    return float(esp_sigma(x).mean())


def esp_by_class(recordings: ArrayLike, joint_channels: Sequence[int]) -> tuple[float, FloatArray]:
    """ESP index and sigma(t) of recordings, averaged over the plate classes.

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``; every class
    drives the same input from every initial state, so the kept periods of each state are one
    continuous series of the joint angles ``joint_channels`` [rad]. Returns ``(I, sigma)``:
    ``I`` [rad] the mean over classes of :func:`esp_index`, ``sigma`` ``(n_sample, n_joint)``
    [rad] the mean over classes of :func:`esp_sigma` folded onto one period (mean over the
    periods). Without joints or with a single initial state: NaN and zeros.
    """
    arr = np.asarray(recordings)
    joints = list(joint_channels)
    n_class, n_state, n_period, n_sample, _ = arr.shape
    if not joints or n_state < 2:
        return float("nan"), np.zeros((n_sample, len(joints)))
    series = (n_state, n_period * n_sample, len(joints))  # one continuous series per state
    per_class = [arr[c][..., joints].reshape(series) for c in range(n_class)]
    index = float(np.mean([esp_index(x) for x in per_class]))
    sigma = np.mean([esp_sigma(x) for x in per_class], axis=0)
    return index, sigma.reshape(n_period, n_sample, -1).mean(axis=0)


def esp_standard_error(recordings: ArrayLike, joint_channels: Sequence[int]) -> float:
    """Standard error [rad] of :func:`esp_by_class`'s index over the plate classes: the spread
    (ddof 1) of the classes' :func:`esp_index` over sqrt(n_class). NaN with one class, without
    joints or with a single initial state."""
    arr = np.asarray(recordings)
    joints = list(joint_channels)
    n_class, n_state, n_period, n_sample, _ = arr.shape
    if not joints or n_state < 2 or n_class < 2:
        return float("nan")
    series = (n_state, n_period * n_sample, len(joints))
    per_class = [esp_index(arr[c][..., joints].reshape(series)) for c in range(n_class)]
    return float(np.std(per_class, ddof=1) / np.sqrt(n_class))


# ---------------------------------------------------------------------------------------------
# Silhouette coefficient


class SilhouetteSeries(NamedTuple):
    """Silhouette coefficient at each time step and where it peaks.

    ``values``: ``(n_time,)`` in [-1, 1]; ``index_of_max``: time step of the maximum;
    ``time_of_max``: ``index_of_max / f_s`` [s]; ``value_of_max``: the maximum.
    """

    values: FloatArray
    index_of_max: int
    time_of_max: float
    value_of_max: float


def _silhouette_1d(v: FloatArray, labels: IntArray, n_cluster: int) -> FloatArray:
    """Mean silhouette of 1-D points at each time, ``v (n_point, n_time)`` -> ``(n_time,)``.

    Sums of distances to each cluster by sorting and prefix sums: O(n log n) per time step
    instead of the O(n^2) distance matrix.
    """
    vt = (v - v.mean(axis=0)).T  # (T, n); centered: smaller cancellation in the prefix sums
    order = np.argsort(vt, axis=1)
    vs = np.take_along_axis(vt, order, axis=1)
    lab = labels[order]  # (T, n) labels in sorted order
    size = np.bincount(labels, minlength=n_cluster).astype(float)
    own_sum = np.zeros_like(vs)
    nearest = np.full_like(vs, np.inf)  # mean distance to the nearest other cluster
    for c in range(n_cluster):
        member = lab == c
        count_le = np.cumsum(member, axis=1)
        sum_le = np.cumsum(np.where(member, vs, 0.0), axis=1)
        # sum_{j in c} |v - v_j| = v n_le - s_le + (s_tot - s_le) - v (n_c - n_le)
        dist = vs * (2 * count_le - size[c]) + sum_le[:, -1:] - 2 * sum_le
        own_sum = np.where(member, dist, own_sum)
        if size[c] > 0:
            nearest = np.where(member, nearest, np.minimum(nearest, dist / size[c]))
    own_size = size[lab]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = own_sum / (own_size - 1)
        sil = (nearest - a) / np.maximum(a, nearest)
    sil = np.where(own_size > 1, np.nan_to_num(sil), 0.0)  # scikit-learn's conventions
    mean: FloatArray = sil.mean(axis=1)
    return mean


def _silhouette_from_sums(dist: FloatArray, onehot: FloatArray, size: FloatArray) -> FloatArray:
    """Mean silhouette from ``dist (n, T, C)``, the summed distance of each point to each
    cluster, ``onehot (n, T, C)`` of each point's own cluster and cluster ``size (C,)``;
    scikit-learn's conventions (0 for a point alone in its cluster)."""
    own = (dist * onehot).sum(axis=-1)
    own_size = (onehot * size).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = own / (own_size - 1)
        mean_other = np.where(onehot > 0, np.inf, dist / size)
        b = mean_other.min(axis=-1)
        s = (b - a) / np.maximum(a, b)
    s = np.where(own_size > 1, np.nan_to_num(s), 0.0)
    mean: FloatArray = s.mean(axis=0)
    return mean


def _silhouette_nd(x: FloatArray, labels: IntArray, n_cluster: int) -> FloatArray:
    """Mean silhouette of points ``x (n_point, n_time, n_feature)`` at each time (Euclidean)."""
    from scipy.spatial.distance import cdist

    n, n_time, _ = x.shape
    onehot = np.zeros((n, n_cluster))
    onehot[np.arange(n), labels] = 1.0
    size = onehot.sum(axis=0)
    out = np.empty(n_time)
    for t in range(n_time):
        dist = cdist(x[:, t], x[:, t]) @ onehot  # (n, C)
        out[t] = _silhouette_from_sums(dist[:, None], onehot[:, None], size)[0]
    return out


def silhouette_series(
    x: ArrayLike,
    labels: ArrayLike,
    noise_scale: float,
    seed: int,
    f_s: float = 1.0,
) -> SilhouetteSeries:
    """Silhouette coefficient of the trials at each time step, clusters = plate classes.

    ``x``: ``(n_trial, n_time)`` or ``(n_trial, n_time, n_feature)`` (e.g. one joint [rad] or
    the two force components [N]); ``labels``: ``(n_trial,)`` class of each trial. Gaussian
    noise of standard deviation ``noise_scale`` (units of ``x``) is added to every value, as
    the paper does so that quantized, identical values do not give an undefined coefficient;
    ``seed`` fixes it. At each time the coefficient is scikit-learn's ``silhouette_score`` of
    the ``n_trial`` points (Euclidean). ``f_s`` [Hz] converts the time of the maximum to
    seconds (default 1: in samples).
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 2:
        arr = arr[..., None]
    if arr.ndim != 3:
        raise ValueError(f"x has shape {arr.shape}: expected (n_trial, n_time[, n_feature])")
    classes, y = np.unique(np.asarray(labels), return_inverse=True)
    if y.shape != (arr.shape[0],):
        raise ValueError(f"labels have shape {np.shape(labels)}: expected ({arr.shape[0]},)")
    if not 2 <= classes.size <= arr.shape[0] - 1:
        raise ValueError(
            f"{classes.size} classes for {arr.shape[0]} trials: need 2 <= n_class <= n_trial - 1"
        )
    if not noise_scale >= 0:
        raise ValueError(f"noise_scale = {noise_scale}: must be >= 0")
    if noise_scale > 0:
        arr = arr + noise_scale * np.random.default_rng(seed).standard_normal(arr.shape)
    if arr.shape[2] == 1:
        chunk = max(1, 2_000_000 // arr.shape[0])  # bounded memory
        starts = range(0, arr.shape[1], chunk)
        pieces = [_silhouette_1d(arr[:, t : t + chunk, 0], y, classes.size) for t in starts]
        values = np.concatenate(pieces)
    else:
        values = _silhouette_nd(arr, y, classes.size)
    i_max = int(np.argmax(values))
    return SilhouetteSeries(values, i_max, i_max / f_s, float(values[i_max]))


class ChannelSilhouette(NamedTuple):
    """Silhouette series of the force (both components together) and of each joint alone.

    ``force``: a :class:`SilhouetteSeries`; ``joints``: ``(n_joint, n_time)``;
    ``joints_index_of_max``, ``joints_time_of_max`` [s], ``joints_value_of_max``: ``(n_joint,)``.
    """

    force: SilhouetteSeries
    joints: FloatArray
    joints_index_of_max: IntArray
    joints_time_of_max: FloatArray
    joints_value_of_max: FloatArray


def silhouette_by_channel(
    recordings: ArrayLike,
    joint_noise: float,
    force_noise: float,
    seed: int,
    f_s: float = 1.0,
    joint_channels: Sequence[int] = JOINT_CHANNELS,
    force_channels: Sequence[int] = FORCE_CHANNELS,
) -> ChannelSilhouette:
    """Silhouette series over one period of the force and of each joint.

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``; every
    (initial state, period) is a trial of its class. Noise std ``joint_noise`` [rad] and
    ``force_noise`` [N]; each series draws its own noise from ``seed``. Times in s for ``f_s``
    [Hz] (default 1: samples).
    """
    arr = np.asarray(recordings, dtype=float)
    if arr.ndim != 5:
        raise ValueError(
            f"recordings have shape {arr.shape}: expected "
            "(n_class, n_initial_state, n_period, n_sample, n_channel)"
        )
    trials = arr.reshape(-1, *arr.shape[3:])
    labels = np.repeat(np.arange(arr.shape[0]), arr.shape[1] * arr.shape[2])
    seeds = np.random.SeedSequence(seed).spawn(len(joint_channels) + 1)
    force_seed = int(seeds[0].generate_state(1)[0])
    force = silhouette_series(
        trials[..., list(force_channels)],
        labels,
        force_noise,
        force_seed,
        f_s,
    )
    joints = [
        silhouette_series(trials[..., j], labels, joint_noise, int(s.generate_state(1)[0]), f_s)
        for j, s in zip(joint_channels, seeds[1:], strict=True)
    ]
    n_sample = arr.shape[3]
    return ChannelSilhouette(
        force,
        np.stack([s.values for s in joints]) if joints else np.zeros((0, n_sample)),  # no joint recorded
        np.array([s.index_of_max for s in joints], dtype=np.int64),
        np.array([s.time_of_max for s in joints]),
        np.array([s.value_of_max for s in joints]),
    )


# ---------------------------------------------------------------------------------------------
# Accuracy distribution over the body


class JointAccuracy(NamedTuple):
    """Accuracy curves from each joint's series alone and from all joints together.

    ``per_joint_mean``, ``per_joint_std``: ``(n_joint, L)``; ``all_joints_mean``,
    ``all_joints_std``: ``(L,)``; ``per_joint_lp``: ``(n_joint,)`` and ``all_joints_lp``:
    learning performance (eq. ``max_pi``) of the mean curves.
    """

    per_joint_mean: FloatArray
    per_joint_std: FloatArray
    all_joints_mean: FloatArray
    all_joints_std: FloatArray
    per_joint_lp: FloatArray
    all_joints_lp: float


def accuracy_by_joint(
    recordings: ArrayLike,
    settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS,
    joint_channels: Sequence[int] = JOINT_CHANNELS,
) -> JointAccuracy:
    """Accuracy distribution over the body (section "Haptic Memory").

    The readout of :func:`codesign.readout.accuracy.accuracy_curve` at ``settings``, trained on
    ``x_cj([0, i Delta t])`` of each joint alone, and on ``(x_c2, ..., x_c18)`` together (the
    joint angles ``joint_channels`` only, no force), with the same held-out combinations.
    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``.
    """
    arr = np.asarray(recordings, dtype=float)
    joints = list(joint_channels)

    def curve(channels: list[int]) -> readout.AccuracyCurve:
        return readout.accuracy_curve(arr[..., channels], settings)

    curves = [curve([j]) for j in joints]
    together = curve(joints)
    per_mean = np.stack([c.mean for c in curves])
    return JointAccuracy(
        per_mean,
        np.stack([c.std for c in curves]),
        together.mean,
        together.std,
        per_mean.max(axis=1),
        float(together.mean.max()),
    )


# ---------------------------------------------------------------------------------------------
# Effective rank of the readout's state


def effective_rank(x: ArrayLike) -> float:
    """Effective rank of a matrix ``x (n_row, n_col)`` (Roy & Vetterli, "The effective rank: a
    measure of effective dimensionality", EUSIPCO 2007): ``exp(H(p))``, where ``p_k = s_k /
    sum_k s_k`` are its singular values ``s`` normalised to sum 1 and ``H(p) = -sum_k p_k ln
    p_k`` [nat] their Shannon entropy (``0 ln 0 = 0``). Dimensionless, in ``[1, min(n_row,
    n_col)]``: 1 for a rank-one matrix, ``r`` for ``r`` equal singular values and the rest 0.

    Raises:
      ValueError: ``x`` not 2-D, empty, not finite, or zero (no singular value above 0).
    """
    # erank = exp(-sum_k p_k ln p_k),  p_k = s_k / ||s||_1
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"x of shape {a.shape}: expected a finite, non-empty (n_row, n_col) matrix")
    # One BLAS thread: at these sizes (tens of trials x ~1000 features) a multithreaded SVD is
    # about a hundred times slower on a busy machine (1 s instead of 8 ms, 36 x 1330).
    with threadpool_limits(limits=1):
        s = np.linalg.svd(a, compute_uv=False)
    total = float(s.sum())
    if not total > 0:
        raise ValueError("x is zero: a matrix without a singular value above 0 has no effective rank")
    p = s[s > 0] / total
    return float(np.exp(-np.sum(p * np.log(p))))


def readout_effective_rank(
    recordings: ArrayLike, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> float:
    """Effective rank (:func:`effective_rank`) of the readout's state: the time-multiplexed
    feature matrix of the accuracy curve's last model (interval ``L - 1``,
    :func:`codesign.readout.multiplex_features` with ``settings``' ``delta_t``,
    ``interval_samples`` and ``max_nodes``), one row per trial of ``recordings`` (n_class,
    n_initial_state, n_period, n_sample, n_channel): every class, initial state and kept period.
    Each column is standardised over those rows, as the readout standardises its features (a
    constant column stays zero, scale 1), so channels in rad and in N weigh alike. A
    task-independent measure of how many directions the body's responses span, between 1 and
    ``min(trials, features)``.

    Raises:
      ValueError: recordings not 5-D or not finite, or every feature constant.
    """
    arr = np.asarray(recordings, dtype=float)
    if arr.ndim != 5:
        raise ValueError(
            f"recordings of shape {arr.shape}: expected "
            "(n_class, n_initial_state, n_period, n_sample, n_channel)"
        )
    last = readout.node_indices(arr.shape[3], settings.delta_t).size - 1
    features = readout.multiplex_features(arr, last, settings)
    x = features.reshape(-1, features.shape[-1])
    scale = x.std(axis=0)
    scale[scale == 0] = 1.0
    return effective_rank((x - x.mean(axis=0)) / scale)


# ---------------------------------------------------------------------------------------------
# Rank agreement


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 0 ... n-1, ties sharing their mean rank."""
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(len(x))
    for v in np.unique(x):
        tied = x == v
        ranks[tied] = ranks[tied].mean()
    return ranks


def spearman(x: ArrayLike, y: ArrayLike) -> float:
    """Spearman's rank correlation: Pearson's on the (tie-averaged) ranks; 0 if a side is constant."""
    rx, ry = _ranks(np.asarray(x, float)), _ranks(np.asarray(y, float))
    if np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])
