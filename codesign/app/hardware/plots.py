"""Figures of the hardware transfer (matplotlib only here, through :mod:`codesign.app.plotting`).
They draw precomputed data: nothing here simulates or maps."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from codesign.app.plotting import log_ticks, pyplot, save_figure
from codesign.design.spec import JOINT_NAMES
from codesign.parts.mapping import Build, MonteCarlo, MonteCarloBands

if TYPE_CHECKING:  # transfer_gap draws with this module: the data type only, no import cycle
    from codesign.app.hardware.transfer_gap import GapPlotData

__all__ = ["plot_transfer_gap", "plot_joint_targets"]

_LABELS = {
    "learning_performance": "LP",
    "haptic_memory": "HM",
    "lp_x_hm": "LP x HM",
    "info_lp_x_hm": "information\nLP x HM",
}


def plot_transfer_gap(data: GapPlotData, path: Path) -> None:
    """Target vs as-built LP, HM, LP x HM and information LP x HM, with the Monte Carlo band and
    samples; the study's objective is marked on its tick label."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    x = np.arange(len(data.scores))
    wd = 0.2
    ax.bar(x - 1.5 * wd, data.target, wd, label="target", color="C0")
    ax.bar(x - 0.5 * wd, data.as_built, wd, label="as built (friction brakes)", color="C1")
    ax.bar(x + 0.5 * wd, data.as_built_viscous, wd, label="as built (brakes as viscous)", color="C2")
    if len(data.samples):
        err = np.abs(np.stack([data.mc_mean - data.mc_p5, data.mc_p95 - data.mc_mean]))
        ax.bar(
            x + 1.5 * wd, data.mc_mean, wd, yerr=err, capsize=3, label="Monte Carlo mean, 5-95 %", color="C3"
        )
        for i in range(len(data.scores)):
            ax.scatter(
                np.full(len(data.samples), x[i] + 1.5 * wd), data.samples[:, i], s=8, color="k", zorder=3
            )
    labels = [_LABELS.get(s, s) + ("\n(objective)" if s in data.objective else "") for s in data.scores]
    ax.set_xticks(x, labels)
    ax.set(ylim=(0, 1.35), ylabel="score", title=data.title)
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, loc="upper center", ncol=2)
    save_figure(fig, path)


def plot_joint_targets(build: Build, mc: MonteCarlo | MonteCarloBands, path: Path) -> None:
    """Per joint: target S and D against the predicted values and their 5-95 % band."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    k = np.arange(len(JOINT_NAMES))
    j = build.joints
    for ax, q, unit, tgt, pred in (
        (
            axes[0],
            "stiffness",
            "S [Nm/rad]",
            [x.target_stiffness for x in j],
            [x.predicted_stiffness for x in j],
        ),
        (axes[1], "damping", "D [Nms/rad]", [x.target_damping for x in j], [x.predicted_damping for x in j]),
    ):
        med, lo, hi = mc.band(q)
        ax.fill_between(k, lo, hi, color="C1", alpha=0.25, label="as built, 5-95 %")
        ax.plot(k, pred, "o-", color="C1", ms=3, label="as built, nominal")
        ax.plot(k, tgt, "k--", label="target")
        ax.set(ylabel=unit, yscale="log")
        log_ticks(ax, "y")
        ax.legend(fontsize=7)
    axes[1].set_xticks(k, JOINT_NAMES, fontsize=7)
    axes[0].set_title(f"{build.morphology.name}: targets and the built joints", fontsize=9)
    save_figure(fig, path)
