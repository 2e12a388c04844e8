"""The one exception hierarchy of codesign; the CLI turns each into a one-line message."""

from __future__ import annotations

__all__ = ["CodesignError", "SpecError", "ModelError", "SimulationDiverged", "ResourceLimitError", "shown"]

#: The longest value a message shows whole [characters of its repr]: 17 numbers of a per-joint
#: list fit; a longer value is shown by its start and its size (:func:`shown`).
MAX_SHOWN = 200


def shown(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` for a message, at most about ``limit`` characters: a longer list, tuple
    or table is shown by its first items and its length (``[0.1, 0.1, 0.1, ... (1000000
    values)]``), a longer string or other value by its start and its length in characters. A
    long list is not rendered whole to be measured."""
    many = isinstance(value, (list, tuple, dict)) and len(value) > limit  # its repr is longer
    text = "" if many else repr(value)
    if not many and len(text) <= limit:
        return text
    if isinstance(value, (list, tuple, dict)):
        items = value.items() if isinstance(value, dict) else value
        opening, closing = (
            ("{", "}") if isinstance(value, dict) else ("[", "]") if isinstance(value, list) else ("(", ")")
        )
        parts: list[str] = []
        room = limit // 4  # the first few: enough to see what they were
        for item in items:
            if isinstance(value, dict):
                key, v = item
                part = f"{shown(key, limit // 4)}: {shown(v, limit // 4)}"
            else:
                part = shown(item, limit // 4)
            if parts and sum(len(p) + 2 for p in parts) + len(part) > room:
                break
            parts.append(part)
        unit = "keys" if isinstance(value, dict) else "values"
        return f"{opening}{', '.join(parts)}, ... ({len(value)} {unit}){closing}"
    if isinstance(value, str):
        return f"{value[: limit // 4]!r}... ({len(value)} characters)"
    return f"{text[: limit // 4]}... ({len(text)} characters)"


def _clipped(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` (a field path, which may hold a user's key) cut to about ``limit`` characters."""
    return text if len(text) <= limit else f"{text[: limit // 4]}... ({len(text)} characters)"


class CodesignError(Exception):
    """Base class of every error codesign raises on purpose."""


class SpecError(CodesignError, ValueError):
    """A morphology or study file holds a value that is not allowed.

    The message names the file, the field path, the value and what is allowed, on one line; a
    long value is abbreviated there (:func:`shown`), ``value`` keeps it whole.
    """

    def __init__(self, source: str, field: str, value: object, allowed: str) -> None:
        self.source = source
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{source}: {_clipped(field)} = {shown(value)}: {allowed}")


class ModelError(CodesignError):
    """A valid spec that still cannot be turned into a MuJoCo model (e.g. a ligament
    whose pretension would need a negative rest length)."""


class SimulationDiverged(CodesignError):
    """The simulation of a design blew up: NaN, a MuJoCo warning or runaway velocity.

    Attributes name the design, the plate class, the initial state and the physics step.
    """

    def __init__(self, design: str, reason: str, step: int, plate_class: int, initial_state: int) -> None:
        self.design = design
        self.reason = reason
        self.step = step
        self.plate_class = plate_class
        self.initial_state = initial_state
        super().__init__(
            f"design {design!r} diverged at step {step} "
            f"(plate class {plate_class}, initial state {initial_state}): {reason}"
        )


class ResourceLimitError(CodesignError):
    """A run that would need more memory than the limit: refused before it allocates.

    ``needed_bytes`` is the run's estimate, ``limit_bytes`` the limit and ``limit_source`` where
    the limit comes from (the available memory, or the variable that overrides it)."""

    def __init__(
        self, what: str, needed_bytes: int, detail: str, limit_bytes: int, limit_source: str
    ) -> None:
        self.what = what
        self.needed_bytes = needed_bytes
        self.limit_bytes = limit_bytes
        self.limit_source = limit_source
        super().__init__(
            f"{what} needs about {_bytes(needed_bytes)} of memory ({detail}); "
            f"the limit is {_bytes(limit_bytes)} ({limit_source})"
        )


def _bytes(n: int) -> str:
    """``n`` bytes in the largest decimal unit that keeps a number >= 1, three digits."""
    value, unit = float(n), "B"
    for next_unit in ("kB", "MB", "GB", "TB", "PB", "EB"):
        if value < 1000:
            break
        value, unit = value / 1000, next_unit
    return f"{value:.3g} {unit}"
