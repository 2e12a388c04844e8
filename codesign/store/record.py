"""What a trial records, written once and read back as one typed object.

Every evaluated trial of a study stores, as Optuna user attributes under the names of the
fields of :class:`TrialRecord`: the scores of :data:`codesign.score.evaluate.SCORE_KEYS` (LP,
HM, LP x HM, their companions and standard errors), the ESP index [rad], the best silhouette,
the collision time [s] and the other scalars of the evaluation, the timings [s], the fidelity,
the results of the study's ``analyses`` (``per_joint``, ``realtime``, ``modes``, ``ipc``), where a
constraint needs them the hardware metrics, and the constraint violations (<= 0 feasible). A
diverged or unbuildable design records its ``fail_reason``; every trial its ``seconds_trial`` and
its ``evaluation_key``; a trial that reused the result of an earlier one of the same key, that
trial's number (``reused_trial``).
The names are those of the stored studies in ``runs/``: they never change.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import optuna
from optuna.trial import FrozenTrial

from codesign.score import SCORE_KEYS, SCORES, is_score_key, stored_keys

__all__ = [
    "TrialRecord",
    "LP",
    "HM",
    "OBJECTIVE",
    "OBJECTIVE_SE",
    "INFORMATION_OBJECTIVE",
    "ESP_INDEX",
    "SILHOUETTE_MAX",
    "CHANCE",
    "COLLISION_TIME",
    "HM_PRECONTACT",
    "CONTACT_FRACTION",
    "PEAK_FORCE",
    "PER_JOINT",
    "REALTIME",
    "MODES",
    "HARDWARE_KEYS",
    "HARDWARE_PAD_STRAIN",
    "PAD_STRAIN",
    "STUDY_FILE_ATTR",
    "SECONDS_SIMULATION",
    "WASHOUT_PERIODS",
    "EVALUATION_KEY",
    "fail_reason",
    "pruned_at_rung",
]

#: Stored names of the attributes readers pick by name.
LP = "learning_performance"
HM = "haptic_memory"
OBJECTIVE = "objective"
OBJECTIVE_SE = "objective_se"
INFORMATION_OBJECTIVE = "information_objective"
ESP_INDEX = "esp_index"
SILHOUETTE_MAX = "silhouette_max"
CHANCE = "chance"
COLLISION_TIME = "collision_time_s"
HM_PRECONTACT = "haptic_memory_precontact"
CONTACT_FRACTION = "memory_window_contact_fraction"
PEAK_FORCE = "peak_force_vertical_N"
FAIL_REASON = "fail_reason"
RUNG_SCORES = "rung_scores"
PRUNED_AT_RUNG = "pruned_at_rung"
PER_JOINT = "per_joint"
REALTIME = "realtime"
MODES = "modes"
#: The ``ipc`` analysis: its summary, the total IPC and the memory capacity of all channels.
IPC = "ipc"
IPC_TOTAL = "ipc_total"
MEMORY_CAPACITY = "memory_capacity"
#: The study attribute (not a trial's) holding the absolute path of the study file a run used.
STUDY_FILE_ATTR = "study_file"
SECONDS_SIMULATION = "seconds_simulation"
EVALUATION_KEY = "evaluation_key"
REUSED_TRIAL = "reused_trial"
#: Washout periods the evaluation simulated (fewer than the fidelity's with an adaptive washout).
WASHOUT_PERIODS = "washout_periods"
#: What :func:`codesign.parts.mapping.buildability` adds: the worst per cent error of any
#: joint's S, D or ligament, how many joints miss the tolerance, and the worst pad strain [%] at
#: the motion of the neck as built (None unless a constraint bounds it: one more simulation).
HARDWARE_PAD_STRAIN = "hardware_pad_strain_pct"
HARDWARE_KEYS = ("hardware_error_pct", "hardware_unreachable", HARDWARE_PAD_STRAIN)
#: What a trial of a study in part space records of its pads: the worst pad strain [%] at the
#: peak angles its evaluation recorded (:func:`codesign.search.parts_space.pad_strain_pct`).
PAD_STRAIN = "pad_strain_pct"

#: What every evaluated trial records from :meth:`codesign.score.evaluate.Evaluation.to_json`,
#: in this order (None where the value is NaN).
EVALUATION_KEYS: tuple[str, ...] = (
    *SCORE_KEYS,
    ESP_INDEX,
    f"{ESP_INDEX}_se",
    SILHOUETTE_MAX,
    "noise_enabled",
    PEAK_FORCE,
    CHANCE,
    COLLISION_TIME,
    HM_PRECONTACT,
    CONTACT_FRACTION,
    SECONDS_SIMULATION,
    "seconds_readout",
    WASHOUT_PERIODS,
)


#: Fields stored as JSON lists and read back as tuples.
_LISTS = ("constraint_violations", "rung_scores")


@dataclass(frozen=True)
class TrialRecord:
    """The user attributes of one trial; None where the trial did not record a field (or
    recorded NaN). Every score of :data:`codesign.score.registry.SCORES` is read as an
    attribute of its stored name (``record.learning_performance``, ``record.ipc_total``) from
    :attr:`scores` or :attr:`analysis_scores`, which the registry fills: a new score needs no
    field here. ``other`` holds any attribute that is neither (e.g. the CMA-ES tag).

    Scores are dimensionless (LP, HM, probabilities), in bits (``*_information_bits``) or as
    named; the ESP index [rad]; times [s]; the peak vertical force [N]."""

    #: The scores of :data:`codesign.score.evaluate.SCORE_KEYS` (every evaluation's) by stored
    #: name, each an attribute too (``record.objective``); None where not recorded.
    scores: Mapping[str, float | None] = field(default_factory=dict)
    esp_index: float | None = None
    esp_index_se: float | None = None
    silhouette_max: float | None = None
    noise_enabled: bool | None = None
    peak_force_vertical_N: float | None = None
    chance: float | None = None
    collision_time_s: float | None = None
    haptic_memory_precontact: float | None = None
    memory_window_contact_fraction: float | None = None
    seconds_simulation: float | None = None
    seconds_readout: float | None = None
    #: Washout periods simulated before the kept ones (the largest over the noise draws).
    washout_periods: int | None = None
    #: Results of the study's ``analyses`` (see :data:`codesign.score.evaluate.ANALYSES`).
    per_joint: Mapping[str, Any] | None = None
    realtime: Mapping[str, Any] | None = None
    modes: Mapping[str, Any] | None = None
    #: The ``ipc`` analysis (:func:`codesign.score.capacity.ipc_summary`) and, of all channels,
    #: the total IPC and the memory capacity (degree 1), both dimensionless (at most the rank).
    ipc: Mapping[str, Any] | None = None
    #: The scores of :data:`codesign.score.registry.SCORES` an analysis computes, by stored name
    #: (the IPC's ``ipc_total`` and ``memory_capacity``, dimensionless, at most the rank), each an
    #: attribute too; where the study ran it.
    analysis_scores: Mapping[str, float | None] = field(default_factory=dict)
    #: The :class:`codesign.score.fidelity.Fidelity` as a dict; set on every evaluated trial.
    fidelity: Mapping[str, Any] | None = None
    #: Worst per cent error of any joint's S, D or ligament, and the joints missing the tolerance;
    #: the worst pad strain [%] of the mapped design at its as-built motion (where bounded).
    hardware_error_pct: float | None = None
    hardware_unreachable: float | None = None
    hardware_pad_strain_pct: float | None = None
    #: A trial of a study in part space: the parts it chose, per joint
    #: (:func:`codesign.search.parts_space.parts_record`), and the worst pad strain [%] at the
    #: peak angles its evaluation recorded.
    parts: Mapping[str, Any] | None = None
    pad_strain_pct: float | None = None
    #: One violation per study constraint, <= 0 where satisfied.
    constraint_violations: tuple[float, ...] | None = None
    fail_reason: str | None = None
    seconds_trial: float | None = None
    #: :func:`codesign.score.evaluate.evaluation_key` of the trial's design, fidelity, seeds and
    #: analyses; set on every trial a worker starts to evaluate.
    evaluation_key: str | None = None
    #: The number of the COMPLETE trial of the same key whose result this trial reused instead of
    #: simulating again (None: evaluated here).
    reused_trial: int | None = None
    #: Multi-fidelity search (a study's ``[pruner]``): the score of each lower rung this trial
    #: ran, cheapest first (step, fidelity sizes, objective value and its standard error, LP, HM,
    #: seconds), never its full result; and on a trial the pruner stopped, the rung it reached.
    rung_scores: tuple[Mapping[str, Any], ...] | None = None
    pruned_at_rung: int | None = None
    other: Mapping[str, Any] = field(default_factory=dict)

    # -- writing
    @classmethod
    def of_evaluation(
        cls,
        summary: Mapping[str, Any],
        analyses: Iterable[str] = (),
        hardware: bool = False,
        constraint_violations: Iterable[float] | None = None,
    ) -> TrialRecord:
        """The record of an evaluated trial from its ``Evaluation.to_json()`` ``summary`` (plus
        the hardware metrics of :func:`codesign.parts.mapping.buildability` where ``hardware``):
        :data:`EVALUATION_KEYS`, the fidelity and the ``analyses`` the evaluation added."""
        values: dict[str, Any] = {k: summary[k] for k in (*EVALUATION_KEYS, *analyses)}
        values["fidelity"] = summary["fidelity"]
        if hardware:
            values.update({k: summary[k] for k in HARDWARE_KEYS})
        if constraint_violations is not None:
            values["constraint_violations"] = tuple(constraint_violations)
        return cls(**_fields_of(values))

    def attrs(self) -> dict[str, Any]:
        """The user attributes this record stores, in the order they are written: on an
        evaluated trial (``fidelity`` set) every key of :data:`EVALUATION_KEYS`, None included;
        any other field where set; then ``other``."""
        evaluated = self.fidelity is not None
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "other":
                continue
            if f.name in _SCORE_FIELDS:  # the registry's names, in its order
                held: Mapping[str, float | None] = getattr(self, f.name)
                names = SCORE_KEYS if f.name == "scores" else _ANALYSIS_SCORE_KEYS
                out.update(
                    {
                        k: held.get(k)
                        for k in names
                        if held.get(k) is not None or (evaluated and k in EVALUATION_KEYS)
                    }
                )
                continue
            value = getattr(self, f.name)
            if value is not None or (evaluated and f.name in EVALUATION_KEYS):
                out[f.name] = list(value) if f.name in _LISTS else value
        out.update(self.other)
        return out

    def write(self, trial: optuna.Trial) -> None:
        """Store the record on the running ``trial`` (see :meth:`attrs`)."""
        for key, value in self.attrs().items():
            trial.set_user_attr(key, value)

    # -- reading
    @classmethod
    def from_attrs(cls, attrs: Mapping[str, Any]) -> TrialRecord:
        """The record of stored user attributes (a trial's ``user_attrs``, a report row's)."""
        values = _fields_of(attrs)
        for name in _LISTS:
            if values.get(name) is not None:
                values[name] = tuple(values[name])
        return cls(**values)

    @classmethod
    def from_trial(cls, trial: FrozenTrial) -> TrialRecord:
        return cls.from_attrs(trial.user_attrs)

    def get(self, name: str, default: Any = None) -> Any:
        """The attribute stored as ``name`` (a field or one of ``other``); ``default`` where the
        trial recorded none (or None)."""
        if is_score_key(name) or name in _PLAIN_FIELDS:
            value = getattr(self, name)
        else:
            value = self.other.get(name)
        return default if value is None else value

    def __getattr__(self, name: str) -> float | None:
        """A score of :data:`codesign.score.registry.SCORES` by its stored name, from
        :attr:`scores` or :attr:`analysis_scores` (None where not recorded); any other missing
        name raises AttributeError."""
        if name.startswith("__") or not is_score_key(name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        own = self.__dict__  # not self.scores: no recursion before the fields are set
        value: float | None = own.get("scores", {}).get(name, own.get("analysis_scores", {}).get(name))
        return value

    @property
    def feasible(self) -> bool:
        """Every constraint violation <= 0 (True without constraints)."""
        return all(v <= 0 for v in self.constraint_violations or ())


#: The fields that hold the registry's scores by stored name (:class:`TrialRecord`).
_SCORE_FIELDS = ("scores", "analysis_scores")
#: The stored names of the analyses' scores, in the registry's order.
_ANALYSIS_SCORE_KEYS = tuple(k for s in SCORES if s.analysis is not None for k in stored_keys(s))
#: The fields that are stored attributes of their own names.
_PLAIN_FIELDS = frozenset(f.name for f in dataclasses.fields(TrialRecord)) - {"other", *_SCORE_FIELDS}


def _fields_of(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """:class:`TrialRecord`'s fields from stored attributes ``attrs``: a score of the registry
    into ``scores`` (every evaluation's) or ``analysis_scores``, a field by its name, the rest
    into ``other``."""
    scores: dict[str, Any] = {}
    analysis_scores: dict[str, Any] = {}
    values: dict[str, Any] = {}
    other: dict[str, Any] = {}
    for k, v in attrs.items():
        if is_score_key(k):
            (scores if k in SCORE_KEYS else analysis_scores)[k] = v
        else:
            (values if k in _PLAIN_FIELDS else other)[k] = v
    return {**values, "scores": scores, "analysis_scores": analysis_scores, "other": other}


def fail_reason(trial: FrozenTrial) -> str | None:
    """Why the trial failed, where it recorded a reason (a diverged or unbuildable design; a
    worker killed mid-trial leaves none). Reads that one attribute only: for loops over every
    trial of a study."""
    return trial.user_attrs.get(FAIL_REASON)


def pruned_at_rung(trial: FrozenTrial) -> int | None:
    """The rung (0: the cheapest) at which a study's pruner stopped the trial; None for any
    other trial (a PRUNED trial without it gave way to the budget or another worker's grid
    point, and evaluated nothing). Reads that one attribute only."""
    value = trial.user_attrs.get(PRUNED_AT_RUNG)
    return None if value is None else int(value)
