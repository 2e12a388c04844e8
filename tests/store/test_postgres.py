"""Two ``codesign optimize`` processes share one study on a real PostgreSQL server.

The test starts its own throwaway server (Debian's ``postgresql`` package: ``initdb`` and
``pg_ctl`` under ``/usr/lib/postgresql/<version>/bin``): a data folder in a temporary directory,
no TCP (a Unix socket in that directory only), trust authentication. PostgreSQL refuses to run as
root, so as root the server runs as the ``postgres`` system user the package creates. Skipped,
saying why, only where the PostgreSQL binaries are not installed (``.ci/run`` installs them).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from codesign.app.postgres import postgres_bin, temporary_postgres
from tests.search.test_search import S_AND_D, TINY, write_study


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """Start a PostgreSQL server for this test (:func:`codesign.app.postgres.temporary_postgres`,
    the recipe ``codesign bench workers`` uses); yield a SQLAlchemy URL to an empty database."""
    if postgres_bin() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl, createdb) not found: apt-get install postgresql")
    with temporary_postgres() as database:
        yield database("codesign")


def test_two_processes_share_one_study_on_postgresql(tmp_path: Path, postgres_url: str) -> None:
    import psycopg  # noqa: F401  (the driver of the `postgres` extra: installed with `.[test]`)

    path = write_study(tmp_path, "n_trials = 6\nseed = 7\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    env = {**os.environ, "CODESIGN_ARTIFACTS": str(tmp_path / "artifacts")}
    cmd = [sys.executable, "-m", "codesign.app.cli", "optimize", str(path), "--storage", postgres_url]
    procs = [
        subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]  # fmt: skip
    for proc in procs:
        _, err = proc.communicate(timeout=180)
        assert proc.returncode == 0, err

    storage = optuna.storages.RDBStorage(postgres_url)
    try:
        ts = optuna.load_study(study_name="s", storage=storage).get_trials(deepcopy=False)
    finally:
        storage.remove_session()
        storage.engine.dispose()
    complete = [t for t in ts if t.state == TrialState.COMPLETE]
    assert len(complete) == 6
    assert len({t.number for t in ts}) == len(ts)  # no trial recorded twice
    assert len({tuple(sorted(t.params.items())) for t in complete}) == 6  # no point evaluated twice
    assert {t.state for t in ts} <= {TrialState.COMPLETE, TrialState.PRUNED}
    assert all("learning_performance" in t.user_attrs for t in complete)
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").glob("*/study.db"))
    assert len(list((tmp_path / "artifacts").iterdir())) == 6 * 3  # MJCF (2 files) + metrics per trial


def test_the_readme_url_works_and_never_shows_its_password(
    tmp_path: Path, postgres_url: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The user guide's recipe as written (docs/guide/studies.md): a plain
    ``postgresql://user:password@...`` URL with the ``postgres`` extra (psycopg 3), ``--n-jobs 2``;
    the password (trust authentication ignores it) appears in no output, message or file."""
    from codesign.app.cli import main

    secret = "pw-s3cr3t"
    plain = postgres_url.replace("postgresql+psycopg://codesign@", f"postgresql://codesign:{secret}@")
    assert plain.startswith("postgresql://codesign:")
    path = write_study(tmp_path, "n_trials = 2\nseed = 3\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)
    env = {**os.environ, "CODESIGN_ARTIFACTS": str(tmp_path / "artifacts")}
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", "optimize", str(path), "--storage", plain, "--n-jobs", "2"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert secret not in result.stdout + result.stderr
    storage = optuna.storages.RDBStorage(postgres_url)
    try:
        ts = optuna.load_study(study_name="s", storage=storage).get_trials(deepcopy=False)
    finally:
        storage.remove_session()
        storage.engine.dispose()
    assert sum(t.state == TrialState.COMPLETE for t in ts) == 2

    # A study the server does not hold: one line naming the storage without its password.
    monkeypatch.chdir(tmp_path)
    assert main(["plot", "nosuchstudy", "--storage", plain, "--out", str(tmp_path / "plots")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and secret not in err
    assert (
        "nosuchstudy: study = 'nosuchstudy': not in storage postgresql://codesign:***@/codesign?host=" in err
    )
    assert err.rstrip().endswith("; it holds: s")


def test_stock_optuna_reads_the_study_through_the_readme_url(tmp_path: Path, postgres_url: str) -> None:
    """The user guide's plain ``postgresql://`` URL works for codesign and for Optuna's own CLI
    (``optuna studies``, ``optuna trials``) with the one driver of the ``postgres`` extra: psycopg2
    is hidden from both processes (an ``import psycopg2`` that fails), so only psycopg 3 serves."""
    plain = postgres_url.replace("postgresql+psycopg://", "postgresql://")
    assert plain.startswith("postgresql://codesign@/codesign?host=")
    hidden = tmp_path / "no_psycopg2"
    (hidden / "psycopg2").mkdir(parents=True)
    (hidden / "psycopg2" / "__init__.py").write_text('raise ImportError("psycopg2 hidden by the test")\n')
    pythonpath = os.pathsep.join(p for p in (str(hidden), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "CODESIGN_ARTIFACTS": str(tmp_path / "artifacts"), "PYTHONPATH": pythonpath}
    path = write_study(tmp_path, "n_trials = 2\nseed = 4\n" + TINY + '[sampler]\nname = "random"\n' + S_AND_D)

    def run(*argv: str) -> str:
        result = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
        assert result.returncode == 0, result.stderr
        return result.stdout

    hidden_check = subprocess.run(
        [sys.executable, "-c", "import psycopg2"], env=env, capture_output=True, text=True
    )
    assert hidden_check.returncode == 1 and "psycopg2 hidden by the test" in hidden_check.stderr
    run(sys.executable, "-m", "codesign.app.cli", "optimize", str(path), "--storage", plain)
    optuna_cli = str(Path(sys.executable).with_name("optuna"))  # the optuna command of this environment
    studies = json.loads(run(optuna_cli, "studies", "--storage", plain, "-f", "json"))
    assert [(s["name"], s["n_trials"]) for s in studies] == [("s", 2)]
    ts = json.loads(run(optuna_cli, "trials", "--study-name", "s", "--storage", plain, "-f", "json"))
    assert [t["state"] for t in ts] == ["COMPLETE", "COMPLETE"]
