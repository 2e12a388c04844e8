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

from codesign.design.spec import JOINT_NAMES, Morphology

if TYPE_CHECKING:
    from codesign.parts.mapping import Build, JointParts

__all__ = [
    "JointMotion",
    "Contribution",
    "PartChoice",
    "MappingJob",
    "PartKind",
    "Sampler",
    "total",
]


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
    sums = [0.0] * len(Contribution._fields)
    for c in contributions:
        sums = [s + x for s, x in zip(sums, c, strict=True)]
    return Contribution(*sums)


@dataclass(frozen=True)
class PartChoice:
    """One kind's part at one joint: ``fields`` are its columns of the build sheet's joint row
    (JSON ready, units in the names: ``pad_diameter_m``, ``brake_torque_Nm``), readable as
    attributes of :class:`codesign.parts.mapping.JointBuild`; ``contribution`` what it gives the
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
    make_up: Callable[[str, np.ndarray], np.ndarray] = field(repr=False, compare=False, default=None)  # type: ignore[assignment]

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(JOINT_NAMES)


#: A Monte Carlo draw of one kind: the number of uniform doubles it takes from the shared stream
#: and the function drawing the next ``m`` samples as a :class:`Contribution` of (m, 17) arrays.
Sampler = tuple[int, Callable[[int], Contribution]]


@runtime_checkable
class PartKind(Protocol):
    """One kind of part. ``name`` keys it in :attr:`JointBuild.parts`; ``mass_name`` names its
    column of the mass table (``pads`` gives ``pads_g`` and :attr:`PartMasses.pads_kg`);
    ``csv_names`` gives each of its row keys that lacks its unit the CSV column with it;
    ``parameters`` are the part-space study parameters it answers (``"silicone":
    "categorical"``) and ``parameter_groups`` which of them give a joint one of its parts (a
    joint takes each group from exactly one parameter)."""

    name: str
    mass_name: str
    csv_names: Mapping[str, str]
    parameters: Mapping[str, str]
    parameter_groups: Mapping[str, tuple[str, ...]]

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

    def nominal(self, job: MappingJob, part: JointParts, k: int) -> Contribution:
        """What the part given at joint ``k`` (a part-space trial's) gives, before any check."""
        ...

    def given(self, job: MappingJob, parts: Sequence[JointParts]) -> tuple[PartChoice, ...]:
        """The record of parts given directly (17 :class:`JointParts`), checked against the
        joint's limits; the job's target is what the parts give."""
        ...

    def sampler(self, build: Build, n: int, stream: Callable[[int], np.random.Generator]) -> Sampler:
        """The Monte Carlo of the build's parts of this kind over their tolerance bands;
        ``stream(offset)`` is the build's seeded generator after ``offset`` draws."""
        ...

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        """One as-built value of ``choice`` drawn from ``rng`` (the commissioning's true body)."""
        ...
