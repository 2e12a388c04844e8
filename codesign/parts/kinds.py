"""The kinds of part a joint is built from, and their registry :data:`KINDS`.

Each kind implements :class:`codesign.parts.kind.PartKind`: the silicone pads (stiffness and
hysteretic damping, one casting batch per region, chosen with what the brake will make up), the
friction brake (the damping the pads leave, as Coulomb friction) and the ligament springs (a
stock spring, 1 ... :data:`MAX_PARALLEL_SPRINGS` side by side, or a made-to-order one). A new
kind is a module implementing the protocol and one entry in :data:`KINDS`: the mapping, the
Monte Carlo, the masses, the as-built design and the sheet's joint rows iterate over it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.exceptions import SpecError
from codesign.parts.brakes import (
    brake_equivalent_damping_Nms_per_rad,
    brake_torque_for_damping_Nm,
    load_brakes,
)
from codesign.parts.kind import Contribution, MappingJob, PartChoice, PartKind, Sampler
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
from codesign.parts.springs import (
    Spring,
    design_custom_spring,
    ligament_joint_stiffness_Nm_per_rad,
    ligament_length_m,
    load_springs,
    load_wire,
)
from codesign.sim.model import build as build_model
from codesign.sim.model import ligament_spans

if TYPE_CHECKING:
    from codesign.parts.mapping import Build, JointParts

__all__ = [
    "KINDS",
    "PadKind",
    "BrakeKind",
    "SpringKind",
    "MOULD_POLICIES",
    "MAX_PARALLEL_SPRINGS",
    "ligament_pretension_N",
    "mould_label",
    "grid_labels",
]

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
    return math.nan if sg is None else 1000.0 * float(sg)


def _zeros(m: int) -> np.ndarray:
    return np.zeros((m, N_JOINTS))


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

    def nominal(self, job: MappingJob, part: JointParts, k: int) -> Contribution:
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

    def given(self, job: MappingJob, parts: Sequence[JointParts]) -> tuple[PartChoice, ...]:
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
            stiff, pad_c = _zeros(m), _zeros(m)
            for k, f in enumerate(joints):
                stiff[:, k] = joint_pad_stiffness_Nm_per_rad(
                    modulus[f["material"]], f["pad_diameter_m"], f["pad_thickness_m"], f["pad_offset_m"]
                )
                pad_c[:, k] = hysteretic_damping_Nms_per_rad(stiff[:, k], loss[f["material"]], w)
            return Contribution(stiff, pad_c, _zeros(m), _zeros(m), _zeros(m))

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


# --------------------------------------------------------------------------- friction brakes


class BrakeKind:
    """The friction brake of every joint (``data/brakes.toml``, option ``brake``): set to make
    up the damping the pads leave, tau = (D - c_pad) pi w theta_eq / 4, clipped to its range;
    simulated as Coulomb friction; Monte Carlo over its setting spread; weighs its mass where
    set to a torque > 0."""

    name = "brake"
    mass_name = "brake"
    parameters: Mapping[str, str] = {"brake_Nm": "float"}
    parameter_groups: Mapping[str, tuple[str, ...]] = {"brake": ("brake_Nm",)}
    csv_names: Mapping[str, str] = {"brake_damping": "brake_damping_Nms_per_rad"}

    def needed(self, morph: Morphology) -> bool:
        return True

    def check_options(self, options: Mapping[str, Any]) -> None:
        brakes, key = load_brakes(), options.get("brake", "mk08")
        if key not in brakes:
            raise SpecError("--brake", "brake", key, f"expected one of: {', '.join(brakes)}")

    @staticmethod
    def brake(job: MappingJob) -> Any:
        """The :class:`codesign.parts.brakes.Brake` of the job (option ``brake``, default mk08)."""
        return load_brakes()[job.options.get("brake", "mk08")]

    def _torque(self, job: MappingJob, residual: np.ndarray) -> np.ndarray:
        b = self.brake(job)
        w, amp = job.motion.omega_rad_per_s, job.motion.equivalent_amplitude_rad
        return np.clip(brake_torque_for_damping_Nm(residual, w, amp), b.torque_min_Nm, b.torque_max_Nm)

    def makes_up(self, job: MappingJob, residual_Nms_per_rad: np.ndarray) -> np.ndarray:
        w, amp = job.motion.omega_rad_per_s, job.motion.equivalent_amplitude_rad
        return np.asarray(
            brake_equivalent_damping_Nms_per_rad(self._torque(job, residual_Nms_per_rad), w, amp)
        )

    def mass_source(self, build: Build) -> str:
        b = build.brake.provenance["mass_kg"]
        return f"{build.brake.name}: {b.status} ({b.source})"

    def _choice(self, job: MappingJob, k: int, tau: float, flags: tuple[str, ...] = ()) -> PartChoice:
        w, amp = job.motion.omega_rad_per_s, float(job.motion.equivalent_amplitude_rad[k])
        c = float(brake_equivalent_damping_Nms_per_rad(tau, w, amp))
        mass = self.brake(job).mass_kg if tau > 0 else 0.0
        fields = {"brake_torque_Nm": tau, "brake_damping": c}
        return PartChoice(self.name, fields, Contribution(0.0, 0.0, tau, c), mass, flags)

    def choose(self, job: MappingJob, chosen: Mapping[str, tuple[PartChoice, ...]]) -> tuple[PartChoice, ...]:
        left = np.array(
            [sum(c[k].contribution.damping_Nms_per_rad for c in chosen.values()) for k in range(N_JOINTS)]
        )
        residual = np.array([job.damping[k] - left[k] for k in range(N_JOINTS)])
        tau = self._torque(job, residual)
        return tuple(self._choice(job, k, float(tau[k])) for k in range(N_JOINTS))

    def nominal(self, job: MappingJob, part: JointParts, k: int) -> Contribution:
        return self._choice(job, k, float(part.brake_torque_Nm)).contribution

    def given(self, job: MappingJob, parts: Sequence[JointParts]) -> tuple[PartChoice, ...]:
        b = self.brake(job)
        out = []
        for k, p in enumerate(parts):
            flags: tuple[str, ...] = ()
            if not b.torque_min_Nm <= p.brake_torque_Nm <= b.torque_max_Nm:
                flags = (
                    f"brake torque {p.brake_torque_Nm:g} Nm outside the brake's range "
                    f"{b.torque_min_Nm:g}-{b.torque_max_Nm:g} Nm",
                )
            out.append(self._choice(job, k, float(p.brake_torque_Nm), flags))
        return tuple(out)

    def sampler(self, build: Build, n: int, stream: Callable[[int], np.random.Generator]) -> Sampler:
        """Each joint's set torque within the brake's setting spread (n x 17)."""
        rng, spread = stream(0), build.brake.setting_spread
        torque = np.array([j.parts[self.name].fields["brake_torque_Nm"] for j in build.joints])
        amp = np.array([j.amplitude_rad for j in build.joints])
        w = build.motion.omega_rad_per_s

        def draw(m: int) -> Contribution:
            tau = rng.uniform(1 - spread, 1 + spread, size=(m, N_JOINTS)) * torque
            return Contribution(
                _zeros(m), _zeros(m), tau, brake_equivalent_damping_Nms_per_rad(tau, w, amp), _zeros(m)
            )

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        spread = build.brake.setting_spread
        return Contribution(
            0.0, 0.0, float(choice.fields["brake_torque_Nm"] * rng.uniform(1 - spread, 1 + spread))
        )


# --------------------------------------------------------------------------- ligament springs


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

    def nominal(self, job: MappingJob, part: JointParts, k: int) -> Contribution:
        rate = part.spring_count * part.spring.rate_N_per_m if part.spring is not None else 0.0
        return Contribution(ligament_N_per_m=rate)

    def given(self, job: MappingJob, parts: Sequence[JointParts]) -> tuple[PartChoice, ...]:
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
            return Contribution(_zeros(m), _zeros(m), _zeros(m), _zeros(m), factor * rate)

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        """The nominal rate, drawing nothing: the commissioning identifies the joints (S, D,
        friction), not the ligaments, so its true body keeps the springs as sheeted."""
        return choice.contribution


#: The kinds every joint is built from, in the order they are chosen (a pad knows what the
#: brake will make up) and drawn in the Monte Carlo's one stream: a new kind goes last, or
#: every kind after it draws other numbers.
KINDS: dict[str, PartKind] = {k.name: k for k in (PadKind(), BrakeKind(), SpringKind())}
