"""The rest posture under gravity over the paper grid's stiffness levels, written as
``docs/physical_model/rest_posture.md``: which joints rest on their angle limiters with the motor
at rest (:func:`codesign.sim.rest.rest_posture`), for the uniform body (``morphologies/uniform.toml``)
with and without ligaments, at the as-built default masses and at the 10 g vertebrae and 30 g
head the model had before them. Run (about 10 min on 2 busy cores)::

    codesign bench rest-posture --out docs/physical_model

The S levels are those of ``studies/paper_grid.toml`` (15, geometric, 0.1 ... 17.5 Nm/rad); D
stays the uniform body's 0.0935 Nms/rad (viscous damping does not move a rest posture).
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from codesign.design.spec import JOINT_NAMES

__all__ = ["command_line", "rest_table", "markdown"]

#: The masses the model had before issue 24 (undocumented estimates).
LIGHT_MASSES = {"geometry.link_mass_kg": 0.01, "geometry.head_mass_kg": 0.03}


@dataclass(frozen=True)
class Case:
    """One column of the table: a label and the changes to the uniform body."""

    label: str
    changes: dict[str, Any]


CASES = (
    Case("no ligaments, 10 g vertebrae (before)", dict(LIGHT_MASSES)),
    Case("no ligaments, as built", {}),
    Case("ligaments, 10 g vertebrae (before)", {**LIGHT_MASSES, "ligaments.enabled": True}),
    Case("ligaments, as built", {"ligaments.enabled": True}),
)


@dataclass(frozen=True)
class RestTable:
    """The settled postures: ``angle_deg`` and ``stop`` (cases x levels x 17), ``tendon_taut`` and
    ``settled`` (cases x levels), the S levels [Nm/rad], the cases, the spool position [m], the
    link and head masses [kg] and the gravity torque at C18 at the straight posture [Nm] per case."""

    levels: tuple[float, ...]
    cases: tuple[Case, ...]
    angle_deg: np.ndarray
    stop: np.ndarray
    tendon_taut: np.ndarray
    settled: np.ndarray
    max_speed_rad_per_s: float
    spool_m: float
    masses_kg: tuple[tuple[float, float], ...]
    gravity_C18_Nm: tuple[float, ...]


def rest_table(root: Path, max_settle_s: float = 300.0) -> RestTable:
    """Settle the uniform body at every S level of ``studies/paper_grid.toml`` for each of
    :data:`CASES` (all designs in batched rollouts)."""
    from codesign.design.changes import with_changes
    from codesign.design.spec import load_morphology
    from codesign.search.study import load_study
    from codesign.sim.model import build
    from codesign.sim.rest import rest_posture

    study = load_study(root / "studies" / "paper_grid.toml")
    levels = tuple(float(s) for s in next(p for p in study.parameters if p.name == "stiffness").grid())
    base = load_morphology(root / "morphologies" / "uniform.toml")
    designs = [
        with_changes(base, {**case.changes, "joints.stiffness_Nm_per_rad": s})
        for case in CASES
        for s in levels
    ]
    rest = rest_posture(designs, max_settle_s=max_settle_s)
    shape = (len(CASES), len(levels))
    firsts = designs[:: len(levels)]
    return RestTable(
        levels=levels,
        cases=CASES,
        angle_deg=rest.angle_deg.reshape(*shape, -1),
        stop=rest.stop.reshape(*shape, -1),
        tendon_taut=rest.tendon_taut.reshape(shape),
        settled=rest.settled.reshape(shape),
        max_speed_rad_per_s=float(rest.speed_rad_per_s.max()),
        spool_m=float(rest.spool_m[0]),
        masses_kg=tuple((m.geometry.link_mass_kg[0], m.geometry.head_mass_kg) for m in firsts),
        gravity_C18_Nm=tuple(-build(m).gravity_torque_Nm[-1] for m in firsts),
    )


def _joints(stop: np.ndarray) -> str:
    """The joints on a stop, as runs (``C16-C18``), ventral (-) or dorsal (+); ``none``."""
    runs: list[str] = []
    k = 0
    while k < len(stop):
        if stop[k] == 0:
            k += 1
            continue
        end = k
        while end + 1 < len(stop) and stop[end + 1] == stop[k]:
            end += 1
        name = JOINT_NAMES[k] if end == k else f"{JOINT_NAMES[k]}-{JOINT_NAMES[end]}"
        runs.append(f"{name} ({'-' if stop[k] < 0 else '+'})")
        k = end + 1
    return ", ".join(runs) or "none"


def markdown(t: RestTable, command: str) -> str:
    """The page: how it was made, the stops per S level and case, and the angles per joint."""
    stops = {c.label: int((t.stop[k] != 0).any(axis=1).sum()) for k, c in enumerate(t.cases)}
    masses = "; ".join(
        f"{c.label}: vertebra {1e3 * m:.1f} g, head {1e3 * h:.0f} g, gravity torque at C18 {g:.2f} Nm"
        for c, (m, h), g in zip(t.cases, t.masses_kg, t.gravity_C18_Nm, strict=True)
    )
    lines = [
        "# Rest posture under gravity over the S levels",
        "",
        "Made by `" + command + "` (`codesign.app.rest_posture`, which calls "
        "`codesign.sim.rest.rest_posture`).",
        "",
        "The uniform body (`morphologies/uniform.toml`, D = 0.0935 Nms/rad) at the 15 S levels of "
        "`studies/paper_grid.toml`, with and without ligaments (`ligaments.enabled`, the defaults: "
        "200 N/m at C2, x1.2 per joint, pretension for half the gravity torque at the straight "
        "neck), at the as-built default masses and at the masses before them. Each neck starts "
        "straight with the motor at rest: the spool held at full release, u = Dr - A R = "
        f"{1e3 * t.spool_m:.1f} mm "
        "(the posture `free_modes` linearizes about), the plate out of reach; it settles in batched "
        "rollouts until no joint moves faster than 1e-3 rad/s over 0.5 s "
        f"(largest speed left: {t.max_speed_rad_per_s:.1e} rad/s; every design settled: "
        f"{'yes' if t.settled.all() else 'NO'}). The tendon was taut at rest in "
        f"{int(t.tendon_taut.sum())} of {t.tendon_taut.size} designs: at full release the neck "
        "hangs on its joints, ligaments and stops alone.",
        "",
        f"Masses: {masses}.",
        "",
        "Each cell: the joints on a stop ((-) ventral, the head down; (+) dorsal) and C18's angle "
        "[deg]; the limiters are at +-25 deg.",
        "",
        *_stop_table(t),
        "",
        "Designs with a joint on a stop: "
        + ", ".join(f"{k}: {v} of {len(t.levels)}" for k, v in stops.items())
        + ".",
        "",
        "The gravity torque at the straight posture over the stop angle (0.436 rad) overstates the "
        "stiffness below which C18 rests on its stop: as the neck sinks, its weight's lever arm "
        "about C18 shortens (the neck leaves the base 45 deg down and hangs toward the vertical), "
        "and the joints above take part of the flexion.",
    ]
    for k, c in enumerate(t.cases):
        if "as built" in c.label:
            lines += ["", f"## Joint angles at rest [deg]: {c.label}", "", *_angle_table(t, k)]
    return "\n".join(lines) + "\n"


def command_line(out: Path, root: Path = Path("."), max_settle_s: float = 300.0) -> str:
    """The command that makes the page with these settings (the defaults left out), as the page
    names it."""
    words = ["codesign", "bench", "rest-posture", "--out", str(out)]
    if root != Path("."):
        words += ["--root", str(root)]
    if max_settle_s != 300.0:
        words += ["--max-settle-s", f"{max_settle_s:g}"]
    return " ".join(map(shlex.quote, words))


def _stop_table(t: RestTable) -> list[str]:
    """The table of the joints on a stop and C18's angle [deg]: a row per S level, a column per case."""
    rows = [
        "| S [Nm/rad] | " + " | ".join(c.label for c in t.cases) + " |",
        "|---" * (len(t.cases) + 1) + "|",
    ]
    for i, s in enumerate(t.levels):
        cells = [f"{_joints(t.stop[c, i])}; C18 {t.angle_deg[c, i, -1]:.1f}" for c in range(len(t.cases))]
        rows.append(f"| {s:.3g} | " + " | ".join(cells) + " |")
    return rows


def _angle_table(t: RestTable, case: int) -> list[str]:
    """The table of case ``case``'s joint angles at rest [deg]: a row per S level, a column per joint."""
    return [
        "| S [Nm/rad] | " + " | ".join(JOINT_NAMES) + " |",
        "|---" * (len(JOINT_NAMES) + 1) + "|",
        *(
            f"| {s:.3g} | " + " | ".join(f"{a:.1f}" for a in t.angle_deg[case, i]) + " |"
            for i, s in enumerate(t.levels)
        ),
    ]
