"""Fidelity presets: how much to simulate and how to read it out, and the design at a preset.

:data:`FIDELITIES` holds the presets (``quick``, ``reduced``, ``paper``); :func:`resolve_fidelity`
applies overrides (``--set KEY=VALUE``) with the checks, :func:`apply_fidelity` gives a design the
preset's plate classes, sensors and acquisition (through :func:`codesign.design.changes.with_changes`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from codesign.design.changes import with_changes
from codesign.design.spec import WASHOUT_PERIODS, Morphology
from codesign.exceptions import SpecError

__all__ = ["Fidelity", "FIDELITIES", "apply_fidelity", "resolve_fidelity"]


@dataclass(frozen=True)
class Fidelity:
    """How much to simulate and how to read it out.

    ``class_set`` picks the plate classes (see :data:`codesign.design.spec.CLASS_SETS`), the
    acquisition fields override the design's, ``delta_t`` [samples] is the interval of time
    multiplexing, ``n_train`` initial states train (the rest are held out) over
    ``n_combinations`` seeded combinations; ``joint_noise_rad`` / ``force_noise_N`` is the
    Gaussian noise added for the silhouette coefficient."""

    name: str
    class_set: str
    sampling_rate_Hz: float
    bits: int
    n_initial_states: int
    n_periods: int
    n_washout: int
    delta_t: int
    n_train: int
    n_combinations: int
    seed: int = 0
    joint_noise_rad: float = 1e-3
    force_noise_N: float = 0.05
    n_jobs: int = -1
    #: Inverse L2 strength of the softmax readout (scikit-learn's C). 0.1 by a fixed rule: the
    #: sweep ``codesign bench --readout-strength`` (noise on, reduced fidelity, four bodies from
    #: flex to high viscoelasticity, C = 0.001 ... 3) puts the mean information objective's
    #: maximum at C = 0.1 (0.197; 0.182 at 0.03, 0.180 at 0.3, 0.138 at 1) while mean LP x HM is
    #: flat from 0.03 to 1 (0.298 ... 0.305; 0.304 at 0.1). Overconfident models (large C) lose
    #: held-out information under noise long before they lose accuracy.
    C: float = 0.1
    #: Independent noise draws per design (noise.seed, seed + 1, ...); scores are their mean
    #: and their standard errors include the spread between draws.
    n_noise_draws: int = 1


#: For tests and the quickstart: 3 plate classes (the robot's set), 3 kept periods.
_QUICK = Fidelity(
    name="quick",
    class_set="three",
    sampling_rate_Hz=700.0,
    bits=12,
    n_initial_states=4,
    n_periods=WASHOUT_PERIODS + 3,
    n_washout=WASHOUT_PERIODS,
    delta_t=10,
    n_train=3,
    n_combinations=4,
)

FIDELITIES: dict[str, Fidelity] = {
    "quick": _QUICK,
    # The paper's nine classes at the quick acquisition: what the paper reproduction runs on 2
    # cores (about 8 s a design); three classes saturate LP and HM at 1.0 for most bodies.
    "reduced": dataclasses.replace(_QUICK, name="reduced", class_set="nine"),
    # The paper's simulation setup: 9 classes, f_s 700 Hz, Delta t 10, 12 bits. N, P and the
    # washout are not given in the paper; 10 initial states (8 train, 2 held out), 8 kept periods.
    "paper": dataclasses.replace(
        _QUICK,
        name="paper",
        class_set="nine",
        n_initial_states=10,
        n_periods=WASHOUT_PERIODS + 8,
        n_train=8,
        n_combinations=5,
    ),
}


def resolve_fidelity(fidelity: str | Fidelity, overrides: Mapping[str, Any] | None = None) -> Fidelity:
    """A preset by name (or a Fidelity) with ``overrides`` applied and validated.

    Raises:
      SpecError: unknown preset, unknown field or a value of the wrong type.
    """
    if isinstance(fidelity, str):
        if fidelity not in FIDELITIES:
            raise SpecError("--fidelity", "fidelity", fidelity, f"expected one of: {', '.join(FIDELITIES)}")
        fidelity = FIDELITIES[fidelity]
    if not overrides:
        return fidelity
    fields = {f.name: f for f in dataclasses.fields(Fidelity)}
    clean: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in fields or key == "name":
            allowed = ", ".join(k for k in fields if k != "name")
            raise SpecError("fidelity", key, value, f"unknown field; allowed: {allowed}")
        kind = type(getattr(fidelity, key))
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not kind:
            raise SpecError("fidelity", key, value, f"expected {kind.__name__}")
        clean[key] = value
    out = dataclasses.replace(fidelity, **clean)
    if not 1 <= out.n_train < out.n_initial_states:
        raise SpecError(
            "fidelity",
            "n_train",
            out.n_train,
            f"expected 1 <= n_train < n_initial_states = {out.n_initial_states}",
        )
    if out.delta_t < 1 or out.n_combinations < 1:
        raise SpecError("fidelity", "delta_t", out.delta_t, "expected delta_t >= 1 and n_combinations >= 1")
    if not (math.isfinite(out.C) and out.C > 0):
        raise SpecError("fidelity", "C", out.C, "expected a finite number > 0")
    if not 1 <= out.n_noise_draws <= 64:
        raise SpecError("fidelity", "n_noise_draws", out.n_noise_draws, "expected an integer in [1, 64]")
    return out


def apply_fidelity(morph: Morphology, fid: Fidelity) -> Morphology:
    """The design with the fidelity's plate classes, sensors and acquisition."""
    return with_changes(
        morph,
        {
            "environment.class_set": fid.class_set,
            "sensors.sampling_rate_Hz": fid.sampling_rate_Hz,
            "sensors.bits": fid.bits,
            "acquisition.n_initial_states": fid.n_initial_states,
            "acquisition.n_periods": fid.n_periods,
            "acquisition.n_washout": fid.n_washout,
        },
    )
