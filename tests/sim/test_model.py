from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from codesign.design.changes import with_changes
from codesign.design.spec import JOINT_NAMES, default_morphology, load_morphology
from codesign.sim.model import SENSOR_LAYOUT, build, build_spec, export_mjcf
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


def test_class_models_batch_and_differ_only_in_the_foams_dashpot() -> None:
    morph = default_morphology()
    assert morph.environment.contact_model == "foam"
    built = build(morph)
    assert len(built.models) == 9
    ref = built.models[0]
    dof = ref.jnt_dofadr[ref.joint("plate_foam").id]
    for c, m in enumerate(built.models):
        assert (m.nq, m.nv, m.nu, m.nsensordata) == (ref.nq, ref.nv, ref.nu, ref.nsensordata)
        assert m.dof_damping[dof] == pytest.approx(morph.environment.plate_damping_Ns_per_m[c])
        others = np.delete(np.arange(m.nv), dof)
        assert np.array_equal(m.dof_damping[others], ref.dof_damping[others])
        assert np.array_equal(m.jnt_stiffness, ref.jnt_stiffness)
        assert np.array_equal(m.pair_solref, ref.pair_solref)


def test_paper_contact_classes_differ_only_in_solref_damping() -> None:
    morph = with_changes(default_morphology(), {"environment.contact_model": "paper"})
    built = build(morph)
    ref = built.models[0]
    assert ref.nq == 18 and ref.body("plate").mocapid[0] == -1  # a static plate, no joints
    for c, m in enumerate(built.models):
        assert m.pair_solref[0] == pytest.approx(
            [-morph.environment.contact_stiffness_per_s2, -morph.environment.contact_damping_per_s[c]]
        )
        assert np.array_equal(m.dof_damping, ref.dof_damping)


def _press(model: mujoco.MjModel, force_N: float, seconds: float) -> float:
    """The foam plate's deflection [m] under a constant downward force on its sheet, after
    ``seconds``, from its rest under its own weight (the neck is held still: only the plate
    moves)."""
    d = mujoco.MjData(model)
    sheet = model.body("plate_skin").id
    plate = [model.jnt_qposadr[model.joint(j).id] for j in ("plate_foam", "plate_skin")]
    neck = np.setdiff1d(
        np.arange(model.nv), [model.jnt_dofadr[model.joint(j).id] for j in ("plate_foam", "plate_skin")]
    )
    for _ in range(int(round(seconds / model.opt.timestep))):
        d.xfrc_applied[sheet, 2] = -force_N
        d.qvel[neck] = 0.0
        mujoco.mj_step(model, d)
    return float(-d.qpos[plate].sum())


def test_foam_plate_has_the_same_static_stiffness_in_every_class_and_stiffens_when_fast() -> None:
    morph = default_morphology()
    env = morph.environment
    built = build(morph)
    k_static = [
        5.0 / (_press(m, 5.0, 3.0) - _press(m, 0.0, 3.0)) for m in (built.models[0], built.models[-1])
    ]
    assert k_static == pytest.approx([env.plate_stiffness_N_per_m] * 2, rel=0.01)
    # 20 ms after a step load the least damped class has given way, the most damped one barely.
    k_fast = [
        5.0 / (_press(m, 5.0, 0.02) - _press(m, 0.0, 0.02)) for m in (built.models[0], built.models[-1])
    ]
    assert k_fast[-1] > 2 * k_fast[0]


def _ball_on_plate(
    contact_model: str, mass_kg: float, speed_m_s: float, seconds: float
) -> dict[str, np.ndarray]:
    """A free 6 mm ball (the beak tip alone) released just above the plate of class 4 at
    ``speed_m_s`` downward: per step the contact's normal force [N], the ball's penetration
    into the sheet [m] and the foam plate's deflection [m] (0 for the paper's static plate)."""
    morph = with_changes(default_morphology(), {"environment.contact_model": contact_model})
    spec = build_spec(morph, 4)
    pair = spec.pair("beak_plate")
    contact = {"condim": pair.condim, "friction": list(pair.friction), "solref": list(pair.solref)}
    contact["solimp"] = list(pair.solimp)
    spec.delete(spec.body("base"))  # the neck, its head and beak tip, and with it the pair
    spec.delete(spec.body("spool"))
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    env = morph.environment
    ball = spec.worldbody.add_body(name="ball", pos=[env.plate_x_m, 0, env.plate_z_m + 0.0061])
    ball.add_freejoint()
    ball.add_geom(name="beak_tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.006, 0, 0], mass=mass_kg)
    spec.add_pair(name="beak_plate", geomname1="plate", geomname2="beak_tip", **contact)
    spec.option.timestep = 2e-4
    m = spec.compile()
    d = mujoco.MjData(m)
    free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE][0]
    d.qvel[:] = 0.0
    d.qvel[m.jnt_dofadr[free] + 2] = -speed_m_s
    slides = [m.jnt_qposadr[j] for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE]
    out: dict[str, list[float]] = {"force": [], "penetration": [], "deflection": []}
    f = np.zeros(6)
    for _ in range(int(round(seconds / m.opt.timestep))):
        mujoco.mj_step(m, d)
        f[:] = 0.0
        if d.ncon:
            mujoco.mj_contactForce(m, d, 0, f)
        out["force"].append(f[0])
        out["penetration"].append(-d.contact.dist[0] if d.ncon else 0.0)
        out["deflection"].append(-sum(d.qpos[a] for a in slides))
    return {k: np.array(v) for k, v in out.items()}


def test_foam_plate_force_starts_at_zero_at_first_touch() -> None:
    strike = _ball_on_plate("foam", 0.3, 0.75, 0.05)
    first = strike["force"][int(np.argmax(strike["force"] > 0))]
    assert 0 < first < 0.1 * strike["force"].max()  # no force step when the ball arrives
    paper = _ball_on_plate("paper", 0.3, 0.75, 0.05)["force"]
    assert paper[int(np.argmax(paper > 0))] > 0.5 * paper.max()  # the paper's contact: a step


def test_foam_plate_carries_a_resting_weight_in_newtons_whatever_the_body() -> None:
    """A ball at rest on the plate: the foam deflects by its weight / static stiffness, for a
    light and a heavy ball alike. The paper's mass-normalised contact instead lets both balls
    sink to the same depth, whatever they weigh (g / stiffness [1/s^2])."""
    ks = default_morphology().environment.plate_stiffness_N_per_m
    for mass in (0.1, 1.0):
        rest = _ball_on_plate("foam", mass, 0.0, 2.0)
        assert rest["deflection"][-1] * ks == pytest.approx(mass * 9.81, rel=0.01)
    light, heavy = (_ball_on_plate("paper", mass, 0.0, 2.0)["penetration"][-1] for mass in (0.1, 1.0))
    assert heavy == pytest.approx(light, rel=0.05)


def test_joint_viscoelasticity_reaches_the_model() -> None:
    built = build(load_morphology(Path(__file__).parents[2] / "morphologies/cranial_caudal.toml"))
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
    assert scene.pair_solref[0] == pytest.approx(built.models[2].pair_solref[0], rel=1e-5)
    assert scene.dof_damping == pytest.approx(built.models[2].dof_damping, rel=1e-5)  # the class's dashpot
    assert robot.npair == 0 and robot.nq == scene.nq - 2  # the plate's two slides stay in the scene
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
    root = Path(__file__).resolve().parents[2]
    export_mjcf(load_morphology(root / "morphologies" / f"{name}.toml"), tmp_path, plate_class=1)
    expected = (root / "tests" / "sim" / "data" / "mjcf" / f"{name}_scene.xml").read_text()
    assert (tmp_path / "scene.xml").read_text() == expected
