"""Real-time inference from the latest window of Delta t' samples (eq. ``realtime_estimation``).

Paper: section "Real-time Inference Utilizing Musculoskeletal Dynamics". Instead of the whole
period so far, ``x([0, i Delta t])``, model ``sigma_i`` sees only the latest ``Delta t'``
samples, ``x([i Delta t - Delta t', i Delta t])``, so the computer stores ``Delta t'`` samples
and the body's own memory has to carry the rest.

Choices (the paper is terse here):

- Inference runs at every interval boundary, sample ``i Delta t`` of each period (phase ``i``,
  ``i = 0 .. L - 1``) with one model per phase, as in the accuracy curve.
- The window of ``Delta t'`` samples ending at the current sample, ``(i Delta t - Delta t',
  i Delta t]``, holds the samples the offline readout keeps there (``interval_samples``, see
  :mod:`codesign.readout.accuracy`), concatenated oldest first. ``"last"``: the interval
  boundaries ``i Delta t - k Delta t`` for ``k = 0 .. ceil(Delta t' / Delta t) - 1``, so
  ``Delta t' <= Delta t`` is the current sensor vector alone; ``"all"``: every one of the
  ``Delta t'`` samples, what the paper's computer stores. ``Delta t' = T f_s`` is the last full
  period.
- The window may reach back into the previous period (the recording is continuous), so a
  period is a trial only when its whole window lies inside the recording; by default the
  first period whose windows fit, the same for every ``Delta t'`` compared.
- Standardization with training statistics only, as in :mod:`codesign.readout.accuracy`; the
  softmax fits are :func:`codesign.readout.solver.fit_node_sets`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from codesign.readout.accuracy import (
    AccuracyCurve,
    accuracy_curve_from_bank,
    check_readout_memory,
    kept_samples,
    node_indices,
    node_sets_in_windows,
)
from codesign.readout.settings import (
    DEFAULT_DELTA_T,
    DEFAULT_INTERVAL_SAMPLES,
    DEFAULT_READOUT_SETTINGS,
    IntervalSamples,
    ReadoutSettings,
    check_delta_t,
    check_samples,
)
from codesign.readout.solver import check_recordings, fit_node_sets

__all__ = ["RealtimeReadout", "accuracy_vs_window", "plate_switching"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def window_offsets(
    window: int, delta_t: int = DEFAULT_DELTA_T, interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES
) -> IntArray:
    """The samples of a window of ``window`` (Delta t') samples ending at an interval boundary,
    relative to that boundary and oldest first: the kept samples (``interval_samples``) in
    ``(-window, 0]``, e.g. ``-40, -30, ..., 0`` for 50 samples, Delta t = 10 and ``"last"``,
    ``-49 .. 0`` for ``"all"``."""
    check_samples("window", window)
    return kept_samples(1 - window, 0, delta_t, interval_samples)


def window_nodes(
    window: int, delta_t: int = DEFAULT_DELTA_T, interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES
) -> int:
    """Number of virtual nodes in a window of ``window`` (Delta t') samples: ``ceil(window /
    delta_t)`` for ``"last"``, ``window`` for ``"all"`` (:func:`window_offsets`)."""
    check_samples("window", window)
    check_delta_t(delta_t)
    return int(window_offsets(window, delta_t, interval_samples).size)


def _first_period(window: int, delta_t: int, n_sample: int, interval_samples: IntervalSamples) -> int:
    """First period whose window at phase 0 starts inside the recording."""
    earliest = -int(window_offsets(window, delta_t, interval_samples)[0])
    return math.ceil(earliest / n_sample)


def _window_bank(
    recordings: FloatArray,
    window: int,
    delta_t: int,
    first_period: int,
    interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES,
) -> tuple[FloatArray, list[IntArray]]:
    """Virtual nodes of every trial for windowed models.

    Returns ``bank (n_class, n_state, n_trial_period, n_bank, n_channel)`` where bank node
    ``j`` of period ``p`` is the sample ``p T f_s + q_j`` of the continuous recording, ``q_j``
    the kept samples (``interval_samples``) from ``1 - window`` to the last phase ``(L - 1)
    Delta t``, and the node sets of the phase models ``i = 0 .. L - 1``: the bank nodes in
    ``(i Delta t - window, i Delta t]``, the same count for every phase.
    """
    n_class, n_state, n_period, n_sample, n_channel = recordings.shape
    if first_period >= n_period:
        raise ValueError(
            f"a window of {window} samples needs periods from {first_period} on, "
            f"but the recordings have {n_period}"
        )
    phases = node_indices(n_sample, delta_t)
    offsets = kept_samples(1 - window, int(phases[-1]), delta_t, interval_samples)
    series = recordings.reshape(n_class, n_state, n_period * n_sample, n_channel)
    starts = np.arange(first_period, n_period) * n_sample
    index = starts[:, None] + offsets[None, :]  # (n_trial_period, n_bank)
    bank = series[:, :, index, :]
    node_sets = node_sets_in_windows(offsets, delta_t, phases.size, window)
    return np.ascontiguousarray(bank), node_sets


def _no_max_nodes(settings: ReadoutSettings) -> None:
    """Refuse ``settings.max_nodes``: the window Delta t' sets the real-time models' nodes."""
    if settings.max_nodes is not None:
        raise ValueError(
            f"max_nodes = {settings.max_nodes!r}: the real-time readout's window sets its nodes; "
            "expected None"
        )


def realtime_accuracy_curve(
    recordings: ArrayLike,
    window: int,
    settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS,
    *,
    first_period: int | None = None,
) -> AccuracyCurve:
    """Accuracy p(i) of the windowed models at each phase (eq. ``realtime_estimation``).

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``, periods
    consecutive. ``window`` is Delta t' [samples], of which the models see the samples
    ``settings.interval_samples`` keeps (:func:`window_offsets`). Trials are the periods from
    ``first_period`` on (default: the first whose windows fit); otherwise as
    :func:`codesign.readout.accuracy.accuracy_curve` (``settings.max_nodes`` must be None).

    Raises:
      ValueError: bad recordings or settings. ResourceLimitError: the readout's memory is above
        the limit, checked before the bank is built.
    """
    _no_max_nodes(settings)
    delta_t, interval_samples = settings.delta_t, settings.interval_samples
    arr = check_recordings(recordings)
    window_nodes(window, delta_t, interval_samples)  # the check of window
    earliest = _first_period(window, delta_t, arr.shape[3], interval_samples)
    first = earliest if first_period is None else first_period
    if first < earliest:
        raise ValueError(
            f"first_period = {first}: a window of {window} samples reaches before t = 0",
        )
    last_phase = int(node_indices(arr.shape[3], delta_t)[-1])
    check_readout_memory(
        (arr.shape[0], arr.shape[1], max(0, arr.shape[2] - first)),
        kept_samples(1 - window, last_phase, delta_t, interval_samples).size,
        arr.shape[4],
        settings,
        f"the real-time readout (window = {window}, interval_samples = {interval_samples!r})",
    )
    bank, node_sets = _window_bank(arr, window, delta_t, first, interval_samples)
    return accuracy_curve_from_bank(bank, node_sets, settings)


class WindowAccuracy(NamedTuple):
    """Real-time accuracy against the window length Delta t'.

    ``windows``: ``(n_window,)`` [samples]; ``mean``, ``std``: ``(n_window,)`` over held-out
    combinations; ``per_combination``: ``(n_combination, n_window)``. The accuracy of one
    window is the share of inference steps (every phase of every held-out period) whose
    inferred class is the actual one.
    """

    windows: IntArray
    mean: FloatArray
    std: FloatArray
    per_combination: FloatArray


def accuracy_vs_window(
    recordings: ArrayLike, windows: Sequence[int], settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS
) -> WindowAccuracy:
    """Accuracy of real-time inference against Delta t' (the paper's figure 8(c)).

    Every window uses the same trials (from the first period where the longest window fits)
    and the same held-out combinations; ``settings`` as in :func:`realtime_accuracy_curve`.
    Returns a :class:`WindowAccuracy`.
    """
    arr = check_recordings(recordings)
    if not windows:
        raise ValueError("windows is empty: give at least one Delta t'")
    first = max(
        _first_period(int(w), settings.delta_t, arr.shape[3], settings.interval_samples) for w in windows
    )
    per = []
    for w in windows:
        curve = realtime_accuracy_curve(arr, int(w), settings, first_period=first)
        per.append(curve.per_combination.mean(axis=1))
    table = np.stack(per, axis=1)
    return WindowAccuracy(
        np.asarray(windows, dtype=np.int64),
        table.mean(axis=0),
        table.std(axis=0),
        table,
    )


# ---------------------------------------------------------------------------------------------
# Inference on a continuous stream


class StreamInference(NamedTuple):
    """Classes inferred along a continuous recording.

    ``sample_index``: ``(n_step,)`` sample of each inference (a phase boundary whose window
    lies inside the stream); ``phase``: ``(n_step,)`` phase ``i`` of the period;
    ``inferred``: ``(n_step,)`` class labels.
    """

    sample_index: IntArray
    phase: IntArray
    inferred: NDArray[np.generic]


class RealtimeReadout(BaseEstimator):
    """One softmax model per phase of the period on the latest ``window`` samples.

    ``fit(recordings)`` trains on every trial of ``(n_class, n_initial_state, n_period,
    n_sample, n_channel)`` recordings; ``predict_stream(stream)`` infers the class at every
    phase boundary of a continuous ``(n_time, n_channel)`` recording whose sample 0 is the start
    of a period (the input's phase), e.g. one where the plate changes every k periods.

    Parameters: ``window`` Delta t' [samples] and ``settings``, of which ``delta_t`` [samples],
    ``interval_samples`` (which samples of the window the models see, :func:`window_offsets`),
    ``C``, ``tol`` and ``max_iter`` matter (every trial trains: no held-out combinations).

    Attributes after ``fit``: ``classes_ (n_class,)``, ``n_sample_``, ``n_channel_``,
    ``n_node_`` (nodes per window), ``offsets_ (n_node_,)`` the window's samples relative to
    the inference sample, oldest first, ``coef_ (L, n_node_ * n_channel_, n_class)`` and
    ``intercept_ (L, n_class)`` on raw (unstandardized) sensor values, the standardization
    folded in.
    """

    def __init__(self, window: int = 50, settings: ReadoutSettings = DEFAULT_READOUT_SETTINGS) -> None:
        self.window = window
        self.settings = settings

    def fit(self, recordings: ArrayLike) -> RealtimeReadout:
        """Train the phase models on all trials of ``recordings``; return self."""
        s = self.settings
        if not isinstance(s, ReadoutSettings):
            raise TypeError(f"settings = {s!r}: expected a ReadoutSettings")
        _no_max_nodes(s)
        arr = check_recordings(recordings)
        n_class, _, _, n_sample, n_channel = arr.shape
        offsets = window_offsets(self.window, s.delta_t, s.interval_samples)
        m = offsets.size
        bank, node_sets = _window_bank(
            arr,
            self.window,
            s.delta_t,
            _first_period(self.window, s.delta_t, n_sample, s.interval_samples),
            s.interval_samples,
        )
        x = bank.reshape(-1, *bank.shape[3:])
        y = np.repeat(np.arange(n_class), x.shape[0] // n_class)
        with threadpool_limits(limits=1):
            fit = fit_node_sets(x, y, n_class, node_sets, None, s.C, s.tol, s.max_iter, return_coef=True)
        if fit.coefs is None or fit.intercepts is None:  # return_coef=True always gives them
            raise RuntimeError("the phase models returned no coefficients")
        coef = np.empty((len(node_sets), m * n_channel, n_class))
        intercept = np.empty((len(node_sets), n_class))
        for i, nodes in enumerate(node_sets):
            mean = fit.mean[nodes].ravel()
            scale = fit.scale[nodes].ravel()
            coef[i] = fit.coefs[i] / scale[:, None]
            intercept[i] = fit.intercepts[i] - (mean / scale) @ fit.coefs[i]
        self.classes_ = np.arange(n_class)
        self.n_sample_ = n_sample
        self.n_channel_ = n_channel
        self.n_node_ = m
        self.offsets_ = offsets
        self.coef_ = coef
        self.intercept_ = intercept
        return self

    def predict_stream(self, stream: ArrayLike) -> StreamInference:
        """Infer the class at every phase boundary of ``stream (n_time, n_channel)``.

        Steps whose window would start before sample 0 are skipped.
        """
        check_is_fitted(self, "coef_")
        data = np.asarray(stream, dtype=float)
        if data.ndim != 2 or data.shape[1] != self.n_channel_:
            raise ValueError(f"stream has shape {data.shape}: expected (n_time, {self.n_channel_})")
        lookback = -int(self.offsets_[0])
        sample = np.arange(0, data.shape[0], dtype=np.int64)
        phase_pos = sample % self.n_sample_
        delta_t = self.settings.delta_t
        step = (phase_pos % delta_t == 0) & (sample >= lookback)
        sample = sample[step]
        phase = phase_pos[step] // delta_t
        windows = data[sample[:, None] + self.offsets_[None, :]].reshape(sample.size, -1)
        scores = np.einsum("sf,sfk->sk", windows, self.coef_[phase]) + self.intercept_[phase]
        return StreamInference(sample, phase, self.classes_[np.argmax(scores, axis=1)])


def switching_labels(class_sequence: Sequence[int], k: int, n_sample: int) -> IntArray:
    """Actual class at each sample of a plate-switching run.

    The plate takes the classes of ``class_sequence`` in turn, each for ``k`` periods of
    ``n_sample`` samples. Returns ``(len(class_sequence) * k * n_sample,)``.
    """
    if k < 1 or n_sample < 1:
        raise ValueError(f"k = {k}, n_sample = {n_sample}: both must be >= 1")
    return np.repeat(np.asarray(class_sequence, dtype=np.int64), k * n_sample)


class SwitchingResult(NamedTuple):
    """Plate-switching run: inference steps, inferred and actual class, and the accuracy
    (share of counted steps where they match)."""

    sample_index: IntArray
    inferred: NDArray[np.generic]
    actual: IntArray
    accuracy: float


def plate_switching(
    model: RealtimeReadout,
    stream: ArrayLike,
    labels: ArrayLike,
    exclude: ArrayLike | None = None,
) -> SwitchingResult:
    """Real-time inference along a run whose plate changes (the paper's figure 8(b)).

    ``stream``: ``(n_time, n_channel)`` continuous sensor data, sample 0 at a period start;
    ``labels``: ``(n_time,)`` actual class per sample (e.g. :func:`switching_labels`);
    ``exclude``: optional ``(n_time,)`` mask of samples not counted (washout, plate rotation).
    Steps right after a change are counted: the body's memory keeps the previous class until
    the next strike, which the paper shows and counts.
    """
    actual_all = np.asarray(labels)
    data = np.asarray(stream)
    if actual_all.shape != (data.shape[0],):
        raise ValueError(f"labels have shape {actual_all.shape}: expected ({data.shape[0]},)")
    result = model.predict_stream(data)
    actual = actual_all[result.sample_index].astype(np.int64)
    counted = np.ones(result.sample_index.size, dtype=bool)
    if exclude is not None:
        mask = np.asarray(exclude, dtype=bool)
        if mask.shape != (data.shape[0],):
            raise ValueError(f"exclude has shape {mask.shape}: expected ({data.shape[0]},)")
        counted = ~mask[result.sample_index]
    hits = result.inferred[counted] == actual[counted]
    accuracy = float(hits.mean()) if hits.size else math.nan
    return SwitchingResult(result.sample_index, result.inferred, actual, accuracy)
