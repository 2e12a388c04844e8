"""The rest posture under gravity: where a neck settles with the motor at rest, and which joints
then lie on their angle limiters.

The motor holds the spool where the input releases the tendon furthest, u = Dr - A R (eq. ``input``;
the posture :func:`codesign.sim.simulate.free_modes` linearizes about), the plate is switched
off (out of reach), and every design starts from the straight neck at rest and settles in
batched :func:`mujoco.rollout` calls, in chunks, until no joint moves faster than a tolerance
over a whole chunk. Viscous damping does not move an equilibrium, so the posture is the static
balance of gravity, the joints' springs, the ligaments and the stops; with brakes
(``joints.friction_Nm`` > 0) it is where friction stops the neck on its way down from straight.
A joint is on a stop where MuJoCo's joint-limit constraint is active in the settled state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.sim.cpus import usable_cpus
from codesign.sim.model import build, without_contact

__all__ = ["rest_posture"]

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class RestPosture:
    """The settled posture of n designs, in the order given; per-joint arrays are (n, 17),
    cranial first (C2 ... C18).

    ``angle_deg`` the joint angles [deg] (positive = dorsiflexion, the springs' rest is 0);
    ``stop`` -1 where a joint lies on its ventral (lower) stop, +1 on its dorsal (upper) stop,
    0 where it is free; ``stop_torque_Nm`` the torque the stop carries [Nm] (0 where free);
    ``tendon_taut`` (n,) whether the tendon's rope limit holds the neck; ``spool_m`` (n,) where
    the motor held the spool [m]; ``settle_s`` (n,) the simulated time until it settled [s];
    ``speed_rad_per_s`` (n,) the largest joint speed over the last chunk [rad/s]; ``settled``
    (n,) whether that speed fell below the tolerance within the time allowed."""

    angle_deg: np.ndarray
    stop: np.ndarray
    stop_torque_Nm: np.ndarray
    tendon_taut: np.ndarray
    spool_m: np.ndarray
    settle_s: np.ndarray
    speed_rad_per_s: np.ndarray
    settled: np.ndarray

    def at_stop(self, i: int) -> tuple[str, ...]:
        """The joints of design ``i`` that lie on a stop, cranial first."""
        return tuple(j for j, s in zip(JOINT_NAMES, self.stop[i], strict=True) if s != 0)


def release_position_m(morph: Morphology) -> float:
    """The spool's position at full release of the input, u = Dr - A R [m] (eq. ``input``; A in rad)."""
    inp = morph.input
    return inp.drift_m - math.radians(inp.amplitude_deg) * morph.tendon.pulley_radius_m


def _size_key(model: mujoco.MjModel) -> tuple[float, ...]:
    """Designs whose models agree in these batch in one rollout (same sizes and timestep)."""
    names = ("nq", "nv", "nu", "na", "nbody", "njnt", "ngeom", "nsite", "ntendon", "nwrap",
             "nsensor", "nsensordata", "nmocap", "npair", "neq")  # fmt: skip
    return (*(float(getattr(model, n)) for n in names), float(model.opt.timestep))


def rest_posture(
    morphs: Morphology | Sequence[Morphology],
    *,
    spool_m: float | Sequence[float] | None = None,
    speed_tol_rad_per_s: float = 1e-3,
    max_settle_s: float = 300.0,
    chunk_s: float = 0.5,
    nthread: int | None = None,
) -> RestPosture:
    """Settle each design under gravity with the motor at rest and the plate out of reach.

    Args:
      morphs: one design or several (batched: designs whose models share their sizes and
        timestep run in one :func:`mujoco.rollout` call).
      spool_m: where the motor holds the spool [m], one value or one per design; default
        :func:`release_position_m` of each design (the tendon released as far as the input
        releases it).
      speed_tol_rad_per_s: settled once no joint moves faster than this over a whole chunk.
      max_settle_s: simulated time allowed [s]; a design still moving then is returned with
        ``settled`` False.
      chunk_s: simulated time per rollout call [s] (the settled test looks at whole chunks).
      nthread: rollout threads (default: the CPUs this process may use).

    Returns:
      :class:`RestPosture`, designs in the order given.
    """
    designs = [morphs] if isinstance(morphs, Morphology) else list(morphs)
    n = len(designs)
    if spool_m is None:
        spools = np.array([release_position_m(m) for m in designs])
    else:
        spools = np.broadcast_to(np.asarray(spool_m, dtype=float), (n,)).copy()
    models, states = _straight_at_rest(designs, spools)
    settle = np.zeros(n)
    speed = np.full(n, np.inf)
    groups: dict[tuple[float, ...], list[int]] = {}
    for i, model in enumerate(models):
        groups.setdefault(_size_key(model), []).append(i)
    threads = usable_cpus() if nthread is None else nthread
    for members in groups.values():
        _settle_batch(
            models,
            states,
            spools,
            members,
            settle,
            speed,
            threads,
            speed_tol_rad_per_s=speed_tol_rad_per_s,
            max_settle_s=max_settle_s,
            chunk_s=chunk_s,
        )
    angle, stop, torque, taut = _stops(models, states)
    return RestPosture(angle, stop, torque, taut, spools, settle, speed, speed < speed_tol_rad_per_s)


def _straight_at_rest(
    designs: Sequence[Morphology], spools: np.ndarray
) -> tuple[list[mujoco.MjModel], list[np.ndarray]]:
    """Each design's model without its plate contact and its starting state: the straight neck,
    the spool (and the motor's target) at ``spools[i]`` [m]; states are FULLPHYSICS vectors."""
    models, states = [], []
    for m, u in zip(designs, spools, strict=True):
        built = build(m)
        model = without_contact(built.models[0])
        data = mujoco.MjData(model)
        data.qpos[built.spool_qpos_adr] = u
        data.ctrl[:] = u
        mujoco.mj_forward(model, data)
        state = np.empty(mujoco.mj_stateSize(model, _STATE))
        mujoco.mj_getState(model, data, state, _STATE)
        models.append(model)
        states.append(state)
    return models, states


def _settle_batch(
    models: list[mujoco.MjModel],
    states: list[np.ndarray],
    spools: np.ndarray,
    members: list[int],
    settle: np.ndarray,
    speed: np.ndarray,
    threads: int,
    *,
    speed_tol_rad_per_s: float,
    max_settle_s: float,
    chunk_s: float,
) -> None:
    """Roll the designs ``members`` (models of one size and timestep) on in chunks of ``chunk_s``
    [s] until each one's fastest joint over a chunk is below ``speed_tol_rad_per_s`` or
    ``max_settle_s`` [s] has passed; writes their settled ``states``, ``settle`` [s] and ``speed``
    [rad/s] in place."""
    first = models[members[0]]
    steps = max(1, int(round(chunk_s / first.opt.timestep)))
    vel = slice(1 + first.nq, 1 + first.nq + first.nv)  # FULLPHYSICS: time, qpos, qvel, ...
    datas = [mujoco.MjData(first) for _ in range(max(1, min(threads, len(members))))]
    current = np.array([states[i] for i in members])
    active = np.arange(len(members))
    elapsed = 0.0
    with mj_rollout.Rollout(nthread=len(datas)) as runner:
        while active.size and elapsed < max_settle_s:
            ctrl = np.repeat(spools[[members[a] for a in active]][:, None, None], steps, axis=1)
            traj, _ = runner.rollout(
                [models[members[a]] for a in active], datas, current[active], ctrl, nstep=steps
            )
            current[active] = traj[:, -1]
            elapsed += steps * first.opt.timestep
            fastest = np.abs(traj[:, :, vel]).max(axis=(1, 2))
            for a, s in zip(active, fastest, strict=True):
                speed[members[a]], settle[members[a]] = s, elapsed
            active = active[fastest >= speed_tol_rad_per_s]
    for k, i in enumerate(members):
        states[i] = current[k]


def _stops(
    models: list[mujoco.MjModel], states: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The settled designs' joint angles [deg] (n, 17), which stop each joint lies on (-1 ventral,
    +1 dorsal, 0 free) and the torque it carries [Nm], and whether the tendon's rope limit holds."""
    n = len(models)
    angle = np.zeros((n, N_JOINTS))
    stop = np.zeros((n, N_JOINTS), dtype=np.int8)
    torque = np.zeros((n, N_JOINTS))
    taut = np.zeros(n, dtype=bool)
    for i, (model, state) in enumerate(zip(models, states, strict=True)):
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, state, _STATE)
        mujoco.mj_forward(model, data)
        jid = {model.joint(j).id: k for k, j in enumerate(JOINT_NAMES)}
        rope = model.tendon("tendon").id
        for k, j in enumerate(JOINT_NAMES):
            angle[i, k] = math.degrees(float(data.qpos[model.jnt_qposadr[model.joint(j).id]]))
        for r in range(data.nefc):
            kind, obj = int(data.efc_type[r]), int(data.efc_id[r])
            if kind == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT and obj in jid:
                k = jid[obj]
                stop[i, k] = 1 if angle[i, k] > 0 else -1
                torque[i, k] = abs(float(data.efc_force[r]))
            elif kind == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON and obj == rope:
                taut[i] = True
    return angle, stop, torque, taut
