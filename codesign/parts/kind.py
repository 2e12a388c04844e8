"""The part-kind protocol: what every kind of part on a joint (a silicone pad, a friction brake,
a ligament spring, ...) implements, and the per-joint record of one kind's part.

A kind is one object (:class:`PartKind`); the kinds a build is made of are the registry
:data:`codesign.parts.kinds.KINDS`, in the order they are chosen and drawn. Everything above
(:func:`codesign.parts.mapping.map_design`, :func:`~codesign.parts.mapping.build_from_parts`,
the Monte Carlo, the masses, the as-built design, the build sheet, the transfer gap, a part-space
study's parameters, the commissioning draw) iterates over that registry; nothing there names a
kind. What a kind gives the joint is a :class:`Contribution` (stiffness [Nm/rad], viscous
damping [Nms/rad], Coulomb friction [Nm] and its equivalent viscous damping at the motion
[Nms/rad], ligament rate [N/m]); what it chose is a :class:`PartChoice` (the sheet's columns
with units in their names, the flags and per cent misses, the mass [kg]).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology, read_number
from codesign.exceptions import SpecError

if TYPE_CHECKING:
    from codesign.parts.mapping import Build

__all__ = [
    "JointMotion",
    "Contribution",
    "PartChoice",
    "MappingJob",
    "PartKind",
    "Sampler",
    "SheetTable",
    "KindSheet",
    "SHEET_STAGES",
    "AS_BUILT_FLAG",
    "cell",
    "joint_zeros",
    "choice_fields",
    "range_fields",
    "total",
]

#: Where a kind's own table goes in the build sheet: ``make`` among what to order, make and
#: cast (after the parts list), ``set`` among how to set and check each joint once assembled.
SHEET_STAGES = ("make", "set")
#: What marks a flag of :meth:`PartKind.check_as_built` (a re-check replaces the joint's old ones).
AS_BUILT_FLAG = "as built >"


def joint_zeros(m: int) -> np.ndarray:
    """(m, 17) zeros: a Monte Carlo chunk of a quantity a kind does not give."""
    return np.zeros((m, N_JOINTS))


def cell(v: Any) -> str:
    """One cell of a sheet table: a string as it is, a float to 4 significant digits (n/a where
    not finite), None as n/a, anything else as ``str``."""
    if v is None:
        return "n/a"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "n/a"
        return f"{v + 0.0:.4g}"  # + 0.0: a rounded -0.0 reads as 0
    return str(v)


@dataclass(frozen=True)
class JointMotion:
    """How each joint moves in the design's own pecking (17,) arrays, cranial first [rad]:
    ``equivalent_amplitude_rad`` sets the brakes, ``peak_angle_rad`` bounds the pads' strain,
    ``harmonic_amplitude_rad`` (the fundamental) is reported; ``how`` says measured or given."""

    omega_rad_per_s: float
    equivalent_amplitude_rad: np.ndarray
    harmonic_amplitude_rad: np.ndarray
    peak_angle_rad: np.ndarray
    how: str

    @property
    def frequency_Hz(self) -> float:
        return self.omega_rad_per_s / (2.0 * math.pi)


class Contribution(NamedTuple):
    """What one part gives its joint; floats for one joint, or (n_sample, 17) arrays for a
    Monte Carlo chunk. ``friction_Nm`` is simulated as Coulomb friction (``joints.friction_Nm``);
    ``equivalent_damping_Nms_per_rad`` is that friction's viscous equivalent at the motion, what
    the build states as damping; ``ligament_N_per_m`` is the ligament's rate."""

    stiffness_Nm_per_rad: Any = 0.0
    damping_Nms_per_rad: Any = 0.0
    friction_Nm: Any = 0.0
    equivalent_damping_Nms_per_rad: Any = 0.0
    ligament_N_per_m: Any = 0.0


def total(contributions: Sequence[Contribution]) -> Contribution:
    """The joint's sum over its parts, field by field (0.0 where no part gives one; the sums
    start at 0.0 and go in the registry's order, so one part's value is carried exactly)."""
    sums: list[Any] = [0.0] * len(Contribution._fields)
    for c in contributions:
        # A field a part does not give is the scalar 0.0: nothing is added and no array of zeros
        # is made (a Monte Carlo chunk's arrays are ~9 MB each); the first part that gives a
        # field is carried as it is.
        sums = [x if _is_zero(s) else s if _is_zero(x) else s + x for s, x in zip(sums, c, strict=True)]
    return Contribution(*sums)


def _is_zero(x: Any) -> bool:
    """Whether ``x`` is the scalar 0.0 of a field no part gave (never an array)."""
    return isinstance(x, float) and x == 0.0


@dataclass(frozen=True)
class PartChoice:
    """One kind's part at one joint: ``fields`` are its columns of the build sheet's joint row
    (JSON ready, units in the names: ``pad_diameter_m``, ``brake_torque_Nm``), read by kind from
    :attr:`codesign.parts.mapping.JointBuild.parts`; ``contribution`` what it gives the
    joint; ``mass_kg`` what it weighs on the joint's vertebra; ``flags`` every limit it misses;
    ``errors_pct`` the per cent misses of its own targets beyond S and D (a ligament's rate),
    counted in the build's worst error; ``part`` the part object itself (a
    :class:`codesign.parts.springs.Spring`), never written."""

    kind: str
    fields: Mapping[str, Any]
    contribution: Contribution = Contribution()
    mass_kg: float = 0.0
    flags: tuple[str, ...] = ()
    errors_pct: tuple[float, ...] = ()
    part: Any = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class MappingJob:
    """What every kind chooses from: the target design, the motion it is mapped at, the
    tolerance [%], the options of :func:`codesign.parts.mapping.map_design` (each kind reads
    its own: ``materials``, ``brake``, ``springs``, ``mould_policy``, ``pads``), the target S
    [Nm/rad] and D [Nms/rad] per joint and the region of each joint. ``make_up`` gives, for a
    residual damping (..., 17) [Nms/rad] a part chosen earlier leaves, what the kinds not yet
    chosen add (a pad is chosen knowing what the brake will make up)."""

    morph: Morphology
    motion: JointMotion
    tolerance_pct: float
    options: Mapping[str, Any]
    stiffness: np.ndarray
    damping: np.ndarray
    region: Mapping[str, str]
    make_up: Callable[[str, np.ndarray], np.ndarray] = field(repr=False, compare=False)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(JOINT_NAMES)


@dataclass(frozen=True)
class SheetTable:
    """One table of the build sheet, as data: its ``title``, its ``columns`` (units in the
    headers: ``torque [Nm]``) and its ``rows`` (a value a column, shown by :func:`cell`);
    ``stage`` (one of :data:`SHEET_STAGES`) is where the sheet puts it."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    stage: str = "make"


@dataclass(frozen=True)
class KindSheet:
    """What one kind gives the build sheet of a build (:meth:`PartKind.sheet`): per joint its
    columns of the joints table (``joint_columns``: header with unit -> value, in order), its
    entries of the bill of materials (JSON), its rows of the parts to order or make (``kind``,
    ``part``, ``maker``, ``quantity``, ``dimensions``, ``mass_g`` [g] of one, ``source``), its
    own tables, its notes and its entries of the sheet's JSON summary."""

    joint_columns: tuple[Mapping[str, Any], ...] = ()
    bill_of_materials: Mapping[str, Any] = field(default_factory=dict)
    parts: tuple[Mapping[str, Any], ...] = ()
    tables: tuple[SheetTable, ...] = ()
    notes: tuple[str, ...] = ()
    summary: Mapping[str, Any] = field(default_factory=dict)


def choice_fields(
    source: str, where: str, table: Mapping[str, Any], default: Callable[[], list[Any]],
    check: Callable[[str, Any], None],
) -> dict[str, Any]:  # fmt: skip
    """The ``choices`` of a categorical part-space parameter (``table``: its study table;
    ``default()`` where it gives none), each passed through ``check(field, choice)``.

    Raises:
      SpecError: not a non-empty list of distinct choices, or what ``check`` refuses.
    """
    choices = table.get("choices")
    if choices is None:
        choices = default()
    if not isinstance(choices, list) or not choices:
        raise SpecError(source, f"{where}.choices", choices, "expected a non-empty list")
    for c in choices:
        check(f"{where}.choices", c)
    if len(set(choices)) != len(choices):
        raise SpecError(source, f"{where}.choices", choices, "expected distinct choices")
    return {"choices": tuple(choices)}


def range_fields(source: str, where: str, part: str, table: Mapping[str, Any]) -> dict[str, Any]:
    """``low`` < ``high`` (both > 0) and ``log`` of a float part-space parameter, no ``step``.

    Raises:
      SpecError: one line naming the field and what is allowed.
    """
    low = read_number(source, f"{where}.low", table.get("low"), positive=True)
    high = read_number(source, f"{where}.high", table.get("high"), positive=True)
    if low >= high:
        raise SpecError(source, f"{where}.low", low, f"expected low < high = {high}")
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise SpecError(source, f"{where}.log", log, "expected true or false")
    if "step" in table:
        raise SpecError(source, f"{where}.step", table["step"], f"no step for part = {part!r}")
    return {"low": low, "high": high, "log": log}


#: A Monte Carlo draw of one kind: the number of uniform doubles it takes from the shared stream
#: and the function drawing the next ``m`` samples as a :class:`Contribution` of (m, 17) arrays.
Sampler = tuple[int, Callable[[int], Contribution]]


@runtime_checkable
class PartKind(Protocol):
    """One kind of part. ``name`` keys it in :attr:`JointBuild.parts`; ``mass_name`` names its
    column of the mass table (``pads`` gives ``pads_g`` and ``PartMasses.kinds_kg["pads"]``);
    ``csv_names`` gives each of its row keys that lacks its unit the CSV column with it;
    ``parameters`` are the part-space study parameters it answers (``"silicone":
    "categorical"``), ``parameter_groups`` which of them give a joint one of its parts (a
    joint takes each group from exactly one parameter) and ``region_group`` the group whose
    parameter's scope names a part-space joint's region (the pads' silicone: one casting batch
    a region; None: not this kind's)."""

    name: str
    mass_name: str
    csv_names: Mapping[str, str]
    parameters: Mapping[str, str]
    parameter_groups: Mapping[str, tuple[str, ...]]
    region_group: str | None

    def needed(self, morph: Morphology) -> bool:
        """Whether every joint of ``morph`` needs this kind's part (a spring: only with ligaments)."""
        ...

    def check_options(self, options: Mapping[str, Any]) -> None:
        """Refuse a bad option of :func:`~codesign.parts.mapping.map_design` (one line, SpecError)."""
        ...

    def choose(self, job: MappingJob, chosen: Mapping[str, tuple[PartChoice, ...]]) -> tuple[PartChoice, ...]:
        """The part of every joint (17, cranial first) for the job's targets, knowing the parts
        of the kinds chosen before (``chosen``, by kind)."""
        ...

    def makes_up(self, job: MappingJob, residual_Nms_per_rad: np.ndarray) -> np.ndarray:
        """The damping [Nms/rad] (same shape) this kind adds when asked for ``residual`` (..., 17)."""
        ...

    def mass_source(self, build: Build) -> str:
        """Where the mass of this kind's parts comes from (the sheet's note on masses)."""
        ...

    def nominal(self, job: MappingJob, part: Any, k: int) -> Contribution:
        """What this kind's ``part`` given at joint ``k`` (a part-space trial's,
        :attr:`JointParts.parts`) gives, before any check."""
        ...

    def given(self, job: MappingJob, parts: Sequence[Any]) -> tuple[PartChoice, ...]:
        """The record of this kind's parts given directly (one a joint, 17), checked against
        the joint's limits; the job's target is what the parts give."""
        ...

    def sampler(self, build: Build, n: int, stream: Callable[[int], np.random.Generator]) -> Sampler:
        """The Monte Carlo of the build's parts of this kind over their tolerance bands;
        ``stream(offset)`` is the build's seeded generator after ``offset`` draws."""
        ...

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        """One as-built value of ``choice`` drawn from ``rng`` (the commissioning's true body)."""
        ...

    def check_as_built(self, choice: PartChoice, peak_angle_rad: float) -> tuple[PartChoice, tuple[str, ...]]:
        """``choice`` re-checked at the as-built neck's peak angle [rad] of its joint, and the
        limits it misses there (each flag holding :data:`AS_BUILT_FLAG`)."""
        ...

    def sheet(self, build: Build, rows: Sequence[Mapping[str, Any]]) -> KindSheet:
        """What this kind gives the build sheet of ``build`` (``rows``: the joints' rows,
        :meth:`JointBuild.row`, with the Monte Carlo's bands)."""
        ...

    def parameter(
        self, source: str, where: str, part: str, table: Mapping[str, Any], base: Morphology,
        joints: Sequence[str],
    ) -> dict[str, Any]:  # fmt: skip
        """The validated ``choices`` (categorical) or ``low``, ``high``, ``log`` (and ``step``)
        of the part-space parameter ``part`` (a key of :attr:`parameters`) of a study file
        (``table`` at ``where``) covering ``joints`` of ``base`` (SpecError: one line)."""
        ...

    def parts_for(self, base: Morphology, values: Sequence[Mapping[str, Any]]) -> tuple[Any, ...]:
        """This kind's part of each joint (17) of a part-space trial on ``base``, from the values
        of its parameters each joint got (``{"brake_Nm": 0.1}``; empty: none of them)."""
        ...

    def recorded(self, choice: PartChoice) -> dict[str, Any]:
        """What a part-space trial records of ``choice`` (JSON), by parameter: the inverse of
        :meth:`parts_for`."""
        ...
