"""Statistics of the stored noise grids that the README quotes and `codesign discrimination`
does not give: the peak vertical beak force against the MMS101's 40 N rating, the recorded
standard error of LP x HM, and the seconds per design.

    python docs/noise_grid/grid_stats.py noise_grid noise_grid_seed1 > docs/noise_grid/grid_stats.json
"""

from __future__ import annotations

import json
import sys

import numpy as np
from optuna.trial import TrialState

from codesign.app.report.investigation import FORCE_RATING_N
from codesign.search.analysis import load_results
from codesign.store.record import OBJECTIVE_SE, PEAK_FORCE


def stats(name: str) -> dict[str, float | int]:
    ostudy, _ = load_results(name)
    trials = ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    peak = np.array([t.user_attrs[PEAK_FORCE] for t in trials if t.user_attrs.get(PEAK_FORCE) is not None])
    se = np.array([t.user_attrs[OBJECTIVE_SE] for t in trials if t.user_attrs.get(OBJECTIVE_SE) is not None])
    seconds = np.array([t.user_attrs["seconds_trial"] for t in trials if "seconds_trial" in t.user_attrs])
    wall = max(t.datetime_complete for t in trials) - min(t.datetime_start for t in trials)
    return {
        "designs": len(trials),
        "peak_force_over_40N": int((peak > FORCE_RATING_N).sum()),
        "peak_force_share_over_40N": float((peak > FORCE_RATING_N).mean()),
        "peak_force_median_N": float(np.median(peak)),
        "peak_force_max_N": float(peak.max()),
        "objective_se_median": float(np.median(se)),
        "objective_se_p90": float(np.percentile(se, 90)),
        "objective_se_share_over_0.05": float((se > 0.05).mean()),
        "seconds_trial_mean": float(seconds.mean()),
        "wall_time_min": wall.total_seconds() / 60,
    }


if __name__ == "__main__":
    print(json.dumps({name: stats(name) for name in sys.argv[1:]}, indent=2))
