"""Hardware transfer: the physics of pads, brakes and springs against hand-computed cases, the
sourced data, the mapping and its Monte Carlo."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from codesign.design.spec import JOINT_NAMES, morphology_from_dict
from codesign.exceptions import SpecError
from codesign.parts import brakes, materials, pads, springs
from codesign.parts.mapping import as_built_dict, given_motion, map_design, monte_carlo


def pad_shape(j) -> tuple[float, float, float]:
    """A joint's pad as its sheet gives it: diameter, thickness and offset [m]."""
    fields = j.parts["pad"].fields
    return fields["pad_diameter_m"], fields["pad_thickness_m"], fields["pad_offset_m"]


# --------------------------------------------------------------------------- pads


def test_shape_factor_and_gent_lindley_compression_modulus():
    # Disc D = 8 mm, t = 2 mm: S_f = D / (4 t) = 8 / 8 = 1; E_c = E (1 + 2 * 1^2) = 3 E.
    assert pads.shape_factor(0.008, 0.002) == pytest.approx(1.0)
    assert pads.compression_modulus_Pa(100e3, 1.0) == pytest.approx(300e3)
    # t = 4 mm: S_f = 0.5, E_c = E (1 + 2 * 0.25) = 1.5 E.
    assert pads.compression_modulus_Pa(100e3, pads.shape_factor(0.008, 0.004)) == pytest.approx(150e3)


def test_pad_pair_stiffness_hand_computed():
    # Hand: E = 100 kPa, D = 8 mm, t = 2 mm, r = 8 mm. A = pi (4e-3)^2 = 5.02655e-5 m^2,
    # E_c = 300 kPa, k = 2 E_c A r^2 / t = 2 * 3e5 * 5.02655e-5 * 6.4e-5 / 2e-3 = 0.965097 Nm/rad
    # (HARDWARE-NOTES: two pads at +-r, k = 2 E_c A r^2 / t).
    assert pads.pad_pair_stiffness_Nm_per_rad(100e3, 0.008, 0.002, 0.008) == pytest.approx(0.965097, rel=1e-5)
    # Tilt of one disc: E (1 + 2/3 S_f^2) pi D^4 / (64 t) = 1e5 * (5/3) * pi * 4.096e-9 / 0.128
    # = 0.0167552 Nm/rad; the joint has two.
    assert pads.pad_tilt_stiffness_Nm_per_rad(100e3, 0.008, 0.002) == pytest.approx(0.0167552, rel=1e-5)
    assert pads.joint_pad_stiffness_Nm_per_rad(100e3, 0.008, 0.002, 0.008) == pytest.approx(
        0.965097 + 2 * 0.0167552, rel=1e-5
    )


def test_hysteretic_damping_at_the_pecking_frequency():
    # c_eq = k tan(delta) / w: the best fixed S = 0.633 Nm/rad, tan(delta) = 0.10, T = 1 s:
    # 0.633 * 0.1 / (2 pi) = 0.0100745 Nms/rad, about a tenth of D = 0.0935 (HARDWARE-NOTES:
    # pads give D/S of about 0.016 s at 1 Hz).
    c = pads.hysteretic_damping_Nms_per_rad(0.633, 0.10, 2 * math.pi)
    assert c == pytest.approx(0.0100745, rel=1e-5)
    assert c / 0.633 == pytest.approx(0.0159, abs=1e-4)


def test_candidate_geometries_respect_the_envelope_and_strain():
    cat = pads.load_pad_catalog()
    g = pads.candidate_geometries(cat, end_plate_radius_m=0.012, link_length_m=0.05, peak_angle_rad=0.2)
    assert len(g) > 0
    assert np.all(g.offset_m - g.diameter_m / 2 >= cat.axle_clearance_m - 1e-12)
    assert np.all(g.offset_m + g.diameter_m / 2 <= 0.012 + 1e-12)
    assert np.all(g.thickness_m <= 0.2 * 0.05 + 1e-12)
    assert np.all(g.offset_m * 0.2 / g.thickness_m <= cat.max_strain + 1e-12)
    # A larger peak angle only removes geometries.
    assert len(pads.candidate_geometries(cat, 0.012, 0.05, 0.4)) < len(g)


# --------------------------------------------------------------------------- brakes


def test_brake_equivalent_damping_matches_the_notes_example():
    # HARDWARE-NOTES: "1.5 Nms/rad at 1 Hz and 0.2 rad needs about 1.5 Nm":
    # c = 4 tau / (pi w theta0) = 4 * 1.5 / (pi * 2 pi * 0.2) = 1.51982 Nms/rad.
    w = 2 * math.pi
    assert brakes.brake_equivalent_damping_Nms_per_rad(1.5, w, 0.2) == pytest.approx(1.51982, rel=1e-5)
    assert brakes.brake_torque_for_damping_Nm(1.5, w, 0.2) == pytest.approx(1.5 * math.pi * w * 0.2 / 4)
    tau = brakes.brake_torque_for_damping_Nm(0.0935, w, 0.1)
    assert brakes.brake_equivalent_damping_Nms_per_rad(tau, w, 0.1) == pytest.approx(0.0935)


def test_amplitudes_of_a_sinusoid_are_its_amplitude():
    # theta = 0.15 sin(w t) over 5 whole periods at 7000 Hz: the energy-equivalent amplitude
    # 4 int(thetadot^2) / (pi w int|thetadot|) and the fundamental's amplitude are both 0.15.
    fs, w = 7000.0, 2 * math.pi * 1.0
    t = np.arange(int(5 * fs)) / fs
    theta = np.stack([0.15 * np.sin(w * t), 0.05 * np.cos(w * t)], axis=-1)[None]  # (1, n, 2)
    eq = brakes.energy_equivalent_amplitude_rad(theta, fs, w)
    assert eq == pytest.approx([0.15, 0.05], rel=1e-3)
    assert brakes.harmonic_amplitude_rad(theta, fs, w) == pytest.approx([0.15, 0.05], rel=1e-6)
    # Energy balance on this trajectory: a brake at tau dissipates tau int|thetadot|, a damper
    # c int thetadot^2; the brake torque for c at theta_eq makes them equal.
    rate = np.gradient(theta[0, :, 0]) * fs
    tau = brakes.brake_torque_for_damping_Nm(0.2, w, eq[0])
    assert tau * np.abs(rate).sum() == pytest.approx(0.2 * (rate**2).sum(), rel=1e-9)


def test_mk08_torque_range_is_a_marked_assumption():
    mk08 = brakes.load_brakes()["mk08"]
    assert mk08.provenance["used_on_robot"].status == "paper"
    assert mk08.provenance["torque_max_Nm"].status == "assumed"
    assert not mk08.verified
    assert 0 <= mk08.torque_min_Nm < mk08.torque_max_Nm


# --------------------------------------------------------------------------- springs


def test_spring_rate_of_ms24586_122():
    # HARDWARE-NOTES: MS24586 No. 122, OD 9.14 mm, wire 1.14 mm, 9 coils: "rate computed from
    # geometry about 3.5 N/mm". Hand: D = 9.14 - 1.14 = 8.00 mm, N_a = 9 + 0.4 = 9.4,
    # k = 79.3e9 * (1.14e-3)^4 / (8 * (8e-3)^3 * 9.4) = 3478.60 N/m.
    k = springs.spring_rate_N_per_m(79.3e9, 1.14e-3, 8.0e-3, 9.4)
    assert k == pytest.approx(3478.60, rel=1e-5)
    part = next(s for s in springs.load_springs() if s.part == "MS24586-122")
    assert part.rate_status == "computed"
    assert part.rate_N_per_m == pytest.approx(k)


def test_wahl_factor_stress_and_strength_hand_computed():
    # C = 8: K_w = 31/28 + 0.615/8 = 1.107143 + 0.076875 = 1.184018.
    assert springs.wahl_factor(8.0) == pytest.approx(1.184018, rel=1e-6)
    # F = 10 N, D = 8 mm, d = 1 mm: tau = K_w 8 F D / (pi d^3) = 1.184018 * 0.64 / (pi 1e-9)
    # = 2.41207e8 Pa.
    assert springs.shear_stress_Pa(10.0, 8e-3, 1e-3) == pytest.approx(2.41207e8, rel=1e-5)
    assert springs.stress_limited_load_N(2.41207e8, 8e-3, 1e-3) == pytest.approx(10.0, rel=1e-5)
    # Shigley Table 10-4, music wire: S_ut = 2211 MPa / d^0.145 (d in mm); d = 1 mm: 2211 MPa;
    # d = 1.14 mm: 2211 / 1.14^0.145 = 2211 / 1.019181 = 2169.39 MPa.
    assert springs.music_wire_tensile_strength_Pa(1e-3, 2211.0, 0.145) == pytest.approx(2211e6)
    assert springs.music_wire_tensile_strength_Pa(1.14e-3, 2211.0, 0.145) == pytest.approx(
        2169.39e6, rel=1e-5
    )


def test_ligament_geometry_and_the_pretension_term():
    a, b, r = 0.0125, 0.0125, 0.015
    h = 1e-5
    length = springs.ligament_length_m
    assert length(0.0, a, b, r) == pytest.approx(a + b)
    d1 = (length(h, a, b, r) - length(-h, a, b, r)) / (2 * h)
    d2 = (length(h, a, b, r) - 2 * length(0.0, a, b, r) + length(-h, a, b, r)) / h**2
    # dL/dtheta = -r, d2L/dtheta2 = -a b / (a + b) = -6.25 mm.
    assert d1 == pytest.approx(-r, rel=1e-6)
    assert d2 == pytest.approx(-a * b / (a + b), rel=1e-4)
    # k r^2 - F a b / (a + b): 1000 N/m, 10 N -> 0.225 - 0.0625 = 0.1625 Nm/rad.
    assert springs.ligament_joint_stiffness_Nm_per_rad(1000.0, 10.0, a, b, r) == pytest.approx(0.1625)


def _ligament_lengths_m(model, data, joint: str, angles_rad) -> list[float]:
    """Length [m] of joint ``joint``'s ligament tendon with only that joint at each angle [rad]."""
    adr = model.jnt_qposadr[model.joint(joint).id]
    out = []
    for q in angles_rad:
        data.qpos[:] = 0
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_tendon(model, data)
        out.append(float(data.ten_length[model.tendon(f"lig_{joint}").id]))
    return out


def test_ligament_geometry_is_the_models():
    from codesign.sim.model import build

    morph = morphology_from_dict({"ligaments": {"enabled": True}})
    built = build(morph)
    model = built.models[0]
    data = mujoco.MjData(model)
    k = JOINT_NAMES.index("C9")
    lengths = _ligament_lengths_m(model, data, "C9", (0.1, 0.0, -0.1))
    quarter = 0.25 * morph.geometry.link_length_m[k]
    expected = [
        springs.ligament_length_m(q, quarter, quarter, morph.ligaments.lever_arm_m) for q in (0.1, 0.0, -0.1)
    ]
    assert lengths == pytest.approx(expected, rel=1e-9)


def test_the_build_sheets_ligament_geometry_is_the_built_models():
    """Spans, heights and tendon lengths of every ligament: the mapping's (``ligament_spans``)
    against the compiled MuJoCo model's sites and tendons, and the joint stiffness on the
    build sheet from the model's geometry."""
    from codesign.design.spec import load_morphology
    from codesign.sim.model import build, ligament_spans

    morph = load_morphology("morphologies/ligaments.toml")
    assert morph.ligaments.enabled
    model = build(morph).models[0]
    data = mujoco.MjData(model)
    spans = ligament_spans(morph)
    assert len(spans) == len(JOINT_NAMES)
    measured = []
    for k, name in enumerate(JOINT_NAMES):
        anchor = "lig_anchor_base" if k == len(JOINT_NAMES) - 1 else f"lig_{name}_a"
        body = model.body(name).id  # the joint sits at the origin of its body
        lengths = _ligament_lengths_m(model, data, name, (0.1, 0.0, -0.1))
        data.qpos[:] = 0
        mujoco.mj_kinematics(model, data)
        frame = data.xmat[body].reshape(3, 3)
        a = frame.T @ (data.site_xpos[model.site(anchor).id] - data.xpos[body])
        b = frame.T @ (data.site_xpos[model.site(f"lig_{name}_b").id] - data.xpos[body])
        assert a[1] == pytest.approx(0.0, abs=1e-12) and b[1] == pytest.approx(0.0, abs=1e-12)
        before, after, height = -a[0], b[0], a[2]
        assert b[2] == pytest.approx(height, abs=1e-12)
        assert (spans[k].before_m, spans[k].after_m, spans[k].height_m) == pytest.approx(
            (before, after, height), abs=1e-12
        ), name
        expected = [springs.ligament_length_m(q, before, after, height) for q in (0.1, 0.0, -0.1)]
        assert lengths == pytest.approx(expected, rel=1e-9), name
        measured.append((before, after, height))
    build_sheet = map_design(morph, given_motion(morph, 0.1))
    for j, (before, after, height) in zip(build_sheet.joints, measured, strict=True):
        assert j.parts["spring"].fields["ligament"]
        assert j.parts["spring"].fields["ligament_joint_stiffness"] == pytest.approx(
            springs.ligament_joint_stiffness_Nm_per_rad(
                j.parts["spring"].fields["predicted_ligament_N_per_m"],
                j.parts["spring"].fields["pretension_N"],
                before,
                after,
                height,
            ),
            rel=1e-9,
        ), j.joint


def test_a_vendor_catalogue_with_a_missing_column_is_refused(tmp_path):
    bad = tmp_path / "vendor.csv"
    bad.write_text("part,source\nX,me\n")
    with pytest.raises(SpecError) as exc:
        springs.load_springs([bad])
    assert str(exc.value) == (
        f"{bad}: row 1.columns = ['part', 'source']: missing columns: material, outside_diameter_mm, "
        "wire_diameter_mm, body_coils, free_length_mm, initial_tension_N, rate_N_per_mm, rate_status, "
        "max_load_N, max_load_status, max_extended_length_mm"
    )


# --------------------------------------------------------------------------- materials


def test_neo_hookean_modulus_from_the_100_percent_modulus():
    # sigma(lambda = 2) = (E/3)(2 - 1/4) = 0.583 E; Ecoflex 00-30's 69 kPa -> E = 3 * 69 / 1.75 = 118.29 kPa.
    assert materials.neo_hookean_modulus_from_100_Pa(69e3) == pytest.approx(118.2857e3, rel=1e-6)


def test_source_bias_fit_recovers_a_known_two_way_model():
    # log E = a[m] + b[s] with a = (log 10, log 100, log 20), b = (log 2, -log 2): exact data.
    values = {"m1": {"s1": 20.0, "s2": 5.0}, "m2": {"s1": 200.0, "s2": 50.0}, "m3": {"s1": 40.0}}
    nominal, factor = materials.fit_source_biases(values)
    assert nominal == pytest.approx({"m1": 10.0, "m2": 100.0, "m3": 20.0}, rel=1e-9)
    assert factor == pytest.approx({"s1": 2.0, "s2": 0.5}, rel=1e-9)


def test_library_has_the_robots_silicones_with_sources():
    lib = materials.load_materials()
    for key in ("ecoflex_00_10", "ecoflex_00_20", "ecoflex_00_30", "ecoflex_00_50", "dragon_skin_10",
                "dragon_skin_20", "dragon_skin_30"):  # fmt: skip
        m = lib[key]
        assert m.moduli_kPa and all(e.source for e in m.moduli_kPa)
        assert m.get("specific_gravity") is not None and m.get("modulus_100_kPa") is not None
        lo, hi = m.modulus_band_Pa
        assert lo <= m.nominal_modulus_Pa <= hi
    # The paper's SI table, as recorded.
    assert lib["dragon_skin_10"].get("mixed_viscosity_Pa_s") == 23.0
    assert lib["ecoflex_00_30"].datasheet["mixed_viscosity_Pa_s"].status == "paper"
    # "(check)" values of the notes are kept but marked unverified.
    assert lib["dragon_skin_20"].datasheet["tensile_MPa"].status == "unverified"
    # Dragon Skin's loss factor is not published: an assumption, and said so.
    assert lib["dragon_skin_20"].tan_delta_1Hz.status == "assumed"
    # Softer silicones have lower nominal moduli within each family.
    e = {k: m.nominal_modulus_Pa for k, m in lib.items()}
    assert e["ecoflex_00_10"] < e["ecoflex_00_30"] < e["ecoflex_00_50"]
    assert e["dragon_skin_10"] < e["dragon_skin_20"] < e["dragon_skin_30"]
    assert e["ecoflex_00_30"] < e["dragon_skin_20"]


def test_tan_delta_frequency_law():
    m = materials.load_materials()["ecoflex_00_30"]
    # Through 0.10 at 1 Hz and 0.14 at 10 Hz: exponent log10(1.4) = 0.146128.
    assert materials.tan_delta(m, 1.0) == pytest.approx(0.10)
    assert materials.tan_delta(m, 10.0) == pytest.approx(0.14)
    assert materials.tan_delta(m, 2.0) == pytest.approx(0.10 * 2.0**0.146128, rel=1e-5)
    ds = materials.load_materials()["dragon_skin_20"]
    assert materials.tan_delta(ds, 2.0) == pytest.approx(0.10)


# --------------------------------------------------------------------------- mapping


@pytest.fixture(scope="module")
def fixed_value_build():
    """The paper's best fixed value, uniform, mapped at a given amplitude (no simulation)."""
    morph = morphology_from_dict({"name": "fixed"})
    return map_design(morph, given_motion(morph, 0.1))


def test_mapping_predictions_follow_the_formulas(fixed_value_build):
    b = fixed_value_build
    lib = materials.load_materials()
    w = 2 * math.pi / b.morphology.input.period_s
    for j in b.joints:
        m = lib[j.parts["pad"].fields["material"]]
        k = pads.joint_pad_stiffness_Nm_per_rad(m.nominal_modulus_Pa, *pad_shape(j))
        assert j.predicted_stiffness == pytest.approx(k)
        assert j.stiffness_error == pytest.approx(100 * (k - 0.633) / 0.633)
        c_pad = k * materials.tan_delta(m, 1.0) / w
        assert j.parts["pad"].fields["pad_damping"] == pytest.approx(c_pad)
        assert j.parts["brake"].fields["brake_torque_Nm"] == pytest.approx(
            (0.0935 - c_pad) * math.pi * w * 0.1 / 4
        )
        assert j.predicted_damping == pytest.approx(0.0935)
        assert j.reachable and not j.parts["spring"].fields["ligament"]
    assert b.unreachable == []
    # One material for the one region, one mould geometry for the neck (policy "shared").
    assert len({j.parts["pad"].fields["material"] for j in b.joints}) == 1
    assert len({pad_shape(j) for j in b.joints}) == 1


def test_unreachable_targets_are_flagged():
    morph = morphology_from_dict(
        {"name": "x", "joints": {"stiffness_Nm_per_rad": 100.0, "damping_Nms_per_rad": 0.001}}
    )
    b = map_design(morph, given_motion(morph, 0.1))
    assert b.unreachable == list(JOINT_NAMES)
    j = b.joints[0]
    assert j.parts["brake"].fields["brake_torque_Nm"] == 0.0  # the pad alone damps more than asked
    assert any(f.startswith("stiffness off by") for f in j.flags)
    assert any("the pad alone damps more" in f for f in j.flags)


def test_mapping_can_be_confined_to_named_pads(fixed_value_build):
    from codesign.parts.mapping import mould_label

    morph = fixed_value_build.morphology
    free = {mould_label(*pad_shape(j)) for j in fixed_value_build.joints}
    other = "d4_t10_r6"
    assert other not in free  # the free choice is another pad: confining it changes the build
    b = map_design(morph, given_motion(morph, 0.1), pads=[other])
    assert {mould_label(*pad_shape(j)) for j in b.joints} == {other}
    assert b.max_error_pct > fixed_value_build.max_error_pct
    # Two named pads: the mapping chooses between them only, and takes the better one.
    both = map_design(morph, given_motion(morph, 0.1), pads=[other, *free])
    assert both.max_error_pct == pytest.approx(fixed_value_build.max_error_pct)
    for bad, field in (([], "[]"), (["d4_t10_r99"], "'d4_t10_r99'"), (["8mm"], "'8mm'")):
        with pytest.raises(SpecError, match=rf"^--pads: pads = {re.escape(field)}: expected"):
            map_design(morph, given_motion(morph, 0.1), pads=bad)


def test_monte_carlo_is_seeded(fixed_value_build):
    a = monte_carlo(fixed_value_build, 200, seed=3)
    b = monte_carlo(fixed_value_build, 200, seed=3)
    c = monte_carlo(fixed_value_build, 200, seed=4)
    for name in ("stiffness", "damping", "brake_torque_Nm", "ligament_N_per_m"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.stiffness, c.stiffness)
    med, lo, hi = a.band("stiffness")
    assert np.all(lo <= med) and np.all(med <= hi) and np.all(lo < hi)
    # Joints cast from one batch share its modulus: one draw per material and sample.
    assert np.allclose(a.stiffness[:, 0] / a.stiffness[0, 0], a.stiffness[:, 5] / a.stiffness[0, 5])


def _one_stream_monte_carlo(build, n_samples: int, seed: int):
    """The Monte Carlo as it was drawn before issue 28 (every sample at once, one generator):
    the slow, obvious reference of the chunked one."""
    from codesign.parts.mapping import MonteCarlo

    rng = np.random.default_rng(seed)
    library = materials.load_materials()
    _, tol = springs.load_wire()
    w = build.motion.omega_rad_per_s
    used = sorted({j.parts["pad"].fields["material"] for j in build.joints})
    modulus = {m: materials.sample_moduli_Pa(library[m], rng, n_samples) for m in used}
    loss = {m: materials.sample_tan_delta(library[m], w / (2 * math.pi), rng, n_samples) for m in used}
    s_brake = build.brake.setting_spread
    brake_factor = rng.uniform(1 - s_brake, 1 + s_brake, size=(n_samples, 17))
    s_rate = float(tol["rate_spread"].value)
    rate_factor = rng.uniform(1 - s_rate, 1 + s_rate, size=(n_samples, 17))
    stiff = np.empty((n_samples, 17))
    pad_c = np.empty_like(stiff)
    for k, j in enumerate(build.joints):
        stiff[:, k] = pads.joint_pad_stiffness_Nm_per_rad(
            modulus[j.parts["pad"].fields["material"]], *pad_shape(j)
        )
        pad_c[:, k] = pads.hysteretic_damping_Nms_per_rad(
            stiff[:, k], loss[j.parts["pad"].fields["material"]], w
        )
    tau = brake_factor * np.array([j.parts["brake"].fields["brake_torque_Nm"] for j in build.joints])
    amp = np.array([j.amplitude_rad for j in build.joints])
    damping = pad_c + brakes.brake_equivalent_damping_Nms_per_rad(tau, w, amp)
    lig = rate_factor * np.array(
        [j.parts["spring"].fields["predicted_ligament_N_per_m"] for j in build.joints]
    )
    return MonteCarlo(seed, stiff, pad_c, tau, damping, lig)


@pytest.fixture(scope="module")
def two_material_build():
    """paper_best mapped at a given amplitude: two silicones (two modulus and loss sections of
    the stream) and 17 ligaments (the springs' section is not all zero)."""
    from codesign.design.spec import load_morphology
    from tests.conftest import ROOT

    morph = load_morphology(ROOT / "morphologies/paper_best.toml")
    build = map_design(morph, given_motion(morph, 0.1))
    assert len({j.parts["pad"].fields["material"] for j in build.joints}) == 2 and all(
        j.parts["spring"].fields["ligament"] for j in build.joints
    )
    return build


def test_the_chunked_monte_carlo_is_the_one_stream_bit_for_bit(two_material_build):
    from codesign.parts.mapping import monte_carlo_chunks

    fields = ("stiffness", "pad_damping", "brake_torque_Nm", "damping", "ligament_N_per_m")
    reference = _one_stream_monte_carlo(two_material_build, 1000, 3)
    whole = monte_carlo(two_material_build, 1000, seed=3)
    for rows in (7, 256, 1000, 5000):
        chunks = list(monte_carlo_chunks(two_material_build, 1000, 3, chunk_rows=rows))
        assert [c.n for c in chunks[:-1]] == [rows] * (len(chunks) - 1) and chunks[-1].n <= rows
        for name in fields:
            expected = getattr(reference, name)
            np.testing.assert_array_equal(np.concatenate([getattr(c, name) for c in chunks]), expected)
            np.testing.assert_array_equal(getattr(whole, name), expected)


def test_the_bands_in_bounded_memory_are_the_samples_bands_bit_for_bit(two_material_build):
    from codesign.parts.mapping import BANDED, monte_carlo_bands

    reference = _one_stream_monte_carlo(two_material_build, 3000, 5)
    for rows in (256, 3000):  # streamed over 12 chunks; one chunk, banded as it is
        bands = monte_carlo_bands(two_material_build, 3000, 5, chunk_rows=rows)
        assert (bands.n, bands.seed) == (3000, 5)
        for name in BANDED:
            np.testing.assert_array_equal(bands.band(name), reference.band(name))


@pytest.fixture(scope="module")
def paper_best_motion():
    """The joints' motion of ``morphologies/paper_best.toml`` (the default design), measured in a
    short simulation."""
    from codesign.design.spec import load_morphology
    from codesign.parts.mapping import measure_motion
    from tests.conftest import ROOT

    morph = load_morphology(ROOT / "morphologies/paper_best.toml")
    return morph, measure_motion(morph)


def test_paper_best_maps_softer_cranial_than_caudal_with_springs_stiffer_toward_the_base(paper_best_motion):
    morph, motion = paper_best_motion
    # One mould geometry per region: with the as-built masses (issue 24) C6 peaks at about
    # 0.33 rad, and the one geometry for the whole neck that keeps its pads within the strain
    # limit there is too soft for the caudal target, so the "shared" policy misses every joint
    # and takes one silicone for both regions (physics of the heavier neck, not a rule).
    b = map_design(morph, motion, mould_policy="region")
    lib = materials.load_materials()
    cranial, caudal = lib[b.region_material["cranial"]], lib[b.region_material["caudal"]]
    assert cranial.nominal_modulus_Pa < caudal.nominal_modulus_Pa
    rates = [j.parts["spring"].fields["predicted_ligament_N_per_m"] for j in b.joints]
    assert rates[-1] > rates[0] and all(j.parts["spring"].fields["spring_part"] for j in b.joints)
    assert b.motion.how.startswith("measured")
    assert np.all(b.motion.equivalent_amplitude_rad > 0)


def test_the_default_masses_are_the_default_design_as_built(paper_best_motion):
    # The spec (layer 1) cannot read the part library (layer 6), so its default vertebra and
    # head masses are numbers; they must stay the vertebra and head the hardware module builds
    # for the default design: structure (structure.toml) + brake + encoder board and magnet +
    # pads, and head structure + MMS101 (springs come with ligaments only and are left out of
    # the default). Tolerance 1 g: the pads (0.2-1.1 g over the mappings seen) follow the
    # design's motion, the rest is fixed.
    from codesign.design.spec import DEFAULTS, default_morphology, load_morphology
    from codesign.parts.electronics import load_fixed_parts, load_structure
    from codesign.parts.mapping import part_masses
    from codesign.sim.model import build
    from tests.conftest import ROOT

    morph, motion = paper_best_motion
    assert morph.raw == default_morphology().raw | {"name": morph.name}
    b = map_design(morph, motion)
    pm = part_masses(b)
    assert np.all(pm.kinds_kg["brake"] > 0)  # every joint of the default design has its brake set
    spec = DEFAULTS["geometry"]
    assert spec["link_mass_kg"] == pytest.approx(pm.vertebra_kg - pm.kinds_kg["springs"], abs=1e-3)
    assert spec["head_mass_kg"] == pytest.approx(pm.head_as_built_kg, abs=1e-3)
    uniform = load_morphology(ROOT / "morphologies/uniform.toml").geometry
    assert (
        uniform.link_mass_kg == (spec["link_mass_kg"],) * 17 and uniform.head_mass_kg == spec["head_mass_kg"]
    )
    # The model's head body (skull + beak and tip geoms) is the head structure, the beak and the MMS101.
    parts = [*load_structure(), *load_fixed_parts()]
    head = sum(p.quantity * p.mass_kg for p in parts if p.per in ("head", "beak"))
    model = build(morph).models[0]
    assert model.body_mass[model.body("head").id] == pytest.approx(head)
    # Every structure value is marked: none of them is sourced, so all are assumptions.
    for p in load_structure():
        assert p.mass.status == "assumed" and not p.mass.verified and p.mass.note


def test_as_built_spec_is_valid_and_carries_the_brakes(fixed_value_build):
    b = fixed_value_build
    as_built = morphology_from_dict(as_built_dict(b), "as_built.toml")
    assert as_built.joints.friction_Nm == pytest.approx(
        [j.parts["brake"].fields["brake_torque_Nm"] for j in b.joints]
    )
    assert as_built.joints.stiffness_Nm_per_rad == pytest.approx([j.predicted_stiffness for j in b.joints])
    assert as_built.joints.damping_Nms_per_rad == pytest.approx(
        [j.parts["pad"].fields["pad_damping"] for j in b.joints]
    )
    from codesign.sim.model import build

    model = build(as_built).models[0]
    dofs = [model.jnt_dofadr[model.joint(n).id] for n in JOINT_NAMES]
    assert model.dof_frictionloss[dofs] == pytest.approx(
        [j.parts["brake"].fields["brake_torque_Nm"] for j in b.joints]
    )


def test_spec_friction_and_listed_ligament_fields():
    with pytest.raises(SpecError) as exc:
        morphology_from_dict({"joints": {"friction_Nm": -0.1}}, "FILE")
    assert str(exc.value) == "FILE: joints.friction_Nm = -0.1: expected a number >= 0"
    with pytest.raises(SpecError) as exc:
        morphology_from_dict({"ligaments": {"stiffness_N_per_m": [1.0, 2.0]}}, "FILE")
    assert str(exc.value) == (
        'FILE: ligaments.stiffness_N_per_m = [1.0, 2.0]: expected "geometric" or a list of 17 numbers > 0 [N/m]'
    )
    m = morphology_from_dict({"joints": {"layout": "two_region", "friction_Nm": 0.02,
                              "regions": {"cranial": {"stiffness_Nm_per_rad": 0.3, "damping_Nms_per_rad": 0.05},
                                          "caudal": {"stiffness_Nm_per_rad": 0.6, "damping_Nms_per_rad": 0.09}}}})  # fmt: skip
    assert m.joints.friction_Nm == (0.02,) * 17
    assert morphology_from_dict({}).joints.friction_Nm == (0.0,) * 17
    listed = [1000.0 + k for k in range(17)]
    assert morphology_from_dict(
        {"ligaments": {"stiffness_N_per_m": listed}}
    ).ligaments.stiffness_N_per_m == tuple(listed)
