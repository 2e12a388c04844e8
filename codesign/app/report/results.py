"""Study results as plain rows: what the paper report reads from a storage (no matplotlib).

A :class:`StudyResults` holds the COMPLETE trials of one stored study: each :class:`Row` has the
trial's parameters, its user attributes (LP, HM, ESP index, the extras of the study's
``analyses``) and, where the study kept them (``analyses = ["series"]``), the time series of
:meth:`codesign.score.evaluate.Evaluation.series` read back from the trial's ``series.npz`` artifact.
The report recognizes the studies of ``studies/paper/`` and the sensitivity studies of
``studies/noise/`` by name (:data:`ROLES`), and tells the setting a study ran in from what its
trials ran with (:func:`setting_of`): the paper's (``studies/paper/ideal/``) or the realistic one.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import optuna
from optuna.trial import TrialState

from codesign.exceptions import SpecError
from codesign.search.analysis import check_stale, load_results
from codesign.store.record import TrialRecord, fail_reason
from codesign.store.storage import artifact_store, default_url, read_storage

__all__ = [
    "PAPER_SETTING",
    "REALISTIC",
    "ROLES",
    "Row",
    "SETTINGS",
    "SETTING_FOLDERS",
    "SETTING_TITLES",
    "StudyResults",
    "load_study_results",
    "setting_of",
]

#: Study name (without a ``_full`` suffix) -> the part of the paper it reproduces.
ROLES = {
    "paper_input_grid": "input_grid",
    "paper_bodies": "bodies",
    "paper_two_region": "two_region",
    "paper_three_region": "three_region",
    "paper_ligaments": "ligaments",
    "paper_realtime": "realtime",
    "paper_realtime_three": "realtime",  # the same at 3 classes, like the robot
    # The checks behind the model notes (studies/paper/checks/).
    "paper_check_washout_2": "check_washout_2",
    "paper_check_washout_10": "check_washout_10",
    "paper_check_plate_height": "check_plate_height",
    "paper_check_joint_friction": "check_joint_friction",
    # The sensitivity of the realistic evaluation to its assumed parts (studies/noise/).
    "noise_motor_sensitivity": "check_motor_jitter",
    "noise_sensors_sensitivity": "check_sensors",
}


#: Suffixes of a study name that keep its role: the paper fidelity, the paper's setting.
_ROLE_SUFFIXES = ("_full", "_ideal")

#: The settings the report measures each claim in, in the order it shows them.
PAPER_SETTING = "paper_setting"
REALISTIC = "realistic"
SETTINGS = (PAPER_SETTING, REALISTIC)
#: A study in neither (noise on in some trials and off in others; noise on with the paper's
#: contact): shown among the studies, used by no claim.
OTHER_SETTING = "other"
SETTING_TITLES = {
    PAPER_SETTING: "paper's setting",
    REALISTIC: "realistic",
    OTHER_SETTING: "other",
}
#: Where the studies of each setting are.
SETTING_FOLDERS = {PAPER_SETTING: "studies/paper/ideal/", REALISTIC: "studies/paper/"}


def setting_of(noise_enabled: Sequence[bool], contact_model: str | None) -> str:
    """The setting of a study from what its trials ran with: the noise of each trial and the
    base's contact model (None: the spec has no such option, so the contact is the paper's
    MuJoCo soft contact, the only one).

    :data:`PAPER_SETTING` where every trial ran with noise off (the paper's idealized sensors)
    and the paper's contact; :data:`REALISTIC` where every trial ran with noise on (the robot's
    sensors and disturbances) and the model's own contact (the only one, or any but the
    paper's); :data:`OTHER_SETTING` otherwise, or with no trials. The contact models' names are
    ``environment.contact_model`` of the spec (issue 24: ``"paper"`` names the paper's)."""
    paper_contact = contact_model in (None, "paper")
    own_contact = contact_model != "paper"
    if noise_enabled and not any(noise_enabled) and paper_contact:
        return PAPER_SETTING
    if noise_enabled and all(noise_enabled) and own_contact:
        return REALISTIC
    return OTHER_SETTING


class Row(NamedTuple):
    """One COMPLETE trial: ``params`` (name -> value), ``attrs`` (its user attributes, named as
    :class:`~codesign.store.record.TrialRecord` names them) and ``series`` (name -> array, empty
    where the study kept none)."""

    number: int
    params: dict[str, Any]
    attrs: dict[str, Any]
    series: dict[str, np.ndarray]

    @property
    def record(self) -> TrialRecord:
        """The trial's record, read from ``attrs``."""
        return TrialRecord.from_attrs(self.attrs)


class StudyResults(NamedTuple):
    """The rows of one study, its name, role, fidelity name and trial counts; ``n_stale`` its
    stored results this code would not give (:func:`codesign.search.analysis.check_stale`;
    None: not checked, no study file); ``setting`` the setting it ran in (:func:`setting_of`);
    ``base`` its study file's base design (spec file layout, defaults filled in, the study's
    ``base_changes`` applied; empty without a study file) and ``presets`` what each preset of a
    categorical parameter sets (parameter -> choice -> spec tables; empty without a study
    file): what a report sentence about the study's design reads its numbers from; ``n_budget``
    its study file's trial budget (None: no study file), so that a study still running or cut
    short is told from a finished one (:attr:`finished`)."""

    name: str
    role: str
    fidelity: str
    rows: list[Row]
    n_failed: int
    seconds: float
    n_stale: int | None = None
    setting: str = REALISTIC
    base: Mapping[str, Any] | None = None
    presets: Mapping[str, Mapping[str, Any]] | None = None
    n_budget: int | None = None

    @property
    def finished(self) -> bool:
        """Whether every trial of its budget ended (complete, or failed with a reason such as a
        diverged simulation); True without a study file (no budget to compare with)."""
        return self.n_budget is None or len(self.rows) + self.n_failed >= self.n_budget

    def where(self, **params: Any) -> list[Row]:
        """Rows whose parameters equal every given value (floats to 1e-9 relative)."""

        def match(a: Any, b: Any) -> bool:
            if isinstance(a, float) or isinstance(b, float):
                return bool(np.isclose(float(a), float(b), rtol=1e-9, atol=0.0))
            return bool(a == b)

        return [
            r for r in self.rows if all(k in r.params and match(r.params[k], v) for k, v in params.items())
        ]

    def values(self, name: str) -> list[Any]:
        """The distinct values of parameter ``name``, sorted."""
        return sorted({r.params[name] for r in self.rows if name in r.params})


def role_of(name: str) -> str:
    """The report role of a study name; raises SpecError for a study the report cannot use."""
    key = name
    while key.endswith(_ROLE_SUFFIXES):
        key = next(key.removesuffix(s) for s in _ROLE_SUFFIXES if key.endswith(s))
    if key not in ROLES:
        raise SpecError(
            name, "study", name, f"the report reads the studies of studies/paper/: {', '.join(ROLES)}"
        )
    return ROLES[key]


def _series(
    storage: optuna.storages.BaseStorage,
    trial: optuna.trial.FrozenTrial,
    store: optuna.artifacts.FileSystemArtifactStore,
) -> dict[str, np.ndarray]:
    metas = [
        m
        for m in optuna.artifacts.get_all_artifact_meta(trial, storage=storage)
        if m.filename == "series.npz"
    ]
    if not metas:
        return {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "series.npz"
        optuna.artifacts.download_artifact(
            artifact_store=store, file_path=str(path), artifact_id=metas[-1].artifact_id
        )
        with np.load(path) as z:
            return {k: z[k] for k in z.files}


def load_study_results(ref: str, storage: str | None = None) -> StudyResults:
    """Read a stored study (a study TOML path or name; default storage as ``codesign plot``).

    Raises:
      SpecError: no such study, or one the report does not know (:data:`ROLES`).
    """
    ostudy, study = load_results(ref, storage)
    role = role_of(ostudy.study_name)
    stale = check_stale(ostudy, study, storage)  # one warning line where its numbers are old
    url = default_url(ostudy.study_name, storage)
    rdb, store = read_storage(url), artifact_store(url)
    trials = ostudy.get_trials(deepcopy=False)
    rows = []
    for t in trials:
        if t.state != TrialState.COMPLETE:
            continue
        rows.append(Row(t.number, dict(t.params), dict(t.user_attrs), _series(rdb, t, store)))
    failed = sum(1 for t in trials if t.state == TrialState.FAIL and fail_reason(t) is not None)
    seconds = float(sum(TrialRecord.from_trial(t).seconds_trial or 0.0 for t in trials))
    fidelity = next(((r.record.fidelity or {}).get("name", "?") for r in rows), "?")
    n_stale = None if stale is None else stale.n_stale
    base = dict(study.base.raw) if study is not None else {}
    presets = {p.name: dict(p.presets) for p in study.parameters if p.presets} if study is not None else {}
    default_noise = bool(base.get("noise", {}).get("enabled", True))
    noise = [r.record.noise_enabled for r in rows]
    setting = setting_of(
        [default_noise if n is None else bool(n) for n in noise],
        base.get("environment", {}).get("contact_model"),
    )
    budget = study.n_trials if study is not None else None
    return StudyResults(
        ostudy.study_name, role, fidelity, rows, failed, seconds, n_stale, setting, base, presets, budget
    )
