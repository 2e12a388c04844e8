"""Changing a design: the one owner of the rules that keep a changed spec a valid spec.

A change names a spec field by its path in the spec file's layout and gives its new value:

- a dotted path sets one field: ``"input.period_s": 2.0``,
  ``"joints.regions.cranial.stiffness_ratio": 0.5``;
- an index on the last field sets one element of a list: ``"joints.stiffness_Nm_per_rad[C5]": 1.2``
  names a joint (``C2`` ... ``C18``), ``"geometry.joint_range_deg[1]"`` a position; a scalar is
  first repeated for the 17 joints, and a field the spec leaves out takes its default first;
- a table is merged into the table at its path, tables within it recursively (like
  :func:`codesign.design.spec.deep_merge`): ``"sensors": {"channels": ["joint_angles"]}``.

Some fields are choices that decide which other keys belong in the spec. The rules, applied
after every change (and, by :func:`codesign.design.spec.morphology_from_dict`, when the defaults
fill a file in):

1. A ``joints`` table that names its ``layout`` describes the joints whole: it replaces the
   design's ``joints`` table (what it leaves out takes the defaults again), it is not merged.
2. An indexed path into ``joints`` (``joints.stiffness_Nm_per_rad[C5]``) on a uniform layout
   switches the layout to ``per_joint``: the other joints keep the uniform value.
3. Keys of a choice not taken are dropped, unless the change (or the file) gives them itself,
   so that the reader reports the conflict: the uniform and ``per_joint`` layouts hold the
   top-level ``stiffness_Nm_per_rad`` and ``damping_Nms_per_rad``, the region layouts
   (``two_region``, ``three_region``, ``custom``) hold ``regions``;
   the custom class lists belong to ``class_set = "custom"`` only, each to its contact model:
   ``environment.plate_damping_Ns_per_m`` to ``contact_model = "foam"``,
   ``environment.contact_damping_per_s`` to ``"paper"``.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any

from codesign.design.spec import (
    DEFAULTS,
    JOINT_NAMES,
    MAX_INITIAL_STATES,
    MAX_PERIODS,
    N_JOINTS,
    Morphology,
    deep_merge,
    drop_unchosen,
    morphology_from_dict,
    read_integer,
)
from codesign.exceptions import SpecError, shown

__all__ = ["with_changes", "with_acquisition", "changed_spec", "parse_assignment"]

#: One part of a path: a key, optionally indexed by a joint name or a position.
_PART = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_]*)(\[(?P<index>[A-Za-z0-9]+)\])?$")
_Part = tuple[str, str | None]  # (key, index or None)


def with_changes(morph: Morphology, changes: Mapping[str, Any], source: str | None = None) -> Morphology:
    """The design with ``changes`` (field path -> value) applied under the layout rules; validated.

    ``source`` names the result in error messages (default: the design's own source). The
    result equals parsing by hand the design's spec with the changes merged in; ``morph`` is
    left untouched.

    Raises:
      SpecError: a path that names no field (naming ``source``, the path and what is allowed),
        or a changed design that is not valid (as :func:`codesign.design.spec.morphology_from_dict`).
    """
    src = morph.source if source is None else source
    return morphology_from_dict(changed_spec(morph.raw, changes, src), src)


#: Where each acquisition count comes from, for the errors: (where, field). The defaults are
#: ``codesign simulate``'s options.
ACQUISITION_OPTIONS: Mapping[str, tuple[str, str]] = {
    "n_classes": ("--classes", "classes"),
    "n_periods": ("--periods", "periods"),
    "n_washout": ("--washout", "washout"),
    "n_initial_states": ("--initial-states", "initial_states"),
}


def with_acquisition(
    morph: Morphology,
    *,
    n_classes: int | None = None,
    n_periods: int | None = None,
    n_washout: int | None = None,
    n_initial_states: int | None = None,
    options: Mapping[str, tuple[str, str]] = ACQUISITION_OPTIONS,
) -> Morphology:
    """``morph`` recorded with other counts (None: the spec's): its periods (the washout
    included), washout periods and initial states. The washout must be shorter than the periods:
    never shortened behind the user's back, the error names the count to change.
    ``n_classes`` (the first N plate classes) is only checked against the spec's classes.

    Raises:
      SpecError: a count out of range, named by its ``options`` entry (where, field).
    """
    if n_classes is not None and n_classes > morph.environment.n_classes:
        where, field = options["n_classes"]
        raise SpecError(
            where, field, n_classes, f"the spec defines {morph.environment.n_classes} plate classes"
        )
    # The spec's caps hold for the counts too: with_changes below validates the design, but the
    # counts are named by their option first.
    if n_periods is not None:
        read_integer(*options["n_periods"], n_periods, low=1, high=MAX_PERIODS)
    if n_initial_states is not None:
        read_integer(*options["n_initial_states"], n_initial_states, low=1, high=MAX_INITIAL_STATES)
    periods = n_periods or morph.acquisition.n_periods
    washout = morph.acquisition.n_washout if n_washout is None else n_washout
    if washout >= periods:
        periods_at, periods_field = options["n_periods"]
        washout_at, washout_field = options["n_washout"]
        if n_periods is None:
            allowed = f"the spec's {periods} periods (acquisition.n_periods; set {periods_at})"
            raise SpecError(washout_at, washout_field, washout, f"expected fewer than {allowed}")
        if n_washout is None:
            allowed = f"the spec's {washout} washout periods (acquisition.n_washout; set {washout_at})"
        else:
            allowed = f"the {washout} washout periods of {washout_at}"
        raise SpecError(periods_at, periods_field, periods, f"expected more than {allowed}")
    counts = {"n_periods": periods, "n_washout": washout, "n_initial_states": n_initial_states}
    return with_changes(morph, {f"acquisition.{k}": v for k, v in counts.items() if v is not None})


def changed_spec(spec: Mapping[str, Any], changes: Mapping[str, Any], source: str) -> dict[str, Any]:
    """A copy of ``spec`` (file layout) with ``changes`` applied under the layout rules, not
    validated: what :func:`with_changes` parses, or what a build sheet writes to a file.

    Raises:
      SpecError: a path that names no field, naming ``source``, the path and what is allowed.
    """
    out = copy.deepcopy(dict(spec))
    given: dict[str, set[str]] = {}
    for path, value in changes.items():
        parts = _parse(source, path, value)
        table = parts[0][0]
        if len(parts) == 1:
            if isinstance(value, Mapping):
                given.setdefault(table, set()).update(value)
        else:
            given.setdefault(table, set()).add(parts[1][0])
        _apply(out, source, path, parts, value)
    drop_unchosen(out, given)
    return out


def parse_assignment(text: str) -> tuple[str, Any]:
    """One ``KEY=VALUE`` of a command line (``--set``) as ``(key, value)``.

    The value is read as a TOML value (``4``, ``0.1``, ``true``, ``[1, 2]``, ``"paper"``); a bare
    word that is not one is the string itself. Raises ``ValueError`` without ``=`` or a key.
    """
    import tomllib

    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ValueError(f"expected KEY=VALUE, got {shown(text)}")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value  # a bare word is a string


def _default(keys: list[str]) -> Any:
    """The default of a field (None where :data:`codesign.design.spec.DEFAULTS` has none)."""
    node: Any = DEFAULTS
    for key in keys:
        if not isinstance(node, Mapping) or key not in node:
            return None
        node = node[key]
    return copy.deepcopy(node)


def _parse(source: str, path: str, value: Any) -> list[_Part]:
    """``path`` as (key, index) parts; an index only on the last part."""
    if not isinstance(path, str) or not path:
        raise SpecError(
            source, str(path), value, "expected a dotted spec field, e.g. joints.stiffness_Nm_per_rad"
        )
    parts = []
    for part in path.split("."):
        m = _PART.match(part)
        if m is None:
            allowed = "is not a field name (ASCII letters, digits, '_'; then [C5] or [0])"
            raise SpecError(source, path, value, f"{shown(part)} {allowed}")
        parts.append((m["key"], m["index"]))
    if any(index is not None for _, index in parts[:-1]):
        raise SpecError(source, path, value, "an index [C5] or [0] is only allowed on the last field")
    return parts


def _apply(spec: dict[str, Any], source: str, path: str, parts: list[_Part], value: Any) -> None:
    node: Any = spec
    for depth, (key, _) in enumerate(parts[:-1]):
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            where = ".".join(k for k, _ in parts[: depth + 1])
            raise SpecError(source, path, value, f"{where} is not a table")
    key, index = parts[-1]
    if index is not None:
        current = node[key] if key in node else _default([k for k, _ in parts])
        values = list(current) if isinstance(current, list) else [current] * N_JOINTS
        k = JOINT_NAMES.index(index) if index in JOINT_NAMES else int(index) if index.isdigit() else -1
        if not 0 <= k < len(values):
            raise SpecError(
                source, path, value, f"expected a joint C2 ... C18 or a position 0 ... {len(values) - 1}"
            )
        values[k] = copy.deepcopy(value)
        node[key] = values
        if parts[0][0] == "joints" and spec["joints"].get("layout", "uniform") == "uniform":
            spec["joints"]["layout"] = "per_joint"  # rule 2
    elif len(parts) == 1 and key == "joints" and isinstance(value, Mapping) and "layout" in value:
        node[key] = copy.deepcopy(dict(value))  # rule 1
    elif isinstance(value, Mapping) and isinstance(node.get(key), Mapping):
        node[key] = deep_merge(node[key], value)
    else:
        node[key] = copy.deepcopy(value)
