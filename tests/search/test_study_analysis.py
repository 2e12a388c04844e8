from __future__ import annotations

import json
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import optuna
import pytest
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState, create_trial

from codesign.app.cli import main
from codesign.search import load_study
from codesign.search.analysis import (
    complete_trials,
    heatmap_data,
    history_data,
    importance_data,
    parameter_label,
    parameter_unit,
    pareto_data,
    pareto_mask,
    stored_objective,
)
from codesign.search.grid import grid_size
from codesign.search.optimize import optimize
from tests.conftest import ROOT, S_AND_D, TINY

PLOTS = [
    "heatmap_lp.png",
    "heatmap_hm.png",
    "heatmap_esp.png",
    "heatmap_lp_x_hm.png",
    "heatmap_info_lp_x_hm.png",
    "history.png",
    "pareto.png",
    "importances.png",
]


def tiny_toml(name: str, sampler: str = "grid", n_trials: int = 4) -> str:
    base = (ROOT / "morphologies/uniform.toml").as_posix()
    head = f'name = "{name}"\nbase = "{base}"\nfidelity = "quick"\nn_trials = {n_trials}\nseed = 0\n'
    return head + TINY + f'\n[sampler]\nname = "{sampler}"\n' + S_AND_D


class Tiny(NamedTuple):
    folder: Path
    toml: Path
    url: str
    ostudy: optuna.Study


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Tiny:
    """A 2 x 2 grid study at a tiny fidelity, run once for the whole module (about 5 s)."""
    folder = tmp_path_factory.mktemp("tiny")
    toml = folder / "tiny.toml"
    toml.write_text(tiny_toml("tiny"))
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)  # the default storage runs/tiny/study.db lands here
        optimize(load_study(toml))
    url = f"sqlite:///{folder / 'runs/tiny/study.db'}"
    return Tiny(folder, toml, url, optuna.load_study(study_name="tiny", storage=url))


DIST = FloatDistribution(0.1, 10.0, log=True)


def synthetic(rows: list[tuple[dict[str, float], dict[str, float]]]) -> optuna.Study:
    """An in-memory study of COMPLETE trials with the given params and user attributes."""
    s = optuna.create_study(direction="maximize")
    for params, attrs in rows:
        s.add_trial(
            create_trial(
                params=params,
                distributions={k: DIST for k in params},
                value=attrs.get("objective", 0.0),
                user_attrs=attrs,
            )
        )
    return s


def test_heatmap_cell_is_the_trials_objective(tiny: Tiny) -> None:
    data = heatmap_data(tiny.ostudy, "stiffness", "damping")
    assert data.x_values == [0.1, 17.5] and data.y_values == [0.02, 1.5]
    assert data.x_log and data.y_log and data.z.shape == (1, 1, 2, 2)
    assert np.all(data.counts == 1)
    for t in tiny.ostudy.get_trials(states=(TrialState.COMPLETE,)):
        ix = data.x_values.index(t.params["stiffness"])
        iy = data.y_values.index(t.params["damping"])
        assert data.z[0, 0, iy, ix] == t.user_attrs["objective"] == t.value
    lp = heatmap_data(tiny.ostudy, "stiffness", "damping", "lp")
    assert lp.value == "learning_performance"


def test_heatmap_means_duplicates_leaves_nan_and_nests_outer_cells() -> None:
    rows = [
        ({"s": 1.0, "d": 1.0, "T": 1.0, "A": 1.0}, {"objective": 0.2}),
        ({"s": 1.0, "d": 1.0, "T": 1.0, "A": 1.0}, {"objective": 0.4}),
        ({"s": 2.0, "d": 1.0, "T": 1.0, "A": 1.0}, {"objective": 0.5}),
        ({"s": 2.0, "d": 3.0, "T": 2.0, "A": 5.0}, {"objective": 0.9}),
    ]
    data = heatmap_data(synthetic(rows), "s", "d", outer=("T", "A"))
    assert data.outer_values == ([1.0, 2.0], [1.0, 5.0])
    assert data.z.shape == (2, 2, 2, 2)
    assert data.z[0, 0, 0, 0] == pytest.approx(0.3) and data.counts[0, 0, 0, 0] == 2
    assert data.z[0, 0, 0, 1] == 0.5
    assert data.z[1, 1, 1, 1] == 0.9
    assert np.isnan(data.z[0, 0, 1, 0]) and np.isnan(data.z[0, 1]).all() and np.isnan(data.z[1, 0]).all()
    assert int(np.isfinite(data.z).sum()) == 3


def test_history_is_each_value_and_the_best_so_far(tiny: Tiny) -> None:
    h = history_data(tiny.ostudy)
    trials = tiny.ostudy.get_trials(states=(TrialState.COMPLETE,))
    assert h.value == "lp_x_hm" and h.direction == "maximize"
    assert h.number.tolist() == [t.number for t in trials]
    assert h.values.tolist() == [t.value for t in trials]
    assert h.best.tolist() == np.maximum.accumulate([t.value for t in trials]).tolist()
    hm = history_data(tiny.ostudy, "hm")
    assert hm.values.tolist() == [t.user_attrs["haptic_memory"] for t in trials]


def test_pareto_mask_on_known_points() -> None:
    points = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5], [0.4, 0.4], [1.0, 0.0], [0.5, 0.2]])
    assert pareto_mask(points).tolist() == [True, True, True, False, True, False]


def test_pareto_data_and_best_on_the_front(tiny: Tiny) -> None:
    rows = [({"s": float(i + 1)}, {"learning_performance": lp, "haptic_memory": hm, "objective": lp * hm})
            for i, (lp, hm) in enumerate([(1.0, 0.1), (0.6, 0.6), (0.5, 0.5), (0.2, 0.9)])]  # fmt: skip
    p = pareto_data(synthetic(rows), "lp_x_hm")
    assert (p.x, p.y, p.objective) == ("lp", "hm", "lp_x_hm")
    assert p.on_front.tolist() == [True, True, False, True] and p.best == 1
    assert p.best_label == "best lp_x_hm"
    real = pareto_data(tiny.ostudy)  # the stored study's own objective: lp_x_hm
    assert real.objective == "lp_x_hm" and len(real.number) == 4
    points = np.column_stack([real.x_values, real.y_values])
    naive = [not any((q >= pt).all() and (q > pt).any() for q in points) for pt in points]
    assert real.on_front.tolist() == naive
    best = max(complete_trials(tiny.ostudy), key=lambda t: (t.value, -t.number))
    assert real.best == best.number  # the study's best, as the summary picks it


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")  # set_metric_names
def test_pareto_data_is_in_the_pair_the_study_maximized() -> None:
    """An information objective's plot is the information pair, in bits (the issue: LP and HM,
    all near 1.0 at quick fidelity, although the study maximized the information objective)."""
    attrs = [  # (LP, HM, information of LP, of HM, information objective)
        (1.0, 1.0, 1.2, 0.3, 0.04), (1.0, 0.9, 1.5, 1.4, 0.2), (0.9, 1.0, 0.4, 1.5, 0.06),
    ]  # fmt: skip
    rows = [({"s": float(i + 1)}, {"learning_performance": a, "haptic_memory": b, "learning_information_bits": c,
              "haptic_information_bits": d, "information_objective": e, "objective": e})
            for i, (a, b, c, d, e) in enumerate(attrs)]  # fmt: skip
    study = synthetic(rows)
    study.set_metric_names(["info_lp_x_hm"])  # what open_study records
    assert stored_objective(study) == "info_lp_x_hm"
    p = pareto_data(study)
    assert (p.x, p.y) == ("info_lp", "info_hm") and p.x_values.tolist() == [1.2, 1.5, 0.4]
    assert p.x_label == "learning information [bits] (LP's companion)"
    assert p.y_label == "haptic information [bits] (HM's companion)"
    assert p.on_front.tolist() == [False, True, True] and p.best == 1
    accuracy = pareto_data(study, "pareto")  # the same trials in LP and HM
    assert (accuracy.x, accuracy.y) == ("lp", "hm") and accuracy.on_front.tolist() == [True, False, False]
    assert accuracy.best == 0 and accuracy.best_label == "best lp x hm on the front"
    assert accuracy.x_label == "learning performance LP (accuracy)"
    pair = optuna.create_study(directions=["maximize", "maximize"])
    pair.set_metric_names(["learning_information_bits", "haptic_information_bits"])
    assert stored_objective(pair) == "info_pareto"
    assert stored_objective(optuna.create_study()) == "lp_x_hm"  # none recorded


def test_axis_labels_carry_the_parameters_units() -> None:
    assert parameter_label("stiffness", "joints.stiffness_Nm_per_rad") == "stiffness S [Nm/rad]"
    assert parameter_label("damping", "joints.damping_Nms_per_rad") == "damping D [Nms/rad]"
    assert parameter_label("S", "joints.regions.caudal.stiffness_Nm_per_rad") == "S [Nm/rad]"
    assert parameter_label("s5", "joints.stiffness_Nm_per_rad[C5]") == "s5 S [Nm/rad]"
    assert parameter_label("period", "input.period_s") == "period T [s]"
    assert parameter_label("amplitude", "input.amplitude_deg") == "amplitude A [deg]"
    assert parameter_label("k1", "ligaments.first_stiffness_N_per_m") == "k1 [N/m]"
    assert parameter_label("ratio", "joints.regions.cranial.stiffness_ratio") == "ratio"
    assert parameter_label("stiffness") == "stiffness"  # no study file: no path, no unit
    assert parameter_unit("joints.friction_Nm") == "Nm" and parameter_unit("noise.seed") == ""


def test_a_sampled_study_is_drawn_as_its_points_and_a_grid_as_cells(tiny: Tiny) -> None:
    rows = [({"stiffness": s, "damping": d}, {"objective": v})
            for s, d, v in [(0.2, 0.15, 0.1), (1.3, 0.4, 0.7), (9.0, 0.8, 0.3)]]  # fmt: skip
    sampled = heatmap_data(synthetic(rows), "stiffness", "damping", study=load_study(tiny.toml))
    assert sampled.sampled and sampled.counts.sum() == 3 and sampled.counts.size == 9
    assert sampled.point_x.tolist() == [0.2, 1.3, 9.0] and sampled.point_y.tolist() == [0.15, 0.4, 0.8]
    assert sampled.point_value.tolist() == [0.1, 0.7, 0.3] and sampled.point_cell.tolist() == [[0, 0]] * 3
    assert (sampled.x_label, sampled.y_label) == ("stiffness S [Nm/rad]", "damping D [Nms/rad]")
    grid = heatmap_data(tiny.ostudy, "stiffness", "damping")  # the 2 x 2 grid, every cell filled
    assert not grid.sampled and len(grid.point_x) == 4
    assert grid.x_label == "stiffness"  # without the study file, the name alone


def test_importances_are_seeded_and_degrade_gracefully(tiny: Tiny) -> None:
    a, b = importance_data(tiny.ostudy), importance_data(tiny.ostudy)
    assert a == b and set(a.names) == {"stiffness", "damping"} and a.note == ""
    assert math.isclose(sum(a.importances), 1.0)
    one = importance_data(synthetic([({"s": 1.0}, {"objective": 0.5})]))
    assert one.names == [] and one.note == "needs at least 2 complete trials, found 1"


def test_paper_grid_levels() -> None:
    study = load_study(ROOT / "studies/paper_grid.toml")
    s_grid = study.parameters[0].grid()
    # The paper's S levels counted from 0: level 5 is 0.633 Nm/rad, level 9 is 2.767 Nm/rad.
    assert s_grid[5] == pytest.approx(0.633, abs=5e-4) and s_grid[9] == pytest.approx(2.767, abs=5e-4)
    assert len(s_grid) == 15 and s_grid[0] == pytest.approx(0.1) and s_grid[-1] == pytest.approx(17.5)
    d_grid = study.parameters[1].grid()
    assert len(d_grid) == 15 and d_grid[0] == pytest.approx(0.02) and d_grid[-1] == pytest.approx(1.5)
    assert [p.name for p in study.parameters[2:]] == ["period", "amplitude"]
    assert grid_size(study) == 15 * 15 * 3 * 4 == study.n_trials
    small = load_study(ROOT / "studies/paper_grid_small.toml")
    assert grid_size(small) == 16 and small.sampler == "grid"
    assert small.base.raw["input"]["amplitude_deg"] == 90.0 and small.base.raw["input"]["period_s"] == 1.0


def test_plot_cli_by_name_and_by_file(tiny: Tiny, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tiny.folder)
    out = tmp_path / "by_name"
    assert main(["plot", "tiny", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(PLOTS)
    assert capsys.readouterr().out.split() == [str(out / name) for name in PLOTS]
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "by_file"
    assert main(["plot", str(tiny.toml), "--storage", tiny.url, "--out", str(out)]) == 0
    assert all((out / name).stat().st_size > 0 for name in PLOTS)


def test_plot_cli_errors_write_nothing(tiny: Tiny, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "plots"
    assert main(["plot", "tiny", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "codesign: error: tiny: storage = 'sqlite:///runs/tiny/study.db': no such study database; "
        "run codesign optimize or sweep, or pass --storage\n"
    )
    assert main(["plot", "other", "--storage", tiny.url, "--out", str(out)]) == 2
    assert f"study = 'other': not in storage {tiny.url}; it holds: tiny" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_sweep_runs_the_whole_grid_once(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "sw.toml"
    path.write_text(tiny_toml("sw", n_trials=1))  # the sweep's budget is the grid, not n_trials
    assert main(["sweep", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["grid_size"] == 4 and summary["trials"]["complete"] == 4
    assert main(["sweep", str(path), "--json"]) == 0  # a finished grid evaluates nothing more
    capsys.readouterr()
    trials = optuna.load_study(study_name="sw", storage="sqlite:///runs/sw/study.db").get_trials()
    assert len(trials) == 4 and all(t.state == TrialState.COMPLETE for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 4


def test_sweep_refuses_a_study_that_is_not_a_grid(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "tpe.toml"
    path.write_text(tiny_toml("tpe", sampler="tpe"))
    assert main(["sweep", str(path)]) == 2
    assert capsys.readouterr().err == (
        f"codesign: error: {path}: sampler.name = 'tpe': codesign sweep runs grid studies only: "
        'set [sampler] name = "grid" and give every parameter levels or values, '
        "or run this study with codesign optimize\n"
    )
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("name", ["pareto_front", "heatmaps"])
def test_notebook_runs_against_the_tiny_study(name: str, tiny: Tiny, monkeypatch) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STUDY", str(tiny.toml))
    monkeypatch.setenv("CODESIGN_NOTEBOOK_STORAGE", tiny.url)
    path = ROOT / "notebooks" / f"{name}.ipynb"
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "outputs must stay cleared"
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()  # raises CellExecutionError on any failing cell
    text = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    assert "tiny: 4 trials" in text and "TqdmWarning" not in text
    images = sum("image/png" in o.get("data", {}) for c in code for o in c.outputs)
    assert images == (3 if name == "pareto_front" else 5)


def test_discrimination_share_near_best_errors_and_rank_agreement() -> None:
    from codesign.search.analysis import discrimination_data

    values = [0.50, 0.49, 0.40, 0.30, 0.10]
    ses = [0.01, 0.01, 0.02, 0.01, 0.01]
    a = synthetic(
        [
            ({"stiffness": float(k + 1)}, {"objective": v, "objective_se": e})
            for k, (v, e) in enumerate(zip(values, ses, strict=True))
        ]
    )
    # The second study: the same designs under other draws (a noise_seed parameter, ignored),
    # the last two swapped in rank.
    b_vals = [0.52, 0.47, 0.41, 0.05, 0.20]
    b = synthetic(
        [({"stiffness": float(k + 1), "noise_seed": 1.0}, {"objective": v}) for k, v in enumerate(b_vals)]
    )
    d = discrimination_data(a, b, "lp_x_hm", within=0.05)
    assert d.n_designs == 5 and d.best == 0.50 and d.best_se == 0.01 and d.best_params == {"stiffness": 1.0}
    assert d.share_within == pytest.approx(2 / 5)  # 0.50 and 0.49 >= 0.475
    # 0.49: gap 0.01 < 2 sqrt(2) 0.01; 0.40: gap 0.10 > 2 sqrt(0.0005)
    assert d.n_indistinguishable == 2
    assert d.n_common == 5 and d.spearman == pytest.approx(0.9)  # one swap of 5: 1 - 6 * 2 / 120
    diff = np.array(values) - np.array(b_vals)
    assert d.draw_sd == pytest.approx(diff.std(ddof=1) / np.sqrt(2)) and d.mean_se == pytest.approx(0.012)
    alone = discrimination_data(a)
    assert math.isnan(alone.spearman) and alone.n_common == 0


def test_discrimination_cli(tiny: Tiny, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tiny.folder)
    assert main(["discrimination", "tiny", "tiny", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"lp_x_hm", "info_lp_x_hm"}
    assert out["lp_x_hm"]["n_designs"] == 4 and out["lp_x_hm"]["n_common"] == 4
    assert main(["discrimination", "nosuchstudy"]) == 2


def test_plots_leave_out_a_heatmap_no_trial_records(tmp_path: Path, caplog) -> None:
    """Trials without an ESP index (e.g. recorded by robot logs or an older version) used to
    crash the heatmap with an IndexError; it is now left out with a warning."""
    from codesign.app.study_plots import write_study_plots

    ostudy = optuna.create_study(study_name="no_esp")
    dist = FloatDistribution(0.01, 10.0, log=True)
    for s, d in [(0.3, 0.05), (0.3, 0.5), (3.0, 0.05), (3.0, 0.5)]:
        ostudy.add_trial(
            create_trial(
                params={"S": s, "D": d},
                distributions={"S": dist, "D": dist},
                value=0.5,
                user_attrs={"learning_performance": 0.8, "haptic_memory": 0.6, "lp_x_hm": 0.48},
            )
        )
    with caplog.at_level("WARNING", logger="codesign.app.study_plots"):
        paths = write_study_plots(ostudy, None, tmp_path / "plots")
    names = sorted(p.name for p in paths)
    assert "heatmap_esp.png" not in names and "heatmap_lp.png" in names and "history.png" in names
    assert (
        "no complete trial records a finite esp_index over S and D: heatmap_esp.png not drawn" in caplog.text
    )
