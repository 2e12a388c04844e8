"""Studies in part space (``space = "parts"``): real parts as the parameters, every trial as built.

A parameter with a ``part`` key chooses a part for the joints of one ``region`` of the base
(``joints.regions``), one ``joint`` (``C2`` ... ``C18``) or, with neither, the whole neck::

    space = "parts"

    [[parameters]]
    part = "silicone"            # a castable silicone of codesign.parts.materials (choices: a subset)
    region = "cranial"

    [[parameters]]
    part = "mould"               # a pad geometry of data/pads.toml, "d8_t4_r7" (mm; default: every
                                 # one that fits the envelope of every joint it covers)

    [[parameters]]
    part = "brake_Nm"            # the brake's set torque [Nm], within its range (data/brakes.toml),
    region = "caudal"            # on the grid of its resolution (an assumption there); 0 = no brake
    low = 0.0
    high = 0.25

    [[parameters]]
    part = "spring"              # a stock spring of springs.csv, "PART" or "PART x2" (side by side)
    joint = "C5"

    [[parameters]]
    part = "custom_spring_N_per_m"   # the rate of a made-to-order spring designed for each joint
    region = "caudal"                # (codesign.parts.springs.design_custom_spring)
    low = 100.0
    high = 2000.0
    log = true

Every joint needs exactly one silicone, one mould and one brake, and, where the base has
ligaments, one spring (stock or custom); spec parameters (``path``) may set anything but the
joints and the ligaments, which the parts give. A trial's design is
:func:`codesign.parts.mapping.as_built_morphology` of
:func:`codesign.parts.mapping.build_from_parts`: pad stiffness and damping from the pad physics
at the silicone's nominal modulus, the brakes as MuJoCo joint friction, each vertebra's mass
its structure plus its parts. It is buildable by construction: the parts are the parameters, and with a
constraint on :data:`PAD_STRAIN_METRIC` (``[[constraints]] metric = "pad_strain_pct"``,
``max = 30.0``) every trial that can be best also keeps its pads inside their strain limit at
the peak angles its own evaluation recorded (:func:`recorded_motion`, no extra simulation);
each trial records the worst strain and, in its parts, each joint's peak angle and strain.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from codesign.design.spec import JOINT_NAMES, Morphology
from codesign.exceptions import SpecError
from codesign.parts.brake_kind import DEFAULT_BRAKE
from codesign.parts.kind import PartKind
from codesign.parts.kinds import KINDS
from codesign.parts.mapping import (
    Build,
    JointMotion,
    JointParts,
    build_from_parts,
    given_motion,
    part_masses,
)

if TYPE_CHECKING:
    from codesign.search.study import Parameter

__all__ = [
    "SPACES",
    "PART_KINDS",
    "part_fields",
    "check_part_space",
    "parts_build",
    "parts_record",
    "recorded_motion",
    "pad_strain_pct",
]

#: What a study searches: spec fields (``path``) or real parts (``part``).
SPACES = ("spec", "parts")


def _part_kinds() -> dict[str, str]:
    """The parts a parameter can choose, with the parameter kind each is, as the registry is now."""
    return {part: kind for k in KINDS.values() for part, kind in k.parameters.items()}


#: The parts a parameter can choose, with the parameter kind each is (the registry's at import).
PART_KINDS = _part_kinds()
#: The brake of every joint (data/brakes.toml), the robot's.
BRAKE = DEFAULT_BRAKE
#: The joint amplitude [rad] at which a trial's build states each brake's equivalent viscous
#: damping (the simulation uses the friction itself; the build sheet measures the motion).
REFERENCE_AMPLITUDE_RAD = 0.1
#: The trial result a part-space study bounds to keep its pads inside their strain limit: the
#: worst pad strain [%] of any joint (r theta_peak / t) at the peak angle each joint reached in
#: the trial's own evaluation (``[[constraints]] metric = "pad_strain_pct"``, ``max = 30.0``:
#: ``max_strain`` of data/pads.toml).
PAD_STRAIN_METRIC = "pad_strain_pct"


def _fail(source: str, field: str, value: Any, allowed: str) -> SpecError:
    return SpecError(source, field, value, allowed)


def _scope(
    source: str, where: str, table: Mapping[str, Any], base: Morphology
) -> tuple[str, tuple[str, ...]]:
    """The label and joints a part parameter covers: a region, a joint or the whole neck."""
    if "region" in table and "joint" in table:
        raise _fail(source, f"{where}.joint", table["joint"], "give region or joint, not both")
    if "region" in table:
        region = table["region"]
        if region not in base.joints.regions:
            raise _fail(
                source, f"{where}.region", region,
                f"expected a region of the base: {', '.join(base.joints.regions)}",
            )  # fmt: skip
        return str(region), tuple(base.joints.regions[region])
    if "joint" in table:
        joint = table["joint"]
        if joint not in JOINT_NAMES:
            raise _fail(source, f"{where}.joint", joint, f"expected one of: {', '.join(JOINT_NAMES)}")
        return str(joint), (str(joint),)
    return "neck", tuple(JOINT_NAMES)


def part_fields(source: str, where: str, table: Mapping[str, Any], base: Morphology) -> dict[str, Any]:
    """The fields of a :class:`codesign.search.study.Parameter` for a part parameter (``table``
    has ``part``), validated: name, kind, range or choices, step, scope (``joints``).

    Raises:
      SpecError: one line naming the study file, the field and what is allowed.
    """
    allowed = ("name", "part", "region", "joint", "choices", "low", "high", "log", "step", "values", "levels")
    for key in table:
        if key not in allowed:
            raise _fail(
                source, f"{where}.{key}", table[key], f"unknown key for a part; allowed: {', '.join(allowed)}"
            )
    part, part_kinds = table["part"], _part_kinds()
    if part not in part_kinds:
        raise _fail(source, f"{where}.part", part, f"expected one of: {', '.join(part_kinds)}")
    label, joints = _scope(source, where, table, base)
    name = table.get("name", f"{label}_{part}")
    if not isinstance(name, str) or not name:
        raise _fail(source, f"{where}.name", name, "expected a string")
    kind = part_kinds[part]
    owner = _owner(part)
    out: dict[str, Any] = {
        "name": name,
        "path": "",
        "kind": kind,
        "part": part,
        "scope": label,
        "joints": joints,
    }
    if kind == "categorical":
        for key in ("low", "high", "log", "step", "levels"):
            if key in table:
                raise _fail(source, f"{where}.{key}", table[key], f"not for part = {part!r}; give choices")
    elif "choices" in table:
        raise _fail(
            source, f"{where}.choices", table["choices"], f"not for part = {part!r}; give low and high"
        )
    return {**out, **owner.parameter(source, where, part, table, base, joints)}


def _owner(part: str) -> PartKind:
    """The kind whose part-space parameter ``part`` is."""
    return next(k for k in KINDS.values() if part in k.parameters)


def check_part_space(source: str, parameters: Sequence[Parameter], base: Morphology) -> None:
    """Every joint gets exactly one silicone, mould and brake (and one spring where the base has
    ligaments); spec parameters leave the joints and ligaments to the parts.

    Raises:
      SpecError: naming the parameter (or ``parameters``) and what is missing or doubled.
    """
    groups = {group: parts for k in KINDS.values() for group, parts in k.parameter_groups.items()}
    owner: dict[tuple[str, str], int] = {}
    for i, p in enumerate(parameters):
        if not p.part:
            if p.presets or p.path.split(".")[0] in ("joints", "ligaments"):
                raise _fail(
                    source, f"parameters[{i}].path", p.path or p.name,
                    'in part space the parts give the joints and ligaments; search them with part = ...',
                )  # fmt: skip
            continue
        group = next(g for g, kinds in groups.items() if p.part in kinds)
        for j in p.joints:
            if (group, j) in owner:
                other = owner[(group, j)]
                raise _fail(
                    source, f"parameters[{i}]", p.name,
                    f"{j} already gets its {group} from parameters[{other}] ({parameters[other].name!r})",
                )  # fmt: skip
            owner[(group, j)] = i
    needed = [group for k in KINDS.values() if k.needed(base) for group in k.parameter_groups]
    for group in needed:
        missing = [j for j in JOINT_NAMES if (group, j) not in owner]
        if missing:
            what = "part = " + " or ".join(f'"{p}"' for p in groups[group])
            raise _fail(
                source, "parameters", f"{group} for {', '.join(missing)}",
                f"every joint needs a {group}: add a [[parameters]] with {what} and a region or joint "
                "holding them (or neither: the whole neck)",
            )  # fmt: skip


def joint_parts(
    base: Morphology, parameters: Sequence[Parameter], values: Mapping[str, Any]
) -> list[JointParts]:
    """The 17 :class:`~codesign.parts.mapping.JointParts` a trial's ``values`` choose: each
    kind's part of each joint from the values of its parameters there
    (:meth:`PartKind.parts_for`; a custom spring is designed per joint for the chosen rate).
    The region label of each joint is the scope of its parameter of a kind's
    :attr:`PartKind.region_group` (the silicone's: one casting batch).

    Raises:
      SpecError: a kind refuses the values (no made-to-order spring of that rate fits a joint:
        the trial is unbuildable).
    """
    per_joint: dict[str, dict[str, Any]] = {j: {} for j in JOINT_NAMES}
    region = dict.fromkeys(JOINT_NAMES, "neck")
    grouping = {p for k in KINDS.values() if k.region_group for p in k.parameter_groups[k.region_group]}
    for p in parameters:
        if not p.part:
            continue
        for j in p.joints:
            per_joint[j][p.part] = values[p.name]
            if p.part in grouping:
                region[j] = p.scope
    parts = {
        name: kind.parts_for(
            base, [{k: v for k, v in per_joint[j].items() if k in kind.parameters} for j in JOINT_NAMES]
        )
        for name, kind in KINDS.items()
    }
    return [
        JointParts({name: parts[name][k] for name in KINDS}, region[j]) for k, j in enumerate(JOINT_NAMES)
    ]


def parts_build(
    base: Morphology,
    parameters: Sequence[Parameter],
    values: Mapping[str, Any],
    motion: JointMotion | None = None,
) -> Build:
    """The :class:`~codesign.parts.mapping.Build` of a trial's parts on ``base`` (its spec
    parameters already applied); ``motion`` default: every joint at
    :data:`REFERENCE_AMPLITUDE_RAD` (it does not change the as-built design)."""
    motion = given_motion(base, REFERENCE_AMPLITUDE_RAD) if motion is None else motion
    return build_from_parts(base, joint_parts(base, parameters, values), motion, brake=BRAKE)


def parts_record(build: Build) -> dict[str, Any]:
    """What a trial in part space records of its parts (JSON): per joint, cranial first, each
    kind's parameters as :meth:`PartKind.recorded` gives them (the silicone, the pad geometry
    as a :func:`codesign.parts.mapping.mould_label`, the brake's set torque [Nm], the springs);
    the brake's key, the parts' mass per joint on top of the vertebra's structure [kg], and the
    peak angle [rad] and pad strain [%] at the build's motion (the trial's recorded one)."""
    j = build.joints
    out: dict[str, Any] = {"joints": list(JOINT_NAMES)}
    for name, kind in KINDS.items():
        per = [kind.recorded(x.parts[name]) for x in j]
        out.update({key: [r[key] for r in per] for key in per[0]})
    out.update(
        brake=build.brake.key,
        added_mass_kg=[round(float(m), 9) for m in part_masses(build).joint_kg],
        peak_angle_rad=[round(x.peak_angle_rad, 9) for x in j],
        pad_strain_pct=[round(100.0 * x.parts["pad"].fields["pad_strain"], 6) for x in j],
    )
    return out


def recorded_motion(morph: Morphology, peak_angle_rad: Sequence[float] | np.ndarray) -> JointMotion:
    """The motion a trial's evaluation recorded: each joint's peak |angle| [rad] (17,), cranial
    first (:attr:`codesign.score.evaluate.Evaluation.peak_joint_angle_rad`, no extra
    simulation), with the brakes' equivalent amplitude at :data:`REFERENCE_AMPLITUDE_RAD` (it
    only sets the equivalent damping a build states, not the as-built design).

    Raises:
      SpecError: not one finite peak angle per joint (the evaluation recorded no joint angles).
    """
    peak = np.asarray(peak_angle_rad, dtype=float)
    if peak.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(peak)):
        raise _fail(
            "evaluation", "peak_joint_angle_rad", peak.tolist(),
            f"expected {len(JOINT_NAMES)} finite peak angles [rad]: record the joint_angles channel",
        )  # fmt: skip
    ref = given_motion(morph, REFERENCE_AMPLITUDE_RAD)
    return JointMotion(
        omega_rad_per_s=ref.omega_rad_per_s,
        equivalent_amplitude_rad=ref.equivalent_amplitude_rad,
        harmonic_amplitude_rad=ref.harmonic_amplitude_rad,
        peak_angle_rad=np.abs(peak),
        how=f"peak angles recorded by the evaluation; brakes stated at {REFERENCE_AMPLITUDE_RAD:g} rad",
    )


def pad_strain_pct(build: Build) -> float:
    """The worst pad strain [%] of any joint of ``build`` at its motion's peak angle
    (r theta_peak / t, :func:`codesign.parts.pads.pad_strain`): what :data:`PAD_STRAIN_METRIC`
    bounds."""
    return 100.0 * max(float(j.parts["pad"].fields["pad_strain"]) for j in build.joints)
