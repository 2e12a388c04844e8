"""The exception hierarchy's messages: one line, and a long value abbreviated (issue 28, point 3)."""

from __future__ import annotations

from pathlib import Path

import pytest

from codesign.app.cli import main
from codesign.design.spec import load_morphology
from codesign.exceptions import SpecError, shown


@pytest.mark.parametrize(
    "value",
    [0.633, "per_joint", None, True, [0.1] * 17, (1, 2), {"a": 1}, [[1, 2], [3]], "x" * 150, list(range(50))],
)
def test_a_short_value_is_shown_as_its_repr(value: object) -> None:
    assert shown(value) == repr(value)


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ([0.1] * 10**6, "[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, ... (1000000 values)]"),
        (tuple(range(300)), "(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, ... (300 values))"),
        ("ab" * 1000, f"{'ab' * 25!r}... (2000 characters)"),
        ({f"k{i}": i for i in range(100)}, "{'k0': 0, 'k1': 1, 'k2': 2, 'k3': 3, 'k4': 4, ... (100 keys)}"),
        ([[0.5] * 1000, [0.5] * 1000], "[[0.5, 0.5, ... (1000 values)], ... (2 values)]"),
    ],
)
def test_a_long_value_is_shown_by_its_start_and_its_size(value: object, expected: str) -> None:
    assert shown(value) == expected


def test_a_spec_error_abbreviates_its_value_and_keeps_it_whole() -> None:
    values = [0.1] * 10**6
    error = SpecError("x.toml", "joints.stiffness_Nm_per_rad", values, "expected 17 numbers")
    assert str(error) == (
        "x.toml: joints.stiffness_Nm_per_rad = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, ... "
        "(1000000 values)]: expected 17 numbers"
    )
    assert error.value is values
    long_key = SpecError("x.toml", "joints." + "k" * 10**5, 1, "unknown key")
    assert str(long_key) == f"x.toml: joints.{'k' * 43}... (100007 characters) = 1: unknown key"


def test_a_million_stiffness_values_are_one_short_line_naming_file_field_and_what_is_allowed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The case: one error line of 5,000,112 characters.
    spec = tmp_path / "big.toml"
    values = ", ".join(["0.1"] * 10**6)
    spec.write_text(f'name = "big"\n[joints]\nlayout = "per_joint"\nstiffness_Nm_per_rad = [{values}]\n')
    with pytest.raises(SpecError) as info:
        load_morphology(spec)
    assert len(info.value.value) == 10**6
    assert main(["evaluate", str(spec), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and len(err) < 300
    assert err == (
        f"codesign: error: {spec}: joints.stiffness_Nm_per_rad = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, "
        "0.1, 0.1, ... (1000000 values)]: expected a number or a list of 17 numbers (C2 ... C18)\n"
    )


def test_a_long_set_value_is_abbreviated_too(capsys: pytest.CaptureFixture[str]) -> None:
    values = ",".join(["1"] * 10**5)
    assert main(["evaluate", "--set", f"n_train=[{values}]", "--json"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "codesign: error: fidelity: n_train = [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, ... "
        "(100000 values)]: expected int\n"
    )
    with pytest.raises(SystemExit):
        main(["evaluate", "--set", "x" * 10**5])
    err = capsys.readouterr().err.splitlines()[-1]
    assert len(err) < 300 and err.endswith(f"expected KEY=VALUE, got {'x' * 50!r}... (100000 characters)")
