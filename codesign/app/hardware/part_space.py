"""Search in part space against search in S-D space, both judged as built (issue 14).

For each seed, on the same budget and fidelity:

(a) the S-D study (``studies/part_space_sd.toml``: S and D per region), its best trial mapped
    to parts with the default mapping (:func:`codesign.parts.mapping.map_design`: motion
    measured, one pad geometry for the neck) and evaluated as built;
(a') the same optimum mapped onto the pad geometries (b) may choose from (``pads`` of
    :func:`~codesign.parts.mapping.map_design`): (a) confined to (b)'s catalogue, whose pads
    survive the joints' stops, where (a)'s own pads are chosen at its target's smaller motion;
(a'') the S-D study constrained to what the build sheet passes
    (``studies/part_space_sd_buildable.toml``: every joint's S and D within 10 % and every pad
    inside its strain limit at the motion of the neck as built), its best feasible trial mapped
    as in (a);
(b) the part-space study (``studies/part_space.toml``: silicone per region, pad geometry, brake
    setting per region, the pads' strain bounded at 30 %), its best feasible trial's parts
    evaluated as built (the brakes' equivalent damping at the motion measured on that as-built
    design).

Every as-built design goes through the transfer gap
(:func:`codesign.app.hardware.transfer_gap.transfer_gap`): the nominal build and the Monte
Carlo samples (LP x HM mean and 5-95 %), and the pads' strain at the motion of each as-built
design itself (:func:`codesign.parts.mapping.check_strain_as_built`, the build sheet's check:
for (a) its pads are chosen at the motion of its target, a stiffer design than what is built,
and the joints past the limit as built are flagged). Then the sensitivity of
``morphologies/paper_best.toml`` as built to the brake's assumed mass. Run (seeds 0-5 of all four
sides took 70 min on 2 cores, in three processes; ``docs/part_space/``)::

    python -m codesign.app.hardware.part_space --seeds 0 1 2 --samples 10 --out /tmp/part_space

It writes ``part_space.json`` into ``--out`` (the studies' SQLite files too) and prints the
tables. Seeds are independent: run them apart (``--sides`` picks sides; a study already in
``--out`` is resumed, not rerun) and join the JSONs with ``--merge DIR ... --out DIR``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from codesign.serialize import json_ready

__all__: list[str] = []

#: The searches: (a) S-D, (a'') S-D constrained to buildable designs, (b) part space.
STUDIES = {
    "a": "studies/part_space_sd.toml",
    "a''": "studies/part_space_sd_buildable.toml",
    "b": "studies/part_space.toml",
}
#: The side that maps (a)'s optimum onto the pad geometries (b)'s study may choose from.
A_PADS = "a'"
SIDES = ("a", A_PADS, "a''", "b")


def part_space_pads(root: Path) -> list[str]:
    """The pad geometries (:func:`codesign.parts.mapping.mould_label`) the part-space study
    (``STUDIES["b"]``) may choose from."""
    from codesign.search.study import load_study

    study = load_study(root / STUDIES["b"])
    return [c for p in study.parameters if p.part == "mould" for c in p.choices]


def _best(study: Any, url: str) -> tuple[dict[str, Any], float, int, int] | None:
    """The best feasible trial's parameters, value and number, and how many COMPLETE trials are
    feasible (None: no trial is feasible)."""
    from codesign.search.optimize import optimize

    summary = optimize(study, url)
    best = summary["best"]
    if best is None:
        return None
    # Without constraints the summary has no count: every COMPLETE trial is feasible.
    feasible = int(summary.get("feasible", summary["trials"]["complete"]))
    (value,) = best["values"].values()  # a single objective's value, by its name
    return dict(best["params"]), float(value), int(best["number"]), feasible


def _gap_row(gap: Any, build: Any) -> dict[str, Any]:
    st = gap.stats()["lp_x_hm"]
    return {
        "as_built": gap.as_built["lp_x_hm"],
        "target": gap.target["lp_x_hm"],
        "mc_mean": st["mean"],
        "mc_p5": st["p5"],
        "mc_p95": st["p95"],
        "n_samples": int(len(gap.samples)),
        "failures": len(gap.failures),
        "region_material": dict(build.region_material),
        "flagged": build.unreachable,
        "strain_flagged": [j.joint for j in build.joints if any("strain" in f for f in j.flags)],
        "pad_strain_pct": 100.0 * max(j.parts["pad"].fields["pad_strain"] for j in build.joints),
        "brake_Nm": sorted({round(j.parts["brake"].fields["brake_torque_Nm"], 4) for j in build.joints}),
    }


def _strain_as_built(build: Any) -> dict[str, Any]:
    """The pads' strain [%] (r theta_peak / t) at the peak angles of the as-built design itself,
    as the build sheet checks it (:func:`codesign.parts.mapping.check_strain_as_built`): the
    largest peak [rad], the worst strain and the joints past the catalogue's limit."""
    return {
        "as_built_peak_rad": max(j.as_built_peak_angle_rad for j in build.joints),
        "as_built_pad_strain_pct": 100.0
        * max(j.parts["pad"].fields["as_built_pad_strain"] for j in build.joints),
        "as_built_strained": build.strained_as_built,
    }


def compare(
    root: Path,
    out: Path,
    seeds: list[int],
    n_trials: int | None = None,
    n_samples: int = 8,
    sides: tuple[str, ...] = SIDES,
) -> list[dict[str, Any]]:
    """One row per seed and side of ``sides`` (of :data:`SIDES`): the search's best value, the
    as-built value and its Monte Carlo band (see the module's docstring). A study already in
    ``out`` is resumed, not run again: (a') reads (a)'s."""
    from codesign.app.hardware.transfer_gap import transfer_gap
    from codesign.parts.mapping import check_strain_as_built, map_design, measure_motion
    from codesign.search.study import load_study

    pads = part_space_pads(root)
    rows = []
    for seed in seeds:
        for key, path in STUDIES.items():
            labels = [x for x in ((key, A_PADS) if key == "a" else (key,)) if x in sides]
            if not labels:
                continue
            base = load_study(root / path, n_trials=n_trials)
            study = dataclasses.replace(base, seed=seed, name=f"{base.name}_s{seed}")
            url = f"sqlite:///{out / f'{study.name}.db'}"
            best = _best(study, url)
            if best is None:  # every trial broke a constraint: nothing to build
                for label in labels:
                    row = {"side": label, "study": base.name, "seed": seed, "n_trials": study.n_trials,
                           "search_best": None, "feasible": 0, "closest": _closest(study, url)}  # fmt: skip
                    rows.append(row)
                    print(json.dumps(json_ready(row)), file=sys.stderr, flush=True)
                continue
            params, value, number, feasible = best
            builds: list[tuple[str, Any]] = []
            if key == "b":  # the parts at the motion of their own as-built design
                as_built = measure_motion(study.morphology(params))
                builds.append((key, check_strain_as_built(study.build(params, as_built), as_built)))
            else:  # mapped at the motion of its target, checked at its as-built one (the sheet)
                target = study.morphology(params)
                for label in labels:  # (a'): (a)'s optimum mapped onto the pads (b) may choose from
                    only = pads if label == A_PADS else None
                    builds.append((label, check_strain_as_built(map_design(target, pads=only))))
            for label, build in builds:
                gap = transfer_gap(build, study.fidelity.name, n_samples, seed)
                row = {"side": label, "study": base.name, "seed": seed, "n_trials": study.n_trials,
                       "feasible": feasible, "best_trial": number, "search_best": value, "params": params,
                       "motion": build.motion.how, **_gap_row(gap, build),
                       **_strain_as_built(build)}  # fmt: skip
                rows.append(row)
                print(json.dumps(json_ready(row)), file=sys.stderr, flush=True)
    return rows


def _closest(study: Any, url: str) -> dict[str, Any] | None:
    """The COMPLETE trial nearest to feasible (the smallest largest constraint violation): its
    number, value and each constraint's metric; None without one."""
    import optuna

    from codesign.store.record import TrialRecord

    trials = optuna.load_study(study_name=study.name, storage=url).get_trials(
        deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)
    )
    scored = [
        (max(r.constraint_violations), t, r)
        for t in trials
        if (r := TrialRecord.from_trial(t)).constraint_violations
    ]
    if not scored:
        return None
    worst, t, r = min(scored, key=lambda x: (x[0], x[1].number))
    return {
        "trial": t.number,
        "value": t.values[0],
        "violation": worst,
        **{c.metric: r.get(c.metric) for c in study.constraints},
    }


def with_brake_mass(build: Any, mass_kg: float) -> Any:
    """``build`` with every brake weighing ``mass_kg`` [kg]: the library's brake and each joint's
    brake choice, whose mass is what the as-built vertebra carries (a joint without a brake,
    torque 0, stays without its mass)."""
    joints = []
    for j in build.joints:
        brake = j.parts["brake"]
        fitted = brake.fields["brake_torque_Nm"] > 0
        parts = {**j.parts, "brake": dataclasses.replace(brake, mass_kg=mass_kg if fitted else 0.0)}
        joints.append(dataclasses.replace(j, parts=parts))
    return dataclasses.replace(
        build, joints=tuple(joints), brake=dataclasses.replace(build.brake, mass_kg=mass_kg)
    )


def brake_mass_sensitivity(
    root: Path, masses_kg: tuple[float, ...] = (0.005, 0.015, 0.025), fidelity: str = "quick"
) -> list[dict[str, Any]]:
    """LP x HM of ``morphologies/paper_best.toml`` as built (nominal, no Monte Carlo) with the
    brake's mass set to each of ``masses_kg`` (brakes.toml's 15 g is an unsourced estimate)."""
    from codesign.design.spec import load_morphology
    from codesign.exceptions import CodesignError
    from codesign.parts.mapping import as_built_morphology, map_design
    from codesign.score.evaluate import evaluate

    morph = load_morphology(root / "morphologies" / "paper_best.toml")
    build = map_design(morph)
    rows = []
    for m in masses_kg:
        b = with_brake_mass(build, m)
        try:
            ev = evaluate(as_built_morphology(b), fidelity)
        except CodesignError as exc:  # e.g. the ligaments cannot carry the heavier neck
            rows.append({"brake_mass_kg": m, "lp": None, "hm": None, "objective": None, "error": str(exc)})
            continue
        rows.append({"brake_mass_kg": m, "lp": ev.learning_performance, "hm": ev.haptic_memory,
                     "objective": ev.objective})  # fmt: skip
    return rows


def summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per side, over the seeds with a buildable best trial: the mean search best, as-built
    (nominal) and Monte Carlo mean LP x HM, and per seed the MC band and flagged joints; plus, per
    other side, in how many of the seeds both built (b) beats it on the nominal and on the MC
    mean, and in how many only (b) found a buildable design (``only_b_buildable``)."""
    out = []
    for side in SIDES:
        ok = [r for r in rows if r["side"] == side and r["search_best"] is not None]
        out.append(
            {
                "side": side,
                "seeds": len(ok),
                "search_best": float(np.mean([r["search_best"] for r in ok])) if ok else None,
                "as_built": float(np.mean([r["as_built"] for r in ok])) if ok else None,
                "mc_mean": float(np.mean([r["mc_mean"] for r in ok])) if ok else None,
                "mc_p5": float(np.mean([r["mc_p5"] for r in ok])) if ok else None,
                "mc_p95": float(np.mean([r["mc_p95"] for r in ok])) if ok else None,
                "flagged": float(np.mean([len(r["flagged"]) for r in ok])) if ok else None,
            }
        )
    pairs: dict[int, dict[str, dict[str, Any]]] = {}
    for r in rows:
        pairs.setdefault(r["seed"], {})[r["side"]] = r

    def built(p: dict[str, dict[str, Any]], side: str) -> bool:
        return p.get(side, {}).get("search_best") is not None

    for other in SIDES[:-1]:
        both = [p for p in pairs.values() if built(p, other) and built(p, "b")]
        # Seeds where the other side ran and found nothing buildable while (b) did.
        only_b = sum(1 for p in pairs.values() if other in p and not built(p, other) and built(p, "b"))
        for key in ("as_built", "mc_mean"):
            wins = sum(1 for p in both if p["b"][key] > p[other][key])
            out.append(
                {
                    "side": f"b > {other} on {key}",
                    "seeds": len(both),
                    "wins": wins,
                    "only_b_buildable": only_b,
                }
            )
    return out


def _nothing_built(r: dict[str, Any]) -> str:
    """One line for a side whose search found no feasible trial: the trial nearest to it."""
    c = r.get("closest")
    head = f"{r['side']} seed {r['seed']}: no feasible trial of {r['n_trials']}"
    if not c:
        return head
    metrics = ", ".join(f"{k} {v:.1f}" for k, v in c.items() if k not in ("trial", "value", "violation"))
    return f"{head}; nearest: trial {c['trial']} (LP x HM {c['value']:.3f}), {metrics}"


def _tables(rows: list[dict[str, Any]], sens: list[dict[str, Any]]) -> str:
    from codesign.app.tables import table

    def cells(r: dict[str, Any]) -> list[Any]:
        if r["search_best"] is None:
            return [r["side"], r["seed"], r["n_trials"], 0, *["-"] * 11]
        return [
            r["side"], r["seed"], r["n_trials"], r["feasible"], r["search_best"], r["as_built"],
            r["mc_mean"], r["mc_p5"], r["mc_p95"], len(r["flagged"]), r["pad_strain_pct"],
            r["as_built_pad_strain_pct"], len(r["as_built_strained"]),
            ", ".join(f"{k}: {v}" for k, v in r["region_material"].items()),
            ", ".join(f"{x:g}" for x in r["brake_Nm"]),
        ]  # fmt: skip

    head = ["side", "seed", "trials", "feasible", "search best", "as built", "MC mean", "MC 5 %", "MC 95 %",
            "flagged", "strain [%]", "strain as built [%]", "> 30 % as built", "materials",
            "brakes [Nm]"]  # fmt: skip
    summ = summary(rows)
    lines = [
        table(head, [cells(r) for r in rows]),
        *[_nothing_built(r) for r in rows if r["search_best"] is None],
        "",
        table(
            ["side", "seeds", "search best", "as built", "MC mean", "MC 5 %", "MC 95 %", "flagged"],
            [
                [
                    r["side"],
                    r["seeds"],
                    r["search_best"],
                    r["as_built"],
                    r["mc_mean"],
                    r["mc_p5"],
                    r["mc_p95"],
                    r["flagged"],
                ]
                for r in summ
                if "wins" not in r
            ],
        ),  # fmt: skip
        "",
        "\n".join(
            f"{r['side']}: {r['wins']} of {r['seeds']} seeds"
            + (
                f" (and {r['only_b_buildable']} where only (b) found a buildable design)"
                if r["only_b_buildable"]
                else ""
            )
            for r in summ
            if "wins" in r
        ),
    ]
    if sens:  # not with --no-sensitivity
        lines += [
            "",
            table(
                ["brake mass [kg]", "LP", "HM", "LP x HM"],
                [[r["brake_mass_kg"], r["lp"], r["hm"], r["objective"]] for r in sens],
            ),
        ]
    return "\n".join(lines)


def merge(dirs: list[Path]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The comparison rows and the brake-mass rows of several ``part_space.json``, joined.

    Raises:
      SpecError: a folder without ``part_space.json``, or a (side, seed) in two of them.
    """
    from codesign.exceptions import SpecError

    rows: list[dict[str, Any]] = []
    sens: list[dict[str, Any]] = []
    seen: dict[tuple[str, int], Path] = {}
    for d in dirs:
        path = d / "part_space.json"
        if not path.is_file():
            raise SpecError("--merge", "merge", str(d), "expected a folder holding part_space.json")
        data = json.loads(path.read_text(encoding="utf-8"))
        for r in data["comparison"]:
            key = (r["side"], int(r["seed"]))
            if key in seen:
                raise SpecError(
                    "--merge", "merge", str(d), f"side {key[0]} seed {key[1]} is in {seen[key]} too"
                )
            seen[key] = d
            rows.append(r)
        sens = sens or data["brake_mass"]
    order = {s: i for i, s in enumerate(SIDES)}
    rows.sort(key=lambda r: (int(r["seed"]), order.get(r["side"], len(order))))
    return rows, sens


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m codesign.app.hardware.part_space", description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--n-trials", type=int, default=None, help="budget of every study (default: the files')"
    )
    parser.add_argument("--samples", type=int, default=8, help="Monte Carlo samples per best design")
    parser.add_argument(
        "--sides", nargs="+", choices=SIDES, default=list(SIDES), help="sides to run (default: all)"
    )
    parser.add_argument("--root", type=Path, default=Path("."), help="the folder holding studies/")
    parser.add_argument("--out", type=Path, required=True, help="a folder for the storages and the JSON")
    parser.add_argument("--no-sensitivity", action="store_true")
    parser.add_argument(
        "--merge", type=Path, nargs="+", metavar="DIR", help="join the part_space.json of these folders"
    )
    args = parser.parse_args(argv)
    from codesign.exceptions import CodesignError

    try:
        if args.merge:
            rows, sens = merge(args.merge)
        else:
            args.out.mkdir(parents=True, exist_ok=True)
            rows = compare(args.root, args.out, args.seeds, args.n_trials, args.samples, tuple(args.sides))
            sens = [] if args.no_sensitivity else brake_mass_sensitivity(args.root)
    except CodesignError as exc:  # a bad study file or folder: one line, nothing written
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "part_space.json").write_text(
        json.dumps(json_ready({"comparison": rows, "summary": summary(rows), "brake_mass": sens}), indent=2),
        encoding="utf-8",
    )
    print(_tables(rows, sens))
    return 0


if __name__ == "__main__":
    sys.exit(main())
