"""The data behind a study's plots, computed from an ``optuna.Study`` (no matplotlib here).

Each function returns a NamedTuple of arrays that :mod:`codesign.app.study_plots` only
draws, so tests check numbers, not pixels. Every function reads COMPLETE trials and their
records (:class:`codesign.store.record.TrialRecord`: LP, HM, LP x HM, the ESP index, ...), so a
study of any sampler or objective works.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from numbers import Real
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import optuna
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.trial import FrozenTrial, TrialState

from codesign.exceptions import SpecError
from codesign.score.registry import SCORES
from codesign.search.stale import StaleReport, warn_stale
from codesign.search.study import OBJECTIVE_KEYS, OBJECTIVE_TERMS, SCORE_NAMES, Study, load_study
from codesign.serialize import json_ready
from codesign.store.record import ESP_INDEX, STUDY_FILE_ATTR, TrialRecord
from codesign.store.storage import STUDY_NAME, default_url, read_storage, redact_url

__all__ = [
    "VALUES",
    "HeatmapData",
    "HistoryData",
    "ParetoData",
    "ImportanceData",
    "load_results",
    "complete_trials",
    "parameter_names",
    "heatmap_data",
    "history_data",
    "pareto_data",
    "importance_data",
    "SCORE_LABELS",
    "discrimination_data",
    "discrimination_summary",
    "DISCRIMINATION_VALUES",
    "check_stale",
]

# Short names of the scores a trial records: every single study objective and the ESP index;
# any other user attribute name works too.
VALUES = {name: keys[0] for name, keys in OBJECTIVE_KEYS.items() if len(keys) == 1} | {"esp": ESP_INDEX}

#: What each score is, for an axis: by its short name (:data:`codesign.score.registry.SCORES`).
SCORE_LABELS = {s.short: s.label for s in SCORES}

#: Units by the suffix of a spec field's name (every field names its unit), longest first.
_UNIT_SUFFIXES = (
    ("_Nms_per_rad", "Nms/rad"),
    ("_Nm_per_rad", "Nm/rad"),
    ("_N_per_m", "N/m"),
    ("_Nm", "Nm"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_kg", "kg"),
    ("_Hz", "Hz"),
    ("_pct", "%"),
    ("_m", "m"),
    ("_N", "N"),
    ("_s", "s"),
)
#: The paper's symbols of the quantities a study searches over.
_SYMBOLS = {"stiffness": "S", "damping": "D", "period": "T", "amplitude": "A"}


def _quantity(path: str) -> tuple[str, str]:
    """The quantity and the unit of a dotted spec field (``joints.stiffness_Nm_per_rad[C5]``:
    ``("stiffness", "Nm/rad")``); the unit ``""`` where the name gives none (a ratio, a seed)."""
    field = path.rsplit(".", 1)[-1].split("[", 1)[0]
    for suffix, unit in _UNIT_SUFFIXES:
        if field.endswith(suffix) and len(field) > len(suffix):
            return field[: -len(suffix)], unit
    return field, ""


def parameter_unit(path: str) -> str:
    """The unit of the spec field ``path`` (``"Nm/rad"``, ``"s"``; ``""`` for none)."""
    return _quantity(path)[1]


def parameter_label(name: str, path: str = "") -> str:
    """An axis label for parameter ``name`` over the spec field ``path``: the name, the paper's
    symbol of its quantity and its unit, e.g. ``"stiffness S [Nm/rad]"``; the name alone where
    the path is unknown (a stored study without its file) or gives neither."""
    quantity, unit = _quantity(path) if path else ("", "")
    symbol = _SYMBOLS.get(quantity)
    label = name if symbol is None or symbol == name else f"{name} {symbol}"
    return f"{label} [{unit}]" if unit else label


def stored_objective(ostudy: optuna.Study) -> str:
    """The objective a stored study maximizes, read from its metric names (which
    :func:`codesign.search.optimize.open_study` sets); ``lp_x_hm`` where they say none."""
    names = tuple(ostudy.metric_names or ())
    if len(names) == 1 and names[0] in OBJECTIVE_TERMS:
        return names[0]
    by_keys = {keys: name for name, keys in OBJECTIVE_KEYS.items() if len(keys) > 1}
    return by_keys.get(names, "lp_x_hm")


class HeatmapData(NamedTuple):
    """A value over two parameters, one inner map per cell of up to two outer parameters.

    ``z`` is shaped ``(n_rows, n_cols, ny, nx)``: rows follow ``outer_values[0]``, columns
    ``outer_values[1]`` (one row or column where fewer outer parameters are given). A cell is the
    mean over the trials that share its parameters (``count`` of them); NaN where none did.

    ``sampled``: the trials do not fill the grid of the values they took (a sampler other than
    ``grid``): the map is then drawn as its trials, one point each at ``(point_x, point_y)``
    coloured by ``point_value`` in panel ``point_cell`` (row, column), not as cells of sizes
    the sampler chose. A non-numeric axis holds the index of each value. ``x_label``,
    ``y_label`` and ``outer_units`` carry the parameters' units where the study file gives
    their spec fields.
    """

    x: str
    y: str
    value: str
    x_values: list[Any]
    y_values: list[Any]
    x_log: bool
    y_log: bool
    outer: tuple[str, ...]
    outer_values: tuple[list[Any], ...]
    z: np.ndarray
    counts: np.ndarray  # trials per cell
    sampled: bool = False
    point_x: np.ndarray = np.zeros(0)  # (n_points,)
    point_y: np.ndarray = np.zeros(0)
    point_value: np.ndarray = np.zeros(0)
    point_cell: np.ndarray = np.zeros((0, 2), dtype=int)  # (n_points, 2): panel row, column
    x_label: str = ""
    y_label: str = ""
    outer_units: tuple[str, ...] = ()


class HistoryData(NamedTuple):
    """Trial number, its value and the best value so far, in trial order (COMPLETE trials)."""

    value: str
    direction: str
    number: np.ndarray
    values: np.ndarray
    best: np.ndarray


class ParetoData(NamedTuple):
    """The pair of scores the study's ``objective`` is made of, for every COMPLETE trial that
    records both, and whether the trial is on their Pareto set (both maximized): LP and HM
    (``x`` = ``"lp"``, ``y`` = ``"hm"``) for an accuracy objective (``lp_x_hm``, ``lp``, ``hm``,
    ``pareto``, and the IPC's single objectives), their information in bits (``"info_lp"``,
    ``"info_hm"``) for an information one, and ``lp_x_hm`` and ``ipc`` for ``ipc_pareto``.

    ``best`` is the trial number of the study's best (its highest value among the feasible trials
    of a single objective, the lowest number of a tie; of a Pareto objective the highest product
    of the pair on the front), None without trials; ``best_label`` says which.
    """

    objective: str
    x: str
    y: str
    x_label: str
    y_label: str
    number: np.ndarray
    x_values: np.ndarray
    y_values: np.ndarray
    on_front: np.ndarray
    best: int | None
    best_label: str


class ImportanceData(NamedTuple):
    """Parameter names and their importances (fANOVA, seeded), most important first; ``note``
    says why the lists are empty where they are."""

    target: str
    names: list[str]
    importances: list[float]
    note: str


def storage_url(name: str, storage: str | None = None) -> str:
    """``storage``, or the default storage of study ``name``: ``sqlite:///runs/<name>/study.db``."""
    return default_url(name, storage)


#: The folder (relative to the working folder) where a study name finds its study file.
STUDIES_FOLDER = Path("studies")

log = logging.getLogger(__name__)


def _named_study_file(name: str) -> Path | None:
    """The study file under ``studies/`` whose study name is ``name`` (``studies/<name>.toml``
    looked at first), or None."""
    import tomllib

    if not STUDIES_FOLDER.is_dir():
        return None
    direct = STUDIES_FOLDER / f"{name}.toml"
    for path in (direct, *sorted(STUDIES_FOLDER.rglob("*.toml"))):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            continue  # no study this name can mean; named by its path, the file reports its error
        if data.get("name", path.stem) == name:
            return path
    return None


def resolve_study(ref: str) -> tuple[str, Study | None]:
    """The one rule by which every command finds a study: ``ref`` is a study TOML path, or a
    study name; a name reads the study file of that name under ``studies/`` of the working
    folder (``studies/<name>.toml`` or any other) where there is one, else names only the stored
    study. Returns the study name and its parsed study file (None: a stored study only;
    :func:`load_results` then reads the file its run recorded, where that still exists).

    Raises:
      SpecError: a bad study file, or ``ref`` neither a TOML path nor a study name.
    """
    if ref.endswith(".toml") or Path(ref).is_file():
        study = load_study(ref)
        return study.name, study
    if not STUDY_NAME.fullmatch(ref):
        raise SpecError(ref, "study", ref, "expected a study TOML path or a study name")
    path = _named_study_file(ref)
    return ref, None if path is None else load_study(path)


def load_results(ref: str, storage: str | None = None) -> tuple[optuna.Study, Study | None]:
    """The stored Optuna study of ``ref`` (:func:`resolve_study`: a study TOML path or a study
    name) on ``storage`` (default ``sqlite:///runs/<name>/study.db``), and the parsed study file
    where one was found. Opens the storage only to read: a missing SQLite file is an error, not a
    new study.

    Raises:
      SpecError: no such study file, database or study in the storage.
    """
    name, study = resolve_study(ref)
    url = storage_url(name, storage)
    if url.startswith("sqlite:///") and not Path(url.removeprefix("sqlite:///")).is_file():
        raise SpecError(
            ref,
            "storage",
            redact_url(url),
            "no such study database; run codesign optimize or sweep, or pass --storage",
        )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    rdb = read_storage(url)
    log.info("reading study %r from %s", name, redact_url(url))
    try:
        ostudy = optuna.load_study(study_name=name, storage=rdb)
    except KeyError:
        held = ", ".join(optuna.get_all_study_names(rdb)) or "none"
        raise SpecError(ref, "study", name, f"not in storage {redact_url(url)}; it holds: {held}") from None
    recorded = ostudy.user_attrs.get(STUDY_FILE_ATTR)
    if study is None and isinstance(recorded, str) and Path(recorded).is_file():
        study = load_study(recorded)  # the file the run recorded (another working folder)
    if log.isEnabledFor(logging.INFO):  # counting the trials reads them all
        log.info(
            "study %r: %d trials; study file %s", name, len(ostudy.get_trials(deepcopy=False)),
            study.source if study is not None else "none",
        )  # fmt: skip
    return ostudy, study


def check_stale(ostudy: optuna.Study, study: Study | None, storage: str | None = None) -> StaleReport | None:
    """The stored results of ``ostudy`` (read by :func:`load_results` from ``storage``) that this
    code and ``study``, its study file, would not give (:func:`codesign.search.stale.stale_trials`),
    with one warning line where there are any: what every command that publishes stored numbers
    checks. None without a study file (nothing to recompute the keys from)."""
    if study is None:
        log.info("study %r: no study file, so its stored trials are not checked", ostudy.study_name)
        return None
    url = redact_url(storage_url(ostudy.study_name, storage))
    trials = ostudy.get_trials(deepcopy=False)
    return warn_stale(study, trials, url, resuming=False, name=ostudy.study_name)


def complete_trials(ostudy: optuna.Study) -> list[FrozenTrial]:
    return ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def parameter_names(ostudy: optuna.Study) -> list[str]:
    """Parameter names in the order the trials suggested them (first seen first)."""
    names: list[str] = []
    for t in complete_trials(ostudy):
        for name in t.distributions:
            if name not in names:
                names.append(name)
    return names


def _attr(value: str) -> str:
    return VALUES.get(value, value)


def _sorted(values: set[Any]) -> list[Any]:
    if all(isinstance(v, Real) for v in values):
        return sorted(values)
    return sorted(values, key=repr)


def _is_log(trials: Sequence[FrozenTrial], name: str) -> bool:
    for t in trials:
        d = t.distributions.get(name)
        if isinstance(d, (FloatDistribution, IntDistribution)):
            return bool(d.log)
        if isinstance(d, CategoricalDistribution):
            return False
    return False


def heatmap_data(
    ostudy: optuna.Study,
    x: str,
    y: str,
    value: str = "objective",
    outer: Sequence[str] | None = None,
    study: Study | None = None,
) -> HeatmapData:
    """Grid of ``value`` (a user attribute or one of :data:`VALUES`) over parameters ``x`` and
    ``y``, with up to two ``outer`` parameters (e.g. ``("period", "amplitude")``: the paper's
    layout of one inner S x D map per input cell). Axes hold the distinct values the trials took;
    every trial is also a point (:class:`HeatmapData`), and ``sampled`` says whether the trials
    fill the grid of their values (each inner map that holds any trial has one in every cell).
    ``study``, the study file, gives the axes' units (its parameters' spec fields).

    Raises:
      ValueError: more than two outer parameters.
    """
    outer = tuple(outer or ())
    if len(outer) > 2:
        raise ValueError(f"at most two outer parameters, got {outer}")
    key = _attr(value)
    names = (x, y, *outer)
    trials, values = [], []
    for t in complete_trials(ostudy):
        v = TrialRecord.from_trial(t).get(key)
        if all(n in t.params for n in names) and _finite(v):
            trials.append(t)
            values.append(float(v))
    axes = [_sorted({t.params[n] for t in trials}) for n in names]
    outer_axes = tuple(axes[2:])
    shape = (
        len(outer_axes[0]) if len(outer) >= 1 else 1,
        len(outer_axes[1]) if len(outer) == 2 else 1,
        len(axes[1]),
        len(axes[0]),
    )
    total = np.zeros(shape)
    count = np.zeros(shape, dtype=int)
    cells = []
    for t, v in zip(trials, values, strict=True):
        ix, iy = axes[0].index(t.params[x]), axes[1].index(t.params[y])
        r = axes[2].index(t.params[outer[0]]) if len(outer) >= 1 else 0
        c = axes[3].index(t.params[outer[1]]) if len(outer) == 2 else 0
        total[r, c, iy, ix] += v
        count[r, c, iy, ix] += 1
        cells.append((r, c))
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    used = count.sum(axis=(2, 3)) > 0  # the inner maps that hold any trial
    sampled = bool(np.any(count[used] == 0))

    def position(n: str, values_: list[Any]) -> np.ndarray:
        numeric = all(isinstance(v, Real) for v in values_)
        return np.array([float(t.params[n]) if numeric else values_.index(t.params[n]) for t in trials])

    paths = {p.name: p.path for p in study.parameters} if study is not None else {}
    return HeatmapData(
        x=x,
        y=y,
        value=key,
        x_values=axes[0],
        y_values=axes[1],
        x_log=_is_log(trials, x),
        y_log=_is_log(trials, y),
        outer=outer,
        outer_values=outer_axes,
        z=z,
        counts=count,
        sampled=sampled,
        point_x=position(x, axes[0]),
        point_y=position(y, axes[1]),
        point_value=np.array(values, dtype=float),
        point_cell=np.array(cells, dtype=int).reshape(-1, 2),
        x_label=parameter_label(x, paths.get(x, "")),
        y_label=parameter_label(y, paths.get(y, "")),
        outer_units=tuple(parameter_unit(paths.get(n, "")) for n in outer),
    )


def _finite(v: Any) -> bool:
    return isinstance(v, Real) and math.isfinite(float(v))


def history_data(ostudy: optuna.Study, value: str | None = None) -> HistoryData:
    """The optimization history. ``value`` None: the study's own objective (its first value on a
    multi-objective study gives way to LP x HM, the ``objective`` attribute); else a user
    attribute or one of :data:`VALUES`, maximized."""
    trials = complete_trials(ostudy)
    direction = "maximize"
    if value is None and len(ostudy.directions) == 1:
        name = (ostudy.metric_names or ["value"])[0]
        vals = [t.value for t in trials]
        if ostudy.direction == optuna.study.StudyDirection.MINIMIZE:
            direction = "minimize"
    else:
        name = _attr(value or "objective")
        vals = [TrialRecord.from_trial(t).get(name, math.nan) for t in trials]
    number = np.array([t.number for t in trials], dtype=int)
    values = np.array(vals, dtype=float)
    filled = np.where(np.isnan(values), -np.inf if direction == "maximize" else np.inf, values)
    acc = np.maximum.accumulate if direction == "maximize" else np.minimum.accumulate
    best = acc(filled) if len(filled) else filled
    best = np.where(np.isinf(best), np.nan, best)
    return HistoryData(name, direction, number, values, best)


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """Non-dominated rows of ``points`` (n x k), every column maximized; ties both stay."""
    n = len(points)
    mask = np.ones(n, dtype=bool)
    for i in range(n):
        ge = np.all(points >= points[i], axis=1)
        gt = np.any(points > points[i], axis=1)
        mask[i] = not np.any(ge & gt)
    return mask


def pareto_data(ostudy: optuna.Study, objective: str | None = None) -> ParetoData:
    """The pair of scores of the study's ``objective`` (default: the stored study's own,
    :func:`stored_objective`) for every COMPLETE trial that records both, their Pareto set and
    the study's best (:class:`ParetoData`)."""
    objective = objective or stored_objective(ostudy)
    terms = OBJECTIVE_TERMS[objective]
    if len(terms) == 2:  # a Pareto objective: its own pair (LP x HM and IPC for ipc_pareto)
        x, y = terms
    else:
        x, y = ("info_lp", "info_hm") if objective.startswith("info_") else ("lp", "hm")
    rows = []
    for t in complete_trials(ostudy):
        r = TrialRecord.from_trial(t)
        a, b = r.get(SCORE_NAMES[x]), r.get(SCORE_NAMES[y])
        if _finite(a) and _finite(b):
            value = t.values[0] if len(terms) == 1 else float(a) * float(b)
            rows.append((t.number, float(a), float(b), float(value), r.feasible))
    number = np.array([r[0] for r in rows], dtype=int)
    xs = np.array([r[1] for r in rows], dtype=float)
    ys = np.array([r[2] for r in rows], dtype=float)
    mask = pareto_mask(np.column_stack([xs, ys])) if rows else np.zeros(0, dtype=bool)
    # The best as the summary picks it: feasible (and, of a Pareto objective, on the front).
    candidates = [(v, -n) for (n, _, _, v, ok), front in zip(rows, mask, strict=True)
                  if ok and (front or len(terms) == 1) and math.isfinite(v)]  # fmt: skip
    best = -max(candidates)[1] if candidates else None
    if len(terms) == 1:
        best_label = f"best {objective}"
    else:
        best_label = f"best {x} x {y} on the front"
    return ParetoData(
        objective, x, y, SCORE_LABELS[x], SCORE_LABELS[y], number, xs, ys, mask, best, best_label
    )


def importance_data(ostudy: optuna.Study, value: str | None = None, seed: int = 0) -> ImportanceData:
    """Parameter importances (Optuna's fANOVA evaluator, seeded) for the study's objective or,
    on a multi-objective study or with ``value``, for a user attribute. Empty, with a note, when
    fewer than two COMPLETE trials exist or the evaluator cannot fit (e.g. a parameter never
    changed)."""
    trials = complete_trials(ostudy)
    if value is None and len(ostudy.directions) == 1:
        target_name = (ostudy.metric_names or ["value"])[0]
        target = None
    else:
        target_name = _attr(value or "objective")

        def target(t: FrozenTrial) -> float:
            return float(TrialRecord.from_trial(t).get(target_name, math.nan))

    if len(trials) < 2:
        return ImportanceData(target_name, [], [], f"needs at least 2 complete trials, found {len(trials)}")
    evaluator = optuna.importance.FanovaImportanceEvaluator(seed=seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            imp = optuna.importance.get_param_importances(ostudy, evaluator=evaluator, target=target)
    except (ValueError, RuntimeError) as exc:
        return ImportanceData(target_name, [], [], f"importances unavailable: {exc}")
    if not imp:
        return ImportanceData(target_name, [], [], "no parameter varied across the complete trials")
    return ImportanceData(target_name, list(imp), [float(v) for v in imp.values()], "")


class DiscriminationData(NamedTuple):
    """How well a study's evaluation tells its designs apart (one value, e.g. LP x HM).

    ``n_designs`` designs, ``best`` the highest value, ``best_se`` its standard error and
    ``best_params`` its parameters; ``share_within`` the share of designs within ``within``
    (relative) of the best; ``n_indistinguishable`` designs whose gap to the best is under twice
    the standard error of the difference (sqrt(se_best^2 + se^2)), the best included;
    ``spearman`` the rank agreement of the designs' values between this study and a second one
    on the same designs (e.g. other noise draws; NaN without one) over ``n_common`` designs;
    ``draw_sd`` the spread one design's value has between the two, std(a - b) / sqrt(2), to
    hold against ``mean_se``, the mean standard error the trials recorded."""

    value: str
    n_designs: int
    best: float
    best_se: float
    best_params: dict[str, Any]
    within: float
    share_within: float
    n_indistinguishable: int
    spearman: float
    n_common: int
    draw_sd: float = float("nan")
    mean_se: float = float("nan")


def _design_values(
    ostudy: optuna.Study, attr: str, ignore: Sequence[str]
) -> dict[tuple[Any, ...], tuple[float, float, dict[str, Any]]]:
    out = {}
    for t in complete_trials(ostudy):
        record = TrialRecord.from_trial(t)
        v = record.get(attr)
        if not _finite(v):
            continue
        params = {k: p for k, p in t.params.items() if k not in ignore}
        key = tuple(sorted(params.items()))
        se = record.get(f"{attr}_se")
        out[key] = (float(v), float(se) if _finite(se) else float("nan"), params)
    return out


def discrimination_data(
    ostudy: optuna.Study,
    other: optuna.Study | None = None,
    value: str = "lp_x_hm",
    within: float = 0.05,
    ignore: Sequence[str] = ("noise_seed",),
) -> DiscriminationData:
    """Discrimination of ``ostudy``'s designs by ``value`` (a short name of :data:`VALUES` or a
    user attribute), and the rank agreement with ``other`` on the designs both evaluated
    (parameters named in ``ignore``, such as the noise seed, are not part of a design)."""
    from codesign.score.metrics import spearman

    attr = _attr(value)
    mine = _design_values(ostudy, attr, ignore)
    if not mine:
        raise SpecError(ostudy.study_name, "study", value, "has no complete trial with that value")
    vals = np.array([v for v, _, _ in mine.values()])
    ses = np.array([se for _, se, _ in mine.values()])
    i_best = int(np.argmax(vals))
    best, best_se = float(vals[i_best]), float(ses[i_best])
    gap_se = np.sqrt(best_se**2 + ses**2)
    rho, n_common, draw_sd = float("nan"), 0, float("nan")
    if other is not None:
        theirs = _design_values(other, attr, ignore)
        common = [k for k in mine if k in theirs]
        n_common = len(common)
        if n_common >= 3:
            a = np.array([mine[k][0] for k in common])
            b = np.array([theirs[k][0] for k in common])
            rho = spearman(a, b)
            draw_sd = float(np.std(a - b, ddof=1) / np.sqrt(2))
    return DiscriminationData(
        value=attr,
        n_designs=len(mine),
        best=best,
        best_se=best_se,
        best_params=list(mine.values())[i_best][2],
        within=within,
        share_within=float(np.mean(vals >= (1 - within) * best)),
        n_indistinguishable=int(np.sum(best - vals < 2 * np.nan_to_num(gap_se, nan=0.0))),
        spearman=rho,
        n_common=n_common,
        draw_sd=draw_sd,
        mean_se=float(np.nanmean(ses)) if np.isfinite(ses).any() else float("nan"),
    )


#: The values ``discrimination_summary`` judges unless told.
DISCRIMINATION_VALUES = ("lp_x_hm", "info_lp_x_hm")


def discrimination_summary(
    study: str,
    other: str | None = None,
    storage: str | None = None,
    values: Sequence[str] | None = None,
    within: float = 0.05,
) -> dict[str, dict[str, Any]]:
    """:func:`discrimination_data` of the stored study ``study`` (a TOML path or a name, read by
    :func:`load_results` from ``storage``) against ``other`` (the same designs under other draws),
    for each of ``values`` (default :data:`DISCRIMINATION_VALUES`), JSON-ready (NaN as None), by
    value; each with ``stale_trials`` and ``other_stale_trials``, the stored results this code
    would not give (:func:`check_stale`, one warning per study; None: no study file to check them
    by, or no other study)."""
    ostudy, parsed = load_results(study, storage)
    stale = check_stale(ostudy, parsed, storage)
    other_study, other_stale = None, None
    if other:
        other_study, other_parsed = load_results(other, storage)
        other_stale = check_stale(other_study, other_parsed, storage)
    out: dict[str, dict[str, Any]] = {}
    for value in values or DISCRIMINATION_VALUES:
        data = discrimination_data(ostudy, other_study, value, within)
        out[value] = json_ready(data._asdict(), digits=None)
        out[value]["stale_trials"] = None if stale is None else stale.n_stale
        out[value]["other_stale_trials"] = None if other_stale is None else other_stale.n_stale
    return out
