"""The ``codesign`` command line: a registry of small commands that parse and delegate.

Every command turns a :class:`~codesign.exceptions.CodesignError` into one line on stderr and
exit status 2 (bad input) or 1 (a simulation that diverged), and writes nothing on error: files
are staged beside their folder and moved in when complete (:mod:`codesign.app.staging`). An
interruption (Ctrl-C, SIGTERM) is one line and exit status 130 (143 for SIGTERM); ``optimize``
and ``sweep`` run the interrupted trial again when the same command is run again.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from codesign.design.spec import Morphology, default_morphology, load_morphology
from codesign.exceptions import CodesignError, SimulationDiverged, SpecError
from codesign.serialize import json_ready

if TYPE_CHECKING:  # the commands import what they run when they run (fast start)
    from codesign.sim.simulate import Recording

__all__ = ["main"]

DEFAULT_MORPHOLOGY = "the embedded default, identical to morphologies/paper_best.toml"


def _load(spec: str | None) -> Morphology:
    if spec is None:
        return default_morphology()
    return load_morphology(spec)


def _json(value: object, indent: int | None = None) -> str:
    """``value`` as valid JSON: NaN and infinities become null (codesign.serialize.json_ready,
    every digit kept), and ``allow_nan=False`` makes sure none is ever printed as ``NaN``."""
    return json.dumps(json_ready(value, digits=None), indent=indent, allow_nan=False)


def _check_jobs(n_jobs: int) -> None:
    """Refuse more parallel jobs than this machine has CPUs: each is a process with its own
    acquisition and readout, so more add memory, not speed."""
    from codesign.score.fidelity import max_jobs

    cores = max_jobs()
    if n_jobs > cores:
        raise SpecError("--n-jobs", "n_jobs", n_jobs, f"expected at most {cores}, the CPUs of this machine")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


class Command:
    name = ""
    help = ""
    example = ""
    #: What an interruption leaves, in the one line the CLI prints.
    interrupted = "nothing was written"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        raise NotImplementedError

    def run(self, args: argparse.Namespace) -> int:
        raise NotImplementedError


class Simulate(Command):
    name = "simulate"
    help = "record every plate class x initial state of a design and summarize the physics"
    example = "codesign simulate morphologies/paper_best.toml --classes 3 --out runs/sim --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument("--classes", type=_positive_int, help="use the first N plate classes")
        parser.add_argument("--initial-states", type=_positive_int, help="number of initial neck states")
        parser.add_argument("--periods", type=_positive_int, help="pecking periods, washout included")
        parser.add_argument("--out", type=Path, help="write recording.npz and summary.json here")
        parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.sim.simulate import acquire, summarize

        morph = _load(args.spec)
        if args.classes is not None and args.classes > morph.environment.n_classes:
            raise SpecError(
                "--classes",
                "classes",
                args.classes,
                f"the spec defines {morph.environment.n_classes} plate classes",
            )
        rec = acquire(
            morph, n_classes=args.classes, n_initial_states=args.initial_states, n_periods=args.periods
        )
        summary = summarize(rec)
        if args.out is not None:
            _write_recording(args.out, rec, summary)
            summary["out"] = str(args.out)
        if args.json:
            print(_json(summary))
        else:
            for key, value in summary.items():
                if key != "channels":
                    print(f"{key:>30}: {value}")
        return 0


def _write_recording(out: Path, rec: Recording, summary: dict[str, object]) -> None:
    """Write ``recording.npz`` and ``summary.json`` through a staging folder (moved in when done)."""
    from codesign.app.staging import staged

    with staged(out) as tmp:
        arrays: dict[str, np.ndarray] = {
            "data": rec.data,
            "time_s": rec.time_s,
            "channels": np.array(rec.channels),
            "labels": rec.labels,
            "contact_damping_per_s": np.array(
                rec.morphology.environment.contact_damping_per_s[: rec.data.shape[0]]
            ),
            "initial_qpos_rad": rec.initial_qpos_rad,
            **{f"diag_{k}": v for k, v in rec.diagnostics.items()},
        }
        np.savez_compressed(tmp / "recording.npz", **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle
        (tmp / "summary.json").write_text(_json(summary, indent=2))


class Optimize(Command):
    name = "optimize"
    help = "run a study (studies/*.toml) to its trial budget on an Optuna storage"
    example = "codesign optimize studies/quickstart.toml --n-jobs 2 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("study", help="study TOML")
        parser.add_argument(
            "--storage",
            help="Optuna storage URL (default: sqlite:///runs/<study>/study.db; "
            "postgresql://... lets workers on several machines share the study)",
        )
        parser.add_argument(
            "--n-jobs", type=_positive_int, default=1, help="trials in parallel on this machine"
        )
        parser.add_argument("--n-trials", type=_positive_int, help="override the study's total budget")
        parser.add_argument(
            "--json", action="store_true", help="print the best trial (or Pareto set) as JSON"
        )

    interrupted = "the trial in flight runs again when the same command is run again"

    def run(self, args: argparse.Namespace) -> int:
        from codesign.search import load_study, optimize

        _check_jobs(args.n_jobs)
        study = load_study(args.study, n_trials=args.n_trials)
        from codesign.app.progress import SearchProgress

        with SearchProgress(study.name, study.n_trials) as bar:
            summary = optimize(study, args.storage, args.n_jobs, progress=bar.callback)
        if args.json:
            print(_json(summary))
        else:
            print(_json(summary, indent=2))
        return 0


class Sweep(Command):
    name = "sweep"
    help = "evaluate every point of a grid study (sampler grid) once; the budget is the grid's size"
    example = "codesign sweep studies/paper_grid_small.toml --n-jobs 2"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("study", help='study TOML with [sampler] name = "grid"')
        parser.add_argument("--storage", help="Optuna storage URL (default: sqlite:///runs/<study>/study.db)")
        parser.add_argument(
            "--n-jobs", type=_positive_int, default=1, help="grid points in parallel on this machine"
        )
        parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    interrupted = "the grid point in flight runs again when the same command is run again"

    def run(self, args: argparse.Namespace) -> int:
        from codesign.search import load_study
        from codesign.search.grid import grid_study, sweep

        _check_jobs(args.n_jobs)
        study = load_study(args.study)
        size = grid_study(study).n_trials  # refuse a non-grid study before opening any storage
        from codesign.app.progress import SearchProgress

        with SearchProgress(study.name, size) as bar:
            summary = sweep(study, args.storage, args.n_jobs, progress=bar.callback)
        print(_json(summary) if args.json else _json(summary, indent=2))
        return 0


class Plot(Command):
    name = "plot"
    help = "heatmaps of LP, HM, ESP index and LP x HM, history, Pareto front and importances of a study"
    example = "codesign plot studies/paper_grid_small.toml --out runs/paper_grid_small/plots"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "study", help="study TOML, or a study name (then the default storage runs/<name>/study.db)"
        )
        parser.add_argument("--storage", help="Optuna storage URL (default: sqlite:///runs/<study>/study.db)")
        parser.add_argument("--out", type=Path, required=True, help="write the PNG files here")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.study_plots import write_study_plots
        from codesign.search.analysis import complete_trials, load_results

        ostudy, study = load_results(args.study, args.storage)
        if not complete_trials(ostudy):
            raise SpecError(args.study, "study", ostudy.study_name, "has no complete trial to plot yet")
        for path in write_study_plots(ostudy, study, args.out):
            print(path)
        return 0


class Discrimination(Command):
    name = "discrimination"
    help = "how well a study's scores tell its designs apart: share near the best, rank agreement"
    example = "codesign discrimination noise_grid noise_grid_seed1 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("study", help="study TOML or name (default storage runs/<name>/study.db)")
        parser.add_argument(
            "other", nargs="?", help="the same designs under other draws (e.g. another noise seed)"
        )
        parser.add_argument(
            "--storage", help="Optuna storage URL of both (default: each study's SQLite file)"
        )
        parser.add_argument(
            "--value",
            action="append",
            help="score to judge: lp_x_hm, info_lp_x_hm, lp, hm, ... or a trial attribute "
            "(repeatable; default lp_x_hm and info_lp_x_hm)",
        )
        parser.add_argument(
            "--within", type=_nonnegative_float, default=0.05, help="relative margin to the best (0.05)"
        )
        parser.add_argument("--json", action="store_true", help="print one JSON object")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.search.analysis import discrimination_data, load_results

        ostudy, _ = load_results(args.study, args.storage)
        other = load_results(args.other, args.storage)[0] if args.other else None
        out: dict[str, dict[str, Any]] = {}
        for value in args.value or ["lp_x_hm", "info_lp_x_hm"]:
            data = discrimination_data(ostudy, other, value, args.within)
            out[value] = json_ready(data._asdict(), digits=None)  # NaN becomes null
        if args.json:
            print(_json(out))
        else:
            for value, d in out.items():
                se = d["best_se"] if d["best_se"] is not None else float("nan")
                print(
                    f"{value}: {d['n_designs']} designs, best {d['best']:.4f} +- {se:.4f} "
                    f"at {d['best_params']}; {100 * d['share_within']:.1f} % within {100 * args.within:g} %; "
                    f"{d['n_indistinguishable']} within 2 SE; Spearman {d['spearman']} over {d['n_common']}; "
                    f"spread between draws {d['draw_sd']} vs mean recorded SE {d['mean_se']}"
                )
        return 0


class ExportMjcf(Command):
    name = "export-mjcf"
    help = "write robot.xml and scene.xml of a design (open with: python -m mujoco.viewer)"
    example = "codesign export-mjcf morphologies/uniform.toml -o runs/uniform_mjcf"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", help="morphology TOML")
        parser.add_argument("-o", "--out", type=Path, required=True, help="output folder")
        parser.add_argument("--plate-class", type=int, default=0, help="plate class of scene.xml (default 0)")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.sim.model import export_mjcf

        morph = _load(args.spec)
        if not 0 <= args.plate_class < morph.environment.n_classes:
            raise SpecError(
                "--plate-class",
                "plate_class",
                args.plate_class,
                f"expected 0 ... {morph.environment.n_classes - 1}",
            )
        from codesign.app.staging import final_path, staged

        with staged(args.out) as tmp:
            paths = [final_path(tmp, args.out, p) for p in export_mjcf(morph, tmp, args.plate_class)]
        for path in paths:
            print(path)
        return 0


def _override(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    import tomllib

    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value  # a bare word is a string
    return key, parsed


class Evaluate(Command):
    name = "evaluate"
    help = "simulate a design, train the readout and score LP, HM, LP x HM, ESP index, separability"
    example = "codesign evaluate morphologies/uniform.toml --fidelity quick --json --plots runs/uniform_plots"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument(
            "--fidelity",
            default="quick",
            help="preset: quick (default, 3 classes), reduced (9 classes, quick acquisition) or paper",
        )
        parser.add_argument(
            "--set",
            dest="overrides",
            action="append",
            type=_override,
            default=[],
            metavar="KEY=VALUE",
            help="override a fidelity field, e.g. --set n_initial_states=6 (repeatable)",
        )
        parser.add_argument("--json", action="store_true", help="print one JSON object")
        parser.add_argument("--plots", type=Path, help="write PNG figures into this folder")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.score.evaluate import evaluate
        from codesign.score.fidelity import resolve_fidelity

        morph = _load(args.spec)
        fidelity = resolve_fidelity(args.fidelity, dict(args.overrides))  # validate before simulating
        from codesign.app.progress import Progress

        with Progress(f"evaluate {morph.name}") as bar:  # on a terminal: the stage it is in
            ev = evaluate(morph, fidelity, progress=bar.stage)
            result = ev.to_json()
            if args.plots is not None:
                from codesign.app.plotting import write_evaluation_plots
                from codesign.app.staging import final_path, staged

                bar.stage("plots")
                with staged(args.plots) as tmp:
                    plots = [final_path(tmp, args.plots, p) for p in write_evaluation_plots(ev, tmp)]
                result["plots"] = [str(p) for p in plots]
        if args.json:
            print(_json(result))
        else:
            from codesign.score.evaluate import SCORE_KEYS

            for key, value in result.items():
                if key in ("accuracy_curve", "fidelity") or key.endswith("_se") and key in SCORE_KEYS:
                    continue
                se = result.get(f"{key}_se") if key in SCORE_KEYS else None
                if isinstance(value, float) and isinstance(se, float):
                    print(f"{key:>30}: {value:.4f} +- {se:.4f}")
                else:
                    print(f"{key:>30}: {value}")
        return 0


class Bench(Command):
    name = "bench"
    help = "steps per second: acquisition vs a Python mj_step loop vs a bare mujoco.rollout"
    example = "codesign bench --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument("--repeat", type=_positive_int, default=3, help="best of N runs (default 3)")
        parser.add_argument(
            "--readout",
            choices=("none", "quick", "paper"),
            default="paper",
            help="also time the readout against a plain scikit-learn reference at this fidelity "
            "(default paper; the reference alone takes minutes)",
        )
        parser.add_argument(
            "--search",
            action="store_true",
            help="also run the search benchmarks: samplers vs the 15 x 15 grid (sample efficiency) and "
            "--n-jobs 2 vs 1 (parallel efficiency); about half an hour on 2 cores at quick fidelity",
        )
        parser.add_argument(
            "--search-fidelity",
            default="quick",
            help="fidelity of the sample-efficiency problem: quick (default; 3 classes, LP x HM "
            "saturates at 1.0 for many bodies) or reduced (9 classes; about twice as long)",
        )
        parser.add_argument(
            "--search-seeds",
            type=_positive_int,
            default=10,
            help="seeds per sampler (default 10; samplers replay the evaluated grid: no simulation)",
        )
        parser.add_argument(
            "--search-live",
            action="store_true",
            help="evaluate every sampler suggestion instead of replaying the grid (slow)",
        )
        parser.add_argument(
            "--search-grid",
            help="replay the samplers on this stored 15 x 15 uniform S-D grid study (TOML or name, e.g. "
            "studies/noise/grid.toml after codesign sweep) instead of evaluating a new grid",
        )
        parser.add_argument(
            "--search-budget",
            type=_positive_int,
            default=45,
            help="evaluations each sampler may spend (default 45)",
        )
        parser.add_argument(
            "--search-value",
            default="objective",
            help="the trial attribute the samplers maximize (default objective, LP x HM; e.g. "
            "information_objective)",
        )
        parser.add_argument(
            "--readout-strength",
            action="store_true",
            help="also sweep the readout's L2 strength C on four bodies (flex ... high) at reduced "
            "fidelity: the rule behind the presets' C (about a minute on 2 cores)",
        )
        parser.add_argument("--json", action="store_true", help="print one JSON object")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.bench import bench_readout, bench_simulation
        from codesign.app.progress import Progress
        from codesign.score.fidelity import resolve_fidelity

        morph = _load(args.spec)
        with Progress("bench") as bar:  # on a terminal: the benchmark it is in
            bar.stage("simulation")
            result: dict[str, object] = dict(bench_simulation(morph, repeat=args.repeat))
            if args.readout != "none":
                bar.stage(f"readout ({args.readout})")
                result.update(bench_readout(morph, args.readout))
            if args.search:
                from codesign.app.search_bench import parallel_efficiency, sample_efficiency

                bar.stage("search: sample efficiency")
                result["sample_efficiency"] = sample_efficiency(
                    seeds=tuple(range(args.search_seeds)),
                    fidelity=resolve_fidelity(args.search_fidelity).name,
                    live=args.search_live,
                    grid_study=args.search_grid,
                    value=args.search_value,
                    budget=args.search_budget,
                )
                if not args.search_grid:
                    bar.stage("search: parallel efficiency")
                    result.update(parallel_efficiency())
            if args.readout_strength:
                from codesign.app.bench import readout_strength

                bar.stage("readout strength")
                result["readout_strength"] = readout_strength(morph)
        if args.json:
            print(_json(result))
        else:
            for key, value in result.items():
                print(f"{key:>40}: {value:,.3f}" if isinstance(value, float) else f"{key:>40}: {value}")
        return 0


class Report(Command):
    name = "report"
    help = "measure the paper's eight claims on the studies of studies/paper/ and write an HTML + JSON report"
    example = "codesign report studies/paper/*.toml --out runs/paper_report"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("studies", nargs="+", help="study TOML paths or stored study names")
        parser.add_argument(
            "--storage", help="Optuna storage URL of every study (default: each one's SQLite file)"
        )
        parser.add_argument("--out", type=Path, required=True, help="output folder")
        parser.add_argument("--json", action="store_true", help="print the claims as one JSON list")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.progress import Progress
        from codesign.app.report import load_study_results, write_report
        from codesign.store.storage import redact_url

        with Progress("report: read", len(args.studies), unit="study") as bar:  # all read before writing
            results = []
            for ref in args.studies:
                bar.stage(ref)
                results.append(load_study_results(ref, args.storage))
            bar.advance()
        command = "codesign report " + " ".join(args.studies) + f" --out {args.out}"
        if args.storage:
            command += f" --storage {redact_url(args.storage)}"  # written into report.html
        with Progress("report: write") as bar:
            claims = write_report(results, args.out, command, progress=bar.stage)
        if args.json:
            print(_json([{"claim": c.number, "verdict": c.verdict, "evidence": c.evidence} for c in claims]))
        else:
            for c in claims:
                print(f"claim {c.number} ({c.title}): {c.verdict}: {c.reason}")
            print(args.out / "report.html")
        return 0


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not 0 <= value < float("inf"):  # NaN and infinity too
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def _design_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments shared by the hardware commands: the design, the mapping's settings."""
    parser.add_argument("spec", nargs="?", help="morphology TOML (or give --study)")
    parser.add_argument("--study", help="a study TOML, or the name of one in studies/")
    parser.add_argument("--storage", help="Optuna storage URL (default: sqlite:///runs/<study>/study.db)")
    parser.add_argument("--trial", type=int, help="trial number of the study (default: --best)")
    parser.add_argument("--best", action="store_true", help="the study's best feasible trial (the default)")
    parser.add_argument(
        "--tolerance", type=_nonnegative_float, default=10.0, help="per cent a joint may miss (default 10)"
    )
    parser.add_argument(
        "--moulds",
        choices=("shared", "region", "joint"),
        default="shared",
        help="pad geometry: one for the neck (default, like the robot), one per region or per joint",
    )
    parser.add_argument(
        "--springs",
        action="append",
        default=[],
        metavar="CSV",
        help="add a vendor spring catalogue (repeatable)",
    )
    parser.add_argument(
        "--amplitude-rad",
        type=_nonnegative_float,
        help="map the brakes at this joint amplitude [rad] (default: measured per joint, short simulation)",
    )
    parser.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def _design(args: argparse.Namespace) -> Morphology:
    from codesign.app.hardware.source import load_design

    if args.amplitude_rad is not None and args.amplitude_rad <= 0:
        raise SpecError("--amplitude-rad", "amplitude_rad", args.amplitude_rad, "expected a number > 0 [rad]")
    return load_design(args.spec, args.study, args.storage, args.trial, args.best)


class BuildSheet(Command):
    name = "build-sheet"
    help = "map a design to silicone pads, friction brakes and stock springs; write the build sheet"
    example = "codesign build-sheet morphologies/paper_best.toml --out runs/paper_best_build --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _design_arguments(parser)
        parser.add_argument(
            "--mc-samples",
            type=_positive_int,
            default=1000,
            help="Monte Carlo samples of the bands (default 1000)",
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.hardware.build_sheet import map_and_write

        morph = _design(args)
        summary, paths = map_and_write(
            morph, args.out, tolerance_pct=args.tolerance, mould_policy=args.moulds,
            springs=tuple(args.springs), amplitude_rad=args.amplitude_rad, mc_samples=args.mc_samples,
            seed=args.seed,
        )  # fmt: skip
        if args.json:
            print(_json(summary["joints"]))
        else:
            print(f"materials: {summary['region_material']}; unreachable: {summary['unreachable'] or 'none'}")
            for path in paths:
                print(path)
        return 0


class TransferGap(Command):
    name = "transfer-gap"
    help = "re-simulate the as-built design (brakes as joint friction) and Monte Carlo samples of it"
    example = "codesign transfer-gap morphologies/paper_best.toml --samples 8 --out runs/paper_best_gap"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _design_arguments(parser)
        parser.add_argument("--fidelity", default="quick", help="preset: quick (default) or paper")
        parser.add_argument(
            "--samples", type=_positive_int, default=8, help="Monte Carlo samples to simulate (default 8)"
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.hardware.transfer_gap import map_and_measure
        from codesign.score.fidelity import resolve_fidelity

        resolve_fidelity(args.fidelity)  # refuse a bad preset before simulating
        morph = _design(args)
        result, paths = map_and_measure(
            morph, args.out, fidelity=args.fidelity, n_samples=args.samples, seed=args.seed,
            tolerance_pct=args.tolerance, mould_policy=args.moulds, springs=tuple(args.springs),
            amplitude_rad=args.amplitude_rad,
        )  # fmt: skip
        if args.json:
            print(_json(result))
        else:
            for key in ("target", "as_built", "as_built_viscous", "monte_carlo", "gap", "failures"):
                print(f"{key:>18}: {result[key]}")
            for path in paths:
                print(path)
        return 0


COMMANDS: tuple[Command, ...] = (
    Simulate(),
    Evaluate(),
    Optimize(),
    Sweep(),
    Plot(),
    Discrimination(),
    ExportMjcf(),
    Bench(),
    Report(),
    BuildSheet(),
    TransferGap(),
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="codesign", description="Co-design a tendon-driven neck and its physical reservoir."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, epilog=f"example: {cmd.example}")
        cmd.add_arguments(p)
        p.set_defaults(handler=cmd)
    return parser


#: The options that name an output folder, by their argparse destination.
_OUTPUT_FOLDERS = {"out": "--out", "plots": "--plots"}


def _check_output_folder(option: str, path: Path) -> None:
    """Refuse, before any work, an output folder that cannot be one: an existing file, a path
    through a file, or a place this process cannot write.

    Raises:
      SpecError: naming the option, the path and what is allowed.
    """
    field = option.lstrip("-")
    if path.exists() and not path.is_dir():
        raise SpecError(option, field, str(path), "is a file; expected a folder (made if missing)")
    existing = path.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise SpecError(
            option, field, str(path), f"{existing} is a file; expected a folder (made if missing)"
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SpecError(option, field, str(path), f"{existing} is not writable")


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so that both unwind the same way."""


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        for dest, option in _OUTPUT_FOLDERS.items():
            if getattr(args, dest, None) is not None:
                _check_output_folder(option, getattr(args, dest))
        code: int = args.handler.run(args)
        return code
    except SimulationDiverged as exc:
        print(f"codesign: error: {exc}", file=sys.stderr)
        return 1
    except CodesignError as exc:
        print(f"codesign: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno is None:
            raise
        # A full disk, a read-only or vanished folder: outputs are staged, so nothing partial is
        # left under an output's name (codesign.app.staging); finished trials stay stored.
        where = f": {exc.filename}" if exc.filename else ""
        print(f"codesign: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except Exception as exc:
        if not type(exc).__module__.startswith("sqlalchemy"):
            raise
        # The database failed during a run (e.g. "database or disk is full"): its own first line,
        # without the statement or its parameters; the trials it finished stay stored.
        reason = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        print(f"codesign: error: the storage failed: {reason}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        signum = signal.SIGTERM if isinstance(exc, _Terminated) else signal.SIGINT
        print(f"codesign: interrupted ({signum.name}): {args.handler.interrupted}", file=sys.stderr)
        return 128 + signum
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())
