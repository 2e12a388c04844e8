"""Figures of a study: heatmaps, history, Pareto front and importances, as PNG files.

Only draws what :mod:`codesign.search.analysis` computed; matplotlib (Agg back end) is imported
lazily here, never in the search core.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
import optuna

from codesign.app.plotting import log_ticks, pyplot, save_figure
from codesign.app.staging import final_path, staged
from codesign.score.registry import SCORES
from codesign.search.analysis import (
    SCORE_LABELS,
    VALUES,
    HeatmapData,
    HistoryData,
    ImportanceData,
    ParetoData,
    heatmap_data,
    history_data,
    importance_data,
    parameter_names,
    pareto_data,
)
from codesign.search.relation import CapacityScatter, capacity_scatter
from codesign.search.study import Study

__all__ = [
    "HEATMAP_VALUES",
    "ANALYSIS_HEATMAPS",
    "draw_heatmap",
    "draw_pareto",
    "draw_capacity_scatter",
    "write_study_plots",
]

#: Colour-bar label of each heatmap, by the short name of :data:`codesign.search.analysis.VALUES`.
HEATMAP_LABELS = {
    "lp": "learning performance LP",
    "hm": "haptic memory HM",
    "esp": "ESP index",
    "lp_x_hm": "LP x HM",
    "info_lp_x_hm": "information LP x HM (of log2 K each)",
    "ipc": "total IPC (capacities)",
    "memory_capacity": "memory capacity (IPC of degree 1)",
}
#: Heatmaps of an analysis a study may not run (``analyses = ["ipc"]``): drawn where its trials
#: record it, left out without a warning where none does.
ANALYSIS_HEATMAPS = tuple(s.short for s in SCORES if s.analysis is not None and s.short in HEATMAP_LABELS)
#: File suffix (a short name of VALUES) -> (trial attribute, colour-bar label).
HEATMAP_VALUES = {name: (VALUES[name], label) for name, label in HEATMAP_LABELS.items()}

log = logging.getLogger(__name__)


def _edges(values: Sequence[Any], log: bool) -> tuple[np.ndarray, bool]:
    """Cell edges around each axis value (geometric midpoints on a log axis); non-numeric
    values get index positions. Returns the edges and whether they are the values' own."""
    if not all(isinstance(v, Real) for v in values):
        return np.arange(len(values) + 1) - 0.5, False
    v = np.asarray(values, dtype=float)
    w = np.log(v) if log else v
    if len(w) == 1:
        mid = np.array([w[0] - 0.5, w[0] + 0.5])
    else:
        inner = (w[1:] + w[:-1]) / 2
        mid = np.concatenate([[w[0] - (inner[0] - w[0])], inner, [w[-1] + (w[-1] - inner[-1])]])
    return (np.exp(mid) if log else mid), True


def _fmt(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def draw_heatmap(data: HeatmapData, path: Path, label: str | None = None) -> None:
    """One panel per outer cell (rows: ``outer[0]``, columns: ``outer[1]``), a shared colour
    scale; log axes for log-scale parameters. A grid study's map is its cells; a sampled one's
    (``data.sampled``) its trials, each a point coloured by its value."""
    plt = pyplot()
    n_rows, n_cols = data.z.shape[:2]
    fig, axes = plt.subplots(
        n_rows,
        n_cols,
        figsize=(1.2 + 3.0 * n_cols, 0.6 + 2.7 * n_rows),
        squeeze=False,
        sharex=True,
        sharey=True,
        layout="constrained",
    )
    xe, x_numeric = _edges(data.x_values, data.x_log)
    ye, y_numeric = _edges(data.y_values, data.y_log)
    finite = data.z[np.isfinite(data.z)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    units = data.outer_units or ("",) * len(data.outer)
    mappable = None
    for r in range(n_rows):
        for c in range(n_cols):
            ax = axes[r, c]
            if data.sampled:
                here = (data.point_cell[:, 0] == r) & (data.point_cell[:, 1] == c)
                order = np.argsort(data.point_value[here])  # the best drawn last, on top
                mappable = ax.scatter(
                    data.point_x[here][order], data.point_y[here][order], c=data.point_value[here][order],
                    vmin=vmin, vmax=vmax, s=36, edgecolors="k", linewidths=0.4,
                )  # fmt: skip
            else:
                mappable = ax.pcolormesh(xe, ye, np.ma.masked_invalid(data.z[r, c]), vmin=vmin, vmax=vmax)
            if x_numeric and data.x_log:
                ax.set_xscale("log")
                log_ticks(ax, "x")
            if y_numeric and data.y_log:
                ax.set_yscale("log")
                log_ticks(ax, "y")
            if not x_numeric:
                ax.set_xticks(range(len(data.x_values)), [_fmt(v) for v in data.x_values])
            if not y_numeric:
                ax.set_yticks(range(len(data.y_values)), [_fmt(v) for v in data.y_values])
            title = [
                f"{n} = {_fmt(data.outer_values[i][(r, c)[i]])}{' ' + units[i] if units[i] else ''}"
                for i, n in enumerate(data.outer)
            ]
            if title:
                ax.set_title(", ".join(title), fontsize=8)
            if r == n_rows - 1:
                ax.set_xlabel(data.x_label or data.x)
            if c == 0:
                ax.set_ylabel(data.y_label or data.y)
    assert mappable is not None
    fig.colorbar(mappable, ax=axes, label=label or data.value, shrink=0.9)
    save_figure(fig, path, dpi=110, tight=False)


def draw_history(data: HistoryData, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(data.number, data.values, "o", ms=3, color="C0", label="trial")
    ax.step(data.number, data.best, where="post", color="C3", label="best so far")
    ax.set(xlabel="trial number", ylabel=data.value, title=f"optimization history ({data.direction})")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def draw_pareto(data: ParetoData, path: Path) -> None:
    """The trials in the pair of scores the study maximized, the Pareto set drawn over them and
    the best trial as a ring around its point (never a marker that hides the set)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    off = ~data.on_front
    ax.plot(data.x_values[off], data.y_values[off], "o", ms=4, color="0.6", label=f"trial ({int(off.sum())})",
            zorder=2)  # fmt: skip
    order = np.argsort(data.x_values[data.on_front])
    ax.plot(
        data.x_values[data.on_front][order],
        data.y_values[data.on_front][order],
        "o-",
        ms=5,
        color="C3",
        label=f"Pareto set ({int(data.on_front.sum())})",
        zorder=3,
    )
    if data.best is not None:
        i = int(np.flatnonzero(data.number == data.best)[0])
        ax.plot(data.x_values[i], data.y_values[i], "o", ms=15, mfc="none", mec="C1", mew=2, zorder=4,
                label=f"{data.best_label} (trial {data.best})")  # fmt: skip
    ax.set(
        xlabel=data.x_label,
        ylabel=data.y_label,
        title=f"{data.x} vs {data.y} (study maximizes {data.objective})",
    )
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    save_figure(fig, path)


def draw_capacity_scatter(data: CapacityScatter, path: Path) -> None:
    """A capacity measure of the body against a task score, one point per trial, with
    Spearman's rho in the title (:func:`codesign.search.relation.capacity_scatter`)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    ax.plot(data.x, data.y, "o", ms=4, color="C0")
    ax.set(
        xlabel=SCORE_LABELS.get(data.measure, data.measure),
        ylabel=SCORE_LABELS.get(data.score, data.score),
        title=f"{data.study}: {data.measure} vs {data.score} ({data.x.size} trials, "
        f"Spearman {data.rho:+.2f})",
    )
    ax.title.set_fontsize(9)
    save_figure(fig, path)


def draw_importances(data: ImportanceData, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 0.8 + 0.4 * max(1, len(data.names))))
    if data.names:
        ax.barh(data.names[::-1], data.importances[::-1], color="C0")
        ax.set(xlabel=f"importance for {data.target} (fANOVA)")
    else:
        ax.text(0.5, 0.5, data.note, ha="center", va="center", transform=ax.transAxes, fontsize=9)
        ax.set_axis_off()
    ax.set_title("parameter importances")
    save_figure(fig, path)


def _save(draw: Any, data: Any, path: Path, *extra: Any) -> Path:
    draw(data, path, *extra)
    return path


def write_study_plots(
    ostudy: optuna.Study,
    study: Study | None,
    out_dir: str | Path,
    x: str | None = None,
    y: str | None = None,
    outer: Sequence[str] | None = None,
) -> list[Path]:
    """Write the study's PNG figures into ``out_dir``; returns their paths.

    Heatmaps (``heatmap_{lp,hm,esp,lp_x_hm,info_lp_x_hm}.png``, and ``heatmap_{ipc,memory_capacity}.png``
    where the trials recorded the ``ipc`` analysis) are over ``x`` and ``y`` (default: the first
    two parameters of the study file, or of the trials without one), one inner map per cell of
    the ``outer`` parameters (default: the next up to two); none with fewer than two parameters.
    A heatmap whose value no complete trial records (finite) is left out, with a warning.
    Always ``history.png``, ``pareto.png`` and ``importances.png``; ``ipc_vs_lp_x_hm.png`` where
    the trials recorded the ``ipc`` analysis.
    """
    with staged(out_dir) as tmp:
        paths = _write_study_plots(ostudy, study, tmp, x, y, outer)
    return [final_path(tmp, Path(out_dir), p) for p in paths]


def _write_study_plots(
    ostudy: optuna.Study,
    study: Study | None,
    out: Path,
    x: str | None,
    y: str | None,
    outer: Sequence[str] | None,
) -> list[Path]:
    names = [p.name for p in study.parameters] if study is not None else parameter_names(ostudy)
    x = x or (names[0] if names else None)
    y = y or next((n for n in names if n != x), None)
    if outer is None:
        outer = [n for n in names if n not in (x, y)][:2]
    paths: list[Path] = []
    if x is not None and y is not None:
        for suffix, (attr, label) in HEATMAP_VALUES.items():
            data = heatmap_data(ostudy, x, y, attr, outer, study)
            if not data.x_values or not data.y_values:  # no COMPLETE trial records a finite value
                if suffix in ANALYSIS_HEATMAPS:
                    continue  # the study did not run the analysis
                log.warning(
                    "study %r: no complete trial records a finite %s over %s and %s: "
                    "heatmap_%s.png not drawn",
                    ostudy.study_name, data.value, x, y, suffix,
                )  # fmt: skip
                continue
            paths.append(_save(draw_heatmap, data, out / f"heatmap_{suffix}.png", label))
    paths.append(_save(draw_history, history_data(ostudy), out / "history.png"))
    objective = study.objective if study is not None else None  # else the stored study's own
    paths.append(_save(draw_pareto, pareto_data(ostudy, objective), out / "pareto.png"))
    scatter = capacity_scatter(ostudy)
    if scatter.x.size:  # the trials recorded the ipc analysis
        paths.append(_save(draw_capacity_scatter, scatter, out / "ipc_vs_lp_x_hm.png"))
    importances = importance_data(ostudy, seed=study.seed if study is not None else 0)
    paths.append(_save(draw_importances, importances, out / "importances.png"))
    return paths
