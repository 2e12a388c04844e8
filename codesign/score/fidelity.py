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
from codesign.design.spec import (
    CLASS_SETS,
    MAX_INITIAL_STATES,
    MAX_PERIODS,
    MAX_SAMPLING_RATE_HZ,
    MAX_WASHOUT_TOLERANCE,
    WASHOUT_PERIODS,
    Morphology,
    read_integer,
    read_number,
)
from codesign.exceptions import SpecError
from codesign.readout import ReadoutSettings
from codesign.sim.cpus import usable_cpus

__all__ = [
    "Fidelity",
    "FIDELITIES",
    "ADAPTIVE_WASHOUT_TOLERANCE",
    "apply_fidelity",
    "check_jobs",
    "max_jobs",
    "resolve_fidelity",
    "rung_fidelities",
    "max_rungs",
]

#: The adaptive washout's tolerance that ``codesign bench designs-per-hour`` tries where a
#: preset has none (every preset keeps the fixed washout, ``washout_tolerance = 0``): the strobe of
#: every trajectory moves by at most 10 % of its swing in a period. With the robot's noise a stiff
#: body's strobe settles at 2 ... 5 % (the motor's jitter) after 2 ... 3 periods; a flexible one
#: never gets below 15 % within 10 periods (pecking keeps it irregular) and keeps the full washout.
#: Not a preset default: at ``reduced`` the stiff bodies' scores then move by more than the
#: evaluator's standard error (README, "Throughput").
ADAPTIVE_WASHOUT_TOLERANCE = 0.1


@dataclass(frozen=True)
class Fidelity:
    """How much to simulate and how to read it out.

    ``class_set`` picks the plate classes (see :data:`codesign.design.spec.CLASS_SETS`), the
    acquisition fields override the design's; ``delta_t`` [samples], ``n_train``,
    ``n_combinations``, ``seed``, ``n_jobs``, ``C`` and ``interval_samples`` are the preset's
    readout settings, passed whole as :attr:`readout` (their meaning and ranges:
    :class:`codesign.readout.ReadoutSettings`; ``seed`` also seeds the silhouette's noise);
    ``joint_noise_rad`` / ``force_noise_N`` is the Gaussian noise added for the silhouette
    coefficient. They are fields of their own, not a nested ``ReadoutSettings``, because they are
    the names a study's ``fidelity_overrides`` and ``--set`` give, the ``fidelity`` of an
    evaluation's JSON and part of its stored evaluation key."""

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
    #: sweep ``codesign bench readout-strength`` (noise on, reduced fidelity, four bodies from
    #: flex to high viscoelasticity, C = 0.001 ... 3) puts the mean information objective's
    #: maximum at C = 0.1 (0.197; 0.182 at 0.03, 0.180 at 0.3, 0.138 at 1) while mean LP x HM is
    #: flat from 0.03 to 1 (0.298 ... 0.305; 0.304 at 0.1). Overconfident models (large C) lose
    #: held-out information under noise long before they lose accuracy.
    C: float = 0.1
    #: Independent noise draws per design (noise.seed, seed + 1, ...); scores are their mean
    #: and their standard errors include the spread between draws.
    n_noise_draws: int = 1
    #: 0: a fixed washout of ``n_washout`` periods. > 0: adaptive (``acquisition.washout_tolerance``):
    #: at most ``n_washout`` periods, ended once the stroboscopic joint angles and speeds change
    #: by at most this share of their scale in a period, on every trajectory
    #: (:func:`codesign.sim.simulate.washout_converged`).
    washout_tolerance: float = 0.0
    #: The samples of each interval of ``delta_t`` the readout keeps (time multiplexing, eq.
    #: ``from_zero_to_it``; the real-time windows of eq. ``realtime_estimation`` alike):
    #: ``"last"`` its boundary sample, ``"all"`` every sample, or an integer in ``[1, delta_t]``
    #: evenly spaced (:func:`codesign.readout.accuracy.samples_per_interval`).
    #: The evaluation's choice is every sample, by the paper's text: the data of each interval
    #: are "accumulated" (x([0, i Delta t]), eq. ``from_zero_to_it``), and for real-time inference
    #: "the T f_s = 750 points of the data are stored", not T f_s / Delta t. The readout's own
    #: default (``DEFAULT_INTERVAL_SAMPLES``, ``"last"``) is what the project evaluated with until
    #: issue 24; docs/interval_samples/README.md measures both.
    interval_samples: int | str = "all"

    @property
    def readout(self) -> ReadoutSettings:
        """The readout settings of every readout call of an evaluation: the fields of
        :class:`codesign.readout.ReadoutSettings` this fidelity has (:data:`READOUT_FIELDS`), the
        readout's defaults for the others (``tol``, ``max_iter``, ``max_nodes``).

        Raises:
          SpecError: ``readout: FIELD = VALUE: ...`` for a field out of range
            (:func:`check_fidelity` names the fidelity instead)."""
        return ReadoutSettings(**{name: getattr(self, name) for name in READOUT_FIELDS})


#: The fields of a :class:`Fidelity` that are readout settings (:attr:`Fidelity.readout`).
READOUT_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(ReadoutSettings)
    if f.name in {g.name for g in dataclasses.fields(Fidelity)}
)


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


def max_jobs() -> int:
    """The most parallel jobs (processes) worth running here: the CPUs this process may use.
    More only add memory (each job holds its own acquisition and readout), not speed; the
    count the rollout threads default to (:func:`codesign.sim.cpus.usable_cpus`)."""
    return usable_cpus()


def check_jobs(n_jobs: int, where: str = "--n-jobs") -> None:
    """Refuse more parallel jobs (``optimize --n-jobs``) than :func:`max_jobs`: each is a process
    with its own acquisition and readout, so more add memory, not speed.

    Raises:
      SpecError: ``n_jobs`` above the CPUs of this machine, named ``where``.
    """
    cores = max_jobs()
    if n_jobs > cores:
        raise SpecError(where, "n_jobs", n_jobs, f"expected at most {cores}, the CPUs of this machine")


def resolve_fidelity(fidelity: str | Fidelity, overrides: Mapping[str, Any] | None = None) -> Fidelity:
    """A preset by name (or a Fidelity) with ``overrides`` applied and validated: every field
    finite and in its range (:func:`check_fidelity`), before anything is simulated.

    Raises:
      SpecError: unknown preset, unknown field, a value of the wrong type or out of range.
    """
    if isinstance(fidelity, str):
        if fidelity not in FIDELITIES:
            raise SpecError("--fidelity", "fidelity", fidelity, f"expected one of: {', '.join(FIDELITIES)}")
        fidelity = FIDELITIES[fidelity]
    if not overrides:
        check_fidelity(fidelity)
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
        if type(value) is not kind and key != "interval_samples":  # a word or a count: check_fidelity's
            raise SpecError("fidelity", key, value, f"expected {kind.__name__}")
        clean[key] = value
    out = dataclasses.replace(fidelity, **clean)
    check_fidelity(out)
    return out


def check_fidelity(fid: Fidelity) -> None:
    """Every field of ``fid`` finite and in its documented range (``delta_t`` against a
    period's samples is :func:`apply_fidelity`'s, which knows the period).

    Raises:
      SpecError: ``fidelity: FIELD = VALUE: what is allowed``, for the first field out of range.
    """
    src = "fidelity"
    if fid.class_set not in CLASS_SETS:
        raise SpecError(src, "class_set", fid.class_set, f"expected one of: {', '.join(CLASS_SETS)}")
    rate = read_number(src, "sampling_rate_Hz", fid.sampling_rate_Hz, positive=True)
    if rate > MAX_SAMPLING_RATE_HZ:
        raise SpecError(
            src, "sampling_rate_Hz", rate, f"expected a number > 0 and <= {MAX_SAMPLING_RATE_HZ:g} [Hz]"
        )
    read_integer(src, "bits", fid.bits, low=1, high=32)
    read_integer(src, "n_initial_states", fid.n_initial_states, low=1, high=MAX_INITIAL_STATES)
    read_integer(src, "n_periods", fid.n_periods, low=1, high=MAX_PERIODS)
    read_integer(src, "n_washout", fid.n_washout, low=0)
    if fid.n_washout >= fid.n_periods:
        raise SpecError(
            src,
            "n_washout",
            fid.n_washout,
            f"expected fewer washout periods than n_periods = {fid.n_periods}",
        )
    if not 1 <= fid.n_train < fid.n_initial_states:
        raise SpecError(
            src,
            "n_train",
            fid.n_train,
            f"expected 1 <= n_train < n_initial_states = {fid.n_initial_states}",
        )
    read_number(src, "joint_noise_rad", fid.joint_noise_rad, nonnegative=True)
    read_number(src, "force_noise_N", fid.force_noise_N, nonnegative=True)
    cores = max_jobs()
    if (
        isinstance(fid.n_jobs, bool)
        or not isinstance(fid.n_jobs, int)
        or not (fid.n_jobs == -1 or 1 <= fid.n_jobs <= cores)
    ):
        raise SpecError(
            src, "n_jobs", fid.n_jobs, f"expected -1 (every CPU) or 1 ... {cores}, the CPUs of this machine"
        )
    try:  # delta_t, n_combinations, seed, C, interval_samples: the readout's own rules
        _ = fid.readout
    except SpecError as error:
        raise SpecError(src, error.field, error.value, error.allowed) from None
    if not 1 <= fid.n_noise_draws <= 64:
        raise SpecError(src, "n_noise_draws", fid.n_noise_draws, "expected an integer in [1, 64]")
    read_number(src, "washout_tolerance", fid.washout_tolerance, low=0.0, high=MAX_WASHOUT_TOLERANCE)


def apply_fidelity(morph: Morphology, fid: Fidelity) -> Morphology:
    """The design with the fidelity's plate classes, sensors and acquisition.

    Raises:
      SpecError: ``delta_t`` longer than the design's period (``fidelity: delta_t = ...``), or a
        change the design refuses.
    """
    out = with_changes(
        morph,
        {
            "environment.class_set": fid.class_set,
            "sensors.sampling_rate_Hz": fid.sampling_rate_Hz,
            "sensors.bits": fid.bits,
            "acquisition.n_initial_states": fid.n_initial_states,
            "acquisition.n_periods": fid.n_periods,
            "acquisition.n_washout": fid.n_washout,
            "acquisition.washout_tolerance": fid.washout_tolerance,
        },
    )
    spp = out.samples_per_period
    if fid.delta_t > spp:
        raise SpecError(
            "fidelity",
            "delta_t",
            fid.delta_t,
            f"expected at most the {spp} samples of one period "
            f"({out.input.period_s:g} s at {out.sensors.sampling_rate_Hz:g} Hz)",
        )
    return out


def _rung(fid: Fidelity, share: float, k: int) -> Fidelity:
    """The cheapest-first fidelity of rung ``k``: about ``share`` of ``fid``'s simulation cost."""
    n_top, keep_top, washout = fid.n_initial_states, fid.n_periods - fid.n_washout, fid.n_washout
    # The simulation costs about n_initial_states x n_periods (the washout included); initial
    # states first (cost linear in them, at least 2: one trains, one is held out), then the kept
    # periods that still fit the share (at least 1).
    n = min(n_top, max(2, round(n_top * share)))
    budget = share * n_top * (washout + keep_top)
    keep = max(1, min(keep_top, math.floor(budget / n - washout + 1e-9)))
    n_train = min(n - 1, max(1, round(fid.n_train * n / n_top)))
    return dataclasses.replace(
        fid,
        name=f"{fid.name}@rung{k}",
        n_initial_states=n,
        n_periods=washout + keep,
        n_train=n_train,
    )


def rung_fidelities(fid: Fidelity, n_rungs: int, reduction_factor: int) -> tuple[Fidelity, ...]:
    """The rungs of a multi-fidelity search: ``n_rungs`` fidelities of rising cost, the last one
    ``fid`` itself (a trial that survives every rung scores exactly what it would without pruning).

    Rung ``k`` (``k = 0 ... n_rungs - 1``) aims at ``reduction_factor ** (k - n_rungs + 1)`` of
    ``fid``'s simulation cost, taken as initial states x periods (washout included): fewer
    initial states first (at least 2, ``n_train`` scaled with them and kept below them), then
    fewer kept periods (at least 1). The plate classes, the washout, the sampling, the readout
    and every seed stay ``fid``'s, so a lower rung simulates the first initial states and
    periods of the top rung's trajectories under the same disturbances.

    Raises:
      SpecError: two rungs come out the same (``fid`` is too small for ``n_rungs`` rungs); the
        message gives the most this fidelity allows.
    """
    read_integer("pruner", "n_rungs", n_rungs, low=2, high=8)
    read_integer("pruner", "reduction_factor", reduction_factor, low=2, high=10)
    rungs = [_rung(fid, float(reduction_factor) ** (k - n_rungs + 1), k) for k in range(n_rungs - 1)]
    out = (*rungs, fid)
    sizes = [(r.n_initial_states, r.n_periods) for r in out]
    if len(set(sizes)) < len(sizes):
        most = max_rungs(fid, reduction_factor)
        raise SpecError(
            "pruner",
            "n_rungs",
            n_rungs,
            f"expected at most {most} at fidelity {fid.name!r} ({fid.n_initial_states} initial states, "
            f"{fid.n_periods - fid.n_washout} kept periods) with reduction_factor = {reduction_factor}: "
            f"rungs would repeat ({', '.join(f'{n} x {p}' for n, p in sizes)} initial states x periods)",
        )
    return out


def max_rungs(fid: Fidelity, reduction_factor: int) -> int:
    """The most distinct rungs :func:`rung_fidelities` derives from ``fid`` (1: none below it)."""
    most = 1
    for n_rungs in range(2, 9):
        sizes = {
            (r.n_initial_states, r.n_periods)
            for r in (
                *(_rung(fid, float(reduction_factor) ** (k - n_rungs + 1), k) for k in range(n_rungs - 1)),
                fid,
            )
        }
        if len(sizes) < n_rungs:
            break
        most = n_rungs
    return most
