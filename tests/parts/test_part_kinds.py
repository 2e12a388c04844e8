"""The part-kind protocol: every registered kind implements it, and a kind registered in a test
(a toy torsion spring) reaches a joint's build, the as-built design, the masses, the Monte Carlo,
the build sheet (its rows, its own table in the Markdown and HTML, the JSON) and a part-space
study's parameters without any other edit."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from codesign.app.hardware.build_sheet import csv_columns, joint_rows, summary, write_build_sheet
from codesign.design.spec import JOINT_NAMES, N_JOINTS, morphology_from_dict
from codesign.parts import (
    KINDS,
    Contribution,
    KindSheet,
    MappingJob,
    PartChoice,
    PartKind,
    SheetTable,
    as_built_changes,
    as_built_morphology,
    given_motion,
    map_design,
    monte_carlo_chunks,
    part_masses,
)
from codesign.parts.kind import range_fields
from codesign.search.parts_space import parts_record
from codesign.search.study import load_study

PROTOCOL = (
    "name", "mass_name", "csv_names", "parameters", "parameter_groups", "region_group", "needed",
    "check_options", "choose", "makes_up", "mass_source", "nominal", "given", "sampler", "draw_one",
    "check_as_built", "sheet", "parameter", "parts_for", "recorded",
)  # fmt: skip


def test_every_registered_kind_implements_the_protocol():
    assert list(KINDS) == ["pad", "brake", "spring"]
    for name, kind in KINDS.items():
        assert isinstance(kind, PartKind), name
        assert kind.name == name
        assert all(hasattr(kind, a) for a in PROTOCOL), name
        assert set(kind.parameters) == {p for group in kind.parameter_groups.values() for p in group}


class TorsionSpring:
    """A toy kind: a torsion spring of 0.01 Nm/rad (or, in part space, the rate a study's
    ``torsion_Nm_per_rad`` gives it) and 2 g at every joint, its rate drawn +-10 % in the Monte
    Carlo; on the sheet a column of the joints table and a table of its own."""

    name = "torsion"
    mass_name = "torsion_springs"
    csv_names: Mapping[str, str] = {"torsion_rate": "torsion_rate_Nm_per_rad"}
    parameters: Mapping[str, str] = {"torsion_Nm_per_rad": "float"}
    parameter_groups: Mapping[str, tuple[str, ...]] = {"torsion": ("torsion_Nm_per_rad",)}
    region_group = None
    rate = 0.01

    def needed(self, morph: Any) -> bool:
        return False

    def check_options(self, options: Mapping[str, Any]) -> None:
        return None

    def _choice(self, rate: float | None = None) -> PartChoice:
        rate = self.rate if rate is None else rate
        return PartChoice(self.name, {"torsion_rate": rate}, Contribution(rate), 0.002)

    def choose(self, job: MappingJob, chosen: Mapping[str, Any]) -> tuple[PartChoice, ...]:
        return tuple(self._choice() for _ in range(N_JOINTS))

    def makes_up(self, job: MappingJob, residual: np.ndarray) -> np.ndarray:
        return np.zeros_like(residual)

    def mass_source(self, build: Any) -> str:
        return "toy"

    def nominal(self, job: MappingJob, part: Any, k: int) -> Contribution:
        return Contribution(self.rate if part is None else part)

    def given(self, job: MappingJob, parts: Sequence[Any]) -> tuple[PartChoice, ...]:
        return tuple(self._choice(p) for p in parts)

    def sampler(self, build: Any, n: int, stream: Callable[[int], np.random.Generator]) -> Any:
        rng = stream(0)

        def draw(m: int) -> Contribution:
            z = np.zeros((m, N_JOINTS))
            return Contribution(self.rate * rng.uniform(0.9, 1.1, size=(m, N_JOINTS)), z, z, z, z)

        return N_JOINTS * n, draw

    def draw_one(self, choice: PartChoice, build: Any, rng: np.random.Generator) -> Contribution:
        return choice.contribution

    def check_as_built(self, choice: PartChoice, peak_angle_rad: float) -> tuple[PartChoice, tuple[str, ...]]:
        return choice, ()

    def sheet(self, build: Any, rows: Sequence[Mapping[str, Any]]) -> KindSheet:
        rates = [j.parts[self.name].fields["torsion_rate"] for j in build.joints]
        return KindSheet(
            joint_columns=tuple({"torsion [Nm/rad]": r["torsion_rate"]} for r in rows),
            bill_of_materials={"torsion_springs": len(rates)},
            parts=({"kind": "torsion spring", "part": "TS-1", "maker": "toy", "quantity": len(rates),
                    "dimensions": "on the axle", "mass_g": 2.0, "source": "toy"},),
            tables=(SheetTable("Torsion springs", ("joint", "rate [Nm/rad]"),
                               tuple(zip(JOINT_NAMES, rates, strict=True))),),
            notes=("Torsion springs: a toy kind.",),
            summary={"torsion_springs": rates},
        )  # fmt: skip

    def parameter(
        self, source: str, where: str, part: str, table: Mapping[str, Any], base: Any, joints: Any
    ) -> Any:
        return range_fields(source, where, part, table)

    def parts_for(self, base: Any, values: Sequence[Mapping[str, Any]]) -> tuple[Any, ...]:
        return tuple(v.get("torsion_Nm_per_rad") for v in values)

    def recorded(self, choice: PartChoice) -> dict[str, Any]:
        return {"torsion_Nm_per_rad": choice.fields["torsion_rate"]}


@pytest.fixture
def with_torsion(monkeypatch):
    """The toy kind registered as a new kind is: one entry at the end of the registry."""
    monkeypatch.setitem(KINDS, "torsion", TorsionSpring())
    assert isinstance(KINDS["torsion"], PartKind)
    return KINDS


def test_a_kind_registered_in_a_test_appears_in_the_build_and_the_sheet(with_torsion):
    morph = morphology_from_dict({"name": "fixed"})
    motion = given_motion(morph, 0.1)
    build = map_design(morph, motion)
    j = build.joints[0]
    assert list(j.parts) == ["pad", "brake", "spring", "torsion"]
    assert j.parts["torsion"].fields["torsion_rate"] == 0.01
    # its stiffness adds to the pad's, in the prediction and in the design as built
    assert j.predicted_stiffness == pytest.approx(j.parts["pad"].contribution.stiffness_Nm_per_rad + 0.01)
    built = as_built_changes(build)["joints"]["stiffness_Nm_per_rad"]
    assert built[0] == pytest.approx(j.predicted_stiffness)
    pm = part_masses(build)
    assert pm.kinds_kg["torsion_springs"] == pytest.approx(np.full(N_JOINTS, 0.002))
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
    used = len({j.parts["pad"].fields["material"] for j in build.joints})
    rng = np.random.default_rng(3)
    rng.uniform(size=2 * used * 20)  # the pads' section
    factor = rng.uniform(1 - build.brake.setting_spread, 1 + build.brake.setting_spread, size=(20, N_JOINTS))
    assert chunk.brake_torque_Nm == pytest.approx(
        factor * np.array([j.parts["brake"].fields["brake_torque_Nm"] for j in build.joints])
    )


def test_the_toy_kinds_sheet_section_appears_in_the_markdown_html_and_json(with_torsion, tmp_path):
    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    write_build_sheet(build, tmp_path)
    md = (tmp_path / "build_sheet.md").read_text()
    assert "## Torsion springs\n\n| joint | rate [Nm/rad] |" in md
    assert "| C2 | 0.01 |" in md and "- Torsion springs: a toy kind." in md
    assert "torsion [Nm/rad] | flags |" in md  # its column of the joints table, before the flags
    assert "| torsion spring | TS-1 | toy | 17 |" in md  # its row of the parts list
    assert "torsion_springs [g]" in md  # its column of the masses
    page = (tmp_path / "build_sheet.html").read_text()
    assert "<h2>Torsion springs</h2>" in page and "<th>torsion [Nm/rad]</th>" in page
    s = summary(build)
    assert s["torsion_springs"] == [0.01] * N_JOINTS and s["bill_of_materials"]["torsion_springs"] == 17
    # sections to make come before those to set, in the registry's order: after the springs'
    assert md.index("## Springs") < md.index("## Torsion springs") < md.index("## Pad strain")


STUDY = """name = "p"
base = "../../morphologies/cranial_caudal.toml"
space = "parts"
fidelity = "quick"

[[parameters]]
part = "silicone"
choices = ["dragon_skin_10"]

[[parameters]]
part = "mould"
choices = ["d8_t8_r8"]

[[parameters]]
part = "brake_Nm"
low = 0.0
high = 0.1

[[parameters]]
name = "cranial_torsion"
part = "torsion_Nm_per_rad"
region = "cranial"
low = 0.005
high = 0.05
log = true
"""


def test_the_toy_kind_is_a_part_space_parameter(with_torsion, tmp_path):
    root = tmp_path / "a" / "b"
    root.mkdir(parents=True)
    (root / "p.toml").write_text(
        STUDY.replace("../../morphologies", str(Path(__file__).parents[2] / "morphologies"))
    )
    study = load_study(root / "p.toml")
    p = next(p for p in study.parameters if p.part == "torsion_Nm_per_rad")
    assert (p.low, p.high, p.log, p.scope) == (0.005, 0.05, True, "cranial")
    values = {"neck_silicone": "dragon_skin_10", "neck_mould": "d8_t8_r8", "neck_brake_Nm": 0.0,
              "cranial_torsion": 0.02}  # fmt: skip
    build = study.build(values)
    cranial = set(study.base.joints.regions["cranial"])
    for j in build.joints:
        assert j.parts["torsion"].fields["torsion_rate"] == (0.02 if j.joint in cranial else 0.01)
    built = as_built_morphology(build)
    k = JOINT_NAMES.index(sorted(cranial, key=JOINT_NAMES.index)[0])
    pad = build.joints[k].parts["pad"].contribution.stiffness_Nm_per_rad
    assert built.joints.stiffness_Nm_per_rad[k] == pytest.approx(pad + 0.02)
    assert parts_record(build)["torsion_Nm_per_rad"][k] == 0.02
    bad = STUDY.replace("low = 0.005", "low = 0.5").replace(
        "../../morphologies", str(Path(__file__).parents[2] / "morphologies")
    )
    (root / "p.toml").write_text(bad)
    with pytest.raises(Exception, match="low"):
        load_study(root / "p.toml")
