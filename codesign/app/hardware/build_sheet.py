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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from codesign.app.staging import staged
from codesign.design.spec import JOINT_NAMES, morphology_from_dict
from codesign.parts.electronics import load_fixed_parts
from codesign.parts.kind import SHEET_STAGES, KindSheet, SheetTable, cell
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
from codesign.robot.protocol import (
    COMMISSIONING,
    RECORD,
    protocol_duration_s,
    protocol_rows,
    step_postures_deg,
)
from codesign.serialize import dump_toml

__all__ = ["map_and_write"]

#: What the sheet's bands come from: the samples, or their bands drawn in bounded memory.
Bands = MonteCarlo | MonteCarloBands
FILES = ("build_sheet.csv", "build_sheet.md", "build_sheet.html", "as_built.toml")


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


def _kind_sheets(build: Build, rows: Sequence[Mapping[str, Any]] | None = None) -> list[KindSheet]:
    """What every kind gives the sheet (:meth:`PartKind.sheet`), in the registry's order;
    ``rows`` default: the joint rows without bands."""
    rows = joint_rows(build) if rows is None else rows
    return [kind.sheet(build, rows) for kind in KINDS.values()]


def bill_of_materials(build: Build, sheets: Sequence[KindSheet] | None = None) -> dict[str, Any]:
    """Every kind's entries of the bill of materials, in the registry's order: pads per mould
    size and silicone mass per material [g] (in the pads, and to mix with the stated waste
    allowance), the brakes, the springs per part with their full specification."""
    sheets = _kind_sheets(build) if sheets is None else sheets
    return {k: v for sheet in sheets for k, v in sheet.bill_of_materials.items()}


def parts_list(build: Build, sheets: Sequence[KindSheet] | None = None) -> list[dict[str, Any]]:
    """Every part to order or make, one row per part: kind, part (number, or ``custom ...``
    with its specification), maker, quantity, the dimensions that matter for fitting it, the
    mass of one [g] and the source of its values; each kind's parts in the registry's order,
    then the fixed parts of every build (``data/electronics.toml``)."""
    sheets = _kind_sheets(build) if sheets is None else sheets
    rows: list[dict[str, Any]] = [dict(r) for sheet in sheets for r in sheet.parts]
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
    return rows


#: The mass table's header of each mass that is not a kind's own (a kind's: its mass name).
_MASS_HEADERS = {"electronics": "encoder + magnet"}


def mass_table(build: Build) -> list[dict[str, Any]]:
    """Per joint: the target model's vertebra [g], the vertebra's own structure and each kind of
    part on it [g] (:attr:`PartMasses.columns`), and the as-built total (structure + parts,
    which replaces the model's)."""
    pm = part_masses(build)
    g = build.morphology.geometry
    rows = []
    for k, j in enumerate(build.joints):
        row: dict[str, Any] = {
            "joint": j.joint,
            "model_vertebra_g": round(1e3 * g.link_mass_kg[k], 4),
            "structure_g": round(1e3 * float(pm.structure_kg[k]), 4),
        }
        row.update({f"{name}_g": round(1e3 * float(kg[k]), 4) for name, kg in pm.columns.items()})
        row["as_built_vertebra_g"] = round(1e3 * float(pm.vertebra_kg[k]), 4)
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- documents

#: A section of the Markdown and HTML sheets: title, column headers (units in them), cells.
Section = tuple[str, list[str], list[list[str]]]

#: The joints table's columns before and after the kinds' own (:attr:`KindSheet.joint_columns`).
_SUMMARY_COLUMNS = (
    ("joint", "joint"),
    ("target_stiffness", "S target"),
    ("predicted_stiffness", "S built"),
    ("stiffness_error", "S err %"),
    ("stiffness_band", "S 5-95 %"),
    ("target_damping", "D target"),
    ("predicted_damping", "D built"),
    ("damping_error", "D err %"),
    ("damping_band", "D 5-95 %"),
)


def _joints_section(rows: Sequence[Mapping[str, Any]], sheets: Sequence[KindSheet]) -> Section:
    """The joints table: each joint's S and D (target, built, error, band), every kind's
    columns in the registry's order, then the flags."""
    header = (
        [h for _, h in _SUMMARY_COLUMNS] + [h for sheet in sheets for h in sheet.joint_columns[0]] + ["flags"]
    )
    body = []
    for k, r in enumerate(rows):
        d = dict(r)
        for q in ("stiffness", "damping"):
            d[f"{q}_band"] = f"{r[f'{q}_p5']:.3g}-{r[f'{q}_p95']:.3g}" if f"{q}_p5" in r else ""
        own = [v for sheet in sheets for v in sheet.joint_columns[k].values()]
        body.append(
            [cell(d[key]) for key, _ in _SUMMARY_COLUMNS] + [cell(v) for v in own] + [cell(r["flags"])]
        )
    return "Joints", header, body


def _table(t: SheetTable) -> Section:
    return t.title, list(t.columns), [[cell(v) for v in row] for row in t.rows]


def _mass_section(build: Build) -> Section:
    names = list(part_masses(build).columns)
    return (
        "Masses: the model's vertebra, and the structure and parts of the one built",
        ["joint", "model [g]", "structure [g]", *(f"{_MASS_HEADERS.get(n, n)} [g]" for n in names),
         "as built [g]"],
        [
            [r["joint"], cell(r["model_vertebra_g"]), cell(r["structure_g"]),
             *(cell(r[f"{n}_g"]) for n in names), cell(r["as_built_vertebra_g"])]
            for r in mass_table(build)
        ],
    )  # fmt: skip


def _sections(build: Build, rows: Sequence[Mapping[str, Any]], sheets: Sequence[KindSheet]) -> list[Section]:
    """The joints table, the parts to order or make, every kind's own tables (those to make,
    then those to set, each in the registry's order: :data:`SHEET_STAGES`), the masses."""
    parts = [
        [r["kind"], r["part"], r["maker"], r["quantity"], r["dimensions"], r["mass_g"], r["source"]]
        for r in parts_list(build, sheets)
    ]
    out = [
        _joints_section(rows, sheets),
        ("Parts to order or make",
         ["kind", "part", "maker", "quantity", "fitting dimensions", "mass each [g]", "source"],
         [[cell(v) for v in r] for r in parts]),
    ]  # fmt: skip
    out += [_table(t) for stage in SHEET_STAGES for sheet in sheets for t in sheet.tables if t.stage == stage]
    out.append(_mass_section(build))
    return out


def _notes(build: Build, mc: Bands | None, sheets: Sequence[KindSheet]) -> list[str]:
    notes = [
        f"Design: {build.morphology.name} ({build.morphology.source}); pecking period "
        f"{build.morphology.input.period_s:g} s (w = {build.motion.omega_rad_per_s:.4g} rad/s); "
        f"joint motion {build.motion.how}.",
        "Units: S [Nm/rad], D [Nms/rad], brake torque [Nm], ligament rates [N/m]; errors in % of the target.",
        "Material per region: " + ", ".join(f"{r}: {m}" for r, m in build.region_material.items()) + ".",
        f"Tolerance {build.tolerance_pct:g} %; joints outside it: {', '.join(build.unreachable) or 'none'}.",
        *(n for sheet in sheets for n in sheet.notes),
        "Masses: each vertebra in as_built.toml (geometry.link_mass_kg) is its structure plus its joint's "
        "parts, the head its structure plus the beak's force sensor (they replace the model's masses); "
        + "; ".join(f"{k}: {v}" for k, v in part_masses(build).sources.items())
        + ".",
    ]  # fmt: skip
    if mc is not None:
        notes.append(
            f"Bands: Monte Carlo over the material spread and part tolerances, {mc.n} samples, "
            f"seed {mc.seed}."
        )
    return notes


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


def _markdown(build: Build, notes: Sequence[str], sections: Sequence[Section]) -> str:
    out = [f"# Build sheet: {build.morphology.name}", ""]
    out += [f"- {n}" for n in notes]
    for title, header, body in sections:
        out += ["", f"## {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(c.replace("|", "/") for c in r) + " |" for r in body]
    return "\n".join(out) + "\n"


def _html(build: Build, notes: Sequence[str], sections: Sequence[Section]) -> str:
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
        *[f"<li>{e(n)}</li>" for n in notes],
        "</ul>",
    ]
    for title, header, body in sections:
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
    sheets = _kind_sheets(build, rows)
    notes, sections = _notes(build, mc, sheets), [*_sections(build, rows, sheets), *_protocol_sections(build)]
    texts = {
        "build_sheet.csv": _csv(rows),
        "build_sheet.md": _markdown(build, notes, sections),
        "build_sheet.html": _html(build, notes, sections),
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
    """A JSON-ready summary: region materials, unreachable joints, the rows, the bill of
    materials, the parts, the masses, then every kind's own entries (:attr:`KindSheet.summary`:
    the casting plan, the pads' strain, the brake and its settings)."""
    rows = joint_rows(build, mc)
    sheets = _kind_sheets(build, rows)
    out = {
        "design": build.morphology.name,
        "region_material": dict(build.region_material),
        "tolerance_pct": build.tolerance_pct,
        "unreachable": build.unreachable,
        "max_error_pct": round(build.max_error_pct, 3),
        "motion": build.motion.how,
        "joints": [
            {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in r.items()}
            for r in rows
        ],
        "bill_of_materials": bill_of_materials(build, sheets),
        "parts": parts_list(build, sheets),
        "masses": mass_table(build),
    }
    for sheet in sheets:
        out.update(sheet.summary)
    return out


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
