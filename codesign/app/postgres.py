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

__all__ = ["postgres_bin", "temporary_postgres"]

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


@contextmanager
def temporary_postgres() -> Iterator[Callable[[str], str]]:
    """Start a PostgreSQL server for the block; yields ``database(name)``, which creates an empty
    database and returns its SQLAlchemy URL (psycopg 3, the ``postgres`` extra's driver, over
    the Unix socket).

    Raises:
      SpecError: no PostgreSQL binaries, or (as root) no ``postgres`` system user.
      RuntimeError: the server did not start (with its log).
    """
    bindir = postgres_bin()
    if bindir is None:
        raise SpecError(
            "--workers",
            "postgres",
            None,
            "PostgreSQL's initdb, pg_ctl and createdb: apt-get install postgresql",
        )
    as_user: list[str] = []
    root = Path(tempfile.mkdtemp(prefix="codesign-pg-"))
    if os.geteuid() == 0:
        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            shutil.rmtree(root, ignore_errors=True)
            raise SpecError(
                "--workers", "user", "root", "PostgreSQL refuses root: create the 'postgres' system user"
            ) from None
        os.chown(root, user.pw_uid, user.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    data, log = root / "data", root / "server.log"

    def run(*args: str) -> None:
        result = subprocess.run([*as_user, *args], cwd=root, capture_output=True, text=True, timeout=120)
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(args)} failed:\n{result.stdout}{result.stderr}")

    started = False
    port = "5432"  # a Unix socket only: the port names the socket file in root
    try:
        run(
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
            run(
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
        started = True

        def database(name: str) -> str:
            run(str(bindir / "createdb"), "-h", str(root), "-p", port, "-U", "codesign", name)
            return f"postgresql+psycopg://codesign@/{name}?host={root}&port={port}"

        yield database
    finally:
        if started:
            subprocess.run(
                [*as_user, str(bindir / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"],
                cwd=root,
                capture_output=True,
                timeout=60,
            )
        shutil.rmtree(root, ignore_errors=True)
