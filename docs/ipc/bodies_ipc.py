"""The IPC of the five paper bodies at the rapid input (A = 90 deg, T = 1 s), noise seeds 0-2,
beside the LP and HM their trials of ``paper_bodies`` recorded (realistic setting, reduced
fidelity). Run from the repository root after ``codesign sweep studies/paper/bodies.toml``:

    python docs/ipc/bodies_ipc.py docs/ipc/bodies_ipc.json
    python docs/ipc/bodies_ipc.py --plate 4 docs/ipc/bodies_ipc_plate4.json   # the plate of class 4 in place

Each body is the uniform spec with its S [Nm/rad] and D [Nms/rad] and ``noise.seed`` set; its IPC
is ``codesign.score.capacity.measure_ipc`` at the default settings with the same seed (the
``ipc`` analysis of a study does the same)."""

from __future__ import annotations

import argparse
import json
import sys
import time

import optuna

from codesign.design.changes import with_changes
from codesign.design.spec import load_morphology
from codesign.score.capacity import IPCSettings, ipc_summary, measure_ipc
from codesign.store.record import TrialRecord

#: The presets of studies/paper/bodies.toml: (S [Nm/rad], D [Nms/rad]).
BODIES = {
    "low": (0.1, 0.02),
    "flex": (0.3024, 0.0504),
    "proper": (0.6325, 0.0935),
    "rigid": (2.7666, 0.3209),
    "high": (17.5, 1.5),
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="JSON file to write")
    parser.add_argument(
        "--plate", type=int, default=None, help="plate class in place (default: out of reach)"
    )
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds 0 ... N-1 (default 3)")
    args = parser.parse_args()
    base = load_morphology("morphologies/uniform.toml")
    stored = optuna.load_study(study_name="paper_bodies", storage="sqlite:///runs/paper_bodies/study.db")
    out = {}
    for name, (s, d) in BODIES.items():
        trial = next(t for t in stored.trials if t.params == {"body": name, "input": "rapid"})
        r = TrialRecord.from_trial(trial)
        row = {"S_Nm_per_rad": s, "D_Nms_per_rad": d, "lp": r.learning_performance, "hm": r.haptic_memory,
               "lp_x_hm": r.objective, "info_lp_x_hm": r.information_objective, "ipc": []}  # fmt: skip
        for seed in range(args.seeds):
            changes = {"joints.stiffness_Nm_per_rad": s, "joints.damping_Nms_per_rad": d, "noise.seed": seed}
            morph = with_changes(base, changes)
            t0 = time.perf_counter()
            groups = ipc_summary(measure_ipc(morph, IPCSettings(seed=seed, plate_class=args.plate)))["groups"]
            assert isinstance(groups, dict)
            kept = {
                k: {"total": v["total"], "by_degree": v["by_degree"], "rank": v["rank"]}
                for k, v in groups.items()
            }
            row["ipc"].append({"seed": seed, "seconds": time.perf_counter() - t0, **kept})
            print(name, seed, round(groups["all"]["total"], 3), file=sys.stderr, flush=True)
        out[name] = row
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
