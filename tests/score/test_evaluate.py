from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codesign.design.spec import default_morphology
from codesign.exceptions import SpecError
from codesign.score import metrics
from codesign.score.evaluate import evaluate, evaluate_recording, evaluation_key
from codesign.score.fidelity import FIDELITIES, apply_fidelity, resolve_fidelity
from codesign.score.registry import SCORES, stored_keys
from codesign.sim.simulate import acquire
from tests.conftest import ROOT

TINY = {"n_initial_states": 3, "n_periods": 3, "n_washout": 1, "n_train": 2, "n_combinations": 2}
TIMINGS = ("seconds_simulation", "seconds_readout")


@pytest.fixture(scope="module")
def tiny_eval():
    return evaluate(default_morphology(), "quick", TINY)


def test_scores_are_consistent_with_the_curve(tiny_eval) -> None:
    ev = tiny_eval
    assert ev.n_classes == 3 and ev.chance == pytest.approx(1 / 3)
    assert ev.accuracy_mean.shape == (70,) and ev.time_s[1] == pytest.approx(10 / 700)
    assert ev.learning_performance == pytest.approx(ev.accuracy_mean.max())
    assert ev.haptic_memory == pytest.approx(ev.accuracy_mean[: 17 + 1].mean())  # t <= T/4 = 0.25 s
    assert ev.objective == pytest.approx(ev.learning_performance * ev.haptic_memory)
    assert ev.esp_index >= 0 and ev.esp_sigma.shape == (700, 17)
    assert -1 <= ev.silhouette_max <= 1 and 0 <= ev.silhouette_max_time_s < 1
    assert 0 < ev.collision_time_s < 1
    assert ev.posture_xz.shape == (24, 20, 2)
    # The neck's base point never moves; the beak tip is the last point.
    assert np.ptp(ev.posture_xz[:, 0], axis=0) == pytest.approx([0, 0])
    np.testing.assert_allclose(ev.posture_xz[0, 0], [0.0, 1.0])


def test_same_seed_same_scores(tiny_eval) -> None:
    again = evaluate(default_morphology(), "quick", TINY)
    np.testing.assert_array_equal(again.accuracy_mean, tiny_eval.accuracy_mean)
    assert again.esp_index == tiny_eval.esp_index and again.silhouette_max == tiny_eval.silhouette_max


def test_every_score_of_the_registry_is_an_attribute_and_the_json_has_every_evaluations(tiny_eval) -> None:
    out = tiny_eval.to_json()
    for s in SCORES:
        for k in stored_keys(s):
            value = getattr(tiny_eval, k)
            if s.analysis is None:
                assert value == tiny_eval.scores[k] and (out[k] is None or out[k] == value), k
            else:  # an analysis this evaluation did not run
                assert math.isnan(value) and k not in out, k
    assert tiny_eval.objective == pytest.approx(tiny_eval.learning_performance * tiny_eval.haptic_memory)
    with pytest.raises(AttributeError, match="no_such_score"):
        _ = tiny_eval.no_such_score


def test_the_rank_analysis_records_the_effective_rank_and_only_its_key_changes() -> None:
    fid = resolve_fidelity("quick", TINY)
    morph = apply_fidelity(default_morphology(), fid)
    rec = acquire(morph)
    plain = evaluate_recording(rec, fid)
    ranked = evaluate_recording(rec, fid, ("rank",))
    expected = metrics.readout_effective_rank(rec.data, fid.readout)
    assert ranked.effective_rank == expected and ranked.extras == {"effective_rank": expected}
    n_trials, n_features = 3 * 3 * 2, 70 * len(rec.channels)
    assert 1 < expected <= min(n_trials, n_features)
    out, before = ranked.to_json(), plain.to_json()
    assert out["effective_rank"] == expected and "effective_rank" not in before
    assert {k: v for k, v in out.items() if k not in TIMINGS} == {
        k: v for k, v in before.items() if k not in TIMINGS
    } | {"effective_rank": expected}
    key = evaluation_key(morph, fid)
    assert evaluation_key(morph, fid, ("rank",)) != key == evaluation_key(morph, fid, ())


def test_esp_index_matches_the_metric_on_recorded_joints() -> None:
    # Direct oracle: the evaluation's ESP index is the class mean of metrics.esp_index.
    from codesign.score.fidelity import apply_fidelity
    from codesign.sim.simulate import acquire

    fid = resolve_fidelity("quick", TINY)
    rec = acquire(apply_fidelity(default_morphology(), fid))
    c, n, p, s, _ = rec.data.shape
    expected = np.mean([metrics.esp_index(rec.data[k][..., :17].reshape(n, p * s, 17)) for k in range(c)])
    assert evaluate(default_morphology(), fid).esp_index == pytest.approx(expected)


def test_presets_match_the_issue() -> None:
    paper = FIDELITIES["paper"]
    assert (paper.class_set, paper.sampling_rate_Hz, paper.delta_t, paper.bits) == ("nine", 700.0, 10, 12)
    assert FIDELITIES["quick"].class_set == "three"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"n_trian": 2}, "fidelity: n_trian = 2: unknown field; allowed: class_set,"),
        ({"delta_t": "10"}, "fidelity: delta_t = '10': expected int"),
        ({"n_train": 4}, "fidelity: n_train = 4: expected 1 <= n_train < n_initial_states = 4"),
    ],
)
def test_bad_fidelity_overrides(overrides: dict, message: str) -> None:
    with pytest.raises(SpecError) as info:
        resolve_fidelity("quick", overrides)
    assert str(info.value).startswith(message)


def test_cli_evaluate_json_and_plots(tmp_path: Path) -> None:
    args = [
        "evaluate",
        "morphologies/uniform.toml",
        "--fidelity",
        "quick",
        "--json",
        "--plots",
        str(tmp_path),
    ]
    for key, value in TINY.items():
        args += ["--set", f"{key}={value}"]
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", *args], capture_output=True, text=True, cwd=ROOT
    )
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    for key in (
        "learning_performance", "haptic_memory", "objective", "esp_index", "silhouette_max",
        "accuracy_curve", "chance", "seconds_simulation", "seconds_readout",
    ):  # fmt: skip
        assert key in out
    assert len(out["accuracy_curve"]["mean"]) == len(out["accuracy_curve"]["std"]) == 70
    assert out["objective"] == pytest.approx(out["learning_performance"] * out["haptic_memory"])
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["accuracy_curve.png", "esp_sigma.png", "posture.png", "silhouette.png", "traces.png"]
    assert all(p.stat().st_size > 5000 for p in tmp_path.glob("*.png"))


def test_cli_evaluate_quick_end_to_end() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "evaluate", "morphologies/uniform.toml", "--fidelity", "quick", "--json"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["chance"] < out["learning_performance"] <= 1.0


def test_cli_bad_fidelity_exits_2() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "evaluate", "--fidelity", "fast"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert result.returncode == 2
    assert (
        result.stderr
        == "codesign: error: --fidelity: fidelity = 'fast': expected one of: quick, reduced, paper\n"
    )


def test_a_design_that_never_touches_the_plate_scores_at_chance_and_gives_valid_json() -> None:
    from codesign.design.spec import morphology_from_dict

    far = morphology_from_dict(
        {"name": "far", "environment": {"plate_x_m": 5.0}, "noise": {"enabled": False}}
    )
    ev = evaluate(far, "quick", TINY)
    out = ev.to_json()
    assert out["collision_time_s"] is None
    json.dumps(out, allow_nan=False)
    # Plate classes differ only in contact damping: with no contact nothing tells them apart.
    np.testing.assert_allclose(ev.accuracy_mean, ev.chance)


def test_the_noise_itself_carries_no_class_information() -> None:
    # The draws are keyed by class, state and period; without a contact they must still not
    # tell the classes apart on held-out initial states (no leak through the common numbers).
    from codesign.design.spec import morphology_from_dict

    far = morphology_from_dict({"name": "far", "environment": {"plate_x_m": 5.0}})
    ev = evaluate(far, "quick", {**TINY, "n_initial_states": 4, "n_train": 3, "n_combinations": 4})
    assert abs(ev.accuracy_mean.mean() - ev.chance) < 0.1
    assert ev.haptic_information_bits < 0.05 and ev.information_curve_bits.mean() < 0.05


def test_continuous_companions_and_standard_errors_are_reported(tiny_eval) -> None:
    ev = tiny_eval
    assert ev.noise_enabled
    out = ev.to_json()
    from codesign.score.evaluate import SCORE_KEYS

    for key in SCORE_KEYS:
        assert key in out
    # The companions are what the readout's held-out probabilities say (metrics.score_curve).
    assert ev.probability_curve.shape == ev.information_curve_bits.shape == (70,)
    assert ev.learning_probability == pytest.approx(ev.probability_curve.max())
    assert ev.haptic_information_bits == pytest.approx(ev.information_curve_bits[:18].mean())
    assert 0 <= ev.information_objective <= 1
    assert ev.information_objective == pytest.approx(
        ev.learning_information_bits * ev.haptic_information_bits / np.log2(3) ** 2
    )
    assert ev.haptic_memory_se > 0 and np.isfinite(ev.objective_se)
    assert len(out["accuracy_curve"]["probability"]) == 70
    # The sensor never reports more than the MMS101's rating; the contact's own peak is kept.
    assert ev.peak_force_vertical_N > 0


def test_noise_draws_average_the_scores_and_widen_the_error() -> None:
    from codesign.design.spec import deep_merge, morphology_from_dict

    one = evaluate(default_morphology(), "quick", TINY)
    two = evaluate(default_morphology(), "quick", {**TINY, "n_noise_draws": 2})
    seed1 = morphology_from_dict(deep_merge(default_morphology().raw, {"noise": {"seed": 1}}), "<seed 1>")
    other = evaluate(seed1, "quick", TINY)
    assert two.haptic_memory == pytest.approx((one.haptic_memory + other.haptic_memory) / 2)
    assert two.seconds_simulation > one.seconds_simulation
    within = np.sqrt((one.haptic_memory_se**2 + other.haptic_memory_se**2) / 2 / 2)
    assert two.haptic_memory_se >= within - 1e-12


def test_noise_off_gives_the_idealized_evaluation() -> None:
    from codesign.design.spec import deep_merge, morphology_from_dict

    ideal = morphology_from_dict(
        deep_merge(default_morphology().raw, {"noise": {"enabled": False}}), "<ideal>"
    )
    a = evaluate(ideal, "quick", TINY)
    b = evaluate(ideal, "quick", {**TINY, "n_noise_draws": 3})  # no noise: one draw is all there is
    assert not a.noise_enabled
    np.testing.assert_array_equal(a.accuracy_mean, b.accuracy_mean)
    assert a.seconds_simulation == pytest.approx(b.seconds_simulation, rel=2.0)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"C": 0.0}, "fidelity: C = 0.0: expected a finite number > 0"),
        # The readout's own rules (ReadoutSettings), named for the fidelity.
        ({"delta_t": 0}, "fidelity: delta_t = 0: expected an integer >= 1 [samples]"),
        ({"n_combinations": 0}, "fidelity: n_combinations = 0: expected an integer >= 1"),
        ({"n_noise_draws": 0}, "fidelity: n_noise_draws = 0: expected an integer in [1, 64]"),
        ({"washout_tolerance": -0.1}, "fidelity: washout_tolerance = -0.1: expected a number in [0.0, 1.0]"),
        ({"washout_tolerance": 2.0}, "fidelity: washout_tolerance = 2.0: expected a number in [0.0, 1.0]"),
    ],
)
def test_bad_readout_and_draw_settings(overrides: dict, message: str) -> None:
    with pytest.raises(SpecError) as info:
        resolve_fidelity("quick", overrides)
    assert str(info.value) == message


def test_a_fidelity_gives_its_readout_settings_whole() -> None:
    from codesign.readout import ReadoutSettings

    fid = resolve_fidelity("paper", {"C": 0.3, "interval_samples": "last", "seed": 2})
    assert fid.readout == ReadoutSettings(
        delta_t=10, n_train=8, n_combinations=5, seed=2, C=0.3, n_jobs=-1, interval_samples="last"
    )
    assert (fid.readout.tol, fid.readout.max_iter, fid.readout.max_nodes) == (1e-4, 1000, None)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        # Issue 16: each of these was accepted; the first three failed after simulating with a
        # traceback, inf printed "Infinity" in --json, a Delta t past the period gave one node.
        ({"seed": -1}, "fidelity: seed = -1: expected an integer >= 0"),
        ({"n_jobs": 0}, "fidelity: n_jobs = 0: expected -1 (every CPU) or 1 ... "),
        ({"n_jobs": 100_000}, "fidelity: n_jobs = 100000: expected -1 (every CPU) or 1 ... "),
        ({"joint_noise_rad": float("nan")}, "fidelity: joint_noise_rad = nan: expected a finite number"),
        ({"joint_noise_rad": -1.0}, "fidelity: joint_noise_rad = -1.0: expected a number >= 0"),
        ({"force_noise_N": float("inf")}, "fidelity: force_noise_N = inf: expected a finite number"),
        (
            {"sampling_rate_Hz": 1e12},
            "fidelity: sampling_rate_Hz = 1000000000000.0: expected a number > 0 and <= 10000 [Hz]",
        ),
        ({"n_periods": 100_000}, "fidelity: n_periods = 100000: expected an integer >= 1 and <= 1000"),
        ({"n_washout": 8}, "fidelity: n_washout = 8: expected fewer washout periods than n_periods = 8"),
        ({"bits": 0}, "fidelity: bits = 0: expected an integer >= 1 and <= 32"),
        ({"class_set": "five"}, "fidelity: class_set = 'five': expected one of: nine, three"),
    ],
)
def test_every_fidelity_field_is_finite_and_in_range(overrides: dict, message: str) -> None:
    with pytest.raises(SpecError) as info:
        resolve_fidelity("quick", overrides)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_delta_t_longer_than_a_period_is_refused_before_simulating(monkeypatch: pytest.MonkeyPatch) -> None:
    import codesign.score.evaluate as evaluation

    def no_simulation(*args: object, **kwargs: object) -> None:
        raise AssertionError("simulated")

    monkeypatch.setattr(evaluation, "acquire", no_simulation)
    with pytest.raises(SpecError) as info:
        evaluate(default_morphology(), "quick", {"delta_t": 100_000})
    assert str(info.value) == (
        "fidelity: delta_t = 100000: expected at most the 700 samples of one period (1 s at 700 Hz)"
    )


@pytest.mark.parametrize(
    "setting",
    [
        "force_noise_N=inf",
        "seed=-1",
        "n_jobs=0",
        "joint_noise_rad=nan",
        "joint_noise_rad=-1",
        "delta_t=100000",
        "interval_samples=every",
        "interval_samples=2.5",
    ],
)
def test_cli_bad_fidelity_value_is_one_line_before_simulating(
    setting: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import codesign.score.evaluate as evaluation
    from codesign.app.cli import main

    monkeypatch.setattr(evaluation, "acquire", None)  # simulating would be a TypeError
    assert main(["evaluate", "--set", setting, "--json"]) == 2
    out, err = capsys.readouterr()
    key = setting.partition("=")[0]
    assert out == "" and err.startswith(f"codesign: error: fidelity: {key} = ") and err.count("\n") == 1


def test_cli_json_is_valid_json_even_with_nan_and_infinity(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import codesign.score.evaluate as evaluation
    from codesign.app.cli import main

    class Fake:
        def to_json(self) -> dict:
            return {"objective": float("nan"), "curve": [1.0, float("inf")], "n": np.int64(3)}

    monkeypatch.setattr(evaluation, "evaluate", lambda *args, **kwargs: Fake())
    assert main(["evaluate", "--json"]) == 0

    def refuse(constant: str) -> None:
        raise ValueError(f"not JSON: {constant}")

    out = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert out == {"objective": None, "curve": [1.0, None], "n": 3}


@pytest.mark.parametrize(
    ("value", "shown"),
    [("every", "'every'"), (0, "0"), (11, "11"), (True, "True"), (2.5, "2.5")],
)
def test_bad_interval_samples_is_one_line_naming_what_is_allowed(value: object, shown: str) -> None:
    with pytest.raises(SpecError) as info:
        resolve_fidelity("quick", {"interval_samples": value})
    assert str(info.value) == (
        f"fidelity: interval_samples = {shown}: expected 'last', 'all' or an integer in [1, 10] "
        "(samples kept per interval of delta_t = 10)"
    )
    with pytest.raises(SpecError) as info:  # checked against the delta_t it comes with
        resolve_fidelity("quick", {"interval_samples": 6, "delta_t": 5})
    assert str(info.value).endswith("an integer in [1, 5] (samples kept per interval of delta_t = 5)")


def test_interval_samples_words_and_counts_are_accepted() -> None:
    assert FIDELITIES["quick"].interval_samples == "all"  # the default: every sample, by the paper's text
    for value in ("all", "last", 1, 4, 10):
        assert resolve_fidelity("quick", {"interval_samples": value}).interval_samples == value


def test_the_evaluation_key_counts_the_samples_per_interval() -> None:
    from codesign.score.evaluate import evaluation_key

    morph = default_morphology()

    def key(value: object) -> str:
        return evaluation_key(morph, resolve_fidelity("quick", {"interval_samples": value}))

    # Every sample per interval is the default; one sample keeps the keys it was stored with.
    assert key("all") == key(10) == evaluation_key(morph, "quick")  # the same samples, the same numbers
    assert key("last") == key(1) != key("all")
    assert len({key("last"), key(2), key("all")}) == 3


def test_interval_samples_reaches_every_readout_of_an_evaluation(monkeypatch: pytest.MonkeyPatch) -> None:
    # The accuracy curve, the per-joint curves and the real-time windows all read out the
    # samples the fidelity names.
    from codesign.app.readout_bench import synthetic_recordings
    from codesign.readout import ReadoutSettings, accuracy, realtime
    from codesign.score.evaluate import evaluate_recording
    from codesign.score.fidelity import apply_fidelity
    from codesign.sim.simulate import Recording

    fid = resolve_fidelity(
        "quick", {**TINY, "sampling_rate_Hz": 100.0, "interval_samples": "all", "n_jobs": 1}
    )
    morph = apply_fidelity(default_morphology(), fid)
    channels = morph.sensors.channel_names
    data = synthetic_recordings(3, 3, 2, 100, len(channels), f_s=100.0, seed=1)
    rec = Recording(morph, data, np.arange(100) / 100.0, tuple(channels), np.zeros((3, 17)), {})
    seen: list[object] = []
    for module, name in ((accuracy, "accuracy_curve"), (realtime, "accuracy_vs_window")):
        real = getattr(module, name)

        def spy(*args: object, _real=real, **kwargs: object) -> object:
            settings = next(a for a in (*args, *kwargs.values()) if isinstance(a, ReadoutSettings))
            seen.append(settings.interval_samples)
            return _real(*args, **kwargs)

        monkeypatch.setattr(module, name, spy)
    ev = evaluate_recording(rec, fid, ("per_joint", "realtime"))
    assert len(seen) == 1 + 17 + 1 + 1 and set(seen) == {"all"}  # curve, joints, all joints, windows
    assert ev.to_json()["fidelity"]["interval_samples"] == "all"
