from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from codesign.design.spec import JOINT_NAMES, default_morphology, load_morphology
from codesign.sim.model import SENSOR_LAYOUT, build, export_mjcf
from codesign.sim.simulate import control_signal, initial_states
from tests.conftest import MORPHOLOGIES


@pytest.mark.parametrize("path", MORPHOLOGIES, ids=[p.stem for p in MORPHOLOGIES])
def test_every_morphology_compiles_and_runs_2s_without_warnings(path: Path) -> None:
    built = build(load_morphology(path))
    states, _ = initial_states(built)
    for model in (built.models[0], built.models[-1]):
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, states[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        n = int(2.0 / model.opt.timestep)
        u = control_signal(built.morphology, np.arange(n) * model.opt.timestep)
        for k in range(n):
            data.ctrl[0] = u[k]
            mujoco.mj_step(model, data)
        assert [w.number for w in data.warning] == [0] * len(data.warning)
        assert np.isfinite(data.qpos).all()


def test_only_the_beak_and_plate_collide_and_limits_are_active() -> None:
    built = build(default_morphology())
    m = built.models[0]
    assert (m.geom_contype == 0).all() and (m.geom_conaffinity == 0).all()
    assert m.npair == 1
    assert {m.geom(m.pair_geom1[0]).name, m.geom(m.pair_geom2[0]).name} == {"plate", "beak_tip"}
    hinges = [m.joint(j) for j in JOINT_NAMES]
    assert all(j.limited[0] for j in hinges)
    assert m.jnt_range[hinges[0].id] == pytest.approx(np.radians([-25.0, 25.0]))
    assert m.nsensordata == sum(size for _, size in SENSOR_LAYOUT.values())


def test_class_models_batch_and_differ_only_in_contact_damping() -> None:
    morph = default_morphology()
    built = build(morph)
    assert len(built.models) == 9
    ref = built.models[0]
    for c, m in enumerate(built.models):
        assert (m.nq, m.nv, m.nu, m.nsensordata) == (ref.nq, ref.nv, ref.nu, ref.nsensordata)
        assert m.pair_solref[0] == pytest.approx(
            [-morph.environment.contact_stiffness_per_s2, -morph.environment.contact_damping_per_s[c]]
        )
        assert np.array_equal(m.jnt_stiffness, ref.jnt_stiffness)


def test_joint_viscoelasticity_reaches_the_model() -> None:
    built = build(load_morphology(Path(__file__).parents[1] / "morphologies/cranial_caudal.toml"))
    m = built.models[0]
    stiff = [m.jnt_stiffness[m.joint(j).id] for j in JOINT_NAMES]
    assert stiff[:4] == pytest.approx([0.3165] * 4) and stiff[4:] == pytest.approx([0.633] * 13)


def test_tendon_is_a_rope_on_the_dorsal_side_ending_at_c6() -> None:
    built = build(default_morphology())
    m = built.models[0]
    t = m.tendon("tendon")
    assert m.tendon_limited[t.id] and m.tendon_range[t.id][1] == pytest.approx(built.tendon_rest_length_m)
    d = mujoco.MjData(m)
    # Dorsiflexing a driven joint shortens the tendon; a cranial joint (C2) does not touch it.
    lengths = {}
    for name in ("C10", "C2"):
        mujoco.mj_resetData(m, d)
        d.qpos[m.joint(name).qposadr[0]] = 0.2
        mujoco.mj_forward(m, d)
        lengths[name] = d.ten_length[t.id]
    assert lengths["C10"] < built.tendon_rest_length_m - 0.002
    assert lengths["C2"] == pytest.approx(built.tendon_rest_length_m)


def test_ligaments_carry_their_share_of_gravity() -> None:
    morph = default_morphology()
    built = build(morph)
    m = built.models[0]
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # At the straight posture, ligament torque = gravity_compensation x gravity torque.
    lig = np.zeros(m.nv)
    for name in JOINT_NAMES:
        tid = m.tendon(f"lig_{name}").id
        assert d.ten_length[tid] > built.ligament_rest_length_m[JOINT_NAMES.index(name)]
    mujoco.mj_passive(m, d)
    lig = np.array([d.qfrc_passive[m.joint(j).dofadr[0]] for j in JOINT_NAMES])
    expected = -morph.ligaments.gravity_compensation * np.array(built.gravity_torque_Nm)
    assert lig == pytest.approx(expected, rel=1e-3, abs=1e-6)


def test_export_mjcf_writes_viewer_ready_files(tmp_path: Path) -> None:
    paths = export_mjcf(default_morphology(), tmp_path / "out", plate_class=2)
    assert [p.name for p in paths] == ["robot.xml", "scene.xml"]
    scene = mujoco.MjModel.from_xml_path(str(paths[1]))
    robot = mujoco.MjModel.from_xml_path(str(paths[0]))
    built = build(default_morphology())
    assert scene.nq == built.models[2].nq and scene.npair == 1
    assert scene.pair_solref[0] == pytest.approx(built.models[2].pair_solref[0])
    assert robot.npair == 0 and robot.nq == scene.nq
    # Same physics as the in-memory model: equal trajectories for 0.2 s.
    for m in (scene,):
        d1, d2 = mujoco.MjData(m), mujoco.MjData(built.models[2])
        for _ in range(500):
            d1.ctrl[0] = d2.ctrl[0] = -0.01
            mujoco.mj_step(m, d1)
            mujoco.mj_step(built.models[2], d2)
        assert d1.qpos == pytest.approx(d2.qpos, abs=1e-5)  # MJCF prints floats with ~9 digits


@pytest.mark.parametrize("name", ["ligaments", "cranial_caudal"])
def test_exported_scene_is_unchanged_byte_for_byte(tmp_path: Path, name: str) -> None:
    """The MJCF of two morphologies (with and without ligaments, plate class 1) against the
    files written before build_spec was split into neck, tendons, plate and sensors. A change
    that is meant (a new geom, another MuJoCo writer) regenerates them with
    ``export_mjcf(load_morphology("morphologies/NAME.toml"), DIR, plate_class=1)``."""
    root = Path(__file__).resolve().parents[1]
    export_mjcf(load_morphology(root / "morphologies" / f"{name}.toml"), tmp_path, plate_class=1)
    expected = (root / "tests" / "data" / "mjcf" / f"{name}_scene.xml").read_text()
    assert (tmp_path / "scene.xml").read_text() == expected
