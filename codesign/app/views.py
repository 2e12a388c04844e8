"""What the commands print for a terminal (without ``--json``): a result as text.

The results come from the packages below (an evaluation's JSON, a study's summary, an
identification); these functions only lay them out, through :mod:`codesign.app.tables`.
"""

from __future__ import annotations

from typing import Any

from codesign.app.tables import cell, fields, table
from codesign.robot.identify import ACF_LAGS
from codesign.score.evaluate import SCORE_KEYS
from codesign.search.optimize import summary_scores
from codesign.search.study import OBJECTIVE_TERMS, SCORE_NAMES

__all__ = ["evaluation_fields", "identification_table", "ipc_text", "study_summary"]


def study_summary(summary: dict[str, Any]) -> str:
    """The summary of ``optimize`` and ``sweep`` for a terminal: the counts, then the best trial
    (its parameters, the study's objective first, the other scores, each with its standard error)
    or the Pareto set as a table (its objective's terms first). Every score goes by the name the
    JSON gives it (:func:`codesign.search.optimize.best_summary`)."""
    head: dict[str, object] = {
        "study": summary["study"],
        "objective": f"{summary['objective']} (maximized)",
        "trials": {k: v for k, v in summary["trials"].items() if v} or "none",
    }
    head.update({k: v for k, v in summary.items() if k not in (*head, "best", "pareto")})  # grid_size, ...
    for key in ("stale_trials", "stale_trials_without_key"):  # shown only where there are any
        if not head.get(key):
            head.pop(key, None)
    lines = [fields(head)]
    # Each score by its name in the summary: the objective's terms first, then the others.
    by_key = {key: name for name, key in summary_scores(summary["objective"]).items()}
    terms = [by_key[SCORE_NAMES[term]] for term in OBJECTIVE_TERMS[summary["objective"]]]
    others = [name for name in by_key.values() if name not in terms]
    if "pareto" in summary:
        rows = summary["pareto"]
        params = list(rows[0]["params"]) if rows else []
        lines += ["", f"Pareto set ({len(rows)} trials; maximized: {', '.join(terms)})"]
        lines.append(
            table(
                ["trial", *params, *terms, *others, "esp_index"],
                [[r["number"], *(r["params"].get(p) for p in params),
                  *(r.get(k) for k in (*terms, *others)), r.get("esp_index")] for r in rows],
            )
        )  # fmt: skip
    elif summary.get("best") is None:
        lines += ["", "best: none (no complete feasible trial yet)"]
    else:
        best = summary["best"]
        lines += ["", f"best: trial {best['number']}"]
        rows_ = [[name, value, None] for name, value in best["params"].items()]
        rows_ += [[f"{name} (objective)", best.get(name), best.get(f"{name}_se")] for name in terms]
        rows_ += [[name, best.get(name), best.get(f"{name}_se")] for name in others]
        rows_ += [[key, best.get(key), None] for key in ("esp_index", "silhouette_max") if key in best]
        lines.append(table(["", "value", "+- SE"], [[n, cell(v), cell(se)] for n, v, se in rows_]))
    return "\n".join(lines)


def evaluation_fields(result: dict[str, Any]) -> str:
    """An evaluation's JSON (``Evaluation.to_json``) for a terminal: one line per value, each
    score with its standard error, without the curves and the fidelity."""
    shown: dict[str, object] = {}
    for key, value in result.items():
        if key in ("accuracy_curve", "fidelity") or key.endswith("_se") and key in SCORE_KEYS:
            continue
        se = result.get(f"{key}_se") if key in SCORE_KEYS else None
        shown[key] = f"{cell(value)} +- {cell(se)}" if isinstance(se, float) else value
    return fields(shown)


def identification_table(ident: Any) -> str:
    """The estimates of ``logs identify`` as a table, with the fit's summary lines."""
    rows = [[e.field, e.value, e.se, e.unit, e.resolution, e.design] for e in ident.estimates]
    lines = [
        table(["field", "estimate", "+- SE", "unit", "resolution", "design"], rows),
        f"chi^2 {ident.chi2:.6g} over {ident.n_residuals} residuals (reduced {ident.reduced_chi2:.4g}; start "
        f"{ident.chi2_start:.6g}); {len(ident.parameters)} parameters and "
        f"{ident.start_offset_rad.size} start angles; Jacobian condition {ident.condition:.3g}; "
        f"{ident.n_evaluations} evaluations; "
        f"{ident.message}; residual autocorrelation at lags {', '.join(map(str, ACF_LAGS))}: "
        + ", ".join(f"{a:.2f}" for a in ident.residual_autocorrelation)
        + " (about 0 where the SE hold)",
    ]
    if ident.not_determined:
        lines.append("not determined (the design's value kept): " + ", ".join(ident.not_determined))
    return "\n".join(lines)


def ipc_text(summary: dict[str, Any], result: Any) -> str:
    """``codesign ipc`` for a terminal: per channel group the total capacity, the capacity by
    degree, the rank and the channels (:func:`codesign.score.capacity.ipc_summary`), then the
    times [s] and the figure's path. ``result`` is the :class:`codesign.score.capacity.IPCResult`."""
    s = result.settings
    header = ["group", "total", *[f"degree {d}" for d in range(1, s.max_degree + 1)], "rank", "channels"]
    rows = [
        [name, cell(g["total"]), *[cell(v) for v in g["by_degree"]], g["rank"], g["n_feature"]]
        for name, g in summary["groups"].items()
    ]
    lines = [
        f"{result.design}: IPC (degree 1 = linear memory capacity), {s.n_run} x {s.n_input} inputs",
        table(header, rows),
        f"time: {summary['seconds']:.1f} s (simulation {result.seconds_simulation:.1f} s, "
        f"capacities {result.seconds_capacity:.1f} s)",
    ]
    lines += [f"figure: {p}" for p in summary.get("plots", [])]
    return "\n".join(lines)
