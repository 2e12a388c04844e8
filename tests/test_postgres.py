"""Two ``codesign optimize`` processes share one study on a real PostgreSQL server.

The test starts its own throwaway server (Debian's ``postgresql`` package: ``initdb`` and
``pg_ctl`` under ``/usr/lib/postgresql/<version>/bin``): a data folder in a temporary directory,
no TCP (a Unix socket in that directory only), trust authentication. PostgreSQL refuses to run as
root, so as root the server runs as the ``postgres`` system user the package creates. Skipped,
saying why, only where the PostgreSQL binaries are not installed (``.ci/run`` installs them).
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from tests.test_search import S_AND_D, TINY, write_study


def _postgres_bin() -> Path | None:
    """The folder holding initdb and pg_ctl: on PATH, or the newest Debian install."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(found).resolve().parent
    folders = sorted(
        glob.glob("/usr/lib/postgresql/*/bin"), key=lambda p: int(p.split("/")[-2].split(".")[0])
    )
    for folder in reversed(folders):
        if (Path(folder) / "initdb").is_file() and (Path(folder) / "pg_ctl").is_file():
            return Path(folder)
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """Start a PostgreSQL server for this test; yield a SQLAlchemy URL to an empty database."""
    bindir = _postgres_bin()
    if bindir is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not found: apt-get install postgresql")
    as_user: list[str] = []
    root = Path(tempfile.mkdtemp(prefix="codesign-pg-"))
    if os.geteuid() == 0:
        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            pytest.fail(
                "running as root, PostgreSQL needs the 'postgres' system user (Debian's package makes it)"
            )
        os.chown(root, user.pw_uid, user.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    data, log = root / "data", root / "server.log"
    port = _free_port()

    def run(*args: str) -> None:
        result = subprocess.run([*as_user, *args], cwd=root, capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, f"{' '.join(args)} failed:\n{result.stdout}{result.stderr}"

    started = False
    try:
        run(
            str(bindir / "initdb"),
            "-D",
            str(data),
            "-U",
            "codesign",
            "-A",
            "trust",
            "-E",
            "UTF8",
            "--no-sync",
        )
        options = f"-c listen_addresses='' -c unix_socket_directories='{root}' -p {port} -c fsync=off"
        try:
            run(
                str(bindir / "pg_ctl"),
                "-D",
                str(data),
                "-l",
                str(log),
                "-o",
                options,
                "-w",
                "-t",
                "60",
                "start",
            )
        except AssertionError:
            raise AssertionError(log.read_text() if log.exists() else "pg_ctl start failed") from None
        started = True
        run(str(bindir / "createdb"), "-h", str(root), "-p", str(port), "-U", "codesign", "codesign")
        yield f"postgresql+psycopg2://codesign@/codesign?host={root}&port={port}"
    finally:
        if started:
            subprocess.run(
                [*as_user, str(bindir / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"],
                cwd=root, capture_output=True, timeout=60,
            )  # fmt: skip
        shutil.rmtree(root, ignore_errors=True)


def test_two_processes_share_one_study_on_postgresql(tmp_path: Path, postgres_url: str) -> None:
    import psycopg2  # noqa: F401  (the driver of the `postgres` extra: installed with `.[test]`)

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
    """The README's recipe as written: a plain ``postgresql://user:password@...`` URL with the
    ``postgres`` extra (psycopg2, no psycopg 3), ``--n-jobs 2``; the password (trust
    authentication ignores it) appears in no output, message or file."""
    from codesign.app.cli import main

    secret = "pw-s3cr3t"
    plain = postgres_url.replace("postgresql+psycopg2://codesign@", f"postgresql://codesign:{secret}@")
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
