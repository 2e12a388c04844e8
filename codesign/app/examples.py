"""The shipped examples (``morphologies/`` and ``studies/``), copied into a folder of the user's.

There is one copy of them, the repository's top-level folders. A wheel ships those folders as the
package data of ``codesign.examples.morphologies`` and ``codesign.examples.studies``
(``pyproject.toml`` maps the two names onto them; they hold no Python), read here through
:mod:`importlib.resources`; a source checkout reads the folders themselves (an editable install
does not make ``codesign.examples.*`` importable: setuptools maps only ``codesign`` there).
Study files name their base morphology relative to themselves
(``base = "../morphologies/uniform.toml"``), so the copy keeps the two folders side by side.
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Iterator
from contextlib import ExitStack
from importlib.resources.abc import Traversable
from pathlib import Path, PurePosixPath

from codesign.exceptions import SpecError

__all__ = ["EXAMPLE_FOLDERS", "copy_examples"]

#: The shipped folders, by the name they have in the repository and in the copy.
EXAMPLE_FOLDERS = ("morphologies", "studies")


def example_sources() -> dict[str, Traversable]:
    """Each shipped folder by name: the repository's own folder in a source checkout, else the
    package data ``codesign.examples.<name>`` of the installed wheel."""
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file() and all((checkout / n).is_dir() for n in EXAMPLE_FOLDERS):
        return {name: checkout / name for name in EXAMPLE_FOLDERS}
    return {name: importlib.resources.files(f"codesign.examples.{name}") for name in EXAMPLE_FOLDERS}


def _walk(folder: Traversable, prefix: PurePosixPath) -> Iterator[tuple[PurePosixPath, Traversable]]:
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.is_dir():
            yield from _walk(entry, prefix / entry.name)
        elif entry.name.endswith(".toml"):
            yield prefix / entry.name, entry


def example_files() -> dict[PurePosixPath, Traversable]:
    """Every shipped example file by its path in the copy (``studies/paper/bodies.toml``)."""
    out: dict[PurePosixPath, Traversable] = {}
    for name, folder in example_sources().items():
        out.update(_walk(folder, PurePosixPath(name)))
    return out


def copy_examples(out: str | Path, force: bool = False) -> list[Path]:
    """Copy every shipped example into ``out`` (``out/morphologies``, ``out/studies``), leaving
    any other file there as it is; returns the paths written.

    Files are staged beside their folder and moved in only once all of them are written
    (:func:`codesign.app.staging.staged`), so an error or an interruption leaves ``out`` as it was.

    Raises:
      SpecError: an example file already exists in ``out`` and ``force`` is false.
    """
    from codesign.app.staging import staged

    out = Path(out)
    files = example_files()
    existing = [out / rel for rel in files if (out / rel).exists() or (out / rel).is_symlink()]
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise SpecError(
            str(out), "file", str(existing[0]),
            f"exists{more}; expected a folder without the shipped examples, or --force to overwrite them",
        )  # fmt: skip
    folders = sorted({(out / rel).parent for rel in files}, key=lambda p: len(p.parts))
    made = [p for p in [out, *folders] if not p.exists()]
    try:
        # One stage per folder, each holding files only: moving them in replaces those files and
        # never a folder, so the user's other files beside the examples stay.
        with ExitStack() as stack:
            stages = {folder: stack.enter_context(staged(folder)) for folder in folders}
            for rel, source in files.items():
                target = out / rel
                (stages[target.parent] / target.name).write_bytes(source.read_bytes())
    except BaseException:
        for folder in sorted(made, key=lambda p: len(p.parts), reverse=True):
            try:
                folder.rmdir()  # only the folders this call made, and only while empty
            except OSError:
                pass
        raise
    return [out / rel for rel in files]
