"""Ligament springs: stock extension springs on the dorsal lever arms.

- rate from wire and coil: k = G d^4 / (8 D^3 N_a), D = OD - d the mean coil diameter, N_a the
  active coils (full hooks: body coils + about 0.4)                              (HARDWARE-NOTES)
- Wahl factor K_w = (4C - 1)/(4C - 4) + 0.615/C, C = D/d; shear stress
  tau = K_w 8 F D / (pi d^3), kept below the allowable share of the wire's tensile strength
  S_ut = A / d^m (Shigley, Table 10-4)
- joint stiffness of a spring of force F and length L(theta): k (dL/dtheta)^2 + F d2L/dtheta2.
  The model's ligament spans a joint from a point a before it to a point b after it, both at
  height r on the dorsal side (:mod:`codesign.sim.model`: a quarter link each side). Then
  dL/dtheta = -r and d2L/dtheta2 = -a b / (a + b) at the straight neck
  (:func:`ligament_length_m`): the pretension F lowers the joint stiffness k r^2 by F a b/(a + b).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from codesign.exceptions import SpecError
from codesign.parts._data import (
    Sourced,
    data_path,
    read_csv_rows,
    read_data_text,
    read_data_toml,
    read_user_file,
    sourced,
)

__all__ = [
    "Spring",
    "load_wire",
    "load_springs",
    "ligament_length_m",
    "ligament_joint_stiffness_Nm_per_rad",
    "load_custom_limits",
    "design_custom_spring",
]


def spring_rate_N_per_m(
    shear_modulus_Pa: float, wire_m: float, mean_coil_m: float, active_coils: float
) -> float:
    """k = G d^4 / (8 D^3 N_a) [N/m]."""
    return shear_modulus_Pa * wire_m**4 / (8.0 * mean_coil_m**3 * active_coils)


def wahl_factor(index: float) -> float:
    """K_w = (4C - 1)/(4C - 4) + 0.615/C for spring index C = D/d."""
    return (4.0 * index - 1.0) / (4.0 * index - 4.0) + 0.615 / index


def shear_stress_Pa(force_N: float, mean_coil_m: float, wire_m: float) -> float:
    """Corrected torsional shear stress of the coil body, tau = K_w 8 F D / (pi d^3) [Pa]."""
    return wahl_factor(mean_coil_m / wire_m) * 8.0 * force_N * mean_coil_m / (math.pi * wire_m**3)


def music_wire_tensile_strength_Pa(wire_m: float, a_MPa_mm_m: float, m: float) -> float:
    """Minimum tensile strength S_ut = A / d^m [Pa], d in mm (Shigley, Table 10-4)."""
    return float(1e6 * a_MPa_mm_m / (1e3 * wire_m) ** m)


def stress_limited_load_N(allowable_Pa: float, mean_coil_m: float, wire_m: float) -> float:
    """The force at which :func:`shear_stress_Pa` reaches ``allowable_Pa`` [N]."""
    return allowable_Pa * math.pi * wire_m**3 / (wahl_factor(mean_coil_m / wire_m) * 8.0 * mean_coil_m)


def ligament_length_m(
    angle_rad: float | np.ndarray, before_m: float, after_m: float, height_m: float
) -> float | np.ndarray:
    """Length of a straight ligament from (-a, r) on the proximal link to the point (b, r) of
    the distal link turned by theta (dorsiflexion positive, which shortens it) [m]."""
    x = after_m * np.cos(angle_rad) - height_m * np.sin(angle_rad) + before_m
    z = after_m * np.sin(angle_rad) + height_m * np.cos(angle_rad) - height_m
    return np.hypot(x, z)


def ligament_joint_stiffness_Nm_per_rad(
    rate_N_per_m: float, pretension_N: float, before_m: float, after_m: float, height_m: float
) -> float:
    """k (dL/dtheta)^2 + F d2L/dtheta2 at the straight neck [Nm/rad]: k r^2 - F a b / (a + b)."""
    return rate_N_per_m * height_m**2 - pretension_N * before_m * after_m / (before_m + after_m)


@dataclass(frozen=True)
class WireProperties:
    shear_modulus_Pa: float
    tensile_A_MPa_mm_m: float | None
    tensile_m: float | None
    allowable_torsion_share: float
    provenance: dict[str, Sourced]


@cache
def load_wire() -> tuple[dict[str, WireProperties], dict[str, Sourced]]:
    """Wire materials (``music_wire``, ``stainless_302``) and the tolerances of ``data/wire.toml``."""
    name = "wire.toml"
    data = read_data_toml(name)
    where, src = data_path(name), data["sources"]
    wires: dict[str, WireProperties] = {}
    for key in ("music_wire", "stainless_302"):
        prov = {k: sourced(where, f"{key}.{k}", v, src) for k, v in data[key].items()}
        wires[key] = WireProperties(
            shear_modulus_Pa=1e9 * float(prov["shear_modulus_GPa"].value),
            tensile_A_MPa_mm_m=float(prov["tensile_A_MPa_mm_m"].value)
            if "tensile_A_MPa_mm_m" in prov
            else None,
            tensile_m=float(prov["tensile_m"].value) if "tensile_m" in prov else None,
            allowable_torsion_share=float(prov["allowable_torsion_share"].value),
            provenance=prov,
        )
    tol = {k: sourced(where, f"tolerances.{k}", v, src) for k, v in data["tolerances"].items()}
    return wires, tol


@dataclass(frozen=True)
class Spring:
    """One extension spring, stock or made to order. Rates in N/m, forces in N, lengths in m,
    mass in kg; ``rate_status`` and ``max_load_status`` say whether the catalogue lists the
    value or it was computed here. ``custom`` springs (:func:`design_custom_spring`) carry
    their full specification (``body_coils``, ``free_length_m``, ``initial_tension_N``)."""

    part: str
    source: str
    material: str
    outside_diameter_m: float
    wire_m: float
    initial_tension_N: float
    rate_N_per_m: float
    rate_status: str
    max_load_N: float
    max_load_status: str
    free_length_m: float | None
    max_extended_length_m: float | None
    maker: str = ""
    custom: bool = False
    body_coils: float | None = None
    mass_kg: float | None = None

    @property
    def mean_coil_m(self) -> float:
        return self.outside_diameter_m - self.wire_m

    @property
    def index(self) -> float:
        """Spring index C = D/d."""
        return self.mean_coil_m / self.wire_m


_COLUMNS = (
    "part", "source", "material", "outside_diameter_mm", "wire_diameter_mm", "body_coils", "free_length_mm",
    "initial_tension_N", "rate_N_per_mm", "rate_status", "max_load_N", "max_load_status",
    "max_extended_length_mm",
)  # fmt: skip


_OPTIONAL_COLUMNS = ("maker",)


def _optional_num(where: str, field: str, text: str | None) -> float | None:
    """A number > 0, or None for an empty cell."""
    if text is None or text.strip() == "":
        return None
    return _required_num(where, field, text)


def _required_num(where: str, field: str, text: str | None) -> float:
    """A number > 0 [in the column's unit]."""
    if text is None or text.strip() == "":
        raise SpecError(where, field, text, "expected a number")
    try:
        v = float(text)
    except ValueError:
        raise SpecError(where, field, text, "expected a number") from None
    if not math.isfinite(v) or v <= 0:
        raise SpecError(where, field, text, "expected a number > 0")
    return v


def _row_wire(
    where: str, field: str, row: dict[str, str], wires: dict[str, WireProperties]
) -> WireProperties:
    """The row's wire material; its columns checked first, so a short row fails on them."""
    missing = [c for c in _COLUMNS if c not in row]
    if missing:
        raise SpecError(where, f"{field}.columns", sorted(row), f"missing columns: {', '.join(missing)}")
    mat = row["material"]
    if mat not in wires:
        raise SpecError(where, f"{field}.material", mat, f"expected one of: {', '.join(wires)}")
    return wires[mat]


def _row_geometry_m(where: str, field: str, row: dict[str, str]) -> tuple[float, float]:
    """The row's outside diameter and wire diameter [m]; the wire under half the OD."""
    od = 1e-3 * _required_num(where, f"{field}.outside_diameter_mm", row["outside_diameter_mm"])
    d = 1e-3 * _required_num(where, f"{field}.wire_diameter_mm", row["wire_diameter_mm"])
    if d >= od / 2:
        raise SpecError(
            where, f"{field}.wire_diameter_mm", row["wire_diameter_mm"], "expected less than half the OD"
        )
    return od, d


def _computed_rate_N_per_m(
    where: str, field: str, wire: WireProperties, wire_m: float, mean_coil_m: float, body_coils: float | None,
    active_coils_extra: float,
) -> float:  # fmt: skip
    """The rate [N/m] of a row whose rate cell is empty, from its geometry and body coils (plus the
    tolerances' extra active coils)."""
    if body_coils is None:
        raise SpecError(where, f"{field}.rate_N_per_mm", "", "give the rate or body_coils to compute it")
    return spring_rate_N_per_m(wire.shear_modulus_Pa, wire_m, mean_coil_m, body_coils + active_coils_extra)


def _row_max_load_N(
    where: str, field: str, row: dict[str, str], wire: WireProperties, wire_m: float, mean_coil_m: float
) -> tuple[float, str]:
    """The row's maximum load [N] and its status: listed, or the wire's allowable torsion stress
    when the cell is empty (needs the material's tensile strength data)."""
    load = _optional_num(where, f"{field}.max_load_N", row["max_load_N"])
    if load is not None:
        return load, row["max_load_status"]
    if wire.tensile_A_MPa_mm_m is None or wire.tensile_m is None:
        raise SpecError(
            where, f"{field}.max_load_N", "", f"give it: no tensile strength data for {row['material']}"
        )
    s_ut = music_wire_tensile_strength_Pa(wire_m, wire.tensile_A_MPa_mm_m, wire.tensile_m)
    return stress_limited_load_N(wire.allowable_torsion_share * s_ut, mean_coil_m, wire_m), "computed"


def _parse_spring_row(
    where: str, field: str, row: dict[str, str], wires: dict[str, WireProperties], active_coils_extra: float
) -> Spring:
    """One catalogue row (``field`` names it in errors) as a :class:`Spring`."""
    wire = _row_wire(where, field, row, wires)
    od, d = _row_geometry_m(where, field, row)
    mean = od - d
    rate_mm = _optional_num(where, f"{field}.rate_N_per_mm", row["rate_N_per_mm"])
    coils = _optional_num(where, f"{field}.body_coils", row["body_coils"])
    for key in ("rate_status", "max_load_status"):
        if row[key] not in ("listed", "computed"):
            raise SpecError(where, f"{field}.{key}", row[key], "expected listed or computed")
    if rate_mm is None:
        rate = _computed_rate_N_per_m(where, field, wire, d, mean, coils, active_coils_extra)
        rate_status = "computed"
    else:
        rate, rate_status = 1e3 * rate_mm, row["rate_status"]
    load, load_status = _row_max_load_N(where, field, row, wire, d, mean)
    it = _required_num(where, f"{field}.initial_tension_N", row["initial_tension_N"])
    fl = _optional_num(where, f"{field}.free_length_mm", row["free_length_mm"])
    ml = _optional_num(where, f"{field}.max_extended_length_mm", row["max_extended_length_mm"])
    return Spring(
        part=row["part"],
        source=row["source"],
        material=row["material"],
        outside_diameter_m=od,
        wire_m=d,
        initial_tension_N=it,
        rate_N_per_m=rate,
        rate_status=rate_status,
        max_load_N=load,
        max_load_status=load_status,
        free_length_m=None if fl is None else 1e-3 * fl,
        max_extended_length_m=None if ml is None else 1e-3 * ml,
        maker=(row.get("maker") or "").strip(),
        body_coils=coils,
        mass_kg=None if coils is None else spring_mass_kg(d, mean, coils),
    )  # fmt: skip


def parse_springs(text: str, where: str) -> list[Spring]:
    """Springs of a catalogue CSV (columns of ``data/springs.csv``; ``#`` lines are comments).

    A missing rate is computed from the geometry (needs ``body_coils``), a missing maximum load
    from the wire's allowable stress.

    Raises:
      SpecError: a missing column, a bad number or status, an unknown wire material.
    """
    rows = read_csv_rows(text)
    wires, tol = load_wire()
    extra = float(tol["active_coils_extra"].value)
    out = [_parse_spring_row(where, f"row {i + 1}", row, wires, extra) for i, row in enumerate(rows)]
    if not out:
        raise SpecError(where, "rows", 0, "expected at least one spring")
    return out


def load_springs(extra: Sequence[str | Path] = ()) -> list[Spring]:
    """The shipped catalogue plus any vendor CSV files in ``extra`` (same columns)."""
    springs = parse_springs(read_data_text("springs.csv"), data_path("springs.csv"))
    for path in extra:
        springs += parse_springs(read_user_file(path), str(path))
    return springs


# --------------------------------------------------------------------------- made to order


@dataclass(frozen=True)
class CustomLimits:
    """What a made-to-order spring must respect (``[custom]`` of ``data/wire.toml``): spring index
    range, the preferred initial stress tau_i = a / exp(b C) +- s (4 - (C - 3)/6.5) [MPa], the
    wire diameters searched [m], the fewest body coils, the loops' wire (turns) and the steel's
    density [kg/m^3]; ``provenance`` holds every value with its source."""

    index_min: float
    index_max: float
    stress_a_MPa: float
    stress_b: float
    stress_spread_MPa: float
    wire_m: tuple[float, ...]
    min_body_coils: int
    loop_turns: float
    density_kg_per_m3: float
    provenance: dict[str, Sourced]


@cache
def load_custom_limits() -> CustomLimits:
    """The made-to-order limits of ``data/wire.toml``."""
    name = "wire.toml"
    data = read_data_toml(name)
    where, src = data_path(name), data["sources"]
    prov = {k: sourced(where, f"custom.{k}", v, src) for k, v in data["custom"].items()}

    def num(key: str) -> float:
        return float(prov[key].value)

    step, lo, hi = num("wire_step_mm"), num("wire_min_mm"), num("wire_max_mm")
    n = int(round((hi - lo) / step)) + 1
    return CustomLimits(
        index_min=num("index_min"),
        index_max=num("index_max"),
        stress_a_MPa=num("initial_stress_MPa_a"),
        stress_b=num("initial_stress_MPa_b"),
        stress_spread_MPa=num("initial_stress_MPa_spread"),
        wire_m=tuple(round(1e-3 * (lo + i * step), 9) for i in range(n)),
        min_body_coils=int(prov["min_body_coils"].value),
        loop_turns=num("loop_turns"),
        density_kg_per_m3=num("density_kg_per_m3"),
        provenance=prov,
    )


def initial_tension_range_N(wire_m: float, mean_coil_m: float, limits: CustomLimits) -> tuple[float, float]:
    """The usual initial tension for the index C = D/d, (low, high) [N]: the preferred
    uncorrected initial stress tau_i (Shigley eq. 10-20) times pi d^3 / (8 D)."""
    c = mean_coil_m / wire_m
    mid = limits.stress_a_MPa / math.exp(limits.stress_b * c)
    half = limits.stress_spread_MPa * (4.0 - (c - 3.0) / 6.5)
    to_force = 1e6 * math.pi * wire_m**3 / (8.0 * mean_coil_m)
    return max(0.0, (mid - half) * to_force), (mid + half) * to_force


def spring_mass_kg(wire_m: float, mean_coil_m: float, body_coils: float) -> float:
    """Wire mass of a close-wound spring with two full loops [kg]: density x wire cross-section x
    pi D (body coils + loop turns), with the density and loop turns of :func:`load_custom_limits`."""
    lim = load_custom_limits()
    length = math.pi * mean_coil_m * (body_coils + lim.loop_turns)
    return lim.density_kg_per_m3 * math.pi * wire_m**2 / 4.0 * length


def design_custom_spring(
    rate_N_per_m: float,
    max_initial_tension_N: float,
    stretch_m: float,
    max_outside_diameter_m: float,
    max_installed_length_m: float = math.inf,
    material: str = "music_wire",
    name: str = "custom",
) -> Spring | None:
    """A made-to-order extension spring of the given rate, or None when none fits.

    Searches wire diameter d (:class:`CustomLimits` steps) and spring index C = D/d (4-12 in
    steps of 0.1) for body coils N_b >= the minimum whose rate G d^4 / (8 D^3 (N_b + 0.4)) is
    nearest the target, among designs whose outside diameter fits, whose usual initial tension
    (:func:`initial_tension_range_N`) can be at most ``max_initial_tension_N`` (the coils must
    open before the installed pretension), whose installed length (free length plus the stretch
    from the initial tension to ``max_initial_tension_N``, the pretension it carries at the
    straight neck) is at most ``max_installed_length_m`` (the span between its anchors), and whose
    Wahl-corrected shear stress at the peak force (``max_initial_tension_N`` plus the design's own
    rate times ``stretch_m``, the stretch from the straight neck to the joint's stop [m]) stays
    below the wire's allowable share of its tensile strength. Ties go to the lighter spring. The
    initial tension is the middle of the usual range, or the installed pretension where that is
    lower.

    Free length of a full-loop extension spring: L0 = 2 (D - d) + (N_b + 1) d (loop inside
    diameters plus the close-wound body); the maximum extended length is L0 plus the stretch to
    the stress-limited load.
    """
    wires, tol = load_wire()
    wire = wires[material]
    if wire.tensile_A_MPa_mm_m is None or wire.tensile_m is None:
        raise SpecError(
            data_path("wire.toml"), f"{material}.tensile_A_MPa_mm_m", None, "needed to design a spring"
        )
    lim = load_custom_limits()
    extra = float(tol["active_coils_extra"].value)
    best: tuple[tuple[float, float, float], Spring] | None = None
    n_c = int(round((lim.index_max - lim.index_min) / 0.1)) + 1
    for d in lim.wire_m:
        s_ut = music_wire_tensile_strength_Pa(d, wire.tensile_A_MPa_mm_m, wire.tensile_m)
        allowable = wire.allowable_torsion_share * s_ut
        for i in range(n_c):
            c = lim.index_min + 0.1 * i
            mean = c * d
            if mean + d > max_outside_diameter_m + 1e-12:
                break
            load = stress_limited_load_N(allowable, mean, d)
            it_lo, it_hi = initial_tension_range_N(d, mean, lim)
            if it_lo > max_initial_tension_N:
                continue
            active = wire.shear_modulus_Pa * d**4 / (8.0 * mean**3 * rate_N_per_m)
            body = max(float(lim.min_body_coils), float(round(active - extra)))
            rate = spring_rate_N_per_m(wire.shear_modulus_Pa, d, mean, body + extra)
            if max_initial_tension_N + rate * stretch_m > load:
                continue
            mass = spring_mass_kg(d, mean, body)
            key = (round(abs(math.log(rate / rate_N_per_m)), 4), mass, -c)
            if best is not None and key >= best[0]:
                continue
            it = min(0.5 * (it_lo + it_hi), max_initial_tension_N)
            free = 2.0 * (mean - d) + (body + 1.0) * d
            if free + (max_initial_tension_N - it) / rate > max_installed_length_m + 1e-12:
                continue
            spring = Spring(
                part=name,
                source="custom",
                material=material,
                outside_diameter_m=mean + d,
                wire_m=d,
                initial_tension_N=it,
                rate_N_per_m=rate,
                rate_status="computed",
                max_load_N=load,
                max_load_status="computed",
                free_length_m=free,
                max_extended_length_m=free + max(0.0, load - it) / rate,
                maker="made to order",
                custom=True,
                body_coils=body,
                mass_kg=mass,
            )
            best = (key, spring)
    return None if best is None else best[1]
