"""codesign.search.relation and ``codesign ipc-relation``: IPC against LP and HM across designs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import optuna
import pytest
from optuna.distributions import FloatDistribution
from scipy import stats

from codesign.app.cli import main
from codesign.exceptions import SpecError
from codesign.search.relation import capacity_relation, trial_capacities
from codesign.store.record import TrialRecord


def _study(name: str, ipc: np.ndarray, lp_x_hm: np.ndarray, storage: str | None = None) -> optuna.Study:
    """A stored study of designs whose trials recorded the IPC analysis and the scores."""
    study = optuna.create_study(study_name=name, storage=storage, directions=["maximize"])
    for k, (c, v) in enumerate(zip(ipc, lp_x_hm, strict=True)):
        groups = {
            "all": {"total": c, "memory_capacity": c / 2, "by_degree": [c / 2, c / 3, c / 6], "rank": 19},
            "joints": {"total": c * 0.9, "memory_capacity": c / 2, "by_degree": [c / 2, c / 3, c / 6], "rank": 17},
        }  # fmt: skip
        attrs = TrialRecord.from_attrs({
            "objective": float(v), "learning_performance": 1.0, "haptic_memory": float(v),
            "information_objective": float(v) / 2, "ipc": {"groups": groups}, "ipc_total": float(c),
            "memory_capacity": float(c) / 2,
        }).attrs()  # fmt: skip
        study.add_trial(
            optuna.trial.create_trial(
                params={"x": float(k)},
                distributions={"x": FloatDistribution(0, 100)},
                values=[float(v)],
                user_attrs=attrs,
            )
        )
    return study


def test_spearman_per_study_and_the_seed_spread_match_scipy() -> None:
    rng = np.random.default_rng(0)
    ipc = rng.uniform(1, 6, 20)
    seed0 = ipc + rng.normal(0, 1, 20)  # LP x HM rises with the IPC, noisily
    seed1 = ipc + rng.normal(0, 1, 20)
    rel = capacity_relation([_study("a", ipc, seed0), _study("b", ipc, seed1)])
    expected = [stats.spearmanr(ipc, s).statistic for s in (seed0, seed1)]
    np.testing.assert_allclose(rel.rho["ipc"]["lp_x_hm"], expected)
    mean, lo, hi = rel.spread("ipc", "lp_x_hm")
    assert mean == pytest.approx(np.mean(expected)) and (lo, hi) == (min(expected), max(expected))
    assert rel.rho["degree_2"]["lp_x_hm"] == pytest.approx(expected)  # a multiple of the total: same ranks
    assert math.isnan(rel.rho["ipc"]["lp"][0])  # LP constant: no rank correlation
    assert rel.measures == ("ipc", "memory_capacity", "degree_2", "degree_3", "ipc_joints")
    q = rel.quartiles[0]
    order = np.argsort(-ipc)
    assert q["top_quarter_lp_x_hm"] == pytest.approx(seed0[order[:5]].mean())
    assert q["bottom_quarter_lp_x_hm"] == pytest.approx(seed0[order[-5:]].mean())
    assert q["best_rank_by_ipc"] == 1 + int(np.flatnonzero(order == np.argmax(seed0))[0])


def test_a_trial_without_the_ipc_is_left_out_and_none_at_all_is_an_error() -> None:
    assert trial_capacities(TrialRecord.from_attrs({"objective": 0.5})) == {}
    plain = optuna.create_study(study_name="plain", directions=["maximize"])
    plain.add_trial(
        optuna.trial.create_trial(params={}, distributions={}, values=[0.5], user_attrs={"objective": 0.5})
    )
    with pytest.raises(
        SpecError, match=r"plain: analyses = 'no trial with the IPC': expected a study run with"
    ):
        capacity_relation([plain])


def test_ipc_relation_command_prints_the_table_and_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"sqlite:///{(tmp_path / 'db.sqlite').as_posix()}"
    ipc = np.arange(1.0, 9.0)
    _study("grid0", ipc, ipc / 10, url)
    _study("grid1", ipc, ipc[::-1] / 10, url)
    assert main(["ipc-relation", "grid0", "grid1", "--storage", url, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (
        out["spearman"]["ipc"]["lp_x_hm"]["rho"] == [1.0, -1.0]
        and out["spearman"]["ipc"]["lp_x_hm"]["mean"] == 0
    )
    assert out["n_trials"] == [8, 8] and out["quartiles"][0]["best_rank_by_ipc"] == 1
    assert main(["ipc-relation", "grid0", "grid1", "--storage", url]) == 0
    text = capsys.readouterr().out
    assert (
        "Spearman rho, mean [min, max] over grid0, grid1 (8, 8 trials)" in text and "memory_capacity" in text
    )
