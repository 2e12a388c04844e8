"""Where a design is scored: LP, HM, their companions, ESP and separability, and the evaluator.

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.score.capacity import (
    CapacityFigure,
    IPCSettings,
    capacity_figure_data,
    check_ipc_settings,
    hold_samples_of,
    ipc_settings,
    ipc_settings_from_table,
    ipc_summary,
    measure_ipc,
)
from codesign.score.evaluate import (
    ANALYSES,
    SCORE_KEYS,
    Evaluation,
    evaluate_recording,
    evaluation_key,
)
from codesign.score.fidelity import (
    ADAPTIVE_WASHOUT_TOLERANCE,
    FIDELITIES,
    Fidelity,
    apply_fidelity,
    check_jobs,
    max_jobs,
    max_rungs,
    resolve_fidelity,
    rung_fidelities,
)
from codesign.score.metrics import (
    score_curve,
    spearman,
)
from codesign.score.registry import (
    OBJECTIVES,
    SCORES,
    is_score_key,
    objective_analyses,
    objective_keys,
    score,
    stored_keys,
)

__all__ = [
    "ADAPTIVE_WASHOUT_TOLERANCE",
    "ANALYSES",
    "CapacityFigure",
    "Evaluation",
    "FIDELITIES",
    "Fidelity",
    "IPCSettings",
    "OBJECTIVES",
    "SCORES",
    "SCORE_KEYS",
    "apply_fidelity",
    "capacity_figure_data",
    "check_ipc_settings",
    "evaluate",
    "evaluate_recording",
    "evaluation_key",
    "hold_samples_of",
    "ipc_settings",
    "ipc_settings_from_table",
    "ipc_summary",
    "is_score_key",
    "max_jobs",
    "max_rungs",
    "measure_ipc",
    "objective_analyses",
    "objective_keys",
    "resolve_fidelity",
    "check_jobs",
    "rung_fidelities",
    "score",
    "score_curve",
    "spearman",
    "stored_keys",
]
