"""Write the provenance of the published reproduction (Markdown on stdout): the commit, the
commands, and per study its trials and wall time as recorded in its storage. A trial that was
interrupted (FAIL without a recorded reason: its worker was stopped or its machine shut down, and
the resumed sweep ran its grid point again) is counted apart and its time left out of the
compute, since its span runs to when the resume marked it, not to the end of any work.

Usage: python docs/reproduction/provenance.py STUDY.toml ...
"""

from __future__ import annotations

import datetime
import platform
import subprocess
import sys

from optuna.trial import TrialState

from codesign.search.analysis import load_results
from codesign.store import fail_reason


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True
        )
        return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


def main(paths: list[str]) -> None:
    rows = []
    total_compute = 0.0
    for path in paths:
        ostudy, study = load_results(path, None)
        ended = [t for t in ostudy.get_trials(deepcopy=False) if t.datetime_complete and t.datetime_start]
        interrupted = [t for t in ended if t.state == TrialState.FAIL and fail_reason(t) is None]
        trials = [t for t in ended if t not in interrupted]
        done = [t for t in trials if t.state == TrialState.COMPLETE]
        compute = sum((t.datetime_complete - t.datetime_start).total_seconds() for t in trials)
        span = (
            max(t.datetime_complete for t in trials) - min(t.datetime_start for t in trials)
        ).total_seconds()
        last = max(t.datetime_complete for t in trials)
        total_compute += compute
        fidelity = done[0].user_attrs.get("fidelity", {}).get("name", "?") if done else "?"
        again = f" ({len(interrupted)} interrupted, run again)" if interrupted else ""
        cells = [
            f"`{path}`",
            f"{len(done)} of {len(trials)}{again}",
            fidelity,
            f"{span / 60:.1f}",
            f"{compute / 60:.1f}",
        ]
        rows.append("| " + " | ".join([*cells, f"{last:%Y-%m-%d %H:%M}"]) + " |")
    now = datetime.datetime.now(datetime.UTC)
    print("# Provenance of the published reproduction\n")
    print(f"- report regenerated: {now:%Y-%m-%d %H:%M} UTC, at commit `{_commit()}`")
    print(f"- machine: {platform.machine()}, Python {platform.python_version()}")
    print("- command: `docs/reproduction/reproduce.sh` (the sweeps below, then `codesign report` on them)")
    print(f"- compute, summed over trials: {total_compute / 60:.1f} min\n")
    print("Wall time per study as recorded by its trials (first start to last end, so a study")
    print("resumed in a later sitting spans the pause; trials that ran while other jobs shared the")
    print("cores take longer). Complete trials of the trials that ended (a recorded failure counts;")
    print("an interrupted trial, run again on the resume, is named apart and not in the compute):\n")
    print("| study | complete trials | fidelity | wall time [min] | trial time summed [min] | last trial |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
