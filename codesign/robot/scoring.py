"""Robot logs scored like a simulated recording, and compared with a design at the same input.

:func:`score_logs` cuts the logs into a recording at the analysis rate and scores it with the
readout of a fidelity (what ``codesign logs score`` prints); :func:`compare_logs` simulates the
design with the logs' plates, runs and periods and scores both (``codesign logs compare``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from codesign.design.spec import Morphology
from codesign.exceptions import SpecError
from codesign.robot.logs import LoggedRecording, RobotLog, log_design, to_recording
from codesign.score.evaluate import SCORE_KEYS, Evaluation, evaluate_recording
from codesign.score.fidelity import Fidelity, resolve_fidelity
from codesign.sim.simulate import acquire

__all__ = [
    "COMPARED_KEYS",
    "MAX_RATE_HZ",
    "LogsComparison",
    "LogsScore",
    "compare_logs",
    "logs_info",
    "score_logs",
    "training_fidelity",
]

_LOGGER = logging.getLogger(__name__)
#: The highest analysis rate a log is resampled to [Hz].
MAX_RATE_HZ = 10_000.0
#: The values ``compare_logs`` sets side by side: every score, then the ESP index and the
#: separability's peak and its time.
COMPARED_KEYS: tuple[str, ...] = (
    *(k for k in SCORE_KEYS if not k.endswith("_se")),
    "esp_index",
    "silhouette_max",
    "silhouette_max_time_s",
)


def training_fidelity(
    fid: Fidelity, overrides: Mapping[str, Any], n_runs: int, logger: logging.Logger | None = None
) -> Fidelity:
    """The fidelity that scores logs of ``n_runs`` runs per plate: ``fid`` (a preset with
    ``overrides`` applied), except that where its training runs need more runs than the logs hold
    (and ``overrides`` does not name ``n_train``) it trains on all but one, with a warning to
    ``logger`` (default this module's). An explicit ``n_train`` is refused instead, by
    :func:`~codesign.score.evaluate.evaluate_recording`."""
    if "n_train" not in overrides and 2 <= n_runs <= fid.n_train:
        (logger or _LOGGER).warning(
            "n_train %d -> %d: the logs hold %d runs per plate (one is held out); "
            "--set n_train=N to choose", fid.n_train, n_runs - 1, n_runs,
        )  # fmt: skip
        return resolve_fidelity(fid, {"n_train": n_runs - 1})
    return fid


def logs_info(logged: LoggedRecording) -> dict[str, Any]:
    """What ``logs score`` and ``compare`` report about the cut: counts, period, rates, drops."""
    rec = logged.recording
    return {
        "files": list(logged.log.files),
        "plates": list(logged.log.plates),
        "runs_per_plate": rec.data.shape[1],
        "periods_per_run": rec.data.shape[2],
        "washout_periods": logged.washout_periods,
        "period_s": logged.period_s,
        "period_from": logged.period_source,
        "log_rate_Hz": logged.log.sampling_rate_Hz,
        "analysis_rate_Hz": rec.morphology.sensors.sampling_rate_Hz,
        "dropped": list(logged.dropped),
    }


@dataclass(frozen=True)
class LogsScore:
    """Logs scored: the recording cut from them, the fidelity used, the evaluation and the cut's
    description (:func:`logs_info`)."""

    logged: LoggedRecording
    fidelity: Fidelity
    evaluation: Evaluation
    info: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """The evaluation's JSON with the cut under ``logs``."""
        return {**self.evaluation.to_json(), "logs": self.info}


def score_logs(
    log: RobotLog,
    design: Morphology | None,
    fidelity: str | Fidelity,
    overrides: Mapping[str, Any],
    rate_Hz: float | None = None,
    washout_periods: int | None = None,
    logger: logging.Logger | None = None,
) -> LogsScore:
    """Score ``log`` as ``evaluate`` scores a simulated recording (the real-time analysis too).

    ``design``: the body the robot was built from (None: the sidecar's, else the default);
    ``rate_Hz``: the analysis rate (None: the fidelity's); ``washout_periods``: whole periods
    dropped at each run's start (None: the sidecar's); the training runs follow
    :func:`training_fidelity` (its warning to ``logger``).

    Raises:
      SpecError: a bad fidelity or override (before any readout), a rate out of (0, 10000] Hz.
    """
    fid = resolve_fidelity(fidelity, overrides)  # refused before any readout
    rate = fid.sampling_rate_Hz if rate_Hz is None else rate_Hz
    if not 0 < rate <= MAX_RATE_HZ:
        raise SpecError("--rate", "rate", rate, "expected a number > 0 and <= 10000 [Hz]")
    logged = to_recording(log, rate, design, washout_periods=washout_periods)
    fid = training_fidelity(fid, overrides, logged.recording.data.shape[1], logger)
    ev = evaluate_recording(logged.recording, fid, ("realtime",))
    return LogsScore(logged, fid, ev, logs_info(logged))


@dataclass(frozen=True)
class LogsComparison:
    """Logs beside the design simulated at the same input and counts.

    ``rows``: one per :data:`COMPARED_KEYS` entry, ``[key, logs, logs SE, design, design SE,
    logs - design]`` (None where a value is missing); ``shape``: the logs' (plates, runs,
    periods)."""

    logs: LogsScore
    design: Morphology
    simulated: Evaluation
    rows: list[list[Any]]
    shape: tuple[int, int, int]

    def to_json(self) -> dict[str, Any]:
        """The logs' scores (their cut under ``logs``), the design's, and the washout it ran."""
        return {
            "logs": self.logs.to_json(),
            "design": self.simulated.to_json(),
            "design_washout_periods": self.logs.fidelity.n_washout,
        }


def compare_logs(scored: LogsScore, design: Morphology, where: str) -> LogsComparison:
    """Simulate ``design`` with the plates, runs and periods of the scored logs, at their rate
    and period, with the fidelity's washout, and score it with the same readout.

    Raises:
      SpecError: ``design`` (named ``where``) with another input period than the logs'.
    """
    logged, fid = scored.logged, scored.fidelity
    rec = logged.recording
    if abs(design.input.period_s / logged.period_s - 1) > 1e-6:
        raise SpecError(
            where, "input.period_s", design.input.period_s,
            f"expected the logs' period {logged.period_s:g} s ({logged.period_source}): the same input",
        )  # fmt: skip
    n_class, n_runs, n_periods = rec.data.shape[:3]
    sim_design = log_design(
        design, logged.log, rec.morphology.sensors.sampling_rate_Hz, logged.period_s, n_runs, n_periods,
        fid.n_washout,
    )  # fmt: skip
    sim = evaluate_recording(acquire(sim_design), fid, ("realtime",))
    a, b = scored.evaluation.to_json(), sim.to_json()
    rows = [
        [
            k,
            a[k],
            a.get(f"{k}_se"),
            b[k],
            b.get(f"{k}_se"),
            None if a[k] is None or b[k] is None else a[k] - b[k],
        ]
        for k in COMPARED_KEYS
    ]
    return LogsComparison(scored, design, sim, rows, (n_class, n_runs, n_periods))
