"""Progress on stderr (codesign/app/progress.py): a bar on a terminal, nothing (or the search's
one line per trial) elsewhere, nothing at all when the ``codesign`` logger is quiet."""

from __future__ import annotations

import io
import logging
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from codesign.app.cli import main
from codesign.app.progress import Progress, SearchProgress, enabled
from codesign.search.optimize import TrialCounts, TrialProgress
from tests.conftest import ROOT, S_AND_D, TINY

TINY_SET = ["--set", "n_initial_states=3", "--set", "n_periods=3", "--set", "n_washout=1"]
TINY_SET += ["--set", "n_train=2", "--set", "n_combinations=1"]


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def quiet():
    """The codesign logger at ERROR, what the CLI's -q sets; restored after."""
    logger = logging.getLogger("codesign")
    level = logger.level
    logger.setLevel(logging.ERROR)
    yield
    logger.setLevel(level)


def _progress(done: int, failure: str | None = None) -> TrialProgress:
    return TrialProgress(done, 2, TrialCounts(complete=done), "best 0.5000", 1.0, done - 1, failure)


def test_a_terminal_gets_a_bar_that_redraws() -> None:
    tty = FakeTerminal()
    with Progress("work", 3, stream=tty) as bar:
        for _ in range(3):
            bar.advance()
    text = tty.getvalue()
    assert "\r" in text and "work" in text and "3/3" in text


def test_a_staged_command_names_its_stage_on_a_terminal() -> None:
    tty = FakeTerminal()
    with Progress("evaluate x", stream=tty) as bar:
        bar.stage("simulate")
        bar.stage("read out")
    assert "\r" in tty.getvalue() and "evaluate x: read out" in tty.getvalue()


def test_a_stream_that_is_not_a_terminal_gets_nothing_but_the_search_lines() -> None:
    plain = io.StringIO()
    with Progress("work", 3, stream=plain) as bar:
        bar.stage("a")
        bar.advance()
        bar.line("not a search")
    assert plain.getvalue() == ""
    with SearchProgress("s", 2, stream=plain) as search:
        assert search.callback is not None
        search.callback(_progress(1))
        search.callback(_progress(2, "diverged"))
    assert plain.getvalue() == f"{_progress(1)}\n{_progress(2, 'diverged')}\n"
    assert plain.getvalue().splitlines()[1].endswith("; trial 1 failed: diverged")


def test_the_search_bar_on_a_terminal_keeps_each_failure_above_it() -> None:
    tty = FakeTerminal()
    with SearchProgress("s", 2, stream=tty) as search:
        assert search.callback is not None
        search.callback(_progress(1))
        search.callback(_progress(2, "diverged"))
    text = tty.getvalue()
    assert "\r" in text and "2/2" in text and "trial 1 failed: diverged\n" in text
    assert "[####" not in text  # no line-per-trial bars on a terminal


def test_quiet_silences_every_progress(quiet) -> None:
    assert not enabled()
    tty = FakeTerminal()
    with Progress("work", 3, stream=tty) as bar:
        bar.stage("a")
        bar.advance()
        bar.message("m")
    with SearchProgress("s", 2, stream=tty) as search:
        assert search.callback is None  # the search's worker processes print nothing either
        search.report(_progress(1))
    assert tty.getvalue() == ""


def test_evaluate_on_a_terminal_shows_its_stages_and_on_a_pipe_nothing(monkeypatch, capsys) -> None:
    spec = str(ROOT / "morphologies/uniform.toml")
    assert main(["evaluate", spec, "--json", *TINY_SET]) == 0
    assert capsys.readouterr().err == ""  # stderr is not a terminal here
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["evaluate", spec, "--json", *TINY_SET]) == 0
    text = tty.getvalue()
    for stage in ("simulate", "read out", "ESP and separability"):
        assert f"evaluate uniform: {stage}" in text
    assert "\r" in text


def test_quiet_evaluate_on_a_terminal_writes_nothing(monkeypatch) -> None:
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["-q", "evaluate", str(ROOT / "morphologies/uniform.toml"), "--json", *TINY_SET]) == 0
    assert tty.getvalue() == ""


def test_the_search_on_a_terminal_draws_one_bar(tmp_path: Path, monkeypatch) -> None:
    base = (ROOT / "morphologies/uniform.toml").as_posix()
    path = tmp_path / "bar.toml"
    path.write_text(
        f'name = "bar"\nbase = "{base}"\nn_trials = 2\n' + TINY + '[sampler]\nname = "random"\n' + S_AND_D
    )
    monkeypatch.chdir(tmp_path)
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["optimize", str(path), "--json"]) == 0
    text = tty.getvalue()
    assert "\r" in text and "bar: 100%" in text and "2/2" in text and "[####" not in text


def test_transfer_gap_counts_its_evaluations_on_a_terminal(monkeypatch) -> None:
    from codesign.app.hardware.transfer_gap import transfer_gap
    from codesign.design.spec import morphology_from_dict
    from codesign.parts.mapping import given_motion, map_design
    from codesign.score.fidelity import FIDELITIES

    fid = replace(
        FIDELITIES["quick"], n_initial_states=3, n_periods=3, n_washout=1, n_train=2, n_combinations=1
    )
    morph = morphology_from_dict({"name": "fixed"})
    build = map_design(morph, given_motion(morph, 0.1))
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    transfer_gap(build, fid, n_samples=1, seed=1)
    text = tty.getvalue()
    assert "\r" in text and "transfer gap of fixed: Monte Carlo sample 1/1" in text and "4/4" in text


def test_a_staged_command_that_asks_for_lines_prints_one_per_stage_elsewhere() -> None:
    plain = io.StringIO()
    with Progress("transfer gap of x", 2, stream=plain, lines=True) as bar:
        bar.stage("target")
        bar.stage("Monte Carlo sample 1/1")
        bar.advance()
    assert plain.getvalue() == "transfer gap of x: target\ntransfer gap of x: Monte Carlo sample 1/1\n"


def test_the_search_bar_starts_at_the_stored_count() -> None:
    tty = FakeTerminal()
    with SearchProgress("s", 12, stream=tty) as search:
        search.counted(12)  # a finished study, rerun: nothing left to evaluate
    assert "12/12" in tty.getvalue() and "trial/s" in tty.getvalue()
    assert "0/12" not in tty.getvalue().rsplit("\r", 2)[-2]  # the last drawn bar is full
    plain = io.StringIO()
    with SearchProgress("s", 12, stream=plain) as search:
        search.counted(5)
    assert plain.getvalue() == ""  # no line: only finished trials print one


def test_a_rerun_of_a_finished_study_shows_its_stored_count(tmp_path: Path, monkeypatch, capsys) -> None:
    """The issue: rerunning a finished study on a terminal left the bar at 0/12 while the
    summary said complete; and -v said "N trials stored" three times."""
    base = (ROOT / "morphologies/uniform.toml").as_posix()
    path = tmp_path / "done.toml"
    path.write_text(
        f'name = "done"\nbase = "{base}"\nn_trials = 2\n' + TINY + '[sampler]\nname = "random"\n' + S_AND_D
    )
    monkeypatch.chdir(tmp_path)
    assert main(["-v", "optimize", str(path), "--json"]) == 0
    err = capsys.readouterr().err
    assert (
        err.count("trials stored") == 1
        and "study 'done' on sqlite:///runs/done/study.db: 0 trials stored" in err
    )
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["optimize", str(path)]) == 0
    frames = [f for f in tty.getvalue().split("\r") if "done:" in f]
    assert frames and "2/2" in frames[-1] and "100%" in frames[-1]
    assert capsys.readouterr().out.splitlines()[2] == "trials     complete=2"


def test_transfer_gap_prints_a_line_per_evaluation_where_stderr_is_not_a_terminal(capsys) -> None:
    from codesign.app.hardware.transfer_gap import transfer_gap
    from codesign.design.spec import morphology_from_dict
    from codesign.parts.mapping import given_motion, map_design
    from codesign.score.fidelity import FIDELITIES

    fid = replace(
        FIDELITIES["quick"], n_initial_states=3, n_periods=3, n_washout=1, n_train=2, n_combinations=1
    )
    morph = morphology_from_dict({"name": "fixed"})
    transfer_gap(map_design(morph, given_motion(morph, 0.1)), fid, n_samples=1, seed=1)
    assert capsys.readouterr().err.splitlines() == [
        "transfer gap of fixed: target",
        "transfer gap of fixed: as built",
        "transfer gap of fixed: as built, viscous brakes",
        "transfer gap of fixed: Monte Carlo sample 1/1",
    ]
