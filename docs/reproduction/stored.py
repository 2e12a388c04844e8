"""The published study databases of the reproduction: pack them from ``runs/``, restore them there.

``runs/`` is not in the repository, so a rerun that takes longer than one sitting (the whole
reproduction is about 6 h on 2 cores) would start over on a fresh clone. This keeps the trials:

    python docs/reproduction/stored.py pack STUDY.toml ...     # runs/<name>/study.db -> stored/
    python docs/reproduction/stored.py restore STUDY.toml ...  # the other way, where runs/ lacks one

``pack`` copies each study's SQLite file with SQLite's online backup (consistent while a sweep
writes to it), gzipped, as ``stored/<name>.db.gz``, and the ``series.npz`` artifacts its trials
uploaded (the report redraws the accuracy curves and strikes from them) as
``stored/<name>.series.tar.gz``; the other artifacts (MJCF and metrics, which the database
holds too) are left out. ``restore`` writes ``runs/<name>/study.db`` and its series artifacts
where ``runs/<name>/study.db`` does not exist (an existing one is never overwritten), so
``codesign sweep`` resumes a partial study where it stopped and a finished one evaluates nothing.
``stored/README.md`` lists what was packed: every study's complete trials of its budget.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import shutil
import sqlite3
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STORED = Path(__file__).resolve().parent / "stored"


def _name(study_file: str) -> tuple[str, int]:
    sys.path.insert(0, str(ROOT))
    from codesign.search import load_study

    study = load_study(study_file)
    return study.name, study.n_trials


def _series_ids(db: Path) -> list[str]:
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
        rows = con.execute(
            "select value_json from trial_system_attributes where key like 'artifacts:%'"
        ).fetchall()
    ids = []
    for (value,) in rows:
        meta = json.loads(value)
        if isinstance(meta, str):  # Optuna stores the meta as a JSON string, JSON-encoded again
            meta = json.loads(meta)
        if meta.get("filename") == "series.npz":
            ids.append(meta["artifact_id"])
    return ids


def pack(study_files: list[str]) -> list[str]:
    STORED.mkdir(exist_ok=True)
    lines = []
    for f in study_files:
        name, budget = _name(f)
        db = ROOT / "runs" / name / "study.db"
        if not db.is_file():
            lines.append(f"| `{name}` | `{f}` | not run | {budget} |")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            copy = Path(tmp) / "study.db"
            with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as src, sqlite3.connect(copy) as dst:
                src.backup(dst)
            with sqlite3.connect(copy) as con:
                done = con.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
            target = STORED / f"{name}.db.gz"
            part = target.with_suffix(".part")
            with open(copy, "rb") as fin, gzip.GzipFile(part, "wb", mtime=0) as fout:
                shutil.copyfileobj(fin, fout)
            part.replace(target)
            ids = _series_ids(copy)
        if ids:
            target = STORED / f"{name}.series.tar.gz"
            part = target.with_suffix(".part")
            # gzip's header without a time and the members in a fixed order: packing the same
            # trials again writes the same bytes (tarfile's "w:gz" stamps the current time)
            with gzip.GzipFile(part, "wb", mtime=0) as gz, tarfile.open(fileobj=gz, mode="w") as tar:
                for i in sorted(ids):
                    path = ROOT / "runs" / name / "artifacts" / i
                    if path.is_file():
                        info = tar.gettarinfo(str(path), arcname=i)
                        info.mtime, info.uid, info.gid, info.uname, info.gname = 0, 0, 0, "", ""
                        with open(path, "rb") as fh:
                            tar.addfile(info, io.BytesIO(fh.read()))
            part.replace(target)
        lines.append(f"| `{name}` | `{f}` | {done} | {budget} |")
    return lines


def restore(study_files: list[str]) -> None:
    for f in study_files:
        name, _ = _name(f)
        packed = STORED / f"{name}.db.gz"
        db = ROOT / "runs" / name / "study.db"
        if not packed.is_file() or db.exists():
            continue
        db.parent.mkdir(parents=True, exist_ok=True)
        part = db.with_suffix(".part")
        with gzip.open(packed, "rb") as fin, open(part, "wb") as fout:
            shutil.copyfileobj(fin, fout)
        series = STORED / f"{name}.series.tar.gz"
        if series.is_file():
            artifacts = db.parent / "artifacts"
            artifacts.mkdir(exist_ok=True)
            with tarfile.open(series, "r:gz") as tar:
                tar.extractall(artifacts, filter="data")
        part.replace(db)
        print(f"restored runs/{name}/study.db from docs/reproduction/stored/{packed.name}", file=sys.stderr)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("pack", "restore"))
    parser.add_argument("studies", nargs="+", help="study TOML files")
    args = parser.parse_args()
    if args.action == "restore":
        restore(args.studies)
        return 0
    lines = pack(args.studies)
    (STORED / "README.md").write_text(
        "# The reproduction's stored trials\n\n"
        "Written by `python docs/reproduction/stored.py pack STUDY.toml ...` (see its docstring). "
        "`python docs/reproduction/stored.py restore STUDY.toml ...` puts a study back under `runs/` "
        "(never over one there), and `codesign sweep STUDY.toml` then resumes it; "
        "`docs/reproduction/reproduce.sh` does both for the reproduction's studies.\n\n"
        "| study | file | complete trials | budget |\n|---|---|---|---|\n" + "\n".join(lines) + "\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
