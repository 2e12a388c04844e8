"""Study files (``studies/*.toml``): what to search, how, and for how long; validated at load.

A study names a base morphology, a search space over any spec field (dotted path into the spec
file's layout, e.g. ``joints.stiffness_Nm_per_rad``, ``joints.regions.cranial.stiffness_ratio``,
``joints.stiffness_Nm_per_rad[C5]`` for one joint, ``input.period_s``), the objective, the
fidelity preset and its overrides, the sampler and its settings, the trial budget and a seed::

    name = "quickstart"
    base = "../morphologies/uniform.toml"   # relative to the study file, or "default"
    objective = "lp_x_hm"                   # lp_x_hm | lp | hm | pareto (LP and HM) | info_* |
                                            # ipc | memory_capacity | ipc_pareto (LP x HM and IPC)
    fidelity = "quick"
    n_trials = 12
    seed = 0

    [fidelity_overrides]
    n_combinations = 2

    [base_changes]                          # optional: spec fields changed in the base first
    noise = { enabled = false }             # (or base_changes = "path/of/a/spec/file.toml")

    [sampler]
    name = "tpe"                            # tpe | nsga2 | gp | random | grid | cmaes

    [[parameters]]
    path = "joints.stiffness_Nm_per_rad"
    low = 0.1
    high = 17.5
    log = true
    levels = 15                             # grid sampler: 15 points (log-spaced with log)

    [pruner]                                # optional: multi-fidelity search (or pruner = "hyperband")
    name = "hyperband"                      # successive_halving | hyperband | median
    n_rungs = 2                             # rungs of rising fidelity, the last the study's own
    reduction_factor = 3                    # each rung about 3 x the cost of the one below
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from codesign.design.changes import changed_spec, with_changes
from codesign.design.spec import (
    JOINT_NAMES,
    Morphology,
    default_morphology,
    load_morphology,
    morphology_from_dict,
    read_integer,
    read_number,
    read_toml,
)
from codesign.exceptions import SpecError
from codesign.score.capacity import IPCSettings, ipc_settings_from_table
from codesign.score.evaluate import ANALYSES
from codesign.score.fidelity import (
    FIDELITIES,
    Fidelity,
    apply_fidelity,
    max_rungs,
    resolve_fidelity,
    rung_fidelities,
)
from codesign.score.registry import OBJECTIVES as REGISTRY_OBJECTIVES
from codesign.score.registry import SCORES, objective_analyses, objective_keys
from codesign.search.parts_space import PART_KINDS, SPACES, check_part_space, part_fields, parts_build
from codesign.store import record
from codesign.store.storage import check_study_name

__all__ = [
    "Parameter",
    "PRUNERS",
    "Study",
    "load_study",
    "OBJECTIVE_TERMS",
    "SCORE_NAMES",
    "SAMPLERS",
    "HARDWARE_METRICS",
    "OBJECTIVE_KEYS",
]

#: Constraint metrics the hardware mapping computes (codesign.parts.mapping.buildability): the
#: worst per cent error of any joint's S, D or ligament, how many joints miss 10 %, and the worst
#: pad strain [%] at the motion of the neck as built.
HARDWARE_METRICS = record.HARDWARE_KEYS

#: Constraint metrics only a study in part space records (codesign.search.parts_space): the
#: worst pad strain [%] at the peak angles the trial's evaluation recorded.
PARTS_METRICS = (record.PAD_STRAIN,)

#: Trial results a constraint may bound (fields of the trial record every trial writes).
CONSTRAINT_METRICS = (
    record.LP,
    record.HM,
    record.OBJECTIVE,
    record.ESP_INDEX,
    record.SILHOUETTE_MAX,
    record.COLLISION_TIME,
    record.SECONDS_SIMULATION,
    *HARDWARE_METRICS,
    *PARTS_METRICS,
)

#: The scores an objective may be made of, by their short names (each one a single objective's
#: name), and the trial attribute that records each (:class:`codesign.store.record.TrialRecord`):
#: :data:`codesign.score.registry.SCORES`. The stored name ``objective`` is LP x HM whatever a
#: study maximizes: outputs call it ``lp_x_hm`` (and ``information_objective`` ``info_lp_x_hm``).
SCORE_NAMES: dict[str, str] = {s.short: s.key for s in SCORES if s.objective}
#: Study objectives and their terms (Optuna's values, in order) by short names
#: (:data:`codesign.score.registry.OBJECTIVES`).
OBJECTIVE_TERMS: dict[str, tuple[str, ...]] = dict(REGISTRY_OBJECTIVES)
#: The objectives made of the body's information processing capacity: a study that maximizes
#: one runs the ``ipc`` analysis on every trial (added to its ``analyses`` when it names none).
IPC_OBJECTIVES = tuple(o for o in OBJECTIVE_TERMS if "ipc" in objective_analyses(o))
#: Each objective's trial-record keys: of a single objective, or the pair of a Pareto objective.
OBJECTIVE_KEYS: dict[str, tuple[str, ...]] = {
    objective: objective_keys(objective) for objective in OBJECTIVE_TERMS
}
OBJECTIVES = tuple(OBJECTIVE_KEYS)
SAMPLERS = ("tpe", "nsga2", "gp", "random", "grid", "cmaes")
_SAMPLER_OPTIONS = {
    "tpe": ("n_startup_trials", "multivariate"),
    "nsga2": ("population_size",),
    "gp": ("n_startup_trials",),
    "random": (),
    "grid": (),
    "cmaes": ("popsize", "sigma0", "restarts", "bipop"),
}

#: Optuna's pruners a study may name (``[pruner] name``), each with the options it takes besides
#: ``n_rungs`` and ``reduction_factor`` (which derive the rungs; see :class:`Pruner`).
PRUNERS = ("successive_halving", "hyperband", "median")
_PRUNER_OPTIONS = {
    "successive_halving": ("min_early_stopping_rate", "bootstrap_count"),
    "hyperband": ("bootstrap_count",),
    "median": ("n_startup_trials", "n_warmup_steps"),
}


@dataclass(frozen=True)
class Pruner:
    """Multi-fidelity search: each trial is evaluated in ``rungs`` of rising fidelity, the last
    the study's own (:func:`codesign.score.fidelity.rung_fidelities`), each rung's objective
    reported to Optuna as the intermediate value at step ``reduction_factor ** k`` (rung k),
    and Optuna's pruner ``name`` (``successive_halving``, ``hyperband``: min resource 1, max
    resource the top step, this reduction factor; ``median``) stops the trial after a rung.
    ``options`` are the pruner's own settings (:data:`PRUNERS`)."""

    name: str
    rungs: tuple[Fidelity, ...]
    reduction_factor: int
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> tuple[int, ...]:
        """The intermediate-value step of each rung: ``reduction_factor ** k``."""
        return tuple(self.reduction_factor**k for k in range(len(self.rungs)))


@dataclass(frozen=True)
class Parameter:
    """One searched spec field: ``path`` (dotted, optional ``[Ck]`` or ``[i]`` on a per-joint
    list), bounds ``low``/``high`` (or ``choices``), ``log`` scale, ``kind`` float|int|categorical,
    ``levels`` (grid points) or explicit grid ``values``.

    A categorical parameter may instead name ``presets``: each choice is a table merged into the
    spec (e.g. the four conditions uniform / ligament / muscle / muscle + ligament). A preset
    whose ``joints`` table sets ``layout`` replaces the base's ``joints`` table whole; presets
    apply before the parameters with a ``path``."""

    name: str
    path: str
    kind: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple[Any, ...] = ()
    levels: int | None = None
    values: tuple[Any, ...] = ()
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    #: A part of a study in part space (codesign.search.parts_space): ``part`` (silicone, mould,
    #: brake_Nm, spring, custom_spring_N_per_m), the region, joint or "neck" it is chosen for
    #: (``scope``) and the joints that covers; ``step`` the grid of a brake setting [Nm].
    part: str = ""
    scope: str = ""
    joints: tuple[str, ...] = ()
    step: float | None = None

    def grid(self) -> list[Any]:
        """The grid sampler's points for this parameter."""
        if self.values:
            return list(self.values)
        if self.kind == "categorical":
            return list(self.choices)
        if self.step is not None and self.levels is None and self.low is not None and self.high is not None:
            n = int(round((self.high - self.low) / self.step))
            return [round(self.low + i * self.step, 12) for i in range(n + 1)]
        assert self.low is not None and self.high is not None and self.levels is not None
        if self.log:
            pts = np.geomspace(self.low, self.high, self.levels)
        else:
            pts = np.linspace(self.low, self.high, self.levels)
        if self.kind == "int":
            return sorted({int(round(p)) for p in pts})
        return [float(p) for p in pts]


@dataclass(frozen=True)
class Constraint:
    """A bound on a trial result: ``min <= metric <= max`` (either may be absent). Optuna's
    constraint-aware samplers (TPE, NSGA-II, GP) steer away from violations; the best trial
    and the Pareto set only hold feasible trials."""

    metric: str
    min: float | None = None
    max: float | None = None

    def violation(self, value: float | None) -> float:
        """<= 0 when satisfied (Optuna's convention); a missing or NaN value violates."""
        if value is None or value != value:
            return 1.0
        parts = [0.0]
        if self.min is not None:
            parts.append(self.min - value)
        if self.max is not None:
            parts.append(value - self.max)
        return max(parts)


@dataclass(frozen=True)
class Study:
    """A validated study file."""

    name: str
    source: str
    base: Morphology
    objective: str
    fidelity: Fidelity
    sampler: str
    sampler_options: Mapping[str, Any]
    parameters: tuple[Parameter, ...]
    n_trials: int
    seed: int
    description: str = ""
    constraints: tuple[Constraint, ...] = ()
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    analyses: tuple[str, ...] = ()
    #: ``spec`` (parameters are spec fields) or ``parts`` (real parts, every trial as built).
    space: str = "spec"
    #: Multi-fidelity search (``[pruner]``), or None: every trial at the study's fidelity.
    pruner: Pruner | None = None
    #: How the ``ipc`` analysis measures each trial's body (``[ipc]``; its seed is the design's
    #: ``noise.seed``); None: the defaults of :class:`codesign.score.capacity.IPCSettings`.
    ipc: IPCSettings | None = None

    @property
    def directions(self) -> list[Literal["maximize"]]:
        return ["maximize"] * len(OBJECTIVE_KEYS[self.objective])

    def morphology(self, params: Mapping[str, Any]) -> Morphology:
        """The base design with the trial's parameter values set; validated. In part space, the
        as-built design of the trial's parts (:meth:`build`)."""
        if self.space == "parts":
            from codesign.parts.mapping import as_built_morphology

            return as_built_morphology(self.build(params), name=self.base.name)
        return apply_parameters(self.base, self.parameters, params, self.source)

    def build(self, params: Mapping[str, Any], motion: Any = None) -> Any:
        """The :class:`codesign.parts.mapping.Build` of a trial in part space: its parts on the
        base with its spec parameters set (:func:`codesign.search.parts_space.parts_build`;
        ``motion`` a :class:`codesign.parts.mapping.JointMotion`, default the reference one).

        Raises:
          SpecError: a study in spec space (it has targets, not parts: map them), or an
            unbuildable custom spring."""

        if self.space != "parts":
            raise SpecError(self.source, "space", self.space, 'only a study with space = "parts" has parts')
        spec_params = [p for p in self.parameters if not p.part]
        base = apply_parameters(self.base, spec_params, params, self.source) if spec_params else self.base
        return parts_build(base, self.parameters, params, motion)


def apply_parameters(
    base: Morphology, parameters: Sequence[Parameter], values: Mapping[str, Any], source: str
) -> Morphology:
    """The base design with each parameter's value set, presets first; validated.

    Every change goes through :func:`codesign.design.changes.changed_spec` (the layout rules)."""
    spec: Mapping[str, Any] = base.raw
    for p in parameters:
        if p.presets:
            spec = changed_spec(spec, p.presets[values[p.name]], source)
    paths = {p.path: values[p.name] for p in parameters if not p.presets}
    spec = changed_spec(spec, paths, source)
    return morphology_from_dict(spec, f"{source} (base {base.name})")


def _fail(source: str, fieldpath: str, value: Any, allowed: str) -> SpecError:
    return SpecError(source, fieldpath, value, allowed)


def _referenced_file(source: str, fieldpath: str, ref: str, path: Path, kind: str) -> Path:
    """``path``, the file a study file's ``fieldpath`` names (``ref``, resolved), where it is
    one; else a SpecError that says whether it is missing or a folder."""
    if path.is_dir():
        raise _fail(source, fieldpath, ref, f"is a folder ({path}); expected a {kind} file")
    if not path.is_file():
        raise _fail(source, fieldpath, ref, f"no such {kind} file ({path})")
    return path


def _parameter(
    source: str, i: int, table: Any, base: Morphology | None = None, space: str = "spec"
) -> Parameter:
    where = f"parameters[{i}]"
    if not isinstance(table, Mapping):
        raise _fail(source, where, table, "expected a table")
    if "part" in table or space == "parts":
        if space != "parts":
            raise _fail(source, f"{where}.part", table["part"], 'a part parameter needs space = "parts"')
        if "part" in table:
            assert base is not None
            return Parameter(**part_fields(source, where, table, base))
    allowed = ("name", "path", "type", "low", "high", "log", "choices", "levels", "values", "presets")
    for key in table:
        if key not in allowed:
            raise _fail(source, f"{where}.{key}", table[key], f"unknown key; allowed: {', '.join(allowed)}")
    if "presets" in table:
        return _preset_parameter(source, where, table)
    path = table.get("path")
    if space == "parts" and (not isinstance(path, str) or not path):
        raise _fail(
            source, f"{where}.path", path, f"expected part = {', '.join(PART_KINDS)} (or a spec field path)"
        )
    if not isinstance(path, str) or not path:
        raise _fail(
            source, f"{where}.path", path, "expected a dotted spec field, e.g. joints.stiffness_Nm_per_rad"
        )
    name = table.get("name", path)
    if not isinstance(name, str):
        raise _fail(source, f"{where}.name", name, "expected a string")
    kind = table.get("type", "categorical" if "choices" in table else "float")
    if kind not in ("float", "int", "categorical"):
        raise _fail(source, f"{where}.type", kind, "expected one of: float, int, categorical")
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise _fail(source, f"{where}.log", log, "expected true or false")
    values = table.get("values", [])
    if not isinstance(values, list):
        raise _fail(source, f"{where}.values", values, "expected a list of grid values")
    levels = table.get("levels")
    if levels is not None:
        levels = read_integer(source, f"{where}.levels", levels, low=1)
    if kind == "categorical":
        choices = table.get("choices")
        if not isinstance(choices, list) or not choices:
            raise _fail(source, f"{where}.choices", choices, "expected a non-empty list")
        return Parameter(name, path, kind, choices=tuple(choices), values=tuple(values))
    low, high = _numeric_range(source, where, table, values, log)
    return Parameter(name, path, kind, low, high, log, levels=levels, values=tuple(values))


def _preset_parameter(source: str, where: str, table: Mapping[str, Any]) -> Parameter:
    """A categorical parameter whose choices are named tables of spec fields (``presets``)."""
    presets = table["presets"]
    if not isinstance(presets, Mapping) or not presets:
        raise _fail(source, f"{where}.presets", presets, "expected a table of named spec tables")
    for key in table:
        if key not in ("name", "presets"):
            raise _fail(source, f"{where}.{key}", table[key], "not allowed with presets; allowed: name")
    for pname, ptable in presets.items():
        if not isinstance(ptable, Mapping):
            raise _fail(source, f"{where}.presets.{pname}", ptable, "expected a table of spec fields")
    name = table.get("name")
    if not isinstance(name, str) or not name:
        raise _fail(source, f"{where}.name", name, "a preset parameter needs a name")
    return Parameter(name, "", "categorical", choices=tuple(presets), presets=dict(presets))


def _numeric_range(
    source: str, where: str, table: Mapping[str, Any], values: list[Any], log: bool
) -> tuple[float, float]:
    """A float or int parameter's ``low`` and ``high``; a grid of numeric ``values`` without
    them spans the values' own range."""
    low, high = table.get("low"), table.get("high")
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    if values and numeric and low is None and high is None:
        # A grid of explicit values: its range is the values' own.
        low, high = min(values), max(values)
        if low == high:
            raise _fail(source, f"{where}.values", values, "expected at least two grid values")
    low = read_number(source, f"{where}.low", low)
    high = read_number(source, f"{where}.high", high)
    if low >= high:
        raise _fail(source, f"{where}.low", low, f"expected low < high = {high}")
    if log and low <= 0:
        raise _fail(source, f"{where}.low", low, "expected low > 0 on a log scale")
    return low, high


def _table_list(source: str, data: Mapping[str, Any], key: str) -> list[Any]:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise _fail(source, key, value, f"expected [[{key}]] tables")
    return value


def _constraint(source: str, i: int, table: Any) -> Constraint:
    where = f"constraints[{i}]"
    if not isinstance(table, Mapping):
        raise _fail(source, where, table, "expected a table")
    for key in table:
        if key not in ("metric", "min", "max"):
            raise _fail(source, f"{where}.{key}", table[key], "unknown key; allowed: metric, min, max")
    metric = table.get("metric")
    if metric not in CONSTRAINT_METRICS:
        raise _fail(source, f"{where}.metric", metric, f"expected one of: {', '.join(CONSTRAINT_METRICS)}")
    bounds = {
        key: None if table.get(key) is None else read_number(source, f"{where}.{key}", table[key])
        for key in ("min", "max")
    }
    if bounds["min"] is None and bounds["max"] is None:
        raise _fail(source, where, dict(table), "expected min, max or both")
    if bounds["min"] is not None and bounds["max"] is not None and bounds["min"] >= bounds["max"]:
        raise _fail(source, f"{where}.min", bounds["min"], f"expected min < max = {bounds['max']}")
    return Constraint(metric, bounds["min"], bounds["max"])


def _extended(source: str, path: Path, data: dict[str, Any]) -> dict[str, Any]:
    """A study file with ``extends = "other.toml"``: the other file's keys, each top-level key
    given here replacing the other's (``name`` defaults to this file's stem, so the two never
    share a storage). The other file's ``base`` (and a ``base_changes`` file) stays relative to the
    other file."""
    if "extends" not in data:
        return data
    ref = data["extends"]
    if not isinstance(ref, str):
        raise _fail(source, "extends", ref, "expected the path of another study file")
    parent_path = _referenced_file(source, "extends", ref, (path.parent / ref).resolve(), "study")
    parent = read_toml(parent_path)
    if "extends" in parent:
        raise _fail(source, "extends", ref, "that file extends another; extends does not chain")
    if parent.get("base", "default") != "default":
        parent["base"] = str((parent_path.parent / parent["base"]).resolve())
    if isinstance(parent.get("base_changes"), str):
        parent["base_changes"] = str((parent_path.parent / parent["base_changes"]).resolve())
    parent["name"] = path.stem
    return {**parent, **{k: v for k, v in data.items() if k != "extends"}}


#: Top-level keys of a study file.
_STUDY_KEYS = (
    "name",
    "description",
    "base",
    "objective",
    "fidelity",
    "fidelity_overrides",
    "base_changes",
    "sampler",
    "parameters",
    "n_trials",
    "seed",
    "constraints",
    "analyses",
    "space",
    "pruner",
    "ipc",
)


def load_study(path: str | Path, n_trials: int | None = None) -> Study:
    """Read and validate a study file; ``n_trials`` overrides its budget.

    Raises:
      SpecError: naming the file, the field path, the value and what is allowed.
    """
    path = Path(path)
    source = str(path)
    data = _extended(source, path, read_toml(path))
    for key in data:
        if key not in _STUDY_KEYS:
            raise _fail(source, key, data[key], f"unknown key; allowed: {', '.join(_STUDY_KEYS)}")
    name = _study_name(source, path, data)
    base = _base(source, path, data)
    objective = _objective(source, data)
    fidelity = _fidelity(source, data, base)
    sampler, options = _sampler(source, data, objective)
    space = _space(source, data, sampler)
    parameters = _parameters(source, data, sampler, base, space)
    constraints = _constraints(source, data, sampler)
    for i, c in enumerate(constraints):
        if c.metric in PARTS_METRICS and space != "parts":
            raise _fail(
                source, f"constraints[{i}].metric", c.metric, 'only a study with space = "parts" records it'
            )
        if c.metric == record.PAD_STRAIN and "joint_angles" not in base.sensors.channels:
            raise _fail(
                source, f"constraints[{i}].metric", c.metric,
                "the strain is read from the recorded joint angles: the base must record joint_angles",
            )  # fmt: skip
    budget = data.get("n_trials", 20) if n_trials is None else n_trials
    budget = read_integer(source, "n_trials", budget, low=1)
    seed = read_integer(source, "seed", data.get("seed", 0), low=0)
    analyses = _analyses(source, data)
    # An objective read from an analysis (the IPC's) runs it.
    analyses = (*analyses, *(a for a in objective_analyses(objective) if a not in analyses))
    ipc = _ipc(source, data, apply_fidelity(base, fidelity), analyses)
    pruner = _pruner(source, data, fidelity, sampler, objective)
    study = Study(
        name=name, source=source, base=base, objective=objective, fidelity=fidelity, sampler=sampler,
        sampler_options=options, parameters=parameters, n_trials=budget, seed=seed,
        description=str(data.get("description", "")), raw=data, constraints=constraints,
        analyses=analyses, space=space, pruner=pruner, ipc=ipc,
    )  # fmt: skip
    _check_designs(study)
    return study


def _space(source: str, data: Mapping[str, Any], sampler: str) -> str:
    """``space``: spec fields (default) or real parts (:mod:`codesign.search.parts_space`)."""

    space = data.get("space", "spec")
    if space not in SPACES:
        raise _fail(source, "space", space, f"expected one of: {', '.join(SPACES)}")
    if space == "parts" and sampler == "cmaes":
        raise _fail(source, "sampler.name", sampler, "CMA-ES searches numbers only; parts are categorical")
    return str(space)


def _study_name(source: str, path: Path, data: Mapping[str, Any]) -> str:
    return check_study_name(source, data.get("name", path.stem))


def _base(source: str, path: Path, data: Mapping[str, Any]) -> Morphology:
    """The base morphology: a file relative to the study file, or the embedded default, with the
    file's ``base_changes`` applied (:func:`_base_changes`)."""
    base_ref = data.get("base", "default")
    if not isinstance(base_ref, str):
        raise _fail(source, "base", base_ref, 'expected a morphology path or "default"')
    if base_ref == "default":
        base = default_morphology()
    else:
        base_path = _referenced_file(
            source, "base", base_ref, (path.parent / base_ref).resolve(), "morphology"
        )
        base = load_morphology(base_path)
    changes = _base_changes(source, path, data)
    if not changes:
        return base
    try:
        return with_changes(base, changes, f"{source} (base_changes)")
    except SpecError as exc:
        allowed = f"not a valid design ({exc.field}: {exc.allowed})"
        raise _fail(source, "base_changes", dict(changes), allowed) from None


def _base_changes(source: str, path: Path, data: Mapping[str, Any]) -> dict[str, Any]:
    """``base_changes``: spec tables merged into the base before any parameter (like a preset,
    :func:`codesign.design.changes.changed_spec`), given in the study file or as the path of a
    spec file (relative to the study file) whose tables are the changes (its ``name`` and
    ``description`` aside). The file form lets several study files share one setting (the
    paper's setting of ``studies/paper/ideal/``: ``morphologies/paper_setting.toml``)."""
    ref = data.get("base_changes", {})
    if isinstance(ref, str):
        file = _referenced_file(source, "base_changes", ref, (path.parent / ref).resolve(), "spec")
        ref = {k: v for k, v in read_toml(file).items() if k not in ("name", "description")}
    if not isinstance(ref, Mapping) or not all(isinstance(v, Mapping) for v in ref.values()):
        raise _fail(source, "base_changes", ref, "expected a table of spec tables, or a spec file's path")
    return dict(ref)


def _objective(source: str, data: Mapping[str, Any]) -> str:
    objective = data.get("objective", "lp_x_hm")
    if objective not in OBJECTIVES:
        raise _fail(source, "objective", objective, f"expected one of: {', '.join(OBJECTIVES)}")
    return str(objective)


def _fidelity(source: str, data: Mapping[str, Any], base: Morphology) -> Fidelity:
    """The fidelity preset with the file's ``[fidelity_overrides]``, every field checked
    (:func:`codesign.score.fidelity.resolve_fidelity`) and ``delta_t`` against the base's period."""
    fid_name = data.get("fidelity", "quick")
    if fid_name not in FIDELITIES:
        raise _fail(source, "fidelity", fid_name, f"expected one of: {', '.join(FIDELITIES)}")
    overrides = data.get("fidelity_overrides", {})
    if not isinstance(overrides, Mapping):
        raise _fail(source, "fidelity_overrides", overrides, "expected a table")
    try:
        fidelity = resolve_fidelity(fid_name, overrides)
        apply_fidelity(base, fidelity)
    except SpecError as exc:
        if exc.source != "fidelity":
            raise
        raise _fail(source, f"fidelity_overrides.{exc.field}", exc.value, exc.allowed) from None
    return fidelity


def _sampler(source: str, data: Mapping[str, Any], objective: str) -> tuple[str, dict[str, Any]]:
    """The sampler's name and options; one that cannot serve the objective is refused."""
    sampler_t = data.get("sampler", {"name": "tpe"})
    if not isinstance(sampler_t, Mapping):
        raise _fail(source, "sampler", sampler_t, "expected a table")
    sampler = sampler_t.get("name", "tpe")
    if sampler not in SAMPLERS:
        raise _fail(source, "sampler.name", sampler, f"expected one of: {', '.join(SAMPLERS)}")
    options = {k: v for k, v in sampler_t.items() if k != "name"}
    for key in options:
        if key not in _SAMPLER_OPTIONS[sampler]:
            allowed_opts = ", ".join(_SAMPLER_OPTIONS[sampler]) or "none"
            raise _fail(
                source,
                f"sampler.{key}",
                options[key],
                f"unknown option for {sampler}; allowed: {allowed_opts}",
            )
    if sampler == "gp":
        import importlib.util

        if importlib.util.find_spec("torch") is None:
            raise _fail(
                source,
                "sampler.name",
                sampler,
                "Optuna's GP sampler needs PyTorch: pip install 'codesign[gp]'",
            )
    if len(OBJECTIVE_KEYS[objective]) > 1 and sampler in ("cmaes", "gp"):
        raise _fail(
            source,
            "sampler.name",
            sampler,
            f"a single-objective sampler; for objective = {objective!r} use nsga2, tpe, random or grid",
        )
    return sampler, options


def _parameters(
    source: str, data: Mapping[str, Any], sampler: str, base: Morphology | None = None, space: str = "spec"
) -> tuple[Parameter, ...]:
    """The ``[[parameters]]`` tables, distinct by name and searchable by ``sampler``."""
    params_t = data.get("parameters")
    if not isinstance(params_t, list) or not params_t:
        raise _fail(source, "parameters", params_t, "expected at least one [[parameters]] table")
    parameters = tuple(_parameter(source, i, t, base, space) for i, t in enumerate(params_t))
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise _fail(source, "parameters", names, "expected distinct parameter names")
    seen: dict[str, int] = {}
    for i, p in enumerate(parameters):
        if p.presets or p.part:
            continue
        key = _field_key(p.path)
        if key in seen:
            j = seen[key]
            raise _fail(
                source,
                f"parameters[{i}].path",
                p.path,
                f"the same field as parameters[{j}] ({parameters[j].name!r}, path {parameters[j].path!r}): "
                f"{p.name!r} would override it; search each field once",
            )
        seen[key] = i
    if sampler == "grid":
        for i, p in enumerate(parameters):
            if p.kind != "categorical" and not p.values and p.levels is None:
                raise _fail(
                    source, f"parameters[{i}].levels", None, "the grid sampler needs levels or values"
                )
    if sampler == "cmaes" and any(p.kind == "categorical" for p in parameters):
        raise _fail(
            source, "sampler.name", sampler, "CMA-ES searches numbers only; remove categorical parameters"
        )
    return parameters


def _field_key(path: str) -> str:
    """A spec field path with a joint index as its position (``[C5]`` is ``[3]``): two paths
    with the same key set the same value."""
    head, sep, index = path.partition("[")
    index = index.rstrip("]")
    if sep and index in JOINT_NAMES:
        index = str(JOINT_NAMES.index(index))
    return f"{head}[{index}]" if sep else head


def _constraints(source: str, data: Mapping[str, Any], sampler: str) -> tuple[Constraint, ...]:
    """The ``[[constraints]]`` tables; refused for a sampler that would ignore them."""
    constraints = tuple(
        _constraint(source, i, t) for i, t in enumerate(_table_list(source, data, "constraints"))
    )
    if constraints and sampler in ("cmaes", "grid", "random"):
        raise _fail(
            source,
            "constraints",
            [c.metric for c in constraints],
            f"the {sampler} sampler ignores constraints; use tpe, nsga2 or gp",
        )
    return constraints


def _analyses(source: str, data: Mapping[str, Any]) -> tuple[str, ...]:
    analyses = data.get("analyses", [])
    if not isinstance(analyses, list) or any(a not in ANALYSES for a in analyses):
        raise _fail(source, "analyses", analyses, f"expected a list of: {', '.join(ANALYSES)}")
    return tuple(dict.fromkeys(analyses))


def _ipc(
    source: str, data: Mapping[str, Any], base: Morphology, analyses: tuple[str, ...]
) -> IPCSettings | None:
    """The ``[ipc]`` table's settings of the ``ipc`` analysis (None without a table); ``base``
    with the study's fidelity applied (its plate classes are the fidelity's)."""
    if "ipc" not in data:
        return None
    if "ipc" not in analyses:
        raise _fail(
            source,
            "ipc",
            data["ipc"],
            'the settings of the "ipc" analysis: add it to analyses or use an IPC objective',
        )
    return ipc_settings_from_table(
        data["ipc"], source, base.environment.n_classes, base.sensors.sampling_rate_Hz
    )


def _pruner(
    source: str, data: Mapping[str, Any], fidelity: Fidelity, sampler: str, objective: str
) -> Pruner | None:
    """The ``[pruner]`` table (or ``pruner = "NAME"``), its rungs derived from the fidelity."""
    if "pruner" not in data:
        return None
    table = data["pruner"]
    if isinstance(table, str):
        table = {"name": table}
    if not isinstance(table, Mapping):
        raise _fail(source, "pruner", table, f"expected a pruner name ({', '.join(PRUNERS)}) or a table")
    name = table.get("name")
    if name not in PRUNERS:
        raise _fail(source, "pruner.name", name, f"expected one of: {', '.join(PRUNERS)}")
    allowed = ("name", "n_rungs", "reduction_factor", *_PRUNER_OPTIONS[name])
    for key in table:
        if key not in allowed:
            raise _fail(
                source,
                f"pruner.{key}",
                table[key],
                f"unknown option for {name}; allowed: {', '.join(allowed)}",
            )
    _check_prunable(source, name, sampler, objective)
    eta = read_integer(source, "pruner.reduction_factor", table.get("reduction_factor", 3), low=2, high=10)
    most = max_rungs(fidelity, eta)
    if most < 2:
        raise _fail(
            source,
            "pruner",
            name,
            f"fidelity {fidelity.name!r} has no cheaper rung (2 initial states, 1 kept period)",
        )
    n_rungs = read_integer(source, "pruner.n_rungs", table.get("n_rungs", min(3, most)), low=2)
    options = {
        k: read_integer(source, f"pruner.{k}", v, low=0)
        for k, v in table.items()
        if k not in ("name", "n_rungs", "reduction_factor")
    }
    try:
        rungs = rung_fidelities(fidelity, n_rungs, eta)
    except SpecError as exc:
        raise _fail(source, f"pruner.{exc.field}", exc.value, exc.allowed) from None
    return Pruner(name, rungs, eta, options)


def _check_prunable(source: str, name: str, sampler: str, objective: str) -> None:
    """Refuse a pruner where a study cannot use one: a multi-objective study, an objective no
    cheaper rung gives (the IPC, an analysis's score), a sampler that ranks whole generations."""
    if len(OBJECTIVE_KEYS[objective]) > 1:
        raise _fail(
            source, "pruner", name, f"Optuna prunes single-objective studies only; objective = {objective!r}"
        )
    if objective in IPC_OBJECTIVES:
        raise _fail(
            source,
            "pruner",
            name,
            f"objective {objective!r} is the body's IPC, which no readout fidelity changes: no cheaper rung",
        )
    if objective_analyses(objective):  # the rungs evaluate without analyses: no value to prune on
        raise _fail(
            source,
            "pruner",
            name,
            f"objective {objective!r} is computed by the analysis "
            f"{', '.join(map(repr, objective_analyses(objective)))}, which the lower rungs do not run",
        )
    if sampler == "cmaes":
        raise _fail(
            source,
            "pruner",
            name,
            "CMA-ES ranks whole generations and cannot use a pruned trial; use tpe, gp or random",
        )


def _low_corner(p: Parameter) -> Any:
    """The first choice of a categorical parameter, else the low end of its range."""
    if p.kind == "categorical":
        return p.choices[0]
    assert p.low is not None  # a numeric parameter has a range
    return int(p.low) if p.kind == "int" else p.low


def _high_corner(p: Parameter) -> Any:
    """The high end of a numeric parameter's range (None for a categorical one)."""
    if p.kind == "categorical" or p.high is None:
        return None
    return int(p.high) if p.kind == "int" else p.high


def _check_designs(study: Study) -> None:
    """Every parameter must land on a real spec field: try each at the low corner of its range,
    under every preset (a preset may define the regions a path names), then all together. A
    numeric parameter whose low end fails but whose high end holds has a bad ``low`` (and the
    other way round a bad ``high``): the message names that bound, not the path."""
    if study.space == "parts":
        _check_part_designs(study)
        return
    source, base, parameters = study.source, study.base, study.parameters
    probes = {p.name: _low_corner(p) for p in parameters}
    preset_params = [p for p in parameters if p.presets]
    for combo in itertools.product(*(p.choices for p in preset_params)):
        chosen = dict(probes, **{p.name: c for p, c in zip(preset_params, combo, strict=True)})
        for i, p in enumerate(parameters):
            if p.presets:
                continue
            low_error = _probe(base, preset_params, p, chosen, probes[p.name], source)
            high = _high_corner(p)
            high_error = None if high is None else _probe(base, preset_params, p, chosen, high, source)
            if low_error is not None and high is not None and high_error is None:
                raise _fail(
                    source,
                    f"parameters[{i}].low",
                    p.low,
                    f"not a valid value of {p.path} ({low_error.field}: {low_error.allowed})",
                )
            if low_error is not None:
                raise _fail(
                    source,
                    f"parameters[{i}].path",
                    p.path,
                    f"not a valid field of the base morphology ({low_error.field}: {low_error.allowed})",
                )
            if high_error is not None:
                raise _fail(
                    source,
                    f"parameters[{i}].high",
                    p.high,
                    f"not a valid value of {p.path} ({high_error.field}: {high_error.allowed})",
                )
        try:
            apply_parameters(base, parameters, chosen, source)
        except SpecError as exc:
            where = ", ".join(f"{p.name} = {c!r}" for p, c in zip(preset_params, combo, strict=True))
            i = parameters.index(preset_params[0])
            raise _fail(
                source, f"parameters[{i}].presets", where, f"not a valid design ({exc.field}: {exc.allowed})"
            ) from None


def _check_part_designs(study: Study) -> None:
    """A study in part space: every joint gets its parts, the spec parameters hold at both ends
    of their ranges, and the parts at the low corner make a valid as-built design."""

    source = study.source
    check_part_space(source, study.parameters, study.base)
    spec_params = [p for p in study.parameters if not p.part]
    probes = {p.name: _low_corner(p) for p in study.parameters}
    for p in spec_params:
        for bound, value in (("low", probes[p.name]), ("high", _high_corner(p))):
            if value is None:
                continue
            error = _probe(study.base, [], p, probes, value, source)
            if error is not None:
                raise _fail(
                    source, f"parameters[{study.parameters.index(p)}].{bound}",
                    getattr(p, bound), f"not a valid value of {p.path} ({error.field}: {error.allowed})",
                )  # fmt: skip
    try:
        study.morphology(probes)
    except SpecError as exc:
        if exc.source.startswith("custom spring"):
            return  # a rate no made-to-order spring meets is a trial's result (unbuildable), not a bad file
        raise _fail(
            source, "parameters", probes, f"not a buildable design ({exc.field}: {exc.allowed})"
        ) from None


def _probe(
    base: Morphology,
    preset_params: list[Parameter],
    p: Parameter,
    chosen: Mapping[str, Any],
    value: Any,
    source: str,
) -> SpecError | None:
    """The error of the design with ``p`` at ``value`` (the presets as ``chosen``), or None."""
    try:
        apply_parameters(base, [*preset_params, p], {**chosen, p.name: value}, source)
    except SpecError as exc:
        return exc
    return None
