"""Evaluate a design: acquisition, then the readout and every score a search optimizes.

:func:`evaluate` composes :func:`codesign.sim.simulate.acquire`, the readout
(:func:`codesign.readout.accuracy.accuracy_curve`) and the metrics of :mod:`codesign.score.metrics`
at a fidelity preset (:data:`codesign.score.fidelity.FIDELITIES`), any field of which can be
overridden. It returns an :class:`Evaluation`: plain numbers and arrays that plotting and studies
read without simulating.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import mujoco
import numpy as np

from codesign.design.changes import with_changes
from codesign.design.channels import channel_groups
from codesign.design.spec import JOINT_NAMES, Morphology, table_fields
from codesign.exceptions import SpecError
from codesign.readout import accuracy as readout
from codesign.score import metrics
from codesign.score.capacity import IPCSettings, ipc_summary, measure_ipc
from codesign.score.fidelity import Fidelity, apply_fidelity, max_jobs, resolve_fidelity
from codesign.score.registry import (
    SCORE_ANALYSES,
    SCORE_KEYS,
    SCORES,
    ScoreContext,
    is_score_key,
    stored_keys,
)
from codesign.serialize import json_ready
from codesign.sim.model import BuiltModel, build
from codesign.sim.simulate import Recording, acquire, acquisition_memory_bytes, check_memory, free_modes

__all__ = ["Evaluation", "SCORE_KEYS", "evaluate", "evaluate_recording", "evaluation_key", "ANALYSES"]

#: The version of what :func:`evaluate` computes from a design and a fidelity: raise it with any
#: change of the code that changes a stored number (simulation, noise, readout, scores), so that
#: a stored result is not reused for a design the new code would score differently
#: (:func:`evaluation_key`).
EVALUATION_VERSION = 2  # 2: the foam plate, the MMS101's signal path, the peak at every physics step


@dataclass(frozen=True)
class Evaluation:
    """Scores of one design at one fidelity (eqs. named in :mod:`codesign.score.metrics`).

    Arrays: ``accuracy_mean`` / ``accuracy_std`` (L,), ``time_s`` (L,) the time of each
    interval's last sample within the period; ``esp_sigma`` (n_sample, 17) [rad];
    ``silhouette_force`` (n_sample,), ``silhouette_joints`` (17, n_sample); ``posture_xz``
    (n_frame, n_point, 2) [m], the neck's points over one period of class 0, initial state 0;
    ``beak_tip_xz`` (n_class, n_sample, 2) [m] and ``contact_trace`` (n_class, n_sample), the
    beak-plate contacts (count) at the same samples, both of initial state 0 in the first kept
    period, exact (before any sensor); ``mean_trace`` (n_class, n_sample, n_channel) the class
    means of the recorded channels."""

    design: str
    fidelity: Fidelity
    n_classes: int
    channels: tuple[str, ...]
    esp_index: float
    silhouette_max: float
    silhouette_max_time_s: float
    chance: float
    collision_time_s: float
    period_s: float
    seconds_simulation: float
    seconds_readout: float
    accuracy_mean: np.ndarray
    accuracy_std: np.ndarray
    time_s: np.ndarray
    sample_time_s: np.ndarray
    esp_sigma: np.ndarray
    silhouette_force: np.ndarray
    silhouette_joints: np.ndarray
    posture_xz: np.ndarray
    beak_tip_xz: np.ndarray
    mean_trace: np.ndarray
    haptic_memory_precontact: float = float("nan")
    memory_window_contact_fraction: float = float("nan")
    #: Every score of :data:`SCORE_KEYS` (LP, HM, LP x HM, their companions, each ``_se``) by its
    #: stored name, as :mod:`codesign.score.registry` declares them; read as attributes too.
    scores: Mapping[str, float] = dataclasses.field(default_factory=dict)
    probability_curve: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    information_curve_bits: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    noise_enabled: bool = False
    #: The largest vertical force of the plate on the beak [N] at every physics step, before the
    #: sensor (what the MMS101's 40 N rating is compared with); NaN for a robot's recording.
    peak_force_vertical_N: float = float("nan")
    #: Standard error [rad] of the ESP index over the plate classes.
    esp_index_se: float = float("nan")
    #: Washout periods simulated before the kept ones (the largest over the noise draws): the
    #: fidelity's ``n_washout``, or fewer with an adaptive washout (``washout_tolerance`` > 0).
    washout_periods: int = 0
    #: The largest |angle| [rad] each joint reached in the recording's kept periods (17,),
    #: cranial first, over every class, initial state and period (as recorded: quantized, with
    #: the sensor noise where it is on); empty without the ``joint_angles`` channel.
    peak_joint_angle_rad: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    #: Beak-plate contacts (count) at the samples of ``beak_tip_xz`` (n_class, n_sample).
    contact_trace: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    extras: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __getattr__(self, name: str) -> float:
        """A score of :data:`codesign.score.registry.SCORES` by its stored name (``ev.objective``,
        ``ev.learning_performance_se``): from :attr:`scores`, else an analysis's from
        :attr:`extras` (``ev.ipc_total``), NaN where that analysis did not run. Any other
        missing name raises AttributeError."""
        if name.startswith("__") or not is_score_key(name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        own = self.__dict__  # not self.scores: no recursion before the fields are set
        if name in own.get("scores", {}):
            return float(own["scores"][name])
        return float(own.get("extras", {}).get(name, math.nan))

    def series(self) -> dict[str, np.ndarray]:
        """The time series a report redraws without simulating, as float32 arrays: the
        accuracy curve, sigma(t) of the ESP index (n_sample, 17) [rad], the silhouette of the
        force (n_sample,) and of each joint (17, n_sample), and the class means of the force
        channels (n_class, n_sample, 2) [N]; and the beak tip's (x, z) [m] with its contacts
        (count) at every sample of one trajectory per class (``beak_tip_m`` (n_class, n_sample,
        2), ``contact`` (n_class, n_sample); empty for a robot's recording), from which the
        report computes the collision time and the impact speed."""
        forces = channel_groups(self.channels)["force"]
        return {
            "time_s": self.time_s.astype(np.float32),
            "sample_time_s": self.sample_time_s.astype(np.float32),
            "accuracy_mean": self.accuracy_mean.astype(np.float32),
            "accuracy_std": self.accuracy_std.astype(np.float32),
            "probability_curve": self.probability_curve.astype(np.float32),
            "information_curve_bits": self.information_curve_bits.astype(np.float32),
            "esp_sigma": self.esp_sigma.astype(np.float32),
            "silhouette_force": self.silhouette_force.astype(np.float32),
            "silhouette_joints": self.silhouette_joints.astype(np.float32),
            "force_mean": self.mean_trace[..., forces].astype(np.float32),
            "beak_tip_m": self.beak_tip_xz.astype(np.float32),
            "contact": self.contact_trace.astype(np.float32),
        }

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary: every scalar plus the accuracy curve (NaN becomes null)."""
        out = {
            "design": self.design,
            "fidelity": dataclasses.asdict(self.fidelity),
            "n_classes": self.n_classes,
            "noise_enabled": self.noise_enabled,
            **{k: self.scores.get(k, math.nan) for k in SCORE_KEYS},
            "esp_index": self.esp_index,
            "esp_index_se": self.esp_index_se,
            "silhouette_max": self.silhouette_max,
            "silhouette_max_time_s": self.silhouette_max_time_s,
            "chance": self.chance,
            "collision_time_s": self.collision_time_s,
            "haptic_memory_precontact": self.haptic_memory_precontact,
            "memory_window_contact_fraction": self.memory_window_contact_fraction,
            "peak_force_vertical_N": self.peak_force_vertical_N,
            "accuracy_curve": {
                "mean": self.accuracy_mean.round(6).tolist(),
                "std": self.accuracy_std.round(6).tolist(),
                "probability": self.probability_curve.round(6).tolist(),
                "information_bits": self.information_curve_bits.round(6).tolist(),
                "time_s": self.time_s.round(6).tolist(),
            },
            "seconds_simulation": round(self.seconds_simulation, 3),
            "seconds_readout": round(self.seconds_readout, 3),
            "washout_periods": self.washout_periods,
            # The analyses' tables are rounded; their scalars (the IPC's total) keep every digit below.
            **{k: v if isinstance(v, float) else json_ready(v) for k, v in self.extras.items()},
        }
        # The scalars keep every digit (the trial record stores them); only NaN becomes null.
        return {k: json_ready(v, digits=None) if isinstance(v, float) else v for k, v in out.items()}


#: What :func:`evaluate` can add to ``Evaluation.extras`` besides the scores.
#: Besides its own, the analyses that compute a score of the registry (``"rank"``).
ANALYSES = ("series", "per_joint", "realtime", "modes", "ipc", *SCORE_ANALYSES)

#: The real-time windows Delta t' [samples] of the "realtime" analysis (clipped to a period).
REALTIME_WINDOWS = (10, 20, 50, 100, 200, 350, 700)
#: Window [samples] and periods per plate of the plate-switching run (the robot's Delta t' = 50).
SWITCHING_WINDOW = 50
SWITCHING_PERIODS_PER_CLASS = 2


def _precontact_memory(
    rec: Recording, first: np.ndarray, curve_mean: np.ndarray, delta_t: int, period_s: float
) -> tuple[float, float]:
    """Haptic memory over the nodes before any contact, and the contact share of 0 <= t <= T/4.

    The paper's haptic memory (eq. ``memory``) averages p(i) over 0 <= t <= T/4 assuming the
    collision comes later; a design whose beak strikes (or rests on the plate) earlier mixes
    touch into it. This averages p(i) only over nodes i Delta t before the earliest first
    contact of any kept period, within T/4 (NaN if the beak touches at t = 0)."""
    f_s = rec.morphology.sensors.sampling_rate_Hz
    contact = rec.diagnostics["contact"] > 0  # (C, N, P, S)
    quarter = int(period_s * f_s / 4)
    share = float(contact[..., : quarter + 1].mean())
    earliest = int(first.min()) if first.size else contact.shape[-1]
    nodes = readout.node_indices(contact.shape[-1], delta_t)
    keep = (nodes < earliest) & (nodes <= quarter)
    value = float(np.mean(curve_mean[keep])) if keep.any() else float("nan")
    return value, share


def _realtime(
    morph: Morphology, built: BuiltModel | None, data: np.ndarray, fid: Fidelity, collision_time_s: float
) -> dict[str, Any]:
    """Accuracy against Delta t' (eq. ``realtime_estimation``) and, with a model, a
    plate-switching run.

    The switching run trains :class:`codesign.readout.realtime.RealtimeReadout` on the training
    initial states of ``data`` and streams the held-out ones through a run whose plate changes
    every ``SWITCHING_PERIODS_PER_CLASS`` periods. ``hold`` is the share of inferences between a
    change and the first strike on the new plate that still report the previous plate (the
    D flip-flop of the paper), ``update`` the share after that strike, to the period's end,
    reporting the new one."""
    from codesign.readout import realtime
    from codesign.sim.simulate import acquire_switching

    n_sample = data.shape[3]
    windows = sorted({min(w, n_sample) for w in REALTIME_WINDOWS})
    wa = realtime.accuracy_vs_window(data, windows, fid.readout)
    if built is None:  # a robot's recording: no switching run to simulate
        return {"realtime": {"windows": wa.windows, "accuracy_mean": wa.mean, "accuracy_std": wa.std}}
    n_class = data.shape[0]
    # Every class follows every other once in a while: 0, C-1, 1, C-2, ...
    order = [c for pair in zip(range(n_class), range(n_class - 1, -1, -1), strict=True) for c in pair]
    sequence = list(dict.fromkeys(order))
    run = acquire_switching(morph, sequence, SWITCHING_PERIODS_PER_CLASS, built=built)
    model = realtime.RealtimeReadout(window=min(SWITCHING_WINDOW, n_sample), settings=fid.readout)
    model.fit(data[:, : fid.n_train])
    labels = run.labels
    prev = np.concatenate([[labels[0]], labels[:-1]])
    change = np.flatnonzero(labels != prev)
    strike = (
        int(round(collision_time_s * morph.sensors.sampling_rate_Hz)) if np.isfinite(collision_time_s) else 0
    )
    accuracy, hold, update = [], [], []
    for stream in run.stream[fid.n_train :]:
        res = realtime.plate_switching(model, stream, labels)
        accuracy.append(res.accuracy)
        for k in change:
            before = (res.sample_index >= k) & (res.sample_index < k + strike)
            after = (res.sample_index >= k + strike) & (res.sample_index < k + n_sample)
            hold.extend(res.inferred[before] == labels[k - 1])
            update.extend(res.inferred[after] == labels[k])
    return {
        "realtime": {
            "windows": wa.windows,
            "accuracy_mean": wa.mean,
            "accuracy_std": wa.std,
            "switching_window": model.window,
            "switching_accuracy": float(np.mean(accuracy)),
            "switching_hold": float(np.mean(hold)) if hold else float("nan"),
            "switching_update": float(np.mean(update)) if update else float("nan"),
        }
    }


def _first_contacts(rec: Recording) -> np.ndarray:
    """Sample of the first beak-plate contact in every kept period that has one (n_hit,)."""
    contact = rec.diagnostics["contact"] > 0  # (C, N, P, S)
    first: np.ndarray = contact.argmax(axis=-1)[contact.any(axis=-1)]
    return first


def _collision_time(first: np.ndarray, f_s: float) -> float:
    """Mean time [s] of the first beak-plate contact within a period (NaN if none)."""
    return float(first.mean() / f_s) if first.size else float("nan")


def _posture(built: BuiltModel, rec: Recording, n_frame: int = 24) -> np.ndarray:
    """Positions (x, z) [m] of the base, every vertebra, head and beak tip over one period,
    by forward kinematics of the recorded joint angles (no simulation)."""
    joints = channel_groups(rec.channels)["joints"]
    if not joints:
        return np.zeros((0, 0, 2))
    model = built.models[0]
    data = mujoco.MjData(model)
    names = ["base", *reversed(JOINT_NAMES), "head"]
    bodies = [model.body(n).id for n in names]
    tip = model.site("beak_tip").id
    adr = [model.jnt_qposadr[model.joint(j).id] for j in JOINT_NAMES]
    angles = rec.data[0, 0, 0][:, joints]
    frames = np.linspace(0, len(angles) - 1, n_frame).astype(int)
    out = np.empty((n_frame, len(bodies) + 1, 2))
    for f, k in enumerate(frames):
        data.qpos[adr] = angles[k]
        mujoco.mj_kinematics(model, data)
        out[f, :-1] = data.xpos[bodies][:, [0, 2]]
        out[f, -1] = data.site_xpos[tip][[0, 2]]
    return out


def evaluation_key(
    morph: Morphology,
    fidelity: str | Fidelity,
    analyses: tuple[str, ...] = (),
    ipc: IPCSettings | None = None,
) -> str:
    """What makes an evaluation's numbers, as a hex SHA-256: :data:`EVALUATION_VERSION`, the
    design at the fidelity (every physical field of the resolved spec, the acquisition's and the
    noise's seeds among them; not its name, description or source), the whole fidelity (its seed
    among them) except ``n_jobs``, which only sets how many processes read out (same numbers), the
    ``analyses`` (with ``"ipc"``, its settings ``ipc``), and the MuJoCo and NumPy versions (another
    physics engine or linear algebra may change the last digits). Two evaluations with the same
    key give the same numbers (same seed, same numbers), so a search reuses a stored result of the
    same key instead of simulating again.

    Raises:
      SpecError: a bad fidelity, like :func:`evaluate`.
    """
    fid = resolve_fidelity(fidelity)
    resolved = apply_fidelity(morph, fid)
    design = {
        f.name: table_fields(getattr(resolved, f.name))
        for f in dataclasses.fields(resolved)
        if f.compare and f.name != "name"
    }
    what = {
        "version": EVALUATION_VERSION,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "design": design,
        "fidelity": _key_fidelity(fid),
        "analyses": sorted(analyses),
    }
    if "ipc" in analyses:  # the IPC's settings make its numbers (none of the key before the analysis)
        what["ipc"] = dataclasses.asdict(IPCSettings() if ipc is None else ipc)
    text = json.dumps(what, sort_keys=True, allow_nan=False, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _key_fidelity(fid: Fidelity) -> dict[str, Any]:
    """The fidelity as :func:`evaluation_key` holds it: every field but ``n_jobs``, with
    ``interval_samples`` as its count of samples per interval (``"all"`` and ``delta_t`` give
    the same numbers) and left out at one sample, the readout's numbers from before the field
    existed, so that the keys stored then still match."""
    out = {k: v for k, v in dataclasses.asdict(fid).items() if k not in ("n_jobs", "interval_samples")}
    k = readout.samples_per_interval(fid.interval_samples, fid.delta_t)
    if k != 1:
        out["interval_samples"] = k
    return out


def evaluation_memory_bytes(morph: Morphology, fidelity: str | Fidelity = "quick") -> int:
    """An upper estimate of the memory [bytes] :func:`evaluate` needs at its peak (analyses
    aside): the acquisition's peak (:func:`codesign.sim.simulate.acquisition_memory_bytes`), the
    recording kept while another noise draw is acquired, a noisy copy of it for the silhouette,
    and the readout: the node bank (one sample in ``delta_t``, float64) and, in each of the
    parallel jobs (``n_jobs``, at most one per held-out combination), its standardized train and
    test split, the picked features and the trial kernels (n_train_trials^2, float64, three of
    them): :func:`codesign.readout.accuracy.readout_memory_bytes` with the virtual nodes that
    ``interval_samples`` keeps. Raises SpecError on a bad fidelity, like :func:`evaluate`."""
    fid = resolve_fidelity(fidelity)
    return _evaluation_bytes(apply_fidelity(morph, fid), fid)


def _evaluation_bytes(morph: Morphology, fid: Fidelity) -> int:
    """:func:`evaluation_memory_bytes` of a design the fidelity is already applied to."""
    n_class = morph.environment.n_classes
    n_keep = fid.n_periods - fid.n_washout
    spp = morph.samples_per_period
    n_ch = len(morph.sensors.channel_names)
    trials = n_class * fid.n_initial_states * n_keep
    data = 8 * trials * spp * n_ch + 18 * trials * spp  # the recording and its diagnostics
    n_node = readout.sample_indices(spp, fid.delta_t, fid.interval_samples).size
    n_tr = n_class * fid.n_train * n_keep
    jobs = min(max_jobs() if fid.n_jobs == -1 else fid.n_jobs, fid.n_combinations)
    reading = readout.readout_memory_bytes(trials, n_tr, n_node, n_ch, jobs)
    more_draws = data if morph.noise.enabled and fid.n_noise_draws > 1 else 0
    return acquisition_memory_bytes(morph) + more_draws + 2 * data + reading


def _features(morph: Morphology, fid: Fidelity) -> int:
    """Features of the readout's last model: its virtual nodes times the channels."""
    n_node = readout.sample_indices(morph.samples_per_period, fid.delta_t, fid.interval_samples).size
    return n_node * len(morph.sensors.channel_names)


def evaluate(
    morph: Morphology,
    fidelity: str | Fidelity = "quick",
    overrides: Mapping[str, Any] | None = None,
    analyses: tuple[str, ...] = (),
    progress: Callable[[str], None] | None = None,
    ipc: IPCSettings | None = None,
) -> Evaluation:
    """Simulate ``morph`` at ``fidelity`` and score it.

    Learning performance LP = max_i p(i) (eq. ``max_pi``), haptic memory HM = mean p(i) over
    0 <= t <= T/4 (eq. ``memory``), objective LP x HM, ESP index (eq. ``esp_index``, joint
    angles of the same input from every initial state, averaged over plate classes) and the
    maximum of the force's silhouette coefficient over a period.

    Continuous companions on the same held-out predictions (:func:`codesign.score.metrics.score_curve`):
    the mean probability the readout gives the true class (``learning_probability`` = max over
    intervals, ``haptic_probability`` = mean over 0 <= t <= T/4) and the information it carries,
    log2 K minus the held-out cross-entropy [bits], floored at 0 (``learning_information_bits``,
    ``haptic_information_bits``), and ``information_objective`` = the product of the two divided
    by log2(K)^2. Every score has a standard error (``*_se``) over the held-out combinations and,
    with ``fidelity.n_noise_draws`` > 1, over the noise draws (the scores and the accuracy curve
    are then their means; the ESP index, silhouettes, traces and posture come from the first).

    ``analyses`` adds results to ``extras``: ``"per_joint"`` the learning performance of each
    joint's series alone and of all joint angles together (section "Haptic Memory"),
    ``"realtime"`` the accuracy against Delta t' and a plate-switching run (see
    :func:`_realtime`), ``"modes"`` the slowest free modes of the hanging neck and the share of a
    perturbation they keep after one period and after the washout
    (:func:`codesign.sim.simulate.free_modes`), ``"ipc"`` the information processing capacity
    of the body driven by held random inputs, plate out of reach (:func:`codesign.score.capacity.measure_ipc`
    at ``ipc``, default :class:`codesign.score.capacity.IPCSettings`, its seed plus ``noise.seed``;
    one more simulation): ``extras["ipc"]`` its :func:`codesign.score.capacity.ipc_summary`,
    ``extras["ipc_total"]`` and ``extras["memory_capacity"]`` the total and the degree-1
    capacity of all channels (the readout's); ``"series"`` needs nothing extra (see
    :meth:`Evaluation.series`). Each analysis of :data:`codesign.score.registry.SCORE_ANALYSES`
    adds the scores of the registry that name it under their stored names.

    ``progress``, when given, is called with the name of each stage as it starts: ``"simulate"``,
    ``"read out"``, ``"ESP and separability"``, then ``"analyses"`` if any were asked for.

    Raises:
      SpecError: bad fidelity overrides. SimulationDiverged: the simulation blew up.
      ResourceLimitError: :func:`evaluation_memory_bytes` is above the memory limit
        (:func:`codesign.sim.simulate.memory_limit_bytes`), checked before simulating.
    """
    _check_analyses(analyses)
    fid = resolve_fidelity(fidelity, overrides)
    morph = apply_fidelity(morph, fid)
    check_memory(
        _evaluation_bytes(morph, fid),
        f"evaluating design {morph.name!r} at fidelity {fid.name!r}",
        f"{fid.n_initial_states} initial states x {fid.n_periods} periods, readout with "
        f"Delta t = {fid.delta_t}, {_features(morph, fid)} features at the last interval, {fid.n_jobs} jobs",
    )
    stage = progress or (lambda name: None)
    stage("simulate")
    built = build(morph)
    rec = acquire(morph, built=built)
    return evaluate_recording(rec, fid, analyses, built=built, progress=progress, ipc=ipc)


def _check_analyses(analyses: tuple[str, ...]) -> None:
    """Refuse an analysis outside :data:`ANALYSES` (a one-line error naming them)."""
    unknown = [a for a in analyses if a not in ANALYSES]
    if unknown:
        raise SpecError("evaluate", "analyses", unknown, f"expected any of: {', '.join(ANALYSES)}")


def _check_recording(
    rec: Recording, fid: Fidelity, analyses: tuple[str, ...], built: BuiltModel | None
) -> None:
    """Refuse what :func:`evaluate_recording` cannot score: ``"modes"`` or ``"ipc"`` without a
    model, ``n_train`` not below the recording's runs, ``delta_t`` longer than a period."""
    for name in ("modes", "ipc"):
        if built is None and name in analyses:
            raise SpecError(
                "evaluate", "analyses", name, f"expected a simulated design ({name} needs its model)"
            )
    n_runs, n_sample = rec.data.shape[1], rec.data.shape[3]
    if not 1 <= fid.n_train < n_runs:
        raise SpecError(
            "fidelity", "n_train", fid.n_train, f"expected 1 <= n_train < the {n_runs} runs (initial states)"
        )
    if fid.delta_t > n_sample:
        raise SpecError(
            "fidelity", "delta_t", fid.delta_t, f"expected at most the {n_sample} samples of a period"
        )


def _esp_and_silhouettes(
    data: np.ndarray, fid: Fidelity, f_s: float, joints: Sequence[int], forces: Sequence[int]
) -> tuple[float, np.ndarray, float, metrics.ChannelSilhouette]:
    """The ESP index of the joint angles (eq. ``esp_index``), its per-class sigma and standard
    error, and the silhouettes of the force and of each joint over a period, of ``data``
    (n_class, n_run, n_period, n_sample, n_channel) sampled at ``f_s`` [Hz]."""
    esp, sigma = metrics.esp_by_class(data, joints)
    esp_se = metrics.esp_standard_error(data, joints)
    sil = metrics.silhouette_by_channel(
        data,
        fid.joint_noise_rad,
        fid.force_noise_N,
        fid.seed,
        f_s,
        joint_channels=joints,
        force_channels=forces,
    )
    return esp, sigma, esp_se, sil


def _contact_timing(rec: Recording, curve_mean: np.ndarray, delta_t: int) -> tuple[float, float, float]:
    """The mean time [s] of the first beak-plate contact, the haptic memory before any contact
    and the contact share of 0 <= t <= T/4 (:func:`_precontact_memory`); all NaN without a
    simulation's diagnostics."""
    simulated = "contact" in rec.diagnostics
    first = _first_contacts(rec) if simulated else np.zeros(0, dtype=np.int64)
    collision = _collision_time(first, rec.morphology.sensors.sampling_rate_Hz)
    precontact, contact_share = math.nan, math.nan
    if simulated:
        precontact, contact_share = _precontact_memory(
            rec, first, curve_mean, delta_t, rec.morphology.input.period_s
        )
    return collision, precontact, contact_share


def _beak_traces(rec: Recording) -> tuple[np.ndarray, np.ndarray, float]:
    """The beak tip's (x, z) [m] (n_class, n_sample, 2) and the beak-plate contacts (count)
    (n_class, n_sample) of initial state 0 in the first kept period, and the peak vertical
    force [N]: empty (NaN) without a simulation's diagnostics."""
    if "contact" not in rec.diagnostics:
        n_class = rec.data.shape[0]
        return np.zeros((n_class, 0, 2)), np.zeros((n_class, 0)), math.nan
    return (
        rec.diagnostics["beak_tip_m"][:, 0, 0],
        rec.diagnostics["contact"][:, 0, 0],
        float(rec.diagnostics["force_vertical_peak_N"].max()),
    )


def evaluate_recording(
    rec: Recording,
    fidelity: str | Fidelity = "quick",
    analyses: tuple[str, ...] = (),
    *,
    built: BuiltModel | None = None,
    progress: Callable[[str], None] | None = None,
    ipc: IPCSettings | None = None,
) -> Evaluation:
    """Score a recording: the readout and every score of :func:`evaluate`, on data already
    recorded (simulated, or a robot's logs read by :mod:`codesign.robot.logs`).

    ``rec.data`` (n_class, n_run, n_period, n_sample, n_channel) is read as it is: the
    fidelity's acquisition fields (counts, f_s, bits) are not applied, its readout fields
    (``delta_t``, ``interval_samples``, ``n_train``, ``n_combinations``, ``seed``, ``C``,
    ``n_jobs``, the silhouette's noise) are. ``rec.morphology`` gives f_s and T. With ``built``
    (the model the recording was simulated with) the result is :func:`evaluate`'s exactly: more
    noise draws (``fidelity.n_noise_draws``), the posture, the plate-switching run of ``"realtime"`` and
    ``"modes"``. Without it (a robot's recording) there is one draw, no posture, ``"realtime"``
    is the accuracy against Delta t' alone and ``"modes"`` and ``"ipc"`` are refused. Without the
    ``diagnostics`` of a simulation (contacts, the exact force, the beak tip), the collision time
    and the scores that need it are NaN.

    Raises:
      SpecError: unknown analyses, ``"modes"`` or ``"ipc"`` without a model, too few runs for ``n_train``,
        ``delta_t`` longer than a period.
    """
    _check_analyses(analyses)
    fid = resolve_fidelity(fidelity)
    _check_recording(rec, fid, analyses, built)
    stage = progress or (lambda name: None)
    morph = rec.morphology
    t0 = time.perf_counter()
    data = rec.data
    f_s = morph.sensors.sampling_rate_Hz
    period = morph.input.period_s
    n_class = data.shape[0]
    stage("read out")
    curve, scores, seconds_more_draws, washout = _read_out(morph, built, rec, fid)
    stage("ESP and separability")
    groups = channel_groups(rec.channels)
    joints = groups["joints"]
    state = _state_fields(rec, curve.mean, fid, groups)
    if analyses:
        stage("analyses")
    extras = _analyses(analyses, morph, built, rec, joints, fid, state["collision_time_s"], ipc)
    every, asked = _registry_scores(ScoreContext(rec, curve, fid.readout), scores, analyses)
    extras.update(asked)
    seconds_readout = time.perf_counter() - t0 - seconds_more_draws
    nodes = readout.node_indices(data.shape[3], fid.delta_t)
    beak_tip, contact, peak_force = _beak_traces(rec)
    return Evaluation(
        design=morph.name,
        fidelity=fid,
        n_classes=n_class,
        channels=rec.channels,
        chance=metrics.chance_level(n_class),
        period_s=period,
        seconds_simulation=rec.seconds + seconds_more_draws,
        seconds_readout=seconds_readout,
        accuracy_mean=curve.mean,
        accuracy_std=curve.std,
        time_s=nodes / f_s,
        sample_time_s=rec.time_s,
        posture_xz=_posture(built, rec) if built is not None else np.zeros((0, 0, 2)),
        beak_tip_xz=beak_tip,
        contact_trace=contact,
        mean_trace=data.mean(axis=(1, 2)),
        scores=every,
        probability_curve=np.asarray(scores.probability_curve),
        information_curve_bits=np.asarray(scores.information_curve_bits),
        noise_enabled=morph.noise.enabled,
        peak_force_vertical_N=peak_force,
        washout_periods=washout,
        peak_joint_angle_rad=np.abs(data[..., joints]).max(axis=(0, 1, 2, 3)) if len(joints) else np.zeros(0),
        extras=extras,
        **state,
    )


def _state_fields(
    rec: Recording, accuracy_mean: np.ndarray, fid: Fidelity, groups: Mapping[str, Any]
) -> dict[str, Any]:
    """The :class:`Evaluation` fields of the recorded state itself: the ESP index and its sigma
    curve, the silhouettes (force and joints) and, from the contacts, the collision time [s],
    the accuracy before it and the share of the memory window in contact."""
    esp, sigma, esp_se, sil = _esp_and_silhouettes(
        rec.data, fid, rec.morphology.sensors.sampling_rate_Hz, groups["joints"], groups["force"]
    )
    collision, precontact, contact_share = _contact_timing(rec, accuracy_mean, fid.delta_t)
    return {
        "esp_index": esp,
        "esp_index_se": esp_se,
        "esp_sigma": sigma,
        "silhouette_max": sil.force.value_of_max,
        "silhouette_max_time_s": sil.force.time_of_max,
        "silhouette_force": sil.force.values,
        "silhouette_joints": sil.joints,
        "collision_time_s": collision,
        "haptic_memory_precontact": precontact,
        "memory_window_contact_fraction": contact_share,
    }


def _registry_scores(
    ctx: ScoreContext, curve_scores: metrics.Scores, analyses: tuple[str, ...]
) -> tuple[dict[str, float], dict[str, float]]:
    """The scores of :data:`codesign.score.registry.SCORES` this evaluation computes, by stored
    name: those of every evaluation (the curve's ``curve_scores`` or a ``compute``), and those
    of the asked ``analyses`` a ``compute`` gives (for ``extras``; an analysis of its own, the
    IPC's, writes its scores there itself)."""
    every: dict[str, float] = {}
    asked: dict[str, float] = {}
    for s in SCORES:
        if s.compute is None:
            if s.analysis is None:
                every.update({k: float(getattr(curve_scores, k)) for k in stored_keys(s)})
        elif s.analysis is None or s.analysis in analyses:
            value = s.compute(ctx)
            stored = every if s.analysis is None else asked
            stored.update(dict(zip(stored_keys(s), (float(value.value), float(value.se)), strict=False)))
    return every, asked


def _read_out(
    morph: Morphology, built: BuiltModel | None, rec: Recording, fid: Fidelity
) -> tuple[readout.AccuracyCurve, metrics.Scores, float, int]:
    """The accuracy curve and its scores, over ``fid.n_noise_draws`` noise draws when the noise
    is on and ``built`` is given (the first draw is ``rec``; the others are acquired here with
    noise.seed + k); a recording without a model is one draw.

    Returns the curve (with several draws, its mean and std averaged over the draws), the
    scores (:func:`codesign.score.metrics.combine_draws` of the draws'), the simulation time
    [s] of the extra draws, which ran inside the readout's clock, and the largest washout
    [periods] of the draws."""
    f_s = morph.sensors.sampling_rate_Hz
    period = morph.input.period_s
    n_class = rec.data.shape[0]

    settings = fid.readout

    def scored(d: np.ndarray) -> tuple[readout.AccuracyCurve, metrics.Scores]:
        c = readout.accuracy_curve(d, settings)
        return c, metrics.score_curve(c, n_class, period, fid.delta_t, f_s)

    curve, scores = scored(rec.data)
    curves, draws = [curve], [scores]
    seconds_more_draws = 0.0
    washout = rec.washout_periods
    n_draws = fid.n_noise_draws if morph.noise.enabled and built is not None else 1
    for k in range(1, n_draws):
        # Another independent draw of every disturbance (noise.seed + k): same body, same model.
        other = with_changes(morph, {"noise.seed": morph.noise.seed + k})
        rec_k = acquire(other, built=built)
        seconds_more_draws += rec_k.seconds
        washout = max(washout, rec_k.washout_periods)
        c_k, s_k = scored(rec_k.data)
        curves.append(c_k)
        draws.append(s_k)
    if n_draws > 1:
        scores = metrics.combine_draws(draws)
        curve = curve._replace(
            mean=np.mean([c.mean for c in curves], axis=0), std=np.mean([c.std for c in curves], axis=0)
        )
    return curve, scores, seconds_more_draws, washout


def _analyses(
    analyses: tuple[str, ...],
    morph: Morphology,
    built: BuiltModel | None,
    rec: Recording,
    joints: list[int],
    fid: Fidelity,
    collision_time_s: float,
    ipc: IPCSettings | None = None,
) -> dict[str, Any]:
    """``Evaluation.extras``: the results of the requested ``analyses`` (see :func:`evaluate`)."""
    extras: dict[str, Any] = {}
    if "per_joint" in analyses and joints:
        extras["per_joint"] = _per_joint(morph, rec, joints, fid)
    if "realtime" in analyses:
        extras.update(_realtime(morph, built, rec.data, fid, collision_time_s))
    if "modes" in analyses and built is not None:  # evaluate_recording refuses modes without a model
        extras["modes"] = _modes(morph, built, fid)
    if "ipc" in analyses and built is not None:  # evaluate_recording refuses the IPC without a model
        extras.update(_ipc(morph, ipc))
    return extras


def _ipc(morph: Morphology, settings: IPCSettings | None) -> dict[str, Any]:
    """The body's IPC at ``settings`` (default :class:`IPCSettings`), its draw seeded by their
    seed plus ``noise.seed`` (another noise draw of the design draws other inputs and surrogates
    too): the summary, and the total and memory capacity of all channels."""
    settings = IPCSettings() if settings is None else settings
    seeded = dataclasses.replace(settings, seed=settings.seed + morph.noise.seed)
    summary = ipc_summary(measure_ipc(morph, seeded))
    groups = cast("Mapping[str, Mapping[str, Any]]", summary["groups"])
    return {
        "ipc": summary,
        "ipc_total": float(groups["all"]["total"]),
        "memory_capacity": float(groups["all"]["memory_capacity"]),
    }


def _per_joint(morph: Morphology, rec: Recording, joints: list[int], fid: Fidelity) -> dict[str, Any]:
    """LP and HM of each joint's series alone and of all joint angles together."""
    f_s = morph.sensors.sampling_rate_Hz
    period = morph.input.period_s
    ja = metrics.accuracy_by_joint(rec.data, fid.readout, joint_channels=joints)
    return {
        "joints": [rec.channels[j] for j in joints],
        "learning_performance": ja.per_joint_lp,
        "haptic_memory": [metrics.haptic_memory(m, period, fid.delta_t, f_s) for m in ja.per_joint_mean],
        "all_joints_learning_performance": ja.all_joints_lp,
        "all_joints_haptic_memory": metrics.haptic_memory(ja.all_joints_mean, period, fid.delta_t, f_s),
    }


def _modes(morph: Morphology, built: BuiltModel, fid: Fidelity) -> dict[str, Any]:
    """The five slowest free modes of the hanging neck and the memory they keep."""
    period = morph.input.period_s
    modes = free_modes(morph, built=built)
    return {
        "frequency_Hz": modes.frequency_Hz[:5],
        "decay_time_s": modes.decay_time_s[:5],
        "damping_ratio": modes.damping_ratio[:5],
        "memory_after_one_period": modes.memory_after(period),
        "memory_after_washout": modes.memory_after(period * fid.n_washout),
        "settled_speed_rad_per_s": modes.settled_speed_rad_per_s,
    }
