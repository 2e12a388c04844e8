"""One rule for JSON output: numbers rounded, NaN and infinities as null (no codesign imports);
and the one TOML writer.

Every JSON the package writes (``evaluate --json``, a trial's metrics artifact, the report's
claims, the transfer gap, the build sheet) goes through :func:`json_ready`; every TOML it writes
(``as_built.toml``, a robot log's sidecar, a calibrated ``[noise]`` fragment) through
:func:`dump_toml`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dump_toml", "json_ready", "json_text", "toml_value"]


def json_ready(value: Any, digits: int | None = 6) -> Any:
    """``value`` made JSON-ready, recursively: mappings to dicts, arrays, lists and tuples to
    lists, numpy integers to ``int``, floats (numpy's too) rounded to ``digits`` decimals
    (``None``: kept as they are) and non-finite ones (NaN, +-inf) to ``None``; anything else
    (``int``, ``bool``, ``str``, ``None``) is kept."""
    if isinstance(value, Mapping):
        return {k: json_ready(v, digits) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [json_ready(v, digits) for v in value]
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            return None
        return float(value) if digits is None else round(float(value), digits)
    if isinstance(value, np.integer):
        return int(value)
    return value


def json_text(value: Any, indent: int | None = None) -> str:
    """``value`` as valid JSON text, every digit kept: NaN and infinities become null
    (:func:`json_ready`), and ``allow_nan=False`` makes sure none is ever written as ``NaN``.
    What the CLI prints for ``--json`` and the JSON files its commands write."""
    return json.dumps(json_ready(value, digits=None), indent=indent, allow_nan=False)


def toml_value(v: Any) -> str:
    """A TOML value: a bool, int, finite float (every digit), string, or a list of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dump_toml(data: Mapping[str, Any]) -> str:
    """A TOML document of nested tables of scalars and lists (what a spec holds)."""
    lines: list[str] = []

    def table(prefix: str, t: Mapping[str, Any]) -> None:
        scalars = {k: v for k, v in t.items() if not isinstance(v, Mapping)}
        subs = {k: v for k, v in t.items() if isinstance(v, Mapping)}
        if prefix and scalars:
            lines.append(f"\n[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {toml_value(v)}")
        for k, v in subs.items():
            table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    return "\n".join(lines).lstrip("\n") + "\n"
