"""The part-kind protocol: every registered kind implements it, and a kind registered in a test
(a toy torsion spring) reaches a joint's build, the as-built design, the masses, the Monte Carlo
and the build sheet's rows without any other edit."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from codesign.app.hardware.build_sheet import csv_columns, joint_rows
from codesign.design.spec import N_JOINTS, morphology_from_dict
from codesign.parts import (
    KINDS,
    Contribution,
    MappingJob,
    PartChoice,
    PartKind,
    as_built_changes,
    given_motion,
    map_design,
    monte_carlo_chunks,
    part_masses,
)

PROTOCOL = (
    "name", "mass_name", "csv_names", "parameters", "parameter_groups", "needed", "check_options", "choose",
    "makes_up", "mass_source", "nominal", "given", "sampler", "draw_one",
)  # fmt: skip


def test_every_registered_kind_implements_the_protocol():
    assert list(KINDS) == ["pad", "brake", "spring"]
    for name, kind in KINDS.items():
        assert isinstance(kind, PartKind), name
        assert kind.name == name
        assert all(hasattr(kind, a) for a in PROTOCOL), name
        assert set(kind.parameters) == {p for group in kind.parameter_groups.values() for p in group}


class TorsionSpring:
    """A toy kind: a torsion spring of 0.01 Nm/rad and 2 g at every joint, its rate drawn
    +-10 % in the Monte Carlo."""

    name = "torsion"
    mass_name = "torsion_springs"
    csv_names: Mapping[str, str] = {"torsion_rate": "torsion_rate_Nm_per_rad"}
    parameters: Mapping[str, str] = {}
    parameter_groups: Mapping[str, tuple[str, ...]] = {}
    rate = 0.01

    def needed(self, morph: Any) -> bool:
        return False

    def check_options(self, options: Mapping[str, Any]) -> None:
        return None

    def _choice(self) -> PartChoice:
        return PartChoice(self.name, {"torsion_rate": self.rate}, Contribution(self.rate), 0.002)

    def choose(self, job: MappingJob, chosen: Mapping[str, Any]) -> tuple[PartChoice, ...]:
        return tuple(self._choice() for _ in range(N_JOINTS))

    def makes_up(self, job: MappingJob, residual: np.ndarray) -> np.ndarray:
        return np.zeros_like(residual)

    def mass_source(self, build: Any) -> str:
        return "toy"

    def nominal(self, job: MappingJob, part: Any, k: int) -> Contribution:
        return Contribution(self.rate)

    def given(self, job: MappingJob, parts: Sequence[Any]) -> tuple[PartChoice, ...]:
        return self.choose(job, {})

    def sampler(self, build: Any, n: int, stream: Callable[[int], np.random.Generator]) -> Any:
        rng = stream(0)

        def draw(m: int) -> Contribution:
            z = np.zeros((m, N_JOINTS))
            return Contribution(self.rate * rng.uniform(0.9, 1.1, size=(m, N_JOINTS)), z, z, z, z)

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Any, rng: np.random.Generator) -> Contribution:
        return choice.contribution


@pytest.fixture
def with_torsion(monkeypatch):
    kinds = {**KINDS, "torsion": TorsionSpring()}
    monkeypatch.setattr("codesign.parts.kinds.KINDS", kinds)
    monkeypatch.setattr("codesign.parts.mapping.KINDS", kinds)
    monkeypatch.setattr("codesign.app.hardware.build_sheet.KINDS", kinds)
    assert isinstance(kinds["torsion"], PartKind)
    return kinds


def test_a_kind_registered_in_a_test_appears_in_the_build_and_the_sheet(with_torsion):
    morph = morphology_from_dict({"name": "fixed"})
    motion = given_motion(morph, 0.1)
    build = map_design(morph, motion)
    j = build.joints[0]
    assert list(j.parts) == ["pad", "brake", "spring", "torsion"]
    assert j.torsion_rate == 0.01
    # its stiffness adds to the pad's, in the prediction and in the design as built
    assert j.predicted_stiffness == pytest.approx(j.parts["pad"].contribution.stiffness_Nm_per_rad + 0.01)
    built = as_built_changes(build)["joints"]["stiffness_Nm_per_rad"]
    assert built[0] == pytest.approx(j.predicted_stiffness)
    pm = part_masses(build)
    assert pm.torsion_springs_kg == pytest.approx(np.full(N_JOINTS, 0.002))
    assert "torsion_springs" in pm.sources
    rows = joint_rows(build)
    assert rows[0]["torsion_rate"] == 0.01
    assert list(rows[0])[-3:] == ["torsion_rate", "flags", "reachable"]
    assert "torsion_rate_Nm_per_rad" in csv_columns(rows)
    chunk = next(monte_carlo_chunks(build, 50, seed=0))
    pad_only = next(monte_carlo_chunks(build, 50, seed=0)).stiffness - chunk.stiffness
    assert np.all(chunk.stiffness > 0) and np.allclose(pad_only, 0.0)


def test_the_monte_carlo_of_the_kinds_is_the_stream_it_always_was():
    """The kinds draw in one stream, in the registry's order: the pad's moduli and loss factors,
    then the brakes' factors, then the springs' (the numbers of every stored build sheet)."""
    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    chunk = next(monte_carlo_chunks(build, 20, seed=3))
    used = len({j.material for j in build.joints})
    rng = np.random.default_rng(3)
    rng.uniform(size=2 * used * 20)  # the pads' section
    factor = rng.uniform(1 - build.brake.setting_spread, 1 + build.brake.setting_spread, size=(20, N_JOINTS))
    assert chunk.brake_torque_Nm == pytest.approx(
        factor * np.array([j.brake_torque_Nm for j in build.joints])
    )
