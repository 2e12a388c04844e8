"""Issue 16, point 4: bounded memory and processes. An acquisition or evaluation that cannot fit
is refused before it allocates (exit 2, one line with the estimate and the limit); --n-jobs is
capped at the CPUs."""

from __future__ import annotations

import os
import tracemalloc
from pathlib import Path

import mujoco
import pytest

from codesign.app.cli import main
from codesign.design.changes import with_changes
from codesign.design.spec import default_morphology
from codesign.exceptions import ResourceLimitError, SpecError
from codesign.score.evaluate import evaluate, evaluation_memory_bytes
from codesign.score.fidelity import max_jobs, resolve_fidelity
from codesign.sim.model import build
from codesign.sim.simulate import (
    MEMORY_LIMIT_ENV,
    SENSOR_SIZE,
    STATE_SIZE,
    acquire,
    acquisition_memory_bytes,
    memory_limit_bytes,
    state_size,
)
from tests.conftest import ROOT


@pytest.fixture
def mujoco_calls(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """What the code under test asks MuJoCo for: a model compiled, its data allocated, a rollout.
    Each is recorded and refused, so an empty list after a refusal proves that the refusal came
    before any model was built or simulated (what "at once" means, whatever the machine's load)."""
    calls: list[str] = []

    def refuse(name: str) -> object:
        def call(*args: object, **kwargs: object) -> None:
            calls.append(name)
            raise AssertionError(f"{name} before the refusal")

        return call

    monkeypatch.setattr(mujoco.MjSpec, "compile", refuse("MjSpec.compile"))
    monkeypatch.setattr(mujoco, "MjData", refuse("MjData"))
    monkeypatch.setattr("mujoco.rollout.Rollout", refuse("Rollout"))
    return calls


def test_the_mujoco_guard_sees_a_simulation(mujoco_calls: list[str]) -> None:
    # The check the refusals below rely on: a simulation that starts is seen at its first step.
    with pytest.raises(AssertionError, match="MjSpec.compile before the refusal"):
        acquire(default_morphology(), n_initial_states=1, n_periods=1)
    assert mujoco_calls == ["MjSpec.compile"]


def test_simulate_over_the_memory_limit_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1e6")
    assert main(["simulate", "--classes", "1", "--initial-states", "1", "--periods", "7", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("codesign: error: the acquisition of design 'paper_best' needs about ")
    assert err.endswith(
        "of memory (1 trajectories x 7 periods x 700 samples x 4 substeps, 19 channels); "
        f"the limit is 1 MB ({MEMORY_LIMIT_ENV})\n"
    )


def test_100000_periods_are_refused_before_anything_is_allocated(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], mujoco_calls: list[str]
) -> None:
    # Issue 16's case: it grew without limit (about 21 GB of output on a 23 GB machine). Since
    # issue 28 the spec's cap of 1000 periods refuses it first; within the caps, the memory.
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(16 * 10**9))
    tracemalloc.start()
    code = main(["simulate", "--periods", "100000"])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert code == 2 and mujoco_calls == [] and peak < 50 * 10**6
    assert capsys.readouterr().err == (
        "codesign: error: --periods: periods = 100000: expected an integer >= 1 and <= 1000\n"
    )
    assert main(["simulate", "--periods", "1000", "--initial-states", "1000"]) == 2 and mujoco_calls == []
    err = capsys.readouterr().err
    assert "needs about 5.02 TB of memory (9000 trajectories x 1000 periods" in err
    assert err.endswith(f"the limit is 16 GB ({MEMORY_LIMIT_ENV})\n")


def test_the_default_limit_is_the_available_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(MEMORY_LIMIT_ENV, raising=False)
    limit, source = memory_limit_bytes()
    assert limit is not None and limit > 0 and source.startswith("available memory")
    with pytest.raises(ResourceLimitError, match="available memory"):
        acquire(default_morphology(), n_initial_states=1000, n_periods=1000)


def test_the_default_limit_stays_below_the_processs_address_space_limit() -> None:
    """Under ``ulimit -v`` the available memory was read from the machine alone, so a run the
    process could not map was not refused; the limit is now also what is left below RLIMIT_AS."""
    import subprocess
    import sys

    code = (
        "import resource, pathlib\n"
        "from codesign.sim.simulate import memory_limit_bytes\n"
        "vm = next(int(l.split()[1]) * 1024 for l in pathlib.Path('/proc/self/status')"
        ".read_text().splitlines() if l.startswith('VmSize:'))\n"
        "resource.setrlimit(resource.RLIMIT_AS, (vm + 300 * 2**20, resource.RLIM_INFINITY))\n"
        "print(memory_limit_bytes()[0])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != MEMORY_LIMIT_ENV}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert 0 <= int(out.stdout) <= 300 * 2**20


@pytest.mark.parametrize("text", ["abc", "-5", "0", "nan"])
def test_a_bad_memory_limit_variable_is_one_line(monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    monkeypatch.setenv(MEMORY_LIMIT_ENV, text)
    with pytest.raises(SpecError) as info:
        memory_limit_bytes()
    assert str(info.value) == f"environment: {MEMORY_LIMIT_ENV} = {text!r}: expected a number of bytes > 0"


def test_state_and_sensor_sizes_of_the_estimate_are_the_models() -> None:
    for changes in (
        {},
        {"noise.plate_height_rms_m": 0.001},
        {"ligaments.enabled": False},
        {"environment.contact_model": "paper"},
    ):
        morph = with_changes(default_morphology(), changes)
        model = build(morph).models[0]
        assert mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS) == state_size(morph)
        assert state_size(morph) == STATE_SIZE + (4 if morph.environment.contact_model == "foam" else 0)
        assert model.nsensordata == SENSOR_SIZE


@pytest.mark.parametrize(
    ("changes", "counts"),
    [
        ({}, {"n_classes": 2, "n_initial_states": 2, "n_periods": 7}),
        ({"noise.enabled": False}, {"n_classes": 2, "n_initial_states": 2, "n_periods": 7}),
        ({"noise.plate_height_rms_m": 0.001}, {"n_classes": 2, "n_initial_states": 2, "n_periods": 7}),
    ],
)
def test_the_acquisition_estimate_bounds_what_numpy_allocates(changes: dict, counts: dict) -> None:
    morph = with_changes(default_morphology(), changes) if changes else default_morphology()
    built = build(morph)
    tracemalloc.start()
    acquire(morph, built=built, **counts)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    estimate = acquisition_memory_bytes(morph, **counts)
    assert peak <= estimate <= 3 * peak  # an upper estimate, not a wild one


def test_the_evaluation_estimate_bounds_what_numpy_allocates() -> None:
    fid = resolve_fidelity("quick", {"n_initial_states": 3, "n_periods": 7, "n_train": 2, "n_jobs": 1})
    tracemalloc.start()
    evaluate(default_morphology(), fid)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak <= evaluation_memory_bytes(default_morphology(), fid) <= 3 * peak


def test_evaluate_over_the_memory_limit_is_refused_before_simulating(monkeypatch: pytest.MonkeyPatch) -> None:
    import codesign.score.evaluate as evaluation

    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1e6")
    monkeypatch.setattr(evaluation, "build", None)  # building would be a TypeError
    with pytest.raises(ResourceLimitError) as info:
        evaluate(default_morphology(), "quick")
    message = str(info.value)
    assert message.startswith("evaluating design 'paper_best' at fidelity 'quick' needs about ")
    assert "\n" not in message and message.endswith(f"the limit is 1 MB ({MEMORY_LIMIT_ENV})")


@pytest.mark.parametrize("command", ["optimize", "sweep"])
def test_n_jobs_beyond_the_cpus_is_one_line_and_exit_2(
    command: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # The optimize --n-jobs 1000 reached 4.3 GB in 14 s.
    monkeypatch.chdir(tmp_path)
    db = tmp_path / "x.db"
    n = max_jobs() + 1
    study = ROOT / "studies" / ("quickstart.toml" if command == "optimize" else "paper_grid_small.toml")
    assert main([command, str(study), "--n-jobs", str(n), "--storage", f"sqlite:///{db}"]) == 2
    assert capsys.readouterr().err == (
        f"codesign: error: --n-jobs: n_jobs = {n}: expected at most {max_jobs()}, the CPUs of this machine\n"
    )
    assert not db.exists() and not (tmp_path / "runs").exists()


def test_rollout_threads_and_jobs_count_the_cpus_this_process_may_use(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Under an affinity of one CPU (taskset, a container's cpuset) the rollout defaults to one
    thread and --n-jobs allows one job, whatever the machine's count."""
    from codesign.sim import cpus, simulate

    monkeypatch.delenv("CODESIGN_NTHREAD", raising=False)
    monkeypatch.setattr(cpus.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    monkeypatch.setattr(cpus.os, "cpu_count", lambda: 64)
    assert cpus.usable_cpus() == 1 and max_jobs() == 1
    assert simulate._default_nthread() == 1  # the default itself is the subject
    monkeypatch.delattr(cpus.os, "sched_getaffinity")  # a system that does not say
    assert cpus.usable_cpus() == 64 and simulate._default_nthread() == 64


@pytest.mark.parametrize(
    "argv",
    [
        ["build-sheet", "--tolerance", "inf", "--out", "x"],
        ["transfer-gap", "--amplitude-rad", "inf", "--out", "x"],
        ["discrimination", "s", "--within", "nan"],
        ["discrimination", "s", "--within", "inf"],
    ],
)
def test_cli_numbers_are_finite(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    from codesign.app.cli import build_parser

    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(argv)
    assert info.value.code == 2 and "expected a number >= 0, got" in capsys.readouterr().err


# Issue 28, point 1: Monte Carlo sample counts are bounded.


def test_a_billion_transfer_gap_samples_are_refused_at_once_and_nothing_written(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    mujoco_calls: list[str],
) -> None:
    # The case: it printed nothing, grew to 23.4 GB and was killed by the OOM killer.
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(16 * 10**9))
    out = tmp_path / "gap"
    tracemalloc.start()
    code = main(["transfer-gap", str(ROOT / "morphologies/paper_best.toml"), "--out", str(out),
                 "--samples", "1000000000"])  # fmt: skip
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert code == 2 and mujoco_calls == [] and peak < 50 * 10**6
    assert capsys.readouterr().err == (
        "codesign: error: the transfer gap needs about 1.5 TB of memory (1000000000 Monte Carlo "
        f"samples' scores); the limit is 16 GB ({MEMORY_LIMIT_ENV})\n"
    )
    assert not out.exists()


def test_the_transfer_gap_estimate_bounds_its_scores_json_and_figure(tmp_path: Path) -> None:
    import json

    import numpy as np

    from codesign.app.hardware.plots import plot_transfer_gap
    from codesign.app.hardware.transfer_gap import (
        SCORES,
        TransferGap,
        gap_plot_data,
        transfer_gap_memory_bytes,
    )

    n = 20_000
    scores = dict.fromkeys(SCORES, 0.5)
    tracemalloc.start()
    samples = np.random.default_rng(0).random((n, len(SCORES)))
    gap = TransferGap("x", "quick", 0, scores, scores, scores, samples)
    text = json.dumps(gap.to_json(), indent=2)
    plot_transfer_gap(gap_plot_data(gap), tmp_path / "gap.png")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(text) > 50 * n and peak <= transfer_gap_memory_bytes(n) <= 5 * peak


def test_a_billion_build_sheet_samples_are_banded_in_bounded_memory(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """build-sheet --mc-samples 10^9 ended in ``Unable to allocate 7.45 GiB``: the bands are now
    drawn a chunk at a time, so their estimate does not grow with the samples, and what they
    hold stays under it."""
    from codesign.design.spec import load_morphology
    from codesign.parts.mapping import (
        given_motion,
        map_design,
        monte_carlo,
        monte_carlo_bands,
        monte_carlo_bands_memory_bytes,
    )

    assert monte_carlo_bands_memory_bytes(10**9) == monte_carlo_bands_memory_bytes(10**5) < 150 * 10**6
    morph = load_morphology(ROOT / "morphologies/paper_best.toml")
    build_ = map_design(morph, given_motion(morph, 0.1))
    tracemalloc.start()
    monte_carlo_bands(build_, 400_000, seed=0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # Under the estimate, and under a third of the banded samples alone (163 MB).
    assert peak <= monte_carlo_bands_memory_bytes(400_000) and 3 * peak < 400_000 * 51 * 8
    # Every sample at once is estimated and refused before anything is drawn.
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(16 * 10**9))
    with pytest.raises(ResourceLimitError) as info:
        monte_carlo(build_, 10**9)
    assert str(info.value) == (
        "the Monte Carlo needs about 680 GB of memory (1000000000 samples x 17 joints); "
        f"the limit is 16 GB ({MEMORY_LIMIT_ENV})"
    )


def test_build_sheet_bands_over_the_memory_limit_are_one_line_and_nothing_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1e6")
    out = tmp_path / "sheet"
    argv = ["build-sheet", str(ROOT / "morphologies/paper_best.toml"), "--amplitude-rad", "0.1"]
    assert main([*argv, "--mc-samples", "1000000000", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "codesign: error: banding the Monte Carlo needs about 129 MB of memory (1000000000 samples, in "
        f"chunks); the limit is 1 MB ({MEMORY_LIMIT_ENV})\n"
    )
    assert not out.exists()


# Issue 28, point 7: --washout 1000 --periods 1001 passed the spec's cap of 1000 periods (the
# options changed the loaded design with dataclasses.replace, which validates nothing).


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "--washout", "1000", "--periods", "1001"],
         "--periods: periods = 1001: expected an integer >= 1 and <= 1000"),
        (["simulate", "--periods", "5000"], "--periods: periods = 5000: expected an integer >= 1 and <= 1000"),
        (["simulate", "--initial-states", "5000"],
         "--initial-states: initial_states = 5000: expected an integer >= 1 and <= 1000"),
        (["evaluate", "--set", "n_washout=1000", "--set", "n_periods=1001"],
         "fidelity: n_periods = 1001: expected an integer >= 1 and <= 1000"),
    ],
)  # fmt: skip
def test_the_options_respect_the_spec_s_caps(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], mujoco_calls: list[str]
) -> None:
    out = tmp_path / "out"
    extra = ["--out", str(out)] if argv[0] == "simulate" else ["--plots", str(out)]
    assert main([*argv, *extra]) == 2
    assert mujoco_calls == []  # refused before a model was built, not by a simulation failing
    assert capsys.readouterr() == ("", f"codesign: error: {message}\n")
    assert not out.exists()


def test_the_caps_are_inclusive_and_hold_for_the_library_too(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # 999 washout periods of 1000: within the caps, refused only by the memory it would need.
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1e6")
    assert (
        main(["simulate", "--washout", "999", "--periods", "1000", "--classes", "1", "--initial-states", "1"])
        == 2
    )
    assert "needs about 269 MB of memory (1 trajectories x 1000 periods" in capsys.readouterr().err
    for counts, message in (
        ({"n_periods": 1001}, "acquire: n_periods = 1001: expected an integer >= 1 and <= 1000"),
        (
            {"n_initial_states": 1001},
            "acquire: n_initial_states = 1001: expected an integer >= 1 and <= 1000",
        ),
    ):
        with pytest.raises(SpecError) as info:
            acquire(default_morphology(), **counts)
        assert str(info.value) == message
