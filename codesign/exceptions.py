"""The one exception hierarchy of codesign; the CLI turns each into a one-line message."""

from __future__ import annotations

__all__ = ["CodesignError", "SpecError", "ModelError", "SimulationDiverged", "ResourceLimitError"]


class CodesignError(Exception):
    """Base class of every error codesign raises on purpose."""


class SpecError(CodesignError, ValueError):
    """A morphology or study file holds a value that is not allowed.

    The message names the file, the field path, the value and what is allowed, on one line.
    """

    def __init__(self, source: str, field: str, value: object, allowed: str) -> None:
        self.source = source
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{source}: {field} = {value!r}: {allowed}")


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
