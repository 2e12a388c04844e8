"""The equation index (docs/equations.md) against the code: one citation style, no dead entries.

- every function the index names exists (module attribute, or a class's method);
- every label the package cites as ``eq. ``label`` `` is a row of the index;
- no paper equation is cited by its number (another source's, e.g. Shigley's, is).
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from tests.conftest import ROOT

INDEX = ROOT / "docs/equations.md"
PACKAGE = ROOT / "codesign"
#: A row: | no. | label (maybe in *italics*) | what | implemented by |
ROW = re.compile(r"^\| *(\d+|-) *\| *\*?`([^`]+)`\*? *\|[^|]*\|(.*)\|$")
DOTTED = re.compile(r"`(codesign(?:\.\w+)+)`")
CITED = re.compile(r"eq\. ``([^`]+)``")
#: "eq. 3", "(eq. 1;", "eq. 10" but not "eq. 10-20" of another book, which names its source.
BY_NUMBER = re.compile(r"(?<!Shigley )\beqs?\. \d+(?![\d-])")


def index_rows() -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    for line in INDEX.read_text(encoding="utf-8").splitlines():
        m = ROW.match(line)
        if m:
            rows[m.group(2)] = DOTTED.findall(m.group(3))
    return rows


def resolve(dotted: str) -> object:
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def package_sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_the_index_has_every_equation_of_the_paper_once():
    rows = index_rows()
    numbers = [
        line.split("|")[1].strip()
        for line in INDEX.read_text(encoding="utf-8").splitlines()
        if ROW.match(line)
    ]
    assert [n for n in numbers if n != "-"] == [str(i) for i in range(1, 18)]
    assert len(rows) == len(numbers), "a label appears twice"


@pytest.mark.parametrize("label", sorted(index_rows()))
def test_every_function_of_the_index_exists(label):
    names = index_rows()[label]
    assert names, f"{label}: the index names no function"
    for dotted in names:
        assert callable(resolve(dotted)), dotted


def test_every_cited_label_is_in_the_index():
    labels = set(index_rows())
    unknown = {
        f"{path.relative_to(ROOT)}: {label}"
        for path in package_sources()
        for label in CITED.findall(path.read_text(encoding="utf-8"))
        if label not in labels
    }
    assert not unknown


def test_no_paper_equation_is_cited_by_number():
    found = [
        f"{path.relative_to(ROOT)}:{i}: {line.strip()}"
        for path in package_sources()
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if BY_NUMBER.search(line)
    ]
    assert not found


def test_the_checks_catch_a_planted_number_and_an_unknown_label():
    assert BY_NUMBER.search("the input of eq. 1 (u / R)")
    assert not BY_NUMBER.search("Shigley eq. 10-20")
    assert CITED.findall("p(i) (eq. ``no_such_label``)") == ["no_such_label"]
    assert "no_such_label" not in index_rows()
