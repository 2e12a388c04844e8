"""The README and the documentation (docs/, built by MkDocs from mkdocs.yml), checked without MkDocs.

- the README starts with the two set-up commands (the main job, the tests), the test command is
  exactly what .ci/run runs, and the README stays a newcomer's page (under 200 lines);
- every relative link of README.md and of docs/**/*.md points to a file that exists, and a link
  of a docs page stays inside docs/ (MkDocs serves nothing else);
- every page of docs/ is in mkdocs.yml's nav, and every page the nav names exists.
- the API pages' Griffe extension (docs/sphinx_roles.py) leaves no Sphinx role (``:func:`x```) as text.

CI also builds the site with ``mkdocs build --strict``, which checks the anchors as well.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import ROOT

README = ROOT / "README.md"
DOCS = ROOT / "docs"
MAIN_JOB = (
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && "
    ".venv/bin/codesign optimize studies/quickstart.toml"
)
TESTS = (
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && "
    ".venv/bin/python -m pytest -q -m 'not slow'"
)
MAX_README_LINES = 200
#: A Markdown link or image: [text](target) or [text](target "title"); the target has no spaces.
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
CODE_SPAN = re.compile(r"`[^`\n]*`")
#: A page in mkdocs.yml's nav: "- Title: path.md" (the file is plain YAML, read without PyYAML).
NAV_PAGE = re.compile(r"^\s*-\s[^:]+:\s+(\S+\.md)\s*$", re.MULTILINE)


def pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


def links(path: Path) -> list[str]:
    """The link targets of a Markdown file, outside code blocks and code spans."""
    text = CODE_SPAN.sub("", FENCE.sub("", path.read_text(encoding="utf-8")))
    return LINK.findall(text)


def relative(target: str) -> str | None:
    """The file part of a relative link, or None for a URL, a mail address or an anchor alone."""
    if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
        return None
    return target.split("#", 1)[0] or None


def broken_links(path: Path, inside: Path, root: Path = ROOT) -> list[str]:
    """Each relative link of ``path`` to no file, or to a file outside ``inside``; paths in the
    messages relative to ``root``."""
    found = []
    for target in links(path):
        rel = relative(target)
        if rel is None:
            continue
        resolved = (path.parent / rel).resolve()
        if not resolved.exists():
            found.append(f"{path.relative_to(root)}: {target}: no such file")
        elif not resolved.is_relative_to(inside.resolve()):
            found.append(f"{path.relative_to(root)}: {target}: outside {inside.relative_to(root)}/")
    return found


def test_the_readme_starts_with_the_two_commands() -> None:
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"^```bash\n(.*?)\n```", text, re.MULTILINE | re.DOTALL)
    assert blocks[:2] == [MAIN_JOB, TESTS]
    before = text[: text.index(MAIN_JOB)]
    assert before.count("\n## ") <= 1, "the commands come first, under the quick start"


def test_ci_runs_exactly_the_readme_test_command() -> None:
    assert TESTS in (ROOT / ".ci/run").read_text(encoding="utf-8")


def test_the_readme_is_short_and_says_how_to_build_the_docs() -> None:
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) < MAX_README_LINES
    assert "mkdocs serve" in text and "mkdocs build" in text


def test_every_link_of_the_readme_points_to_a_file() -> None:
    assert not broken_links(README, ROOT)


@pytest.mark.parametrize("page", pages(), ids=lambda p: p.relative_to(DOCS).as_posix())
def test_every_link_of_a_docs_page_points_to_a_file_in_docs(page: Path) -> None:
    assert not broken_links(page, DOCS)


def test_every_page_is_in_the_nav_and_every_nav_entry_exists() -> None:
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    nav = set(NAV_PAGE.findall(config))
    left_out = set(re.findall(r"^not_in_nav: \|\n((?:  .*\n)+)", config, re.MULTILINE)[0].split())
    on_disk = {p.relative_to(DOCS).as_posix() for p in pages()}
    assert nav <= on_disk, sorted(nav - on_disk)
    assert on_disk - nav == left_out


def test_the_checks_catch_a_planted_broken_link(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    page = tmp_path / "docs/page.md"
    (tmp_path / "outside.md").write_text("x")
    page.write_text(
        "[ok](page.md#a) [url](https://example.org/x.md) [gone](no_such.md)\n"
        "[out](../outside.md) `[code](skipped.md)`\n```\n[fenced](skipped.md)\n```\n"
    )
    found = [line.split(": ", 1)[1] for line in broken_links(page, tmp_path / "docs", tmp_path)]
    assert found == ["no_such.md: no such file", "../outside.md: outside docs/"]


def _sphinx_roles() -> Any:
    """docs/sphinx_roles.py as a module (mkdocs.yml loads it by its path, not as a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("sphinx_roles", DOCS / "sphinx_roles.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_api_pages_turn_each_sphinx_role_into_a_cross_reference() -> None:
    griffe = pytest.importorskip("griffe")  # the docs extra (mkdocstrings' loader)
    roles = _sphinx_roles()
    fidelity = griffe.load("codesign.score.fidelity", search_paths=[ROOT])
    text = ":func:`~codesign.sim.simulate.acquire`, :data:`READOUT_FIELDS` and :class:`numpy.ndarray`"
    assert roles.crossrefs(text, fidelity) == (
        '<autoref identifier="codesign.sim.simulate.acquire" optional><code>acquire</code></autoref>, '
        '<autoref identifier="codesign.score.fidelity.READOUT_FIELDS" optional><code>READOUT_FIELDS</code></autoref>'
        ' and <autoref identifier="numpy.ndarray" optional><code>numpy.ndarray</code></autoref>'
    )
    package = griffe.load(
        "codesign", search_paths=[ROOT], extensions=griffe.load_extensions(roles.SphinxRoles)
    )
    left = [
        f"{obj.path}: {match[0]}"
        for obj in roles.objects(package)
        if obj.docstring is not None
        for match in roles.ROLE.finditer(obj.docstring.value)
    ]
    assert not left, "roles left as text on the API pages: " + ", ".join(left[:5])
