"""How a body's task-independent capacity relates to its haptic task: IPC against LP and HM.

Reads the trials of one or more studies that ran the ``ipc`` analysis (each study a draw: the
same designs under another ``noise.seed``, such as ``studies/noise/grid.toml`` and
``grid_seed1.toml``) and ranks, within each study, every capacity measure (the total IPC of all
channels, the memory capacity, the capacity of each degree, the totals of the joint angles and of
the force) against every task score (LP, HM, LP x HM and the information LP x HM): Spearman's
rho with its two-sided p-value per study, then the mean and the range of rho over the studies
(the seed spread). It also asks the question directly: do the designs in the top quarter of total
IPC score a higher LP x HM than those in the bottom quarter, and where does the study's best
LP x HM design rank by IPC?

Only COMPLETE trials that recorded both the IPC and the score are used; a study with fewer than
3 such trials gives no rho (NaN) for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import optuna
from optuna.trial import TrialState
from scipy import stats

from codesign.exceptions import SpecError
from codesign.store.record import TrialRecord

__all__ = ["TASK_SCORES", "CapacityScatter", "capacity_relation", "capacity_scatter", "trial_capacities"]

#: The task scores ranked against the capacity: by their output names, the trial attribute of each.
TASK_SCORES: dict[str, str] = {
    "lp": "learning_performance",
    "hm": "haptic_memory",
    "lp_x_hm": "objective",
    "info_lp_x_hm": "information_objective",
}


def trial_capacities(record: TrialRecord) -> dict[str, float]:
    """The capacity measures of a trial's ``ipc`` analysis, dimensionless (:data:`CAPACITY_MEASURES`):
    ``ipc`` and ``memory_capacity`` (degree 1) of all channels, ``degree_<d>`` (d >= 2) of all channels,
    ``ipc_joints``, ``ipc_force``; empty where the trial recorded no IPC."""
    if record.ipc is None:
        return {}
    groups: Mapping[str, Any] = record.ipc["groups"]
    out = {
        "ipc": float(record.ipc_total if record.ipc_total is not None else groups["all"]["total"]),
        "memory_capacity": float(
            record.memory_capacity if record.memory_capacity is not None else groups["all"]["memory_capacity"]
        ),
    }
    for d, value in enumerate(groups["all"]["by_degree"][1:], start=2):  # degree 1 is the memory capacity
        out[f"degree_{d}"] = float(value)
    for name in ("joints", "force"):
        if name in groups:
            out[f"ipc_{name}"] = float(groups[name]["total"])
    return out


#: The capacity measures, in the order outputs list them (degrees beyond 3 follow where recorded).
CAPACITY_MEASURES = ("ipc", "memory_capacity", "degree_2", "degree_3", "ipc_joints", "ipc_force")


class CapacityRelation(NamedTuple):
    """What :func:`capacity_relation` found. ``studies`` the study names, ``n_trials`` the trials
    used of each; ``rho[measure][score]`` and ``p_value[measure][score]`` one value per study;
    ``quartiles`` per study: the mean LP x HM of the top and bottom quarter by total IPC, and
    the rank by IPC (1: the largest) of the design with the best LP x HM, of ``n_trials``."""

    studies: tuple[str, ...]
    n_trials: tuple[int, ...]
    measures: tuple[str, ...]
    rho: dict[str, dict[str, list[float]]]
    p_value: dict[str, dict[str, list[float]]]
    quartiles: tuple[dict[str, float], ...]

    def spread(self, measure: str, score: str) -> tuple[float, float, float]:
        """(mean, min, max) of rho over the studies (NaN where no study gave one)."""
        values = [v for v in self.rho[measure][score] if math.isfinite(v)]
        if not values:
            return math.nan, math.nan, math.nan
        return float(np.mean(values)), min(values), max(values)

    def to_json(self) -> dict[str, Any]:
        return {
            "studies": list(self.studies),
            "n_trials": list(self.n_trials),
            "spearman": {
                m: {
                    s: {
                        "rho": self.rho[m][s],
                        "p_value": self.p_value[m][s],
                        "mean": self.spread(m, s)[0],
                        "min": self.spread(m, s)[1],
                        "max": self.spread(m, s)[2],
                    }
                    for s in TASK_SCORES
                }
                for m in self.measures
            },
            "quartiles": list(self.quartiles),
        }


def _rows(ostudy: optuna.Study) -> list[tuple[dict[str, float], dict[str, float]]]:
    rows = []
    for t in ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        record = TrialRecord.from_trial(t)
        capacity = trial_capacities(record)
        if capacity:
            scores = {name: record.get(key) for name, key in TASK_SCORES.items()}
            rows.append((capacity, {k: math.nan if v is None else float(v) for k, v in scores.items()}))
    return rows


def _spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return math.nan, math.nan
    res = stats.spearmanr(x[ok], y[ok])
    return float(res.statistic), float(res.pvalue)


def _quartiles(ipc: np.ndarray, score: np.ndarray) -> dict[str, float]:
    ok = np.isfinite(ipc) & np.isfinite(score)
    ipc, score = ipc[ok], score[ok]
    n = ipc.size
    if n < 4:
        nan = math.nan
        return {
            "top_quarter_lp_x_hm": nan,
            "bottom_quarter_lp_x_hm": nan,
            "best_rank_by_ipc": nan,
            "n": float(n),
        }
    order = np.argsort(-ipc, kind="stable")
    q = n // 4
    best = int(np.argmax(score))
    return {
        "top_quarter_lp_x_hm": float(score[order[:q]].mean()),
        "bottom_quarter_lp_x_hm": float(score[order[-q:]].mean()),
        "best_rank_by_ipc": float(int(np.flatnonzero(order == best)[0]) + 1),
        "n": float(n),
    }


def capacity_relation(ostudies: Sequence[optuna.Study]) -> CapacityRelation:
    """Spearman's rho of each capacity measure against each task score, per study, and the
    quartile comparison (see the module docstring).

    Raises:
      SpecError: no study has a trial that recorded the IPC (run it with ``analyses = ["ipc"]``)."""
    per_study = [_rows(s) for s in ostudies]
    if not any(per_study):
        names = ", ".join(s.study_name for s in ostudies)
        raise SpecError(
            names, "analyses", "no trial with the IPC", 'expected a study run with analyses = ["ipc"]'
        )
    seen = {m for rows in per_study for cap, _ in rows for m in cap}
    extra = sorted(m for m in seen if m not in CAPACITY_MEASURES)
    measures = tuple(m for m in (*CAPACITY_MEASURES, *extra) if m in seen)
    rho: dict[str, dict[str, list[float]]] = {m: {s: [] for s in TASK_SCORES} for m in measures}
    pval: dict[str, dict[str, list[float]]] = {m: {s: [] for s in TASK_SCORES} for m in measures}
    quartiles = []
    for rows in per_study:
        for m in measures:
            x = np.array([cap.get(m, math.nan) for cap, _ in rows])
            for s in TASK_SCORES:
                r, p = _spearman(x, np.array([sc[s] for _, sc in rows]))
                rho[m][s].append(r)
                pval[m][s].append(p)
        ipc = np.array([cap["ipc"] for cap, _ in rows])
        quartiles.append(_quartiles(ipc, np.array([sc["lp_x_hm"] for _, sc in rows])))
    return CapacityRelation(
        studies=tuple(s.study_name for s in ostudies),
        n_trials=tuple(len(r) for r in per_study),
        measures=measures,
        rho=rho,
        p_value=pval,
        quartiles=tuple(quartiles),
    )


class CapacityScatter(NamedTuple):
    """One capacity measure against one task score over a study's trials that recorded both:
    ``number`` the trial numbers, ``x`` the measure, ``y`` the score, ``rho`` Spearman's."""

    study: str
    measure: str
    score: str
    number: np.ndarray
    x: np.ndarray
    y: np.ndarray
    rho: float


def capacity_scatter(ostudy: optuna.Study, measure: str = "ipc", score: str = "lp_x_hm") -> CapacityScatter:
    """The data of a figure of ``measure`` (:data:`CAPACITY_MEASURES`) against ``score``
    (:data:`TASK_SCORES`); empty arrays where no trial recorded the IPC."""
    if score not in TASK_SCORES:
        raise SpecError(ostudy.study_name, "score", score, f"expected one of: {', '.join(TASK_SCORES)}")
    number, x, y = [], [], []
    for t in ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        record = TrialRecord.from_trial(t)
        value, cap = record.get(TASK_SCORES[score]), trial_capacities(record)
        if value is not None and measure in cap:
            number.append(t.number)
            x.append(cap[measure])
            y.append(float(value))
    xs, ys = np.array(x, dtype=float), np.array(y, dtype=float)
    return CapacityScatter(
        ostudy.study_name, measure, score, np.array(number, dtype=int), xs, ys, _spearman(xs, ys)[0]
    )
