"""Crash-safe output folders: every writer stages its files and moves them in when done.

``with staged(out) as stage:`` yields a fresh hidden folder *beside* ``out`` named
``.codesign-staging-<host>-<pid>-<random>``; the writer writes its files there. When the block
ends normally each top-level entry is moved into ``out`` by a rename (``out`` is created then),
so a file under its final name is always complete; when the block raises (an error, Ctrl-C) the
staging folder is removed and ``out`` is left as it was. A process killed outright (``kill -9``,
a power cut) leaves only its hidden staging folder, which the next ``staged`` call beside the
same ``out`` removes once the process that made it is gone (same host, pid no longer running).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from codesign.exceptions import SpecError

__all__ = ["check_output_file", "check_output_folder", "staged", "staged_text", "final_path"]

#: The name every staging folder starts with.
PREFIX = ".codesign-staging-"

_NAME = re.compile(re.escape(PREFIX) + r"(?P<host>[A-Za-z0-9_.]*)-(?P<pid>\d+)-")


def _host() -> str:
    """This machine's name as it appears in a staging folder's name (no dashes)."""
    return re.sub(r"[^A-Za-z0-9_.]", "_", socket.gethostname())[:40]


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    except OSError:
        return True
    return True


def stale_staging(parent: str | Path) -> list[Path]:
    """Staging folders in ``parent`` left by processes of this host that no longer run."""
    parent = Path(parent)
    try:
        entries = list(parent.iterdir())
    except OSError:
        return []
    host = _host()
    stale = []
    for entry in entries:
        m = _NAME.match(entry.name)
        if m is None or m["host"] != host or not entry.is_dir():
            continue
        if not _alive(int(m["pid"])):
            stale.append(entry)
    return sorted(stale)


def _clean_stale_staging(parent: str | Path) -> list[Path]:
    """Remove :func:`stale_staging` folders of ``parent``; returns the ones removed."""
    stale = stale_staging(parent)
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


def final_path(stage: Path, out: Path, path: str | Path) -> Path:
    """Where ``path`` (written under ``stage``) lands in ``out``."""
    return out / Path(path).relative_to(stage)


def _move_in(stage: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for entry in sorted(stage.iterdir()):
        target = out / entry.name
        if entry.is_dir() and not entry.is_symlink():
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
        elif target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(entry, target)


def _staging_parent(out: Path) -> Path:
    """Beside ``out``; inside it where ``out`` is an existing folder on another file system than
    its parent or in a parent this process cannot write (a rename must stay on one device)."""
    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    if out.is_dir():
        if not os.access(parent, os.W_OK) or os.stat(out).st_dev != os.stat(parent).st_dev:
            return out
    return parent


@contextmanager
def staged(out: str | Path) -> Iterator[Path]:
    """Yield a staging folder for the files of ``out``; move them in when the block succeeds,
    remove them when it raises. Stale staging folders beside (and in) ``out`` are removed first."""
    out = Path(out)
    where = _staging_parent(out)
    _clean_stale_staging(where)
    if out.is_dir() and where != out:
        _clean_stale_staging(out)
    stage = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{_host()}-{os.getpid()}-", dir=where))
    try:
        yield stage
        _move_in(stage, out)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def staged_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to the file ``path`` through a staging folder beside it (:func:`staged`):
    the file is complete under its name, or left as it was. Returns ``path``."""
    path = Path(path)
    with staged(path.parent) as tmp:
        (tmp / path.name).write_text(text)
    return path


def check_output_folder(option: str, path: Path) -> None:
    """Refuse, before any work, an output folder that cannot be one: an existing file, a path
    through a file, or a place this process cannot write.

    Raises:
      SpecError: naming the option, the path and what is allowed.
    """
    field = option.lstrip("-")
    if path.exists() and not path.is_dir():
        raise SpecError(option, field, str(path), "is a file; expected a folder (made if missing)")
    existing = path.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise SpecError(
            option, field, str(path), f"{existing} is a file; expected a folder (made if missing)"
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SpecError(option, field, str(path), f"{existing} is not writable")


def check_output_file(option: str, path: Path) -> None:
    """Refuse, before any work, a folder where a TOML file is to be written.

    Raises:
      SpecError: naming the option and the path.
    """
    if path.is_dir():
        raise SpecError(option, option.lstrip("-"), str(path), "is a folder; expected a TOML file to write")
