"""The ligament springs (:class:`SpringKind`, ``data/springs.csv``, ``data/wire.toml``): the stock
spring nearest each ligament's rate (1 ... :data:`MAX_PARALLEL_SPRINGS` side by side), or a
made-to-order one (:func:`codesign.parts.springs.design_custom_spring`); their part of the
build sheet (the springs to order, their specification) and of a part-space study (``spring``,
``custom_spring_N_per_m``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np

from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.exceptions import SpecError
from codesign.parts.kind import (
    Contribution,
    KindSheet,
    MappingJob,
    PartChoice,
    Sampler,
    SheetTable,
    cell,
    choice_fields,
    range_fields,
)
from codesign.parts.springs import (
    Spring,
    design_custom_spring,
    ligament_joint_stiffness_Nm_per_rad,
    ligament_length_m,
    load_custom_limits,
    load_springs,
    load_wire,
)
from codesign.sim.model import build as build_model
from codesign.sim.model import ligament_spans

if TYPE_CHECKING:
    from codesign.parts.mapping import Build

__all__ = ["SpringKind", "SpringPart", "ligament_pretension_N"]


class SpringPart(NamedTuple):
    """A joint's springs given directly (a part-space trial's): the spring and how many side by
    side (None, 0 without ligaments)."""

    spring: Spring | None = None
    spring_count: int = 0


MAX_PARALLEL_SPRINGS = 4  # springs side by side on one lever arm (project choice)


def ligament_pretension_N(morph: Morphology) -> np.ndarray:
    """Tension of each ligament at the straight neck (17,) [N], as :func:`codesign.sim.model.build`
    sets it (its share of the gravity torque); zeros without ligaments."""
    if not morph.ligaments.enabled:
        return np.zeros(N_JOINTS)
    built = build_model(morph)
    model = built.models[0]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    out = np.empty(N_JOINTS)
    for k, name in enumerate(JOINT_NAMES):
        length = float(data.ten_length[model.tendon(f"lig_{name}").id])
        out[k] = morph.ligaments.stiffness_N_per_m[k] * (length - built.ligament_rest_length_m[k])
    return out


def _installed_length_m(spring: Spring, force_N: float) -> float | None:
    """Length of ``spring`` carrying ``force_N`` [m] (None without a listed free length)."""
    if spring.free_length_m is None:
        return None
    return spring.free_length_m + max(0.0, force_N - spring.initial_tension_N) / spring.rate_N_per_m


def _spring_problems(spring: Spring, n: int, pretension: float, stretch_m: float, span_m: float) -> list[str]:
    """What keeps ``n`` springs side by side from carrying the ligament (empty: they fit)."""
    peak = pretension / n + spring.rate_N_per_m * stretch_m
    problems = []
    if n * spring.initial_tension_N > pretension + 1e-9:
        problems.append(
            f"initial tension {n * spring.initial_tension_N:.3g} N above the pretension {pretension:.3g} N"
        )
    if peak > spring.max_load_N:
        problems.append(f"peak force {peak:.3g} N above the max load {spring.max_load_N:.3g} N")
    if spring.free_length_m is not None and spring.max_extended_length_m is not None:
        ext = max(0.0, peak - spring.initial_tension_N) / spring.rate_N_per_m
        if ext > spring.max_extended_length_m - spring.free_length_m + 1e-12:
            problems.append(f"extension {1e3 * ext:.3g} mm beyond the max extended length")
    installed = _installed_length_m(spring, pretension / n)
    if installed is not None and installed > span_m + 1e-9:
        problems.append(
            f"installed length {1e3 * installed:.3g} mm longer than the span {1e3 * span_m:.3g} mm"
        )
    return problems


def _spring_choice(
    springs: Sequence[Spring], target: float, pretension: float, stretch_m: float, width_m: float,
    span_m: float, tolerance_pct: float, name: str,
) -> tuple[Spring, int, float, list[str]]:  # fmt: skip
    """Nearest rate among feasible (spring, count) options of the catalogue; where none is
    within the tolerance, the nearest feasible made-to-order design (1 ... ``max_parallel``
    side by side); the nearest overall if nothing fits."""
    options = []
    for s in springs:
        for n in range(1, MAX_PARALLEL_SPRINGS + 1):
            if n * s.outside_diameter_m > width_m + 1e-12:
                break
            problems = _spring_problems(s, n, pretension, stretch_m, span_m)
            options.append((bool(problems), abs(math.log(n * s.rate_N_per_m / target)), n, s, problems))
    options.sort(key=lambda o: (o[0], o[1], o[2]))
    if not options or options[0][0] or 100.0 * (math.exp(options[0][1]) - 1.0) > tolerance_pct:
        for n in range(1, MAX_PARALLEL_SPRINGS + 1):
            custom = design_custom_spring(
                target / n, pretension / n, stretch_m, width_m / n, span_m, name=name
            )
            if custom is not None:
                problems = _spring_problems(custom, n, pretension, stretch_m, span_m)
                error = abs(math.log(n * custom.rate_N_per_m / target))
                options.insert(0, (bool(problems), error, n, custom, problems))
                break
    _, _, n, s, problems = options[0]
    return s, n, n * s.rate_N_per_m, problems


_NO_LIGAMENT: dict[str, Any] = {
    "ligament": False, "target_ligament_N_per_m": 0.0, "spring_part": "", "spring_count": 0,
    "predicted_ligament_N_per_m": 0.0, "ligament_error": 0.0, "pretension_N": 0.0, "spring_peak_force_N": 0.0,
    "ligament_joint_stiffness": 0.0, "spring_installed_length_m": 0.0,
}  # fmt: skip


class SpringKind:
    """The ligament springs (``data/springs.csv``, option ``springs``; ``data/wire.toml``): the
    stock spring nearest each ligament's rate, or a made-to-order one; their rates become the
    ligaments' (``ligaments.stiffness_N_per_m``); Monte Carlo over the rate tolerance; nothing
    without ligaments."""

    name = "spring"
    mass_name = "springs"
    region_group: str | None = None
    parameters: Mapping[str, str] = {"spring": "categorical", "custom_spring_N_per_m": "float"}
    parameter_groups: Mapping[str, tuple[str, ...]] = {"spring": ("spring", "custom_spring_N_per_m")}
    csv_names: Mapping[str, str] = {
        "ligament_error": "ligament_error_pct",
        "ligament_joint_stiffness": "ligament_joint_stiffness_Nm_per_rad",
        "spring_count": "spring_count_1",
    }

    def needed(self, morph: Morphology) -> bool:
        return morph.ligaments.enabled

    def check_options(self, options: Mapping[str, Any]) -> None:
        return None  # a catalogue is validated as it is read (load_springs)

    @staticmethod
    def _fields(spring: Spring | None, ligament: Mapping[str, Any]) -> dict[str, Any]:
        s = spring
        return {
            **ligament,
            "spring_custom": s is not None and s.custom,
            "spring_wire_m": 0.0 if s is None else s.wire_m,
            "spring_outside_diameter_m": 0.0 if s is None else s.outside_diameter_m,
            "spring_free_length_m": math.nan if s is None or s.free_length_m is None else s.free_length_m,
            "spring_initial_tension_N": 0.0 if s is None else s.initial_tension_N,
            "spring_max_load_N": 0.0 if s is None else s.max_load_N,
        }

    def _record(
        self, spring: Spring, n: int, target: float, pre: float, geometry: tuple[Any, float, float],
        flags: list[str],
    ) -> PartChoice:  # fmt: skip
        span, span_m, stretch = geometry
        rate = n * spring.rate_N_per_m
        error = 100.0 * (rate - target) / target
        fields = {
            "ligament": True, "target_ligament_N_per_m": target, "spring_part": spring.part,
            "spring_count": n, "predicted_ligament_N_per_m": rate, "ligament_error": error,
            "pretension_N": pre,
            "spring_peak_force_N": pre / n + spring.rate_N_per_m * stretch,
            "ligament_joint_stiffness": ligament_joint_stiffness_Nm_per_rad(
                rate, pre, span.before_m, span.after_m, span.height_m
            ),
            "spring_installed_length_m": _installed_length_m(spring, pre / n) or 0.0,
        }  # fmt: skip
        mass = n * (spring.mass_kg or 0.0)
        contribution = Contribution(ligament_N_per_m=rate)
        return PartChoice(
            self.name, self._fields(spring, fields), contribution, mass, tuple(flags), (error,), spring
        )

    @staticmethod
    def _geometry(morph: Morphology) -> list[tuple[Any, float, float]]:
        """Per joint: the ligament's span, its length straight [m], its stretch to the stop [m]."""
        g, spans = morph.geometry, ligament_spans(morph)
        stop = np.array([s.height_m for s in spans]) * np.radians(
            -np.array([lo for lo, _ in g.joint_range_deg])
        )
        return [
            (s, float(ligament_length_m(0.0, s.before_m, s.after_m, s.height_m)), float(stop[k]))
            for k, s in enumerate(spans)
        ]

    def _none(self) -> tuple[PartChoice, ...]:
        return tuple(PartChoice(self.name, self._fields(None, _NO_LIGAMENT)) for _ in JOINT_NAMES)

    def choose(self, job: MappingJob, chosen: Mapping[str, tuple[PartChoice, ...]]) -> tuple[PartChoice, ...]:
        morph = job.morph
        if not morph.ligaments.enabled:
            return self._none()
        springs = job.options.get("springs")
        springs = load_springs() if springs is None else list(springs)
        pretension, width = ligament_pretension_N(morph), 2.0 * morph.geometry.link_radius_m
        out = []
        for k, (j, geo) in enumerate(zip(JOINT_NAMES, self._geometry(morph), strict=True)):
            target = morph.ligaments.stiffness_N_per_m[k]
            spring, n, rate, flags = _spring_choice(
                springs, target, float(pretension[k]), geo[2], width, geo[1], job.tolerance_pct, f"custom {j}"
            )
            el = 100.0 * (rate - target) / target
            if abs(el) > job.tolerance_pct:
                flags.append(f"ligament rate off by {el:+.1f} %")
            out.append(self._record(spring, n, target, float(pretension[k]), geo, flags))
        return tuple(out)

    def makes_up(self, job: MappingJob, residual_Nms_per_rad: np.ndarray) -> np.ndarray:
        return np.zeros_like(residual_Nms_per_rad)

    def mass_source(self, build: Build) -> str:
        return (
            "wire volume x steel density (wire.toml [custom], assumed) for springs with known coils; "
            "0 where the catalogue lists no coil count"
        )

    def nominal(self, job: MappingJob, part: SpringPart, k: int) -> Contribution:
        rate = part.spring_count * part.spring.rate_N_per_m if part.spring is not None else 0.0
        return Contribution(ligament_N_per_m=rate)

    def given(self, job: MappingJob, parts: Sequence[SpringPart]) -> tuple[PartChoice, ...]:
        morph = job.morph
        if not morph.ligaments.enabled:
            return self._none()
        pretension, width = ligament_pretension_N(morph), 2.0 * morph.geometry.link_radius_m
        out = []
        for k, (j, p, geo) in enumerate(zip(JOINT_NAMES, parts, self._geometry(morph), strict=True)):
            if p.spring is None or p.spring_count < 1:
                raise SpecError(
                    "parts", f"spring[{j}]", p.spring, "the design has ligaments: each joint needs a spring"
                )
            n, pre, flags = p.spring_count, float(pretension[k]), []
            if n * p.spring.outside_diameter_m > width + 1e-12:
                flags.append(f"{n} springs side by side wider than the vertebra")
            flags += _spring_problems(p.spring, n, pre, geo[2], geo[1])
            rate = float(self.nominal(job, p, k).ligament_N_per_m)
            out.append(self._record(p.spring, n, rate, pre, geo, flags))
        return tuple(out)

    def sampler(self, build: Build, n: int, stream: Callable[[int], np.random.Generator]) -> Sampler:
        """Each joint's spring rate within the wire's rate spread (n x 17)."""
        _, tol = load_wire()
        rng, spread = stream(0), float(tol["rate_spread"].value)
        rate = np.array([j.parts[self.name].fields["predicted_ligament_N_per_m"] for j in build.joints])

        def draw(m: int) -> Contribution:
            factor = rng.uniform(1 - spread, 1 + spread, size=(m, N_JOINTS))
            return Contribution(ligament_N_per_m=factor * rate)

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        """The nominal rate, drawing nothing: the commissioning identifies the joints (S, D,
        friction), not the ligaments, so its true body keeps the springs as sheeted."""
        return choice.contribution

    #: The kinds every joint is built from, in the order they are chosen (a pad knows what the
    #: brake will make up) and drawn in the Monte Carlo's one stream: a new kind goes last, or
    #: every kind after it draws other numbers.

    def check_as_built(self, choice: PartChoice, peak_angle_rad: float) -> tuple[PartChoice, tuple[str, ...]]:
        return choice, ()

    def sheet(self, build: Build, rows: Sequence[Mapping[str, Any]]) -> KindSheet:
        springs = spring_bill_of_materials(build)
        table = tuple(
            (s["part"], s["maker"], s["quantity"], ", ".join(s["joints"]), s["wire_diameter_mm"],
             s["outside_diameter_mm"], s["body_coils"], s["free_length_mm"], s["initial_tension_N"],
             s["rate_N_per_mm"], s["max_load_N"])
            for s in springs
        )  # fmt: skip
        columns = ("part", "maker", "quantity", "joints", "wire [mm]", "OD [mm]", "body coils",
                   "free length [mm]", "initial tension [N]", "rate [N/mm]", "max load [N]")  # fmt: skip
        return KindSheet(
            joint_columns=tuple(_joint_columns(r) for r in rows),
            bill_of_materials={"springs": springs},
            parts=tuple(_part_row(s) for s in springs),
            tables=(SheetTable("Springs", columns, table),),
        )

    def parameter(
        self, source: str, where: str, part: str, table: Mapping[str, Any], base: Morphology,
        joints: Sequence[str],
    ) -> dict[str, Any]:  # fmt: skip
        """``spring``: stock springs of springs.csv, ``"PART"`` or ``"PART x2"`` (side by side;
        default: every one); ``custom_spring_N_per_m``: a rate range [N/m]; neither on a base
        without ligaments."""
        if not self.needed(base):
            raise SpecError(
                source,
                f"{where}.part",
                part,
                "the base morphology has no ligaments ([ligaments] enabled = true)",
            )
        if part == "custom_spring_N_per_m":
            return range_fields(source, where, part, table)
        stock = [s.part for s in load_springs()]

        def label(field: str, choice: Any) -> None:
            name, count = _split_spring(choice)
            if name not in stock or not 1 <= count <= MAX_PARALLEL_SPRINGS:
                raise SpecError(
                    source, field, choice,
                    f'expected a stock spring of springs.csv, "PART" or "PART x2" ... '
                    f"x{MAX_PARALLEL_SPRINGS} ({', '.join(stock[:6])}, ...)",
                )  # fmt: skip

        return choice_fields(source, where, table, lambda: stock, label)

    def parts_for(self, base: Morphology, values: Sequence[Mapping[str, Any]]) -> tuple[SpringPart, ...]:
        """A stock spring as chosen, or a made-to-order one designed for each joint at the chosen
        rate (the ligament's pretension, its stretch to the joint's stop, the vertebra's width
        and the span as limits).

        Raises:
          SpecError: no made-to-order spring of that rate fits a joint (the trial is unbuildable).
        """
        stock = {s.part: s for s in load_springs()}
        custom = any("custom_spring_N_per_m" in v for v in values)
        pretension = ligament_pretension_N(base) if custom else None
        geometry = self._geometry(base) if custom else None
        out = []
        for k, (j, v) in enumerate(zip(JOINT_NAMES, values, strict=True)):
            if "spring" in v:
                name, count = _split_spring(v["spring"])
                out.append(SpringPart(stock[name], count))
            elif "custom_spring_N_per_m" in v:
                assert pretension is not None and geometry is not None
                width = 2.0 * base.geometry.link_radius_m
                out.append(
                    _custom(j, float(v["custom_spring_N_per_m"]), float(pretension[k]), geometry[k], width)
                )
            else:
                out.append(SpringPart())
        return tuple(out)

    def recorded(self, choice: PartChoice) -> dict[str, Any]:
        f = choice.fields
        return {"spring": f"{f['spring_part']} x{f['spring_count']}" if f["ligament"] else ""}


def _split_spring(label: Any) -> tuple[str, int]:
    """("PART", n) of a spring choice ``"PART"`` or ``"PART xN"``."""
    if not isinstance(label, str):
        return "", 0
    head, sep, tail = label.rpartition(" x")
    if sep and tail.isdigit():
        return head, int(tail)
    return label, 1


def _custom(
    joint: str, rate: float, pretension: float, geometry: tuple[Any, float, float], width: float
) -> SpringPart:
    """The made-to-order spring (1 ... side by side) of ``rate`` [N/m] for one ligament."""
    _, span_m, stretch_m = geometry
    for n in range(1, MAX_PARALLEL_SPRINGS + 1):
        s = design_custom_spring(
            rate / n, pretension / n, stretch_m, width / n, span_m, name=f"custom {joint}"
        )
        if s is not None:
            return SpringPart(s, n)
    raise SpecError(
        f"custom spring {joint}", "custom_spring_N_per_m", rate,
        "no made-to-order spring of this rate fits the joint (index, stress, initial tension, span): "
        "unbuildable",
    )  # fmt: skip


# --------------------------------------------------------------------------- the build sheet


def _joint_columns(r: Mapping[str, Any]) -> dict[str, Any]:
    """The springs' columns of a joint's row of the sheet's joints table."""
    if not r["ligament"]:
        return {"spring": "-", "lig err %": "-"}
    custom = " (custom)" if r.get("spring_custom") else ""
    return {"spring": f"{r['spring_count']} x {r['spring_part']}{custom}", "lig err %": r["ligament_error"]}


def _active_extra() -> float:
    _, tol = load_wire()
    return float(tol["active_coils_extra"].value)


def _spring_spec(s: Spring) -> dict[str, Any]:
    """What a technician needs to order or check one spring (lengths in mm, forces in N)."""
    return {
        "wire_diameter_mm": round(1e3 * s.wire_m, 4),
        "outside_diameter_mm": round(1e3 * s.outside_diameter_m, 4),
        "mean_coil_diameter_mm": round(1e3 * s.mean_coil_m, 4),
        "spring_index": round(s.index, 3),
        "body_coils": s.body_coils,
        "active_coils": None if s.body_coils is None else s.body_coils + _active_extra(),
        "free_length_mm": None if s.free_length_m is None else round(1e3 * s.free_length_m, 3),
        "max_extended_length_mm": None
        if s.max_extended_length_m is None
        else round(1e3 * s.max_extended_length_m, 3),
        "initial_tension_N": round(s.initial_tension_N, 4),
        "rate_N_per_mm": round(1e-3 * s.rate_N_per_m, 5),
        "max_load_N": round(s.max_load_N, 3),
        "material": s.material,
        "mass_g": None if s.mass_kg is None else round(1e3 * s.mass_kg, 4),
    }


def _spring_source(s: Spring) -> str:
    if s.custom:
        lim = load_custom_limits()
        stress = lim.provenance["initial_stress_MPa_a"]
        return (
            "designed here (codesign.parts.springs.design_custom_spring): k = G d^4 / (8 D^3 N_a), "
            f"N_a = body coils + {_active_extra():g}; index {lim.index_min:g}-{lim.index_max:g} "
            f"({lim.provenance['index_min'].source}); Wahl-corrected stress below the allowable share "
            "of S_ut (wire.toml); initial tension in the preferred range for the index "
            f"({stress.source}, {stress.status})"
        )
    return f"catalogue {s.source} ({s.rate_status} rate, {s.max_load_status} max load): see data/springs.csv"


def spring_bill_of_materials(build: Build) -> list[dict[str, Any]]:
    """The springs to order, one entry per part (by part): maker, quantity, the joints they go
    on, their full specification (:func:`_spring_spec`) and the source of its values."""
    springs: dict[str, dict[str, Any]] = {}
    for j in build.joints:
        choice = j.parts["spring"]
        s, f = choice.part, choice.fields
        if f["ligament"] and s is not None:
            row = springs.setdefault(
                f["spring_part"],
                {
                    "part": f["spring_part"],
                    "maker": s.maker or ("made to order" if s.custom else s.source),
                    "custom": s.custom,
                    "quantity": 0,
                    "joints": [],
                    **_spring_spec(s),
                    "source": _spring_source(s),
                },
            )
            row["quantity"] += f["spring_count"]
            row["joints"].append(j.joint)
    return [springs[p] for p in sorted(springs)]


def _part_row(s: Mapping[str, Any]) -> dict[str, Any]:
    """One spring part of the parts to order or make, its specification in words."""
    spec = (
        f"wire {cell(s['wire_diameter_mm'])} mm {s['material']}, OD {cell(s['outside_diameter_mm'])} mm "
        f"(mean {cell(s['mean_coil_diameter_mm'])} mm, index {cell(s['spring_index'])}), "
        f"{cell(s['body_coils'])} body coils ({cell(s['active_coils'])} active), free length "
        f"{cell(s['free_length_mm'])} mm, max extended {cell(s['max_extended_length_mm'])} mm, initial "
        f"tension {cell(s['initial_tension_N'])} N, rate {cell(s['rate_N_per_mm'])} N/mm, max load "
        f"{cell(s['max_load_N'])} N, full loops"
    )
    return {
        "kind": "spring (custom)" if s["custom"] else "spring",
        "part": s["part"] + (" (made to order)" if s["custom"] else ""),
        "maker": s["maker"],
        "quantity": s["quantity"],
        "dimensions": spec + f"; on {', '.join(s['joints'])}",
        "mass_g": s["mass_g"],
        "source": s["source"],
    }
