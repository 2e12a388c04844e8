"""How a design is read out: one :class:`ReadoutSettings`, passed whole to every readout call.

The offline readout (:func:`codesign.readout.accuracy.accuracy_curve`), the real-time one
(:func:`codesign.readout.realtime.accuracy_vs_window`, :class:`codesign.readout.realtime.RealtimeReadout`)
and the scores built on them (:func:`codesign.score.metrics.accuracy_by_joint`) take a
``ReadoutSettings``; a caller that changes one setting writes ``dataclasses.replace(settings,
C=...)``. A fidelity preset gives the evaluation's (:attr:`codesign.score.fidelity.Fidelity.readout`).

The rules of the time-multiplexing settings live here too: ``delta_t`` [samples] an integer >= 1
(:func:`check_delta_t`, the one check of every function that takes it) and ``interval_samples``
(:func:`samples_per_interval`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from codesign.exceptions import SpecError
from codesign.readout.solver import DEFAULT_C, DEFAULT_MAX_ITER, DEFAULT_TOL

__all__ = [
    "DEFAULT_DELTA_T",
    "DEFAULT_INTERVAL_SAMPLES",
    "DEFAULT_N_COMBINATIONS",
    "DEFAULT_READOUT_SETTINGS",
    "IntervalSamples",
    "ReadoutSettings",
    "check_delta_t",
    "check_samples",
    "interval_samples_allowed",
    "samples_per_interval",
]

DEFAULT_DELTA_T = 10  # samples per interval, the paper's Delta t (simulation and robot)
DEFAULT_N_COMBINATIONS = 5
#: The words ``interval_samples`` takes besides a count: ``"last"`` (1 sample per interval, its
#: boundary) and ``"all"`` (every sample, ``Delta t`` per interval).
INTERVAL_SAMPLES_WORDS = ("last", "all")
#: One sample per interval: the readout as it was before the setting existed (same numbers).
DEFAULT_INTERVAL_SAMPLES = "last"
#: ``"last"``, ``"all"`` or a count of samples per interval in ``[1, Delta t]``.
IntervalSamples = int | str


def check_samples(name: str, value: object) -> None:
    """Refuse a count of samples that is not an integer >= 1 (``ValueError`` naming ``name``)."""
    if not (isinstance(value, int | np.integer) and value >= 1):
        raise ValueError(f"{name} = {value!r}: must be an integer >= 1 (samples)")


def check_delta_t(delta_t: object) -> None:
    """Refuse an interval Delta t [samples] that is not an integer >= 1: the one check of every
    function that takes ``delta_t`` (the readout, the real-time readout, the metrics)."""
    check_samples("delta_t", delta_t)


def interval_samples_allowed(delta_t: int) -> str:
    """What ``interval_samples`` may be for an interval of ``delta_t`` samples, in words (the
    one wording of the readout's and the fidelity's messages)."""
    return f"'last', 'all' or an integer in [1, {delta_t}] (samples kept per interval of delta_t = {delta_t})"


def samples_per_interval(interval_samples: object, delta_t: int = DEFAULT_DELTA_T) -> int:
    """The samples ``k`` the readout keeps of each interval of ``delta_t`` samples.

    ``"last"``: 1 (the interval's boundary); ``"all"``: ``delta_t``; an integer in
    ``[1, delta_t]``: itself. Anything else is a ``ValueError`` naming ``interval_samples`` and
    what is allowed (:func:`interval_samples_allowed`).
    """
    check_delta_t(delta_t)
    if isinstance(interval_samples, str) and interval_samples in INTERVAL_SAMPLES_WORDS:
        return 1 if interval_samples == "last" else int(delta_t)
    if (
        isinstance(interval_samples, int | np.integer)
        and not isinstance(interval_samples, bool)
        and 1 <= interval_samples <= delta_t
    ):
        return int(interval_samples)
    raise ValueError(f"interval_samples = {interval_samples!r}: must be {interval_samples_allowed(delta_t)}")


def _whole(value: object, low: int) -> bool:
    """``value`` an integer (not a bool) >= ``low``."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool) and bool(value >= low)


def _positive(value: object) -> bool:
    """``value`` a finite number (not a bool) > 0."""
    return (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and bool(value > 0)
    )


@dataclass(frozen=True)
class ReadoutSettings:
    """How the softmax readout is trained and scored, validated at construction.

    - ``delta_t`` [samples]: the interval of time multiplexing, Delta t (eq. ``from_zero_to_it``);
      model ``sigma_i`` reads out at sample ``i Delta t`` of the period.
    - ``n_train``: initial states that train (the others are held out and scored); None: 80 %,
      at least one held out.
    - ``n_combinations``: seeded combinations of held-out initial states the scores are averaged
      over (all of them when there are fewer).
    - ``seed``: the seed of those combinations.
    - ``C``: inverse L2 strength of the softmax (scikit-learn's C), > 0.
    - ``tol``: L-BFGS gradient tolerance (the fast solver's, in its preconditioned variables;
      scikit-learn's for :func:`codesign.readout.accuracy.reference_accuracy_curve`), > 0.
    - ``max_iter``: most L-BFGS iterations of one fit.
    - ``max_nodes``: the offline readout keeps only the latest ``max_nodes`` intervals (None: all,
      the paper's accumulation); the real-time readout's window sets its own and refuses one.
    - ``n_jobs``: processes the held-out combinations run in (joblib; -1: every CPU; None: 1).
      Same numbers for any count.
    - ``interval_samples``: the samples of each interval the readout keeps: ``"last"`` its
      boundary, ``"all"`` every sample, or a count in ``[1, delta_t]``
      (:func:`samples_per_interval`).

    The defaults are the readout's own (:data:`DEFAULT_READOUT_SETTINGS`); the evaluation's come
    from its fidelity preset (:attr:`codesign.score.fidelity.Fidelity.readout`).

    Raises:
      SpecError: ``readout: FIELD = VALUE: what is allowed``, for the first field out of range.
    """

    delta_t: int = DEFAULT_DELTA_T
    n_train: int | None = None
    n_combinations: int = DEFAULT_N_COMBINATIONS
    seed: int = 0
    C: float = DEFAULT_C
    tol: float = DEFAULT_TOL
    max_iter: int = DEFAULT_MAX_ITER
    max_nodes: int | None = None
    n_jobs: int | None = 1
    interval_samples: IntervalSamples = DEFAULT_INTERVAL_SAMPLES

    def __post_init__(self) -> None:
        rules = (
            ("delta_t", _whole(self.delta_t, 1), "expected an integer >= 1 [samples]"),
            (
                "n_train",
                self.n_train is None or _whole(self.n_train, 1),
                "expected None (80 % of the initial states) or an integer >= 1",
            ),
            ("n_combinations", _whole(self.n_combinations, 1), "expected an integer >= 1"),
            ("seed", _whole(self.seed, 0), "expected an integer >= 0"),
            ("C", _positive(self.C), "expected a finite number > 0"),
            ("tol", _positive(self.tol), "expected a finite number > 0"),
            ("max_iter", _whole(self.max_iter, 1), "expected an integer >= 1"),
            (
                "max_nodes",
                self.max_nodes is None or _whole(self.max_nodes, 1),
                "expected None (every interval) or an integer >= 1",
            ),
            (
                "n_jobs",
                self.n_jobs is None or (_whole(self.n_jobs, -1) and self.n_jobs != 0),
                "expected None (1), -1 (every CPU) or an integer >= 1",
            ),
        )
        for name, ok, allowed in rules:
            if not ok:
                raise SpecError("readout", name, getattr(self, name), allowed)
        try:
            samples_per_interval(self.interval_samples, self.delta_t)
        except ValueError:
            allowed = f"expected {interval_samples_allowed(self.delta_t)}"
            raise SpecError("readout", "interval_samples", self.interval_samples, allowed) from None


#: The readout's own settings: Delta t 10, 80 % of the initial states train, 5 combinations,
#: seed 0, C 1, tol 1e-4, 1000 iterations, every interval, one job, the interval's last sample.
DEFAULT_READOUT_SETTINGS = ReadoutSettings()
