"""The one exception hierarchy of codesign; the CLI turns each into a one-line message."""

from __future__ import annotations

__all__ = ["CodesignError", "SpecError", "ModelError", "SimulationDiverged"]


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
