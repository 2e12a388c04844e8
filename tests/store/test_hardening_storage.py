"""Storage URLs and study names as a careless or hostile user gives them (issue 16): a password
never shown or written, a plain ``postgresql://`` URL that opens (psycopg 3, or psycopg2), one line and exit
status 2 for every URL that cannot be opened, and a study name that stays inside ``runs/``."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

import optuna
import pytest

from codesign.app.cli import main
from codesign.exceptions import SpecError, shown
from codesign.search import analysis
from codesign.search.study import load_study
from codesign.store import storage
from codesign.store.storage import checked_url, default_url, open_storage, read_storage, redact_url
from tests.conftest import ROOT, TINY

UNIFORM = (ROOT / "morphologies/uniform.toml").as_posix()
SECRET = "s3cr3t-pw"
ONE_PARAMETER = """
[sampler]
name = "random"
[[parameters]]
name = "stiffness"
path = "joints.stiffness_Nm_per_rad"
low = 0.1
high = 17.5
log = true
"""


@pytest.fixture(autouse=True)
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # runs/ and anything that escapes it would land here


def files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def study_file(folder: Path, head: str, filename: str = "s.toml") -> Path:
    path = folder / filename
    path.write_text(f'{head}base = "{UNIFORM}"\nn_trials = 1\n' + TINY + ONE_PARAMETER)
    return path


def one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run the CLI; assert exit status 2 and one line on stderr (returned) without the secret."""
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2, captured.err
    assert captured.err.startswith("codesign: error: ") and captured.err.count("\n") == 1, captured.err
    assert SECRET not in captured.err + captured.out
    return captured.err


# --------------------------------------------------------------------------- 1. no password shown


@pytest.mark.parametrize(
    ("url", "shown"),
    [
        (f"postgresql+psycopg2://u:{SECRET}@host/db", "postgresql+psycopg2://u:***@host/db"),
        (
            f"postgresql://u:{SECRET}@host:5432/db?sslmode=require",
            "postgresql://u:***@host:5432/db?sslmode=require",
        ),
        (f"postgresql://u:ab@{SECRET}@host/db", "postgresql://u:***@host/db"),  # "@" in the password
        (f"postgresql://u:ab/{SECRET}@host/db", "postgresql://u:***@host/db"),  # "/" in the password
        (f"postgresql://u@host/db?password={SECRET}&x=1", "postgresql://u@host/db?password=***&x=1"),
        (f"not a url://u:{SECRET}@host", "not a url://***@host"),  # SQLAlchemy cannot parse it
        ("sqlite:///runs/s/study.db", "sqlite:///runs/s/study.db"),  # unchanged without a password
        ("postgresql+psycopg2://u@/db?host=/tmp/x&port=5", "postgresql+psycopg2://u@/db?host=/tmp/x&port=5"),
    ],
)
def test_redact_url_hides_every_password(url: str, shown: str) -> None:
    assert redact_url(url) == shown


def test_a_missing_study_on_a_server_does_not_show_the_password(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``plot nosuchstudy --storage URL`` names the storage in its message (search/analysis.py)."""
    monkeypatch.setattr(analysis, "read_storage", lambda url: optuna.storages.InMemoryStorage())
    url = f"postgresql+psycopg://u:{SECRET}@host/db"
    err = one_line_exit_2(["plot", "nosuchstudy", "--storage", url, "--out", "plots"], capsys)
    assert "not in storage postgresql+psycopg://u:***@host/db; it holds: none" in err


def test_a_storage_that_cannot_be_opened_does_not_show_the_password(
    capsys: pytest.CaptureFixture[str],
) -> None:
    url = f"postgresql+psycopg://u:{SECRET}@127.0.0.1:1/db"  # nothing listens on port 1
    err = one_line_exit_2(["plot", "nosuchstudy", "--storage", url, "--out", "plots"], capsys)
    assert "--storage: storage = 'postgresql+psycopg://u:***@127.0.0.1:1/db': cannot open it: " in err


def test_the_report_does_not_write_the_password(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import codesign.app.report as report
    from codesign.app.report.results import StudyResults

    def results(ref: str, storage_url: str | None = None) -> StudyResults:
        return StudyResults(ref, "bodies", "quick", [], 0, 0.0)

    monkeypatch.setattr(report, "load_study_results", results)
    url = f"postgresql+psycopg://u:{SECRET}@host/db"
    assert main(["report", "paper_bodies", "--storage", url, "--out", "r", "--json"]) == 0
    printed = capsys.readouterr()
    assert SECRET not in printed.out + printed.err
    html = (tmp_path / "r/report.html").read_text()
    assert "--storage postgresql+psycopg://u:***@host/db" in html
    for path in (tmp_path / "r").rglob("*"):
        if path.is_file():
            assert SECRET.encode() not in path.read_bytes(), path
    # A caller of write_report that passes the URL itself gets it masked too.
    report.write_report([], tmp_path / "r2", f"codesign report x --storage {url}")
    assert SECRET not in (tmp_path / "r2/report.html").read_text()


# ---------------------------------------------------------------- 2. the user guide's URL


def _find_spec(missing: set[str]) -> Any:
    real = importlib.util.find_spec

    def find_spec(name: str, package: str | None = None) -> Any:
        return None if name in missing else real(name, package)

    return find_spec


def test_a_plain_postgresql_url_uses_psycopg2_without_psycopg(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("psycopg2")
    monkeypatch.setattr(importlib.util, "find_spec", _find_spec({"psycopg"}))
    url = "postgresql://user:password@dbhost/codesign"  # the user guide's form (docs/guide/studies.md)
    assert checked_url(url) == "postgresql+psycopg2://user:password@dbhost/codesign"
    assert checked_url("postgresql+psycopg2://u@h/db") == "postgresql+psycopg2://u@h/db"  # a driver named
    assert checked_url("sqlite:///x.db", create=True) == "sqlite:///x.db"


def test_a_plain_postgresql_url_keeps_psycopg_where_it_is_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec("psycopg") is not None
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, package=None: object())  # both there
    if real:
        assert checked_url("postgresql://u@h/db") == "postgresql://u@h/db"
    else:  # not rewritten to psycopg2: SQLAlchemy's default (psycopg) is then found missing
        with pytest.raises(SpecError, match="no PostgreSQL driver installed"):
            checked_url("postgresql://u@h/db")


def test_a_missing_driver_names_the_extra(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "psycopg2", None)  # not installed
    monkeypatch.setitem(sys.modules, "psycopg", None)
    monkeypatch.setattr(importlib.util, "find_spec", _find_spec({"psycopg", "psycopg2"}))
    err = one_line_exit_2(
        ["plot", "s", "--storage", f"postgresql://u:{SECRET}@h/db", "--out", "plots"], capsys
    )
    assert err.endswith("no PostgreSQL driver installed: pip install -e '.[postgres]' (psycopg 3)\n"), err
    url = f"postgresql+psycopg2://u:{SECRET}@h/db"  # a URL that names psycopg2
    err = one_line_exit_2(["plot", "s", "--storage", url, "--out", "plots"], capsys)
    assert err.endswith(
        "psycopg2 is not installed: use postgresql:// with pip install -e '.[postgres]' (psycopg 3), "
        "or pip install psycopg2-binary\n"
    ), err


def test_a_server_url_gets_a_connect_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("psycopg")
    seen: list[dict[str, Any] | None] = []

    def rdb(url: str, engine_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> None:
        seen.append(engine_kwargs)

    monkeypatch.setattr(optuna.storages, "RDBStorage", rdb)
    read_storage("postgresql+psycopg://u@h/db")
    read_storage("postgresql+psycopg://u@h/db?connect_timeout=3")  # the URL's own wins
    assert seen == [{"connect_args": {"connect_timeout": storage.CONNECT_TIMEOUT_S}}, None]


# --------------------------------------------------------------------------- 5. unusable URLs


@pytest.mark.parametrize(
    ("url", "why"),
    [
        ("foo://", "unknown database 'foo'; expected sqlite:///relative/path.db"),
        ("notaurl", "not a database URL; expected sqlite:///relative/path.db"),
        ("sqlite://x", "expected a SQLite file: sqlite:///relative/path.db or sqlite:////absolute/path.db"),
        ("sqlite://", "expected a SQLite file"),  # in memory: the study would be lost
        ("sqlite:////proc/x.db", "cannot open it: unable to open database file"),
        ("sqlite:///missing/folder/x.db", "no such folder missing/folder; make it first"),
        ("sqlite:///.", ". is a folder, not a SQLite file"),
        (f"postgresql+psycopg://u:{SECRET}@127.0.0.1:1/db", 'cannot open it: connection failed: connection to server at "127.0.0.1"'),
        (f"postgresql+psycopg://u:{SECRET}@10.255.255.1/db?connect_timeout=1", "cannot open it: "),
    ],
    ids=["unknown-kind", "not-a-url", "sqlite-host", "sqlite-memory", "proc", "no-folder", "folder",
         "refused", "unreachable"],
)  # fmt: skip
def test_an_unusable_storage_is_one_line_and_writes_nothing(
    tmp_path: Path, url: str, why: str, capsys: pytest.CaptureFixture[str]
) -> None:
    if "psycopg" in url:
        pytest.importorskip("psycopg")
    path = study_file(tmp_path, 'name = "s"\n')
    before = files(tmp_path)
    err = one_line_exit_2(["optimize", str(path), "--storage", url], capsys)
    assert err.startswith(f"codesign: error: --storage: storage = {redact_url(url)!r}: "), err
    assert why in err
    assert files(tmp_path) == before
    if url.startswith("sqlite:///") and "missing" not in url and url != "sqlite:///.":
        return
    one_line_exit_2(["plot", "s", "--storage", url, "--out", "plots"], capsys)  # a reader too
    assert files(tmp_path) == before


def test_a_reader_never_makes_a_sqlite_file(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match=r"no such SQLite file .*nothing\.db"):
        read_storage(f"sqlite:///{tmp_path / 'nothing.db'}")
    assert not (tmp_path / "nothing.db").exists()
    open_storage(f"sqlite:///{tmp_path / 'new.db'}")  # a worker makes it
    read_storage(f"sqlite:///{tmp_path / 'new.db'}")


# --------------------------------------------------------------------------- 3. study names


@pytest.mark.parametrize(
    ("head", "filename", "name"),
    [
        ('name = ".."\n', "s.toml", ".."),
        ('name = "."\n', "s.toml", "."),
        ("", "...toml", ".."),  # no name: the file's stem
        (f'name = "{"n" * 300}"\n', "s.toml", "n" * 300),
        ('name = "a/b"\n', "s.toml", "a/b"),
        ('name = "-x"\n', "s.toml", "-x"),
        ('name = "étude"\n', "s.toml", "étude"),  # a letter, but not ASCII: the message says ASCII
    ],
    ids=["dotdot", "dot", "dotdot-stem", "300-characters", "slash", "dash-first", "non-ascii"],
)
def test_a_study_name_is_one_folder_name(
    tmp_path: Path, head: str, filename: str, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = study_file(tmp_path, head, filename)
    with pytest.raises(
        SpecError, match=r"expected 1 to 100 ASCII letters \(A-Z, a-z\), digits, '_', '-' or '\.'"
    ):
        load_study(path)
    before = files(tmp_path)
    err = one_line_exit_2(["optimize", str(path)], capsys)
    # a long name is abbreviated in the message (codesign.exceptions.shown), a short one whole
    assert f": name = {shown(name)}: expected 1 to 100 ASCII letters (A-Z, a-z)" in err
    assert files(tmp_path) == before  # no runs/, no study.db or artifacts/ beside it


def test_a_good_study_name_still_loads(tmp_path: Path) -> None:
    assert load_study(study_file(tmp_path, 'name = "paper_grid.v2-b"\n')).name == "paper_grid.v2-b"
    assert load_study(study_file(tmp_path, "", "x" * 100 + ".toml")).name == "x" * 100


@pytest.mark.parametrize("name", ["..", ".", "a/../..", "n" * 101])
def test_a_bare_study_name_stays_in_runs(
    tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "study.db").touch()  # what "runs/../study.db" would open
    before = files(tmp_path)
    err = one_line_exit_2(["plot", name, "--out", "plots"], capsys)
    assert f"codesign: error: {name}: study = {name!r}: expected a study TOML path or a study name" in err
    assert files(tmp_path) == before
    with pytest.raises(SpecError, match="the study's folder under runs/"):
        default_url(name, create=True)
    assert files(tmp_path) == before
