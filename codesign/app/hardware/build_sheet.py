"""Build sheets: the per-joint table, bill of materials, casting plan, springs and brake settings
of a mapped design, as CSV, Markdown and self-contained HTML, plus ``as_built.toml``.

:func:`write_build_sheet` validates everything (the as-built spec is dumped, read back with
:mod:`tomllib` and loaded with :func:`codesign.design.spec.morphology_from_dict`) before it writes a
file, and writes through a staging folder (:func:`codesign.app.staging.staged`) whose files are
moved into ``out`` at the end: on error, Ctrl-C or ``kill -9`` nothing is half-written.
"""

from __future__ import annotations

import csv
import html
import io
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from codesign.app.staging import staged
from codesign.design.spec import JOINT_NAMES, morphology_from_dict
from codesign.parts.electronics import load_fixed_parts
from codesign.parts.kinds import KINDS
from codesign.parts.mapping import (
    BANDED,
    Build,
    MonteCarlo,
    MonteCarloBands,
    as_built_dict,
    as_built_morphology,
    part_masses,
)
from codesign.parts.materials import load_materials
from codesign.parts.pads import load_pad_catalog
from codesign.parts.springs import Spring, load_custom_limits, load_wire
from codesign.robot.protocol import (
    COMMISSIONING,
    RECORD,
    protocol_duration_s,
    protocol_rows,
    step_postures_deg,
)
from codesign.serialize import dump_toml

__all__ = [
    "joint_rows", "bill_of_materials", "casting_plan", "parts_list", "mass_table", "brake_settings",
    "strain_table", "csv_columns", "dump_toml", "write_build_sheet", "FILES",
]  # fmt: skip

#: What the sheet's bands come from: the samples, or their bands drawn in bounded memory.
Bands = MonteCarlo | MonteCarloBands
FILES = ("build_sheet.csv", "build_sheet.md", "build_sheet.html", "as_built.toml")
SILICONE_DENSITY_KG_PER_M3_PER_SG = 1000.0


def joint_rows(build: Build, mc: Bands | None = None) -> list[dict[str, Any]]:
    """One row per joint (cranial first): the parts, target vs predicted S [Nm/rad], D
    [Nms/rad] and ligament rate [N/m], per cent errors and, with ``mc``, the median and 5-95 %
    band of the predicted values."""
    rows = []
    bands = {q: mc.band(q) for q in BANDED} if mc is not None else {}
    for k, j in enumerate(build.joints):
        row = j.row()
        for q, name in (("stiffness", "stiffness"), ("damping", "damping"), ("ligament_N_per_m", "ligament")):
            if q in bands:
                med, lo, hi = bands[q][:, k]
                row[f"{name}_median"], row[f"{name}_p5"], row[f"{name}_p95"] = (
                    round(float(x), 6) for x in (med, lo, hi)
                )
        rows.append(row)
    return rows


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


def _active_extra() -> float:
    _, tol = load_wire()
    return float(tol["active_coils_extra"].value)


def _spring_source(s: Spring, build: Build) -> str:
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


def bill_of_materials(build: Build) -> dict[str, Any]:
    """Pads per mould size, silicone mass per material [g] (in the pads, and to mix with the
    stated waste allowance), springs per part with their full specification, brakes."""
    cat = load_pad_catalog()
    lib = load_materials()
    pads: dict[tuple[str, float, float], int] = {}
    mass: dict[str, float | None] = {}
    for j in build.joints:
        if not math.isfinite(j.pad_diameter_m):
            continue
        key = (j.material, round(1e3 * j.pad_diameter_m, 3), round(1e3 * j.pad_thickness_m, 3))
        pads[key] = pads.get(key, 0) + cat.pads_per_joint
        sg = lib[j.material].get("specific_gravity")
        vol = cat.pads_per_joint * math.pi * j.pad_diameter_m**2 / 4 * j.pad_thickness_m
        grams = None if sg is None else 1e3 * vol * float(sg) * SILICONE_DENSITY_KG_PER_M3_PER_SG
        prev = mass.get(j.material, 0.0)
        mass[j.material] = None if grams is None or prev is None else prev + grams
    springs: dict[str, dict[str, Any]] = {}
    for j in build.joints:
        if j.ligament and j.spring is not None:
            s = j.spring
            row = springs.setdefault(
                j.spring_part,
                {
                    "part": j.spring_part,
                    "maker": s.maker or ("made to order" if s.custom else s.source),
                    "custom": s.custom,
                    "quantity": 0,
                    "joints": [],
                    **_spring_spec(s),
                    "source": _spring_source(s, build),
                },
            )
            row["quantity"] += j.spring_count
            row["joints"].append(j.joint)
    n_brakes = sum(1 for j in build.joints if j.brake_torque_Nm > 0)
    waste = cat.provenance["waste_factor"] if "waste_factor" in cat.provenance else None
    return {
        "pads": [
            {"material": lib[m].name, "diameter_mm": d, "thickness_mm": t, "quantity": q}
            for (m, d, t), q in sorted(pads.items())
        ],
        # None where the material's specific gravity is not in the library.
        "silicone_g": {lib[m].name: None if g is None else round(g, 3) for m, g in mass.items()},
        "silicone_to_mix_g": {
            lib[m].name: None if g is None else round(g * cat.waste_factor, 3) for m, g in mass.items()
        },
        "waste_factor": cat.waste_factor,
        "waste_factor_source": "" if waste is None else f"{waste.status}: {waste.note or waste.source}",
        "springs": [springs[p] for p in sorted(springs)],
        "brakes": {
            "model": build.brake.name,
            "maker": build.brake.maker,
            "part_number": build.brake.part_number,
            "quantity": n_brakes,
        },
    }


_CASTING_FIELDS = ("mix_ratio", "pot_life_min", "cure_time_h", "demould_time_h")


def casting_plan(build: Build) -> list[dict[str, Any]]:
    """Per material used: mix ratio, pot life [min], cure time [h], demould time [h], each with
    its status and source, in pouring order (the shortest pot life first)."""
    lib = load_materials()
    out = []
    for key in sorted({j.material for j in build.joints}):
        m = lib[key]
        row: dict[str, Any] = {
            "material": m.name,
            "joints": [j.joint for j in build.joints if j.material == key],
        }
        for field in ("mix_ratio", "pot_life_min", "cure_time_h", "demould_time_h", "specific_gravity"):
            entry = m.datasheet.get(field)
            row[field] = "NOT SOURCED: read the technical bulletin" if entry is None else entry.value
            row[f"{field}_status"] = "missing" if entry is None else entry.status
            row[f"{field}_source"] = "" if entry is None else entry.source
        out.append(row)
    out.sort(key=lambda r: r["pot_life_min"] if isinstance(r["pot_life_min"], float) else math.inf)
    return out


def parts_list(build: Build) -> list[dict[str, Any]]:
    """Every part to order or make, one row per part: kind, part (number, or ``custom ...``
    with its specification), maker, quantity, the dimensions that matter for fitting it, the
    mass of one [g] and the source of its values."""
    bom = bill_of_materials(build)
    rows: list[dict[str, Any]] = []
    b = build.brake
    if bom["brakes"]["quantity"]:
        rows.append(
            {
                "kind": "brake",
                "part": b.part_number or b.name,
                "maker": b.maker,
                "quantity": bom["brakes"]["quantity"],
                "dimensions": "on the joint axle; " + (b.setting or "set by its knob"),
                "mass_g": round(1e3 * b.mass_kg, 3),
                "source": "; ".join(
                    f"{k}: {v.status} ({v.source})" for k, v in b.provenance.items() if k != "used_on_robot"
                ),
            }
        )
    for p in load_fixed_parts():
        n = p.quantity * (len(build.joints) if p.per == "joint" else 1)
        rows.append(
            {
                "kind": "sensor" if p.per == "head" else "joint electronics",
                "part": p.part_number,
                "maker": p.maker,
                "quantity": n,
                "dimensions": p.dimensions,
                "mass_g": round(1e3 * p.mass_kg, 3),
                "source": f"mass: {p.mass.status} ({p.mass.source})",
            }
        )
    for s in bom["springs"]:
        spec = (
            f"wire {_fmt(s['wire_diameter_mm'])} mm {s['material']}, OD {_fmt(s['outside_diameter_mm'])} mm "
            f"(mean {_fmt(s['mean_coil_diameter_mm'])} mm, index {_fmt(s['spring_index'])}), "
            f"{_fmt(s['body_coils'])} body coils ({_fmt(s['active_coils'])} active), free length "
            f"{_fmt(s['free_length_mm'])} mm, max extended {_fmt(s['max_extended_length_mm'])} mm, initial "
            f"tension {_fmt(s['initial_tension_N'])} N, rate {_fmt(s['rate_N_per_mm'])} N/mm, max load "
            f"{_fmt(s['max_load_N'])} N, full loops"
        )
        rows.append(
            {
                "kind": "spring (custom)" if s["custom"] else "spring",
                "part": s["part"] + (" (made to order)" if s["custom"] else ""),
                "maker": s["maker"],
                "quantity": s["quantity"],
                "dimensions": spec + f"; on {', '.join(s['joints'])}",
                "mass_g": s["mass_g"],
                "source": s["source"],
            }
        )
    for p in bom["pads"]:
        rows.append(
            {
                "kind": "pad (cast)",
                "part": f"silicone disc {_fmt(p['diameter_mm'])} x {_fmt(p['thickness_mm'])} mm",
                "maker": f"cast here in {p['material']}",
                "quantity": p["quantity"],
                "dimensions": f"diameter {_fmt(p['diameter_mm'])} mm, thickness {_fmt(p['thickness_mm'])} mm",
                "mass_g": None,
                "source": "mould sizes: pads.toml (project choice); material: materials.toml",
            }
        )
    return rows


def mass_table(build: Build) -> list[dict[str, Any]]:
    """Per joint: the target model's vertebra [g], the vertebra's own structure and each kind of
    part on it [g], and the as-built total (structure + parts, which replaces the model's)."""
    pm = part_masses(build)
    g = build.morphology.geometry
    rows = []
    for k, j in enumerate(build.joints):
        rows.append(
            {
                "joint": j.joint,
                "model_vertebra_g": round(1e3 * g.link_mass_kg[k], 4),
                "structure_g": round(1e3 * float(pm.structure_kg[k]), 4),
                "brake_g": round(1e3 * float(pm.brake_kg[k]), 4),
                "electronics_g": round(1e3 * float(pm.electronics_kg[k]), 4),
                "pads_g": round(1e3 * float(pm.pads_kg[k]), 4),
                "springs_g": round(1e3 * float(pm.springs_kg[k]), 4),
                "as_built_vertebra_g": round(1e3 * float(pm.vertebra_kg[k]), 4),
            }
        )
    return rows


def strain_table(build: Build) -> list[dict[str, Any]]:
    """Per joint: the pads' r / t [1], the peak angle [rad] and pad strain [%] at the motion the
    pads were chosen at (the target's) and at the as-built neck's motion (None: not checked),
    and the catalogue's limit [%]."""
    limit = 100.0 * load_pad_catalog().max_strain
    return [
        {
            "joint": j.joint,
            "offset_over_thickness": j.pad_offset_m / j.pad_thickness_m,
            "peak_angle_rad": j.peak_angle_rad,
            "pad_strain_pct": 100.0 * j.pad_strain,
            "as_built_peak_angle_rad": _finite(j.as_built_peak_angle_rad),
            "as_built_pad_strain_pct": _finite(100.0 * j.as_built_pad_strain),
            "limit_pct": limit,
        }
        for j in build.joints
    ]


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def brake_settings(build: Build) -> list[dict[str, Any]]:
    """Per joint: the brake torque [Nm] and how to set it in the brake's own terms."""
    b = build.brake
    return [
        {
            "joint": j.joint,
            "torque_Nm": j.brake_torque_Nm,
            "setting": "brake off (released)"
            if j.brake_torque_Nm <= 0
            else f"{_fmt(j.brake_torque_Nm)} Nm: {b.setting or 'set by its knob'}",
            "amplitude_rad": j.amplitude_rad,
            "harmonic_amplitude_rad": float(build.motion.harmonic_amplitude_rad[k]),
        }
        for k, j in enumerate(build.joints)
    ]


# --------------------------------------------------------------------------- TOML


# --------------------------------------------------------------------------- documents


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "n/a"
        return f"{v + 0.0:.4g}"  # + 0.0: a rounded -0.0 reads as 0
    return str(v)


_TABLE_COLUMNS = (
    ("joint", "joint"),
    ("material", "material"),
    ("pad_diameter_mm", "pad D [mm]"),
    ("pad_thickness_mm", "pad t [mm]"),
    ("pad_offset_mm", "pad r [mm]"),
    ("target_stiffness", "S target"),
    ("predicted_stiffness", "S built"),
    ("stiffness_error", "S err %"),
    ("stiffness_band", "S 5-95 %"),
    ("target_damping", "D target"),
    ("predicted_damping", "D built"),
    ("damping_error", "D err %"),
    ("damping_band", "D 5-95 %"),
    ("brake_torque_Nm", "brake [Nm]"),
    ("spring", "spring"),
    ("ligament_error", "lig err %"),
    ("pad_strain_pct", "strain %"),
    ("as_built_pad_strain_pct", "strain as built %"),
    ("flags", "flags"),
)


def _display_rows(rows: list[dict[str, Any]]) -> list[list[str]]:
    out = []
    for r in rows:
        d = dict(r)
        for q in ("diameter", "thickness", "offset"):
            d[f"pad_{q}_mm"] = 1e3 * r[f"pad_{q}_m"] if math.isfinite(r[f"pad_{q}_m"]) else math.nan
        for q in ("stiffness", "damping"):
            d[f"{q}_band"] = f"{r[f'{q}_p5']:.3g}-{r[f'{q}_p95']:.3g}" if f"{q}_p5" in r else ""
        d["spring"] = f"{r['spring_count']} x {r['spring_part']}" if r["ligament"] else "-"
        for q in ("pad_strain", "as_built_pad_strain"):
            x = r[q]
            d[f"{q}_pct"] = 100.0 * x if x is not None and math.isfinite(x) else math.nan
        d["material"] = load_materials()[r["material"]].name
        if r["ligament"] and r.get("spring_custom"):
            d["spring"] += " (custom)"
        if not r["ligament"]:
            d["ligament_error"] = "-"
        out.append([_fmt(d[k]) for k, _ in _TABLE_COLUMNS])
    return out


def _sections(
    build: Build, rows: list[dict[str, Any]], mc: Bands | None
) -> list[tuple[str, list[str], list[list[str]]]]:
    bom = bill_of_materials(build)
    secs = [("Joints", [h for _, h in _TABLE_COLUMNS], _display_rows(rows))]
    secs.append(
        (
            "Parts to order or make",
            ["kind", "part", "maker", "quantity", "fitting dimensions", "mass each [g]", "source"],
            [
                [
                    r["kind"],
                    r["part"],
                    r["maker"],
                    str(r["quantity"]),
                    r["dimensions"],
                    _fmt(r["mass_g"]),
                    r["source"],
                ]
                for r in parts_list(build)
            ],
        )
    )
    secs.append(
        (
            "Bill of materials: pads",
            ["material", "diameter [mm]", "thickness [mm]", "quantity"],
            [
                [p["material"], _fmt(p["diameter_mm"]), _fmt(p["thickness_mm"]), str(p["quantity"])]
                for p in bom["pads"]
            ],
        )
    )
    secs.append(
        (
            f"Bill of materials: silicone (to mix = in the pads x {_fmt(bom['waste_factor'])}, "
            f"waste allowance, {bom['waste_factor_source']})",
            ["material", "in the pads [g]", "to mix [g]"],
            [[m, _fmt(g), _fmt(bom["silicone_to_mix_g"][m])] for m, g in bom["silicone_g"].items()],
        )
    )
    secs.append(
        (
            "Casting plan (shortest pot life first)",
            [
                "material",
                "joints",
                "mix ratio",
                "pot life [min]",
                "cure time [h]",
                "demould time [h]",
                "sources",
            ],
            [
                [
                    c["material"],
                    ", ".join(c["joints"]),
                    f"{c['mix_ratio']} ({c['mix_ratio_status']})",
                    f"{_fmt(c['pot_life_min'])} ({c['pot_life_min_status']})",
                    f"{_fmt(c['cure_time_h'])} ({c['cure_time_h_status']})",
                    f"{_fmt(c['demould_time_h'])} ({c['demould_time_h_status']})",
                    "; ".join(sorted({c[f"{f}_source"] for f in _CASTING_FIELDS if c[f"{f}_source"]})),
                ]
                for c in casting_plan(build)
            ],
        )
    )
    secs.append(
        (
            "Springs",
            [
                "part",
                "maker",
                "quantity",
                "joints",
                "wire [mm]",
                "OD [mm]",
                "body coils",
                "free length [mm]",
                "initial tension [N]",
                "rate [N/mm]",
                "max load [N]",
            ],
            [
                [
                    s["part"],
                    s["maker"],
                    str(s["quantity"]),
                    ", ".join(s["joints"]),
                    _fmt(s["wire_diameter_mm"]),
                    _fmt(s["outside_diameter_mm"]),
                    _fmt(s["body_coils"]),
                    _fmt(s["free_length_mm"]),
                    _fmt(s["initial_tension_N"]),
                    _fmt(s["rate_N_per_mm"]),
                    _fmt(s["max_load_N"]),
                ]
                for s in bom["springs"]
            ],
        )
    )
    secs.append(
        (
            "Pad strain (r theta_peak / t) at the target's motion and as built",
            [
                "joint",
                "r / t",
                "peak, target [rad]",
                "strain, target [%]",
                "peak, as built [rad]",
                "strain, as built [%]",
                "limit [%]",
            ],
            [
                [
                    r["joint"],
                    _fmt(r["offset_over_thickness"]),
                    _fmt(r["peak_angle_rad"]),
                    _fmt(r["pad_strain_pct"]),
                    _fmt(r["as_built_peak_angle_rad"]),
                    _fmt(r["as_built_pad_strain_pct"]),
                    _fmt(r["limit_pct"]),
                ]
                for r in strain_table(build)
            ],
        )
    )
    secs.append(
        (
            "Brake settings",
            [
                "joint",
                "torque [Nm]",
                "setting",
                "energy-equivalent amplitude [rad]",
                "harmonic amplitude [rad]",
            ],
            [
                [
                    r["joint"],
                    _fmt(r["torque_Nm"]),
                    r["setting"],
                    _fmt(r["amplitude_rad"]),
                    _fmt(r["harmonic_amplitude_rad"]),
                ]
                for r in brake_settings(build)
            ],
        )
    )
    secs.append(
        (
            "Masses: the model's vertebra, and the structure and parts of the one built",
            [
                "joint",
                "model [g]",
                "structure [g]",
                "brake [g]",
                "encoder + magnet [g]",
                "pads [g]",
                "springs [g]",
                "as built [g]",
            ],
            [
                [
                    r["joint"],
                    _fmt(r["model_vertebra_g"]),
                    _fmt(r["structure_g"]),
                    _fmt(r["brake_g"]),
                    _fmt(r["electronics_g"]),
                    _fmt(r["pads_g"]),
                    _fmt(r["springs_g"]),
                    _fmt(r["as_built_vertebra_g"]),
                ]
                for r in mass_table(build)
            ],
        )
    )
    return secs


def _notes(build: Build, mc: Bands | None) -> list[str]:
    b = build.brake
    notes = [
        f"Design: {build.morphology.name} ({build.morphology.source}); pecking period "
        f"{build.morphology.input.period_s:g} s (w = {build.motion.omega_rad_per_s:.4g} rad/s); "
        f"joint motion {build.motion.how}.",
        "Units: S [Nm/rad], D [Nms/rad], brake torque [Nm], ligament rates [N/m]; errors in % of the target.",
        "Material per region: " + ", ".join(f"{r}: {m}" for r, m in build.region_material.items()) + ".",
        f"Tolerance {build.tolerance_pct:g} %; joints outside it: {', '.join(build.unreachable) or 'none'}.",
        f"Brake {b.name}: torque range {b.torque_min_Nm:g}-{b.torque_max_Nm:g} Nm"
        + (
            ""
            if b.verified
            else " -- UNSOURCED ASSUMPTION: the MK08's torque range, setting resolution and mass are not "
            "sourced; confirm them against Tsubakimoto's MK08 torque curve before setting the brakes"
        )
        + ".",
        "Masses: each vertebra in as_built.toml (geometry.link_mass_kg) is its structure plus its joint's "
        "parts, the head its structure plus the beak's force sensor (they replace the model's masses); "
        + "; ".join(f"{k}: {v}" for k, v in part_masses(build).sources.items())
        + ".",
        "Pad damping is the silicone's hysteresis as viscous damping at the pecking frequency; tan(delta) of "
        "Dragon Skin and of most other silicones is not published (assumed).",
        _strain_note(build),
    ]  # fmt: skip
    if mc is not None:
        notes.append(
            f"Bands: Monte Carlo over the material spread and part tolerances, {mc.n} samples, "
            f"seed {mc.seed}."
        )
    return notes


def _strain_note(build: Build) -> str:
    """What the two strain columns are, and which joints the as-built strain flags."""
    cat = load_pad_catalog()
    limit = cat.provenance["max_strain"]
    head = (
        f"Pad strain r theta_peak / t, limit {100 * cat.max_strain:g} % (pads.toml max_strain: {limit.note}; "
        f"{limit.status}): 'strain %' at the peak angles of the motion the pads were chosen at "
        f"({build.motion.how}); 'strain as built %' at the peak angles of the neck as built "
    )
    m = build.as_built_motion
    if m is None:
        return head + "-- not checked for this sheet."
    worst = max(j.as_built_pad_strain for j in build.joints)
    over = build.strained_as_built
    if m.how.startswith("given"):
        how = f"(not simulated: the motion given by hand stands for it, {m.how})"
    else:
        how = (
            "(as_built.toml: the brakes as Coulomb friction, the parts' masses, the pads' own stiffness; "
            f"{m.how}), a different neck from the target that can move more"
        )
    return (
        f"{head}{how}. Worst as built {100 * worst:.1f} %; past the limit as built (flagged, outside the "
        f"tolerance): {', '.join(over) or 'none'}. The pads are chosen at the first motion."
    )


def _protocol_sections(build: Build) -> list[tuple[str, list[str], list[list[str]]]]:
    """The commissioning test (:mod:`codesign.robot.protocol`) of the body as built: its steps
    and their set postures [deg], for ``codesign logs identify``."""
    morph = as_built_morphology(build)
    steps = [
        [r["step"], f"{r['amplitude_deg']:g}", f"{r['period_s']:g}", f"{r['drift_m']:g}",
         str(r["periods_per_run"]), str(r["plates"]), str(r["postures"]), str(r["runs"]),
         f"{r['duration_s']:g}", r["determines"]]
        for r in protocol_rows(morph)
    ]  # fmt: skip
    steps.append(
        ["total", "", "", "", "", "", "", str(sum(int(r[7]) for r in steps)),
         f"{protocol_duration_s(morph):g}",
         "every run from rest in its posture, logged from the release; record: " + RECORD]
    )  # fmt: skip
    postures = [
        [f"{step.name} {n}", *(f"{v:.1f}" for v in q)]
        for step in COMMISSIONING
        for n, q in enumerate(step_postures_deg(morph, step))
    ]
    return [
        (
            "Commissioning test (codesign logs identify LOGS... --design as_built.toml --out measured.toml)",
            ["step", "A [deg]", "T [s]", "Dr [m]", "periods a run", "plates", "postures", "runs",
             "logged [s]", "determines"],
            steps,
        ),
        ("Commissioning postures [deg] (hold still, release as the motor starts)",
         ["step, posture", *JOINT_NAMES], postures),
    ]  # fmt: skip


def _markdown(build: Build, rows: list[dict[str, Any]], mc: Bands | None) -> str:
    out = [f"# Build sheet: {build.morphology.name}", ""]
    out += [f"- {n}" for n in _notes(build, mc)]
    for title, header, body in [*_sections(build, rows, mc), *_protocol_sections(build)]:
        out += ["", f"## {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(c.replace("|", "/") for c in r) + " |" for r in body]
    return "\n".join(out) + "\n"


def _html(build: Build, rows: list[dict[str, Any]], mc: Bands | None) -> str:
    e = html.escape
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>Build sheet: {e(build.morphology.name)}</title><style>",
        "body{font-family:sans-serif;margin:2em;max-width:110em}"
        "table{border-collapse:collapse;margin:1em 0;max-width:100%}"
        "td,th{border:1px solid #bbb;padding:.2em .5em;font-size:90%;overflow-wrap:anywhere}"
        "th{background:#eee}"
        "tr.flag td{background:#fde}",
        "</style></head><body>",
        f"<h1>Build sheet: {e(build.morphology.name)}</h1><ul>",
        *[f"<li>{e(n)}</li>" for n in _notes(build, mc)],
        "</ul>",
    ]
    for title, header, body in [*_sections(build, rows, mc), *_protocol_sections(build)]:
        parts.append(
            f"<h2>{e(title)}</h2><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>"
        )
        for r in body:
            flagged = title == "Joints" and r[-1] not in ("", "n/a")
            parts.append(
                f"<tr{' class=flag' if flagged else ''}>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>"
            )
        parts.append("</table>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


#: The CSV's column names with their units: a joint row's key -> the column name (keys that
#: carry their unit already are kept).
_BAND_UNITS = (("stiffness", "Nm_per_rad"), ("damping", "Nms_per_rad"), ("ligament", "N_per_m"))
_CSV_NAMES = {
    "target_stiffness": "target_stiffness_Nm_per_rad",
    "predicted_stiffness": "predicted_stiffness_Nm_per_rad",
    "stiffness_error": "stiffness_error_pct",
    "target_damping": "target_damping_Nms_per_rad",
    "predicted_damping": "predicted_damping_Nms_per_rad",
    "damping_error": "damping_error_pct",
    **{f"{q}_{p}": f"{q}_{p}_{unit}" for q, unit in _BAND_UNITS for p in ("median", "p5", "p95")},
}  # fmt: skip


def csv_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The CSV header for joint rows: every column with its unit (:data:`_CSV_NAMES` and each
    kind's :attr:`PartKind.csv_names`, read as the registry is now)."""
    names = {**_CSV_NAMES, **{k: v for kind in KINDS.values() for k, v in kind.csv_names.items()}}
    return [names.get(k, k) for k in rows[0]]


def _csv_value(key: str, v: Any) -> Any:
    if key == "material":
        return load_materials()[v].name  # the name the Markdown and HTML use
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(round(v, 9) + 0.0)  # + 0.0: no -0
    return v


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(csv_columns(rows))
    for r in rows:
        writer.writerow([_csv_value(k, v) for k, v in r.items()])
    return buf.getvalue()


def as_built_toml(build: Build) -> str:
    """``as_built.toml``: validated by reading it back and loading it as a morphology."""
    raw = as_built_dict(build)
    text = (
        f"# What will be built from {build.morphology.name}: silicone pads (stiffness, hysteretic\n"
        "# damping at the pecking frequency), friction brakes as joint friction (joints.friction_Nm),\n"
        "# stock springs as ligaments.stiffness_N_per_m. Written by codesign build-sheet.\n" + dump_toml(raw)
    )
    morphology_from_dict(tomllib.loads(text), "as_built.toml")
    return text


def write_build_sheet(build: Build, out: str | Path, mc: Bands | None = None) -> list[Path]:
    """Write :data:`FILES` into ``out``; returns their paths. Everything is rendered and the
    as-built spec validated before the first file lands."""
    rows = joint_rows(build, mc)
    texts = {
        "build_sheet.csv": _csv(rows),
        "build_sheet.md": _markdown(build, rows, mc),
        "build_sheet.html": _html(build, rows, mc),
        "as_built.toml": as_built_toml(build),
    }
    return write_files(out, texts)


def write_files(out: str | Path, texts: Mapping[str, str | bytes]) -> list[Path]:
    """Write every file into a staging folder beside ``out``, then move them in."""
    out = Path(out)
    with staged(out) as tmp:
        for name, content in texts.items():
            p = tmp / name
            if isinstance(content, bytes):
                p.write_bytes(content)
            else:
                p.write_text(content, encoding="utf-8")
    return [out / name for name in texts]


def summary(build: Build, mc: Bands | None = None) -> dict[str, Any]:
    """A JSON-ready summary: region materials, unreachable joints, the rows, BOM and plan."""
    return {
        "design": build.morphology.name,
        "region_material": dict(build.region_material),
        "tolerance_pct": build.tolerance_pct,
        "unreachable": build.unreachable,
        "max_error_pct": round(build.max_error_pct, 3),
        "motion": build.motion.how,
        "brake": {"model": build.brake.name, "verified": build.brake.verified},
        "joints": [
            {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in r.items()}
            for r in joint_rows(build, mc)
        ],
        "bill_of_materials": bill_of_materials(build),
        "casting_plan": casting_plan(build),
        "parts": parts_list(build),
        "masses": mass_table(build),
        "brake_settings": brake_settings(build),
        "pad_strain": {
            "limit_pct": 100.0 * load_pad_catalog().max_strain,
            "worst_pct": round(100.0 * max(j.pad_strain for j in build.joints), 3),
            "as_built_motion": None if build.as_built_motion is None else build.as_built_motion.how,
            "worst_as_built_pct": _finite(round(100.0 * max(j.as_built_pad_strain for j in build.joints), 3)),
            "over_limit_as_built": build.strained_as_built,
            "joints": strain_table(build),
        },
    }


def map_and_write(
    morph: Any,
    out: str | Path,
    *,
    tolerance_pct: float,
    mould_policy: str = "shared",
    springs: tuple[str, ...] = (),
    amplitude_rad: float | None = None,
    mc_samples: int = 1000,
    seed: int = 0,
    materials: tuple[str, ...] | None = None,
    pads: tuple[str, ...] | None = None,
    build: Any = None,
) -> tuple[dict[str, Any], list[Path]]:
    """Map ``morph`` (:func:`codesign.parts.mapping.map_design`), check its pads' strain at the
    as-built neck's motion (:func:`codesign.parts.mapping.check_strain_as_built`: a short
    simulation of ``as_built.toml``; with ``amplitude_rad`` that amplitude stands for the
    as-built motion too, nothing is simulated), draw its Monte Carlo and write the build sheet
    into ``out``; returns the JSON summary and the written paths. A ``build`` given (the parts a
    trial in part space chose) is written as it is, unmapped, and checked the same way; ``pads``
    confines the mapping to those pad geometries (``map_design``'s ``pads``). The Monte Carlo's
    bands are drawn in bounded memory, whatever ``mc_samples``
    (:func:`codesign.parts.mapping.monte_carlo_bands`)."""
    from codesign.parts.mapping import check_strain_as_built, given_motion, map_design, monte_carlo_bands
    from codesign.parts.springs import load_springs

    as_built_motion = None
    if build is None:
        catalogue = load_springs(springs)  # validate the files before simulating
        motion = None if amplitude_rad is None else given_motion(morph, amplitude_rad)
        build = map_design(
            morph, motion, tolerance_pct=tolerance_pct, springs=catalogue, mould_policy=mould_policy,
            materials=materials, pads=pads,
        )  # fmt: skip
        as_built_motion = motion
    build = check_strain_as_built(build, as_built_motion)
    mc = monte_carlo_bands(build, mc_samples, seed)
    paths = write_build_sheet(build, out, mc)
    return summary(build, mc), paths
