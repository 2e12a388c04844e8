"""Co-design searches: study files, Optuna samplers and pycma's CMA-ES on one storage."""

from codesign.search.optimize import best_summary, open_study, optimize, run_worker
from codesign.search.study import Parameter, Study, load_study

__all__ = ["Parameter", "Study", "load_study", "optimize", "run_worker", "open_study", "best_summary"]
