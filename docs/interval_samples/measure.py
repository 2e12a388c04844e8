"""The readout's samples per interval (fidelity field ``interval_samples``) on the five paper
bodies: LP, HM and their standard errors, and the readout's seconds, for each setting on the
same recording of each body (one simulation per body; the readout is all that differs).

    PYTHONPATH=. python docs/interval_samples/measure.py quick > docs/interval_samples/quick.json

Arguments: the fidelity preset (default ``quick``), then any settings to compare as
``interval_samples[:C]`` (default: ``last all last:1.0``; ``last:1.0`` is today's readout with a
ten times weaker L2 penalty, the control for what ``all`` does to the penalty). Each setting is
the same as ``codesign evaluate SPEC --fidelity F --set interval_samples=V [--set C=...]`` on a
spec with the body's S and D; the readout's seconds are those of ``accuracy_curve`` alone, best
of two runs, and of the whole ``evaluate_recording`` (``seconds_readout``: readout, ESP and
silhouettes).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

from codesign.design.changes import with_changes
from codesign.design.spec import load_morphology
from codesign.readout import accuracy as readout
from codesign.score.evaluate import evaluate_recording
from codesign.score.fidelity import apply_fidelity, resolve_fidelity
from codesign.sim.model import build
from codesign.sim.simulate import acquire

BODIES = {  # studies/paper/bodies.toml: S [Nm/rad], D [Nms/rad]
    "low": (0.1, 0.02),
    "flex": (0.3024, 0.0504),
    "proper": (0.6325, 0.0935),
    "rigid": (2.7666, 0.3209),
    "high": (17.5, 1.5),
}
KEYS = ("learning_performance", "haptic_memory", "objective", "information_objective")


def _setting(text: str) -> dict[str, Any]:
    word, _, c = text.partition(":")
    value: int | str = int(word) if word.isdigit() else word
    return {"interval_samples": value, **({"C": float(c)} if c else {})}


def main(argv: list[str]) -> dict[str, Any]:
    preset = argv[0] if argv else "quick"
    settings = [_setting(a) for a in (argv[1:] or ["last", "all", "last:1.0"])]
    base = load_morphology("morphologies/uniform.toml")
    rows: list[dict[str, Any]] = []
    for name, (s, d) in BODIES.items():
        joints = {"layout": "uniform", "stiffness_Nm_per_rad": s, "damping_Nms_per_rad": d}
        first = resolve_fidelity(preset, settings[0])
        morph = apply_fidelity(with_changes(base, {"joints": joints}, f"<{name}>"), first)
        built = build(morph)
        rec = acquire(morph, built=built)
        for over in settings:
            fid = resolve_fidelity(preset, over)
            seconds = []
            for _ in range(2):
                t = time.perf_counter()
                readout.accuracy_curve(rec.data, fid.readout)
                seconds.append(time.perf_counter() - t)
            ev = evaluate_recording(rec, fid, built=built)
            nodes = readout.sample_indices(rec.data.shape[3], fid.delta_t, fid.interval_samples).size
            rows.append(
                {
                    "body": name,
                    "S_Nm_per_rad": s,
                    "D_Nms_per_rad": d,
                    "interval_samples": fid.interval_samples,
                    "C": fid.C,
                    "features_last_interval": nodes * rec.data.shape[4],
                    "train_rows": rec.data.shape[0] * fid.n_train * rec.data.shape[2],
                    **{k: getattr(ev, k) for k in KEYS},
                    **{f"{k}_se": getattr(ev, f"{k}_se") for k in KEYS},
                    "seconds_accuracy_curve": min(seconds),
                    "seconds_readout": ev.seconds_readout,
                    "seconds_simulation": rec.seconds,
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr)
    return {"fidelity": preset, "noise_enabled": base.noise.enabled, "rows": rows}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=1))
