"""Plain-text tables for a terminal: what the commands print without ``--json``.

Two shapes: :func:`table` (a header, aligned columns, numbers right-aligned) and :func:`fields`
(one ``name  value`` line per key). Every value goes through :func:`cell`: floats to four
significant digits, None as ``-``, lists and dicts as ``a, b`` / ``key=value``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from numbers import Integral, Real

__all__ = ["cell", "table", "fields"]


def cell(value: object) -> str:
    """``value`` as a short string: 4 significant digits, ``-`` for None or NaN, ``a, b`` for
    a list, ``key=value, ...`` for a dict, ``yes``/``no`` for a bool."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, Integral):
        return str(int(value))
    if isinstance(value, Real):
        x = float(value)
        return "-" if math.isnan(x) else "0" if x == 0 else f"{x:.4g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={cell(v)}" for k, v in value.items()) or "-"
    if isinstance(value, list | tuple):
        return ", ".join(cell(v) for v in value) or "-"
    return str(value)


def _numeric(text: str) -> bool:
    try:
        float(text.replace(",", ""))
    except ValueError:
        return False
    return True


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """``rows`` under ``header``, columns two spaces apart; a column of numbers is right-aligned."""
    texts = [[cell(v) for v in row] for row in rows]
    widths = [max([len(h), *(len(r[i]) for r in texts)]) for i, h in enumerate(header)]
    right = [bool(texts) and all(_numeric(r[i]) or r[i] == "-" for r in texts) for i in range(len(header))]

    def line(values: Sequence[str]) -> str:
        parts = [v.rjust(w) if r else v.ljust(w) for v, w, r in zip(values, widths, right, strict=True)]
        return "  ".join(parts).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in texts)])


def fields(values: Mapping[str, object]) -> str:
    """One ``name  value`` line per key, the names left-aligned in one column."""
    width = max((len(k) for k in values), default=0)
    return "\n".join(f"{k.ljust(width)}  {cell(v)}" for k, v in values.items())
