"""Figures of an :class:`~codesign.score.evaluate.Evaluation`. Plotting only reads results: nothing
here simulates. Matplotlib is imported only in this module (Agg back end, PNG files)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from codesign.design.channels import CHANNEL_KINDS, LOG_UNITS, kind_of_channel
from codesign.design.spec import JOINT_NAMES
from codesign.score.capacity import CapacityFigure
from codesign.score.evaluate import Evaluation

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_capacity", "write_evaluation_plots", "log_ticks", "pyplot", "save_figure"]


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg back end (imported here only, on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Figure, path: Path, dpi: int = 120, tight: bool = True) -> None:
    """Write ``fig`` to ``path`` (PNG) and release it; every figure of codesign ends here."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)


def log_tick_values(low: float, high: float) -> list[float]:
    """Where a log axis from ``low`` to ``high`` (both > 0) puts its labelled ticks, so that no
    two labels crowd: 1, 2, 3 and 5 times each power of ten on an axis of at most one decade,
    1, 2 and 5 times up to 2.5 decades, every power of ten up to six decades and every k-th
    beyond; 1 ... 9 times each power where that gives fewer than two ticks, and the two ends
    where even that does.

    Raises:
      ValueError: unless 0 < low < high.
    """
    if not 0 < low < high:
        raise ValueError(f"expected 0 < low < high, got {low}, {high}")
    decades = math.log10(high / low)
    first, last = math.floor(math.log10(low)), math.ceil(math.log10(high))

    def ticks(multiples: tuple[int, ...], every: int) -> list[float]:
        values = [float(f"{m * 10.0**k:.12g}") for k in range(first, last + 1, every) for m in multiples]
        return [v for v in values if low * (1 - 1e-9) <= v <= high * (1 + 1e-9)]

    subs = (1, 2, 3, 5) if decades <= 1 else (1, 2, 5) if decades <= 2.5 else (1,)
    for values in (ticks(subs, max(1, math.ceil(decades / 6))), ticks(tuple(range(1, 10)), 1)):
        if len(values) >= 2:
            return values
    return [low, high]


def log_ticks(ax: Any, axis: str = "x") -> None:
    """Label a log ``axis`` of ``ax`` (``"x"`` or ``"y"``) at :func:`log_tick_values` of its
    limits, in plain numbers (``0.2``, ``50``), and leave the minor ticks unlabelled: the minor
    labels matplotlib puts on a short log axis (``2 x 10^1``, ``3 x 10^1``, ...) overlap."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    low, high = ax.get_xlim() if axis == "x" else ax.get_ylim()
    low, high = sorted((low, high))
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(FixedLocator(log_tick_values(low, high)))
    target.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_formatter(NullFormatter())


def _class_colors(n: int) -> list[tuple[float, float, float, float]]:
    plt = pyplot()
    cmap = plt.get_cmap("viridis")
    return [cmap(k / max(1, n - 1)) for k in range(n)]


def plot_accuracy(ev: Evaluation, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(ev.time_s, ev.accuracy_mean, color="C0", label="p(i), mean")
    ax.fill_between(
        ev.time_s,
        ev.accuracy_mean - ev.accuracy_std,
        ev.accuracy_mean + ev.accuracy_std,
        color="C0",
        alpha=0.25,
        label="std",
    )
    if ev.probability_curve.size == ev.time_s.size:
        ax.plot(ev.time_s, ev.probability_curve, color="C1", lw=1, label="q(i), true-class probability")
    if ev.information_curve_bits.size == ev.time_s.size:
        # Information as a share of the class entropy log2 K, on the same 0 ... 1 axis.
        share = ev.information_curve_bits / np.log2(ev.n_classes)
        ax.plot(ev.time_s, share, color="C4", lw=1, label="I(i) / log2 K")
    ax.axhline(ev.chance, color="k", ls="--", lw=1, label=f"chance {ev.chance:.2f}")
    ax.axvspan(0, ev.period_s / 4, color="C2", alpha=0.1, label="haptic memory window")
    if np.isfinite(ev.collision_time_s):
        ax.axvline(ev.collision_time_s, color="C3", lw=1, label="collision")
    ax.set(
        xlabel="time in period [s]",
        ylabel="accuracy",
        ylim=(0, 1.05),
        title=f"{ev.design}: LP {ev.learning_performance:.3f} +- {ev.learning_performance_se:.3f}, "
        f"HM {ev.haptic_memory:.3f} +- {ev.haptic_memory_se:.3f}",
    )
    ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, path)


def plot_esp(ev: Evaluation, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    im = ax.imshow(
        ev.esp_sigma.T,
        aspect="auto",
        origin="lower",
        cmap="magma",
        extent=(0, ev.sample_time_s[-1], -0.5, ev.esp_sigma.shape[1] - 0.5),
    )
    ax.set_yticks(range(len(JOINT_NAMES)), JOINT_NAMES, fontsize=6)
    ax.set(xlabel="time in period [s]", title=f"sigma(t) per joint [rad], ESP index {ev.esp_index:.2e}")
    fig.colorbar(im, ax=ax, label="sigma [rad]")
    save_figure(fig, path)


def plot_silhouette(ev: Evaluation, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    t = ev.sample_time_s
    colors = plt.get_cmap("coolwarm")(np.linspace(0, 1, len(ev.silhouette_joints)))
    for j, series in enumerate(ev.silhouette_joints):
        ax.plot(
            t,
            series,
            color=colors[j],
            lw=0.7,
            alpha=0.8,
            label=JOINT_NAMES[j] if j in (0, len(colors) - 1) else None,
        )
    ax.plot(t, ev.silhouette_force, color="k", lw=1.5, label="force")
    ax.plot([ev.silhouette_max_time_s], [ev.silhouette_max], "k*", ms=9)
    ax.set(xlabel="time in period [s]", ylabel="silhouette coefficient", ylim=(-1, 1))
    ax.legend(fontsize=7)
    save_figure(fig, path)


def plot_traces(ev: Evaluation, path: Path) -> None:
    plt = pyplot()
    picks = [c for kind in CHANNEL_KINDS for c in kind.traced if c in ev.channels]
    fig, axes = plt.subplots(len(picks), 1, figsize=(6, 1.4 * len(picks)), sharex=True)
    axes = np.atleast_1d(axes)
    colors = _class_colors(ev.n_classes)
    for ax, name in zip(axes, picks, strict=True):
        k = ev.channels.index(name)
        unit = kind_of_channel(name).log_units[0]
        scale = LOG_UNITS[unit][1]
        for c in range(ev.n_classes):
            ax.plot(ev.sample_time_s, ev.mean_trace[c, :, k] * scale, color=colors[c], lw=0.8)
        ax.set_ylabel(f"{name}\n[{unit}]", fontsize=7)
    axes[-1].set_xlabel("time in period [s] (class means; colour = plate class, light to heavy damping)")
    save_figure(fig, path)


def plot_posture(ev: Evaluation, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    frames = ev.posture_xz
    shades = plt.get_cmap("Greys")(np.linspace(0.3, 0.9, len(frames)))
    for f, pts in enumerate(frames):
        ax.plot(pts[:, 0], pts[:, 1], "-", color=shades[f], lw=1)
    colors = _class_colors(ev.n_classes)
    for c in range(ev.n_classes):
        ax.plot(ev.beak_tip_xz[c, :, 0], ev.beak_tip_xz[c, :, 1], color=colors[c], lw=1)
    ax.set(xlabel="x [m]", ylabel="z [m]", aspect="equal", title="posture over a period and beak trajectory")
    save_figure(fig, path)


def write_evaluation_plots(ev: Evaluation, out_dir: str | Path) -> list[Path]:
    """Write the evaluation's figures as PNG files into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = {
        "accuracy_curve.png": plot_accuracy,
        "esp_sigma.png": plot_esp,
        "silhouette.png": plot_silhouette,
        "traces.png": plot_traces,
        "posture.png": plot_posture,
    }
    paths = []
    for name, draw in figures.items():
        tmp = out / f".{name}.tmp.png"
        draw(ev, tmp)
        tmp.replace(out / name)
        paths.append(out / name)
    return paths


def plot_capacity(data: CapacityFigure, path: Path) -> None:
    """The IPC of a design (:func:`codesign.score.capacity.capacity_figure_data`): the capacity
    of each degree against the delay of the oldest input [s], stacked, and the total per degree."""
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [3, 1]})
    bottom = np.zeros_like(data.delay_s)
    width = float(data.delay_s[1] - data.delay_s[0]) if data.delay_s.size > 1 else 1.0
    for d, row in enumerate(data.capacity, start=1):
        ax.bar(data.delay_s, row, width=width, bottom=bottom, label=f"degree {d}", align="edge")
        bottom = bottom + row
    ax.set_xlabel("delay of the oldest input [s]")
    ax.set_ylabel("capacity")
    ax.legend()
    ax.set_title(data.title)
    degrees = np.arange(1, data.by_degree.size + 1)
    bx.bar(degrees, data.by_degree)
    bx.axhline(data.rank, color="k", linestyle="--", label=f"rank {data.rank}")
    bx.set_xticks(degrees)
    bx.set_xlabel("degree")
    bx.set_ylabel("capacity")
    bx.legend()
    save_figure(fig, path)
