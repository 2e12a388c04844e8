"""The time-step convergence study (``codesign bench convergence``): its comparison logic on
rows made by hand, one tiny study at quick fidelity, and the command's wiring."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from codesign.app import convergence_bench as cb
from tests.conftest import ROOT


def _row(body: str, setting: str, seed: int, value: float, se: float = 0.01, **kw: object) -> dict:
    row: dict = {"body": body, "setting": setting, "seed": seed, "diverged": None}
    for key in cb.CONVERGENCE_SCORES:
        row[key] = value
        row[f"{key}_se"] = math.nan if key == "esp_index" else se
    row.update(seconds_simulation=1.0, seconds_readout=0.5)
    row.update(kw)
    return row


def test_summarize_compares_means_with_the_reference_spread() -> None:
    ref = [_row("b", "16 implicitfast", s, v) for s, v in enumerate((0.50, 0.54, 0.46))]  # std 0.04
    near = [_row("b", "4 implicitfast", s, v) for s, v in enumerate((0.53, 0.55, 0.50))]  # +0.027
    far = [_row("b", "2 implicitfast", s, v) for s, v in enumerate((0.56, 0.58, 0.55))]  # +0.063
    out = cb.summarize([*far, *near, *ref], "16 implicitfast")
    hm = out["settings"]["4 implicitfast"]["bodies"]["b"]["haptic_memory"]
    assert hm["difference"] == pytest.approx(0.0266667, abs=1e-6)
    assert hm["spread"] == pytest.approx(0.04)  # the seed std beats the reported SE 0.01
    assert hm["within"]
    assert out["settings"]["4 implicitfast"]["passes"]
    assert not out["settings"]["2 implicitfast"]["passes"]
    assert out["settings"]["16 implicitfast"]["passes"]
    assert out["chosen"] == "4 implicitfast"  # the cheapest passing one, not the reference


def test_summarize_uses_the_reported_se_and_fails_divergence() -> None:
    ref = [_row("b", "8 implicitfast", s, 0.5, se=0.05) for s in range(2)]  # no seed spread
    close = [_row("b", "4 implicitfast", s, 0.54, se=0.05) for s in range(2)]  # within the SE
    nan = {k: math.nan for k in cb.CONVERGENCE_SCORES}
    broken = [_row("b", "4 RK4", s, 0.5, diverged="bad QACC", **nan) for s in range(2)]
    out = cb.summarize([*close, *broken, *ref], "8 implicitfast")
    lp = out["settings"]["4 implicitfast"]["bodies"]["b"]["learning_performance"]
    assert lp["spread"] == pytest.approx(0.05)
    # The ESP index has no reported SE and no seed spread here: nothing to be within.
    assert not out["settings"]["4 implicitfast"]["bodies"]["b"]["esp_index"]["within"]
    assert out["settings"]["4 RK4"]["diverged"] == 2 and not out["settings"]["4 RK4"]["passes"]
    assert out["chosen"] == "8 implicitfast"
    with pytest.raises(ValueError, match="reference"):
        cb.summarize(close, "8 implicitfast")


def test_bodies_are_those_of_the_bodies_study() -> None:
    study = tomllib.loads((ROOT / "studies/paper/bodies.toml").read_text())
    presets = study["parameters"][0]["presets"]
    got = {
        k: (v["joints"]["stiffness_Nm_per_rad"], v["joints"]["damping_Nms_per_rad"])
        for k, v in presets.items()
    }
    assert got == cb.BODIES
    assert study["parameters"][1]["presets"]["rapid"]["input"] == cb.INPUT


def test_study_at_quick_fidelity_on_one_body() -> None:
    rows: list[dict] = []
    out = cb.convergence_study(
        cb.uniform_base(),
        fidelity="quick",
        overrides={"n_combinations": 1, "n_periods": 6, "n_washout": 3},
        settings=[(2, "implicitfast"), (4, "RK4")],
        reference=(4, "implicitfast"),
        bodies={"rigid": cb.BODIES["rigid"]},
        seeds=(0, 1),
        on_run=rows.append,
    )
    assert rows == out["runs"] and len(rows) == 6  # 3 settings x 2 seeds, the reference added
    summary = out["summary"]
    assert set(summary["settings"]) == {"2 implicitfast", "4 RK4", "4 implicitfast"}
    # RK4 at 4 substeps is explicit in the servo and the joint damping: it diverges, recorded.
    assert all(r["diverged"] for r in rows if r["setting"] == "4 RK4")
    assert not summary["settings"]["4 RK4"]["passes"]
    good = [r for r in rows if r["diverged"] is None]
    assert all(0 <= r["learning_performance"] <= 1 and r["esp_index"] > 0 for r in good)
    # Common random numbers: the seeds give different draws, the differences are the means'.
    ref = [r["haptic_memory"] for r in rows if r["setting"] == "4 implicitfast"]
    two = [r["haptic_memory"] for r in rows if r["setting"] == "2 implicitfast"]
    entry = summary["settings"]["2 implicitfast"]["bodies"]["rigid"]["haptic_memory"]
    assert entry["difference"] == pytest.approx(np.mean(two) - np.mean(ref))
    assert summary["chosen"] in {"2 implicitfast", "4 implicitfast"}
    with pytest.raises(ValueError, match="seeds"):
        cb.convergence_study(cb.uniform_base(), fidelity="quick", seeds=(1, 1))


def test_bench_convergence_command(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    from codesign.app.cli import main

    calls: list[dict] = []

    def fake(morph, **kw):  # noqa: ANN001, ANN003, ANN202
        calls.append({"morph": morph, **kw})
        kw["on_run"]({"body": "low", "setting": "4 implicitfast", "seed": 0})
        return {"noise": {"summary": {"chosen": "4 implicitfast"}}, "raw": None}

    monkeypatch.setattr(cb, "convergence_bench", fake)
    code = main(["bench", "convergence", "--seeds", "2", "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["convergence"]["noise"]["summary"]["chosen"] == "4 implicitfast"
    assert calls[0]["morph"] is None  # the bodies study's uniform base
    assert calls[0]["n_seeds"] == 2 and calls[0]["fidelity"] == "reduced" and not calls[0]["raw"]
    with pytest.raises(SystemExit):  # argparse's usage error, before anything runs
        main(["bench", "convergence", "--fidelity", "slow"])
    assert len(calls) == 1


def test_summarize_pairs_a_setting_run_on_fewer_seeds() -> None:
    ref = [_row("b", "16 implicitfast", s, v) for s, v in enumerate((0.40, 0.50, 0.60))]
    euler = [_row("b", "4 Euler", 0, 0.45)]  # seed 0 only: against 0.40, not the mean 0.50
    out = cb.summarize([*euler, *ref], "16 implicitfast")
    lp = out["settings"]["4 Euler"]["bodies"]["b"]["learning_performance"]
    assert lp["difference"] == pytest.approx(0.05)
    assert lp["relative_difference"] == pytest.approx(0.125)
    assert lp["spread"] == pytest.approx(0.1)
    assert math.isnan(lp["seed_std"])
