"""The storage of a study: its URL, the RDB storage a worker opens and the artifact store.

A study's default storage is the SQLite file ``runs/<name>/study.db`` (:data:`RUNS_DIR`; a study
name is one folder name, :data:`STUDY_NAME`); any SQLAlchemy URL (PostgreSQL for many machines)
works too. A plain ``postgresql://`` URL uses psycopg 3, the ``postgres`` extra's driver and
SQLAlchemy's default for it, so the same URL works with stock Optuna (``optuna studies
--storage postgresql://...``); where only psycopg2 is installed, codesign uses that instead. A
URL that cannot be opened is one :class:`~codesign.exceptions.SpecError`, and every URL shown or
written goes through :func:`redact_url` (no password). Artifacts (a trial's
MJCF, metrics JSON and time series) go to the folder ``artifacts`` beside a SQLite file, else to
``$CODESIGN_ARTIFACTS`` (default ``runs/artifacts``).

The heartbeat of a running trial is written every :data:`HEARTBEAT_S` = 10 s; a trial whose
heartbeat is older than :data:`GRACE_S` = 30 s is failed and retried by the next worker. The
environment variables ``CODESIGN_HEARTBEAT_S`` and ``CODESIGN_GRACE_S`` (seconds, read when the
storage is opened) override both, e.g. for tests that kill a worker.
"""

from __future__ import annotations

import importlib.util
import os
import re
import time
import warnings
from pathlib import Path
from typing import Any

import optuna

from codesign.exceptions import CodesignError, SpecError

__all__ = [
    "RUNS_DIR",
    "STUDY_NAME",
    "MAX_RETRIES",
    "default_url",
    "check_study_name",
    "redact_url",
    "heartbeat_s",
    "grace_s",
    "open_storage",
    "read_storage",
    "artifact_store",
]

RUNS_DIR = Path("runs")
HEARTBEAT_S = 10
GRACE_S = 30
#: How often one trial is run again after its worker died or it was interrupted.
MAX_RETRIES = 3
#: A study name: one folder name under ``runs/`` (never ``.`` or ``..``), at most 100 characters,
#: ASCII only, so that it is the same file name and storage key on every file system and database.
STUDY_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
#: Seconds a PostgreSQL (or other server) connection may take before it is refused, unless the
#: URL sets ``connect_timeout`` itself.
CONNECT_TIMEOUT_S = 10

_ALLOWED = (
    "expected sqlite:///relative/path.db, sqlite:////absolute/path.db or postgresql://user:password@host/db"
)


def check_study_name(source: str, name: object, field: str = "name") -> str:
    """``name`` if it is a study name (:data:`STUDY_NAME`), else a one-line SpecError."""
    if not isinstance(name, str) or not STUDY_NAME.fullmatch(name):
        raise SpecError(
            source,
            field,
            name,
            "expected 1 to 100 ASCII letters (A-Z, a-z), digits, '_', '-' or '.', starting with a "
            "letter or digit (the study's folder under runs/ and its name in any storage)",
        )
    return name


def redact_url(url: str) -> str:
    """``url`` as it may be shown or written: its password (and a ``password=`` query value)
    replaced by ``***``; also for a string SQLAlchemy cannot parse."""
    import sqlalchemy.exc
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except (sqlalchemy.exc.ArgumentError, ValueError, TypeError):
        # Not a URL SQLAlchemy reads: hide everything between "://" and the last "@".
        shown = re.sub(r"://.*@", "://***@", str(url))
    else:
        # As given, unless it holds a password (SQLAlchemy renders it masked).
        shown = parsed.render_as_string(hide_password=True) if parsed.password is not None else url
        # A password holding "@" that SQLAlchemy splits at its first "@": up to the last one.
        shown = re.sub(r"^([^:/?#]*://[^:/?#@]*):[^/?#]*@", r"\1:***@", shown)
    return re.sub(r"(?i)([?&](?:password|passwd|pwd)=)[^&#]*", r"\1***", shown)


def default_url(name: str, storage: str | None = None, *, create: bool = False) -> str:
    """``storage``, or the default storage of study ``name``: ``sqlite:///runs/<name>/study.db``
    (with ``create``, its folder is made).

    Raises:
      SpecError: without ``storage``, a name that is not one folder name (:data:`STUDY_NAME`).
    """
    if storage:
        return storage
    check_study_name(name, name)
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


def _refuse(url: str, why: str) -> SpecError:
    return SpecError("--storage", "storage", redact_url(url), why)


def _first_line(exc: BaseException, url: str) -> str:
    """The driver's own words for ``exc`` (its first line), without the URL's password."""
    import sqlalchemy.exc
    from sqlalchemy.engine import make_url

    text = str(getattr(exc, "orig", None) or exc).strip().splitlines()
    line = text[0].strip() if text else type(exc).__name__
    try:
        password = make_url(url).password
    except sqlalchemy.exc.ArgumentError:  # an unparsable URL opens nothing: not reached
        password = None
    return line.replace(str(password), "***") if password else line


def checked_url(url: str, *, create: bool = False) -> str:
    """The URL a storage is opened with: ``url`` checked, and a plain ``postgresql://`` given the
    psycopg2 driver where psycopg (3, the ``postgres`` extra's and SQLAlchemy's default) is not
    installed but psycopg2 is (an environment from before the extra changed).

    Checks what can be checked before connecting: the URL parses, its database kind and driver
    are installed, a SQLite URL names a file whose folder exists (and, unless ``create``, the
    file itself).

    Raises:
      SpecError: ``--storage: storage = '<url without password>': <what is wrong>``.
    """
    import sqlalchemy.exc
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except (sqlalchemy.exc.ArgumentError, ValueError, TypeError):
        raise _refuse(url, f"not a database URL; {_ALLOWED}") from None
    driver = parsed.drivername
    if driver == "postgresql" and not _importable("psycopg") and _importable("psycopg2"):
        parsed = parsed.set(drivername="postgresql+psycopg2")
    try:
        dialect = parsed.get_dialect()
    except sqlalchemy.exc.NoSuchModuleError:
        raise _refuse(url, f"unknown database {parsed.drivername!r}; {_ALLOWED}") from None
    try:
        dialect.import_dbapi()
    except ImportError as exc:
        if parsed.get_backend_name() == "postgresql" and parsed.get_driver_name() == "psycopg2":
            why = (
                "psycopg2 is not installed: use postgresql:// with pip install -e '.[postgres]' "
                "(psycopg 3), or pip install psycopg2-binary"
            )
        elif parsed.get_backend_name() == "postgresql":
            why = "no PostgreSQL driver installed: pip install -e '.[postgres]' (psycopg 3)"
        else:
            why = f"its driver is not installed (no module {exc.name!r})"
        raise _refuse(url, why) from None
    if parsed.get_backend_name() == "sqlite":
        _check_sqlite(url, parsed.host, parsed.database, create)
    return url if parsed.drivername == driver else parsed.render_as_string(hide_password=False)


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a parent that fails to import, a module set to None
        return False


def _check_sqlite(url: str, host: str | None, database: str | None, create: bool) -> None:
    if host or not database or database == ":memory:" or database.startswith("file:"):
        raise _refuse(
            url, "expected a SQLite file: sqlite:///relative/path.db or sqlite:////absolute/path.db"
        )
    path = Path(database)
    if path.is_dir():
        raise _refuse(url, f"{path} is a folder, not a SQLite file")
    if not create and not path.is_file():
        raise _refuse(url, f"no such SQLite file {path}")
    if not path.parent.is_dir():
        raise _refuse(url, f"no such folder {path.parent}; make it first")


def _rdb(url: str, create: bool, **kwargs: Any) -> optuna.storages.RDBStorage:
    """Open an RDB storage on ``url``; a URL that cannot be opened is one SpecError."""
    import sqlalchemy.exc
    from sqlalchemy.engine import make_url

    given, url = url, checked_url(url, create=create)
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        connect_args: dict[str, Any] = {"timeout": 60}
    elif parsed.get_driver_name() in ("psycopg2", "psycopg") and "connect_timeout" not in parsed.query:
        connect_args = {"connect_timeout": CONNECT_TIMEOUT_S}
    else:
        connect_args = {}
    # Workers started at the same moment on a new database race to create its tables ("already
    # exists" or a unique constraint fails in one of them); the loser finds them made next time.
    for attempt in range(5):
        try:
            return optuna.storages.RDBStorage(
                url, engine_kwargs={"connect_args": connect_args} if connect_args else None, **kwargs
            )
        except (
            sqlalchemy.exc.IntegrityError,
            sqlalchemy.exc.OperationalError,
            sqlalchemy.exc.ProgrammingError,
        ) as exc:
            race = not isinstance(exc, sqlalchemy.exc.OperationalError) or any(
                word in str(exc) for word in ("already exists", "locked", "deadlock")
            )
            if attempt == 4 or not race:
                raise _refuse(given, f"cannot open it: {_first_line(exc, url)}") from None
            time.sleep(0.2 * (attempt + 1))
        except sqlalchemy.exc.SQLAlchemyError as exc:
            raise _refuse(given, f"cannot open it: {_first_line(exc, url)}") from None
    raise AssertionError("unreachable")


def open_storage(url: str) -> optuna.storages.RDBStorage:
    """The storage a worker runs trials on: heartbeat, grace period, and up to :data:`MAX_RETRIES`
    retries of a trial whose worker died. A new SQLite file is made (its folder must exist).

    Raises:
      CodesignError: a heartbeat or grace variable that is not a whole number of seconds >= 1.
      SpecError: a URL that cannot be opened (:func:`checked_url`; a server that does not answer
        within :data:`CONNECT_TIMEOUT_S`).
    """
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return _rdb(
        url,
        True,
        heartbeat_interval=heartbeat_s(),
        grace_period=grace_s(),
        heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(
            max_retry=MAX_RETRIES
        ),
    )


def read_storage(url: str) -> optuna.storages.RDBStorage:
    """The storage a reader (plots, the report, a build sheet) opens: no heartbeat; a SQLite
    file must exist.

    Raises:
      SpecError: a URL that cannot be opened (:func:`checked_url`).
    """
    return _rdb(url, False)


def artifact_store(url: str) -> optuna.artifacts.FileSystemArtifactStore:
    """The artifact store of the storage ``url``: ``artifacts/`` beside a SQLite file, else
    ``$CODESIGN_ARTIFACTS`` (default ``runs/artifacts``); the folder is made."""
    if url.startswith("sqlite:///"):
        folder = Path(url.removeprefix("sqlite:///")).parent / "artifacts"
    else:
        folder = Path(os.environ.get("CODESIGN_ARTIFACTS", RUNS_DIR / "artifacts"))
    folder.mkdir(parents=True, exist_ok=True)
    return optuna.artifacts.FileSystemArtifactStore(str(folder))
