"""The friction brake of a joint (:class:`BrakeKind`, ``data/brakes.toml``): set to make up the
damping the pads leave, simulated as Coulomb friction; its part of the build sheet (the brakes
to order, their settings) and of a part-space study (``brake_Nm``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from codesign.design.spec import N_JOINTS, Morphology, read_number
from codesign.exceptions import SpecError
from codesign.parts.brakes import (
    brake_equivalent_damping_Nms_per_rad,
    brake_torque_for_damping_Nm,
    load_brakes,
)
from codesign.parts.kind import (
    Contribution,
    KindSheet,
    MappingJob,
    PartChoice,
    Sampler,
    SheetTable,
    cell,
)

if TYPE_CHECKING:
    from codesign.parts.mapping import Build

__all__ = ["BrakeKind", "BrakeSetting", "DEFAULT_BRAKE"]

#: The brake of every joint unless an option names another (data/brakes.toml): the robot's.
DEFAULT_BRAKE = "mk08"


class BrakeSetting(NamedTuple):
    """A joint's brake given directly (a part-space trial's): its set torque [Nm] (0: no brake)."""

    brake_torque_Nm: float


class BrakeKind:
    """The friction brake of every joint (``data/brakes.toml``, option ``brake``): set to make
    up the damping the pads leave, tau = (D - c_pad) pi w theta_eq / 4, clipped to its range;
    simulated as Coulomb friction; Monte Carlo over its setting spread; weighs its mass where
    set to a torque > 0."""

    name = "brake"
    mass_name = "brake"
    region_group: str | None = None
    parameters: Mapping[str, str] = {"brake_Nm": "float"}
    parameter_groups: Mapping[str, tuple[str, ...]] = {"brake": ("brake_Nm",)}
    csv_names: Mapping[str, str] = {"brake_damping": "brake_damping_Nms_per_rad"}

    def needed(self, morph: Morphology) -> bool:
        return True

    def check_options(self, options: Mapping[str, Any]) -> None:
        brakes, key = load_brakes(), options.get("brake", DEFAULT_BRAKE)
        if key not in brakes:
            raise SpecError("--brake", "brake", key, f"expected one of: {', '.join(brakes)}")

    @staticmethod
    def brake(job: MappingJob) -> Any:
        """The :class:`codesign.parts.brakes.Brake` of the job (option ``brake``, default mk08)."""
        return load_brakes()[job.options.get("brake", DEFAULT_BRAKE)]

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

    def nominal(self, job: MappingJob, part: BrakeSetting, k: int) -> Contribution:
        return self._choice(job, k, float(part.brake_torque_Nm)).contribution

    def given(self, job: MappingJob, parts: Sequence[BrakeSetting]) -> tuple[PartChoice, ...]:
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
                friction_Nm=tau,
                equivalent_damping_Nms_per_rad=brake_equivalent_damping_Nms_per_rad(tau, w, amp),
            )

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Build, rng: np.random.Generator) -> Contribution:
        spread = build.brake.setting_spread
        return Contribution(
            0.0, 0.0, float(choice.fields["brake_torque_Nm"] * rng.uniform(1 - spread, 1 + spread))
        )

    def check_as_built(self, choice: PartChoice, peak_angle_rad: float) -> tuple[PartChoice, tuple[str, ...]]:
        return choice, ()

    def sheet(self, build: Build, rows: Sequence[Mapping[str, Any]]) -> KindSheet:
        b = build.brake
        n_brakes = sum(1 for j in build.joints if j.parts[self.name].fields["brake_torque_Nm"] > 0)
        order = {
            "kind": "brake",
            "part": b.part_number or b.name,
            "maker": b.maker,
            "quantity": n_brakes,
            "dimensions": "on the joint axle; " + (b.setting or "set by its knob"),
            "mass_g": round(1e3 * b.mass_kg, 3),
            "source": "; ".join(
                f"{k}: {v.status} ({v.source})" for k, v in b.provenance.items() if k != "used_on_robot"
            ),
        }
        settings = tuple(
            (r["joint"], r["torque_Nm"], r["setting"], r["amplitude_rad"], r["harmonic_amplitude_rad"])
            for r in brake_settings(build)
        )
        columns = (
            "joint",
            "torque [Nm]",
            "setting",
            "energy-equivalent amplitude [rad]",
            "harmonic amplitude [rad]",
        )
        note = f"Brake {b.name}: torque range {b.torque_min_Nm:g}-{b.torque_max_Nm:g} Nm" + (
            ""
            if b.verified
            else " -- UNSOURCED ASSUMPTION: the MK08's torque range, setting resolution and mass are not "
            "sourced; confirm them against Tsubakimoto's MK08 torque curve before setting the brakes"
        )
        return KindSheet(
            joint_columns=tuple({"brake [Nm]": r["brake_torque_Nm"]} for r in rows),
            bill_of_materials={
                "brakes": {
                    "model": b.name,
                    "maker": b.maker,
                    "part_number": b.part_number,
                    "quantity": n_brakes,
                }
            },
            parts=(order,) if n_brakes else (),
            tables=(SheetTable("Brake settings", columns, settings, "set"),),
            notes=(note + ".",),
            summary={
                "brake": {"model": b.name, "verified": b.verified},
                "brake_settings": brake_settings(build),
            },
        )

    def parameter(
        self, source: str, where: str, part: str, table: Mapping[str, Any], base: Morphology,
        joints: Sequence[str],
    ) -> dict[str, Any]:  # fmt: skip
        """low, high and step of a brake setting [Nm]: inside the brake's range, on its resolution."""
        brake = load_brakes()[DEFAULT_BRAKE]
        lo_b, hi_b, res = brake.torque_min_Nm, brake.torque_max_Nm, brake.torque_resolution_Nm
        rng = f"the {brake.name}'s range {lo_b:g}-{hi_b:g} Nm (data/brakes.toml, an assumption)"
        low = read_number(source, f"{where}.low", table.get("low", lo_b))
        high = read_number(source, f"{where}.high", table.get("high", hi_b))
        for key, x in (("low", low), ("high", high)):
            if not lo_b <= x <= hi_b:
                raise SpecError(source, f"{where}.{key}", x, f"expected a torque within {rng}")
        if low >= high:
            raise SpecError(source, f"{where}.low", low, f"expected low < high = {high}")
        if table.get("log", False) is not False:
            raise SpecError(
                source, f"{where}.log", table["log"], "a brake setting is on its resolution's grid: no log"
            )
        step = table.get("step", res if res > 0 else None)
        if step is not None:
            step = read_number(source, f"{where}.step", step, positive=True)
            on_grid = f"expected a multiple of the brake's resolution {res:g} Nm"
            if res > 0 and not _multiple(step, res):
                raise SpecError(source, f"{where}.step", step, on_grid)
            if not _multiple(high - low, step):
                raise SpecError(
                    source, f"{where}.high", high, f"expected high - low a multiple of the step {step:g} Nm"
                )
            if res > 0 and not _multiple(low, res):
                raise SpecError(source, f"{where}.low", low, on_grid)
        return {"low": low, "high": high, "step": step}

    def parts_for(self, base: Morphology, values: Sequence[Mapping[str, Any]]) -> tuple[BrakeSetting, ...]:
        return tuple(BrakeSetting(float(v["brake_Nm"])) for v in values)

    def recorded(self, choice: PartChoice) -> dict[str, Any]:
        return {"brake_Nm": round(choice.fields["brake_torque_Nm"], 9)}


def _multiple(x: float, step: float) -> bool:
    q = x / step
    return abs(q - round(q)) < 1e-6


def brake_settings(build: Build) -> list[dict[str, Any]]:
    """Per joint: the brake torque [Nm] and how to set it in the brake's own terms."""
    b = build.brake
    out = []
    for k, j in enumerate(build.joints):
        tau = j.parts["brake"].fields["brake_torque_Nm"]
        out.append(
            {
                "joint": j.joint,
                "torque_Nm": tau,
                "setting": "brake off (released)"
                if tau <= 0
                else f"{cell(tau)} Nm: {b.setting or 'set by its knob'}",
                "amplitude_rad": j.amplitude_rad,
                "harmonic_amplitude_rad": float(build.motion.harmonic_amplitude_rad[k]),
            }
        )
    return out
