"""Where a design is read out: the softmax readout on time-multiplexed sensor data (offline, real time).

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.readout.accuracy import (
    REFERENCE_MAX_ITER,
    REFERENCE_TOL,
    AccuracyCurve,
    accuracy_curve,
    information_bits,
    multiplex_features,
    node_indices,
    readout_memory_bytes,
    reference_accuracy_curve,
    reference_accuracy_curve_counted,
    sample_indices,
)
from codesign.readout.realtime import (
    RealtimeReadout,
    accuracy_vs_window,
    plate_switching,
)
from codesign.readout.settings import (
    DEFAULT_DELTA_T,
    DEFAULT_INTERVAL_SAMPLES,
    DEFAULT_N_COMBINATIONS,
    DEFAULT_READOUT_SETTINGS,
    IntervalSamples,
    ReadoutSettings,
    check_delta_t,
    interval_samples_allowed,
    samples_per_interval,
)
from codesign.readout.solver import DEFAULT_C, DEFAULT_MAX_ITER, DEFAULT_TOL

__all__ = [
    "AccuracyCurve",
    "DEFAULT_C",
    "DEFAULT_DELTA_T",
    "DEFAULT_INTERVAL_SAMPLES",
    "DEFAULT_MAX_ITER",
    "DEFAULT_N_COMBINATIONS",
    "DEFAULT_READOUT_SETTINGS",
    "DEFAULT_TOL",
    "IntervalSamples",
    "REFERENCE_MAX_ITER",
    "REFERENCE_TOL",
    "ReadoutSettings",
    "RealtimeReadout",
    "accuracy_curve",
    "accuracy_vs_window",
    "check_delta_t",
    "information_bits",
    "interval_samples_allowed",
    "multiplex_features",
    "node_indices",
    "plate_switching",
    "readout_memory_bytes",
    "reference_accuracy_curve",
    "reference_accuracy_curve_counted",
    "sample_indices",
    "samples_per_interval",
]
