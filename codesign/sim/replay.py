"""Replay a logged motor signal through a design: the batched rollout of system identification.

A robot log holds the motor angle that actually drove the tendon (its command with the motor's
jitter, or its encoder). Replaying it, instead of eq. ``input``, leaves the sensors' noise as the
only difference between a log and a simulation of the right body. Each trajectory starts at rest
in a given posture (the commissioning protocol's release from a set posture,
:mod:`codesign.robot.protocol`): joint speeds 0, the plate at rest, the spool where the tendon is
taut or at the command's first value, whichever is less (as :func:`codesign.sim.simulate.initial_states`).

Every trajectory of a call may take its own model (same sizes: one design's plate classes, or
several designs' candidates of a fit), and all run in one :func:`mujoco.rollout` call per chunk
of samples; there is no Python loop per time step.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from codesign.design.channels import kind_slices
from codesign.design.spec import Morphology
from codesign.exceptions import SimulationDiverged
from codesign.sim import noise as noise_model
from codesign.sim.model import BuiltModel, channel_rows
from codesign.sim.simulate import MAX_JOINT_SPEED_RAD_S, check_memory, raw_channels

__all__ = ["rest_state", "replay"]

#: What one rollout call's state and sensor buffers may hold [bytes]: the samples per call are
#: chosen so that nbatch x samples x substeps x (nstate + nsensordata) x 8 B stays below it.
CHUNK_BYTES = 64 * 2**20


def rest_state(built: BuiltModel, qpos_rad: np.ndarray, spool_m: float) -> np.ndarray:
    """The full physics state (nstate,) at rest with the 17 joints at ``qpos_rad`` (17,) [rad],
    cranial first, and the spool at ``spool_m`` [m] or where the tendon is just taut, whichever
    is less; the plate at rest."""
    model = built.models[0]
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    data.qpos[built.joint_qpos_adr] = qpos_rad
    mujoco.mj_kinematics(model, data)
    mujoco.mj_tendon(model, data)
    taut = built.tendon_rest_length_m - data.ten_length[model.tendon("tendon").id]
    data.qpos[built.spool_qpos_adr] = min(spool_m, taut)
    data.ctrl[:] = data.qpos[built.spool_qpos_adr]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def replay_memory_bytes(nbatch: int, n_sample: int, n_channel: int) -> int:
    """An upper estimate [bytes] of :func:`replay`'s peak: its channels (float64), twice (the
    result and the fit's copy of it), and a rollout chunk's states, sensordata and controls
    (about :data:`CHUNK_BYTES`, twice with the controls and the sensor's pass)."""
    return 2 * nbatch * n_sample * n_channel * 8 + 2 * CHUNK_BYTES


def replay(
    morph: Morphology,
    models: Sequence[mujoco.MjModel],
    init: np.ndarray,
    command_m: np.ndarray,
    *,
    sensed_force: bool = True,
    nthread: int = 1,
) -> np.ndarray:
    """Roll every trajectory forward under its logged command and return its channels.

    Args:
      morph: the design whose sampling rate, substeps, channels and force sensor apply (the
        models' own parameters may differ: a fit's candidates).
      models: one compiled model per trajectory (nbatch,), all of the same sizes.
      init: (nbatch, nstate) full physics states at the start (:func:`rest_state`).
      command_m: (nbatch, n_sample) the spool command u [m] at the samples t_k = k / f_s
        (motor angle x pulley radius); linearly interpolated at the physics steps.
      sensed_force: pass the force through the force sensor's deterministic signal path
        (front-end saturation, low-pass, output words: :func:`codesign.sim.noise.sense_force`)
        as the logged force went, where the design has one; its random noise is left out.
      nthread: rollout threads.

    Returns:
      (nbatch, n_sample, n_channel): the design's channels (joint angles [rad], beak force [N])
      at the samples, exact (no noise, no quantization); sample k is the sensors after physics
      step k x substeps, as :func:`codesign.sim.simulate.acquire` samples them.

    Raises:
      SimulationDiverged: NaN or a joint faster than the runaway limit, naming the trajectory
        (its index as the initial state) and the step.
      ResourceLimitError: :func:`replay_memory_bytes` above the memory limit, before allocating.
    """
    nbatch, n_sample = command_m.shape
    sub = morph.acquisition.substeps
    f_s = morph.sensors.sampling_rate_Hz
    model = models[0]
    dt = model.opt.timestep
    t_sample = np.arange(n_sample) / f_s
    n_ch = len(morph.sensors.channel_names)
    check_memory(
        replay_memory_bytes(nbatch, n_sample, n_ch),
        f"the replay of {nbatch} logged trajectories of design {morph.name!r}",
        f"{nbatch} trajectories x {n_sample} samples x {n_ch} channels, rollout chunks of "
        f"{CHUNK_BYTES // 2**20} MiB",
    )
    out = np.empty((nbatch, n_sample, n_ch))
    sensors = noise_model.step_sensors(morph) if sensed_force else {}
    sensor_states = {name: sensor.start(nbatch) for name, sensor in sensors.items()}
    in_record = kind_slices(morph.sensors.channels)
    datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
    qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
    state = np.ascontiguousarray(init)
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    chunk = max(1, CHUNK_BYTES // (nbatch * sub * (nstate + model.nsensordata) * 8))
    with mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0) as runner:
        for k0 in range(0, n_sample, chunk):
            k1 = min(n_sample, k0 + chunk)
            n_steps = (k1 - k0) * sub
            step0 = k0 * sub
            t_steps = (step0 + np.arange(n_steps)) * dt
            control = np.stack([np.interp(t_steps, t_sample, u) for u in command_m])[..., None]
            st = np.empty((nbatch, n_steps, nstate))
            sd = np.empty((nbatch, n_steps, model.nsensordata))
            runner.rollout(
                list(models),
                datas,
                state,
                np.ascontiguousarray(control),
                control_spec=int(mujoco.mjtState.mjSTATE_CTRL),
                state=st,
                sensordata=sd,
                nstep=n_steps,
            )
            bad = ~np.isfinite(st).all(axis=2) | (np.abs(st[:, :, qvel]).max(axis=2) > MAX_JOINT_SPEED_RAD_S)
            if bad.any():
                b = int(np.flatnonzero(bad.any(axis=1))[0])
                k = int(np.flatnonzero(bad[b])[0])
                raise SimulationDiverged(
                    morph.name, "NaN or a runaway joint in the replay of a logged command", step0 + k, -1, b
                )
            state = st[:, -1].copy()
            out[:, k0:k1] = raw_channels(morph, sd[:, ::sub])
            for name, sensor in sensors.items():
                sensed, sensor_states[name] = noise_model.sense_force(
                    sensor, sd[:, :, channel_rows(name)], step0, sensor_states[name]
                )
                out[:, k0:k1, in_record[name]] = sensed
    return out
