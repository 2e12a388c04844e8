"""The silicone pads of a joint (:class:`PadKind`): two discs cast per region, their stiffness
from the pad physics (:mod:`codesign.parts.pads`) at the silicone's nominal modulus
(:mod:`codesign.parts.materials`), their hysteretic damping at the pecking frequency; their part
of the build sheet (bill of materials, casting plan, strain table) and of a part-space study
(``silicone``, ``mould``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.exceptions import SpecError
from codesign.parts.kind import (
    AS_BUILT_FLAG,
    Contribution,
    KindSheet,
    MappingJob,
    PartChoice,
    Sampler,
    SheetTable,
    cell,
    choice_fields,
    joint_zeros,
)
from codesign.parts.materials import Material, load_materials, sample_moduli_Pa, sample_tan_delta, tan_delta
from codesign.parts.pads import (
    PadGeometry,
    fits_joint,
    hysteretic_damping_Nms_per_rad,
    joint_pad_stiffness_Nm_per_rad,
    load_pad_catalog,
    mould_grid,
    pad_strain,
)

if TYPE_CHECKING:
    from codesign.parts.mapping import Build

__all__ = ["PadKind", "PadPart", "mould_label", "parse_mould_label", "mould_labels"]

SILICONE_DENSITY_KG_PER_M3_PER_SG = 1000.0


class PadPart(NamedTuple):
    """A joint's pads given directly (a part-space trial's): the silicone (a key of the
    library) and the pad geometry [m]."""

    material: str
    diameter_m: float
    thickness_m: float
    offset_m: float


MOULD_POLICIES = ("shared", "region", "joint")
MAX_PARALLEL_SPRINGS = 4  # springs side by side on one lever arm (project choice)
_PAD_BREAKS = "the pad breaks the joint's envelope or strain limit at its peak angle"


def mould_label(diameter_m: float, thickness_m: float, offset_m: float) -> str:
    """The name of one pad geometry of the catalogue: ``d8_t4_r7`` is a disc 8 mm across and 4 mm
    thick, its centre 7 mm from the hinge axle (the mould makes the disc, the spacer places it)."""
    return f"d{1e3 * diameter_m:g}_t{1e3 * thickness_m:g}_r{1e3 * offset_m:g}"


def grid_labels(grid: PadGeometry) -> list[str]:
    """The :func:`mould_label` of every geometry of ``grid``, in its order."""
    return [
        mould_label(float(d), float(t), float(r))
        for d, t, r in zip(grid.diameter_m, grid.thickness_m, grid.offset_m, strict=True)
    ]


def _density(material: Material) -> float:
    """Silicone density [kg/m^3] from its specific gravity (NaN where the library has none)."""
    sg = material.get("specific_gravity")
    return math.nan if sg is None else SILICONE_DENSITY_KG_PER_M3_PER_SG * float(sg)


def parse_mould_label(label: str) -> tuple[float, float, float] | None:
    """(diameter, thickness, offset) [m] of a :func:`mould_label`, or None if it is not one."""
    parts = label.split("_") if isinstance(label, str) else []
    if len(parts) != 3 or [p[:1] for p in parts] != ["d", "t", "r"]:
        return None
    try:
        d, t, r = (1e-3 * float(p[1:]) for p in parts)
    except ValueError:
        return None
    return d, t, r


def mould_labels(morph: Morphology, joints: Sequence[str] = JOINT_NAMES) -> list[str]:
    """Every pad geometry of the catalogue (``data/pads.toml``) that fits the envelope of every
    joint named (end plate, axle clearance, thickness share of the link; the strain limit needs
    the joint's motion and is checked when the build is mapped with it, :func:`build_from_parts`),
    as :func:`mould_label` names, in the catalogue's order."""
    catalog = load_pad_catalog()
    grid = mould_grid(catalog)
    g = morph.geometry
    ok = np.ones(len(grid), dtype=bool)
    for j in joints:
        k = JOINT_NAMES.index(j)
        ok &= fits_joint(
            catalog,
            grid.diameter_m,
            grid.thickness_m,
            grid.offset_m,
            g.link_radius_m,
            g.link_length_m[k],
            0.0,
        )
    return [label for label, fit in zip(grid_labels(grid), ok, strict=True) if fit]


# --------------------------------------------------------------------------- silicone pads


class _PadTable:
    """Every (material, geometry) at every joint: predicted S, pad damping, the damping the
    later kinds make up, and the worst of the two per cent errors (M materials x G geometries
    x 17 joints; inf where the pad does not fit); ``rank`` (M,) the tie-break of each material."""

    def __init__(self, job: MappingJob, materials: Sequence[Material], pads: Sequence[str] | None) -> None:
        g, motion = job.morph.geometry, job.motion
        catalog = load_pad_catalog()
        grid = mould_grid(catalog)
        d, t, r = grid.diameter_m, grid.thickness_m, grid.offset_m
        if pads is not None:  # only the named geometries may be chosen
            named = np.isin(grid_labels(grid), list(pads))
            d, t, r = d[named], t[named], r[named]
        fits = np.array(
            [
                fits_joint(
                    catalog, d, t, r, g.link_radius_m, g.link_length_m[k], float(motion.peak_angle_rad[k])
                )
                for k in range(N_JOINTS)
            ]
        )  # (17, G)
        w = motion.omega_rad_per_s
        E = np.array([m.nominal_modulus_Pa for m in materials])[:, None]
        loss = np.array([tan_delta(m, motion.frequency_Hz) for m in materials])[:, None]
        k = np.asarray(joint_pad_stiffness_Nm_per_rad(E, d[None], t[None], r[None]))  # (M, G)
        c_pad = np.asarray(hysteretic_damping_Nms_per_rad(k, loss, w))
        damping = c_pad[..., None] + job.make_up("pad", job.damping - c_pad[..., None])
        err = (
            np.maximum(np.abs(k[..., None] / job.stiffness - 1.0), np.abs(damping / job.damping - 1.0))
            * 100.0
        )
        self.error = np.where(fits.T[None], err, np.inf)
        # Ties (several materials meet the targets) go to the material with a complete casting
        # record (mix ratio, pot life, cure time), then to the narrowest modulus band: the most
        # predictable as-built joint. Then the library's order.
        complete = [
            all(m.get(x) is not None for x in ("mix_ratio", "pot_life_min", "cure_time_h")) for m in materials
        ]
        band = [math.log(m.modulus_band_Pa[1] / m.modulus_band_Pa[0]) for m in materials]
        order = sorted(range(len(materials)), key=lambda i: (not complete[i], round(band[i], 3), i))
        self.rank = np.empty(len(materials), dtype=int)
        self.rank[order] = np.arange(len(materials))
        self.keys = tuple(m.key for m in materials)
        self.diameter_m, self.thickness_m, self.offset_m = d, t, r
        self.stiffness, self.pad_damping = k, c_pad


def _key(errors: np.ndarray, rank: int, tolerance_pct: float) -> tuple[Any, ...]:
    """Sort key of one choice: feasible first, then the material's rank, then the worst error."""
    worst = float(np.max(errors))
    return (
        not worst <= tolerance_pct,
        rank if worst <= tolerance_pct else 0,
        round(worst, 6),
        float(np.sum(errors)),
    )


def _best_geometry(tab: _PadTable, m: int, k: int) -> int:
    """The geometry nearest a joint's target for material m; ties to the thickest, smallest pad."""
    e = np.round(tab.error[m, :, k], 6)
    return int(np.lexsort((tab.diameter_m, -tab.thickness_m, e))[0])


def _region_choice(
    tab: _PadTable, idx: list[int], geo: np.ndarray | None, tolerance_pct: float
) -> tuple[tuple[Any, ...], int, np.ndarray]:
    """The best material (and, with ``geo`` None, each joint's nearest geometry) of one region."""
    best: tuple[tuple[Any, ...], int, np.ndarray] | None = None
    for m in range(tab.stiffness.shape[0]):
        gs = np.array([_best_geometry(tab, m, k) for k in idx]) if geo is None else geo
        key = _key(tab.error[m, gs, idx], int(tab.rank[m]), tolerance_pct)
        if best is None or key < best[0]:
            best = (key, m, gs)
    assert best is not None
    return best


def _choose_pads(
    morph: Morphology, tab: _PadTable, policy: str, tolerance_pct: float
) -> tuple[dict[str, int], np.ndarray]:
    """Material index per region and geometry index per joint (17,) under the mould policy:
    ``shared`` one pad geometry for the whole neck (the robot's spacers: the material sets the
    stiffness), ``region`` one per region, ``joint`` one per joint."""
    regions = {name: [JOINT_NAMES.index(j) for j in js] for name, js in morph.joints.regions.items()}
    n_geo = tab.stiffness.shape[1]
    geometry = np.zeros(N_JOINTS, dtype=int)
    material: dict[str, int] = {}
    if policy == "joint":
        for name, idx in regions.items():
            _, m, gs = _region_choice(tab, idx, None, tolerance_pct)
            material[name], geometry[idx] = m, gs
        return material, geometry
    if policy == "region":
        for name, idx in regions.items():
            best = min(
                (_region_choice(tab, idx, np.full(len(idx), g), tolerance_pct) for g in range(n_geo)),
                key=lambda c: c[0],
            )
            material[name], geometry[idx] = best[1], best[2]
        return material, geometry
    best_total: tuple[tuple[Any, ...], int, dict[str, int]] | None = None
    for g in range(n_geo):
        picks = {
            name: _region_choice(tab, idx, np.full(len(idx), g), tolerance_pct)
            for name, idx in regions.items()
        }
        keys = [c[0] for c in picks.values()]
        total = (
            any(k[0] for k in keys),
            max(k[1] for k in keys),
            max(k[2] for k in keys),
            sum(k[3] for k in keys),
        )
        if best_total is None or total < best_total[0]:
            best_total = (total, g, {name: c[1] for name, c in picks.items()})
    assert best_total is not None
    return best_total[2], np.full(N_JOINTS, best_total[1])


def check_pads(pads: Sequence[str]) -> None:
    """Refuse an empty list of pad geometries or a name that is not one of ``data/pads.toml``.

    Raises:
      SpecError: naming ``--pads``, the value and what is allowed.
    """
    known = set(grid_labels(mould_grid(load_pad_catalog())))
    if not pads:
        raise SpecError("--pads", "pads", list(pads), "expected at least one pad geometry, e.g. d4_t10_r6")
    for label in pads:
        if label not in known:
            raise SpecError(
                "--pads", "pads", label,
                f'expected a pad geometry of data/pads.toml "dD_tT_rR" in mm ({len(known)}), e.g. d4_t10_r6',
            )  # fmt: skip


class PadKind:
    """Silicone pads (``data/materials.toml``, ``data/pads.toml``): two discs a joint, cast per
    region; stiffness from the pad physics at the nominal modulus, hysteretic damping at the
    pecking frequency; Monte Carlo over each material's modulus and loss-factor bands."""

    name = "pad"
    mass_name = "pads"
    region_group: str | None = "silicone"
    parameters: Mapping[str, str] = {"silicone": "categorical", "mould": "categorical"}
    parameter_groups: Mapping[str, tuple[str, ...]] = {"silicone": ("silicone",), "mould": ("mould",)}
    csv_names: Mapping[str, str] = {
        "pad_damping": "pad_damping_Nms_per_rad",
        "pad_strain": "pad_strain_1",
        "as_built_pad_strain": "as_built_pad_strain_1",
    }

    def needed(self, morph: Morphology) -> bool:
        return True

    def check_options(self, options: Mapping[str, Any]) -> None:
        library = load_materials()
        for key in self._keys(options):
            if key not in library:
                raise SpecError("--materials", "materials", key, f"expected keys of: {', '.join(library)}")
        policy = options.get("mould_policy", "shared")
        if policy not in MOULD_POLICIES:
            raise SpecError("--moulds", "moulds", policy, f"expected one of: {', '.join(MOULD_POLICIES)}")
        if options.get("pads") is not None:
            check_pads(options["pads"])

    @staticmethod
    def _keys(options: Mapping[str, Any]) -> list[str]:
        materials = options.get("materials")
        library = load_materials()
        return [k for k, m in library.items() if m.castable] if materials is None else list(materials)

    def _choice(
        self, job: MappingJob, k: int, mat: Material, dtr: tuple[float, float, float],
        kc: tuple[float, float], fits: bool,
    ) -> PartChoice:  # fmt: skip
        dia, thick, off = dtr
        pad_mass = load_pad_catalog().pads_per_joint * math.pi * dia**2 / 4 * thick * _density(mat)
        mass = pad_mass if math.isfinite(pad_mass) else 0.0
        fields = {
            "material": mat.key,
            "pad_diameter_m": dia,
            "pad_thickness_m": thick,
            "pad_offset_m": off,
            "pad_strain": float(pad_strain(off, thick, float(job.motion.peak_angle_rad[k]))),
            "pad_damping": kc[1],
            "pad_mass_kg": mass,
            "as_built_pad_strain": math.nan,
        }
        flags = () if fits else (_PAD_BREAKS,)
        return PartChoice(self.name, fields, Contribution(kc[0], kc[1]), mass, flags)

    def choose(self, job: MappingJob, chosen: Mapping[str, tuple[PartChoice, ...]]) -> tuple[PartChoice, ...]:
        library = load_materials()
        materials = [library[k] for k in self._keys(job.options)]
        tab = _PadTable(job, materials, job.options.get("pads"))
        region_index, geometry = _choose_pads(
            job.morph, tab, job.options.get("mould_policy", "shared"), job.tolerance_pct
        )
        out = []
        for k, j in enumerate(JOINT_NAMES):
            m, gi = region_index[job.region[j]], int(geometry[k])
            dtr = (float(tab.diameter_m[gi]), float(tab.thickness_m[gi]), float(tab.offset_m[gi]))
            kc = (float(tab.stiffness[m, gi]), float(tab.pad_damping[m, gi]))
            out.append(
                self._choice(job, k, library[tab.keys[m]], dtr, kc, bool(np.isfinite(tab.error[m, gi, k])))
            )
        return tuple(out)

    def makes_up(self, job: MappingJob, residual_Nms_per_rad: np.ndarray) -> np.ndarray:
        return np.zeros_like(residual_Nms_per_rad)  # a pad's damping comes with its stiffness

    def mass_source(self, build: Build) -> str:
        return "pad volume x the silicone's specific gravity (materials.toml)"

    def nominal(self, job: MappingJob, part: PadPart, k: int) -> Contribution:
        mat = load_materials()[part.material]
        s = float(
            joint_pad_stiffness_Nm_per_rad(
                mat.nominal_modulus_Pa, part.diameter_m, part.thickness_m, part.offset_m
            )
        )
        w = job.motion.omega_rad_per_s
        return Contribution(
            s, float(hysteretic_damping_Nms_per_rad(s, tan_delta(mat, job.motion.frequency_Hz), w))
        )

    def given(self, job: MappingJob, parts: Sequence[PadPart]) -> tuple[PartChoice, ...]:
        library = load_materials()
        for p in parts:
            if p.material not in library:
                raise SpecError("parts", "material", p.material, f"expected keys of: {', '.join(library)}")
        catalog, g = load_pad_catalog(), job.morph.geometry
        out = []
        for k, p in enumerate(parts):
            fit = fits_joint(
                catalog, np.array(p.diameter_m), np.array(p.thickness_m), np.array(p.offset_m),
                g.link_radius_m, g.link_length_m[k], float(job.motion.peak_angle_rad[k]),
            )  # fmt: skip
            c = self.nominal(job, p, k)
            dtr = (p.diameter_m, p.thickness_m, p.offset_m)
            out.append(self._choice(job, k, library[p.material], dtr, (c[0], c[1]), bool(fit)))
        return tuple(out)

    def sampler(self, build: Build, n: int, stream: Callable[[int], np.random.Generator]) -> Sampler:
        """Each material's moduli (n each), then each material's loss factors (n each)."""
        library = load_materials()
        w = build.motion.omega_rad_per_s
        joints = [j.parts[self.name].fields for j in build.joints]
        used = sorted({f["material"] for f in joints})
        modulus_rng = {m: stream(i * n) for i, m in enumerate(used)}
        loss_rng = {m: stream((len(used) + i) * n) for i, m in enumerate(used)}

        def draw(m: int) -> Contribution:
            modulus = {k: sample_moduli_Pa(library[k], modulus_rng[k], m) for k in used}
            loss = {k: sample_tan_delta(library[k], w / (2 * math.pi), loss_rng[k], m) for k in used}
            stiff, pad_c = joint_zeros(m), joint_zeros(m)
            for k, f in enumerate(joints):
                stiff[:, k] = joint_pad_stiffness_Nm_per_rad(
                    modulus[f["material"]], f["pad_diameter_m"], f["pad_thickness_m"], f["pad_offset_m"]
                )
                pad_c[:, k] = hysteretic_damping_Nms_per_rad(stiff[:, k], loss[f["material"]], w)
            return Contribution(stiff, pad_c)

        return 2 * len(used) * n, draw

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        f = choice.fields
        material = load_materials()[f["material"]]
        w = build.motion.omega_rad_per_s
        modulus = sample_moduli_Pa(material, rng, 1)
        loss = sample_tan_delta(material, w / (2 * math.pi), rng, 1)
        s = joint_pad_stiffness_Nm_per_rad(
            modulus, f["pad_diameter_m"], f["pad_thickness_m"], f["pad_offset_m"]
        )
        c = hysteretic_damping_Nms_per_rad(s, loss, w)
        return Contribution(float(np.asarray(s).ravel()[0]), float(np.asarray(c).ravel()[0]))

    def check_as_built(self, choice: PartChoice, peak_angle_rad: float) -> tuple[PartChoice, tuple[str, ...]]:
        """The pads' strain at the as-built peak angle (``as_built_pad_strain``), flagged past
        the catalogue's ``max_strain`` (``pad strain 41.0 % as built > 30 %``)."""
        f = choice.fields
        x = float(pad_strain(f["pad_offset_m"], f["pad_thickness_m"], peak_angle_rad))
        catalog = load_pad_catalog()
        flags: tuple[str, ...] = ()
        if catalog.past_strain_limit(x):
            flags = (f"pad strain {100.0 * x:.1f} % {AS_BUILT_FLAG} {100.0 * catalog.max_strain:g} %",)
        return replace(choice, fields={**f, "as_built_pad_strain": x}), flags

    def sheet(self, build: Build, rows: Sequence[Mapping[str, Any]]) -> KindSheet:
        bom = pad_bill_of_materials(build)
        return KindSheet(
            joint_columns=tuple(_joint_columns(r) for r in rows),
            bill_of_materials=bom,
            parts=tuple(
                {
                    "kind": "pad (cast)",
                    "part": f"silicone disc {cell(p['diameter_mm'])} x {cell(p['thickness_mm'])} mm",
                    "maker": f"cast here in {p['material']}",
                    "quantity": p["quantity"],
                    "dimensions": (
                        f"diameter {cell(p['diameter_mm'])} mm, thickness {cell(p['thickness_mm'])} mm"
                    ),
                    "mass_g": None,
                    "source": "mould sizes: pads.toml (project choice); material: materials.toml",
                }
                for p in bom["pads"]
            ),
            tables=_tables(build, bom),
            notes=(
                "Pad damping is the silicone's hysteresis as viscous damping at the pecking frequency; "
                "tan(delta) of Dragon Skin and of most other silicones is not published (assumed).",
                _strain_note(build),
            ),
            summary={"casting_plan": casting_plan(build), "pad_strain": _strain_summary(build)},
        )

    def parameter(
        self, source: str, where: str, part: str, table: Mapping[str, Any], base: Morphology,
        joints: Sequence[str],
    ) -> dict[str, Any]:  # fmt: skip
        """``silicone``: castable silicones of the library (default: every one); ``mould``: pad
        geometries of the catalogue that fit every joint covered (default: every one)."""
        if part == "silicone":
            castable = [k for k, m in load_materials().items() if m.castable]

            def silicone(field: str, choice: Any) -> None:
                if choice not in castable:
                    raise SpecError(
                        source, field, choice,
                        f"expected a castable silicone of the library: {', '.join(castable)}",
                    )  # fmt: skip

            return choice_fields(source, where, table, lambda: castable, silicone)
        fitting = mould_labels(base, joints)

        def mould(field: str, choice: Any) -> None:
            if parse_mould_label(choice) is None:
                raise SpecError(
                    source, field, choice, 'expected a pad geometry "dD_tT_rR" in mm, e.g. "d8_t4_r7"'
                )
            if choice not in fitting:
                raise SpecError(
                    source, field, choice,
                    f"not a catalogue pad (data/pads.toml) that fits {', '.join(joints[:1])}...{joints[-1]}: "
                    f"{len(fitting)} fit, e.g. {', '.join(fitting[:4])}",
                )  # fmt: skip

        return choice_fields(source, where, table, lambda: fitting, mould)

    def parts_for(self, base: Morphology, values: Sequence[Mapping[str, Any]]) -> tuple[PadPart, ...]:
        out = []
        for v in values:
            geometry = parse_mould_label(v["mould"])
            assert geometry is not None  # validated at load
            out.append(PadPart(v["silicone"], *geometry))
        return tuple(out)

    def recorded(self, choice: PartChoice) -> dict[str, Any]:
        f = choice.fields
        return {
            "silicone": f["material"],
            "mould": mould_label(f["pad_diameter_m"], f["pad_thickness_m"], f["pad_offset_m"]),
        }


# --------------------------------------------------------------------------- the build sheet


def _joint_columns(r: Mapping[str, Any]) -> dict[str, Any]:
    """The pads' columns of a joint's row of the sheet's joints table (mm, per cent)."""
    out: dict[str, Any] = {"material": load_materials()[r["material"]].name}
    for q, h in (("diameter", "D"), ("thickness", "t"), ("offset", "r")):
        x = r[f"pad_{q}_m"]
        out[f"pad {h} [mm]"] = 1e3 * x if math.isfinite(x) else math.nan
    for q, h in (("pad_strain", "strain %"), ("as_built_pad_strain", "strain as built %")):
        x = r[q]
        out[h] = 100.0 * x if x is not None and math.isfinite(x) else math.nan
    return out


def pad_bill_of_materials(build: Build) -> dict[str, Any]:
    """Pads per mould size and silicone mass per material [g]: in the pads, and to mix with the
    catalogue's stated waste allowance (None where the silicone's specific gravity is not in
    the library)."""
    cat, lib = load_pad_catalog(), load_materials()
    pads: dict[tuple[str, float, float], int] = {}
    mass: dict[str, float | None] = {}
    for j in build.joints:
        f = j.parts["pad"].fields
        if not math.isfinite(f["pad_diameter_m"]):
            continue
        key = (f["material"], round(1e3 * f["pad_diameter_m"], 3), round(1e3 * f["pad_thickness_m"], 3))
        pads[key] = pads.get(key, 0) + cat.pads_per_joint
        sg = lib[f["material"]].get("specific_gravity")
        vol = cat.pads_per_joint * math.pi * f["pad_diameter_m"] ** 2 / 4 * f["pad_thickness_m"]
        grams = None if sg is None else 1e3 * vol * float(sg) * SILICONE_DENSITY_KG_PER_M3_PER_SG
        prev = mass.get(f["material"], 0.0)
        mass[f["material"]] = None if grams is None or prev is None else prev + grams
    waste = cat.provenance["waste_factor"] if "waste_factor" in cat.provenance else None
    return {
        "pads": [
            {"material": lib[m].name, "diameter_mm": d, "thickness_mm": t, "quantity": q}
            for (m, d, t), q in sorted(pads.items())
        ],
        "silicone_g": {lib[m].name: None if g is None else round(g, 3) for m, g in mass.items()},
        "silicone_to_mix_g": {
            lib[m].name: None if g is None else round(g * cat.waste_factor, 3) for m, g in mass.items()
        },
        "waste_factor": cat.waste_factor,
        "waste_factor_source": "" if waste is None else f"{waste.status}: {waste.note or waste.source}",
    }


_CASTING_FIELDS = ("mix_ratio", "pot_life_min", "cure_time_h", "demould_time_h")


def casting_plan(build: Build) -> list[dict[str, Any]]:
    """Per material used: mix ratio, pot life [min], cure time [h], demould time [h], each with
    its status and source, in pouring order (the shortest pot life first)."""
    lib = load_materials()
    material = [j.parts["pad"].fields["material"] for j in build.joints]
    out = []
    for key in sorted(set(material)):
        m = lib[key]
        row: dict[str, Any] = {
            "material": m.name,
            "joints": [j.joint for j, x in zip(build.joints, material, strict=True) if x == key],
        }
        for field in (*_CASTING_FIELDS, "specific_gravity"):
            entry = m.datasheet.get(field)
            row[field] = "NOT SOURCED: read the technical bulletin" if entry is None else entry.value
            row[f"{field}_status"] = "missing" if entry is None else entry.status
            row[f"{field}_source"] = "" if entry is None else entry.source
        out.append(row)
    out.sort(key=lambda r: r["pot_life_min"] if isinstance(r["pot_life_min"], float) else math.inf)
    return out


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def strain_table(build: Build) -> list[dict[str, Any]]:
    """Per joint: the pads' r / t [1], the peak angle [rad] and pad strain [%] at the motion the
    pads were chosen at (the target's) and at the as-built neck's motion (None: not checked),
    and the catalogue's limit [%]."""
    limit = 100.0 * load_pad_catalog().max_strain
    out = []
    for j in build.joints:
        f = j.parts["pad"].fields
        out.append(
            {
                "joint": j.joint,
                "offset_over_thickness": f["pad_offset_m"] / f["pad_thickness_m"],
                "peak_angle_rad": j.peak_angle_rad,
                "pad_strain_pct": 100.0 * f["pad_strain"],
                "as_built_peak_angle_rad": _finite(j.as_built_peak_angle_rad),
                "as_built_pad_strain_pct": _finite(100.0 * f["as_built_pad_strain"]),
                "limit_pct": limit,
            }
        )
    return out


def _strain_summary(build: Build) -> dict[str, Any]:
    strain = [j.parts["pad"].fields for j in build.joints]
    return {
        "limit_pct": 100.0 * load_pad_catalog().max_strain,
        "worst_pct": round(100.0 * max(f["pad_strain"] for f in strain), 3),
        "as_built_motion": None if build.as_built_motion is None else build.as_built_motion.how,
        "worst_as_built_pct": _finite(round(100.0 * max(f["as_built_pad_strain"] for f in strain), 3)),
        "over_limit_as_built": build.strained_as_built,
        "joints": strain_table(build),
    }


def _tables(build: Build, bom: Mapping[str, Any]) -> tuple[SheetTable, ...]:
    """The pads' bill of materials, the silicone to mix, the casting plan and the strain table."""
    plan = [
        (
            c["material"], ", ".join(c["joints"]), f"{c['mix_ratio']} ({c['mix_ratio_status']})",
            f"{cell(c['pot_life_min'])} ({c['pot_life_min_status']})",
            f"{cell(c['cure_time_h'])} ({c['cure_time_h_status']})",
            f"{cell(c['demould_time_h'])} ({c['demould_time_h_status']})",
            "; ".join(sorted({c[f"{f}_source"] for f in _CASTING_FIELDS if c[f"{f}_source"]})),
        )
        for c in casting_plan(build)
    ]  # fmt: skip
    strain = [
        (r["joint"], r["offset_over_thickness"], r["peak_angle_rad"], r["pad_strain_pct"],
         r["as_built_peak_angle_rad"], r["as_built_pad_strain_pct"], r["limit_pct"])
        for r in strain_table(build)
    ]  # fmt: skip
    return (
        SheetTable(
            "Bill of materials: pads", ("material", "diameter [mm]", "thickness [mm]", "quantity"),
            tuple((p["material"], p["diameter_mm"], p["thickness_mm"], p["quantity"]) for p in bom["pads"]),
        ),
        SheetTable(
            f"Bill of materials: silicone (to mix = in the pads x {cell(bom['waste_factor'])}, "
            f"waste allowance, {bom['waste_factor_source']})",
            ("material", "in the pads [g]", "to mix [g]"),
            tuple((m, g, bom["silicone_to_mix_g"][m]) for m, g in bom["silicone_g"].items()),
        ),
        SheetTable(
            "Casting plan (shortest pot life first)",
            ("material", "joints", "mix ratio", "pot life [min]", "cure time [h]", "demould time [h]",
             "sources"),
            tuple(plan),
        ),
        SheetTable(
            "Pad strain (r theta_peak / t) at the target's motion and as built",
            ("joint", "r / t", "peak, target [rad]", "strain, target [%]", "peak, as built [rad]",
             "strain, as built [%]", "limit [%]"),
            tuple(strain), "set",
        ),
    )  # fmt: skip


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
    worst = max(j.parts["pad"].fields["as_built_pad_strain"] for j in build.joints)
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
