"""Figures of ``codesign logs compare``: a robot's logs beside the simulated design.

Plotting only reads results (two :class:`~codesign.score.evaluate.Evaluation` and their class
means); nothing here simulates or reads a log.
"""

from __future__ import annotations

from pathlib import Path

from codesign.app.plotting import pyplot, save_figure
from codesign.design.channels import LOG_UNITS, channel_groups, kind_of_channel
from codesign.score.evaluate import Evaluation

__all__ = ["write_compare_plots"]


def _accuracy(logs: Evaluation, sim: Evaluation, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for ev, label, color in ((logs, "robot logs", "C0"), (sim, "simulated design", "C1")):
        ax.plot(ev.time_s, ev.accuracy_mean, color=color, label=f"{label}, p(i)")
        ax.fill_between(
            ev.time_s,
            ev.accuracy_mean - ev.accuracy_std,
            ev.accuracy_mean + ev.accuracy_std,
            color=color,
            alpha=0.2,
        )
    ax.axhline(logs.chance, color="k", lw=0.6, ls=":", label="chance")
    ax.set(xlabel="time in period [s]", ylabel="accuracy p(i)", ylim=(0, 1.05))
    ax.legend(fontsize=7)
    save_figure(fig, path)


def _traces(logs: Evaluation, sim: Evaluation, names: list[str], path: Path, ncols: int) -> None:
    plt = pyplot()
    nrows = -(-len(names) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 1.6 * nrows), sharex=True, squeeze=False)
    cmap = plt.get_cmap("viridis")  # the colours of codesign.app.plotting: light to heavy damping
    colors = [cmap(k / max(1, logs.n_classes - 1)) for k in range(logs.n_classes)]
    for ax, name in zip(axes.flat, names, strict=False):
        unit = kind_of_channel(name).log_units[0]
        scale = LOG_UNITS[unit][1]
        for ev, style in ((logs, "-"), (sim, "--")):
            k = ev.channels.index(name)
            for c in range(ev.n_classes):
                ax.plot(ev.sample_time_s, ev.mean_trace[c, :, k] * scale, style, color=colors[c], lw=0.8)
        ax.set_title(f"{name} [{unit}]", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    fig.suptitle(
        "class means over a period: solid robot logs, dashed simulated design; colour = plate", fontsize=8
    )
    save_figure(fig, path)


def write_compare_plots(logs: Evaluation, sim: Evaluation, out_dir: str | Path) -> list[Path]:
    """Write the accuracy curves, the per-joint trajectories and the force traces of ``logs``
    and ``sim`` overlaid, as PNG files into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "accuracy_curves.png"]
    _accuracy(logs, sim, paths[0])
    common = [c for c in logs.channels if c in sim.channels]
    groups = channel_groups(common)
    joints = [common[i] for i in groups["joints"]]
    forces = [common[i] for i in groups["force"]]
    if joints:
        paths.append(out / "joint_trajectories.png")
        _traces(logs, sim, joints, paths[-1], ncols=4)
    if forces:
        paths.append(out / "force_traces.png")
        _traces(logs, sim, forces, paths[-1], ncols=1)
    return paths
