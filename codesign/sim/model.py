"""Morphology spec to MuJoCo model, built with :class:`mujoco.MjSpec` (no XML templating).

The neck lies in the sagittal x-z plane. Its base joint (C18) sits at ``(0, 0, base_height_m)``;
the straight neck points ``base_pitch_deg`` above the +x axis; each vertebra's frame has x along
the neck and z on its dorsal side. Hinges turn about the frame's -y axis, so a positive joint
angle is dorsiflexion (it raises the head) and the springs' rest angle is 0 (straight neck).

The tendon is a spatial tendon from a spool on a horizontal slide at the base, through a bush on
the base mount and one dorsal bush per vertebra, to its endpoint on ``tendon.end_vertebra``.
The spool follows u(t) of eq. ``input`` under a stiff position servo; pulling the spool out by u
shortens the neck's share of the tendon by u. The tendon is a rope: a one-sided length limit at
its length for the straight neck and u = 0, so it pulls and slacks but never pushes.

Contacts: only the beak tip and the plate, through one explicit contact pair (every geom has
contype = conaffinity = 0); joint limits are the robot's angle limiters. The models of all plate
classes have the same sizes and batch in one :func:`mujoco.rollout` call.

The plate (``environment.contact_model``):

- ``"foam"`` (default): the pecked object as a body whose force law is in physical units,
  whatever strikes it. A standard linear solid (Zener, Kelvin form): the mount, then the foam
  (body ``plate_foam``, a slide joint along the plate's normal with spring k1 and the class's
  dashpot b [N s/m]), then in series the top sheet (body ``plate_skin``, a slide joint with
  spring kc, carrying the geom ``plate``). At rest the dashpot carries nothing, so every class
  has the static stiffness k1 kc / (k1 + kc); at impact rates it locks and the stiffness
  approaches kc. The beak meets the sheet through a local contact whose stiffness rises with
  indentation over ``plate_contact_width_m`` (solimp from near 0 to 0.99, power 2, as Hertz's
  contact stiffens), so the force starts at zero at first touch. That contact is MuJoCo's soft
  contact in the direct form at ``plate_contact_stiffness_N_per_m`` / ``plate_surface_mass_kg``
  [1/s^2]: its apparent mass is the sheet's in series with the striking body's, which makes it
  1 / (1 + m_sheet / m_body) of the nominal stiffness (0.97-0.99 for bodies of 0.3-1 kg), and
  it is several times stiffer than the foam behind it. The classes differ only in the dashpot
  (``dof_damping`` of the foam's joint).
- ``"paper"``: the paper's contact, a static plate and MuJoCo's soft contact in the direct
  solref form (-stiffness [1/s^2], -damping [1/s]), solimp midpoint 0.5 and power 2; the classes
  differ in the pair's solref damping. MuJoCo normalises this contact by the striking body's
  apparent mass, so its stiffness in N/m depends on the body.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from codesign.design.channels import CHANNEL_KINDS
from codesign.design.spec import JOINT_NAMES, N_JOINTS, Morphology
from codesign.exceptions import ModelError, SpecError

__all__ = [
    "BuiltModel",
    "without_contact",
    "SENSOR_LAYOUT",
    "sensor_layout",
    "channel_rows",
    "build",
    "build_spec",
    "check_plate_class",
    "export_mjcf",
    "ligament_spans",
]

_SPOOL_LEAD_M = 0.1  # spool to base bush at u = 0, horizontal [m]
_ROPE_SOLREF = (0.004, 1.0)  # tendon limit: a stiff rope (time constant [s], damping ratio)
_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
# Angle limiters are aluminium stops: much stiffer than MuJoCo's default limit (0.02 s).
_LIMIT_SOLREF = (0.004, 1.0)
_LIMIT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)  # MuJoCo defaults; the paper keeps midpoint 0.5, power 2
_TIP_MASS_KG = 0.002
#: The foam plate's local contact: impedance from 0.01 at first touch to 0.99 at
#: ``plate_contact_width_m`` (put in as the third value), midpoint 0.5, power 2.
FOAM_CONTACT_SOLIMP = (0.01, 0.99, 0.0, 0.5, 2.0)
_GRAVITY_M_S2 = 9.81
#: Share of a link's length between a joint and the ligament's attachment on that link [-].
LIGAMENT_REACH = 0.25
#: How far behind the base joint (C18) its ligament is anchored on the base mount [m].
LIGAMENT_BASE_ANCHOR_M = 0.02


def _quat_pitch(angle_deg: float) -> list[float]:
    """Quaternion of a rotation by ``angle_deg`` about -y (positive raises +x toward +z)."""
    half = math.radians(angle_deg) / 2.0
    return [math.cos(half), 0.0, -math.sin(half), 0.0]


@dataclass(frozen=True)
class BuiltModel:
    """The compiled models of one design, one per plate class (same sizes, batchable).

    ``tendon_rest_length_m`` is the rope's maximal length (straight neck, u = 0);
    ``ligament_rest_length_m`` and ``gravity_torque_Nm`` (at the straight posture, per joint,
    cranial first, negative = pulls the head down) document the ligament pretension."""

    morphology: Morphology
    spec: mujoco.MjSpec
    models: tuple[mujoco.MjModel, ...]
    tendon_rest_length_m: float
    ligament_rest_length_m: tuple[float, ...]
    gravity_torque_Nm: tuple[float, ...]

    @property
    def joint_qpos_adr(self) -> np.ndarray:
        m = self.models[0]
        return np.array([m.jnt_qposadr[m.joint(j).id] for j in JOINT_NAMES])

    @property
    def spool_qpos_adr(self) -> int:
        m = self.models[0]
        return int(m.jnt_qposadr[m.joint("spool").id])


class LigamentSpan(NamedTuple):
    """Where the ligament across one joint attaches [m], measured from the joint's axis.

    ``before_m`` behind the joint along the parent link (the caudal neighbour; for the base
    joint C18, the base mount), ``after_m`` beyond it along the joint's own link, both at the
    height ``height_m`` on the dorsal side. At the straight neck the ligament is straight and
    ``before_m + after_m`` long."""

    before_m: float
    after_m: float
    height_m: float


def ligament_spans(morph: Morphology) -> tuple[LigamentSpan, ...]:
    """The ligaments' attachments as :func:`build_spec` places them, one per joint (17,),
    cranial first: a quarter of the link on each side of the joint
    (:data:`LIGAMENT_REACH`), the base joint's anchor :data:`LIGAMENT_BASE_ANCHOR_M` behind it
    on the base mount, at the lever arm ``ligaments.lever_arm_m``. The build sheet
    (:mod:`codesign.parts.mapping`) reads them here."""
    g, arm = morph.geometry, morph.ligaments.lever_arm_m
    last = len(JOINT_NAMES) - 1
    return tuple(
        LigamentSpan(
            before_m=LIGAMENT_BASE_ANCHOR_M if k == last else LIGAMENT_REACH * g.link_length_m[k + 1],
            after_m=LIGAMENT_REACH * g.link_length_m[k],
            height_m=arm,
        )
        for k in range(len(JOINT_NAMES))
    )


def build_spec(morph: Morphology, plate_class: int = 0) -> mujoco.MjSpec:
    """The :class:`mujoco.MjSpec` of a design with the plate of ``plate_class``.

    Tendon and ligament rest lengths are placeholders here; :func:`build` sets them."""
    if not 0 <= plate_class < morph.environment.n_classes:
        raise ModelError(f"plate class {plate_class} out of range 0 ... {morph.environment.n_classes - 1}")
    spec = mujoco.MjSpec()
    _set_options(spec, morph)
    _add_neck(spec, morph)
    _add_tendons(spec, morph)
    _add_plate(spec, morph, plate_class)
    _add_sensors(spec)
    return spec


def _set_options(spec: mujoco.MjSpec, morph: Morphology) -> None:
    """Name, solver options, the viewer's defaults, the light and the floor."""
    spec.modelname = morph.name
    spec.compiler.degree = False  # every angle below is in rad
    opt = spec.option
    opt.timestep = morph.timestep_s
    opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{morph.acquisition.integrator.upper()}")
    opt.gravity = [0.0, 0.0, -_GRAVITY_M_S2]
    # No warmstart: each step's solve starts from the unconstrained acceleration, so a rollout cut
    # into chunks gives the same numbers as one uninterrupted mj_step loop.
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.stat.center = [0.4, 0.0, 0.5]
    spec.stat.extent = 1.2

    world = spec.worldbody
    world.add_light(pos=[0.3, -1.5, 2.5], dir=[0, 0.6, -1], diffuse=[0.8, 0.8, 0.8])
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[2, 2, 0.05],
        rgba=[0.85, 0.85, 0.8, 1],
        contype=0,
        conaffinity=0,
    )


def _add_neck(spec: mujoco.MjSpec, morph: Morphology) -> None:
    """Base mount and stand, the vertebrae C18 ... C2 with their hinges, bushes and ligament
    attachments (:func:`ligament_spans`), the head and the beak."""
    g = morph.geometry
    world = spec.worldbody
    # Base mount with its bush, pitched like the neck at rest.
    base = world.add_body(name="base", pos=[0, 0, g.base_height_m], quat=_quat_pitch(g.base_pitch_deg))
    base.add_geom(
        name="base_mount",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.04, 0.03, 0.03],
        pos=[-0.04, 0, 0],
        rgba=[0.3, 0.3, 0.35, 1],
        contype=0,
        conaffinity=0,
    )
    base.add_site(name="bush_base", pos=[0, 0, g.tendon_offset_m], size=[0.004])
    world.add_geom(
        name="stand",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[-0.04, 0, 0, -0.04, 0, g.base_height_m - 0.03],
        size=[0.015, 0, 0],
        rgba=[0.3, 0.3, 0.35, 1],
        contype=0,
        conaffinity=0,
    )

    # Vertebrae from the base (C18) to C2.
    parent, parent_len = base, 0.0
    spans = ligament_spans(morph) if morph.ligaments.enabled else None
    for k in reversed(range(len(JOINT_NAMES))):
        body = _add_vertebra(parent, parent_len, morph, k)
        if spans is not None:
            # Ligament spanning joint k: span.before_m behind it on the parent, span.after_m
            # beyond it. On the base the "a" site is unused (the ligament starts at
            # lig_anchor_base below); it stays so that exported models do not change.
            span, name = spans[k], JOINT_NAMES[k]
            a_x = parent_len - span.before_m if parent is not base else 0.0
            parent.add_site(name=f"lig_{name}_a", pos=[a_x, 0, span.height_m], size=[0.002])
            body.add_site(name=f"lig_{name}_b", pos=[span.after_m, 0, span.height_m], size=[0.002])
        parent, parent_len = body, g.link_length_m[k]
    if spans is not None:
        # The base joint's ligament starts on the base mount, at the same lever arm.
        anchor = spans[-1]
        base.add_site(name="lig_anchor_base", pos=[-anchor.before_m, 0, anchor.height_m], size=[0.002])
    _add_head(parent, parent_len, morph)


def _add_vertebra(parent: mujoco.MjsBody, parent_len: float, morph: Morphology, k: int) -> mujoco.MjsBody:
    """Vertebra ``JOINT_NAMES[k]`` at the end of ``parent`` (``parent_len`` [m] long): its
    hinge (springs, damping, friction brake, angle limiters), its link and its tendon bush."""
    g, joints = morph.geometry, morph.joints
    name = JOINT_NAMES[k]
    length = g.link_length_m[k]
    body = parent.add_body(name=name, pos=[parent_len, 0, 0])
    lo, hi = g.joint_range_deg[k]
    body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, -1, 0],
        stiffness=joints.stiffness_Nm_per_rad[k],
        damping=joints.damping_Nms_per_rad[k],
        frictionloss=joints.friction_Nm[k],  # a friction brake [Nm]; 0 = none
        springref=0.0,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[math.radians(lo), math.radians(hi)],
        solref_limit=list(_LIMIT_SOLREF),
        solimp_limit=list(_LIMIT_SOLIMP),
    )
    shade = 0.55 + 0.4 * k / len(JOINT_NAMES)
    body.add_geom(
        name=f"{name}_link",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, length, 0, 0],
        size=[g.link_radius_m, 0, 0],
        mass=g.link_mass_kg[k],
        rgba=[0.9, shade, 0.4, 1],
        contype=0,
        conaffinity=0,
    )
    body.add_site(name=f"bush_{name}", pos=[length / 2, 0, g.tendon_offset_m], size=[0.003])
    return body


def _add_head(parent: mujoco.MjsBody, parent_len: float, morph: Morphology) -> None:
    """Head, beak and the beak tip (the one geom that touches the plate, and its site)."""
    g = morph.geometry
    head = parent.add_body(name="head", pos=[parent_len, 0, 0], quat=_quat_pitch(g.head_pitch_deg))
    head.add_geom(
        name="skull",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, g.head_length_m, 0, 0],
        size=[g.link_radius_m * 1.4, 0, 0],
        mass=g.head_mass_kg,
        rgba=[0.95, 0.8, 0.5, 1],
        contype=0,
        conaffinity=0,
    )
    tip_x = g.head_length_m + g.beak_length_m
    head.add_geom(
        name="beak",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[g.head_length_m, 0, 0, tip_x, 0, 0],
        size=[g.beak_tip_radius_m, 0, 0],
        mass=_TIP_MASS_KG,
        rgba=[0.9, 0.6, 0.2, 1],
        contype=0,
        conaffinity=0,
    )
    head.add_geom(
        name="beak_tip",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=[tip_x, 0, 0],
        size=[g.beak_tip_radius_m, 0, 0],
        mass=_TIP_MASS_KG,
        rgba=[0.8, 0.2, 0.1, 1],
        contype=0,
        conaffinity=0,
    )
    head.add_site(name="beak_tip", pos=[tip_x, 0, 0], size=[0.003])


def _add_tendons(spec: mujoco.MjSpec, morph: Morphology) -> None:
    """The spool on its slide with the position servo, the rope through the bushes, and the
    ligaments between their attachment sites."""
    g = morph.geometry
    # Spool: the tendon end at the motor, on a horizontal slide behind the base bush.
    bush_world = np.array([0.0, 0.0, g.base_height_m]) + g.tendon_offset_m * np.array(
        [-math.sin(math.radians(g.base_pitch_deg)), 0.0, math.cos(math.radians(g.base_pitch_deg))]
    )
    spool = spec.worldbody.add_body(name="spool", pos=list(bush_world - [_SPOOL_LEAD_M, 0, 0]))
    spool.add_joint(name="spool", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1, 0, 0])
    spool.add_geom(
        name="spool",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.01, 0.01, 0.01],
        mass=morph.tendon.spool_mass_kg,
        rgba=[0.2, 0.2, 0.8, 1],
        contype=0,
        conaffinity=0,
    )
    spool.add_site(name="spool", pos=[0, 0, 0], size=[0.004])
    act = spec.add_actuator(name="motor", target="spool", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=morph.tendon.servo_stiffness_N_per_m, kv=morph.tendon.servo_damping_Ns_per_m)

    tendon = spec.add_tendon(
        name="tendon",
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, 1.0],
        width=0.002,
        rgba=[0.1, 0.3, 0.9, 1],
        solref_limit=list(_ROPE_SOLREF),
    )
    tendon.wrap_site("spool")
    tendon.wrap_site("bush_base")
    for name in reversed(morph.tendon.driven_joints):
        tendon.wrap_site(f"bush_{name}")

    lig = morph.ligaments
    if lig.enabled:
        for k, name in enumerate(JOINT_NAMES):
            t = spec.add_tendon(
                name=f"lig_{name}",
                stiffness=lig.stiffness_N_per_m[k],
                damping=lig.damping_Ns_per_m,
                springlength=[0.0, 1.0],
                width=0.0015,
                rgba=[0.2, 0.7, 0.3, 1],
            )
            anchor = "lig_anchor_base" if name == JOINT_NAMES[-1] else f"lig_{name}_a"
            t.wrap_site(anchor)
            t.wrap_site(f"lig_{name}_b")


def _add_plate(spec: mujoco.MjSpec, morph: Morphology, plate_class: int) -> None:
    """The plate of ``plate_class`` and its contact pair with the beak tip (module docstring)."""
    env = morph.environment
    # The mount: where the plate's box sits at rest (top surface at plate_z_m). A plate that moves
    # between periods (noise.plate_height_rms_m) is a mocap body whose position the rollout sets.
    mount = spec.worldbody.add_body(
        name="plate",
        pos=[env.plate_x_m, 0, env.plate_z_m - env.plate_half_size_m[2]],
        quat=_quat_pitch(env.plate_pitch_deg),
        mocap=morph.noise.moves_plate,
    )
    box = {
        "name": "plate",
        "type": mujoco.mjtGeom.mjGEOM_BOX,
        "size": list(env.plate_half_size_m),
        "rgba": [0.4, 0.6, 0.8, 1],
        "contype": 0,
        "conaffinity": 0,
    }
    pair = {
        "name": "beak_plate",
        "geomname1": "plate",
        "geomname2": "beak_tip",
        "condim": 3,
        "friction": [env.friction, env.friction, 0.005, 0.0001, 0.0001],
    }
    if env.contact_model == "paper":
        mount.add_geom(**box)
        solref = [-env.contact_stiffness_per_s2, -env.contact_damping_per_s[plate_class]]
        spec.add_pair(**pair, solref=solref, solimp=list(_SOLIMP))
        return
    _add_foam_plate(spec, morph, mount, box, pair, plate_class)


def _add_foam_plate(
    spec: mujoco.MjSpec,
    morph: Morphology,
    mount: mujoco.MjsBody,
    box: dict[str, Any],
    pair: dict[str, Any],
    plate_class: int,
) -> None:
    """The foam plate under ``mount``: the foam's mass on a slide spring (its damping that of
    ``plate_class``), the surface sheet on a second spring in series, and the sheet's contact pair
    with the beak tip (``box``: the sheet's geom, ``pair``: the pair's name, geoms and friction)."""
    env = morph.environment
    k1, kc = env.plate_series_stiffness_N_per_m
    m_foam, m_sheet = env.plate_foam_mass_kg, env.plate_surface_mass_kg
    # Gravity along the slides (the plate's normal); springref puts the rest posture at q = 0.
    g_normal = _GRAVITY_M_S2 * math.cos(math.radians(env.plate_pitch_deg))
    foam = mount.add_body(name="plate_foam")
    # The foam's moving mass, as a thin box under the sheet (seen in the viewer, never touched).
    half = env.plate_half_size_m
    foam.add_geom(
        name="plate_foam",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half[0], half[1], 0.1 * half[2]],
        pos=[0, 0, -1.1 * half[2]],
        mass=m_foam,
        rgba=[0.9, 0.9, 0.6, 0.6],
        contype=0,
        conaffinity=0,
    )
    foam.add_joint(
        name="plate_foam",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, 1],
        stiffness=k1,
        damping=env.plate_damping_Ns_per_m[plate_class],
        springref=(m_foam + m_sheet) * g_normal / k1,
    )
    sheet = foam.add_body(name="plate_skin")
    sheet.add_joint(
        name="plate_skin",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, 1],
        stiffness=kc,
        springref=m_sheet * g_normal / kc,
    )
    sheet.add_geom(**box, mass=m_sheet)
    k_direct = env.plate_contact_stiffness_N_per_m / m_sheet  # [1/s^2]: x the sheet's mass, N/m
    solimp = list(FOAM_CONTACT_SOLIMP)
    solimp[2] = env.plate_contact_width_m
    # Critically damped at the sheet's mass.
    spec.add_pair(**pair, solref=[-k_direct, -2.0 * math.sqrt(k_direct)], solimp=solimp)


def _add_joint_sensors(spec: mujoco.MjSpec) -> None:
    for name in JOINT_NAMES:
        spec.add_sensor(
            name=f"q_{name}",
            type=mujoco.mjtSensor.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=name,
        )


# geom1 = plate, geom2 = beak: the force the plate exerts on the beak, world frame.
_BEAK_PLATE = {
    "objtype": mujoco.mjtObj.mjOBJ_GEOM,
    "objname": "plate",
    "reftype": mujoco.mjtObj.mjOBJ_GEOM,
    "refname": "beak_tip",
}
_FOUND, _FORCE = (
    1 << int(f) for f in (mujoco.mjtConDataField.mjCONDATA_FOUND, mujoco.mjtConDataField.mjCONDATA_FORCE)
)


def _add_force_sensor(spec: mujoco.MjSpec) -> None:
    spec.add_sensor(
        name="contact", type=mujoco.mjtSensor.mjSENS_CONTACT, intprm=[_FORCE, 3, 1], **_BEAK_PLATE
    )


def _add_probes(spec: mujoco.MjSpec) -> None:
    """The sensors of the physics summaries, after every channel kind's (:data:`PROBES`)."""
    spec.add_sensor(
        name="contact_found", type=mujoco.mjtSensor.mjSENS_CONTACT, intprm=[_FOUND, 0, 1], **_BEAK_PLATE
    )
    spec.add_sensor(name="penetration", type=mujoco.mjtSensor.mjSENS_GEOMDIST, cutoff=1.0, **_BEAK_PLATE)
    spec.add_sensor(
        name="tendon_length",
        type=mujoco.mjtSensor.mjSENS_TENDONPOS,
        objtype=mujoco.mjtObj.mjOBJ_TENDON,
        objname="tendon",
    )
    spec.add_sensor(
        name="beak_tip",
        type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="beak_tip",
    )


def _add_sensors(spec: mujoco.MjSpec) -> None:
    """The sensors, in :data:`SENSOR_LAYOUT` order: every channel kind's, then the probes."""
    for kind in CHANNEL_KINDS:
        CHANNEL_SENSORS[kind.name].add(spec)
    _add_probes(spec)


class ChannelSensors(NamedTuple):
    """How a channel kind (:data:`codesign.design.channels.CHANNEL_KINDS`) is measured in the
    model: its MuJoCo sensors ``(name, rows)`` in sensordata order, which of their rows are its
    channels (``pick``, a slice of its own rows, in the kind's channel order) and the function that
    adds the sensors to a spec. Every model has every kind's sensors, whatever a spec records."""

    sensors: tuple[tuple[str, int], ...]
    pick: slice
    add: Callable[[mujoco.MjSpec], None]


#: The physics of every channel kind, by the kind's name.
CHANNEL_SENSORS: dict[str, ChannelSensors] = {
    "joint_angles": ChannelSensors(
        tuple((f"q_{j}", 1) for j in JOINT_NAMES), slice(0, N_JOINTS), _add_joint_sensors
    ),
    # The net force on the beak by the plate, world frame (x, y, z) [N]: tangential x, vertical z.
    "beak_force": ChannelSensors((("contact", 3),), slice(0, 3, 2), _add_force_sensor),
}
#: The sensors of the physics summaries (:func:`codesign.sim.simulate.summarize`), after the
#: channel kinds': number of beak-plate contacts, signed beak-plate distance (< 0 is
#: penetration) [m], tendon length [m], world position of the beak tip [m].
PROBES: tuple[tuple[str, int], ...] = (
    ("contact_found", 1),
    ("penetration", 1),
    ("tendon_length", 1),
    ("beak_tip", 3),
)


def sensor_layout() -> dict[str, tuple[int, int]]:
    """Sensor rows of every model, in ``sensordata`` order: name -> (start, size); every channel
    kind's sensors (:data:`CHANNEL_KINDS` and :data:`CHANNEL_SENSORS`, read at each call: a kind
    registered at run time is laid out like the others), then :data:`PROBES`."""
    rows = [row for kind in CHANNEL_KINDS for row in CHANNEL_SENSORS[kind.name].sensors] + list(PROBES)
    starts = np.cumsum([0] + [n for _, n in rows]).tolist()
    return {name: (start, n) for (name, n), start in zip(rows, starts, strict=False)}


#: :func:`sensor_layout` of the registry at import, and the size of sensordata.
SENSOR_LAYOUT: dict[str, tuple[int, int]] = sensor_layout()
NSENSORDATA = sum(n for _, n in SENSOR_LAYOUT.values())


def channel_rows(kind: str) -> slice:
    """Where the channels of the kind named ``kind`` lie in sensordata (its last axis)."""
    phys = CHANNEL_SENSORS[kind]
    start = sensor_layout()[phys.sensors[0][0]][0]
    stop = start + sum(n for _, n in phys.sensors)
    first, last, step = phys.pick.indices(stop - start)
    return slice(start + first, start + last, step)


def _rest_lengths(morph: Morphology, spec: mujoco.MjSpec) -> tuple[float, list[float], list[float]]:
    """Rope length and ligament rest lengths from the straight posture (qpos = 0)."""
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rope = float(data.ten_length[model.tendon("tendon").id])
    dofs = [model.jnt_dofadr[model.joint(j).id] for j in JOINT_NAMES]
    gravity = [-float(data.qfrc_bias[d]) for d in dofs]  # qfrc_bias at rest is minus gravity
    rest: list[float] = []
    if morph.ligaments.enabled:
        lig = morph.ligaments
        for k, name in enumerate(JOINT_NAMES):
            tid = model.tendon(f"lig_{name}").id
            arm = _moment_arm(model, data, tid, dofs[k])
            length = float(data.ten_length[tid])
            # Tension F raises the head with torque F * |arm|; carry the chosen share of gravity.
            needed = max(0.0, -gravity[k]) * lig.gravity_compensation
            pretension = needed / abs(arm) if arm != 0 else 0.0
            r = length - pretension / lig.stiffness_N_per_m[k]
            if r <= 0.05 * length:
                raise ModelError(
                    f"{morph.source}: ligament at {name} needs pretension {pretension:.3g} N, more than "
                    f"its stiffness {lig.stiffness_N_per_m[k]:.3g} N/m allows at length {length:.3g} m; "
                    "raise ligaments.first_stiffness_N_per_m or lower ligaments.gravity_compensation"
                )
            rest.append(r)
    return rope, rest, gravity


def _moment_arm(model: mujoco.MjModel, data: mujoco.MjData, tendon_id: int, dof: int) -> float:
    """d(tendon length)/d(joint angle) [m/rad] at the current posture (central difference)."""
    probe = mujoco.MjData(model)
    lengths = []
    for h in (1e-6, -1e-6):
        probe.qpos[:] = data.qpos
        probe.qpos[model.dof_jntid[dof]] += h  # hinge joints: qpos and dof addresses coincide here
        mujoco.mj_kinematics(model, probe)
        mujoco.mj_tendon(model, probe)
        lengths.append(probe.ten_length[tendon_id])
    return float((lengths[0] - lengths[1]) / 2e-6)


def _finish_spec(morph: Morphology, spec: mujoco.MjSpec, rope: float, rest: list[float]) -> None:
    spec.tendon("tendon").range = [0.0, rope]
    for name, r in zip(JOINT_NAMES, rest, strict=False):
        spec.tendon(f"lig_{name}").springlength = [0.0, r]


def without_contact(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with contact switched off (the plate out of reach: the body alone, for
    the rest posture, the free modes and the driven IPC run); ``model`` itself is unchanged."""
    out = copy.copy(model)
    out.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return out


def build(morph: Morphology) -> BuiltModel:
    """Compile one model per plate class (identical sizes; only the class's damping differs:
    the foam's dashpot, or the paper contact's solref damping)."""
    spec = build_spec(morph, 0)
    rope, rest, gravity = _rest_lengths(morph, spec)
    _finish_spec(morph, spec, rope, rest)
    base_model = spec.compile()
    env = morph.environment
    models = []
    for damping in env.class_damping:
        m = copy.copy(base_model)
        if env.contact_model == "foam":
            m.dof_damping[m.jnt_dofadr[m.joint("plate_foam").id]] = damping
        else:
            m.pair_solref[m.pair("beak_plate").id] = [-env.contact_stiffness_per_s2, -damping]
        models.append(m)
    expected = sum(n for _, n in sensor_layout().values())
    if base_model.nsensordata != expected:
        raise ModelError(f"internal: sensordata size {base_model.nsensordata} != {expected}")
    return BuiltModel(morph, spec, tuple(models), rope, tuple(rest), tuple(gravity))


def check_plate_class(morph: Morphology, plate_class: int, source: str = "plate_class") -> None:
    """Refuse a ``plate_class`` that is not one of ``morph``'s (0 ... n_classes - 1); ``source``
    names where it came from (a command's option).

    Raises:
      SpecError: out of range, on one line."""
    n = morph.environment.n_classes
    if isinstance(plate_class, bool) or not isinstance(plate_class, int) or not 0 <= plate_class < n:
        raise SpecError(source, "plate_class", plate_class, f"expected 0 ... {n - 1}")


def export_mjcf(morph: Morphology, out_dir: str | Path, plate_class: int = 0) -> list[Path]:
    """Write ``robot.xml`` (the neck alone) and ``scene.xml`` (neck, plate of ``plate_class``,
    floor, light) to ``out_dir``; both open in MuJoCo's viewer (``python -m mujoco.viewer``).

    Returns the written paths. Files are written only after both models compiled.

    Raises:
      SpecError: ``plate_class`` not one of the design's (:func:`check_plate_class`)."""
    check_plate_class(morph, plate_class)
    built = build(morph)
    scene = build_spec(morph, plate_class)
    _finish_spec(morph, scene, built.tendon_rest_length_m, list(built.ligament_rest_length_m))
    scene.compile()
    scene_xml = scene.to_xml()
    robot = scene.copy()
    for sensor in list(robot.sensors):
        if "plate" in (sensor.objname, sensor.refname):
            robot.delete(sensor)
    robot.delete(robot.pair("beak_plate"))
    robot.delete(robot.body("plate"))
    robot.compile()
    robot_xml = robot.to_xml()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "robot.xml", out / "scene.xml"]
    for path, text in zip(paths, (robot_xml, scene_xml), strict=True):
        tmp = path.with_suffix(".xml.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return paths
