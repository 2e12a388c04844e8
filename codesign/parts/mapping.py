"""Map a simulated design to parts, joint by joint, and carry the material spread through.

For each region of the design (``joints.regions``: one casting batch each) the mapping tries
every silicone of the library; for each joint it takes the pad geometry (mould diameter,
thickness, offset inside the joint's envelope) whose stiffness is nearest the target S (in log),
then sets the friction brake to make up the damping the pad's hysteresis leaves:
tau = (D - c_pad) pi w theta_eq / 4 (:mod:`codesign.parts.brakes`), clipped to the brake's
range. The region takes the material whose worst joint error is smallest. Each ligament gets the
stock spring (1 ... ``max_parallel`` identical ones side by side) whose rate is nearest the
target, among those whose initial tension, load, extension and installed length fit; where no
stock option is within the tolerance, a made-to-order spring is designed for it
(:func:`codesign.parts.springs.design_custom_spring`) and marked custom.

Every joint also carries its parts' mass (:func:`part_masses`: brake, encoder board and magnet,
silicone pads, springs). The vertebra as built (``geometry.link_mass_kg`` of
:func:`as_built_changes`) is its own structure (``data/structure.toml``) plus those parts, and
the head is its structure plus the beak's force sensor: the target's masses are replaced, not
added to, so a target that already carries the default as-built masses (the spec's defaults
are the default design's build) is not counted twice.

``theta_eq`` and the peak angle come from a short simulation of the design itself
(:func:`measure_motion`; or an amplitude given by hand, :func:`given_motion`). The pads are
chosen at that motion; :func:`check_strain_as_built` then checks their strain at the motion of
the neck as built (:func:`as_built_morphology`: brakes as Coulomb friction, the parts' masses,
the pads' own stiffness), which moves more, and flags every joint past the strain limit there.

The Monte Carlo (:func:`monte_carlo`) draws each silicone's modulus (log-uniform over its band)
and loss factor (one draw per material and sample: one batch), each brake's set torque and each
spring's rate within their tolerances; seeded: the same seed gives the same numbers. It is
drawn a chunk of samples at a time (:func:`monte_carlo_chunks`, the same numbers whatever the
chunk), so the build sheet's bands (:func:`monte_carlo_bands`) and the transfer gap's samples
take memory bounded whatever their number; :func:`monte_carlo`, which holds every sample,
estimates its memory and refuses what would not fit.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from codesign.design.changes import changed_spec, with_changes
from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.parts.brakes import (
    Brake,
    brake_equivalent_damping_Nms_per_rad,
    brake_torque_for_damping_Nm,
    energy_equivalent_amplitude_rad,
    harmonic_amplitude_rad,
    load_brakes,
)
from codesign.parts.electronics import load_fixed_parts, load_structure
from codesign.parts.materials import (
    Material,
    load_materials,
    sample_moduli_Pa,
    sample_tan_delta,
    tan_delta,
)
from codesign.parts.pads import (
    PadCatalog,
    PadGeometry,
    fits_joint,
    hysteretic_damping_Nms_per_rad,
    joint_pad_stiffness_Nm_per_rad,
    load_pad_catalog,
    mould_grid,
    pad_strain,
)
from codesign.parts.quantiles import percentile_working_bytes, streamed_percentiles
from codesign.parts.springs import (
    Spring,
    design_custom_spring,
    ligament_joint_stiffness_Nm_per_rad,
    ligament_length_m,
    load_springs,
    load_wire,
)
from codesign.serialize import json_ready
from codesign.sim.model import ligament_spans
from codesign.sim.simulate import check_memory

__all__ = [
    "JointMotion",
    "JointBuild",
    "Build",
    "MonteCarlo",
    "measure_motion",
    "given_motion",
    "ligament_pretension_N",
    "map_design",
    "monte_carlo",
    "monte_carlo_chunks",
    "monte_carlo_bands",
    "monte_carlo_memory_bytes",
    "monte_carlo_bands_memory_bytes",
    "MonteCarloBands",
    "MC_CHUNK_ROWS",
    "BANDED",
    "as_built_changes",
    "as_built_dict",
    "buildability",
    "part_masses",
    "as_built_morphology",
    "PartMasses",
    "DEFAULT_TOLERANCE_PCT",
    "JointParts",
    "build_from_parts",
    "mould_label",
    "parse_mould_label",
    "mould_labels",
    "pad_strains",
    "check_strain_as_built",
]

DEFAULT_TOLERANCE_PCT = 10.0
_AS_BUILT_FLAG = "as built >"  # what marks check_strain_as_built's flag
MAX_PARALLEL_SPRINGS = 4  # springs side by side on one lever arm (project choice)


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


def _omega(morph: Morphology) -> float:
    return 2.0 * math.pi / morph.input.period_s


def measure_motion(morph: Morphology, n_initial_states: int = 2, n_kept: int = 2) -> JointMotion:
    """Simulate the design briefly (the quick fidelity's plate classes and washout,
    ``n_initial_states`` states, ``n_kept`` periods after the washout, unquantized) and measure
    each joint.

    Raises:
      SimulationDiverged: the design blew up.
    """
    from codesign.score.fidelity import FIDELITIES, apply_fidelity
    from codesign.sim.simulate import acquire

    probe = with_changes(morph, {"sensors.channels": ["joint_angles", "beak_force"]})
    probe = apply_fidelity(probe, FIDELITIES["quick"])
    n_periods = probe.acquisition.n_washout + n_kept
    rec = acquire(probe, n_initial_states=n_initial_states, n_periods=n_periods, quantized=False)
    angles = rec.data[..., : len(JOINT_NAMES)]
    angles = angles.reshape(-1, *angles.shape[-2:])  # (periods, samples, joints)
    w, fs = _omega(morph), morph.sensors.sampling_rate_Hz
    return JointMotion(
        omega_rad_per_s=w,
        equivalent_amplitude_rad=energy_equivalent_amplitude_rad(angles, fs, w),
        harmonic_amplitude_rad=harmonic_amplitude_rad(angles, fs, w),
        peak_angle_rad=np.abs(angles).max(axis=(0, 1)),
        how=f"measured: {probe.environment.n_classes} plate classes x {n_initial_states} states x "
        f"{rec.data.shape[2]} periods after {n_periods - rec.data.shape[2]} of washout",
    )


def given_motion(morph: Morphology, amplitude_rad: float) -> JointMotion:
    """Every joint at ``amplitude_rad`` (sinusoidal: equivalent = harmonic = peak amplitude)."""
    a = np.full(N_JOINTS, float(amplitude_rad))
    return JointMotion(_omega(morph), a, a, a, f"given: {amplitude_rad:g} rad at every joint")


def ligament_pretension_N(morph: Morphology) -> np.ndarray:
    """Tension of each ligament at the straight neck (17,) [N], as :func:`codesign.sim.model.build`
    sets it (its share of the gravity torque); zeros without ligaments."""
    if not morph.ligaments.enabled:
        return np.zeros(N_JOINTS)
    from codesign.sim.model import build

    built = build(morph)
    model = built.models[0]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    out = np.empty(N_JOINTS)
    for k, name in enumerate(JOINT_NAMES):
        length = float(data.ten_length[model.tendon(f"lig_{name}").id])
        out[k] = morph.ligaments.stiffness_N_per_m[k] * (length - built.ligament_rest_length_m[k])
    return out


@dataclass(frozen=True)
class JointBuild:
    """The parts of one joint and what they give. Stiffness [Nm/rad], damping [Nms/rad],
    torque [Nm], lengths [m], ligament rates [N/m], forces [N]; errors in per cent of the
    target; ``flags`` names every limit missed. ``pad_strain`` [1] is r theta_peak / t at the
    peak angle of the motion the build was mapped at (``peak_angle_rad``);
    ``as_built_pad_strain`` the same at the peak angle of the as-built neck's own motion
    (``as_built_peak_angle_rad``; NaN until :func:`check_strain_as_built`)."""

    joint: str
    region: str
    material: str
    pad_diameter_m: float
    pad_thickness_m: float
    pad_offset_m: float
    pad_strain: float
    target_stiffness: float
    predicted_stiffness: float
    stiffness_error: float
    target_damping: float
    pad_damping: float
    brake_torque_Nm: float
    brake_damping: float
    predicted_damping: float
    damping_error: float
    amplitude_rad: float
    peak_angle_rad: float
    ligament: bool
    target_ligament_N_per_m: float
    spring_part: str
    spring_count: int
    predicted_ligament_N_per_m: float
    ligament_error: float
    pretension_N: float
    spring_peak_force_N: float
    ligament_joint_stiffness: float
    flags: tuple[str, ...] = ()
    spring: Spring | None = field(default=None, repr=False, compare=False)
    spring_installed_length_m: float = 0.0
    pad_mass_kg: float = 0.0
    as_built_peak_angle_rad: float = math.nan
    as_built_pad_strain: float = math.nan

    @property
    def reachable(self) -> bool:
        return not self.flags

    @property
    def spring_custom(self) -> bool:
        return self.spring is not None and self.spring.custom

    def row(self) -> dict[str, Any]:
        """The per-joint row of the build sheet (JSON/CSV ready)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k not in ("flags", "spring")}
        s = self.spring
        out["spring_custom"] = self.spring_custom
        out["spring_wire_m"] = 0.0 if s is None else s.wire_m
        out["spring_outside_diameter_m"] = 0.0 if s is None else s.outside_diameter_m
        out["spring_free_length_m"] = math.nan if s is None or s.free_length_m is None else s.free_length_m
        out["spring_initial_tension_N"] = 0.0 if s is None else s.initial_tension_N
        out["spring_max_load_N"] = 0.0 if s is None else s.max_load_N
        out["flags"] = "; ".join(self.flags)
        out["reachable"] = self.reachable
        row: dict[str, Any] = json_ready(out)
        return row


@dataclass(frozen=True)
class Build:
    """A mapped design: one :class:`JointBuild` per joint (cranial first), the material per
    region, the brake, the motion it was mapped at and the tolerance [%]; after
    :func:`check_strain_as_built`, the motion of the as-built neck (``as_built_motion``) its
    pads' strain was checked at (None: not checked)."""

    morphology: Morphology
    joints: tuple[JointBuild, ...]
    region_material: Mapping[str, str]
    brake: Brake
    motion: JointMotion
    tolerance_pct: float
    springs: tuple[Spring, ...] = field(repr=False, default=())
    as_built_motion: JointMotion | None = field(repr=False, default=None)

    @property
    def unreachable(self) -> list[str]:
        return [j.joint for j in self.joints if not j.reachable]

    @property
    def max_error_pct(self) -> float:
        errs = [abs(j.stiffness_error) for j in self.joints] + [abs(j.damping_error) for j in self.joints]
        errs += [abs(j.ligament_error) for j in self.joints if j.ligament]
        return float(max(errs))

    @property
    def strained_as_built(self) -> list[str]:
        """The joints whose pads strain past the catalogue's limit at the as-built motion."""
        catalog = load_pad_catalog()
        return [j.joint for j in self.joints if catalog.past_strain_limit(j.as_built_pad_strain)]


def _density(material: Material) -> float:
    """Silicone density [kg/m^3] from its specific gravity (NaN where the library has none)."""
    sg = material.get("specific_gravity")
    return math.nan if sg is None else 1000.0 * float(sg)


def _pct(pred: float, target: float) -> float:
    return 100.0 * (pred - target) / target


MOULD_POLICIES = ("shared", "region", "joint")


@dataclass(frozen=True)
class _PadTable:
    """Every (material, geometry) at every joint: predicted S, pad damping, brake torque and D,
    and the worst of the two per cent errors (M materials x G geometries x 17 joints)."""

    keys: tuple[str, ...]
    diameter_m: np.ndarray  # (G,)
    thickness_m: np.ndarray
    offset_m: np.ndarray
    stiffness: np.ndarray  # (M, G)
    pad_damping: np.ndarray  # (M, G)
    brake_torque: np.ndarray  # (M, G, 17)
    damping: np.ndarray  # (M, G, 17)
    error: np.ndarray  # (M, G, 17) worst of |S error|, |D error| [%]; inf where the pad does not fit
    rank: np.ndarray  # (M,) tie-break rank of each material (lower is preferred)


def _pad_table(
    morph: Morphology,
    motion: JointMotion,
    catalog: PadCatalog,
    materials: Sequence[Material],
    brake: Brake,
    pads: Sequence[str] | None = None,
) -> _PadTable:
    g = morph.geometry
    grid = mould_grid(catalog)
    d, t, r = grid.diameter_m, grid.thickness_m, grid.offset_m
    if pads is not None:  # only the named geometries may be chosen
        named = np.isin(_grid_labels(grid), list(pads))
        d, t, r = d[named], t[named], r[named]
    fits = np.array(
        [
            fits_joint(catalog, d, t, r, g.link_radius_m, g.link_length_m[k], float(motion.peak_angle_rad[k]))
            for k in range(N_JOINTS)
        ]
    )  # (17, G)
    w = motion.omega_rad_per_s
    E = np.array([m.nominal_modulus_Pa for m in materials])[:, None]
    loss = np.array([tan_delta(m, motion.frequency_Hz) for m in materials])[:, None]
    k = np.asarray(joint_pad_stiffness_Nm_per_rad(E, d[None], t[None], r[None]))  # (M, G)
    c_pad = np.asarray(hysteretic_damping_Nms_per_rad(k, loss, w))
    S = np.array(morph.joints.stiffness_Nm_per_rad)
    D = np.array(morph.joints.damping_Nms_per_rad)
    amp = motion.equivalent_amplitude_rad
    tau = np.clip(
        brake_torque_for_damping_Nm(D - c_pad[..., None], w, amp), brake.torque_min_Nm, brake.torque_max_Nm
    )
    damping = c_pad[..., None] + brake_equivalent_damping_Nms_per_rad(tau, w, amp)
    err = np.maximum(np.abs(k[..., None] / S - 1.0), np.abs(damping / D - 1.0)) * 100.0
    err = np.where(fits.T[None], err, np.inf)
    # Ties (several materials meet the targets) go to the material with a complete casting
    # record (mix ratio, pot life, cure time), then to the narrowest modulus band: the most
    # predictable as-built joint. Then the library's order.
    complete = [
        all(m.get(x) is not None for x in ("mix_ratio", "pot_life_min", "cure_time_h")) for m in materials
    ]
    band = [math.log(m.modulus_band_Pa[1] / m.modulus_band_Pa[0]) for m in materials]
    order = sorted(range(len(materials)), key=lambda i: (not complete[i], round(band[i], 3), i))
    rank = np.empty(len(materials), dtype=int)
    rank[order] = np.arange(len(materials))
    return _PadTable(tuple(m.key for m in materials), d, t, r, k, c_pad, tau, damping, err, rank)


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


def _choose_pads(
    morph: Morphology, tab: _PadTable, policy: str, tolerance_pct: float
) -> tuple[dict[str, int], np.ndarray]:
    """Material index per region and geometry index per joint (17,) under the mould policy:
    ``shared`` one pad geometry for the whole neck (the robot's spacers: the material sets the
    stiffness), ``region`` one per region, ``joint`` one per joint."""
    regions = {name: [JOINT_NAMES.index(j) for j in js] for name, js in morph.joints.regions.items()}
    n_mat, n_geo = tab.stiffness.shape

    def region_choice(idx: list[int], geo: np.ndarray | None) -> tuple[tuple[Any, ...], int, np.ndarray]:
        best: tuple[tuple[Any, ...], int, np.ndarray] | None = None
        for m in range(n_mat):
            if geo is None:  # joint policy: each joint its own nearest geometry
                gsel = np.array([_best_geometry(tab, m, k) for k in idx])
                cands = [gsel]
            else:
                cands = [geo]
            for gs in cands:
                errs = tab.error[m, gs, idx]
                key = _key(errs, int(tab.rank[m]), tolerance_pct)
                if best is None or key < best[0]:
                    best = (key, m, gs)
        assert best is not None
        return best

    geometry = np.zeros(N_JOINTS, dtype=int)
    material: dict[str, int] = {}
    if policy == "joint":
        for name, idx in regions.items():
            _, m, gs = region_choice(idx, None)
            material[name], geometry[idx] = m, gs
        return material, geometry
    if policy == "region":
        for name, idx in regions.items():
            best = min((region_choice(idx, np.full(len(idx), g)) for g in range(n_geo)), key=lambda c: c[0])
            material[name], geometry[idx] = best[1], best[2]
        return material, geometry
    best_total: tuple[tuple[Any, ...], int, dict[str, int]] | None = None
    for g in range(n_geo):
        picks = {name: region_choice(idx, np.full(len(idx), g)) for name, idx in regions.items()}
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
    springs: Sequence[Spring],
    target: float,
    pretension: float,
    stretch_m: float,
    width_m: float,
    span_m: float,
    tolerance_pct: float,
    name: str,
) -> tuple[Spring, int, float, list[str]]:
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
                target / n, pretension / n, stretch_m, width_m / n, span_m,
                name=name,
            )  # fmt: skip
            if custom is not None:
                problems = _spring_problems(custom, n, pretension, stretch_m, span_m)
                error = abs(math.log(n * custom.rate_N_per_m / target))
                options.insert(0, (bool(problems), error, n, custom, problems))
                break
    _, _, n, s, problems = options[0]
    return s, n, n * s.rate_N_per_m, problems


def map_design(
    morph: Morphology,
    motion: JointMotion | None = None,
    *,
    tolerance_pct: float = DEFAULT_TOLERANCE_PCT,
    materials: Sequence[str] | None = None,
    springs: Sequence[Spring] | None = None,
    brake: str = "mk08",
    mould_policy: str = "shared",
    pads: Sequence[str] | None = None,
) -> Build:
    """Choose material, pad, brake setting and spring for every joint of ``morph``.

    Args:
      morph: the target design (its S, D per joint and its ligaments).
      motion: where to map the brakes and check the pads (default: :func:`measure_motion`).
      tolerance_pct: a joint whose S, D or ligament misses by more is flagged unreachable.
      materials: library keys to choose from (default: every castable silicone,
        :attr:`codesign.parts.materials.Material.castable`).
      springs: the spring catalogue (default: :func:`codesign.parts.springs.load_springs`).
      brake: a key of ``data/brakes.toml``.
      mould_policy: ``shared`` (one pad geometry for the neck, as on the robot), ``region`` or
        ``joint`` (one per region or per joint).
      pads: the pad geometries that may be chosen (:func:`mould_label` names, e.g.
        ``d4_t10_r6``; default every geometry of ``data/pads.toml``): a joint none of them
        fits (envelope, strain at its peak angle) gets one of them all the same, flagged.

    Raises:
      SpecError: an unknown material, brake key or pad. SimulationDiverged: while measuring.
    """
    from codesign.exceptions import SpecError

    library = load_materials()
    keys = [k for k, m in library.items() if m.castable] if materials is None else list(materials)
    for key in keys:
        if key not in library:
            raise SpecError("--materials", "materials", key, f"expected keys of: {', '.join(library)}")
    brakes = load_brakes()
    if brake not in brakes:
        raise SpecError("--brake", "brake", brake, f"expected one of: {', '.join(brakes)}")
    the_brake = brakes[brake]
    if mould_policy not in MOULD_POLICIES:
        raise SpecError("--moulds", "moulds", mould_policy, f"expected one of: {', '.join(MOULD_POLICIES)}")
    catalog: PadCatalog = load_pad_catalog()
    if pads is not None:
        _check_pads(pads)
    motion = measure_motion(morph) if motion is None else motion
    springs = load_springs() if springs is None else list(springs)
    g = morph.geometry
    w = motion.omega_rad_per_s
    S, D = morph.joints.stiffness_Nm_per_rad, morph.joints.damping_Nms_per_rad
    tab = _pad_table(morph, motion, catalog, [library[k] for k in keys], the_brake, pads)
    region_index, geometry = _choose_pads(morph, tab, mould_policy, tolerance_pct)
    region_material = {name: tab.keys[m] for name, m in region_index.items()}
    owner = {j: name for name, joints in morph.joints.regions.items() for j in joints}

    pretension = ligament_pretension_N(morph)
    lig = morph.ligaments
    spans = ligament_spans(morph)  # where the model attaches each ligament
    heights = np.array([span.height_m for span in spans])
    stretch_stop = heights * np.radians(-np.array([lo for lo, _ in g.joint_range_deg]))
    rows: list[JointBuild] = []
    for k, j in enumerate(JOINT_NAMES):
        flags: list[str] = []
        m, gi = region_index[owner[j]], int(geometry[k])
        mat = library[tab.keys[m]]
        amp = float(motion.equivalent_amplitude_rad[k])
        dia, thick, off = float(tab.diameter_m[gi]), float(tab.thickness_m[gi]), float(tab.offset_m[gi])
        kp, c_pad = float(tab.stiffness[m, gi]), float(tab.pad_damping[m, gi])
        tau, dp = float(tab.brake_torque[m, gi, k]), float(tab.damping[m, gi, k])
        if not np.isfinite(tab.error[m, gi, k]):
            flags.append("the pad breaks the joint's envelope or strain limit at its peak angle")
        es, ed = _pct(kp, S[k]), _pct(dp, D[k])
        if not abs(es) <= tolerance_pct:
            flags.append(f"stiffness off by {es:+.1f} %")
        if not abs(ed) <= tolerance_pct:
            flags.append(f"damping off by {ed:+.1f} %" + (" (the pad alone damps more)" if tau == 0 else ""))
        pad_mass = catalog.pads_per_joint * math.pi * dia**2 / 4 * thick * _density(mat)
        installed = 0.0
        chosen: Spring | None = None
        if lig.enabled:
            width = 2.0 * g.link_radius_m
            span = spans[k]
            span_m = float(ligament_length_m(0.0, span.before_m, span.after_m, span.height_m))
            spring, n, rate, problems = _spring_choice(
                springs, lig.stiffness_N_per_m[k], float(pretension[k]), float(stretch_stop[k]), width,
                span_m, tolerance_pct, f"custom {j}",
            )  # fmt: skip
            chosen = spring
            installed = _installed_length_m(spring, float(pretension[k]) / n) or 0.0
            el = _pct(rate, lig.stiffness_N_per_m[k])
            flags += problems
            if abs(el) > tolerance_pct:
                flags.append(f"ligament rate off by {el:+.1f} %")
            peak = float(pretension[k]) / n + spring.rate_N_per_m * float(stretch_stop[k])
            k_joint = ligament_joint_stiffness_Nm_per_rad(
                rate, float(pretension[k]), span.before_m, span.after_m, span.height_m
            )
            ligament: dict[str, Any] = {
                "ligament": True,
                "target_ligament_N_per_m": lig.stiffness_N_per_m[k],
                "spring_part": spring.part,
                "spring_count": n,
                "predicted_ligament_N_per_m": rate,
                "ligament_error": el,
                "pretension_N": float(pretension[k]),
                "spring_peak_force_N": peak,
                "ligament_joint_stiffness": k_joint,
            }
        else:
            ligament = {
                "ligament": False,
                "target_ligament_N_per_m": 0.0,
                "spring_part": "",
                "spring_count": 0,
                "predicted_ligament_N_per_m": 0.0,
                "ligament_error": 0.0,
                "pretension_N": 0.0,
                "spring_peak_force_N": 0.0,
                "ligament_joint_stiffness": 0.0,
            }
        rows.append(
            JointBuild(
                joint=j,
                region=owner[j],
                material=mat.key,
                pad_diameter_m=dia,
                pad_thickness_m=thick,
                pad_offset_m=off,
                pad_strain=float(pad_strain(off, thick, float(motion.peak_angle_rad[k]))),
                target_stiffness=S[k],
                predicted_stiffness=kp,
                stiffness_error=es,
                target_damping=D[k],
                pad_damping=c_pad,
                brake_torque_Nm=tau,
                brake_damping=float(brake_equivalent_damping_Nms_per_rad(tau, w, amp)),
                predicted_damping=dp,
                damping_error=ed,
                amplitude_rad=amp,
                peak_angle_rad=float(motion.peak_angle_rad[k]),
                **ligament,
                flags=tuple(flags),
                spring=chosen,
                spring_installed_length_m=installed,
                pad_mass_kg=pad_mass if math.isfinite(pad_mass) else 0.0,
            )
        )
    return Build(morph, tuple(rows), region_material, the_brake, motion, tolerance_pct, tuple(springs))


def _grid_labels(grid: PadGeometry) -> list[str]:
    """The :func:`mould_label` of every geometry of ``grid``, in its order."""
    return [
        mould_label(float(d), float(t), float(r))
        for d, t, r in zip(grid.diameter_m, grid.thickness_m, grid.offset_m, strict=True)
    ]


def _check_pads(pads: Sequence[str]) -> None:
    """Refuse an empty list of pad geometries or a name that is not one of ``data/pads.toml``.

    Raises:
      SpecError: naming ``--pads``, the value and what is allowed.
    """
    from codesign.exceptions import SpecError

    known = set(_grid_labels(mould_grid(load_pad_catalog())))
    if not pads:
        raise SpecError("--pads", "pads", list(pads), "expected at least one pad geometry, e.g. d4_t10_r6")
    for label in pads:
        if label not in known:
            raise SpecError(
                "--pads", "pads", label,
                f'expected a pad geometry of data/pads.toml "dD_tT_rR" in mm ({len(known)}), e.g. d4_t10_r6',
            )  # fmt: skip


def pad_strains(build: Build, motion: JointMotion) -> np.ndarray:
    """Each joint's pad strain r theta_peak / t (:func:`codesign.parts.pads.pad_strain`) at the
    peak angles of ``motion`` (17,) [1], cranial first; NaN where a joint has no pad."""
    return np.array(
        [
            float(pad_strain(j.pad_offset_m, j.pad_thickness_m, float(p)))
            for j, p in zip(build.joints, motion.peak_angle_rad, strict=True)
        ]
    )


def check_strain_as_built(build: Build, motion: JointMotion | None = None) -> Build:
    """``build`` with its pads' strain checked at the motion of the neck as built.

    The pads are chosen (and :attr:`JointBuild.pad_strain` checked) at the motion the build was
    mapped at: for :func:`map_design`, the target's, whose joints are viscously damped. What is
    built (:func:`as_built_morphology`: the brakes as Coulomb friction, the parts' masses on the
    vertebrae, each joint's stiffness from its pad) moves more. ``motion`` is that neck's motion
    (default: :func:`measure_motion` of :func:`as_built_morphology`, a short simulation); each
    joint records its peak angle and pad strain there (``as_built_peak_angle_rad``,
    ``as_built_pad_strain``), and a joint past the catalogue's ``max_strain`` is flagged
    (``pad strain 41.0 % as built > 30 %``), so it counts as missing its tolerance
    (:attr:`Build.unreachable`). The pad choice is left as it was.

    Raises:
      SimulationDiverged: the as-built design blew up while measuring.
    """
    motion = measure_motion(as_built_morphology(build)) if motion is None else motion
    catalog = load_pad_catalog()
    strain = pad_strains(build, motion)
    joints = []
    for j, peak, x in zip(build.joints, motion.peak_angle_rad, strain, strict=True):
        flags = tuple(f for f in j.flags if _AS_BUILT_FLAG not in f)  # a re-check replaces it
        if catalog.past_strain_limit(float(x)):
            limit_pct = 100.0 * catalog.max_strain
            flags = (*flags, f"pad strain {100.0 * x:.1f} % {_AS_BUILT_FLAG} {limit_pct:g} %")
        joints.append(
            replace(j, as_built_peak_angle_rad=float(peak), as_built_pad_strain=float(x), flags=flags)
        )
    return replace(build, joints=tuple(joints), as_built_motion=motion)


@dataclass(frozen=True)
class MonteCarlo:
    """Samples of the as-built joints (n_sample, 17): stiffness [Nm/rad], viscous damping of the
    pads [Nms/rad], brake torque [Nm], the equivalent total damping [Nms/rad] and ligament
    rate [N/m]; with the seed that drew them."""

    seed: int
    stiffness: np.ndarray
    pad_damping: np.ndarray
    brake_torque_Nm: np.ndarray
    damping: np.ndarray
    ligament_N_per_m: np.ndarray

    @property
    def n(self) -> int:
        return len(self.stiffness)

    def band(self, name: str) -> np.ndarray:
        """(3, 17): median, 5 % and 95 % of one sampled quantity per joint."""
        bands: np.ndarray = np.percentile(getattr(self, name), [50.0, 5.0, 95.0], axis=0)
        return bands


#: Samples drawn at a time [rows]: what one chunk of the Monte Carlo holds, about 16 arrays of
#: (rows, 17) float64 (2.2 MB each), whatever the number of samples.
MC_CHUNK_ROWS = 1 << 14
#: The quantities the build sheet bands (:attr:`MonteCarloBands.bands`).
BANDED = ("stiffness", "damping", "ligament_N_per_m")
_BAND_PERCENTILES = (50.0, 5.0, 95.0)
_MC_FIELDS = ("stiffness", "pad_damping", "brake_torque_Nm", "damping", "ligament_N_per_m")


def _drawn_after(seed: int, draws: int) -> np.random.Generator:
    """``np.random.default_rng(seed)`` as it is after ``draws`` uniform doubles (each one 64-bit
    output of its PCG64, so ``advance`` skips them exactly)."""
    bits = np.random.PCG64(seed)
    bits.advance(draws)
    return np.random.Generator(bits)


def monte_carlo_chunks(
    build: Build, n_samples: int = 1000, seed: int = 0, chunk_rows: int = MC_CHUNK_ROWS
) -> Iterator[MonteCarlo]:
    """The samples of :func:`monte_carlo` ``(build, n_samples, seed)``, the same numbers bit for
    bit, as consecutive chunks of at most ``chunk_rows`` samples: memory bounded whatever
    ``n_samples``. The draws come in one stream, as they always did: each material's moduli
    (n each), each material's loss factors (n each), the brakes' factors (n x 17), the springs'
    (n x 17); each section is read by its own generator started at its offset in that stream."""
    library = load_materials()
    _, tol = load_wire()
    w = build.motion.omega_rad_per_s
    n = n_samples
    used = sorted({j.material for j in build.joints})
    modulus_rng = {m: _drawn_after(seed, i * n) for i, m in enumerate(used)}
    loss_rng = {m: _drawn_after(seed, (len(used) + i) * n) for i, m in enumerate(used)}
    brake_rng = _drawn_after(seed, 2 * len(used) * n)
    rate_rng = _drawn_after(seed, 2 * len(used) * n + N_JOINTS * n)
    s_brake = build.brake.setting_spread
    s_rate = float(tol["rate_spread"].value)
    torque = np.array([j.brake_torque_Nm for j in build.joints])
    amp = np.array([j.amplitude_rad for j in build.joints])
    rate = np.array([j.predicted_ligament_N_per_m for j in build.joints])
    for start in range(0, n, chunk_rows):
        m = min(chunk_rows, n - start)
        modulus = {k: sample_moduli_Pa(library[k], modulus_rng[k], m) for k in used}
        loss = {k: sample_tan_delta(library[k], w / (2 * math.pi), loss_rng[k], m) for k in used}
        brake_factor = brake_rng.uniform(1 - s_brake, 1 + s_brake, size=(m, N_JOINTS))
        rate_factor = rate_rng.uniform(1 - s_rate, 1 + s_rate, size=(m, N_JOINTS))
        stiff = np.empty((m, N_JOINTS))
        pad_c = np.empty_like(stiff)
        for k, j in enumerate(build.joints):
            stiff[:, k] = joint_pad_stiffness_Nm_per_rad(
                modulus[j.material], j.pad_diameter_m, j.pad_thickness_m, j.pad_offset_m
            )
            pad_c[:, k] = hysteretic_damping_Nms_per_rad(stiff[:, k], loss[j.material], w)
        tau = brake_factor * torque
        damping = pad_c + brake_equivalent_damping_Nms_per_rad(tau, w, amp)
        yield MonteCarlo(seed, stiff, pad_c, tau, damping, rate_factor * rate)


def _chunk_bytes(n_samples: int) -> int:
    """One chunk being drawn: the factors, the five fields and their temporaries."""
    return 16 * min(n_samples, MC_CHUNK_ROWS) * N_JOINTS * 8


def monte_carlo_memory_bytes(n_samples: int) -> int:
    """An upper estimate [bytes] of what :func:`monte_carlo` holds: its five (n, 17) fields and
    one chunk being drawn."""
    return len(_MC_FIELDS) * n_samples * N_JOINTS * 8 + _chunk_bytes(n_samples)


def monte_carlo_bands_memory_bytes(n_samples: int) -> int:
    """An upper estimate [bytes] of what :func:`monte_carlo_bands` holds, at most about 130 MB
    whatever ``n_samples``: one chunk, its banded columns and their keys, and beyond one chunk
    the selection's counts and values."""
    columns = len(BANDED) * N_JOINTS
    rows = min(n_samples, MC_CHUNK_ROWS)
    select = percentile_working_bytes(columns, len(_BAND_PERCENTILES)) if n_samples > MC_CHUNK_ROWS else 0
    return _chunk_bytes(n_samples) + 2 * rows * columns * 8 + select


def monte_carlo(build: Build, n_samples: int = 1000, seed: int = 0) -> MonteCarlo:
    """Draw the as-built joints over the material spread and the parts' tolerances, every sample
    in memory (:func:`monte_carlo_chunks` draws them a chunk at a time, :func:`monte_carlo_bands`
    bands them in bounded memory).

    Raises:
      ResourceLimitError: :func:`monte_carlo_memory_bytes` is above the memory limit, checked
        before anything is drawn.
    """
    check_memory(
        monte_carlo_memory_bytes(n_samples), "the Monte Carlo", f"{n_samples} samples x {N_JOINTS} joints"
    )
    out = {name: np.empty((n_samples, N_JOINTS)) for name in _MC_FIELDS}
    start = 0
    for chunk in monte_carlo_chunks(build, n_samples, seed):
        for name in _MC_FIELDS:
            out[name][start : start + chunk.n] = getattr(chunk, name)
        start += chunk.n
    return MonteCarlo(seed, **out)


@dataclass(frozen=True)
class MonteCarloBands:
    """The median, 5 % and 95 % per joint of each of :data:`BANDED` over ``n`` Monte Carlo
    samples drawn with ``seed`` (:func:`monte_carlo_bands`): what :meth:`MonteCarlo.band` gives
    for them, without holding the samples."""

    seed: int
    n: int
    bands: Mapping[str, np.ndarray]

    def band(self, name: str) -> np.ndarray:
        """(3, 17): median, 5 % and 95 % of one banded quantity per joint."""
        return self.bands[name]


def monte_carlo_bands(
    build: Build, n_samples: int = 1000, seed: int = 0, chunk_rows: int = MC_CHUNK_ROWS
) -> MonteCarloBands:
    """The bands of :func:`monte_carlo` ``(build, n_samples, seed)`` (:meth:`MonteCarlo.band` of
    each of :data:`BANDED`), the same numbers, in memory bounded whatever ``n_samples``
    (:func:`monte_carlo_bands_memory_bytes`): up to one chunk the samples are banded as they
    are; beyond, exactly, by :func:`codesign.parts.quantiles.streamed_percentiles`, which draws
    the chunks again for each of its passes (about 3 for 10^6 samples, 4 for 10^9).

    Raises:
      ResourceLimitError: the estimate is above the memory limit, checked before drawing.
      ValueError: ``n_samples`` < 1.
    """
    check_memory(
        monte_carlo_bands_memory_bytes(n_samples),
        "banding the Monte Carlo",
        f"{n_samples} samples, in chunks",
    )

    def columns() -> Iterator[np.ndarray]:
        for chunk in monte_carlo_chunks(build, n_samples, seed, chunk_rows):
            yield np.hstack([getattr(chunk, name) for name in BANDED])

    if n_samples <= chunk_rows:  # one chunk: banded as MonteCarlo.band does
        x = next(columns(), np.empty((0, len(BANDED) * N_JOINTS)))
        if not len(x):
            raise ValueError("bands of no samples")
        p = np.percentile(x, _BAND_PERCENTILES, axis=0)
    else:
        p = streamed_percentiles(columns, n_samples, _BAND_PERCENTILES)
    bands = {name: p[:, i * N_JOINTS : (i + 1) * N_JOINTS] for i, name in enumerate(BANDED)}
    return MonteCarloBands(seed, n_samples, bands)


@dataclass(frozen=True)
class PartMasses:
    """What the parts of each joint weigh (17,) [kg], cranial first: the brake (where it is set
    to a torque > 0), the fixed parts of every joint (encoder board, magnet:
    ``data/electronics.toml``), the two silicone pads (volume x specific gravity) and the
    springs (wire mass); ``head_kg`` what the head carries (the beak's force sensor).
    ``structure_kg`` (17,) is the vertebra's own structure and ``head_structure_kg`` the head's
    (``data/structure.toml``; the beak's mass is not in it: the model carries the beak in its
    own geoms). Each joint's parts sit on its own vertebra (uniformly along the link: the model
    has one capsule per vertebra). ``sources`` names where each kind of mass comes from."""

    brake_kg: np.ndarray
    electronics_kg: np.ndarray
    pads_kg: np.ndarray
    springs_kg: np.ndarray
    head_kg: float
    structure_kg: np.ndarray
    head_structure_kg: float
    sources: dict[str, str]

    @property
    def joint_kg(self) -> np.ndarray:
        """The parts on each vertebra (17,) [kg], its structure not included."""
        total: np.ndarray = self.brake_kg + self.electronics_kg + self.pads_kg + self.springs_kg
        return total

    @property
    def vertebra_kg(self) -> np.ndarray:
        """Each vertebra as built (17,) [kg]: its structure and its parts (``geometry.link_mass_kg``)."""
        total: np.ndarray = self.structure_kg + self.joint_kg
        return total

    @property
    def head_as_built_kg(self) -> float:
        """The head as built [kg]: its structure and the force sensor (``geometry.head_mass_kg``)."""
        return self.head_structure_kg + self.head_kg


def part_masses(build: Build) -> PartMasses:
    """The mass of every joint's parts and of the structure they sit on (:class:`PartMasses`)."""
    fixed, structure = load_fixed_parts(), load_structure()
    per_joint = sum(p.quantity * p.mass_kg for p in fixed if p.per == "joint")
    head = sum(p.quantity * p.mass_kg for p in fixed if p.per == "head")
    vertebra = sum(p.quantity * p.mass_kg for p in structure if p.per == "joint")
    skull = sum(p.quantity * p.mass_kg for p in structure if p.per == "head")
    brake = np.array([build.brake.mass_kg if j.brake_torque_Nm > 0 else 0.0 for j in build.joints])
    springs = np.array(
        [
            j.spring_count * (j.spring.mass_kg or 0.0) if j.ligament and j.spring is not None else 0.0
            for j in build.joints
        ]
    )
    b = build.brake.provenance["mass_kg"]

    def status(xs: Sequence[Any]) -> str:
        return "; ".join(f"{p.name}: {p.mass.status} ({p.mass.source})" for p in xs)

    sources = {
        "structure": status([p for p in structure if p.per in ("joint", "head")]),
        "brake": f"{build.brake.name}: {b.status} ({b.source})",
        "electronics": status([p for p in fixed if p.per == "joint"]),
        "head": status([p for p in fixed if p.per == "head"]),
        "pads": "pad volume x the silicone's specific gravity (materials.toml)",
        "springs": "wire volume x steel density (wire.toml [custom], assumed) for springs with known coils; "
        "0 where the catalogue lists no coil count",
    }
    return PartMasses(
        brake_kg=brake,
        electronics_kg=np.full(N_JOINTS, per_joint),
        pads_kg=np.array([j.pad_mass_kg for j in build.joints]),
        springs_kg=springs,
        head_kg=float(head),
        structure_kg=np.full(N_JOINTS, float(vertebra)),
        head_structure_kg=float(skull),
        sources=sources,
    )


def as_built_changes(
    build: Build,
    stiffness: Sequence[float] | None = None,
    pad_damping: Sequence[float] | None = None,
    brake_torque_Nm: Sequence[float] | None = None,
    ligament_N_per_m: Sequence[float] | None = None,
    name: str | None = None,
    masses: bool = True,
) -> dict[str, Any]:
    """What turns the target into what will be built (changes for
    :func:`codesign.design.changes.with_changes`): per-joint pad stiffness and hysteretic damping,
    the brakes as joint friction (``joints.friction_Nm``), the springs' rates as
    ``ligaments.stiffness_N_per_m`` and, with ``masses``, each vertebra as built
    (``geometry.link_mass_kg``: its structure plus its parts, :attr:`PartMasses.vertebra_kg`)
    and the head as built (``geometry.head_mass_kg``: its structure plus the force sensor),
    replacing the target's masses; everything else stays as in the target. Defaults are the
    nominal build; a Monte Carlo sample passes its own values."""
    j = build.joints
    stiffness = [x.predicted_stiffness for x in j] if stiffness is None else stiffness
    pad_damping = [x.pad_damping for x in j] if pad_damping is None else pad_damping
    brake_torque_Nm = [x.brake_torque_Nm for x in j] if brake_torque_Nm is None else brake_torque_Nm
    changes: dict[str, Any] = {
        "name": name or f"{build.morphology.name}_as_built",
        "description": (
            f"As built from {build.morphology.name}: silicone pads, friction brakes, stock springs"
        ),
        "joints": {
            "layout": "per_joint",
            "stiffness_Nm_per_rad": [float(x) for x in stiffness],
            "damping_Nms_per_rad": [float(x) for x in pad_damping],
            "friction_Nm": [float(x) for x in brake_torque_Nm],
        },
    }
    if build.morphology.ligaments.enabled:
        rates = [x.predicted_ligament_N_per_m for x in j] if ligament_N_per_m is None else ligament_N_per_m
        changes["ligaments.stiffness_N_per_m"] = [float(x) for x in rates]
    if masses:
        pm = part_masses(build)
        changes["geometry.link_mass_kg"] = [float(m) for m in pm.vertebra_kg]
        changes["geometry.head_mass_kg"] = pm.head_as_built_kg
    return changes


def as_built_morphology(build: Build, **kwargs: Any) -> Morphology:
    """The as-built design itself (a :class:`Morphology`): the target with
    :func:`as_built_changes` (keyword arguments go there). What a study in part space evaluates."""
    src = f"{build.morphology.name} (as built)"
    return with_changes(build.morphology, as_built_changes(build, **kwargs), src)


def as_built_dict(
    build: Build,
    stiffness: Sequence[float] | None = None,
    pad_damping: Sequence[float] | None = None,
    brake_torque_Nm: Sequence[float] | None = None,
    ligament_N_per_m: Sequence[float] | None = None,
    name: str | None = None,
    masses: bool = True,
) -> dict[str, Any]:
    """The spec (file layout) of what will be built: the target with :func:`as_built_changes`."""
    changes = as_built_changes(build, stiffness, pad_damping, brake_torque_Nm, ligament_N_per_m, name, masses)
    return changed_spec(build.morphology.raw, changes, build.morphology.source)


def buildability(
    morph: Morphology, tolerance_pct: float = DEFAULT_TOLERANCE_PCT, *, as_built: bool = False
) -> dict[str, float | None]:
    """What a study constraint reads of :func:`map_design`: the worst per cent error of any
    joint's S, D or ligament (``hardware_error_pct``) and how many joints miss the tolerance
    (``hardware_unreachable``; the strain at the target's motion included). With ``as_built``,
    also the worst pad strain [%] at the motion of the neck as built
    (``hardware_pad_strain_pct``, :func:`check_strain_as_built`: one more short simulation,
    where the neck as built moves more than its target); None without.

    Raises:
      SimulationDiverged: the design (or, with ``as_built``, the neck as built) blew up.
    """
    b = map_design(morph, tolerance_pct=tolerance_pct)
    out: dict[str, float | None] = {
        "hardware_error_pct": b.max_error_pct,
        "hardware_unreachable": float(len(b.unreachable)),
        "hardware_pad_strain_pct": None,
    }
    if as_built:
        checked = check_strain_as_built(b)
        out["hardware_pad_strain_pct"] = 100.0 * max(j.as_built_pad_strain for j in checked.joints)
    return out


def mould_label(diameter_m: float, thickness_m: float, offset_m: float) -> str:
    """The name of one pad geometry of the catalogue: ``d8_t4_r7`` is a disc 8 mm across and 4 mm
    thick, its centre 7 mm from the hinge axle (the mould makes the disc, the spacer places it)."""
    return f"d{1e3 * diameter_m:g}_t{1e3 * thickness_m:g}_r{1e3 * offset_m:g}"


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
    return [label for label, fit in zip(_grid_labels(grid), ok, strict=True) if fit]


@dataclass(frozen=True)
class JointParts:
    """The parts chosen for one joint (a trial of a study in part space): the silicone (a key of
    the library), the pad geometry [m], the brake's set torque [Nm] (0: no brake), the spring
    and how many side by side (None, 0 without ligaments), and the ``region`` label the sheet
    groups the joint under (one casting batch)."""

    material: str
    diameter_m: float
    thickness_m: float
    offset_m: float
    brake_torque_Nm: float
    spring: Spring | None = None
    spring_count: int = 0
    region: str = "neck"


def build_from_parts(
    morph: Morphology,
    parts: Sequence[JointParts],
    motion: JointMotion,
    *,
    brake: str = "mk08",
    tolerance_pct: float = DEFAULT_TOLERANCE_PCT,
) -> Build:
    """The :class:`Build` of parts chosen directly (17 :class:`JointParts`, cranial first), not
    mapped from targets: each joint's pad stiffness S = joint_pad_stiffness(E_nominal, d, t, r)
    and hysteretic damping k tan(delta) / w from the pad physics (:mod:`codesign.parts.pads`),
    the brake at its set torque, the springs' rates. The build's target
    (``Build.morphology``) is ``morph`` with what the parts give: per-joint S, D = pad damping
    plus the brake's equivalent viscous damping at ``motion`` (energy per cycle), the springs'
    rates as ligament rates; every error is 0 by construction. ``motion`` only sets the brakes'
    equivalent damping and the pads' strain check: :func:`as_built_morphology` of the result
    (what a trial in part space simulates: brakes as joint friction, part masses on the
    vertebrae) does not depend on it. A joint is flagged where its pad breaks the envelope or
    the strain limit at ``motion``'s peak angle, its brake is outside the brake's range, or its
    springs do not fit the ligament.

    Raises:
      SpecError: not 17 joints, an unknown silicone or brake key.
    """
    from codesign.exceptions import SpecError

    if len(parts) != N_JOINTS:
        raise SpecError("parts", "parts", len(parts), f"expected {N_JOINTS} joints, cranial first")
    library = load_materials()
    brakes = load_brakes()
    if brake not in brakes:
        raise SpecError("--brake", "brake", brake, f"expected one of: {', '.join(brakes)}")
    the_brake = brakes[brake]
    for p in parts:
        if p.material not in library:
            raise SpecError("parts", "material", p.material, f"expected keys of: {', '.join(library)}")
    catalog = load_pad_catalog()
    g, lig = morph.geometry, morph.ligaments
    w, f = motion.omega_rad_per_s, motion.frequency_Hz
    amp = motion.equivalent_amplitude_rad
    stiff, pad_c, brake_c = np.empty(N_JOINTS), np.empty(N_JOINTS), np.empty(N_JOINTS)
    for k, p in enumerate(parts):
        mat = library[p.material]
        stiff[k] = float(
            joint_pad_stiffness_Nm_per_rad(mat.nominal_modulus_Pa, p.diameter_m, p.thickness_m, p.offset_m)
        )
        pad_c[k] = float(hysteretic_damping_Nms_per_rad(stiff[k], tan_delta(mat, f), w))
        brake_c[k] = float(brake_equivalent_damping_Nms_per_rad(p.brake_torque_Nm, w, float(amp[k])))
    rates = np.array([p.spring_count * p.spring.rate_N_per_m if p.spring is not None else 0.0 for p in parts])
    changes: dict[str, Any] = {
        "name": morph.name,
        "joints": {
            "layout": "per_joint",
            "stiffness_Nm_per_rad": [float(x) for x in stiff],
            "damping_Nms_per_rad": [float(x) for x in pad_c + brake_c],
        },
    }
    if lig.enabled:
        changes["ligaments.stiffness_N_per_m"] = [float(x) for x in rates]
    target = with_changes(morph, changes, f"{morph.name} (from its parts)")
    pretension = ligament_pretension_N(target)
    spans = ligament_spans(target)
    stretch_stop = np.array([s.height_m for s in spans]) * np.radians(
        -np.array([lo for lo, _ in g.joint_range_deg])
    )
    rows: list[JointBuild] = []
    for k, (j, p) in enumerate(zip(JOINT_NAMES, parts, strict=True)):
        flags: list[str] = []
        peak = float(motion.peak_angle_rad[k])
        fit = fits_joint(
            catalog, np.array(p.diameter_m), np.array(p.thickness_m), np.array(p.offset_m), g.link_radius_m,
            g.link_length_m[k], peak,
        )  # fmt: skip
        if not bool(fit):
            flags.append("the pad breaks the joint's envelope or strain limit at its peak angle")
        if not the_brake.torque_min_Nm <= p.brake_torque_Nm <= the_brake.torque_max_Nm:
            flags.append(
                f"brake torque {p.brake_torque_Nm:g} Nm outside the brake's range "
                f"{the_brake.torque_min_Nm:g}-{the_brake.torque_max_Nm:g} Nm"
            )
        mat = library[p.material]
        ligament: dict[str, Any] = {
            "ligament": False, "target_ligament_N_per_m": 0.0, "spring_part": "", "spring_count": 0,
            "predicted_ligament_N_per_m": 0.0, "ligament_error": 0.0, "pretension_N": 0.0,
            "spring_peak_force_N": 0.0, "ligament_joint_stiffness": 0.0,
        }  # fmt: skip
        installed = 0.0
        if lig.enabled:
            if p.spring is None or p.spring_count < 1:
                raise SpecError(
                    "parts", f"spring[{j}]", p.spring, "the design has ligaments: each joint needs a spring"
                )
            span = spans[k]
            span_m = float(ligament_length_m(0.0, span.before_m, span.after_m, span.height_m))
            n, pre = p.spring_count, float(pretension[k])
            if n * p.spring.outside_diameter_m > 2.0 * g.link_radius_m + 1e-12:
                flags.append(f"{n} springs side by side wider than the vertebra")
            flags += _spring_problems(p.spring, n, pre, float(stretch_stop[k]), span_m)
            installed = _installed_length_m(p.spring, pre / n) or 0.0
            ligament = {
                "ligament": True,
                "target_ligament_N_per_m": float(rates[k]),
                "spring_part": p.spring.part,
                "spring_count": n,
                "predicted_ligament_N_per_m": float(rates[k]),
                "ligament_error": 0.0,
                "pretension_N": pre,
                "spring_peak_force_N": pre / n + p.spring.rate_N_per_m * float(stretch_stop[k]),
                "ligament_joint_stiffness": ligament_joint_stiffness_Nm_per_rad(
                    float(rates[k]), pre, span.before_m, span.after_m, span.height_m
                ),
            }
        pad_mass = catalog.pads_per_joint * math.pi * p.diameter_m**2 / 4 * p.thickness_m * _density(mat)
        rows.append(
            JointBuild(
                joint=j,
                region=p.region,
                material=p.material,
                pad_diameter_m=p.diameter_m,
                pad_thickness_m=p.thickness_m,
                pad_offset_m=p.offset_m,
                pad_strain=float(pad_strain(p.offset_m, p.thickness_m, peak)),
                target_stiffness=float(stiff[k]),
                predicted_stiffness=float(stiff[k]),
                stiffness_error=0.0,
                target_damping=float(pad_c[k] + brake_c[k]),
                pad_damping=float(pad_c[k]),
                brake_torque_Nm=float(p.brake_torque_Nm),
                brake_damping=float(brake_c[k]),
                predicted_damping=float(pad_c[k] + brake_c[k]),
                damping_error=0.0,
                amplitude_rad=float(amp[k]),
                peak_angle_rad=peak,
                **ligament,
                flags=tuple(flags),
                spring=p.spring if lig.enabled else None,
                spring_installed_length_m=installed,
                pad_mass_kg=pad_mass if math.isfinite(pad_mass) else 0.0,
            )
        )
    region_material = {p.region: p.material for p in parts}
    springs = tuple(dict.fromkeys(p.spring for p in parts if p.spring is not None))
    return Build(target, tuple(rows), region_material, the_brake, motion, tolerance_pct, springs)
