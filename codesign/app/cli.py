"""The ``codesign`` command line: a registry of small commands that parse and delegate.

Every command turns a :class:`~codesign.exceptions.CodesignError` into one line on stderr and
exit status 2 (bad input) or 1 (a simulation that diverged), and writes nothing on error: files
are staged beside their folder and moved in when complete (:mod:`codesign.app.staging`). An
interruption (Ctrl-C, SIGTERM) is one line and exit status 130 (143 for SIGTERM); ``optimize``
and ``sweep`` run the interrupted trial again when the same command is run again.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from codesign.design.changes import with_acquisition
from codesign.design.spec import Morphology, default_morphology, load_morphology
from codesign.exceptions import CodesignError, SimulationDiverged, SpecError, shown
from codesign.serialize import json_text

__all__ = ["main"]

DEFAULT_MORPHOLOGY = "the embedded default, identical to morphologies/paper_best.toml"


def _load(spec: str | None) -> Morphology:
    if spec is None:
        return default_morphology()
    return load_morphology(spec)


def _json(value: object, indent: int | None = None) -> str:
    """``value`` as valid JSON (:func:`codesign.serialize.json_text`: NaN and infinities null)."""
    return json_text(value, indent)


def _int_at_least(low: int, expected: str) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low``; ``expected`` words the error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {shown(text)}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1, "a positive integer")
_nonnegative_int = _int_at_least(0, "an integer >= 0")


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
        parser.add_argument(
            "--washout",
            type=_nonnegative_int,
            help="of the periods, the first N discarded (default: the spec's acquisition.n_washout)",
        )
        parser.add_argument("--out", type=Path, help="write recording.npz and summary.json here")
        parser.add_argument(
            "--export-csv",
            type=Path,
            metavar="DIR",
            help="also write the recording as robot logs (CSV per plate and run, log.toml, design.toml; "
            "docs/logs.md)",
        )
        parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.sim.simulate import acquire, summarize

        morph = with_acquisition(
            _load(args.spec), n_classes=args.classes, n_periods=args.periods, n_washout=args.washout,
            n_initial_states=args.initial_states,
        )  # fmt: skip
        rec = acquire(morph, n_classes=args.classes)
        summary = summarize(rec)
        if args.out is not None:
            from codesign.app.staging import staged
            from codesign.sim.recording_file import write_recording

            with staged(args.out) as tmp:
                write_recording(tmp, rec, summary)
            summary["out"] = str(args.out)
        if args.export_csv is not None:
            from codesign.app.staging import staged
            from codesign.robot.export import export_recording

            with staged(args.export_csv) as tmp:
                export_recording(rec, tmp)
            summary["export_csv"] = str(args.export_csv)
        if args.json:
            print(_json(summary))
        else:
            from codesign.app.tables import fields

            print(fields({k: v for k, v in summary.items() if k != "channels"}))
        return 0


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
        from codesign.score.fidelity import check_jobs
        from codesign.search import load_study, optimize

        check_jobs(args.n_jobs)
        study = load_study(args.study, n_trials=args.n_trials)
        from codesign.app.progress import SearchProgress

        with SearchProgress(study.name, study.n_trials) as bar:
            summary = optimize(study, args.storage, args.n_jobs, progress=bar.callback, counted=bar.counted)
        from codesign.app.views import study_summary

        print(_json(summary) if args.json else study_summary(summary))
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
        from codesign.score.fidelity import check_jobs
        from codesign.search import load_study
        from codesign.search.grid import grid_study, sweep

        check_jobs(args.n_jobs)
        study = load_study(args.study)
        size = grid_study(study).n_trials  # refuse a non-grid study before opening any storage
        from codesign.app.progress import SearchProgress

        with SearchProgress(study.name, size) as bar:
            summary = sweep(study, args.storage, args.n_jobs, progress=bar.callback, counted=bar.counted)
        from codesign.app.views import study_summary

        print(_json(summary) if args.json else study_summary(summary))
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
        from codesign.search.analysis import check_stale, complete_trials, load_results

        ostudy, study = load_results(args.study, args.storage)
        if not complete_trials(ostudy):
            raise SpecError(args.study, "study", ostudy.study_name, "has no complete trial to plot yet")
        check_stale(ostudy, study, args.storage)  # one warning where the plots show old numbers
        for path in write_study_plots(ostudy, study, args.out):
            print(path)
        return 0


class IpcRelation(Command):
    name = "ipc-relation"
    help = (
        "how a body's IPC relates to LP and HM across a study's designs (Spearman per study, the "
        "seed spread over studies of the same designs)"
    )
    example = "codesign ipc-relation noise_grid noise_grid_seed1 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "studies", nargs="+", help='study TOMLs or names that ran analyses = ["ipc"] (each a draw)'
        )
        parser.add_argument("--storage", help="Optuna storage URL of all (default: each study's SQLite file)")
        parser.add_argument("--json", action="store_true", help="print one JSON object")

    def run(self, args: argparse.Namespace) -> int:
        from codesign.search.analysis import load_results
        from codesign.search.relation import TASK_SCORES, capacity_relation

        relation = capacity_relation([load_results(s, args.storage)[0] for s in args.studies])
        if args.json:
            print(_json(relation.to_json()))
            return 0
        from codesign.app.tables import cell, table

        counts = ", ".join(str(n) for n in relation.n_trials)
        print(f"Spearman rho, mean [min, max] over {', '.join(relation.studies)} ({counts} trials)")
        rows = []
        for m in relation.measures:
            row: list[object] = [m]
            for s in TASK_SCORES:
                mean, lo, hi = relation.spread(m, s)
                row.append(
                    f"{cell(mean)} [{cell(lo)}, {cell(hi)}]" if len(relation.studies) > 1 else cell(mean)
                )
            rows.append(row)
        print(table(["capacity", *TASK_SCORES], rows))
        print()
        print(
            table(
                ["study", "trials", "LP x HM, top IPC quarter", "bottom quarter", "best LP x HM: IPC rank"],
                [[name, int(q["n"]), q["top_quarter_lp_x_hm"], q["bottom_quarter_lp_x_hm"],
                  q["best_rank_by_ipc"]]
                 for name, q in zip(relation.studies, relation.quartiles, strict=True)],
            )
        )  # fmt: skip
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
        from codesign.search.analysis import discrimination_summary

        out = discrimination_summary(args.study, args.other, args.storage, args.value, args.within)
        if args.json:
            print(_json(out))
        else:
            from codesign.app.tables import table

            within = f"% within {100 * args.within:g} %"
            header = ["value", "designs", "best", "+- SE", within, "within 2 SE", "Spearman", "common"]
            header += ["draw SD", "mean SE", "best at"]
            print(
                table(
                    header,
                    [[value, d["n_designs"], d["best"], d["best_se"],
                      None if d["share_within"] is None else 100 * d["share_within"],
                      d["n_indistinguishable"],
                      d["spearman"], d["n_common"], d["draw_sd"], d["mean_se"], d["best_params"]]
                     for value, d in out.items()],
                )
            )  # fmt: skip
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
        from codesign.sim.model import check_plate_class, export_mjcf

        morph = _load(args.spec)
        check_plate_class(morph, args.plate_class, "--plate-class")
        from codesign.app.staging import final_path, staged

        with staged(args.out) as tmp:
            paths = [final_path(tmp, args.out, p) for p in export_mjcf(morph, tmp, args.plate_class)]
        for path in paths:
            print(path)
        return 0


def _override(text: str) -> tuple[str, object]:
    from codesign.design.changes import parse_assignment

    try:
        return parse_assignment(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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
        from codesign.app.views import evaluation_fields

        print(_json(result) if args.json else evaluation_fields(result))
        return 0


#: Where each IPC setting comes from on ``codesign ipc``'s command line: (option, name).
_IPC_OPTIONS = {
    "n_input": ("--samples", "samples"),
    "n_run": ("--runs", "runs"),
    "washout_s": ("--washout-s", "washout_s"),
    "max_degree": ("--max-degree", "max_degree"),
    "max_delay": ("--max-delay", "max_delay"),
    "n_surrogate": ("--surrogates", "surrogates"),
    "plate_class": ("--plate", "plate"),
    "hold_s": ("--hold-s", "hold_s"),
}


class Ipc(Command):
    name = "ipc"
    help = (
        "information processing capacity of a design (Dambre et al. 2012): the tendon driven by held "
        "random inputs, capacities by degree and delay per channel group"
    )
    example = (
        "codesign ipc morphologies/uniform.toml --max-degree 3 --samples 1000 --json --plot runs/ipc_uniform"
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument("--max-degree", type=_positive_int, default=3, help="largest degree (default 3)")
        parser.add_argument(
            "--max-delay", type=_nonnegative_int, default=40, help="largest delay [holds] (default 40)"
        )
        parser.add_argument(
            "--samples",
            type=_positive_int,
            default=1000,
            help="held inputs per run after the washout (default 1000)",
        )
        parser.add_argument("--runs", type=_positive_int, default=4, help="independent runs (default 4)")
        parser.add_argument(
            "--hold-s",
            type=float,
            default=None,
            help="how long each input is held [s], a whole number of samples (default 10 samples: 1/70 s)",
        )
        parser.add_argument(
            "--washout-s",
            type=float,
            default=5.0,
            help="inputs dropped at the start of a run [s] (default 5)",
        )
        parser.add_argument(
            "--surrogates",
            type=_nonnegative_int,
            default=1000,
            help="surrogates per exponent pattern (default 1000)",
        )
        parser.add_argument(
            "--seed", type=_nonnegative_int, default=0, help="inputs and surrogates (default 0)"
        )
        parser.add_argument(
            "--noise",
            action=argparse.BooleanOptionalAction,
            default=None,
            help="the sensing and noise model on or off (default: as the spec says)",
        )
        parser.add_argument(
            "--plate",
            type=_nonnegative_int,
            default=None,
            help="plate class in place (default: out of reach)",
        )
        parser.add_argument("--json", action="store_true", help="print one JSON object")
        parser.add_argument("--plot", type=Path, help="write the figure (capacity by degree and delay) here")

    def run(self, args: argparse.Namespace) -> int:
        import time

        from codesign.score.capacity import capacity_figure_data, ipc_settings, ipc_summary, measure_ipc

        t0 = time.perf_counter()
        morph = _load(args.spec)
        f_s = morph.sensors.sampling_rate_Hz
        values = {
            "n_input": args.samples, "n_run": args.runs, "washout_s": args.washout_s,
            "max_degree": args.max_degree, "max_delay": args.max_delay, "n_surrogate": args.surrogates,
            "seed": args.seed, "plate_class": args.plate, "noise": args.noise,
        }  # fmt: skip
        if args.hold_s is not None:
            values["hold_s"] = args.hold_s
        settings = ipc_settings(values, "codesign ipc", morph.environment.n_classes, f_s, _IPC_OPTIONS)
        result = measure_ipc(morph, settings)
        summary = ipc_summary(result)
        if args.plot is not None:
            from codesign.app.plotting import plot_capacity
            from codesign.app.staging import final_path, staged

            with staged(args.plot) as tmp:
                path = tmp / "ipc.png"
                plot_capacity(capacity_figure_data(result, sampling_rate_Hz=f_s), path)
                summary["plots"] = [str(final_path(tmp, args.plot, path))]
        summary["seconds"] = time.perf_counter() - t0
        if args.json:
            print(_json(summary))
        else:
            from codesign.app.views import ipc_text

            print(ipc_text(summary, result))
        return 0


class Benchmark(Command):
    """One ``codesign bench`` subcommand: what it measures and its units in ``help``."""


class BenchSimulation(Benchmark):
    name = "simulation"
    help = (
        "steps per second [1/s] of the acquisition (noise on, and off: ratio_noise_on_vs_off), of a "
        "plain Python mj_step loop and of a bare mujoco.rollout, best of --repeat runs"
    )
    example = "codesign bench simulation morphologies/uniform.toml --repeat 3 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument("--repeat", type=_positive_int, default=3, help="best of N runs (default 3)")
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import bench

        with _bench_progress(self) as bar:
            bar.stage("simulation")
            result = bench.bench_simulation(_load(args.spec), repeat=args.repeat)
        return _print_bench(args, result)


class BenchReadout(Benchmark):
    name = "readout"
    help = (
        "the readout's time [s] against the simulation's and a plain scikit-learn reference's, and "
        "their largest accuracy difference, on one evaluation (paper fidelity: several minutes)"
    )
    example = "codesign bench readout --fidelity quick --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("spec", nargs="?", help=f"morphology TOML (default: {DEFAULT_MORPHOLOGY})")
        parser.add_argument(
            "--fidelity",
            choices=("quick", "paper"),
            default="paper",
            help="the evaluation's fidelity (default paper; the reference alone takes minutes)",
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import bench

        with _bench_progress(self) as bar:
            bar.stage(f"readout ({args.fidelity})")
            result = bench.bench_readout(_load(args.spec), args.fidelity)
        return _print_bench(args, result)


class BenchReadoutStrength(Benchmark):
    name = "readout-strength"
    help = (
        "LP, HM, LP x HM and their information companions against the readout's L2 strength C, on "
        "four bodies (flex ... high) at reduced fidelity: the rule behind the presets' C (about a "
        "minute on 2 cores)"
    )
    example = "codesign bench readout-strength --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "spec", nargs="?", help=f"the base morphology TOML (default: {DEFAULT_MORPHOLOGY})"
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import bench

        with _bench_progress(self):
            result = {"readout_strength": bench.readout_strength(_load(args.spec))}
        return _print_bench(args, result)


class BenchSearch(Benchmark):
    name = "search"
    help = (
        "the samplers' sample efficiency (evaluations to 95 % of the best of the 15 x 15 uniform S-D "
        "grid) and, on a new grid, the parallel efficiency of --n-jobs 2 (wall seconds); about half "
        "an hour on 2 cores at quick fidelity"
    )
    example = "codesign bench search --grid studies/noise/grid.toml --budget 150 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--fidelity",
            default="quick",
            help="fidelity of a new grid: quick (default; 3 classes, LP x HM saturates at 1.0 for many "
            "bodies) or reduced (9 classes; about twice as long)",
        )
        parser.add_argument(
            "--seeds",
            type=_positive_int,
            default=10,
            help="seeds per sampler (default 10; samplers replay the evaluated grid: no simulation)",
        )
        parser.add_argument(
            "--live",
            action="store_true",
            help="evaluate every sampler suggestion instead of replaying the grid (slow)",
        )
        parser.add_argument(
            "--grid",
            help="replay the samplers on this stored 15 x 15 uniform S-D grid study (TOML or name, e.g. "
            "studies/noise/grid.toml after codesign sweep) instead of evaluating a new grid",
        )
        parser.add_argument(
            "--budget", type=_positive_int, default=45, help="evaluations each sampler may spend (default 45)"
        )
        parser.add_argument(
            "--value",
            default="objective",
            help="the trial attribute the samplers maximize (default objective, LP x HM; e.g. "
            "information_objective)",
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.search_bench import search_benchmarks

        with _bench_progress(self) as bar:
            result = search_benchmarks(
                seeds=tuple(range(args.seeds)), fidelity=args.fidelity, live=args.live,
                grid_study=args.grid, value=args.value, budget=args.budget, progress=bar.stage,
            )  # fmt: skip
        return _print_bench(args, result)


class BenchPruning(Benchmark):
    name = "pruning"
    help = (
        "the multi-fidelity benchmark: CPU-seconds to 95 % of the best LP x HM of a stored grid for a "
        "sampler without and with a pruner, live, at the grid's fidelity (about 10 CPU-s per reduced "
        "evaluation: tens of minutes)"
    )
    example = "codesign bench pruning --sampler tpe --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--grid", default="studies/noise/grid.toml", help="the stored grid study (default %(default)s)"
        )
        parser.add_argument("--sampler", default="gp", help="the sampler (default %(default)s)")
        parser.add_argument(
            "--pruner",
            default="successive_halving",
            help="the pruner: successive_halving (default), hyperband or median",
        )
        parser.add_argument("--seeds", type=_positive_int, default=3, help="seeds (default 3)")
        parser.add_argument(
            "--budget", type=_positive_int, default=30, help="trials a run may spend (default 30)"
        )
        parser.add_argument(
            "--cpu-budget",
            type=float,
            help="CPU-seconds a run may spend (default: no limit but --budget); with it, give a large "
            "--budget: a pruned trial costs less than a full one",
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import search_bench

        search_bench.check_pruning_choices(args.sampler, args.pruner)
        with _bench_progress(self) as bar:
            bar.stage("pruning")
            result = {
                "pruning": search_bench.pruning_efficiency(
                    args.grid,
                    sampler=args.sampler,
                    pruner=args.pruner,
                    seeds=tuple(range(args.seeds)),
                    budget=args.budget,
                    cpu_budget_s=args.cpu_budget,
                    progress=bar.message,
                )  # fmt: skip
            }
        return _print_bench(args, result)


def _worker_counts(text: str) -> tuple[int, ...]:
    """An argparse type: rising worker counts, ``1,2,4``."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or min(values) < 1 or list(values) != sorted(set(values)):
        raise argparse.ArgumentTypeError(f"{shown(text)}: expected rising worker counts, e.g. 1,2,4")
    return values


class BenchWorkers(Benchmark):
    name = "workers"
    help = (
        "the worker scaling: trials per hour of one study on a throwaway PostgreSQL server run by each "
        "number of worker processes (one rollout thread each), the parallel efficiency and the seconds "
        "per trial spent in the storage path"
    )
    example = "codesign bench workers 1,2,4 --trials 4"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "counts", type=_worker_counts, help="rising numbers of worker processes, e.g. 1,2,4"
        )
        parser.add_argument("--trials", type=_positive_int, default=4, help="trials per worker (default 4)")
        parser.add_argument("--fidelity", default="quick", help="fidelity of the study (default quick)")
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import search_bench

        with _bench_progress(self) as bar:
            bar.stage("workers")
            workers = search_bench.worker_scaling(
                args.counts, trials_per_worker=args.trials, fidelity=args.fidelity, progress=bar.message
            )
        if args.json:
            print(_json({"workers": workers}))
        else:
            print(search_bench.worker_scaling_table(workers))
        return 0


def _comma_list(text: str) -> tuple[str, ...]:
    """An argparse type: comma-separated words, blanks dropped."""
    return tuple(p.strip() for p in text.split(",") if p.strip())


class BenchDesignsPerHour(Benchmark):
    name = "designs-per-hour"
    help = (
        "designs per hour at each preset through the optimize path (the five bodies of "
        "studies/paper/bodies.toml, each twice), before and after the savings in one run, with the "
        "split [s] and the scores of both columns (reduced: about 5 min on 2 cores; paper: 20 min)"
    )
    example = "codesign bench designs-per-hour --presets quick,reduced"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--presets",
            type=_comma_list,
            default=("quick", "reduced", "paper"),
            help="comma-separated fidelity presets (default quick,reduced,paper)",
        )
        parser.add_argument(
            "--no-adaptive-washout", action="store_true", help="the 'after' column keeps the fixed washout"
        )
        parser.add_argument(
            "--no-cache", action="store_true", help="the 'after' column simulates a design proposed again"
        )
        parser.add_argument(
            "--washout-tolerance",
            type=float,
            help="the adaptive washout's tolerance (default: the preset's or 0.1)",
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import bench

        with _bench_progress(self) as bar:
            result = bench.designs_per_hour(
                args.presets, adaptive_washout=not args.no_adaptive_washout, cache=not args.no_cache,
                washout_tolerance=args.washout_tolerance, progress=bar.stage,
            )  # fmt: skip
        print(_json(result) if args.json else bench.designs_per_hour_tables(result))
        return 0


class BenchConvergence(Benchmark):
    name = "convergence"
    help = (
        "the time-step convergence study: the scores' differences to 16 substeps (implicitfast at 2, "
        "4, 8 substeps, discrete at 2 and 4, Euler at 4) on the five bodies of "
        "studies/paper/bodies.toml, noise on, over noise seeds (docs/convergence.md; about 20 minutes "
        "on 2 cores at reduced fidelity)"
    )
    example = "codesign bench convergence --seeds 3 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "spec", nargs="?", help="the base morphology TOML (default: the uniform base of the bodies study)"
        )
        parser.add_argument(
            "--fidelity",
            choices=("quick", "reduced", "paper"),
            default="reduced",
            help="fidelity of the study (default reduced)",
        )
        parser.add_argument("--seeds", type=_positive_int, default=3, help="noise seeds (default 3: 0, 1, 2)")
        parser.add_argument(
            "--raw",
            action="store_true",
            help="also with the noise model off (one seed, 2, 4, 8 substeps vs 16)",
        )
        _json_argument(parser)

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.convergence_bench import convergence_bench, run_label

        with _bench_progress(self) as bar:
            result = {
                "convergence": convergence_bench(
                    None if args.spec is None else _load(args.spec),
                    fidelity=args.fidelity,
                    n_seeds=args.seeds,
                    raw=args.raw,
                    on_run=lambda row: bar.stage(run_label(row)),
                )  # fmt: skip
            }
        return _print_bench(args, result)


class BenchStrikes(Benchmark):
    name = "strikes"
    help = (
        "how hard, how deep and when the beak strikes over the uniform S-D grid and the paper's bodies: "
        "peak vertical force [N] against the sensor's 40 N rating, indentation [m], contact and "
        "collision times [s]; writes strikes.json, prints its summary"
    )
    example = "codesign bench strikes --out docs/plate/strikes --levels 15"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--out", type=Path, required=True, help="a folder for strikes.json")
        _root_argument(parser)
        parser.add_argument(
            "--levels", type=_positive_int, default=15, help="grid levels per axis (default 15)"
        )
        parser.add_argument(
            "--initial-states", type=_positive_int, default=1, help="initial neck states (default 1)"
        )
        parser.add_argument(
            "--periods", type=_positive_int, default=1, help="kept periods after the washout (default 1)"
        )
        parser.add_argument("--bodies-only", action="store_true", help="the five paper bodies only")
        parser.add_argument(
            "--set",
            dest="changes",
            action="append",
            type=_override,
            default=[],
            metavar="KEY=VALUE",
            help="a spec change for every design, e.g. --set environment.contact_model=paper (repeatable)",
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import strikes_bench
        from codesign.app.staging import staged_text

        result = strikes_bench.run(
            args.root, args.levels, args.initial_states, args.periods, dict(args.changes), args.bodies_only
        )
        staged_text(args.out / "strikes.json", strikes_bench.strikes_json(result))
        print(strikes_bench.strikes_json(result["summary"]))
        return 0


class BenchPlateSensitivity(Benchmark):
    name = "plate-sensitivity"
    help = (
        "LP, HM, LP x HM with their standard errors and the peak vertical beak force [N] of the paper's "
        "five bodies with each of the foam plate's assumed values at the ends of its range; writes "
        "sensitivity.json"
    )
    example = "codesign bench plate-sensitivity --out docs/plate/sensitivity --fidelity reduced"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        from codesign.app.plate_sensitivity import VARIANTS

        parser.add_argument("--out", type=Path, required=True, help="a folder for sensitivity.json")
        _root_argument(parser)
        parser.add_argument(
            "--fidelity", default="reduced", help="the evaluations' fidelity (default reduced)"
        )
        parser.add_argument(
            "--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS), help="(default: all)"
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import plate_sensitivity
        from codesign.app.staging import staged_text

        rows = plate_sensitivity.run(args.root, args.fidelity, args.variants)
        staged_text(args.out / "sensitivity.json", plate_sensitivity.sensitivity_json(args.fidelity, rows))
        return 0


class BenchRestPosture(Benchmark):
    name = "rest-posture"
    help = (
        "the rest posture under gravity of the uniform body over the paper grid's S levels, with and "
        "without ligaments: which joints rest on their angle limiters, the angles [deg]; writes "
        "rest_posture.md (about 10 min on 2 busy cores)"
    )
    example = "codesign bench rest-posture --out docs/physical_model"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--out", type=Path, required=True, help="the folder for rest_posture.md")
        _root_argument(parser)
        parser.add_argument(
            "--max-settle-s",
            type=float,
            default=300.0,
            help="simulated time allowed per design [s] (default 300)",
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app import rest_posture
        from codesign.app.staging import staged_text

        table = rest_posture.rest_table(args.root, args.max_settle_s)
        command = rest_posture.command_line(args.out, args.root, args.max_settle_s)
        print(staged_text(args.out / "rest_posture.md", rest_posture.markdown(table, command)))
        return 0


#: ``codesign bench``'s subcommands, in the order ``codesign bench`` lists them.
BENCHMARKS: tuple[Benchmark, ...] = (
    BenchSimulation(),
    BenchReadout(),
    BenchReadoutStrength(),
    BenchSearch(),
    BenchPruning(),
    BenchWorkers(),
    BenchDesignsPerHour(),
    BenchConvergence(),
    BenchStrikes(),
    BenchPlateSensitivity(),
    BenchRestPosture(),
)


def _json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _root_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--root",
        type=Path,
        default=Path("."),
        help="the folder holding morphologies/ and studies/ (default: the current folder)",
    )


def _bench_progress(benchmark: Benchmark) -> Any:
    from codesign.app.progress import Progress

    return Progress(f"bench {benchmark.name}")


def _print_bench(args: argparse.Namespace, result: Mapping[str, object]) -> int:
    if args.json:
        print(_json(result))
    else:
        from codesign.app.tables import fields

        print(fields(result))
    return 0


class Bench(Command):
    name = "bench"
    help = "benchmarks, one subcommand each: codesign bench lists them, codesign bench NAME --help tells more"
    example = "codesign bench simulation --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        sub = parser.add_subparsers(dest="benchmark", metavar="BENCHMARK")
        for benchmark in BENCHMARKS:
            p = sub.add_parser(
                benchmark.name,
                help=benchmark.help.replace("%", "%%"),  # argparse expands a listing's help
                description=benchmark.help,
                epilog=f"example: {benchmark.example}",
            )
            benchmark.add_arguments(p)
            p.set_defaults(benchmark_handler=benchmark)
        parser.set_defaults(bench_help=parser.format_help)

    def run(self, args: argparse.Namespace) -> int:
        if args.benchmark is None:
            print(args.bench_help(), end="")
            return 0
        code: int = args.benchmark_handler.run(args)
        return code


class Report(Command):
    name = "report"
    help = (
        "measure the paper's eight claims on the studies of studies/paper/ (the realistic setting) and "
        "studies/paper/ideal/ (the paper's setting) and write an HTML + JSON report"
    )
    example = "codesign report studies/paper/*.toml studies/paper/ideal/*.toml --out runs/paper_report"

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
            by_setting = write_report(results, args.out, command, progress=bar.stage)
        from codesign.app.report.html import claim_entries

        entries = claim_entries(by_setting, results)
        if args.json:
            print(_json(entries))  # what claims.json holds
        else:
            from codesign.app.report.results import SETTING_TITLES
            from codesign.app.tables import table

            settings = list(by_setting)
            print(
                table(
                    ["claim", "title", *(SETTING_TITLES[s] for s in settings)],
                    [[e["claim"], e["title"], *(e[f"verdict_{s}"] for s in settings)] for e in entries],
                )
            )
            print(args.out / "report.html")
        return 0


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {shown(text)}") from None
    if not 0 <= value < float("inf"):  # NaN and infinity too
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def _design_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments shared by the hardware commands: the design, the mapping's settings."""
    parser.add_argument("spec", nargs="?", help="morphology TOML (or give --study)")
    parser.add_argument("--study", help="a study TOML or a study name (studies/ or its stored study)")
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
        "--pads",
        action="append",
        metavar="LABEL",
        help="pad geometries the mapping may choose, e.g. d4_t10_r6 (repeatable; default: the catalogue's)",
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


def _pads(args: argparse.Namespace) -> tuple[str, ...] | None:
    """The pad geometries ``--pads`` names (``map_design`` checks them before it simulates)."""
    return None if args.pads is None else tuple(args.pads)


def _part_build(args: argparse.Namespace) -> Any:
    """The parts a trial of a study in part space chose (None otherwise: the design is mapped)."""
    from codesign.app.hardware.source import load_part_build

    build = load_part_build(args.spec, args.study, args.storage, args.trial, args.best)
    for option in ("pads", "materials"):  # what would choose parts the trial already chose
        given = getattr(args, option, None)
        if build is not None and given is not None:
            raise SpecError(
                f"--{option}", option, given, "not for a trial of a study in part space: its parts are given"
            )
    return build


def _study_objective(args: argparse.Namespace) -> str | None:
    """The objective of ``--study`` (None for a design file): what the transfer gap marks."""
    if args.study is None:
        return None
    from codesign.search.analysis import load_results

    study = load_results(args.study, args.storage)[1]
    return None if study is None else study.objective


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
        parser.add_argument(
            "--strict",
            action="store_true",
            help="exit 1 (one line on stderr) when a joint misses its tolerance; the sheet is still written",
        )
        parser.add_argument(
            "--materials",
            action="append",
            metavar="KEY",
            help="silicone library keys to choose from (repeatable; default: every castable silicone)",
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.hardware.build_sheet import map_and_write

        morph = _design(args)
        summary, paths = map_and_write(
            morph, args.out, tolerance_pct=args.tolerance, mould_policy=args.moulds,
            springs=tuple(args.springs), amplitude_rad=args.amplitude_rad, mc_samples=args.mc_samples,
            seed=args.seed, materials=None if args.materials is None else tuple(args.materials),
            pads=_pads(args), build=_part_build(args),
        )  # fmt: skip
        if args.json:
            print(_json(summary["joints"]))
        else:
            from codesign.app.tables import fields, table

            print(fields({"design": summary["design"], "materials": summary["region_material"],
                          "unreachable": summary["unreachable"] or "none",
                          "max error [%]": summary["max_error_pct"]}))  # fmt: skip
            print()
            print(
                table(
                    ["joint", "region", "material", "S target", "S built", "S err %", "D target", "D built",
                     "D err %", "brake [Nm]", "springs", "flags"],
                    [[j["joint"], j["region"], j["material"], j["target_stiffness"], j["predicted_stiffness"],
                      j["stiffness_error"], j["target_damping"], j["predicted_damping"], j["damping_error"],
                      j["brake_torque_Nm"],
                      f"{j['spring_count']} x {j['spring_part']}" if j.get("spring_part") else None,
                      j["flags"] or None]
                     for j in summary["joints"]],
                )
            )  # fmt: skip
            print()
            for path in paths:
                print(path)
        if args.strict and summary["unreachable"]:
            missed = summary["unreachable"]
            strained = summary["pad_strain"]["over_limit_as_built"]
            why = f"{len(strained)} past the pad strain limit as built; " if strained else ""
            print(
                f"codesign: build-sheet: {len(missed)} of {len(summary['joints'])} joints miss the "
                f"{summary['tolerance_pct']:g} % tolerance: {', '.join(missed)} "
                f"({why}see the flags on the sheet)",
                file=sys.stderr,
            )
            return 1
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
        parser.add_argument(
            "--measured", metavar="SPEC",
            help="the body identified from the built robot's logs (codesign logs identify), scored too",
        )  # fmt: skip

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.hardware.transfer_gap import map_and_measure, objective_scores
        from codesign.score.fidelity import resolve_fidelity

        resolve_fidelity(args.fidelity)  # refuse a bad preset before simulating
        morph = _design(args)
        measured = None if args.measured is None else load_morphology(args.measured)
        result, paths = map_and_measure(
            morph, args.out, fidelity=args.fidelity, n_samples=args.samples, seed=args.seed,
            tolerance_pct=args.tolerance, mould_policy=args.moulds, springs=tuple(args.springs),
            amplitude_rad=args.amplitude_rad, pads=_pads(args), build=_part_build(args),
            objective=_study_objective(args), measured=measured,
        )  # fmt: skip
        if args.json:
            print(_json(result))
        else:
            from codesign.app.tables import table

            mc = result["monte_carlo"]
            objective = objective_scores(result["objective"])
            if result["objective"] is not None:
                print(f"study objective: {result['objective']} ({', '.join(objective)})")
            print(
                table(
                    ["score", "target", "as built", "viscous", "gap", f"MC mean (n={result['n_samples']})",
                     "MC 5 %", "MC 95 %"],
                    [[f"{k} (objective)" if k in objective else k, result["target"][k],
                      result["as_built"][k], result["as_built_viscous"][k], result["gap"][k],
                      mc[k]["mean"], mc[k]["p5"], mc[k]["p95"]]
                     for k in result["target"]],
                )
            )  # fmt: skip
            if "as_measured" in result:
                print(
                    table(
                        ["score", "target", "as sheeted", "as measured", "measured - target"],
                        [[k, result["target"][k], result["as_built"][k], result["as_measured"][k],
                          result["measured_gap"][k]] for k in result["target"]],
                    )
                )  # fmt: skip
            print(f"failed samples: {len(result['failures'])}")
            for failure in result["failures"]:
                print(f"  {failure}")
            print()
            for path in paths:
                print(path)
        return 0


class Examples(Command):
    name = "examples"
    help = "copy the shipped morphologies/ and studies/ into a folder (for an installed wheel)"
    example = "codesign examples my_codesign && codesign optimize my_codesign/studies/quickstart.toml"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("out", metavar="DIR", type=Path, help="folder to copy into (made if missing)")
        parser.add_argument(
            "--force", action="store_true", help="overwrite example files that already exist there"
        )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.app.examples import EXAMPLE_FOLDERS, copy_examples

        paths = copy_examples(args.out, force=args.force)
        for name in EXAMPLE_FOLDERS:
            count = sum(1 for p in paths if p.relative_to(args.out).parts[0] == name)
            print(f"{args.out / name}: {count} files")
        return 0


def _logs_arguments(parser: argparse.ArgumentParser, design_required: bool = False) -> None:
    """Arguments shared by the ``logs`` subcommands: the logs, the design, the cut."""
    parser.add_argument(
        "logs", nargs="+", metavar="LOGS", help="CSV log files or folders of them (docs/logs.md)"
    )
    parser.add_argument(
        "--design",
        required=design_required,
        help="morphology TOML the robot was built from (default: the sidecar's design, else the "
        "embedded default)",
    )
    parser.add_argument(
        "--washout",
        type=_nonnegative_int,
        help="whole periods dropped at each run's start (default: the sidecar's, 0)",
    )


def _logs_readout_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fidelity", default="quick", help="preset of the readout (delta_t, n_train, ...): quick (default)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        type=_override,
        default=[],
        metavar="KEY=VALUE",
        help="override a fidelity field, e.g. --set n_train=2 (repeatable)",
    )
    parser.add_argument("--rate", type=float, help="analysis rate [Hz] (default: the fidelity's, 700)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plots", type=Path, help="write PNG figures into this folder")


#: What ``logs identify`` and ``logs check-identify`` fit unless told: every kind of
#: :data:`codesign.robot.identify.KINDS`.
_FIT_ALL_KINDS = "stiffness,damping,friction,servo_stiffness,servo_damping,plate_stiffness,plate_damping"


def _logs_score_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs score``: the logs and the readout's settings."""
    _logs_arguments(parser)
    _logs_readout_arguments(parser)


def _logs_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs compare``: as ``logs score``, the design required."""
    _logs_arguments(parser, design_required=True)
    _logs_readout_arguments(parser)


def _logs_calibrate_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs calibrate``: the logs and the fragment to write."""
    _logs_arguments(parser)
    parser.add_argument(
        "--out", dest="out_file", type=Path, required=True, help="the [noise] TOML fragment to write"
    )
    parser.add_argument("--json", action="store_true", help="print the estimates as one JSON object")


def _logs_identify_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs identify``: the protocol logs, the design, what to fit and how far."""
    parser.add_argument(
        "logs",
        nargs="+",
        metavar="LOGS",
        help="folders (one per protocol step, with log.toml) or CSV files",
    )
    parser.add_argument("--design", required=True, help="the design the robot was built from (as_built.toml)")
    parser.add_argument("--out", dest="out_file", type=Path, required=True, help="the measured spec to write")
    parser.add_argument(
        "--fit", default=_FIT_ALL_KINDS, help="comma-separated kinds to fit (default: all of them)"
    )
    parser.add_argument(
        "--max-se", type=float, default=0.1,
        help="largest relative standard error of a determined parameter (default 0.1: 10 %%)",
    )  # fmt: skip
    parser.add_argument(
        "--max-evaluations", type=_positive_int, default=30,
        help="the optimizer's budget of evaluations (each Jacobian counts one; default 30)",
    )  # fmt: skip
    parser.add_argument("--no-force", action="store_true", help="fit the joint angles only")
    parser.add_argument(
        "--resolution", choices=("auto", "region"), default="auto",
        help="auto: per joint where the logs determine it, else per region (default); region: per region",
    )  # fmt: skip
    parser.add_argument(
        "--allow-undetermined", action="store_true",
        help="keep the design's value of a stiffness or damping the logs do not determine (else refused)",
    )  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print the estimates as one JSON object")


def _logs_protocol_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs protocol``: the design and the folder of the step folders."""
    parser.add_argument("design", metavar="SPEC", help="morphology TOML")
    parser.add_argument("--out", dest="out_dir", type=Path, required=True, help="folder of the step folders")
    parser.add_argument("--json", action="store_true", help="print the steps as one JSON object")


def _logs_check_identify_arguments(parser: argparse.ArgumentParser) -> None:
    """``logs check-identify``: the target design, the draw, the protocol and the fit."""
    parser.add_argument("design", metavar="SPEC", help="the target design (mapped with --moulds joint)")
    parser.add_argument(
        "--out", dest="out_dir", type=Path, required=True, help="folder for logs, specs, JSON"
    )
    parser.add_argument("--seed", type=int, default=1, help="the as-built draw (default 1)")
    parser.add_argument("--fidelity", default="quick", help="preset of the scores (default quick)")
    parser.add_argument(
        "--max-evaluations", type=_positive_int, default=30, help="the fit's budget (default 30)"
    )
    parser.add_argument(
        "--protocol", choices=("full", "short"), default="full",
        help="the build sheet's protocol (full, 13 s logged) or a short one (3 s: slow and fast sweep)",
    )  # fmt: skip
    parser.add_argument(
        "--fit", default=_FIT_ALL_KINDS, help="comma-separated kinds to fit (default: all of them)"
    )
    parser.add_argument("--json", action="store_true", help="print the validation as one JSON object")


class _LogsSubcommand(NamedTuple):
    """One ``codesign logs`` subcommand: its listing's help, its ``--help`` description and
    example, and what adds its arguments."""

    name: str
    help: str
    description: str
    example: str
    add_arguments: Callable[[argparse.ArgumentParser], None]


_LOGS_SUBCOMMANDS: tuple[_LogsSubcommand, ...] = (
    _LogsSubcommand(
        "score",
        "LP, HM, their companions, the accuracy curve and the accuracy against Delta t' of logs",
        "score robot logs exactly as evaluate scores a simulated recording",
        "codesign logs score docs/logs/example --set n_train=2 --plots runs/logs_plots",
        _logs_score_arguments,
    ),
    _LogsSubcommand(
        "compare",
        "the logs beside the simulated design at the same input: scores, curves, traces",
        "simulate the design with the logs' plates, runs and periods; both side by side",
        "codesign logs compare docs/logs/example --design docs/logs/example/design.toml "
        "--set n_train=2 --plots runs/logs_compare",
        _logs_compare_arguments,
    ),
    _LogsSubcommand(
        "calibrate",
        "estimate the [noise] section from logs; write it as a spec fragment",
        "estimate sensor noise, bias drift and motor jitter from logs, each with its SE",
        "codesign logs calibrate docs/logs/example --out runs/noise.toml",
        _logs_calibrate_arguments,
    ),
    _LogsSubcommand(
        "identify",
        "fit the body (joints' stiffness, damping, friction; tendon servo; plates) to protocol logs",
        "fit the simulator to logs of the commissioning protocol (build sheet): each "
        "estimate with its standard error; joints the data cannot separate are fitted per region; "
        "writes the measured design as a morphology spec",
        "codesign logs identify runs/identify/logs/slow_sweep runs/identify/logs/pecking "
        "runs/identify/logs/fast_sweep --design runs/identify/as_sheeted.toml "
        "--out runs/identify/measured.toml",
        _logs_identify_arguments,
    ),
    _LogsSubcommand(
        "protocol",
        "simulate the commissioning protocol of a design and write it as logs (one folder per step)",
        "the build sheet's commissioning test, simulated with the design's noise model",
        "codesign logs protocol runs/identify/truth.toml --out runs/identify/logs",
        _logs_protocol_arguments,
    ),
    _LogsSubcommand(
        "check-identify",
        "validate identify without a robot: a drawn as-built body, its protocol logs, fit and truth",
        "map SPEC onto parts, draw a per-joint as-built body from the parts' bands, "
        "simulate its protocol with noise, fit the as-sheeted design to it and compare joint by joint "
        "and by score",
        "codesign logs check-identify docs/identify/design.toml --out runs/identify --seed 1",
        _logs_check_identify_arguments,
    ),
)


class Logs(Command):
    name = "logs"
    help = (
        "score recorded robot runs with the same readout, compare them with a design, calibrate the noise, "
        "identify the body"
    )
    example = "codesign logs score docs/logs/example --set n_train=2 --json"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        sub = parser.add_subparsers(dest="logs_command", required=True, metavar="SUBCOMMAND")
        for command in _LOGS_SUBCOMMANDS:
            command.add_arguments(
                sub.add_parser(
                    command.name,
                    help=command.help,
                    description=command.description,
                    epilog=f"example: {command.example}",
                )
            )

    def run(self, args: argparse.Namespace) -> int:
        from codesign.robot.logs import read_logs

        if args.logs_command == "identify":
            return self._identify(args)
        if args.logs_command == "protocol":
            return self._protocol(args)
        if args.logs_command == "check-identify":
            return self._check_identify(args)
        design = _load(args.design) if args.design is not None else None
        log = read_logs(args.logs)
        if args.logs_command == "calibrate":
            from codesign.app.staging import check_output_file

            check_output_file("--out", args.out_file)
            return self._calibrate(args, log, design)
        from codesign.robot.scoring import score_logs

        scored = score_logs(
            log, design, args.fidelity, dict(args.overrides), rate_Hz=args.rate, washout_periods=args.washout,
            logger=logging.getLogger(__name__),
        )  # fmt: skip
        if args.logs_command == "compare":
            return self._compare(args, scored)
        result = scored.to_json()
        if args.plots is not None:
            from codesign.app.plotting import write_evaluation_plots
            from codesign.app.staging import final_path, staged

            with staged(args.plots) as tmp:
                result["plots"] = [
                    str(final_path(tmp, args.plots, p))
                    for p in write_evaluation_plots(scored.evaluation, tmp)
                ]
        if args.json:
            print(_json(result))
        else:
            from codesign.app.tables import fields
            from codesign.app.views import evaluation_fields

            print(evaluation_fields({k: v for k, v in result.items() if k not in ("logs", "realtime")}))
            print()
            print(fields({k: v for k, v in scored.info.items() if k != "files"}))
        return 0

    def _compare(self, args: argparse.Namespace, scored: Any) -> int:
        from codesign.robot.scoring import compare_logs

        comparison = compare_logs(scored, _load(args.design), args.design)
        result = comparison.to_json()
        if args.plots is not None:
            from codesign.app.logs_plots import write_compare_plots
            from codesign.app.staging import final_path, staged

            with staged(args.plots) as tmp:
                plots = write_compare_plots(scored.evaluation, comparison.simulated, tmp)
                result["plots"] = [str(final_path(tmp, args.plots, p)) for p in plots]
        if args.json:
            print(_json(result))
        else:
            from codesign.app.tables import table

            n_class, n_runs, n_periods = comparison.shape
            name = comparison.design.name
            print(
                f"logs: {n_class} plates x {n_runs} runs x {n_periods} periods; design {name!r} "
                f"simulated at the same input and counts ({scored.fidelity.n_washout} washout periods)"
            )
            print(table(["score", "logs", "+- SE", "design", "+- SE", "logs - design"], comparison.rows))
            for path in result.get("plots", []):
                print(path)
        return 0

    def _calibrate(self, args: argparse.Namespace, log: Any, design: Any) -> int:
        from codesign.app.staging import staged_text
        from codesign.robot.calibrate import calibrate, checked_fragment_toml
        from codesign.robot.logs import to_recording

        logged = to_recording(log, log.sampling_rate_Hz, design, washout_periods=args.washout)
        morph = logged.recording.morphology
        cal = calibrate(log, morph, logged.period_s, logged.run_phases_s)
        staged_text(
            args.out_file, checked_fragment_toml(cal, ", ".join(args.logs), morph, str(args.out_file))
        )
        if args.json:
            print(_json({"estimates": [e.__dict__ for e in cal.estimates], "out": str(args.out_file)}))
        else:
            from codesign.app.tables import table

            rows = [
                [e.field, e.value, e.se, e.unit, "yes" if e.determined else "no", e.source]
                for e in cal.estimates
            ]
            print(table(["field", "estimate", "+- SE", "unit", "determined", "estimated from"], rows))
            print(args.out_file)
        return 0

    def _identify(self, args: argparse.Namespace) -> int:
        from codesign.app.staging import check_output_file, staged_text
        from codesign.robot.identify import identify, measured_toml, read_log_folders

        check_output_file("--out", args.out_file)
        design = _load(args.design)
        logs = read_log_folders(args.logs)
        kinds = tuple(k.strip() for k in args.fit.split(",") if k.strip())
        ident = identify(
            logs, design, fit=kinds, max_se=args.max_se, use_force=not args.no_force,
            allow_undetermined=args.allow_undetermined, max_evaluations=args.max_evaluations,
            resolution=args.resolution,
        )  # fmt: skip
        staged_text(args.out_file, measured_toml(ident, design))
        if args.json:
            print(_json({**ident.to_json(), "out": str(args.out_file)}))
        else:
            from codesign.app.views import identification_table

            print(identification_table(ident))
            print(args.out_file)
        return 0

    def _protocol(self, args: argparse.Namespace) -> int:
        from codesign.app.staging import staged
        from codesign.robot.protocol import protocol_rows, simulate_protocol

        design = _load(args.design)
        rows = protocol_rows(design)
        with staged(args.out_dir) as tmp:
            folders = simulate_protocol(design, tmp)
        paths = [str(args.out_dir / f.name) for f in folders]
        if args.json:
            print(_json({"steps": rows, "folders": paths}))
        else:
            from codesign.app.tables import table

            keys = [
                "step",
                "amplitude_deg",
                "period_s",
                "periods_per_run",
                "plates",
                "postures",
                "duration_s",
            ]
            print(table(keys, [[r[k] for k in keys] for r in rows]))
            print("\n".join(paths))
        return 0

    def _check_identify(self, args: argparse.Namespace) -> int:
        from codesign.app.hardware.commissioning import (
            COMPARED_SCORES,
            validate_identification,
            write_validation,
        )
        from codesign.app.staging import staged
        from codesign.score.fidelity import resolve_fidelity

        resolve_fidelity(args.fidelity)
        target = _load(args.design)
        with staged(args.out_dir) as tmp:
            from codesign.robot.protocol import COMMISSIONING, SHORT

            v = validate_identification(
                target, tmp, seed=args.seed, fidelity=args.fidelity, max_evaluations=args.max_evaluations,
                steps=SHORT if args.protocol == "short" else COMMISSIONING,
                fit=tuple(k.strip() for k in args.fit.split(",") if k.strip()),
            )  # fmt: skip
            write_validation(v, tmp)
        if args.json:
            print(_json(v.to_json()))
        else:
            from codesign.app.tables import table

            print(
                table(
                    ["joint", "kind", "true", "as sheeted", "estimate", "+- SE", "resolution", "error %"],
                    [[r["joint"], r["kind"], r["true"], r["as_sheeted"], r["estimate"], r["se"],
                      r["resolution"], 100 * r["error"]] for r in v.joints],
                )
            )  # fmt: skip
            print()
            print(
                table(
                    ["score", "target", "as sheeted", "true", "measured", "true SE", "measured SE"],
                    [[s, v.scores["target"][s], v.scores["as_sheeted"][s], v.scores["true"][s],
                      v.scores["measured"][s], v.scores["true"][f"{s}_se"], v.scores["measured"][f"{s}_se"]]
                     for s in COMPARED_SCORES],
                )
            )  # fmt: skip
            print()
            print(_json(v.summary, indent=1))
            print(args.out_dir / "validation.json")
        return 0


COMMANDS: tuple[Command, ...] = (
    Simulate(),
    Evaluate(),
    Ipc(),
    IpcRelation(),
    Optimize(),
    Sweep(),
    Plot(),
    Discrimination(),
    ExportMjcf(),
    Bench(),
    Report(),
    BuildSheet(),
    TransferGap(),
    Examples(),
    Logs(),
)


def version() -> str:
    """The installed distribution's version (``codesign.__version__`` when run from a source tree)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("codesign")
    except PackageNotFoundError:
        import codesign

        return codesign.__version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="codesign", description="Co-design a tendon-driven neck and its physical reservoir."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="log what happens on stderr: -v the steps (storage, study, memory estimates, MuJoCo's "
        "warnings), -vv every trial's parameters too",
    )
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="only errors on stderr: no progress lines, no warnings"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, epilog=f"example: {cmd.example}")
        cmd.add_arguments(p)
        p.set_defaults(handler=cmd)
    return parser


#: The options that name an output folder, by their argparse destination.
_OUTPUT_FOLDERS = {"out": "--out", "out_dir": "--out", "plots": "--plots", "export_csv": "--export-csv"}


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so that both unwind the same way."""


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated


#: The logger of the package: every module logs to a child of it (``logging.getLogger(__name__)``).
LOGGER = logging.getLogger("codesign")
#: The chosen verbosity for worker processes (``optimize --n-jobs``): -1 quiet ... 2 debug.
VERBOSITY_ENV = "CODESIGN_VERBOSITY"
#: MuJoCo's warnings (codesign.sim.simulate.MUJOCO_LOGGER), named here so that the CLI starts fast.
MUJOCO_LOG = logging.getLogger("codesign.sim.mujoco")


def log_level(verbosity: int) -> int:
    """The level of the ``codesign`` logger for a verbosity: -1 (``-q``) ERROR, 0 WARNING (the
    default), 1 (``-v``) INFO, 2 or more (``-vv``) DEBUG. Progress lines are shown while the
    logger is enabled for WARNING, i.e. unless ``-q``."""
    if verbosity < 0:
        return logging.ERROR
    return (logging.WARNING, logging.INFO)[verbosity] if verbosity < 2 else logging.DEBUG


def _configure_logging(verbosity: int) -> logging.Handler:
    """Log the ``codesign`` hierarchy to stderr at :func:`log_level`; returns the handler (removed
    by :func:`main` when the command ends, so that repeated calls do not stack handlers)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("codesign: %(levelname)s: %(name)s: %(message)s"))
    LOGGER.addHandler(handler)
    LOGGER.setLevel(log_level(verbosity))
    LOGGER.propagate = False  # one line per record, whatever the root logger does
    # MuJoCo's warnings come with -v: without it a divergence is its one error line, not more.
    MUJOCO_LOG.setLevel(logging.WARNING if verbosity >= 1 else logging.ERROR)
    return handler


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.verbosity = -1 if args.quiet else args.verbose
    handler = _configure_logging(args.verbosity)
    previous_env = os.environ.get(VERBOSITY_ENV)
    os.environ[VERBOSITY_ENV] = str(args.verbosity)  # inherited by worker processes
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        from codesign.app.staging import check_output_folder

        for dest, option in _OUTPUT_FOLDERS.items():
            if getattr(args, dest, None) is not None:
                check_output_folder(option, getattr(args, dest))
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
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(logging.NOTSET)
        LOGGER.propagate = True
        MUJOCO_LOG.setLevel(logging.NOTSET)
        if previous_env is None:
            os.environ.pop(VERBOSITY_ENV, None)
        else:
            os.environ[VERBOSITY_ENV] = previous_env


if __name__ == "__main__":
    raise SystemExit(main())
