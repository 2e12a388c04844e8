"""A throwaway PostgreSQL server for measurements (``codesign bench workers``).

:func:`temporary_postgres` starts a server on a data folder in a temporary directory: no TCP
(a Unix socket in that directory only), trust authentication, ``fsync`` off (nothing here has to
survive a crash), and stops and removes it afterwards. The binaries (``initdb``, ``pg_ctl``,
``createdb``) come from ``PATH`` or the newest Debian install (``/usr/lib/postgresql/<v>/bin``).
PostgreSQL refuses to run as root, so as root the server runs as the ``postgres`` system user
that Debian's package creates. The fixture of ``tests/store/test_postgres.py`` uses it too.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from codesign.exceptions import SpecError

__all__ = ["temporary_postgres"]

_TOOLS = ("initdb", "pg_ctl", "createdb")


def postgres_bin() -> Path | None:
    """The folder holding initdb, pg_ctl and createdb: beside ``initdb`` on PATH (symbolic links
    resolved), or the newest Debian install; None where there is none."""
    found = shutil.which("initdb")
    folders = [str(Path(found).resolve().parent)] if found else []
    folders += sorted(
        glob.glob("/usr/lib/postgresql/*/bin"),
        key=lambda p: int(p.split("/")[-2].split(".")[0]),
        reverse=True,
    )
    for folder in folders:
        if all((Path(folder) / tool).is_file() for tool in _TOOLS):
            return Path(folder)
    return None


def _required_bin() -> Path:
    """:func:`postgres_bin`, or a one-line error saying what to install."""
    bindir = postgres_bin()
    if bindir is None:
        raise SpecError(
            "--workers",
            "postgres",
            None,
            "PostgreSQL's initdb, pg_ctl and createdb: apt-get install postgresql",
        )
    return bindir


def _as_server_user(root: Path) -> list[str]:
    """The command prefix that runs a tool as the server's user: none, or as root ``runuser`` to
    the ``postgres`` system user, who is given ``root`` (the temporary folder, removed on error)."""
    if os.geteuid() != 0:
        return []
    try:
        user = pwd.getpwnam("postgres")
    except KeyError:
        shutil.rmtree(root, ignore_errors=True)
        raise SpecError(
            "--workers", "user", "root", "PostgreSQL refuses root: create the 'postgres' system user"
        ) from None
    os.chown(root, user.pw_uid, user.pw_gid)
    return ["runuser", "-u", "postgres", "--"]


def _run(as_user: list[str], root: Path, *args: str) -> None:
    """Run one PostgreSQL tool in ``root`` (2 min at most).

    Raises:
      RuntimeError: it failed (with its output).
    """
    result = subprocess.run([*as_user, *args], cwd=root, capture_output=True, text=True, timeout=120)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{result.stdout}{result.stderr}")


def _start_server(bindir: Path, as_user: list[str], root: Path, port: str) -> None:
    """Create the data folder ``root/data`` and start the server on the Unix socket ``port`` in
    ``root`` (log ``root/server.log``), waiting up to 60 s for it.

    Raises:
      RuntimeError: initdb failed (its output), or the server did not start (its log).
    """
    data, log = root / "data", root / "server.log"
    _run(
        as_user,
        root,
        str(bindir / "initdb"),
        "-D",
        str(data),
        "-U",
        "codesign",
        "-A",
        "trust",
        "-E",
        "UTF8",
        "--no-sync",
    )
    options = f"-c listen_addresses='' -c unix_socket_directories='{root}' -p {port} -c fsync=off"
    try:
        _run(
            as_user,
            root,
            str(bindir / "pg_ctl"),
            "-D",
            str(data),
            "-l",
            str(log),
            "-o",
            options,
            "-w",
            "-t",
            "60",
            "start",
        )
    except RuntimeError:
        raise RuntimeError(log.read_text() if log.exists() else "pg_ctl start failed") from None


def _stop_server(bindir: Path, as_user: list[str], root: Path) -> None:
    """Stop the server of ``root/data`` at once (nothing in it has to survive)."""
    subprocess.run(
        [*as_user, str(bindir / "pg_ctl"), "-D", str(root / "data"), "-m", "immediate", "-w", "stop"],
        cwd=root,
        capture_output=True,
        timeout=60,
    )


@contextmanager
def temporary_postgres() -> Iterator[Callable[[str], str]]:
    """Start a PostgreSQL server for the block; yields ``database(name)``, which creates an empty
    database and returns its SQLAlchemy URL (psycopg 3, the ``postgres`` extra's driver, over
    the Unix socket).

    Raises:
      SpecError: no PostgreSQL binaries, or (as root) no ``postgres`` system user.
      RuntimeError: the server did not start (with its log).
    """
    bindir = _required_bin()
    root = Path(tempfile.mkdtemp(prefix="codesign-pg-"))
    as_user = _as_server_user(root)
    started = False
    port = "5432"  # a Unix socket only: the port names the socket file in root
    try:
        _start_server(bindir, as_user, root, port)
        started = True

        def database(name: str) -> str:
            _run(as_user, root, str(bindir / "createdb"), "-h", str(root), "-p", port, "-U", "codesign", name)
            return f"postgresql+psycopg://codesign@/{name}?host={root}&port={port}"

        yield database
    finally:
        if started:
            _stop_server(bindir, as_user, root)
        shutil.rmtree(root, ignore_errors=True)
