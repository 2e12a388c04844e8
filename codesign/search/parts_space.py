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
from codesign.parts.brakes import load_brakes
from codesign.parts.kinds import KINDS
from codesign.parts.mapping import (
    Build,
    JointMotion,
    JointParts,
    build_from_parts,
    given_motion,
    ligament_pretension_N,
    mould_labels,
    parse_mould_label,
)
from codesign.parts.materials import load_materials
from codesign.parts.springs import Spring, design_custom_spring, ligament_length_m, load_springs
from codesign.sim.model import ligament_spans

if TYPE_CHECKING:
    from codesign.search.study import Parameter

__all__ = [
    "SPACES",
    "PART_KINDS",
    "BRAKE",
    "REFERENCE_AMPLITUDE_RAD",
    "part_fields",
    "check_part_space",
    "joint_parts",
    "parts_build",
    "parts_record",
    "PAD_STRAIN_METRIC",
    "recorded_motion",
    "pad_strain_pct",
]

#: What a study searches: spec fields (``path``) or real parts (``part``).
SPACES = ("spec", "parts")
#: The parts a parameter can choose, with the parameter kind each is.
PART_KINDS = {part: kind for k in KINDS.values() for part, kind in k.parameters.items()}
#: The brake of every joint (data/brakes.toml), the robot's.
BRAKE = "mk08"
#: The joint amplitude [rad] at which a trial's build states each brake's equivalent viscous
#: damping (the simulation uses the friction itself; the build sheet measures the motion).
REFERENCE_AMPLITUDE_RAD = 0.1
#: The trial result a part-space study bounds to keep its pads inside their strain limit: the
#: worst pad strain [%] of any joint (r theta_peak / t) at the peak angle each joint reached in
#: the trial's own evaluation (``[[constraints]] metric = "pad_strain_pct"``, ``max = 30.0``:
#: ``max_strain`` of data/pads.toml).
PAD_STRAIN_METRIC = "pad_strain_pct"
_MAX_SIDE_BY_SIDE = 4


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


def _spring_choice_label(source: str, field: str, label: Any, stock: Mapping[str, Spring]) -> None:
    part, count = _split_spring(label)
    if part not in stock or not 1 <= count <= _MAX_SIDE_BY_SIDE:
        shown = ", ".join(list(stock)[:6])
        raise _fail(
            source, field, label,
            f'expected a stock spring of springs.csv, "PART" or "PART x2" ... '
            f'x{_MAX_SIDE_BY_SIDE} ({shown}, ...)',
        )  # fmt: skip


def _split_spring(label: Any) -> tuple[str, int]:
    """("PART", n) of a spring choice ``"PART"`` or ``"PART xN"``."""
    if not isinstance(label, str):
        return "", 0
    head, sep, tail = label.rpartition(" x")
    if sep and tail.isdigit():
        return head, int(tail)
    return label, 1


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
    part = table["part"]
    if part not in PART_KINDS:
        raise _fail(source, f"{where}.part", part, f"expected one of: {', '.join(PART_KINDS)}")
    label, joints = _scope(source, where, table, base)
    name = table.get("name", f"{label}_{part}")
    if not isinstance(name, str) or not name:
        raise _fail(source, f"{where}.name", name, "expected a string")
    kind = PART_KINDS[part]
    if not next(k for k in KINDS.values() if part in k.parameters).needed(base):
        raise _fail(
            source, f"{where}.part", part, "the base morphology has no ligaments ([ligaments] enabled = true)"
        )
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
        choices = table.get("choices")
        if choices is None:
            choices = _default_choices(part, base, joints)
        if not isinstance(choices, list) or not choices:
            raise _fail(source, f"{where}.choices", choices, "expected a non-empty list")
        for c in choices:
            _check_choice(source, f"{where}.choices", part, c, base, joints)
        if len(set(choices)) != len(choices):
            raise _fail(source, f"{where}.choices", choices, "expected distinct choices")
        out["choices"] = tuple(choices)
        return out
    if "choices" in table:
        raise _fail(
            source, f"{where}.choices", table["choices"], f"not for part = {part!r}; give low and high"
        )
    if part == "brake_Nm":
        return {**out, **_brake_range(source, where, table)}
    low = _number(source, f"{where}.low", table.get("low"), positive=True)
    high = _number(source, f"{where}.high", table.get("high"), positive=True)
    if low >= high:
        raise _fail(source, f"{where}.low", low, f"expected low < high = {high}")
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise _fail(source, f"{where}.log", log, "expected true or false")
    if "step" in table:
        raise _fail(source, f"{where}.step", table["step"], "only for part = 'brake_Nm'")
    return {**out, "low": low, "high": high, "log": log}


def _number(source: str, field: str, value: Any, positive: bool = False) -> float:
    from codesign.design.spec import read_number

    return read_number(source, field, value, positive=positive)


def _brake_range(source: str, where: str, table: Mapping[str, Any]) -> dict[str, Any]:
    """low, high and step of a brake setting: inside the brake's range, on its resolution."""
    brake = load_brakes()[BRAKE]
    lo_b, hi_b, res = brake.torque_min_Nm, brake.torque_max_Nm, brake.torque_resolution_Nm
    rng = f"the {brake.name}'s range {lo_b:g}-{hi_b:g} Nm (data/brakes.toml, an assumption)"
    low = _number(source, f"{where}.low", table.get("low", lo_b))
    high = _number(source, f"{where}.high", table.get("high", hi_b))
    if not lo_b <= low <= hi_b:
        raise _fail(source, f"{where}.low", low, f"expected a torque within {rng}")
    if not lo_b <= high <= hi_b:
        raise _fail(source, f"{where}.high", high, f"expected a torque within {rng}")
    if low >= high:
        raise _fail(source, f"{where}.low", low, f"expected low < high = {high}")
    if table.get("log", False) is not False:
        raise _fail(
            source, f"{where}.log", table["log"], "a brake setting is on its resolution's grid: no log"
        )
    step = table.get("step", res if res > 0 else None)
    if step is not None:
        step = _number(source, f"{where}.step", step, positive=True)
        if res > 0 and not _multiple(step, res):
            raise _fail(
                source, f"{where}.step", step, f"expected a multiple of the brake's resolution {res:g} Nm"
            )
        if not _multiple(high - low, step):
            raise _fail(
                source, f"{where}.high", high, f"expected high - low a multiple of the step {step:g} Nm"
            )
        if res > 0 and not _multiple(low, res):
            raise _fail(
                source, f"{where}.low", low, f"expected a multiple of the brake's resolution {res:g} Nm"
            )
    return {"low": low, "high": high, "step": step}


def _multiple(x: float, step: float) -> bool:
    q = x / step
    return abs(q - round(q)) < 1e-6


def _default_choices(part: str, base: Morphology, joints: Sequence[str]) -> list[str]:
    if part == "silicone":
        return [k for k, m in load_materials().items() if m.castable]
    if part == "mould":
        return mould_labels(base, joints)
    return [s.part for s in load_springs()]


def _check_choice(
    source: str, field: str, part: str, choice: Any, base: Morphology, joints: Sequence[str]
) -> None:
    if part == "silicone":
        library = load_materials()
        castable = [k for k, m in library.items() if m.castable]
        if choice not in castable:
            raise _fail(
                source, field, choice,
                f"expected a castable silicone of the library: {', '.join(castable)}",
            )  # fmt: skip
    elif part == "mould":
        if parse_mould_label(choice) is None:
            raise _fail(source, field, choice, 'expected a pad geometry "dD_tT_rR" in mm, e.g. "d8_t4_r7"')
        fitting = mould_labels(base, joints)
        if choice not in fitting:
            raise _fail(
                source, field, choice,
                f"not a catalogue pad (data/pads.toml) that fits {', '.join(joints[:1])}...{joints[-1]}: "
                f"{len(fitting)} fit, e.g. {', '.join(fitting[:4])}",
            )  # fmt: skip
    else:
        _spring_choice_label(source, field, choice, {s.part: s for s in load_springs()})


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
            what = {"brake": 'part = "brake_Nm"', "spring": 'part = "spring" or "custom_spring_N_per_m"'}.get(
                group, f'part = "{group}"'
            )
            raise _fail(
                source, "parameters", f"{group} for {', '.join(missing)}",
                f"every joint needs a {group}: add a [[parameters]] with {what} and a region or joint "
                "holding them (or neither: the whole neck)",
            )  # fmt: skip


def joint_parts(
    base: Morphology, parameters: Sequence[Parameter], values: Mapping[str, Any]
) -> list[JointParts]:
    """The 17 :class:`~codesign.parts.mapping.JointParts` a trial's ``values`` choose (the
    region label of each joint is its silicone parameter's scope: one casting batch). A custom
    spring is designed per joint for the chosen rate (the ligament's pretension, its stretch to
    the joint's stop, the vertebra's width and the span as limits).

    Raises:
      SpecError: no made-to-order spring of that rate fits a joint (the trial is unbuildable).
    """
    per_joint: dict[str, dict[str, Any]] = {j: {} for j in JOINT_NAMES}
    for p in parameters:
        if not p.part:
            continue
        for j in p.joints:
            per_joint[j][p.part] = values[p.name]
            if p.part == "silicone":
                per_joint[j]["region"] = p.scope
    stock = {s.part: s for s in load_springs()}
    custom_needed = any("custom_spring_N_per_m" in c for c in per_joint.values())
    limits = _custom_limits(base) if custom_needed else None
    out = []
    for k, j in enumerate(JOINT_NAMES):
        c = per_joint[j]
        geometry = parse_mould_label(c["mould"])
        assert geometry is not None  # validated at load
        spring: Spring | None = None
        count = 0
        if "spring" in c:
            part, count = _split_spring(c["spring"])
            spring = stock[part]
        elif "custom_spring_N_per_m" in c:
            assert limits is not None
            spring, count = _custom(j, k, float(c["custom_spring_N_per_m"]), limits)
        out.append(
            JointParts(
                material=c["silicone"],
                diameter_m=geometry[0],
                thickness_m=geometry[1],
                offset_m=geometry[2],
                brake_torque_Nm=float(c["brake_Nm"]),
                spring=spring,
                spring_count=count,
                region=c["region"],
            )  # fmt: skip
        )
    return out


def _custom_limits(base: Morphology) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Per joint: the ligament's pretension [N], its stretch to the joint's stop [m], the
    vertebra's width [m] and the span between the anchors [m]."""
    g = base.geometry
    spans = ligament_spans(base)
    pre = ligament_pretension_N(base)
    stretch = np.array([s.height_m for s in spans]) * np.radians(
        -np.array([lo for lo, _ in g.joint_range_deg])
    )
    span = np.array([float(ligament_length_m(0.0, s.before_m, s.after_m, s.height_m)) for s in spans])
    return pre, stretch, 2.0 * g.link_radius_m, span


def _custom(
    joint: str, k: int, rate: float, limits: tuple[np.ndarray, np.ndarray, float, np.ndarray]
) -> tuple[Spring, int]:
    pre, stretch, width, span = limits
    for n in range(1, _MAX_SIDE_BY_SIDE + 1):
        s = design_custom_spring(
            rate / n, float(pre[k]) / n, float(stretch[k]), width / n, float(span[k]), name=f"custom {joint}"
        )
        if s is not None:
            return s, n
    raise _fail(
        f"custom spring {joint}", "custom_spring_N_per_m", rate,
        "no made-to-order spring of this rate fits the joint (index, stress, initial tension, span): "
        "unbuildable",
    )  # fmt: skip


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
    """What a trial in part space records of its parts (JSON): per joint, cranial first, the
    silicone, the pad geometry (:func:`codesign.parts.mapping.mould_label`), the brake's set
    torque [Nm] and the springs; the brake's key, the parts' mass per joint on top of the
    vertebra's structure [kg], and the peak angle [rad] and pad strain [%] at the build's motion
    (the trial's recorded one)."""
    from codesign.parts.mapping import mould_label, part_masses

    j = build.joints
    return {
        "joints": list(JOINT_NAMES),
        "silicone": [x.material for x in j],
        "mould": [mould_label(x.pad_diameter_m, x.pad_thickness_m, x.pad_offset_m) for x in j],
        "brake_Nm": [round(x.brake_torque_Nm, 9) for x in j],
        "spring": [f"{x.spring_part} x{x.spring_count}" if x.ligament else "" for x in j],
        "brake": build.brake.key,
        "added_mass_kg": [round(float(m), 9) for m in part_masses(build).joint_kg],
        "peak_angle_rad": [round(x.peak_angle_rad, 9) for x in j],
        "pad_strain_pct": [round(100.0 * x.pad_strain, 6) for x in j],
    }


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
    return 100.0 * max(float(j.pad_strain) for j in build.joints)
