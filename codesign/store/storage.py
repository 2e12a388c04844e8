"""The storage of a study: its URL, the RDB storage a worker opens and the artifact store.

A study's default storage is the SQLite file ``runs/<name>/study.db`` (:data:`RUNS_DIR`); any
SQLAlchemy URL (PostgreSQL for many machines) works too. Artifacts (a trial's MJCF, metrics JSON
and time series) go to the folder ``artifacts`` beside a SQLite file, else to
``$CODESIGN_ARTIFACTS`` (default ``runs/artifacts``).

The heartbeat of a running trial is written every :data:`HEARTBEAT_S` = 10 s; a trial whose
heartbeat is older than :data:`GRACE_S` = 30 s is failed and retried by the next worker. The
environment variables ``CODESIGN_HEARTBEAT_S`` and ``CODESIGN_GRACE_S`` (seconds, read when the
storage is opened) override both, e.g. for tests that kill a worker.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import optuna

from codesign.exceptions import CodesignError

__all__ = [
    "RUNS_DIR",
    "HEARTBEAT_S",
    "GRACE_S",
    "default_url",
    "heartbeat_s",
    "grace_s",
    "open_storage",
    "read_storage",
    "artifact_store",
]

RUNS_DIR = Path("runs")
HEARTBEAT_S = 10
GRACE_S = 30


def default_url(name: str, storage: str | None = None, *, create: bool = False) -> str:
    """``storage``, or the default storage of study ``name``: ``sqlite:///runs/<name>/study.db``
    (with ``create``, its folder is made)."""
    if storage:
        return storage
    folder = RUNS_DIR / name
    if create:
        folder.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{folder / 'study.db'}"


def _seconds(variable: str, default: int) -> int:
    value = os.environ.get(variable, "")
    if not value:
        return default
    try:
        seconds = int(value)
    except ValueError:
        seconds = 0
    if seconds < 1:
        raise CodesignError(f"{variable}={value!r}: expected a whole number of seconds >= 1")
    return seconds


def heartbeat_s() -> int:
    """The heartbeat interval [s]: ``$CODESIGN_HEARTBEAT_S`` or :data:`HEARTBEAT_S`."""
    return _seconds("CODESIGN_HEARTBEAT_S", HEARTBEAT_S)


def grace_s() -> int:
    """The grace period [s] after which a silent running trial is failed: ``$CODESIGN_GRACE_S``
    or :data:`GRACE_S`."""
    return _seconds("CODESIGN_GRACE_S", GRACE_S)


def open_storage(url: str) -> optuna.storages.RDBStorage:
    """The storage a worker runs trials on: heartbeat, grace period, and up to three retries of
    a trial whose worker died.

    Raises:
      CodesignError: a heartbeat or grace variable that is not a whole number of seconds >= 1.
    """
    import sqlalchemy.exc

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # Workers started at the same moment on a new database race to create its tables ("already
    # exists" or a unique constraint fails in one of them); the loser finds them made next time.
    for attempt in range(5):
        try:
            return optuna.storages.RDBStorage(
                url,
                engine_kwargs={"connect_args": {"timeout": 60}} if url.startswith("sqlite") else None,
                heartbeat_interval=heartbeat_s(),
                grace_period=grace_s(),
                heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3),
            )
        except (
            sqlalchemy.exc.IntegrityError,
            sqlalchemy.exc.OperationalError,
            sqlalchemy.exc.ProgrammingError,
        ):
            if attempt == 4:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def read_storage(url: str) -> optuna.storages.RDBStorage:
    """The storage a reader (plots, the report, a build sheet) opens: no heartbeat."""
    return optuna.storages.RDBStorage(url)


def artifact_store(url: str) -> optuna.artifacts.FileSystemArtifactStore:
    """The artifact store of the storage ``url``: ``artifacts/`` beside a SQLite file, else
    ``$CODESIGN_ARTIFACTS`` (default ``runs/artifacts``); the folder is made."""
    if url.startswith("sqlite:///"):
        folder = Path(url.removeprefix("sqlite:///")).parent / "artifacts"
    else:
        folder = Path(os.environ.get("CODESIGN_ARTIFACTS", RUNS_DIR / "artifacts"))
    folder.mkdir(parents=True, exist_ok=True)
    return optuna.artifacts.FileSystemArtifactStore(str(folder))
