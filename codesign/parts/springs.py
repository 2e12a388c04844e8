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
    "WireProperties",
    "load_wire",
    "load_springs",
    "spring_rate_N_per_m",
    "wahl_factor",
    "shear_stress_Pa",
    "music_wire_tensile_strength_Pa",
    "stress_limited_load_N",
    "ligament_length_m",
    "ligament_joint_stiffness_Nm_per_rad",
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
    """One stock extension spring. Rates in N/m, forces in N, lengths in m; ``rate_status`` and
    ``max_load_status`` say whether the catalogue lists the value or it was computed here."""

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

    @property
    def mean_coil_m(self) -> float:
        return self.outside_diameter_m - self.wire_m


_COLUMNS = (
    "part", "source", "material", "outside_diameter_mm", "wire_diameter_mm", "body_coils", "free_length_mm",
    "initial_tension_N", "rate_N_per_mm", "rate_status", "max_load_N", "max_load_status",
    "max_extended_length_mm",
)  # fmt: skip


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
    out: list[Spring] = []
    for i, row in enumerate(rows):
        field = f"row {i + 1}"
        missing = [c for c in _COLUMNS if c not in row]
        if missing:
            raise SpecError(where, f"{field}.columns", sorted(row), f"missing columns: {', '.join(missing)}")
        mat = row["material"]
        if mat not in wires:
            raise SpecError(where, f"{field}.material", mat, f"expected one of: {', '.join(wires)}")
        wire = wires[mat]
        od = 1e-3 * _required_num(where, f"{field}.outside_diameter_mm", row["outside_diameter_mm"])
        d = 1e-3 * _required_num(where, f"{field}.wire_diameter_mm", row["wire_diameter_mm"])
        if d >= od / 2:
            raise SpecError(
                where, f"{field}.wire_diameter_mm", row["wire_diameter_mm"], "expected less than half the OD"
            )
        mean = od - d
        rate_mm = _optional_num(where, f"{field}.rate_N_per_mm", row["rate_N_per_mm"])
        coils = _optional_num(where, f"{field}.body_coils", row["body_coils"])
        for key in ("rate_status", "max_load_status"):
            if row[key] not in ("listed", "computed"):
                raise SpecError(where, f"{field}.{key}", row[key], "expected listed or computed")
        if rate_mm is None:
            if coils is None:
                raise SpecError(
                    where, f"{field}.rate_N_per_mm", "", "give the rate or body_coils to compute it"
                )
            rate = spring_rate_N_per_m(wire.shear_modulus_Pa, d, mean, coils + extra)
            rate_status = "computed"
        else:
            rate, rate_status = 1e3 * rate_mm, row["rate_status"]
        load = _optional_num(where, f"{field}.max_load_N", row["max_load_N"])
        if load is None:
            if wire.tensile_A_MPa_mm_m is None or wire.tensile_m is None:
                raise SpecError(
                    where, f"{field}.max_load_N", "", f"give it: no tensile strength data for {mat}"
                )
            s_ut = music_wire_tensile_strength_Pa(d, wire.tensile_A_MPa_mm_m, wire.tensile_m)
            load, load_status = (
                stress_limited_load_N(wire.allowable_torsion_share * s_ut, mean, d),
                "computed",
            )
        else:
            load_status = row["max_load_status"]
        it = _required_num(where, f"{field}.initial_tension_N", row["initial_tension_N"])
        fl = _optional_num(where, f"{field}.free_length_mm", row["free_length_mm"])
        ml = _optional_num(where, f"{field}.max_extended_length_mm", row["max_extended_length_mm"])
        out.append(
            Spring(
                part=row["part"],
                source=row["source"],
                material=mat,
                outside_diameter_m=od,
                wire_m=d,
                initial_tension_N=it,
                rate_N_per_m=rate,
                rate_status=rate_status,
                max_load_N=load,
                max_load_status=load_status,
                free_length_m=None if fl is None else 1e-3 * fl,
                max_extended_length_m=None if ml is None else 1e-3 * ml,
            )  # fmt: skip
        )
    if not out:
        raise SpecError(where, "rows", 0, "expected at least one spring")
    return out


def load_springs(extra: Sequence[str | Path] = ()) -> list[Spring]:
    """The shipped catalogue plus any vendor CSV files in ``extra`` (same columns)."""
    springs = parse_springs(read_data_text("springs.csv"), data_path("springs.csv"))
    for path in extra:
        springs += parse_springs(read_user_file(path), str(path))
    return springs
