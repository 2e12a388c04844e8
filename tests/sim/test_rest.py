"""The rest posture under gravity (codesign.sim.rest) on cases with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from codesign.design.spec import JOINT_NAMES, morphology_from_dict
from codesign.sim.model import build
from codesign.sim.rest import release_position_m, rest_posture


def _neck(stiffness: float, damping: float, base_pitch_deg: float):
    # 2 substeps: the posture is a static balance, independent of the step; the damping only
    # shortens the settling (viscous damping does not move an equilibrium).
    return morphology_from_dict(
        {
            "joints": {"stiffness_Nm_per_rad": stiffness, "damping_Nms_per_rad": damping},
            "geometry": {"base_pitch_deg": base_pitch_deg},
            "acquisition": {"substeps": 2},
        }
    )


@pytest.fixture(scope="module")
def stiff_and_soft():
    designs = [_neck(1000.0, 5.0, -45.0), _neck(1e-3, 0.5, 0.0)]
    return designs, rest_posture(designs, max_settle_s=120.0)


def test_a_very_stiff_neck_rests_straight_where_its_springs_carry_gravity(stiff_and_soft):
    designs, rest = stiff_and_soft
    assert rest.settled.all()
    # Linear statics: each joint gives way by its gravity torque at the straight posture over
    # S (negative: the head sinks); at S = 1000 Nm/rad that is under 0.1 deg, no stop.
    gravity = np.array(build(designs[0]).gravity_torque_Nm)
    assert np.radians(rest.angle_deg[0]) == pytest.approx(gravity / 1000.0, rel=0.02)
    assert np.abs(rest.angle_deg[0]).max() < 0.1
    assert rest.at_stop(0) == () and not rest.stop[0].any() and not rest.stop_torque_Nm[0].any()
    assert not rest.tendon_taut[0]  # the motor at rest has released the tendon


def test_a_very_soft_horizontal_neck_hangs_plumb_from_its_stops(stiff_and_soft):
    _, rest = stiff_and_soft
    # A neck leaving the base horizontally with (almost) no stiffness hangs straight down: 90 deg
    # of flexion, of which the three joints at the base give 75 deg on their ventral stops
    # (-25 deg each) and C15 the remaining 15; the links beyond hang plumb.
    assert rest.at_stop(1) == ("C16", "C17", "C18")
    assert rest.stop[1][-3:].tolist() == [-1, -1, -1]
    assert rest.angle_deg[1][-3:] == pytest.approx([-25.0] * 3, abs=0.3)
    assert (rest.stop_torque_Nm[1][-3:] > 0).all()
    c14 = JOINT_NAMES.index("C14")
    assert rest.angle_deg[1][c14:].sum() == pytest.approx(-90.0, abs=1.0)


def test_the_spool_is_held_at_the_inputs_full_release():
    m = morphology_from_dict({})
    # u = Dr - A R: -0.005 m - (pi / 2) * 0.01 m.
    assert release_position_m(m) == pytest.approx(-0.005 - np.pi / 2 * 0.01)
