"""Co-design searches: study files, Optuna samplers and pycma's CMA-ES on one storage.

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.search.analysis import (
    DISCRIMINATION_VALUES,
    SCORE_LABELS,
    VALUES,
    HeatmapData,
    HistoryData,
    ImportanceData,
    ParetoData,
    check_stale,
    complete_trials,
    discrimination_data,
    discrimination_summary,
    heatmap_data,
    history_data,
    importance_data,
    load_results,
    parameter_names,
    pareto_data,
)
from codesign.search.grid import (
    grid_study,
    sweep,
)
from codesign.search.optimize import (
    TrialProgress,
    best_summary,
    make_sampler,
    open_study,
    optimize,
    run_worker,
    search_space,
    suggest,
    summary_scores,
)
from codesign.search.relation import (
    TASK_SCORES,
    CapacityScatter,
    capacity_relation,
    capacity_scatter,
    trial_capacities,
)
from codesign.search.study import (
    OBJECTIVE_KEYS,
    OBJECTIVE_TERMS,
    PRUNERS,
    SAMPLERS,
    SCORE_NAMES,
    Parameter,
    Study,
    load_study,
)

__all__ = [
    "CapacityScatter",
    "HeatmapData",
    "HistoryData",
    "ImportanceData",
    "OBJECTIVE_KEYS",
    "OBJECTIVE_TERMS",
    "PRUNERS",
    "Parameter",
    "ParetoData",
    "SAMPLERS",
    "SCORE_LABELS",
    "SCORE_NAMES",
    "Study",
    "TASK_SCORES",
    "TrialProgress",
    "VALUES",
    "best_summary",
    "capacity_relation",
    "capacity_scatter",
    "check_stale",
    "complete_trials",
    "discrimination_data",
    "DISCRIMINATION_VALUES",
    "discrimination_summary",
    "grid_study",
    "heatmap_data",
    "history_data",
    "importance_data",
    "load_results",
    "load_study",
    "make_sampler",
    "open_study",
    "optimize",
    "parameter_names",
    "pareto_data",
    "run_worker",
    "search_space",
    "suggest",
    "summary_scores",
    "sweep",
    "trial_capacities",
]
