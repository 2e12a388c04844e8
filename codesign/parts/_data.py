"""Package data of the hardware library (``codesign/parts/data/``): read and check.

Every value in the TOML files is a table ``{value, source, status[, note]}``; :class:`Sourced`
holds one, and :func:`sourced` reads it, refusing a value without a known source."""

from __future__ import annotations

import csv
import io
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from codesign.design.spec import read_text
from codesign.exceptions import SpecError

__all__ = [
    "Sourced",
    "read_data_toml",
    "read_data_text",
    "sourced",
    "data_path",
    "read_csv_rows",
    "read_user_file",
]

#: How far a value can be trusted (see the header of ``data/materials.toml``).
STATUSES = (
    "datasheet", "quoted", "paper", "measured", "derived", "listed", "computed", "unverified", "assumed",
)  # fmt: skip


@dataclass(frozen=True)
class Sourced:
    """One value with its provenance: ``source`` is a citation, ``status`` one of :data:`STATUSES`."""

    value: Any
    source: str
    status: str
    note: str = ""

    @property
    def verified(self) -> bool:
        return self.status not in ("unverified", "assumed")


def data_path(name: str) -> str:
    """Where a shipped data file lives (for messages)."""
    return f"codesign/parts/data/{name}"


def read_data_text(name: str) -> str:
    return resources.files("codesign.parts").joinpath("data", name).read_text(encoding="utf-8")


def read_data_toml(name: str) -> dict[str, Any]:
    return tomllib.loads(read_data_text(name))


def sourced(source_file: str, field: str, entry: Any, sources: dict[str, str]) -> Sourced:
    """Check one ``{value, source, status}`` table and resolve its source key to the citation.

    Raises:
      SpecError: a missing value, an unknown source key or status.
    """
    if not isinstance(entry, dict) or "value" not in entry:
        raise SpecError(source_file, field, entry, "expected a table {value, source, status}")
    key = entry.get("source")
    if key not in sources:
        raise SpecError(source_file, f"{field}.source", key, f"expected one of: {', '.join(sources)}")
    status = entry.get("status")
    if status not in STATUSES:
        raise SpecError(source_file, f"{field}.status", status, f"expected one of: {', '.join(STATUSES)}")
    return Sourced(entry["value"], sources[key], status, str(entry.get("note", "")))


def read_csv_rows(text: str) -> list[dict[str, str]]:
    """Rows of a CSV whose leading ``#`` lines are comments."""
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    return list(csv.DictReader(io.StringIO("\n".join(lines))))


def read_user_file(path: str | Path) -> str:
    """A user's part catalogue (CSV), read like every user file (one-line errors)."""
    return read_text(path, "CSV")
