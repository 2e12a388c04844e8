"""The storage (URL, heartbeat variables, artifact store) and the trial record."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import optuna
import pytest

from codesign.exceptions import CodesignError
from codesign.score.evaluate import ANALYSES, SCORE_KEYS
from codesign.score.registry import SCORE_ANALYSES, SCORES, stored_keys
from codesign.search.study import CONSTRAINT_METRICS, HARDWARE_METRICS, OBJECTIVE_KEYS
from codesign.store.record import EVALUATION_KEYS, TrialRecord, fail_reason
from codesign.store.storage import artifact_store, default_url, grace_s, heartbeat_s, open_storage

#: The names stored studies in runs/ hold: a rename would hide their values.
STORED_NAMES = (
    *SCORE_KEYS,
    "esp_index", "esp_index_se", "silhouette_max", "noise_enabled", "peak_force_vertical_N", "chance",
    "collision_time_s", "haptic_memory_precontact", "memory_window_contact_fraction",
    "seconds_simulation", "seconds_readout", "washout_periods", "per_joint", "realtime", "modes", "ipc", "ipc_total",
    "memory_capacity", "effective_rank", "fidelity",
    "hardware_error_pct", "hardware_unreachable", "hardware_pad_strain_pct", "parts", "pad_strain_pct", "constraint_violations", "fail_reason",
    "seconds_trial",
    "evaluation_key", "reused_trial", "rung_scores", "pruned_at_rung",
)  # fmt: skip


def test_record_fields_are_the_stored_names() -> None:
    # Every stored name is read into the record (none left in ``other``) and written back as it
    # was, in the stored order: the fields' own and the registry's scores (their ``_se``).
    record = TrialRecord.from_attrs(dict.fromkeys(STORED_NAMES, [1]))
    assert record.other == {} and tuple(record.attrs()) == STORED_NAMES
    names = set(STORED_NAMES)
    assert {k for s in SCORES for k in stored_keys(s)} <= names
    assert set(EVALUATION_KEYS) <= names
    assert set(HARDWARE_METRICS) | set(CONSTRAINT_METRICS) <= names
    assert {k for keys in OBJECTIVE_KEYS.values() for k in keys} <= names  # what a study maximizes
    # The series is an artifact, not an attribute; a score's own analysis stores its scores.
    assert set(ANALYSES) - {"series", *SCORE_ANALYSES} <= names


def _summary() -> dict:
    s = {k: 0.5 for k in EVALUATION_KEYS}
    s |= {"learning_performance_se": None, "noise_enabled": True, "fidelity": {"name": "quick"}}
    s |= {
        "per_joint": {"learning_performance": [0.1] * 17},
        "hardware_error_pct": 3.0,
        "hardware_unreachable": 0.0,
        "hardware_pad_strain_pct": 27.5,
    }
    return s


def test_record_round_trip_through_a_trial() -> None:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    trial = study.ask()
    record = TrialRecord.of_evaluation(
        _summary(), ["per_joint"], hardware=True, constraint_violations=[-1.0, 0.2]
    )
    record.write(trial)
    TrialRecord(seconds_trial=1.5).write(trial)
    study.tell(trial, 0.5)
    frozen = study.get_trials()[0]
    attrs = frozen.user_attrs
    assert list(attrs)[: len(EVALUATION_KEYS)] == list(EVALUATION_KEYS)
    assert "learning_performance_se" in attrs and attrs["learning_performance_se"] is None  # NaN as None
    assert attrs["constraint_violations"] == [-1.0, 0.2] and "fail_reason" not in attrs
    back = TrialRecord.from_trial(frozen)
    assert back == dataclasses.replace(record, seconds_trial=1.5)
    assert back.learning_performance == 0.5 and back.per_joint == {"learning_performance": [0.1] * 17}
    assert not back.feasible and fail_reason(frozen) is None
    assert back.get("learning_performance_se", math.nan) != back.get("learning_performance_se", math.nan)
    assert back.get("no_such_attribute") is None


def test_a_failure_records_its_reason_only() -> None:
    record = TrialRecord(fail_reason="diverged at step 3")
    assert record.attrs() == {"fail_reason": "diverged at step 3"}
    assert record.feasible


def test_unknown_attributes_are_kept_as_other() -> None:
    record = TrialRecord.from_attrs({"cma": [0, 1, 2], "objective": 0.25})
    assert record.objective == 0.25 and record.other == {"cma": [0, 1, 2]}
    assert record.get("cma") == [0, 1, 2] and record.attrs() == {"objective": 0.25, "cma": [0, 1, 2]}


def test_a_score_is_an_attribute_of_its_stored_name_and_nothing_else_is() -> None:
    record = TrialRecord.from_attrs({"effective_rank": 4.5, "ipc_total": 2.0, "objective_se": 0.1})
    assert record.effective_rank == 4.5 and record.get("ipc_total") == 2.0 and record.objective_se == 0.1
    assert record.haptic_memory is None and record.get("memory_capacity", -1.0) == -1.0
    assert record.scores == {"objective_se": 0.1}
    assert record.analysis_scores == {"effective_rank": 4.5, "ipc_total": 2.0}
    assert list(record.attrs()) == ["objective_se", "ipc_total", "effective_rank"]  # the registry's order
    with pytest.raises(AttributeError, match="no_such_score"):
        _ = record.no_such_score


def test_default_url(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert default_url("s") == "sqlite:///runs/s/study.db" and not (tmp_path / "runs").exists()
    assert default_url("s", "postgresql://h/db") == "postgresql://h/db"
    assert default_url("s", create=True) == "sqlite:///runs/s/study.db" and (tmp_path / "runs/s").is_dir()


def test_artifact_store_beside_sqlite_else_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    artifact_store(f"sqlite:///{tmp_path / 'a' / 'study.db'}")
    assert (tmp_path / "a/artifacts").is_dir()
    monkeypatch.setenv("CODESIGN_ARTIFACTS", str(tmp_path / "elsewhere"))
    artifact_store("postgresql://host/db")
    assert (tmp_path / "elsewhere").is_dir()


def test_heartbeat_variables(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert (heartbeat_s(), grace_s()) == (10, 30)
    monkeypatch.setenv("CODESIGN_HEARTBEAT_S", "2")
    monkeypatch.setenv("CODESIGN_GRACE_S", "5")
    storage = open_storage(f"sqlite:///{tmp_path / 'study.db'}")
    assert (storage.get_heartbeat_interval(), heartbeat_s(), grace_s()) == (2, 2, 5)
    monkeypatch.setenv("CODESIGN_GRACE_S", "0")
    with pytest.raises(CodesignError, match=r"CODESIGN_GRACE_S='0': expected a whole number of seconds >= 1"):
        open_storage(f"sqlite:///{tmp_path / 'study.db'}")
