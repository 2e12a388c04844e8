"""The IPC experiment (codesign.score.capacity, the driven acquisition) and ``codesign ipc``."""

from __future__ import annotations

import copy
import json
import math
import re
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from codesign.app.cli import main
from codesign.design.spec import Morphology, load_morphology
from codesign.score.capacity import IPCSettings, capacity_figure_data, ipc_summary, measure_ipc
from codesign.sim import noise as noise_model
from codesign.sim.model import build
from codesign.sim.simulate import MEMORY_LIMIT_ENV, acquire_driven, initial_states

ROOT = Path(__file__).resolve().parents[2]
UNIFORM = ROOT / "morphologies/uniform.toml"


def _quiet(morph: Morphology) -> Morphology:
    return replace(morph, noise=replace(morph.noise, enabled=False))


def test_held_input_is_eq_input_with_the_cosine_replaced() -> None:
    morph = _quiet(load_morphology(UNIFORM))
    values = np.array([[0.5, -1.0, 1.0]])
    t = np.array([0.0, 0.0099, 0.01, 0.025, 0.5])
    u = noise_model.held_input_sequence(morph, None, t, values, hold_s=0.01)
    a_r = math.radians(morph.input.amplitude_deg) * morph.tendon.pulley_radius_m
    expected = a_r * np.array([0.5, 0.5, -1.0, 1.0, 1.0]) + morph.input.drift_m
    np.testing.assert_allclose(u[0], expected, rtol=0, atol=1e-15)


def test_driven_run_without_the_plate_records_no_force_and_repeats_with_its_seed() -> None:
    morph = _quiet(load_morphology(UNIFORM))
    a, b = (
        acquire_driven(
            morph, n_input=80, hold_samples=10, n_washout_input=20, n_run=2, seed=3, quantized=False
        )
        for _ in range(2)
    )
    assert a.states.shape == (2, 80, len(morph.sensors.channel_names)) and a.inputs.shape == (2, 80)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.states[..., -2:], 0.0)  # the plate is out of reach
    assert np.ptp(a.states[..., :17], axis=1).min() > 0  # every joint moves
    assert np.all(np.abs(a.inputs) <= 1) and not np.array_equal(a.inputs[0], a.inputs[1])


def test_measure_ipc_gives_joint_memory_within_the_rank() -> None:
    settings = IPCSettings(
        n_input=150, n_run=2, washout_s=0.5, max_degree=2, max_delay=8, n_surrogate=50, noise=False
    )
    result = measure_ipc(load_morphology(UNIFORM), settings)
    joints = result.profiles["joints"]
    assert 0.3 < joints.by_degree()[0] <= joints.rank == 17
    assert result.profiles["force"].rank == 0 and result.profiles["force"].total == 0  # no contact, no noise
    groups = ipc_summary(result)["groups"]
    assert isinstance(groups, dict) and set(groups) == {"joints", "force", "all"}
    fig = capacity_figure_data(result, "joints")
    assert fig.capacity.shape == (2, 9) and fig.capacity.sum() == pytest.approx(joints.total)
    np.testing.assert_allclose(fig.delay_s[1], 10 / 700)


def test_ipc_command_prints_json_and_refuses_bad_input(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["ipc", str(UNIFORM), "--samples", "120", "--runs", "2", "--washout-s", "0.5", "--max-degree", "2",
            "--max-delay", "5", "--surrogates", "20", "--no-noise", "--json", "--plot", str(tmp_path / "fig")]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["groups"]["all"]["rank"] == 17 and len(out["groups"]["joints"]["by_degree"]) == 2
    assert (tmp_path / "fig" / "ipc.png").is_file()
    assert main(["ipc", str(UNIFORM), "--hold-s", "0.0123"]) == 2
    assert (
        capsys.readouterr()
        .err.strip()
        .endswith("--hold-s: hold_s = 0.0123: expected a whole number >= 1 of samples at 700 Hz")
    )
    assert main(["ipc", str(UNIFORM), "--samples", "30"]) == 2
    assert (
        "--samples: samples = 30: expected more than max(max_delay, max_degree) + 1 = 41 inputs"
        in capsys.readouterr().err
    )


def test_ipc_states_its_memory_before_allocating(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(10**8))
    assert main(["ipc", str(UNIFORM), "--samples", "100000000"]) == 2
    err = capsys.readouterr().err
    assert "the IPC of design 'uniform'" in err and len(err.strip().splitlines()) == 1


def test_driven_run_equals_a_plain_mj_step_loop() -> None:
    # The slow, obvious path: one trajectory, contact off, the held value written to ctrl at
    # every step; the batched rollout must give the same joint angles at the end of each hold.
    morph = _quiet(load_morphology(UNIFORM))
    run = acquire_driven(
        morph, n_input=40, hold_samples=10, n_washout_input=5, n_run=1, seed=1, quantized=False
    )
    acq = replace(morph.acquisition, n_initial_states=1, n_periods=1, n_washout=0)
    built = build(replace(morph, acquisition=acq))
    states0, _ = initial_states(built, acq)
    model = copy.copy(built.models[0])
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, states0[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    values = np.random.default_rng([1, 0]).uniform(-1, 1, 45)
    np.testing.assert_array_equal(run.inputs[0], values[5:])
    a_r = math.radians(morph.input.amplitude_deg) * morph.tendon.pulley_radius_m
    sub = morph.acquisition.substeps
    angles = []
    for k in range(45 * 10 * sub):
        data.ctrl[0] = a_r * values[k // (10 * sub)] + morph.input.drift_m
        mujoco.mj_step(model, data)
        if k % (10 * sub) == 10 * sub - sub:  # sample 9 of the hold: physics step 9 x substeps
            angles.append(data.sensordata[:17].copy())
    np.testing.assert_allclose(run.states[0, :, :17], np.array(angles)[5:], rtol=0, atol=1e-9)


def test_held_input_takes_the_motors_jitter_with_noise_on() -> None:
    # Amplitude x 1.1, timing 5 ms late, drift 1 mm, constant over the run: v is read 5 ms late.
    morph = load_morphology(UNIFORM)
    assert morph.noise.enabled
    ones = np.ones((1, 3))
    knots = noise_model.MotorKnots(1.1 * ones, 0.005 * ones, 0.001 * ones)
    values = np.array([[0.5, -1.0, 1.0]])
    t = np.array([0.012, 0.016, 0.024])  # without the delay: values 1, 1, 2
    u = noise_model.held_input_sequence(morph, knots, t, values, hold_s=0.01)
    a_r = math.radians(morph.input.amplitude_deg) * morph.tendon.pulley_radius_m
    expected = 1.1 * a_r * np.array([0.5, -1.0, -1.0]) + morph.input.drift_m + 0.001
    np.testing.assert_allclose(u[0], expected, rtol=0, atol=1e-15)


# -- the IPC in studies: an analysis stored on trials, and study objectives

_SMALL_IPC = """
[ipc]
n_input = 120
n_run = 2
washout_s = 0.5
max_degree = 2
max_delay = 5
n_surrogate = 20
"""


def _ipc_study(tmp_path: Path, head: str, tail: str = _SMALL_IPC) -> Path:
    from tests.conftest import S_AND_D, TINY

    path = tmp_path / "ipc_study.toml"
    path.write_text(
        f'name = "ipc_study"\nbase = "{UNIFORM.as_posix()}"\nfidelity = "quick"\nn_trials = 2\n'
        f'{head}\n[sampler]\nname = "random"\n{TINY}{S_AND_D}{tail}'
    )
    return path


def test_an_ipc_objective_runs_the_analysis_and_the_ipc_table_is_checked(tmp_path: Path) -> None:
    from codesign.exceptions import SpecError
    from codesign.search import load_study

    study = load_study(_ipc_study(tmp_path, 'objective = "ipc"'))
    assert study.analyses == ("ipc",) and study.directions == ["maximize"]
    assert study.ipc == IPCSettings(
        n_input=120, n_run=2, washout_s=0.5, max_degree=2, max_delay=5, n_surrogate=20
    )
    pareto = load_study(_ipc_study(tmp_path, 'objective = "ipc_pareto"\nanalyses = ["series"]', ""))
    assert pareto.analyses == ("series", "ipc") and pareto.ipc is None and len(pareto.directions) == 2
    cases = [
        ('objective = "ipc"', "[ipc]\nn_input = 5\n",
         "ipc.n_input = 5: expected more than max(max_delay, max_degree) + 1 = 41 inputs"),
        ('objective = "memory_capacity"', "[ipc]\nseed = 3\n", "ipc.seed = 3: unknown field; allowed: n_input"),
        ('objective = "ipc"', "[ipc]\nplate_class = 3\n",
         "ipc.plate_class = 3: expected a plate class 0 ... 2 of the design"),
        ('objective = "ipc"', "[ipc]\nhold_s = 0.0123\n",
         "ipc.hold_s = 0.0123: expected a whole number >= 1 of samples at 700 Hz"),
        ('objective = "lp_x_hm"', _SMALL_IPC, 'the settings of the "ipc" analysis: add it to analyses'),
        ('objective = "ipc"\npruner = "median"', "",
         "pruner = 'median': objective 'ipc' is the body's IPC, which no readout fidelity changes"),
    ]  # fmt: skip
    for head, tail, message in cases:
        with pytest.raises(SpecError, match=re.escape(message)):
            load_study(_ipc_study(tmp_path, head, tail))


def test_an_ipc_pareto_study_stores_the_capacity_on_every_trial(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from codesign.search import load_study, optimize
    from codesign.search.optimize import open_study
    from codesign.search.stale import study_evaluation_key
    from codesign.store.record import TrialRecord

    monkeypatch.chdir(tmp_path)  # runs/ goes here
    study = load_study(_ipc_study(tmp_path, 'objective = "ipc_pareto"'))
    summary = optimize(study)
    assert summary["trials"]["complete"] == 2 and summary["pareto"]
    for row in summary["pareto"]:
        assert set(row["values"]) == {"lp_x_hm", "ipc"} and row["values"]["ipc"] == row["ipc"]
    ostudy, _ = open_study(study)
    for t in ostudy.get_trials(deepcopy=False):
        record = TrialRecord.from_trial(t)
        assert record.ipc is not None and record.ipc_total is not None and record.memory_capacity is not None
        groups = record.ipc["groups"]
        assert record.ipc_total == t.values[1]  # every digit; the summary's table is rounded (1e-6)
        assert record.ipc_total == pytest.approx(groups["all"]["total"], abs=1e-6)
        assert record.memory_capacity == pytest.approx(groups["all"]["by_degree"][0], abs=1e-6)
        assert 0 < record.memory_capacity <= record.ipc_total <= groups["all"]["rank"]
        assert (
            record.ipc["settings"]["n_input"] == 120 and record.ipc["settings"]["seed"] == 0
        )  # + noise.seed 0
    # The settings are part of what makes the numbers: other settings, another key.
    morph = study.morphology(ostudy.trials[0].params)
    assert study.ipc is not None
    other = replace(study, ipc=replace(study.ipc, n_surrogate=21))
    assert study_evaluation_key(study, morph) != study_evaluation_key(other, morph)
    # The plots and the Pareto notebook show the IPC against LP x HM.
    assert main(["plot", str(study.source), "--out", str(tmp_path / "plots")]) == 0
    assert (tmp_path / "plots" / "ipc_vs_lp_x_hm.png").is_file()
    assert (tmp_path / "plots" / "heatmap_ipc.png").is_file()
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STUDY", str(study.source))
    monkeypatch.setenv(
        "CODESIGN_NOTEBOOK_STORAGE", f"sqlite:///{(tmp_path / 'runs/ipc_study/study.db').as_posix()}"
    )
    path = ROOT / "notebooks" / "pareto_front.ipynb"
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "2 trials recorded the IPC; Spearman rho of IPC and LP x HM" in text
    assert "ipc_study maximizes ipc_pareto: lp_x_hm against ipc" in text


def test_the_ipc_analysis_needs_a_simulated_body() -> None:
    from codesign.exceptions import SpecError
    from codesign.score.evaluate import evaluate_recording
    from codesign.sim.simulate import acquire

    morph = load_morphology(UNIFORM)
    small = replace(
        morph, acquisition=replace(morph.acquisition, n_initial_states=3, n_periods=2, n_washout=1)
    )
    rec = acquire(small)
    with pytest.raises(
        SpecError, match=re.escape("analyses = 'ipc': expected a simulated design (ipc needs its model)")
    ):
        evaluate_recording(rec, "quick", ("ipc",))


def test_ipc_settings_is_the_one_constructor_of_the_command_and_a_study() -> None:
    from codesign.exceptions import SpecError
    from codesign.score.capacity import ipc_settings, ipc_settings_from_table

    table = {"n_input": 120, "hold_s": 0.02, "washout_s": 1, "plate_class": 2}
    settings = ipc_settings(table, "s.toml", 3, 700.0)
    assert settings == IPCSettings(n_input=120, hold_samples=14, washout_s=1.0, plate_class=2)
    assert type(settings.washout_s) is float
    assert ipc_settings_from_table(table, "s.toml", 3, 700.0) == settings
    assert ipc_settings({}, "s.toml", 3, 700.0) == IPCSettings()
    options = {"hold_s": ("--hold-s", "hold_s"), "plate_class": ("--plate", "plate")}
    with pytest.raises(SpecError, match=re.escape("--hold-s: hold_s = 0.0123: expected a whole number")):
        ipc_settings({"hold_s": 0.0123}, "codesign ipc", 3, 700.0, options)
    with pytest.raises(SpecError, match=re.escape("--plate: plate = 3: expected a plate class 0 ... 2")):
        ipc_settings({"plate_class": 3}, "codesign ipc", 3, 700.0, options)
    with pytest.raises(SpecError, match=re.escape("s.toml: ipc.hold_s = 0.0123: expected a whole")):
        ipc_settings({"hold_s": 0.0123}, "s.toml", 3, 700.0)
