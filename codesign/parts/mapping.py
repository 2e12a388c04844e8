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

import functools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from codesign.design.changes import changed_spec, with_changes
from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.exceptions import SpecError
from codesign.parts.brake_kind import DEFAULT_BRAKE
from codesign.parts.brakes import (
    Brake,
    energy_equivalent_amplitude_rad,
    harmonic_amplitude_rad,
    load_brakes,
)
from codesign.parts.electronics import load_fixed_parts, load_structure
from codesign.parts.kind import AS_BUILT_FLAG, Contribution, JointMotion, MappingJob, PartChoice, total
from codesign.parts.kinds import KINDS
from codesign.parts.pad_kind import mould_label, mould_labels, parse_mould_label
from codesign.parts.quantiles import percentile_working_bytes, streamed_percentiles
from codesign.parts.spring_kind import ligament_pretension_N
from codesign.parts.springs import Spring, load_springs
from codesign.serialize import json_ready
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
    "monte_carlo_chunks",
    "monte_carlo_bands",
    "MonteCarloBands",
    "BANDED",
    "as_built_changes",
    "as_built_dict",
    "buildability",
    "part_masses",
    "as_built_morphology",
    "JointParts",
    "build_from_parts",
    "mould_label",
    "parse_mould_label",
    "mould_labels",
    "check_strain_as_built",
]

DEFAULT_TOLERANCE_PCT = 10.0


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


#: The joint row's columns in the order the sheets have always had: the CSV's and the JSON's
#: column order, a file format that readers of stored sheets rely on, so it stays pinned rather
#: than derived (the summary's and the kinds' columns interleave in it). A new kind never edits
#: it: its columns not named here follow, in the registry's order, before ``flags`` and
#: ``reachable``.
_ROW_ORDER = (
    "joint", "region", "material", "pad_diameter_m", "pad_thickness_m", "pad_offset_m", "pad_strain",
    "target_stiffness", "predicted_stiffness", "stiffness_error", "target_damping", "pad_damping",
    "brake_torque_Nm", "brake_damping", "predicted_damping", "damping_error", "amplitude_rad",
    "peak_angle_rad",
    "ligament", "target_ligament_N_per_m", "spring_part", "spring_count", "predicted_ligament_N_per_m",
    "ligament_error", "pretension_N", "spring_peak_force_N", "ligament_joint_stiffness",
    "spring_installed_length_m", "pad_mass_kg", "as_built_peak_angle_rad", "as_built_pad_strain",
    "spring_custom", "spring_wire_m", "spring_outside_diameter_m", "spring_free_length_m",
    "spring_initial_tension_N", "spring_max_load_N",
)  # fmt: skip


@dataclass(frozen=True)
class JointBuild:
    """The parts of one joint and what they give: one :class:`~codesign.parts.kind.PartChoice`
    per kind of :data:`codesign.parts.kinds.KINDS` (``parts``, by kind) and the summary a reader
    needs: target and predicted stiffness S [Nm/rad] and damping D [Nms/rad] (pads' damping plus
    the brakes' equivalent at ``amplitude_rad``), their errors in per cent of the target, the
    motion's equivalent amplitude and peak angle [rad], ``flags`` naming every limit missed, and
    the peak angle of the as-built neck's own motion (``as_built_peak_angle_rad``; NaN until
    :func:`check_strain_as_built`). A part's columns are read by its kind
    (``j.parts["brake"].fields["brake_torque_Nm"]``), and so is the part object
    (``j.parts["spring"].part``: the :class:`~codesign.parts.springs.Spring`, None without one)."""

    joint: str
    region: str
    target_stiffness: float
    predicted_stiffness: float
    stiffness_error: float
    target_damping: float
    predicted_damping: float
    damping_error: float
    amplitude_rad: float
    peak_angle_rad: float
    parts: Mapping[str, PartChoice]
    flags: tuple[str, ...] = ()
    as_built_peak_angle_rad: float = math.nan

    @property
    def reachable(self) -> bool:
        return not self.flags

    @property
    def contribution(self) -> Contribution:
        """What the joint's parts give together (:func:`codesign.parts.kind.total`)."""
        return total([c.contribution for c in self.parts.values()])

    @property
    def errors_pct(self) -> list[float]:
        """Every per cent miss: S, D and each part's own (a ligament's rate)."""
        return [
            self.stiffness_error,
            self.damping_error,
            *(e for c in self.parts.values() for e in c.errors_pct),
        ]

    def row(self) -> dict[str, Any]:
        """The per-joint row of the build sheet (JSON/CSV ready): the summary and every part's
        columns, then the flags and whether the joint is reachable."""
        out: dict[str, Any] = {
            k: getattr(self, k) for k in self.__dataclass_fields__ if k not in ("flags", "parts")
        }
        for choice in self.parts.values():
            out.update(choice.fields)
        rank = {k: i for i, k in enumerate(_ROW_ORDER)}
        ordered = {k: out[k] for k in sorted(out, key=lambda k: rank.get(k, len(rank)))}
        ordered["flags"] = "; ".join(self.flags)
        ordered["reachable"] = self.reachable
        row: dict[str, Any] = json_ready(ordered)
        return row


def _pct(pred: float, target: float) -> float:
    return 100.0 * (pred - target) / target


def _joint(
    job: MappingJob, k: int, region: str, parts: dict[str, PartChoice], targets: tuple[float, float] | None
) -> JointBuild:
    """One joint's summary of its parts; ``targets`` (S, D) to map to, None: what the parts give
    (every error 0). The S and D misses are flagged after the first kind's flags (the joint's
    main part), before the others'."""
    c = total([p.contribution for p in parts.values()])
    s = float(c.stiffness_Nm_per_rad)
    d = float(c.damping_Nms_per_rad + c.equivalent_damping_Nms_per_rad)
    own: list[str] = []
    if targets is None:
        target_s, target_d, es, ed = s, d, 0.0, 0.0
    else:
        target_s, target_d = targets
        es, ed = _pct(s, target_s), _pct(d, target_d)
        if not abs(es) <= job.tolerance_pct:
            own.append(f"stiffness off by {es:+.1f} %")
        if not abs(ed) <= job.tolerance_pct:
            own.append(
                f"damping off by {ed:+.1f} %" + (" (the pad alone damps more)" if c.friction_Nm == 0 else "")
            )
    flags = [list(p.flags) for p in parts.values()]
    flags.insert(1, own)
    return JointBuild(
        joint=JOINT_NAMES[k], region=region, target_stiffness=target_s, predicted_stiffness=s,
        stiffness_error=es, target_damping=target_d, predicted_damping=d, damping_error=ed,
        amplitude_rad=float(job.motion.equivalent_amplitude_rad[k]),
        peak_angle_rad=float(job.motion.peak_angle_rad[k]), parts=parts,
        flags=tuple(f for group in flags for f in group),
    )  # fmt: skip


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
        return float(max(abs(e) for j in self.joints for e in j.errors_pct))

    @property
    def strained_as_built(self) -> list[str]:
        """The joints a part of which misses its limits at the as-built motion (a pad strained
        past the catalogue's limit: :func:`check_strain_as_built`)."""
        return [j.joint for j in self.joints if any(AS_BUILT_FLAG in f for f in j.flags)]


def _job(
    morph: Morphology, motion: JointMotion, tolerance_pct: float, options: Mapping[str, Any]
) -> MappingJob:
    """The job every kind chooses from; ``make_up`` asks the kinds after the one asking."""
    names = list(KINDS)

    def make_up(asking: str, residual: np.ndarray) -> np.ndarray:
        added = np.zeros_like(residual)
        for name in names[names.index(asking) + 1 :]:
            added = added + KINDS[name].makes_up(job, residual - added)
        return added

    region = {j: name for name, joints in morph.joints.regions.items() for j in joints}
    job = MappingJob(
        morph, motion, tolerance_pct, dict(options), np.array(morph.joints.stiffness_Nm_per_rad),
        np.array(morph.joints.damping_Nms_per_rad), region, make_up,
    )  # fmt: skip
    return job


def _build(
    job: MappingJob, chosen: Mapping[str, tuple[PartChoice, ...]], regions: Sequence[str], mapped: bool,
    region_material: Mapping[str, str],
) -> Build:  # fmt: skip
    joints = []
    for k in range(N_JOINTS):
        parts = {name: chosen[name][k] for name in KINDS}
        targets = (float(job.stiffness[k]), float(job.damping[k])) if mapped else None
        joints.append(_joint(job, k, regions[k], parts, targets))
    springs = job.options.get("springs") or ()
    brake = load_brakes()[job.options.get("brake", "mk08")]
    return Build(
        job.morph, tuple(joints), region_material, brake, job.motion, job.tolerance_pct, tuple(springs)
    )


def map_design(
    morph: Morphology,
    motion: JointMotion | None = None,
    *,
    tolerance_pct: float = DEFAULT_TOLERANCE_PCT,
    materials: Sequence[str] | None = None,
    springs: Sequence[Spring] | None = None,
    brake: str = DEFAULT_BRAKE,
    mould_policy: str = "shared",
    pads: Sequence[str] | None = None,
) -> Build:
    """Choose every kind's part (:data:`codesign.parts.kinds.KINDS`: material and pad, brake
    setting, spring) for every joint of ``morph``, kind after kind.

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
      SpecError: an unknown material, brake key, mould policy or pad. SimulationDiverged: while measuring.
    """
    options: dict[str, Any] = {
        "materials": materials,
        "brake": brake,
        "mould_policy": mould_policy,
        "pads": pads,
    }
    for kind in KINDS.values():
        kind.check_options(options)
    motion = measure_motion(morph) if motion is None else motion
    options["springs"] = load_springs() if springs is None else list(springs)
    job = _job(morph, motion, tolerance_pct, options)
    chosen: dict[str, tuple[PartChoice, ...]] = {}
    for name, kind in KINDS.items():
        chosen[name] = kind.choose(job, dict(chosen))
    regions = [job.region[j] for j in JOINT_NAMES]
    return _build(job, chosen, regions, True, _region_material(chosen, morph.joints.regions))


def check_strain_as_built(build: Build, motion: JointMotion | None = None) -> Build:
    """``build`` with every part re-checked at the motion of the neck as built
    (:meth:`PartKind.check_as_built` of each kind: the pads' strain).

    The pads are chosen (and their ``pad_strain`` checked) at the motion the build was
    mapped at: for :func:`map_design`, the target's, whose joints are viscously damped. What is
    built (:func:`as_built_morphology`: the brakes as Coulomb friction, the parts' masses on the
    vertebrae, each joint's stiffness from its pad) moves more. ``motion`` is that neck's motion
    (default: :func:`measure_motion` of :func:`as_built_morphology`, a short simulation); each
    joint records its peak angle there (``as_built_peak_angle_rad``) and its pads their strain
    (``as_built_pad_strain``), and a joint past the catalogue's ``max_strain`` is flagged
    (``pad strain 41.0 % as built > 30 %``), so it counts as missing its tolerance
    (:attr:`Build.unreachable`). The pad choice is left as it was.

    Raises:
      SimulationDiverged: the as-built design blew up while measuring.
    """
    motion = measure_motion(as_built_morphology(build)) if motion is None else motion
    joints = []
    for j, peak in zip(build.joints, motion.peak_angle_rad, strict=True):
        flags = [f for f in j.flags if AS_BUILT_FLAG not in f]  # a re-check replaces them
        parts = {}
        for name, kind in KINDS.items():
            parts[name], missed = kind.check_as_built(j.parts[name], float(peak))
            flags += missed
        joints.append(replace(j, parts=parts, as_built_peak_angle_rad=float(peak), flags=tuple(flags)))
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


def _drawn_after_offset(seed: int, offset: int, draws: int) -> np.random.Generator:
    return _drawn_after(seed, offset + draws)


def monte_carlo_chunks(
    build: Build, n_samples: int = 1000, seed: int = 0, chunk_rows: int = MC_CHUNK_ROWS
) -> Iterator[MonteCarlo]:
    """The samples of :func:`monte_carlo` ``(build, n_samples, seed)``, the same numbers bit for
    bit, as consecutive chunks of at most ``chunk_rows`` samples: memory bounded whatever
    ``n_samples``. The draws come in one stream, kind after kind of
    :data:`codesign.parts.kinds.KINDS` (:meth:`PartKind.sampler`: the pads' moduli and loss
    factors, the brakes' factors, the springs'), each kind reading its section with its own
    generator started at its offset in that stream; a chunk is the sum of every kind's
    :class:`~codesign.parts.kind.Contribution`."""
    draws, offset = [], 0
    for kind in KINDS.values():
        used, draw = kind.sampler(build, n_samples, functools.partial(_drawn_after_offset, seed, offset))
        draws.append(draw)
        offset += used
    for start in range(0, n_samples, chunk_rows):
        m = min(chunk_rows, n_samples - start)
        c = Contribution(
            *(
                x if isinstance(x, np.ndarray) else np.full((m, N_JOINTS), x)
                for x in total([draw(m) for draw in draws])
            )
        )
        damping = c.damping_Nms_per_rad + c.equivalent_damping_Nms_per_rad
        yield MonteCarlo(
            seed, c.stiffness_Nm_per_rad, c.damping_Nms_per_rad, c.friction_Nm, damping, c.ligament_N_per_m
        )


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
    """What the parts of each joint weigh (17,) [kg], cranial first: ``kinds_kg`` each kind's
    parts by its :attr:`PartKind.mass_name` (the brake where set to a torque > 0, the two
    silicone pads' volume x specific gravity, the springs' wire: ``kinds_kg["pads"]``); the
    fixed parts of every joint (encoder board,
    magnet: ``data/electronics.toml``); ``head_kg`` what the head carries (the beak's force
    sensor). ``structure_kg`` (17,) is the vertebra's own structure and ``head_structure_kg``
    the head's (``data/structure.toml``; the beak's mass is not in it: the model carries the
    beak in its own geoms). Each joint's parts sit on its own vertebra (uniformly along the
    link: the model has one capsule per vertebra). ``sources`` names where each kind of mass
    comes from (the structure's first, then alphabetical)."""

    kinds_kg: Mapping[str, np.ndarray]
    electronics_kg: np.ndarray
    head_kg: float
    structure_kg: np.ndarray
    head_structure_kg: float
    sources: dict[str, str]

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """Each mass on a joint (17,) [kg] by name, in the mass table's order: alphabetical
        (brake, electronics, pads, springs; a further kind's by its name)."""
        named = {"electronics": self.electronics_kg, **self.kinds_kg}
        return {k: named[k] for k in sorted(named)}

    @property
    def joint_kg(self) -> np.ndarray:
        """The parts on each vertebra (17,) [kg], its structure not included."""
        total: np.ndarray = sum(self.columns.values(), np.zeros(N_JOINTS))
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

    def status(xs: Sequence[Any]) -> str:
        return "; ".join(f"{p.name}: {p.mass.status} ({p.mass.source})" for p in xs)

    sources = {
        "structure": status([p for p in structure if p.per in ("joint", "head")]),
        "electronics": status([p for p in fixed if p.per == "joint"]),
        "head": status([p for p in fixed if p.per == "head"]),
        **{kind.mass_name: kind.mass_source(build) for kind in KINDS.values()},
    }
    return PartMasses(
        kinds_kg={
            kind.mass_name: np.array([j.parts[name].mass_kg for j in build.joints])
            for name, kind in KINDS.items()
        },
        electronics_kg=np.full(N_JOINTS, per_joint),
        head_kg=float(head),
        structure_kg=np.full(N_JOINTS, float(vertebra)),
        head_structure_kg=float(skull),
        sources={"structure": sources.pop("structure"), **{k: sources[k] for k in sorted(sources)}},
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
    c = [j.contribution for j in build.joints]
    stiffness = [x.stiffness_Nm_per_rad for x in c] if stiffness is None else stiffness
    pad_damping = [x.damping_Nms_per_rad for x in c] if pad_damping is None else pad_damping
    brake_torque_Nm = [x.friction_Nm for x in c] if brake_torque_Nm is None else brake_torque_Nm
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
        rates = [x.ligament_N_per_m for x in c] if ligament_N_per_m is None else ligament_N_per_m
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
        out["hardware_pad_strain_pct"] = 100.0 * max(
            j.parts["pad"].fields["as_built_pad_strain"] for j in checked.joints
        )
    return out


@dataclass(frozen=True)
class JointParts:
    """The parts chosen for one joint (a trial of a study in part space): each kind's own part
    by kind (``parts``: a :class:`~codesign.parts.pad_kind.PadPart`, a
    :class:`~codesign.parts.brake_kind.BrakeSetting`, a
    :class:`~codesign.parts.spring_kind.SpringPart`, ...), and the ``region`` label the sheet
    groups the joint under (one casting batch)."""

    parts: Mapping[str, Any]
    region: str = "neck"


def build_from_parts(
    morph: Morphology,
    parts: Sequence[JointParts],
    motion: JointMotion,
    *,
    brake: str = DEFAULT_BRAKE,
    tolerance_pct: float = DEFAULT_TOLERANCE_PCT,
) -> Build:
    """The :class:`Build` of parts chosen directly (17 :class:`JointParts`, cranial first), not
    mapped from targets: what each kind's part gives (:meth:`PartKind.nominal`: the pads'
    stiffness and hysteretic damping at the nominal modulus, the brake at its set torque, the
    springs' rates). The build's target (``Build.morphology``) is ``morph`` with what the parts
    give: per-joint S, D = the viscous damping plus the friction's equivalent at ``motion``
    (energy per cycle), the springs' rates as ligament rates; every error is 0 by construction.
    ``motion`` only sets the brakes' equivalent damping and the pads' strain check:
    :func:`as_built_morphology` of the result (what a trial in part space simulates: brakes as
    joint friction, part masses on the vertebrae) does not depend on it. Each kind flags what
    misses its limits (:meth:`PartKind.given`: a pad past the envelope or strain limit, a brake
    outside its range, springs that do not fit the ligament).

    Raises:
      SpecError: not 17 joints, an unknown silicone or brake key.
    """
    if len(parts) != N_JOINTS:
        raise SpecError("parts", "parts", len(parts), f"expected {N_JOINTS} joints, cranial first")
    options = {"brake": brake}
    for kind in KINDS.values():
        kind.check_options(options)
    job = _job(morph, motion, tolerance_pct, options)
    c = [
        total([kind.nominal(job, p.parts[name], k) for name, kind in KINDS.items()])
        for k, p in enumerate(parts)
    ]
    changes: dict[str, Any] = {
        "name": morph.name,
        "joints": {
            "layout": "per_joint",
            "stiffness_Nm_per_rad": [float(x.stiffness_Nm_per_rad) for x in c],
            "damping_Nms_per_rad": [
                float(x.damping_Nms_per_rad + x.equivalent_damping_Nms_per_rad) for x in c
            ],
        },
    }
    if morph.ligaments.enabled:
        changes["ligaments.stiffness_N_per_m"] = [float(x.ligament_N_per_m) for x in c]
    target = with_changes(morph, changes, f"{morph.name} (from its parts)")
    job = _job(target, motion, tolerance_pct, options)
    chosen = {name: kind.given(job, [p.parts[name] for p in parts]) for name, kind in KINDS.items()}
    regions = [p.region for p in parts]
    grouped: dict[str, list[str]] = {}
    for j, region in zip(JOINT_NAMES, regions, strict=True):
        grouped.setdefault(region, []).append(j)
    build = _build(job, chosen, regions, False, _region_material(chosen, grouped))
    springs = tuple(dict.fromkeys(c.part for k in chosen.values() for c in k if isinstance(c.part, Spring)))
    return replace(build, springs=springs)


def _region_material(
    chosen: Mapping[str, tuple[PartChoice, ...]], regions: Mapping[str, Sequence[str]]
) -> dict[str, str]:
    """The material of each region (``regions``: its joints) by the first kind, the pads'
    silicone (the same at every joint of a region: one casting batch)."""
    first = chosen[next(iter(KINDS))]
    return {name: first[JOINT_NAMES.index(js[0])].fields.get("material", "") for name, js in regions.items()}
