"""Morphology specs: every physical parameter of a RobOstrich-like neck, validated at load.

A spec is a TOML file (read with :mod:`tomllib`) with the tables ``[geometry]``, ``[tendon]``,
``[joints]``, ``[ligaments]``, ``[input]``, ``[environment]``, ``[sensors]``, ``[noise]`` and
``[acquisition]``. Every table and every key is optional: what is left out takes the documented
default (:data:`DEFAULTS` holds them all, ``morphologies/uniform.toml`` spells them out).
Loading returns an immutable :class:`Morphology`; any bad value raises :class:`SpecError`
naming the file, the field path, the value and what is allowed.

Joints are named by vertebra, ``C2`` (next to the head) to ``C18`` (at the base), and every
per-joint sequence in a spec and in a :class:`Morphology` is in that order, cranial first.

Dimensions are assumptions: the paper gives none. They are on the order of an ostrich's neck
(about a metre) scaled to a light 3D-printed robot, and all of them are parameters. The default
masses are those of the neck the hardware module builds (``codesign/parts/data/``: structure,
brake, encoder, pads; the head with its force sensor), each part sourced or marked assumed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from codesign.design.channels import CHANNEL_KINDS, JOINT_NAMES, N_JOINTS, channel_names
from codesign.exceptions import SpecError

__all__ = [
    "JOINT_NAMES",
    "N_JOINTS",
    "REGION_LAYOUTS",
    "CLASS_SETS",
    "DEFAULTS",
    "Sensors",
    "Noise",
    "Acquisition",
    "Morphology",
    "load_morphology",
    "default_morphology",
    "morphology_from_dict",
    "deep_merge",
    "drop_unchosen",
    "read_number",
    "read_integer",
    "table_fields",
    "MAX_INITIAL_STATES",
    "MAX_PERIODS",
    "MAX_SAMPLING_RATE_HZ",
    "MAX_WASHOUT_TOLERANCE",
    "WASHOUT_PERIODS",
    "read_text",
    "read_toml",
]


#: Washout [periods] of the spec default and of every fidelity preset. The slowest free mode
#: of the hanging neck decays in tau = 0.5 s (S = 17.5 Nm/rad, D = 1.5 Nms/rad) to 12 s
#: (S = 0.30, D = 0.050) and 20 s (S = 0.1, D = 0.02); pecking damps it further. With 2 washout
#: periods the flexible bodies still carried their initial state into the data (ESP index
#: 1.5e-3 rad, LP 0.88, HM 0.53 at S = 0.30, D = 0.050, A = 90 deg, T = 1 s, 9 classes); with 5
#: they forget it (3.0e-4 rad, LP 1.0, HM 0.92) and 10 changes little more (2.1e-4 rad, LP 1.0,
#: HM 0.93).
WASHOUT_PERIODS = 5

# Upper bounds of the spec's values where physics or the robot's sensors give one (a value above
# is refused at load with the usual one line; the memory estimate of an acquisition,
# codesign.sim.simulate.acquisition_memory_bytes, bounds what is left: their product).
#: f_s [Hz]: the AS5600 encoder samples the magnet every 150 us (6.7 kHz, ams datasheet): a
#: faster f_s only repeats its readings. Every preset and the paper use 700 Hz.
MAX_SAMPLING_RATE_HZ = 10_000.0
#: Physics steps per sample: the timestep is 1 / (f_s substeps); the default 4 at 700 Hz (357 us)
#: is the cheapest implicitfast step at which every score of the five bodies of
#: studies/paper/bodies.toml agrees with a 16-substep reference within its spread, noise on, on
#: the foam plate (docs/convergence.md; the paper's contact needed 8). It takes about 18 steps per
#: period of the foam sheet's local contact (sqrt(2e4 N/m / 0.01 kg) / 2 pi = 225 Hz) and 28 of the
#: tendon servo's (sqrt(2e4 N/m / 0.05 kg) / 2 pi = 101 Hz); 100 is 25 times finer than that.
MAX_SUBSTEPS = 100
#: T [s]: the slowest free mode of the hanging neck decays in at most 20 s (S = 0.1 Nm/rad,
#: D = 0.02 Nms/rad); a period three times as long is quasi-static (the body forgets each strike
#: within the period). The paper's inputs are 0.5 ... 2 s.
MAX_PERIOD_S = 60.0
#: A [deg] of eq. ``input`` is a motor angle: u = A R cos(2 pi t / T) winds the tendon on the pulley at
#: radius R, one layer, which holds within one turn each way. The paper's inputs are 30 ... 120 deg.
MAX_AMPLITUDE_DEG = 360.0
#: Initial joint angles are uniform in +-spread and clipped to the joint ranges, which are
#: within +-90 deg.
MAX_INITIAL_SPREAD_DEG = 90.0
#: Periods (washout included) and initial states of one acquisition: no physics bound, a sanity
#: bound far above every preset (paper: 13 periods, 10 states) and study.
MAX_PERIODS = 1000
MAX_INITIAL_STATES = 1000
#: The foam plate's stiffnesses [N/m] and masses [kg]: far above any pecked object (a steel plate
#: under a 6 mm beak tip would be stiffer, but the beak's sensor is rated 40 N) and any plate.
MAX_PLATE_STIFFNESS_N_PER_M = 1.0e7
MAX_PLATE_MASS_KG = 10.0
#: The adaptive washout's tolerance is a share of the trajectory's scale: 1 would end the washout
#: after any period whose strobe moved less than the whole swing.
MAX_WASHOUT_TOLERANCE = 1.0
#: A sensor's quantizer: at most this many steps over its range (a 24-bit output word).
MAX_STEPS = 2**24

# Issue 28: every other physical quantity of a spec gets an upper bound that a neck robot of
# this kind (17 printed vertebrae, one tendon on an AK80-6 motor, an MMS101 at the beak) can
# have, far above every shipped design and study range, so that a typo such as 1e30 kg is
# refused at load. Where a bound is worked out from the robot, its "tendon torque" is what the
# AK80-6's 12 Nm peak exerts on a joint through the default 10 mm pulley (1200 N) at the
# default 15 mm tendon offset: about 18 Nm.
#: Link length [m]: 17 vertebrae of 0.5 m are an 8.5 m neck, eight times an ostrich's (about 1 m).
MAX_LINK_LENGTH_M = 0.5
#: Head and beak length [m]: six times the default head (0.08 m), on the longest link's scale.
MAX_HEAD_LENGTH_M = 0.5
#: Cross-section sizes [m] (link radius, beak tip radius, tendon offset, ligament lever arm): a
#: vertebra 20 cm across, eight times the default 24 mm.
MAX_SECTION_M = 0.1
#: Vertebra and head mass [kg]: 35 times the default 28.4 g vertebra; 17 such links hang 70 Nm on
#: the base joint, four times the tendon torque.
MAX_LINK_MASS_KG = 1.0
MAX_HEAD_MASS_KG = 1.0
#: Base height, plate distance and plate height [m]: beyond the longest neck's 8.5 m reach.
MAX_REACH_M = 10.0
#: Plate half size [m]: a plate 10 m across already reaches past the longest neck.
MAX_PLATE_HALF_SIZE_M = 5.0
#: Pulley radius [m]: a pulley 20 cm across, twice the AK80-6 (98 mm across) that turns it.
MAX_PULLEY_RADIUS_M = 0.1
#: Servo stiffness [N/m]: any tendon hides a stiffer loop: a 1 mm steel wire 1 m long
#: stretches at E A / L = 1.6e5 N/m.
MAX_SERVO_STIFFNESS_N_PER_M = 1.0e7
#: Servo damping [Ns/m]: 16 times the critical damping 2 sqrt(k m) of the stiffest servo on the
#: heaviest spool (6.3e3 Ns/m).
MAX_SERVO_DAMPING_NS_PER_M = 1.0e5
#: Spool mass [kg]: twice the whole AK80-6 (about 0.5 kg) moving at the tendon's end.
MAX_SPOOL_MASS_KG = 1.0
#: Joint stiffness [Nm/rad]: a steel shaft 20 mm thick and 50 mm long twists at G J / L = 2.5e4
#: Nm/rad; at 1e4 the tendon torque bends a joint 0.1 deg (the studies search 0.1 ... 17.5).
MAX_JOINT_STIFFNESS_NM_PER_RAD = 1.0e4
#: Joint damping [Nms/rad]: the tendon torque turns a joint of 1000 Nms/rad at 1 deg/s, about
#: still over a pecking period (the studies search 0.02 ... 1.5).
MAX_JOINT_DAMPING_NMS_PER_RAD = 1.0e3
#: Joint friction [Nm]: above the tendon torque a joint is locked (the MK08 brake is assumed to
#: reach 2 Nm).
MAX_JOINT_FRICTION_NM = 20.0
#: Ligament stiffness [N/m], each of the 17: on the default 15 mm lever arm 2250 Nm/rad; the
#: shipped studies reach 4.4e5 N/m (C18 at 2000 N/m x 1.4^16).
MAX_LIGAMENT_STIFFNESS_N_PER_M = 1.0e7
#: Ligament damping [Ns/m]: 225 Nms/rad on the default 15 mm lever arm, within the joints' bound.
MAX_LIGAMENT_DAMPING_NS_PER_M = 1.0e6
#: Tendon drift, its per-period noise and the plate's height noise [m]: a metre of tendon or
#: plate travel, more than the default neck (0.85 m).
MAX_DRIFT_M = 1.0
#: Friction coefficient: dry rubber on rough surfaces reaches about 1 ... 3.
MAX_FRICTION_COEFFICIENT = 5.0
#: The paper contact's stiffness [1/s^2]: a 1.6 kHz contact mode (sqrt(1e8) / 2 pi), 22 times
#: the default's 71 Hz.
MAX_CONTACT_STIFFNESS_PER_S2 = 1.0e8
#: Custom plate damping: the foam's dashpot [N s/m] at 1e5 relaxes in 15 s at the default
#: stiffnesses (250 times a strike: locked); the paper contact's [1/s] at 1e6 is 1000 times the
#: default contact's critical damping (894 1/s).
MAX_FOAM_DAMPING_NS_PER_M = 1.0e5
MAX_PAPER_DAMPING_PER_S = 1.0e6
# The bounds of the channel kinds' [sensors] and [noise] fields are the kinds' own
# (codesign.design.channels: SpecField).

# N_JOINTS and JOINT_NAMES (joint and vertebra names, cranial first: C2 next to the head, C18 at
# the base) are the joint-angle channels' names of codesign.design.channels, re-exported here.

#: The paper's region layouts: main text (two regions) and supporting information (three).
REGION_LAYOUTS: dict[str, dict[str, tuple[str, ...]]] = {
    "uniform": {"all": JOINT_NAMES},
    "two_region": {"cranial": JOINT_NAMES[0:4], "caudal": JOINT_NAMES[4:]},
    "three_region": {
        "cranial": JOINT_NAMES[0:4],
        "middle": JOINT_NAMES[4:12],
        "caudal": JOINT_NAMES[12:],
    },
}

#: How the plate is modelled (``environment.contact_model``): ``"foam"``, the pecked object as a
#: physical body (a standard linear solid in N/m and N s/m behind a Hertz-like local contact, see
#: :mod:`codesign.sim.model`), or ``"paper"``, the paper's MuJoCo soft contact (solref direct form,
#: classes by its damping [1/s], solimp midpoint 0.5 and power 2).
CONTACT_MODELS = ("foam", "paper")

#: Named plate-class sets of the paper's contact: damping [1/s] of MuJoCo's direct solref form, one
#: per class. All share one contact stiffness, so the plates are indistinguishable at rest.
CLASS_SETS: dict[str, tuple[float, ...]] = {
    # 9 classes, geometric from a damping ratio of 0.1 to 2 at the default contact stiffness
    # (2e5 1/s^2, whose critical damping is 2 * sqrt(2e5) = 894 1/s).
    "nine": tuple(round(89.4 * 20.0 ** (k / 8), 1) for k in range(9)),
}
# 3 classes like the robot's three plates (soft, medium, hard): the ends and middle of "nine".
CLASS_SETS["three"] = CLASS_SETS["nine"][0::4]

#: Named plate-class sets of the foam plate: the dashpot of its standard linear solid [N s/m], one
#: per class; every class has the same static and instantaneous stiffness, so the objects are
#: indistinguishable at rest (like the robot's: "the stress-strain characteristics should be the
#: same when a static uniform load is applied"). Assumption: geometric over two decades around the
#: loss peak of a strike. The dashpot's relaxation time b / (k1 + kc) is 0.74-74 ms at the default
#: stiffnesses (k1 + kc = 6750 N/m), on both sides of the strikes' 20-60 ms contacts (docs/plate.md).
FOAM_CLASS_SETS: dict[str, tuple[float, ...]] = {
    "nine": tuple(round(5.0 * 100.0 ** (k / 8), 2) for k in range(9)),
}
FOAM_CLASS_SETS["three"] = FOAM_CLASS_SETS["nine"][0::4]

INTEGRATORS = ("implicitfast", "implicit", "discrete", "Euler", "RK4")


def _kind_defaults(table: str) -> dict[str, Any]:
    """The defaults of every channel kind's fields of ``table`` (``"sensors"``, ``"noise"``), kinds
    in registry order, each kind's fields in its own order."""
    return {f.key: f.default_value() for k in CHANNEL_KINDS for f in k.spec_fields(table)}


#: Every default, in spec-file layout. ``morphologies/uniform.toml`` mirrors this table.
DEFAULTS: dict[str, dict[str, Any]] = {
    # The paper gives the robot's layout (17 hinges C2 ... C18 in the sagittal plane, an angle
    # limiter per joint, one dorsal tendon through a ceramic bush per joint to C6, the MMS101 at
    # the beak's tip) but no dimension or mass, and the RobOstrich's own papers were not found
    # beyond their abstracts (codesign/parts/data/structure.toml). So every length and angle
    # here is an assumption ("assumed"); the masses are the vertebra and the head that the
    # hardware module builds (codesign/parts/data/; tests/parts/test_hardware.py keeps them equal).
    "geometry": {
        # Assumed: 17 x 50 mm = 0.85 m, an ostrich's neck (about a metre) on a light robot.
        "link_length_m": 0.05,  # per vertebra, scalar or 17 values (cranial first)
        # 28.4 g, the vertebra as built for the default design: its structure 10 g (3D-printed
        # vertebra, aluminium limiter and T-bracket, key, bush; assumed), the MK08 brake 15 g
        # (assumed), the AS5600 board 2 g (assumed) and magnet 0.53 g (derived), two silicone
        # pads 0.87 g (8 x 8 mm discs of the default design's mapping). No springs: they come
        # with ligaments only, sized by their rates (0-2.2 g on paper_best); a build adds them.
        "link_mass_kg": 0.0284,  # per vertebra, scalar or 17 values
        "link_radius_m": 0.012,  # assumed; also the pads' end plate (parts/data/pads.toml)
        "head_length_m": 0.08,  # assumed
        # 33 g: the head's structure 30 g (assumed) and the MMS101 3 g (datasheet); the beak's
        # 4 g (assumed) are the model's beak and tip geoms (codesign/sim/model.py), not in here.
        "head_mass_kg": 0.033,
        "head_pitch_deg": -30.0,  # assumed; head axis relative to the C2 vertebra, negative = down
        "beak_length_m": 0.06,  # assumed
        "beak_tip_radius_m": 0.006,  # assumed; the MMS101 at the tip is 9.6 mm across (datasheet)
        "base_height_m": 1.0,  # assumed; base joint (C18) above the ground
        "base_pitch_deg": -45.0,  # assumed; direction of the straight neck at the base; < 0 points down
        # The limiter exists (paper SI: aluminium, CNC); its range is not given: assumed.
        "joint_range_deg": [-25.0, 25.0],  # angle limiter, a pair or 17 pairs
        "tendon_offset_m": 0.015,  # assumed; dorsal distance of the tendon bushes from the joint axes
    },
    "tendon": {
        # R of eq. ``input``, assumed. The paper calls R the pulley's diameter; u = A R is the tendon
        # wound for a motor angle A (rad) only with R a radius, which the model takes.
        "pulley_radius_m": 0.01,
        "end_vertebra": "C6",  # paper; the tendon's endpoint; joints from the base to it are driven
        # The AK80-6's position loop as seen at the tendon: no gains given, assumed. With the
        # spool's mass: a 101 Hz servo mode (far above the pecking), damping ratio 0.95.
        "servo_stiffness_N_per_m": 2.0e4,
        "servo_damping_Ns_per_m": 60.0,
        "spool_mass_kg": 0.05,  # assumed; moving mass of the tendon end at the motor
    },
    "joints": {
        "layout": "uniform",  # uniform | two_region | three_region | per_joint | custom
        "stiffness_Nm_per_rad": 0.633,
        "damping_Nms_per_rad": 0.0935,
        "friction_Nm": 0.0,  # Coulomb friction torque (a brake), scalar or 17 values; any layout
    },
    "ligaments": {
        "enabled": False,
        "first_stiffness_N_per_m": 200.0,  # the cranial-most ligament (spanning C2)
        "ratio": 1.2,  # stiffness ratio between neighbours, toward the base
        "damping_Ns_per_m": 0.0,
        "lever_arm_m": 0.015,  # dorsal offset of the ligament attachments
        "gravity_compensation": 0.5,  # share of the gravity torque at the straight posture
        "stiffness_N_per_m": "geometric",  # or 17 values [N/m], C2 first, replacing first * ratio**k
    },
    "input": {
        "amplitude_deg": 90.0,  # A of eq. ``input``, motor angle amplitude
        "period_s": 1.0,  # T
        # Dr; negative pays the tendon out. Assumption (the paper gives no value). At +10 mm the
        # uniform paper bodies would strike after T/4, as the paper's haptic memory assumes, but the
        # default design (ligaments) would no longer reach the plate (docs/plate.md).
        "drift_m": -0.005,
    },
    "environment": {
        "plate_x_m": 0.3,  # plate centre, horizontal distance from the base joint
        "plate_z_m": 0.12,  # height of the plate's top surface above the ground (at rest)
        "plate_pitch_deg": 0.0,
        "plate_half_size_m": [0.5, 0.1, 0.04],
        "contact_model": "foam",  # foam | paper (the paper's MuJoCo soft contact)
        "class_set": "nine",  # nine | three | custom
        # The foam plate (contact_model = "foam"; docs/plate.md has the sources and sensitivities).
        # Static stiffness [N/m] of every class. Assumption: soft polyurethane foam under a hard
        # silicone sheet that spreads the beak's load; ASTM D3574's indentation test (323 cm2
        # foot, 100 mm block) gives 2-9 N/mm for soft to firm seating foam (IFD 25 % of 45-200 N
        # at 25 mm; typical values recalled, no stored source); a 50 x 50 mm sheet on a 50 mm
        # block scales that to 0.3-1.4 N/mm.
        "plate_stiffness_N_per_m": 1500.0,
        # Instantaneous / static stiffness of the standard linear solid (dashpot locked).
        # Assumption: flexible PU foams stiffen 2-4x from quasi-static to impact rates (recalled).
        "plate_instant_stiffness_ratio": 3.0,
        # The top sheet and nylon moving with the beak (assumption: 10 g, a 50 x 50 x 4 mm
        # silicone sheet of specific gravity 1.1 weighs 11 g).
        "plate_surface_mass_kg": 0.01,
        # The foam's moving mass between sheet and mount (assumption: 5 g).
        "plate_foam_mass_kg": 0.005,
        # The beak tip on the sheet: Hertz contact of the 6 mm tip on silicone rubber (E about
        # 2 MPa): 2 E* sqrt(R d) = 10-20 N/mm at d = 1-3 mm; reached over plate_contact_width_m
        # (stiffness rising with indentation like Hertz's, no force step at first touch).
        "plate_contact_stiffness_N_per_m": 2.0e4,
        "plate_contact_width_m": 0.002,
        # The paper's contact (contact_model = "paper"): solref direct form (-stiffness, -damping)
        "contact_stiffness_per_s2": 2.0e5,
        "friction": 0.8,
    },
    "sensors": {
        "channels": [k.name for k in CHANNEL_KINDS if k.recorded_by_default],
        "sampling_rate_Hz": 700.0,
        "bits": 12,
        # Every channel kind's fields (codesign.design.channels: their defaults and sources).
        **_kind_defaults("sensors"),
    },
    # The robot's sensing and disturbances (codesign.sim.noise). Off, the recording is the paper's
    # idealized simulation: exact channels quantized to [sensors] bits over their ranges.
    "noise": {
        "enabled": True,
        "seed": 0,  # common random numbers: draws depend on (seed, class, initial state, period) only
        # Every channel kind's sensor model and signal path (codesign.design.channels).
        **_kind_defaults("noise"),
        # Motor (AK80-6): the paper gives no tracking accuracy. Assumptions, kept as parameters
        # (their sensitivity: studies/noise/motor_sensitivity.toml), linearly interpolated between
        # period boundaries: 1 % RMS of A (0.9 deg at A = 90 deg: a position servo's tracking
        # error under the tendon's changing load, of the order of a degree) and 1 ms RMS timing
        # (one period of a 1 kHz command loop over the motor's CAN bus).
        "motor_amplitude_rms": 0.01,  # relative to A
        "motor_timing_rms_s": 0.001,
        "motor_drift_rms_m": 0.0,  # per-period change of Dr [m]
        # A plate on a turntable is never placed twice the same: per-period height offset [m].
        "plate_height_rms_m": 0.0,  # assumption (off)
    },
    "acquisition": {
        "n_initial_states": 4,
        "n_periods": WASHOUT_PERIODS + 4,
        "n_washout": WASHOUT_PERIODS,
        "initial_angle_spread_deg": 5.0,  # initial joint angles uniform in +-spread
        "seed": 0,
        # Physics steps per sample: timestep = 1 / (f_s * substeps). 4 (357 us): on the foam plate
        # every score of the five paper bodies is within the spread of 16 (docs/convergence.md).
        "substeps": 4,
        "integrator": "implicitfast",
        # 0: a fixed washout of n_washout periods. > 0: adaptive, n_washout is the cap: the washout
        # ends once the stroboscopic state changes by at most this share of its scale in a period
        # (codesign.sim.simulate.washout_converged).
        "washout_tolerance": 0.0,
    },
}

_TOP_KEYS = ("name", "description", *DEFAULTS)

#: The embedded default design (``codesign simulate`` with no file), identical to
#: ``morphologies/paper_best.toml``: the paper's design principle, a cranial region (C2-C5)
#: half as stiff and damped as the caudal one at the best fixed value, with ligaments.
PAPER_BEST: dict[str, Any] = {
    "name": "paper_best",
    "description": "Flexible cranial region, caudal at the best fixed value, ligaments on",
    "joints": {
        "layout": "two_region",
        "regions": {
            "caudal": {"stiffness_Nm_per_rad": 0.633, "damping_Nms_per_rad": 0.0935},
            "cranial": {"relative_to": "caudal", "stiffness_ratio": 0.5, "damping_ratio": 0.5},
        },
    },
    "ligaments": {
        "enabled": True,
        "first_stiffness_N_per_m": 200.0,
        "ratio": 1.2,
        "gravity_compensation": 0.5,
    },
}


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class Geometry:
    """Neck geometry. Per-joint tuples are cranial first (C2 ... C18); lengths in m, masses in
    kg, angles in deg. ``base_pitch_deg`` is the direction of the straight neck at the base."""

    link_length_m: tuple[float, ...]
    link_mass_kg: tuple[float, ...]
    link_radius_m: float
    head_length_m: float
    head_mass_kg: float
    head_pitch_deg: float
    beak_length_m: float
    beak_tip_radius_m: float
    base_height_m: float
    base_pitch_deg: float
    joint_range_deg: tuple[tuple[float, float], ...]
    tendon_offset_m: float

    @property
    def neck_length_m(self) -> float:
        return float(sum(self.link_length_m))


@dataclass(frozen=True)
class Tendon:
    """The single dorsal tendon from the motor pulley to ``end_vertebra``; a rope that only
    pulls. The motor is a stiff position servo on the tendon end [N/m, Ns/m]."""

    pulley_radius_m: float
    end_vertebra: str
    servo_stiffness_N_per_m: float
    servo_damping_Ns_per_m: float
    spool_mass_kg: float

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Joints the tendon crosses: from ``end_vertebra`` to the base (C18)."""
        return JOINT_NAMES[JOINT_NAMES.index(self.end_vertebra) :]


@dataclass(frozen=True)
class Viscoelasticity:
    """Joint stiffness [Nm/rad] and damping [Nms/rad], resolved per joint (cranial first).

    ``layout`` and ``regions`` record how the file gave them; ``regions`` maps a region name to
    its joints. ``friction_Nm`` is a Coulomb friction torque per joint [Nm] (a friction brake,
    MuJoCo's joint ``frictionloss``), given at the top level whatever the layout; default 0."""

    stiffness_Nm_per_rad: tuple[float, ...]
    damping_Nms_per_rad: tuple[float, ...]
    layout: str
    regions: Mapping[str, tuple[str, ...]]
    friction_Nm: tuple[float, ...] = (0.0,) * N_JOINTS


@dataclass(frozen=True)
class Ligaments:
    """Lig. elasticum: tension-only springs between adjacent vertebrae on the dorsal side.

    Ligament k spans joint ``JOINT_NAMES[k]``; its stiffness is
    ``first_stiffness_N_per_m * ratio**k`` [N/m], rising toward the base, unless the file lists
    17 values (``stiffness_N_per_m``, e.g. the springs of a build sheet). Pretension makes each
    carry ``gravity_compensation`` of the gravity torque at its joint at the straight posture.
    The rotational stiffness it adds is about ``k * lever_arm_m**2`` [Nm/rad]."""

    enabled: bool
    first_stiffness_N_per_m: float
    ratio: float
    damping_Ns_per_m: float
    lever_arm_m: float
    gravity_compensation: float
    listed_stiffness_N_per_m: tuple[float, ...] | None = None

    @property
    def stiffness_N_per_m(self) -> tuple[float, ...]:
        if self.listed_stiffness_N_per_m is not None:
            return self.listed_stiffness_N_per_m
        return tuple(self.first_stiffness_N_per_m * self.ratio**k for k in range(N_JOINTS))


@dataclass(frozen=True)
class Input:
    """Tendon input of eq. ``input``, u(t) = A R cos(2 pi t / T) + Dr [m]."""

    amplitude_deg: float
    period_s: float
    drift_m: float


@dataclass(frozen=True)
class Environment:
    """The plate and its classes.

    ``contact_model = "foam"``: the pecked object as a body, a standard linear solid in physical
    units whatever strikes it: static stiffness ``plate_stiffness_N_per_m`` [N/m] and
    instantaneous stiffness ``plate_instant_stiffness_ratio`` times that, the same for every
    class, and one dashpot ``plate_damping_Ns_per_m`` [N s/m] per class; the beak meets its
    top sheet (``plate_surface_mass_kg`` [kg]) through a local contact of
    ``plate_contact_stiffness_N_per_m`` [N/m] reached over ``plate_contact_width_m`` [m].
    ``contact_model = "paper"``: MuJoCo's direct solref form, one stiffness
    ``contact_stiffness_per_s2`` [1/s^2] for every class and one damping
    ``contact_damping_per_s`` [1/s] per class (mass-normalised: the force depends on the
    striking body). ``class_damping`` is the chosen model's per-class list."""

    plate_x_m: float
    plate_z_m: float
    plate_pitch_deg: float
    plate_half_size_m: tuple[float, float, float]
    contact_model: str
    class_set: str
    plate_damping_Ns_per_m: tuple[float, ...]
    plate_stiffness_N_per_m: float
    plate_instant_stiffness_ratio: float
    plate_surface_mass_kg: float
    plate_foam_mass_kg: float
    plate_contact_stiffness_N_per_m: float
    plate_contact_width_m: float
    contact_stiffness_per_s2: float
    contact_damping_per_s: tuple[float, ...]
    friction: float

    @property
    def class_damping(self) -> tuple[float, ...]:
        """Per-class damping of the chosen model: [N s/m] (foam) or [1/s] (paper)."""
        return self.plate_damping_Ns_per_m if self.contact_model == "foam" else self.contact_damping_per_s

    @property
    def class_damping_key(self) -> str:
        """The spec key of :attr:`class_damping` (``class_set = "custom"`` gives it)."""
        return CLASS_DAMPING_KEYS[self.contact_model]

    @property
    def class_damping_unit(self) -> str:
        return "N s/m" if self.contact_model == "foam" else "1/s"

    @property
    def n_classes(self) -> int:
        return len(self.class_damping)

    @property
    def plate_series_stiffness_N_per_m(self) -> tuple[float, float]:
        """The foam's two springs [N/m]: ``k1`` (beside the dashpot, to the mount) and ``kc`` (in
        series, under the sheet). Static stiffness k1 kc / (k1 + kc) = ``plate_stiffness_N_per_m``;
        with the dashpot locked, kc = ``plate_instant_stiffness_ratio`` times it."""
        ks, ratio = self.plate_stiffness_N_per_m, self.plate_instant_stiffness_ratio
        kc = ratio * ks
        return ks * kc / (kc - ks), kc


#: The per-class damping key of each contact model.
CLASS_DAMPING_KEYS = {"foam": "plate_damping_Ns_per_m", "paper": "contact_damping_per_s"}


@dataclass(frozen=True)
class Sensors:
    """Recorded channels, sampling rate [Hz] and quantization (``bits`` over each channel's
    declared range; values outside saturate).

    ``kind_values``: every channel kind's ``[sensors]`` fields (``ChannelKind.sensor_fields``,
    e.g. each channel's quantizer range [spec unit]), by their TOML key, in file order; see
    :func:`table_fields` for the table as a file holds it.

    Why a mapping and not one attribute per field: the fields are the channel kinds' data
    (:mod:`codesign.design.channels`), so that a new kind adds its fields there and nowhere here;
    attributes generated from the registry would be invisible to a type checker. The values are
    what the kinds' :class:`~codesign.design.channels.SpecField` forms read: a float, an int, a
    pair or a tuple of floats. Not part of the hash (a dict); equality compares it."""

    channels: tuple[str, ...]
    sampling_rate_Hz: float
    bits: int
    kind_values: Mapping[str, Any] = field(hash=False)

    @property
    def channel_names(self) -> tuple[str, ...]:
        """The recorded channels, in recording order (:func:`codesign.design.channels.channel_names`)."""
        return channel_names(self.channels)


@dataclass(frozen=True)
class Noise:
    """The robot's sensing and disturbance model (see :mod:`codesign.sim.noise`).

    Sensors: each channel gets a random-walk bias (``*_bias_drift_*_per_sqrt_s``) and white
    noise (RMS), saturates at its range and is quantized to its resolution, in that order, like
    a real sensor and its ADC, in its kind's spec unit (deg in the spec, rad in the data for
    an angle). A kind's sensor may have its own signal path at physics-step resolution before
    that (:data:`codesign.sim.noise.STEP_SENSORS`). Those fields are the channel kinds'
    (``ChannelKind.noise_fields``), held in ``kind_values`` by TOML key (a mapping for the
    reasons :class:`Sensors` gives). Actuation:
    at every period boundary the motor's amplitude (relative RMS), timing [s] and drift [m] take
    new values, linearly interpolated in between (a continuous command). Environment: the
    plate's height [m] changes per period. Every draw depends on ``seed``, the plate class, the
    initial state and the period only (common random numbers), never on the design.
    ``enabled = False``: the paper's idealized sensors (``[sensors]`` bits over their ranges, the
    exact channels, no signal path) and an exact input."""

    enabled: bool
    seed: int
    kind_values: Mapping[str, Any] = field(hash=False)
    motor_amplitude_rms: float
    motor_timing_rms_s: float
    motor_drift_rms_m: float
    plate_height_rms_m: float

    @property
    def moves_plate(self) -> bool:
        return self.enabled and self.plate_height_rms_m > 0


@dataclass(frozen=True)
class Acquisition:
    """How many initial neck states and pecking periods to record, and the integrator.
    ``n_washout`` first periods are simulated and discarded."""

    n_initial_states: int
    n_periods: int
    n_washout: int
    initial_angle_spread_deg: float
    seed: int
    substeps: int
    integrator: str
    #: 0: the washout is ``n_washout`` periods. > 0: adaptive, at most ``n_washout`` periods, ended
    #: once the stroboscopic state has converged to this relative tolerance
    #: (:func:`codesign.sim.simulate.washout_converged`).
    washout_tolerance: float = 0.0


@dataclass(frozen=True)
class Morphology:
    """A whole, validated design; two are equal when their name and physics are.

    ``raw`` is the merged spec dictionary it was built from (file layout), so a changed design
    can be validated again: :func:`codesign.design.changes.with_changes`."""

    name: str
    description: str = field(compare=False)  # metadata: equality compares the physics
    source: str = field(compare=False)
    geometry: Geometry
    tendon: Tendon
    joints: Viscoelasticity
    ligaments: Ligaments
    input: Input
    environment: Environment
    sensors: Sensors
    acquisition: Acquisition
    noise: Noise
    raw: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @property
    def timestep_s(self) -> float:
        return 1.0 / (self.sensors.sampling_rate_Hz * self.acquisition.substeps)

    @property
    def samples_per_period(self) -> int:
        return int(round(self.input.period_s * self.sensors.sampling_rate_Hz))


# --------------------------------------------------------------------------- parsing helpers


def read_number(
    source: str,
    field: str,
    value: Any,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    low: float | None = None,
    high: float | None = None,
    unit: str | None = None,
) -> float:
    """``value`` as a finite float within the bounds given; else a SpecError naming ``source``
    and ``field`` (e.g. ``"FILE: input.period_s = 0.0: expected a number > 0"``, or with
    ``high`` alone ``"FILE: geometry.link_mass_kg = 1e+30: expected a number > 0 and <= 1 [kg]"``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(source, field, value, "expected a finite number")
    if positive and value <= 0:
        raise SpecError(source, field, value, "expected a number > 0")
    if nonnegative and value < 0:
        raise SpecError(source, field, value, "expected a number >= 0")
    if low is not None and value < low or high is not None and value > high:
        in_unit = f" [{unit}]" if unit else ""
        if low is None and high is not None:
            above = "> 0 and " if positive else ">= 0 and " if nonnegative else ""
            raise SpecError(source, field, value, f"expected a number {above}<= {high:g}{in_unit}")
        raise SpecError(source, field, value, f"expected a number in [{low}, {high}]{in_unit}")
    return float(value)


def read_integer(source: str, field: str, value: Any, *, low: int, high: int | None = None) -> int:
    """``value`` as an integer >= ``low`` (and <= ``high``); else a SpecError naming ``source``
    and ``field``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(source, field, value, "expected an integer")
    if value < low or (high is not None and value > high):
        upper = f" and <= {high}" if high else ""
        raise SpecError(source, field, value, f"expected an integer >= {low}{upper}")
    return value


class _Reader:
    """Reads one table of a spec, checking names, types and bounds as it goes."""

    def __init__(self, source: str, path: str, table: Any, given: Mapping[str, Any] | None = None) -> None:
        self.source = source
        self.path = path
        if not isinstance(table, Mapping):
            raise SpecError(source, path, table, "expected a table")
        self.table = table
        # The keys the file itself gave (``table`` may hold defaults merged in).
        self.given: Mapping[str, Any] = table if given is None else given

    def field(self, key: str) -> str:
        """The field path of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, value: object, allowed: str) -> SpecError:
        return SpecError(self.source, self.field(key), value, allowed)

    def check_keys(self, allowed: Sequence[str]) -> None:
        for key in self.table:
            if key not in allowed:
                raise self.fail(key, self.table[key], f"unknown key; allowed: {', '.join(allowed)}")

    def number(
        self,
        key: str,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        low: float | None = None,
        high: float | None = None,
        value: Any = None,
        label: str | None = None,
        unit: str | None = None,
    ) -> float:
        v = self.table[key] if value is None else value
        name = key if label is None else label
        return read_number(
            self.source, self.field(name), v, positive=positive, nonnegative=nonnegative, low=low, high=high,
            unit=unit,
        )  # fmt: skip

    def integer(self, key: str, *, low: int, high: int | None = None) -> int:
        return read_integer(self.source, self.field(key), self.table[key], low=low, high=high)

    def string(self, key: str, choices: Sequence[str] | None = None) -> str:
        v = self.table[key]
        if not isinstance(v, str):
            raise self.fail(key, v, "expected a string")
        if choices is not None and v not in choices:
            raise self.fail(key, v, f"expected one of: {', '.join(choices)}")
        return v

    def boolean(self, key: str) -> bool:
        v = self.table[key]
        if not isinstance(v, bool):
            raise self.fail(key, v, "expected true or false")
        return v

    def per_joint(self, key: str, **bounds: Any) -> tuple[float, ...]:
        """A scalar (same for every joint) or a list of 17 numbers, cranial first."""
        v = self.table[key]
        if isinstance(v, list):
            if len(v) != N_JOINTS:
                raise self.fail(key, v, f"expected a number or a list of {N_JOINTS} numbers (C2 ... C18)")
            return tuple(self.number(key, value=x, label=f"{key}[{i}]", **bounds) for i, x in enumerate(v))
        return (self.number(key, **bounds),) * N_JOINTS

    def numbers(self, key: str, n: int, allowed: str, **bounds: Any) -> tuple[float, ...]:
        """A list of exactly ``n`` numbers; ``allowed`` is the message for anything else."""
        v = self.table[key]
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(key, v, allowed)
        return tuple(self.number(key, value=x, label=f"{key}[{i}]", **bounds) for i, x in enumerate(v))

    def interval(
        self, key: str, value: Any = None, label: str | None = None, *, bound: float | None = None,
        unit: str | None = None,
    ) -> tuple[float, float]:  # fmt: skip
        """A pair [min, max], min < max, within [-bound, bound] [unit] where ``bound`` is given."""
        v = self.table[key] if value is None else value
        name = key if label is None else label
        if not isinstance(v, list) or len(v) != 2:
            raise self.fail(name, v, "expected a pair [min, max]")
        lo = self.number(key, value=v[0], label=f"{name}[0]")
        hi = self.number(key, value=v[1], label=f"{name}[1]")
        if lo >= hi:
            raise self.fail(name, v, "expected min < max")
        if bound is not None and (lo < -bound or hi > bound):
            raise self.fail(name, v, f"expected a pair within [-{bound:g}, {bound:g}] [{unit}]")
        return lo, hi


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Return ``base`` updated by ``override``, tables merged recursively (inputs untouched)."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --------------------------------------------------------------------------- sections


def _geometry(r: _Reader) -> Geometry:
    r.check_keys(list(DEFAULTS["geometry"]))
    ranges = r.table["joint_range_deg"]
    if isinstance(ranges, list) and ranges and all(isinstance(x, list) for x in ranges):
        if len(ranges) != N_JOINTS:
            raise r.fail("joint_range_deg", ranges, f"expected a pair or {N_JOINTS} pairs (C2 ... C18)")
        joint_range = tuple(
            r.interval("joint_range_deg", value=x, label=f"joint_range_deg[{i}]")
            for i, x in enumerate(ranges)
        )
    else:
        joint_range = (r.interval("joint_range_deg"),) * N_JOINTS
    for i, (lo, hi) in enumerate(joint_range):
        if not lo <= 0.0 <= hi or lo < -90 or hi > 90:
            raise r.fail(f"joint_range_deg[{i}]", [lo, hi], "expected -90 <= min <= 0 <= max <= 90 deg")
    return Geometry(
        link_length_m=r.per_joint("link_length_m", positive=True, high=MAX_LINK_LENGTH_M, unit="m"),
        link_mass_kg=r.per_joint("link_mass_kg", positive=True, high=MAX_LINK_MASS_KG, unit="kg"),
        link_radius_m=_bounded(r, "link_radius_m", MAX_SECTION_M, "m"),
        head_length_m=_bounded(r, "head_length_m", MAX_HEAD_LENGTH_M, "m"),
        head_mass_kg=_bounded(r, "head_mass_kg", MAX_HEAD_MASS_KG, "kg"),
        head_pitch_deg=r.number("head_pitch_deg", low=-180.0, high=180.0),
        beak_length_m=_bounded(r, "beak_length_m", MAX_HEAD_LENGTH_M, "m"),
        beak_tip_radius_m=_bounded(r, "beak_tip_radius_m", MAX_SECTION_M, "m"),
        base_height_m=_bounded(r, "base_height_m", MAX_REACH_M, "m"),
        base_pitch_deg=r.number("base_pitch_deg", low=-90.0, high=90.0),
        joint_range_deg=joint_range,
        tendon_offset_m=_bounded(r, "tendon_offset_m", MAX_SECTION_M, "m"),
    )


def _tendon(r: _Reader) -> Tendon:
    r.check_keys(list(DEFAULTS["tendon"]))
    return Tendon(
        pulley_radius_m=_bounded(r, "pulley_radius_m", MAX_PULLEY_RADIUS_M, "m"),
        end_vertebra=r.string("end_vertebra", JOINT_NAMES),
        servo_stiffness_N_per_m=_bounded(r, "servo_stiffness_N_per_m", MAX_SERVO_STIFFNESS_N_PER_M, "N/m"),
        servo_damping_Ns_per_m=_bounded(
            r, "servo_damping_Ns_per_m", MAX_SERVO_DAMPING_NS_PER_M, "Ns/m", positive=False
        ),
        spool_mass_kg=_bounded(r, "spool_mass_kg", MAX_SPOOL_MASS_KG, "kg"),
    )


_QUANTITIES = (("stiffness", "stiffness_Nm_per_rad"), ("damping", "damping_Nms_per_rad"))
#: Each quantity's upper bound and unit.
_JOINT_BOUNDS = {
    "stiffness": (MAX_JOINT_STIFFNESS_NM_PER_RAD, "Nm/rad"),
    "damping": (MAX_JOINT_DAMPING_NMS_PER_RAD, "Nms/rad"),
}


def _joint_list(r: _Reader, key: str, value: Any) -> tuple[str, ...]:
    """Joint names of a region: a list of names or a range string such as "C2-C5"."""
    if isinstance(value, str) and "-" in value:
        first, _, last = value.partition("-")
        if first in JOINT_NAMES and last in JOINT_NAMES:
            i, j = JOINT_NAMES.index(first), JOINT_NAMES.index(last)
            if i <= j:
                return JOINT_NAMES[i : j + 1]
        raise r.fail(key, value, 'expected a range "Ca-Cb" of joint names C2 ... C18, cranial first')
    if not isinstance(value, list) or not value or any(x not in JOINT_NAMES for x in value):
        raise r.fail(key, value, 'expected a list of joint names C2 ... C18 or a range such as "C2-C5"')
    if len(set(value)) != len(value):
        raise r.fail(key, value, "expected each joint once")
    return tuple(value)


def _joints(r: _Reader) -> Viscoelasticity:
    r.check_keys(["layout", "stiffness_Nm_per_rad", "damping_Nms_per_rad", "friction_Nm", "regions"])
    layouts = (*REGION_LAYOUTS, "per_joint", "custom")
    layout = r.string("layout", layouts)
    friction = r.per_joint("friction_Nm", nonnegative=True, high=MAX_JOINT_FRICTION_NM, unit="Nm")
    if layout in ("uniform", "per_joint"):
        return _joints_without_regions(r, layout, friction)
    for key in ("stiffness_Nm_per_rad", "damping_Nms_per_rad"):
        # Defaults sit at the top level; with regions the values belong to the regions.
        if key in r.given:
            raise r.fail(key, r.table[key], f"not allowed with layout {layout!r}; give it per region")
    if "regions" not in r.table:
        raise r.fail("regions", None, f"layout {layout!r} needs [joints.regions.<name>] tables")
    regions_r = _Reader(r.source, f"{r.path}.regions", r.table["regions"])
    if layout in REGION_LAYOUTS:
        _check_region_names(regions_r, layout)
    region_joints, readers = _region_readers(regions_r, layout)
    owner = _region_of_each_joint(regions_r, region_joints, readers)
    values = _region_values(readers)
    stiff = tuple(values["stiffness"][owner[j]] for j in JOINT_NAMES)
    damp = tuple(values["damping"][owner[j]] for j in JOINT_NAMES)
    return Viscoelasticity(stiff, damp, layout, dict(region_joints), friction)


def _joints_without_regions(r: _Reader, layout: str, friction: tuple[float, ...]) -> Viscoelasticity:
    """The joints of layout ``uniform`` (one value each) or ``per_joint`` (one per joint or a list)."""
    if "regions" in r.table:
        raise r.fail("regions", r.table["regions"], f"not allowed with layout {layout!r}")
    stiff = r.per_joint(
        "stiffness_Nm_per_rad", positive=True, high=MAX_JOINT_STIFFNESS_NM_PER_RAD, unit="Nm/rad"
    )
    damp = r.per_joint(
        "damping_Nms_per_rad", positive=True, high=MAX_JOINT_DAMPING_NMS_PER_RAD, unit="Nms/rad"
    )
    if layout == "uniform" and (len(set(stiff)) > 1 or len(set(damp)) > 1):
        raise r.fail("layout", layout, 'per-joint lists need layout = "per_joint"')
    regions = REGION_LAYOUTS["uniform"] if layout == "uniform" else {n: (n,) for n in JOINT_NAMES}
    return Viscoelasticity(stiff, damp, layout, regions, friction)


def _check_region_names(regions_r: _Reader, layout: str) -> None:
    """A named layout's regions (``REGION_LAYOUTS``): each of them given, no other."""
    expected = REGION_LAYOUTS[layout]
    for name in regions_r.table:
        if name not in expected:
            raise regions_r.fail(
                name,
                regions_r.table[name],
                f"unknown region for layout {layout!r}; allowed: {', '.join(expected)}",
            )
    for name in expected:
        if name not in regions_r.table:
            raise regions_r.fail(name, None, f"layout {layout!r} needs region {name!r}")


def _region_readers(regions_r: _Reader, layout: str) -> tuple[dict[str, tuple[str, ...]], dict[str, _Reader]]:
    """Each region's joints (given, or the named layout's) and a reader of its table."""
    region_joints: dict[str, tuple[str, ...]] = {}
    readers: dict[str, _Reader] = {}
    for name, table in regions_r.table.items():
        rr = _Reader(regions_r.source, f"{regions_r.path}.{name}", table)
        rr.check_keys(
            [
                "joints",
                "relative_to",
                "stiffness_Nm_per_rad",
                "damping_Nms_per_rad",
                "stiffness_ratio",
                "damping_ratio",
            ]
        )
        if "joints" in rr.table:
            region_joints[name] = _joint_list(rr, "joints", rr.table["joints"])
        elif layout in REGION_LAYOUTS:
            region_joints[name] = REGION_LAYOUTS[layout][name]
        else:
            raise rr.fail("joints", None, 'a custom region needs its joints, e.g. "C2-C5"')
        readers[name] = rr
    return region_joints, readers


def _region_of_each_joint(
    regions_r: _Reader, region_joints: dict[str, tuple[str, ...]], readers: dict[str, _Reader]
) -> dict[str, str]:
    """The region of each joint; the regions must partition the 17 joints."""
    owner: dict[str, str] = {}
    for name, joints in region_joints.items():
        for j in joints:
            if j in owner:
                raise readers[name].fail(
                    "joints",
                    list(joints),
                    f"joint {j} is also in region {owner[j]!r}; regions must partition C2 ... C18",
                )
            owner[j] = name
    missing = [j for j in JOINT_NAMES if j not in owner]
    if missing:
        raise SpecError(
            regions_r.source,
            regions_r.path,
            sorted(region_joints),
            f"regions must partition C2 ... C18; no region holds {', '.join(missing)}",
        )
    return owner


def _region_values(readers: dict[str, _Reader]) -> dict[str, dict[str, float]]:
    """Each quantity's value per region (``values[q][region]``, in the unit of ``_JOINT_BOUNDS``):
    absolute, or a ratio of another region's absolute value (ratios do not chain)."""
    values: dict[str, dict[str, float]] = {q: {} for q, _ in _QUANTITIES}
    ratios: dict[str, dict[str, tuple[float, str]]] = {q: {} for q, _ in _QUANTITIES}
    for name, rr in readers.items():
        base = rr.string("relative_to", list(readers)) if "relative_to" in rr.table else None
        if base == name:
            raise rr.fail("relative_to", base, "expected another region")
        for q, key in _QUANTITIES:
            has_abs, has_ratio = key in rr.table, f"{q}_ratio" in rr.table
            if has_abs == has_ratio:
                raise rr.fail(
                    key,
                    rr.table.get(key, rr.table.get(f"{q}_ratio")),
                    f"give exactly one of {key} or {q}_ratio",
                )
            if has_abs:
                high, unit = _JOINT_BOUNDS[q]
                values[q][name] = rr.number(key, positive=True, high=high, unit=unit)
            else:
                ratio = rr.number(f"{q}_ratio", positive=True)
                if base is None:
                    raise rr.fail(
                        f"{q}_ratio", ratio, "a ratio needs relative_to = <a region with an absolute value>"
                    )
                ratios[q][name] = (ratio, base)
    for q, key in _QUANTITIES:
        for name, (ratio, base) in ratios[q].items():
            if base not in values[q]:
                raise readers[name].fail(
                    "relative_to", base, f"region {base!r} must give {key} itself (ratios do not chain)"
                )
            values[q][name] = ratio * values[q][base]
            high, unit = _JOINT_BOUNDS[q]
            if values[q][name] > high:
                raise readers[name].fail(
                    f"{q}_ratio", ratio, f"expected {q}_ratio x region {base!r}'s {key} <= {high:g} [{unit}]"
                )
    return values


def _ligaments(r: _Reader) -> Ligaments:
    r.check_keys(list(DEFAULTS["ligaments"]))
    listed = r.table["stiffness_N_per_m"]
    if listed != "geometric" and not (isinstance(listed, list) and len(listed) == N_JOINTS):
        raise r.fail(
            "stiffness_N_per_m", listed, f'expected "geometric" or a list of {N_JOINTS} numbers > 0 [N/m]'
        )
    high = MAX_LIGAMENT_STIFFNESS_N_PER_M
    first = _bounded(r, "first_stiffness_N_per_m", high, "N/m")
    ratio = r.number("ratio", positive=True)
    # C18's ligament, first x ratio^16, compared without computing a power that may overflow.
    if listed == "geometric" and ratio > (high / first) ** (1.0 / (N_JOINTS - 1)):
        raise r.fail("ratio", ratio, f"expected first_stiffness_N_per_m x ratio^16 (C18's) <= {high:g} [N/m]")
    return Ligaments(
        enabled=r.boolean("enabled"),
        first_stiffness_N_per_m=first,
        ratio=ratio,
        damping_Ns_per_m=_bounded(
            r, "damping_Ns_per_m", MAX_LIGAMENT_DAMPING_NS_PER_M, "Ns/m", positive=False
        ),
        lever_arm_m=_bounded(r, "lever_arm_m", MAX_SECTION_M, "m"),
        gravity_compensation=r.number("gravity_compensation", low=0.0, high=2.0),
        listed_stiffness_N_per_m=None
        if listed == "geometric"
        else r.per_joint("stiffness_N_per_m", positive=True, high=high, unit="N/m"),
    )


def _bounded(r: _Reader, key: str, high: float, unit: str, *, positive: bool = True) -> float:
    """A number in (0, high] (``positive``) or [0, high] [unit]: the lower bound's message
    first (unchanged), then the upper bound's."""
    return r.number(key, positive=positive, nonnegative=not positive, high=high, unit=unit)


def _input(r: _Reader) -> Input:
    r.check_keys(list(DEFAULTS["input"]))
    return Input(
        amplitude_deg=_bounded(r, "amplitude_deg", MAX_AMPLITUDE_DEG, "deg", positive=False),
        period_s=_bounded(r, "period_s", MAX_PERIOD_S, "s"),
        drift_m=r.number("drift_m", low=-MAX_DRIFT_M, high=MAX_DRIFT_M, unit="m"),
    )


def _class_damping(r: _Reader, model: str, class_set: str) -> tuple[float, ...]:
    """The per-class damping list of ``model``: a named set, or the custom list of its key."""
    key, unit = CLASS_DAMPING_KEYS[model], "N s/m" if model == "foam" else "1/s"
    if class_set != "custom":
        return (FOAM_CLASS_SETS if model == "foam" else CLASS_SETS)[class_set]
    if key not in r.table:
        needs = f'class_set = "custom" with contact_model = "{model}" needs a list of damping values [{unit}]'
        raise r.fail(key, None, needs)
    v = r.table[key]
    if not isinstance(v, list) or len(v) < 2:
        raise r.fail(key, v, f"expected a list of at least 2 numbers > 0 [{unit}]")
    high = MAX_FOAM_DAMPING_NS_PER_M if model == "foam" else MAX_PAPER_DAMPING_PER_S
    damping = tuple(
        r.number(key, value=x, label=f"{key}[{i}]", positive=True, high=high, unit=unit)
        for i, x in enumerate(v)
    )
    if len(set(damping)) != len(damping):
        raise r.fail(key, v, "expected distinct values, one per class")
    return damping


def _environment(r: _Reader) -> Environment:
    r.check_keys([*DEFAULTS["environment"], *CLASS_DAMPING_KEYS.values()])
    model = r.string("contact_model", CONTACT_MODELS)
    class_set = r.string("class_set", (*CLASS_SETS, "custom"))
    for key in CLASS_DAMPING_KEYS.values():
        if key in r.table and (class_set != "custom" or key != CLASS_DAMPING_KEYS[model]):
            allowed = f'only allowed with class_set = "custom" and contact_model = "{_model_of(key)}"'
            raise r.fail(key, r.table[key], allowed)
    damping = _class_damping(r, model, class_set)
    half_x, half_y, half_z = r.numbers(
        "plate_half_size_m",
        3,
        "expected 3 numbers > 0 [m]",
        positive=True,
        high=MAX_PLATE_HALF_SIZE_M,
        unit="m",
    )
    return Environment(
        plate_x_m=r.number("plate_x_m", low=-MAX_REACH_M, high=MAX_REACH_M, unit="m"),
        plate_z_m=_bounded(r, "plate_z_m", MAX_REACH_M, "m", positive=False),
        plate_pitch_deg=r.number("plate_pitch_deg", low=-60.0, high=60.0),
        plate_half_size_m=(half_x, half_y, half_z),
        contact_model=model,
        class_set=class_set,
        plate_damping_Ns_per_m=damping if model == "foam" else FOAM_CLASS_SETS.get(class_set, ()),
        plate_stiffness_N_per_m=_bounded(r, "plate_stiffness_N_per_m", MAX_PLATE_STIFFNESS_N_PER_M, "N/m"),
        plate_instant_stiffness_ratio=_stiffening(r),
        plate_surface_mass_kg=_bounded(r, "plate_surface_mass_kg", MAX_PLATE_MASS_KG, "kg"),
        plate_foam_mass_kg=_bounded(r, "plate_foam_mass_kg", MAX_PLATE_MASS_KG, "kg"),
        plate_contact_stiffness_N_per_m=_bounded(
            r, "plate_contact_stiffness_N_per_m", MAX_PLATE_STIFFNESS_N_PER_M, "N/m"
        ),
        plate_contact_width_m=r.number("plate_contact_width_m", positive=True, high=0.05, unit="m"),
        contact_stiffness_per_s2=_bounded(
            r, "contact_stiffness_per_s2", MAX_CONTACT_STIFFNESS_PER_S2, "1/s^2"
        ),
        contact_damping_per_s=damping if model == "paper" else CLASS_SETS.get(class_set, ()),
        friction=_bounded(r, "friction", MAX_FRICTION_COEFFICIENT, "", positive=False),
    )


def _stiffening(r: _Reader) -> float:
    """The foam's instantaneous over static stiffness: above 1 (a dashpot that locks stiffens it)."""
    value = r.number("plate_instant_stiffness_ratio")
    if not 1.0 < value <= 100.0:
        raise r.fail("plate_instant_stiffness_ratio", value, "expected a number > 1 and <= 100")
    return value


def _model_of(key: str) -> str:
    return next(m for m, k in CLASS_DAMPING_KEYS.items() if k == key)


def _sensors(r: _Reader) -> Sensors:
    r.check_keys(list(DEFAULTS["sensors"]))
    ch = r.table["channels"]
    names = [k.name for k in CHANNEL_KINDS]
    if not isinstance(ch, list) or not ch or any(c not in names for c in ch) or len(set(ch)) != len(ch):
        raise r.fail("channels", ch, f"expected a non-empty list of distinct names from: {', '.join(names)}")
    return Sensors(
        channels=tuple(c for c in names if c in ch),
        sampling_rate_Hz=_bounded(r, "sampling_rate_Hz", MAX_SAMPLING_RATE_HZ, "Hz"),
        bits=r.integer("bits", low=1, high=32),
        kind_values=_kind_values(r),
    )


def _kind_values(r: _Reader) -> dict[str, Any]:
    """Every channel kind's fields of the table ``r`` reads (``"sensors"``, ``"noise"``), each
    checked as its :class:`~codesign.design.channels.SpecField` says: the pairs first (a step
    is checked against its range), then the other fields in file order, then the steps' counts.
    Returns them by key in file order (kinds in registry order)."""
    declared = [(k, f) for k in CHANNEL_KINDS for f in k.spec_fields(r.path)]
    values: dict[str, Any] = {}
    for _, f in declared:
        if f.form == "pair":
            values[f.key] = r.interval(f.key, bound=f.high, unit=f.unit)
    for _, f in declared:
        lo_hi = values.get(f.key)
        if f.zero_inside and lo_hi is not None and not lo_hi[0] < 0.0 < lo_hi[1]:
            raise r.fail(f.key, list(lo_hi), "expected min < 0 < max")
    for kind, f in declared:
        if f.form == "per_channel":
            n = len(kind.channels)
            values[f.key] = r.numbers(
                f.key, n, f"expected {n} numbers >= 0 [{f.unit}] ({f.labels})", nonnegative=True, high=f.high,
                unit=f.unit,
            )  # fmt: skip
        elif f.form == "number":
            values[f.key] = _bounded(r, f.key, f.high, f.unit, positive=f.positive)
        elif f.form == "integer":
            values[f.key] = r.integer(f.key, low=f.low, high=None if math.isinf(f.high) else int(f.high))
    for _, f in declared:
        if f.steps_over is not None:
            lo, hi = values[f.steps_over]
            if (hi - lo) / values[f.key] > MAX_STEPS:
                raise r.fail(f.key, values[f.key], f"expected at most {MAX_STEPS} steps over the range")
    return {f.key: values[f.key] for _, f in declared}


def _noise(r: _Reader) -> Noise:
    r.check_keys(list(DEFAULTS["noise"]))
    kind_values = _kind_values(r)
    return Noise(
        enabled=r.boolean("enabled"),
        seed=r.integer("seed", low=0),
        kind_values=kind_values,
        motor_amplitude_rms=r.number("motor_amplitude_rms", low=0.0, high=0.5),
        motor_timing_rms_s=r.number("motor_timing_rms_s", nonnegative=True),
        motor_drift_rms_m=_bounded(r, "motor_drift_rms_m", MAX_DRIFT_M, "m", positive=False),
        plate_height_rms_m=_bounded(r, "plate_height_rms_m", MAX_DRIFT_M, "m", positive=False),
    )


def _acquisition(r: _Reader) -> Acquisition:
    r.check_keys(list(DEFAULTS["acquisition"]))
    n_periods = r.integer("n_periods", low=1, high=MAX_PERIODS)
    n_washout = r.integer("n_washout", low=0)
    if n_washout >= n_periods:
        raise r.fail("n_washout", n_washout, f"expected fewer washout periods than n_periods = {n_periods}")
    return Acquisition(
        n_initial_states=r.integer("n_initial_states", low=1, high=MAX_INITIAL_STATES),
        n_periods=n_periods,
        n_washout=n_washout,
        initial_angle_spread_deg=_bounded(
            r, "initial_angle_spread_deg", MAX_INITIAL_SPREAD_DEG, "deg", positive=False
        ),
        seed=r.integer("seed", low=0),
        substeps=r.integer("substeps", low=1, high=MAX_SUBSTEPS),
        integrator=r.string("integrator", INTEGRATORS),
        washout_tolerance=r.number("washout_tolerance", low=0.0, high=MAX_WASHOUT_TOLERANCE),
    )


_SECTIONS = {
    "geometry": _geometry,
    "tendon": _tendon,
    "joints": _joints,
    "ligaments": _ligaments,
    "input": _input,
    "environment": _environment,
    "sensors": _sensors,
    "noise": _noise,
    "acquisition": _acquisition,
}


#: The joints keys each layout choice holds (:func:`drop_unchosen`); ``layout`` and ``friction_Nm``
#: belong to all.
_UNIFORM_KEYS = ("stiffness_Nm_per_rad", "damping_Nms_per_rad")
_REGION_KEYS = ("regions",)


def drop_unchosen(spec: dict[str, Any], given: Mapping[str, Any]) -> None:
    """Rule 3 of :mod:`codesign.design.changes`, in place: remove from ``spec`` the keys of every
    choice not taken, except those ``given`` holds (a table name -> the keys given in it, e.g. the
    file itself)."""
    joints, env = spec.get("joints"), spec.get("environment")
    if isinstance(joints, dict):
        layout = joints.get("layout", "uniform")
        unchosen = _REGION_KEYS if layout in ("uniform", "per_joint") else _UNIFORM_KEYS
        _drop(joints, unchosen, given.get("joints"))
    if isinstance(env, dict):
        # A custom class list belongs to class_set = "custom" and to its contact model only.
        custom = env.get("class_set") == "custom"
        keep = CLASS_DAMPING_KEYS.get(env.get("contact_model", "foam")) if custom else None
        _drop(env, tuple(k for k in CLASS_DAMPING_KEYS.values() if k != keep), given.get("environment"))


def _drop(table: dict[str, Any], keys: tuple[str, ...], given: Any) -> None:
    kept = given if isinstance(given, (Mapping, set, frozenset)) else ()
    for key in keys:
        if key not in kept:
            table.pop(key, None)


def morphology_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Morphology:
    """Validate a spec dictionary (file layout) and return the :class:`Morphology`.

    Missing keys take :data:`DEFAULTS`. ``source`` names the file in error messages.

    Raises:
      SpecError: on any unknown key, wrong type or value out of bounds.
    """
    top = _Reader(source, "", data)
    top.check_keys(_TOP_KEYS)
    name = top.string("name") if "name" in data else Path(source).stem
    description = top.string("description") if "description" in data else ""
    merged = deep_merge(DEFAULTS, {k: v for k, v in data.items() if k in DEFAULTS})
    # A region layout takes its values from the regions, not the uniform defaults (the rules of
    # codesign.design.changes).
    drop_unchosen(merged, data)
    sections: dict[str, Any] = {}
    for key, parse in _SECTIONS.items():
        given = data.get(key, {})
        if not isinstance(given, Mapping):
            raise SpecError(source, key, given, "expected a table")
        sections[key] = parse(_Reader(source, key, merged[key], given))
    morph = Morphology(
        name=name, description=description, source=source, raw=merged | {"name": name}, **sections
    )
    _check_consistency(morph)
    return morph


def _check_consistency(m: Morphology) -> None:
    """Cross-section checks."""
    samples = m.input.period_s * m.sensors.sampling_rate_Hz
    if abs(samples - round(samples)) > 1e-6:
        raise SpecError(
            m.source,
            "input.period_s",
            m.input.period_s,
            f"expected a whole number of samples per period at {m.sensors.sampling_rate_Hz:g} Hz",
        )
    if m.samples_per_period < 4:
        raise SpecError(
            m.source,
            "input.period_s",
            m.input.period_s,
            f"expected at least 4 samples per period at {m.sensors.sampling_rate_Hz} Hz",
        )
    if m.noise.motor_timing_rms_s > m.input.period_s / 10:
        raise SpecError(
            m.source,
            "noise.motor_timing_rms_s",
            m.noise.motor_timing_rms_s,
            f"expected at most a tenth of the period ({m.input.period_s / 10:g} s)",
        )
    g = m.geometry
    if g.tendon_offset_m >= min(g.link_length_m):
        raise SpecError(
            m.source,
            "geometry.tendon_offset_m",
            g.tendon_offset_m,
            "expected less than the shortest link length",
        )


def table_fields(section: Any) -> dict[str, Any]:
    """A section of a :class:`Morphology` (a dataclass: :class:`Geometry`, :class:`Noise`, ...)
    as a flat table: :func:`dataclasses.asdict` (tuples kept), with the channel kinds' fields of
    ``kind_values`` in its place, at their own keys, in file order. For :class:`Sensors` and
    :class:`Noise` that is their spec table's keys; other sections keep their dataclass field
    names, which may differ from the TOML keys (``joints.regions``, the plate's class damping)."""
    out: dict[str, Any] = {}
    for key, value in dataclasses.asdict(section).items():
        if key == "kind_values":
            out.update(value)
        else:
            out[key] = value
    return out


def default_morphology() -> Morphology:
    """The embedded default design, :data:`PAPER_BEST`."""
    return morphology_from_dict(PAPER_BEST, "<default: paper_best>")


def read_text(path: str | Path, kind: str = "TOML") -> str:
    """The UTF-8 text of a user's file; a missing, unreadable or non-UTF-8 file or a folder is a
    one-line SpecError naming the file (``kind`` names what was expected, e.g. ``"CSV"``). A
    UTF-8 byte order mark at the start is accepted (and dropped)."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise SpecError(source, "<file>", source, "file not found") from None
    except IsADirectoryError:
        raise SpecError(source, "<file>", source, f"is a folder; expected a {kind} file") from None
    except OSError as exc:
        raise SpecError(source, "<file>", source, f"cannot be read ({exc.strerror or exc})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SpecError(
            source,
            "<file>",
            f"byte {raw[exc.start]:#04x} at offset {exc.start}",
            f"not UTF-8 text; expected a UTF-8 {kind} file",
        ) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file (:func:`read_text`); bad TOML is a one-line SpecError naming the file."""
    text = read_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(str(path), "<file>", str(exc), "expected valid TOML") from None


def load_morphology(path: str | Path) -> Morphology:
    """Read and validate a morphology TOML file (change it with
    :func:`codesign.design.changes.with_changes`).

    Raises:
      SpecError: unreadable file, bad TOML, or any invalid field (message names file and field).
    """
    return morphology_from_dict(read_toml(path), str(path))
