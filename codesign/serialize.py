"""One rule for JSON output: numbers rounded, NaN and infinities as null (no codesign imports).

Every JSON the package writes (``evaluate --json``, a trial's metrics artifact, the report's
claims, the transfer gap, the build sheet) goes through :func:`json_ready`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["json_ready"]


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
