"""Figures of the paper report: each draws one claim's ``figure`` data (matplotlib only here).

Every function takes a :class:`codesign.app.report.claims.Claim` and returns a matplotlib Figure,
or None where the claim holds no figure data (a study was not given).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from codesign.app.plotting import log_ticks, pyplot
from codesign.app.report.claims import Claim

__all__ = ["draw"]


def _map(
    ax: Any, m: dict[str, Any], title: str, log: bool = False, vmin: float = 0.0, vmax: float = 1.0
) -> Any:
    z = np.array(m["z"], dtype=float)
    if log:
        z = np.log10(np.where(z > 0, z, np.nan))
        vmin, vmax = float(np.nanmin(z)), float(np.nanmax(z))
    im = ax.imshow(z, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
    ax.set_xticks(range(len(m["damping"])), [f"{d:.3g}" for d in m["damping"]], rotation=45)
    ax.set_yticks(range(len(m["stiffness"])), [f"{s:.3g}" for s in m["stiffness"]])
    ax.set_xlabel("damping D [Nms/rad]")
    ax.set_ylabel("stiffness S [Nm/rad]")
    ax.set_title(title, fontsize=9)
    for i in range(z.shape[0]):
        for j in range(z.shape[1]):
            if np.isfinite(z[i, j]):
                ax.text(j, i, f"{z[i, j]:.2f}", ha="center", va="center", fontsize=7, color="w")
    return im


def _at(m: dict[str, Any]) -> str:
    """The input of a map, as its data give it."""
    return f"A = {m['amplitude']:g} deg, T = {m['period']:g} s"


def fig_1(c: Claim) -> Any:
    f = c.figure
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.semilogx(f["speed"], f["best_lp"], "o-")
    a.axhline(f["chance"], color="r", ls="--", label="chance")
    a.set_xlabel("input speed A/T [deg/s]")
    a.set_ylabel("best learning performance")
    a.set_ylim(0, 1.05)
    log_ticks(a, "x")
    a.legend()
    _map(b, f["lp_map"], f"LP at {_at(f['lp_map'])}")
    fig.tight_layout()
    return fig


def fig_2(c: Claim) -> Any:
    f = c.figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    sp, st, mid = np.array(f["speed"]), np.array(f["stiffness"]), np.array(f["mid"], dtype=bool)
    ax.loglog(sp[~mid], st[~mid], "o", color="0.5", label="other inputs")
    band = f"{sp[mid].min():g}-{sp[mid].max():g} deg/s" if mid.any() else "none"
    ax.loglog(sp[mid], st[mid], "o", color="C0", label=band)
    ax.set_xlabel("input speed A/T [deg/s]")
    ax.set_ylabel("stiffness at the best LP [Nm/rad]")
    log_ticks(ax, "x")
    log_ticks(ax, "y")
    ax.legend()
    return fig


def fig_3(c: Claim) -> Any:
    f = c.figure
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    im = _map(a, f["esp_map"], f"log10 ESP index [rad] (holds below {f['threshold']:g})", log=True)
    fig.colorbar(im, ax=a)
    _map(b, f["lp_map"], f"LP at {_at(f['lp_map'])}")
    esp = np.array(f["esp_map"]["z"], dtype=float)
    for i, j in zip(*np.nonzero(esp >= f["threshold"]), strict=True):
        b.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", ec="r", lw=0))
    fig.tight_layout()
    return fig


def fig_4(c: Claim) -> Any:
    f = c.figure
    if not f:
        return None
    plt = pyplot()
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = np.array(f["time_s"])
    for k, trace in enumerate(f["force"]):
        a.plot(t, trace, lw=0.8, color=plt.cm.viridis(k / max(1, len(f["force"]) - 1)))
    a.set_ylabel("vertical beak force [N]\n(class means)")
    b.plot(t, f["silhouette"], label=f["label"], color="k")
    for name, sil in f.get("by_body", {}).items():
        if name != f["label"].split(",")[0]:
            b.plot(t, sil, lw=0.8, label=name)
    b.legend(fontsize=7)
    b.set_ylabel("force silhouette")
    b.set_xlabel("time in period [s]")
    a.set_title(f"body {f['label']}", fontsize=9)
    return fig


def fig_5(c: Claim) -> Any:
    f = c.figure
    plt = pyplot()
    has_map, has_sil = "hm_map" in f, "flex_silhouette_joints" in f
    has_curves = bool(f.get("curves"))
    n = 1 + has_map + 2 * has_sil + has_curves
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 4))
    axes = list(np.atleast_1d(axes))
    if has_curves:
        ax = axes.pop(0)
        for k, cur in enumerate(f["curves"]):
            ax.plot(cur["phase"], cur["accuracy"], label=cur["label"], color=f"C{k}")
            if np.isfinite(cur["collision_phase"]):
                ax.axvline(cur["collision_phase"], color=f"C{k}", ls=":", lw=0.8)
        ax.axhline(f["chance"], color="r", ls="--", lw=0.8, label="chance")
        ax.axvline(0.25, color="0.5", lw=0.8)
        ax.set_xlabel("t / T (dotted: collision; grey: T/4)")
        ax.set_ylabel("accuracy p(i)")
        ax.set_ylim(0, 1.05)
        ax.legend(fontsize=7)
    ax = axes[0]
    x = np.arange(len(f["joints"]))
    if f.get("flex_per_joint_hm"):
        ax.plot(x, f["flex_per_joint_hm"], "o-", label="flex")
    if f.get("rigid_per_joint_hm"):
        ax.plot(x, f["rigid_per_joint_hm"], "s-", label="rigid")
    ax.set_xticks(x, f["joints"], rotation=90)
    ax.set_ylabel("per-joint haptic memory")
    ax.legend()
    k = 1
    if has_map:
        _map(axes[k], f["hm_map"], f"HM at {_at(f['hm_map'])}")
        k += 1
    if has_sil:
        t = np.array(f["time_s"])
        for name in ("flex", "rigid"):
            s = np.array(f[f"{name}_silhouette_joints"])
            axes[k].imshow(
                s,
                aspect="auto",
                origin="upper",
                cmap="RdBu_r",
                vmin=-0.6,
                vmax=0.6,
                extent=(t[0], t[-1], len(s) - 0.5, -0.5),
            )
            axes[k].set_yticks(x, f["joints"], fontsize=6)
            axes[k].set_xlabel("time in period [s]")
            axes[k].set_title(f"joint silhouette, {name}", fontsize=9)
            k += 1
    fig.tight_layout()
    return fig


def fig_6(c: Claim) -> Any:
    f = c.figure
    if not f:
        return None
    plt = pyplot()
    n = ("two_region" in f) * 2 + ("three_region" in f)
    fig, axes = plt.subplots(1, n, figsize=(4.8 * n, 4))
    axes = list(np.atleast_1d(axes))
    if "two_region" in f:
        t = f["two_region"]
        a = axes.pop(0)
        z = np.array(t["hm"], dtype=float)
        a.imshow(z, origin="lower", vmin=0, vmax=1, aspect="auto")
        a.set_xticks(range(len(t["damping_ratio"])), t["damping_ratio"])
        a.set_yticks(range(len(t["stiffness_ratio"])), t["stiffness_ratio"])
        a.set_xlabel("cranial / caudal damping")
        a.set_ylabel("cranial / caudal stiffness")
        caudal = f"S = {t['caudal_stiffness']:g}, " if t.get("caudal_stiffness") is not None else ""
        a.set_title(f"HM, caudal {caudal}D = {t['caudal_damping']:g}", fontsize=9)
        for i in range(z.shape[0]):
            for j in range(z.shape[1]):
                a.text(j, i, f"{z[i, j]:.2f}", ha="center", va="center", fontsize=7, color="w")
        b = axes.pop(0)
        d = [r["caudal_damping_Nms_per_rad"] for r in t["by_caudal_damping"]]
        b.semilogx(d, [r["best_hm"] for r in t["by_caudal_damping"]], "o-", label="heterogeneous (best)")
        b.semilogx(d, [r["uniform_hm"] for r in t["by_caudal_damping"]], "s--", label="uniform")
        b.set_xlabel("caudal damping [Nms/rad]")
        b.set_ylabel("haptic memory")
        log_ticks(b, "x")
        b.legend()
    if "three_region" in f:
        a = axes.pop(0)
        by = f["three_region"]
        conds = ["F0", "F1", "F", "F2"]
        for k, region in enumerate(by):
            a.bar(
                np.arange(4) + 0.25 * k,
                [by[region].get(cc, np.nan) for cc in conds],
                0.25,
                label=f"{region} fixed",
            )
        a.set_xticks(np.arange(4) + 0.25, conds)
        a.set_ylabel("best LP x HM")
        a.legend(fontsize=7)
    fig.tight_layout()
    return fig


def fig_7(c: Claim) -> Any:
    f = c.figure
    if not f:
        return None
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = np.arange(len(f["joints"]))
    for k, v in f["per_joint_lp"].items():
        if v:
            a.plot(x, v, "o-", label=k, ms=3)
    a.set_xticks(x, f["joints"], rotation=90)
    a.set_ylabel("per-joint learning performance")
    a.legend(fontsize=7)
    names = list(f["lp"])
    b.bar(np.arange(len(names)) - 0.2, [f["lp"][k] for k in names], 0.4, label="LP")
    b.bar(np.arange(len(names)) + 0.2, [f["hm"][k] for k in names], 0.4, label="HM")
    b.set_xticks(range(len(names)), names, rotation=20)
    b.legend()
    fig.tight_layout()
    return fig


def fig_8(c: Claim) -> Any:
    f = c.figure
    if not f:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    for name, d in f.items():
        ax.semilogx(d["windows"], d["accuracy"], "o-", label=name)
    ax.set_xlabel("window Delta t' [samples]")
    ax.set_ylabel("real-time accuracy")
    ax.set_ylim(0, 1.05)
    log_ticks(ax, "x")
    ax.legend()
    return fig


FIGURES: dict[int, Callable[[Claim], Any]] = {
    1: fig_1,
    2: fig_2,
    3: fig_3,
    4: fig_4,
    5: fig_5,
    6: fig_6,
    7: fig_7,
    8: fig_8,
}


def draw(claim: Claim) -> Any:
    """The claim's figure, or None when it was not evaluated."""
    if claim.verdict == "not evaluated":
        return None
    return FIGURES[claim.number](claim)
