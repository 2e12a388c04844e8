"""Robot logs: the CSV format of a recorded RobOstrich run, its reader, and the recording it gives.

A log is a folder of CSV files (``*.csv``, or gzipped ``*.csv.gz``), one per run (a run may hold
several plates in turn), and an optional sidecar ``log.toml`` (see ``docs/logs.md``). Every CSV
has a header row naming its columns, the unit in the name:

- ``time_s``: the logger's clock [s], increasing at a regular rate f_s;
- ``C2_deg`` ... ``C18_deg`` (or ``_rad``): the 17 joint angles, by vertebra, C2 next to the head;
- ``force_tangential_N``, ``force_vertical_N``: the force of the plate on the beak [N];
- ``motor_deg`` (or ``motor_rad``): the motor angle (its command or its encoder), which holds the
  cosine input of eq. ``input`` and so the periods;
- ``plate``: the plate's label (a name listed in the sidecar's ``plates``, or a class index).

The joints, the forces or both may be logged (all 17 joints, both forces). Lines starting with
``#`` are comments. :func:`read_logs` validates every cell (one-line :class:`SpecError`: file,
line, column, value, what is allowed) and :func:`to_recording` cuts each run into periods of
the cosine input, resamples them to the analysis rate and returns the simulator's
:class:`codesign.sim.simulate.Recording` layout (class, run, period, sample, channel), so that
:func:`codesign.score.evaluate.evaluate_recording` scores it unchanged.
"""

from __future__ import annotations

import gzip
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from codesign.design.changes import with_changes
from codesign.design.channels import CHANNEL_KINDS, LOG_UNITS, ChannelKind, channel_kind, log_column
from codesign.design.spec import (
    CLASS_SETS,
    JOINT_NAMES,
    MAX_SAMPLING_RATE_HZ,
    Morphology,
    default_morphology,
    load_morphology,
    read_text,
    read_toml,
)
from codesign.exceptions import SpecError
from codesign.sim.simulate import Recording

__all__ = [
    "LoggedRecording",
    "PLATE_COLUMN",
    "RobotLog",
    "Run",
    "SIDECAR",
    "TIME_COLUMN",
    "log_design",
    "motor_fit",
    "read_logs",
    "to_recording",
]

FloatArray = NDArray[np.float64]

TIME_COLUMN = "time_s"
PLATE_COLUMN = "plate"
#: The force's log columns and channels (:data:`codesign.design.channels.CHANNEL_KINDS`).
FORCE_COLUMNS = channel_kind("beak_force").log_columns()
FORCE_CHANNELS = channel_kind("beak_force").channels
MOTOR_COLUMNS = ("motor_deg", "motor_rad")
SIDECAR = "log.toml"
#: A time step more than this share off the log's 1 / f_s is irregular; a step of 1.5 / f_s or
#: more is a gap (missing samples). 5 %: a logger's timestamps jitter by its scheduler's
#: latency (of the order of 10 us at 750 Hz, under 1 %), and the time column's printed digits.
TIME_TOLERANCE = 0.05
#: The motor signal's period may differ from the given T by this share at most.
PERIOD_TOLERANCE = 0.01


def joint_column(joint: str, unit: str = "deg") -> str:
    """The column of a joint angle: ``C2_deg`` (``unit`` deg or rad)."""
    return log_column(joint, unit)


def _columns() -> dict[str, float]:
    """Every column a log may have, with its unit's factor to the recording's unit (rad, N, s):
    the time, every kind's channels in each of its units (:data:`CHANNEL_KINDS`, read at each
    call) and the motor."""
    return {
        TIME_COLUMN: 1.0,
        **{log_column(c, u): LOG_UNITS[u][0] for k in CHANNEL_KINDS for u in k.log_units for c in k.channels},
        "motor_deg": math.pi / 180,
        "motor_rad": 1.0,
    }


#: The sidecar's fields of no channel kind (all optional) and what each holds; every kind adds
#: its range and step (:func:`sidecar_fields`).
_SIDECAR_FIELDS = {
    "sampling_rate_Hz": "the logger's f_s [Hz] (default: from the time column)",
    "period_s": "the input's period T [s] (default: the design's, else the motor signal's)",
    "period_start_s": "the time [s] of a period's start, the cosine's phase 0 (default: fitted)",
    "washout_periods": "whole periods dropped at the start of every run (default 0)",
    "plates": "the plate labels, in class order (default: labels are class indices 0, 1, ...)",
    "design": "the morphology TOML the robot was built from, relative to the sidecar",
}
_SIMULATED_FIELD = {"simulated": "a table: the noise the simulator used (written by the exporter; not read)"}


def sidecar_fields() -> dict[str, str]:
    """The sidecar's fields (all optional) and what each holds: those of no channel kind, each
    kind's full scale (``<stem>_full_scale_<spec unit>``), each kind's step
    (``<stem>_resolution_<spec unit>``, :data:`codesign.design.channels.CHANNEL_KINDS`) and
    ``simulated``, in that order."""
    full_scales = {
        k.full_scale_field: f"the range of {k.what} [{k.spec_unit}] (default [{k.full_scale[0]:g}, "
        f"{k.full_scale[1]:g}])"
        for k in CHANNEL_KINDS
    }
    steps = {
        k.resolution_field: f"the step of {k.what} [{k.spec_unit}] (default: the design's)"
        for k in CHANNEL_KINDS
    }
    return {**_SIDECAR_FIELDS, **full_scales, **steps, **_SIMULATED_FIELD}


def _default_full_scale() -> dict[str, tuple[float, float]]:
    return {k.name: k.full_scale for k in CHANNEL_KINDS}


def _default_resolution() -> dict[str, float | None]:
    return dict.fromkeys((k.name for k in CHANNEL_KINDS), None)


@dataclass(frozen=True)
class LogMeta:
    """The sidecar ``log.toml`` of a folder of logs (every field optional, see
    :func:`sidecar_fields`); ``source`` is its path, or the folder where there is none.

    ``full_scale``: each channel kind's sensors' range (low, high) [its spec unit: deg, N], by
    kind name (default: the kind's :attr:`~codesign.design.channels.ChannelKind.full_scale`);
    ``resolution``: each kind's sensors' step [spec unit], None where the sidecar gives none
    (the design's then)."""

    source: str
    sampling_rate_Hz: float | None = None
    period_s: float | None = None
    period_start_s: float | None = None
    washout_periods: int = 0
    plates: tuple[str, ...] | None = None
    design: str | None = None
    full_scale: Mapping[str, tuple[float, float]] = field(default_factory=_default_full_scale)
    resolution: Mapping[str, float | None] = field(default_factory=_default_resolution)


@dataclass(frozen=True)
class Run:
    """One stretch of a log at one plate: ``time_s`` (n,) [s], ``channels`` (n, n_channel) in
    the recording's units (rad, N) named by :attr:`RobotLog.channels`, ``motor_rad`` (n,) and
    the plate's class. ``source`` is the file, ``first_line`` the file's line of its first row."""

    source: str
    first_line: int
    plate: int
    time_s: FloatArray
    channels: FloatArray
    motor_rad: FloatArray


@dataclass(frozen=True)
class RobotLog:
    """Validated logs: their runs, the sidecar, the channels (the simulator's names: ``C2`` ...
    ``C18`` [rad], ``force_tangential``, ``force_vertical`` [N]), the logger's rate [Hz] and
    the plates' labels in class order."""

    runs: tuple[Run, ...]
    meta: LogMeta
    channels: tuple[str, ...]
    sampling_rate_Hz: float
    plates: tuple[str, ...]
    files: tuple[str, ...]


# --------------------------------------------------------------------------- sidecar


def _interval(source: str, key: str, value: Any, unit: str) -> tuple[float, float]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
        or not value[0] < 0 < value[1]
    ):
        raise SpecError(source, key, value, f"expected [min, max] with min < 0 < max [{unit}]")
    return float(value[0]), float(value[1])


def _positive(source: str, key: str, value: Any, unit: str, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= high:
        bound = "" if math.isinf(high) else f" and <= {high:g}"
        raise SpecError(source, key, value, f"expected a number > 0{bound} [{unit}]")
    return float(value)


def read_sidecar(path: Path) -> LogMeta:
    """Read and validate a sidecar ``log.toml``.

    Raises:
      SpecError: an unknown field, a value of the wrong type or out of range.
    """
    source = str(path)
    data = read_toml(path)
    fields = sidecar_fields()
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise SpecError(source, unknown[0], data[unknown[0]], f"unknown field; allowed: {', '.join(fields)}")
    meta = LogMeta(source=source)
    changes: dict[str, Any] = {}
    if "sampling_rate_Hz" in data:
        changes["sampling_rate_Hz"] = _positive(
            source, "sampling_rate_Hz", data["sampling_rate_Hz"], "Hz", MAX_SAMPLING_RATE_HZ
        )
    if "period_s" in data:
        changes["period_s"] = _positive(source, "period_s", data["period_s"], "s")
    if "period_start_s" in data:
        value = data["period_start_s"]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise SpecError(source, "period_start_s", value, "expected a finite number [s]")
        changes["period_start_s"] = float(value)
    if "washout_periods" in data:
        value = data["washout_periods"]
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise SpecError(source, "washout_periods", value, "expected a whole number >= 0")
        changes["washout_periods"] = value
    if "plates" in data:
        value = data["plates"]
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(v, str) and v.strip() == v and v for v in value)
            or len(set(value)) != len(value)
        ):
            raise SpecError(source, "plates", value, "expected a list of distinct, non-empty labels")
        changes["plates"] = tuple(value)
    if "design" in data:
        value = data["design"]
        if not isinstance(value, str) or not value:
            raise SpecError(source, "design", value, "expected the path of a morphology TOML")
        changes["design"] = str(path.parent / value)
    full_scale = dict(meta.full_scale)
    for kind in CHANNEL_KINDS:
        key = kind.full_scale_field
        if key in data:
            full_scale[kind.name] = _interval(source, key, data[key], kind.spec_unit)
    resolution = dict(meta.resolution)
    for kind in CHANNEL_KINDS:
        key = kind.resolution_field
        if key in data:
            resolution[kind.name] = _positive(source, key, data[key], kind.spec_unit)
    changes.update(full_scale=full_scale, resolution=resolution)
    if "simulated" in data and not isinstance(data["simulated"], Mapping):
        raise SpecError(source, "simulated", data["simulated"], "expected a table")
    return replace(meta, **changes)


# --------------------------------------------------------------------------- CSV


def _cell_error(source: str, line: int, column: str, value: object, allowed: str) -> SpecError:
    return SpecError(source, f"line {line}, column {column}", value, allowed)


def _columns_text(kind: ChannelKind) -> str:
    """A kind's log columns in words: ``C2_deg ... C18_deg (or _rad)``."""
    cols = kind.log_columns()
    text = f"{cols[0]} ... {cols[-1]}" if len(cols) > 2 else ", ".join(cols)
    others = ", ".join(f"_{u}" for u in kind.log_units[1:])
    return f"{text} (or {others})" if others else text


def _header(source: str, names: list[str], line: int) -> list[str]:
    """Check a header row; returns the column names."""
    seen: set[str] = set()
    columns = _columns()
    for name in names:
        if name not in columns and name != PLATE_COLUMN:
            allowed = (
                f"unknown column; expected {TIME_COLUMN}, "
                + "".join(f"{_columns_text(k)}, " for k in CHANNEL_KINDS)
                + f"motor_deg (or motor_rad), {PLATE_COLUMN}"
            )
            raise SpecError(source, f"line {line}, header", name, allowed)
        if name in seen:
            raise SpecError(source, f"line {line}, header", name, "a column given twice")
        seen.add(name)
    for required, what in ((TIME_COLUMN, "the time [s]"), (PLATE_COLUMN, "the plate label")):
        if required not in seen:
            raise SpecError(
                source, f"line {line}, header", ",".join(names), f"missing column {required} ({what})"
            )
    if not seen & set(MOTOR_COLUMNS):
        raise SpecError(
            source,
            f"line {line}, header",
            ",".join(names),
            "missing column motor_deg (or motor_rad), the motor angle",
        )
    if set(MOTOR_COLUMNS) <= seen:
        raise SpecError(source, f"line {line}, header", "motor_rad", "give motor_deg or motor_rad, not both")
    given = []
    for kind in CHANNEL_KINDS:
        for c in kind.channels:
            if len(units := [u for u in kind.log_units if log_column(c, u) in seen]) > 1:
                raise SpecError(
                    source,
                    f"line {line}, header",
                    log_column(c, units[1]),
                    f"give {' or '.join(log_column(c, u) for u in units)}, not both",
                )
        logged = [c for c in kind.channels if any(log_column(c, u) in seen for u in kind.log_units)]
        if logged and len(logged) != len(kind.channels):
            missing = [c for c in kind.channels if c not in logged]
            raise SpecError(
                source,
                f"line {line}, header",
                ",".join(names),
                f"missing column {log_column(missing[0], kind.log_units[0])}: {kind.all_or_none}",
            )
        given += logged
    if not given:
        whats = [k.what for k in CHANNEL_KINDS]
        raise SpecError(
            source,
            f"line {line}, header",
            ",".join(names),
            f"no sensor column: expected {', '.join(whats)} or {'both' if len(whats) == 2 else 'several'}",
        )
    return names


def _read_csv(path: Path) -> tuple[list[str], NDArray[np.str_], list[int]]:
    """The header, the cells (n_row, n_column) as strings and each row's line number."""
    source = str(path)
    if path.name.endswith(".gz"):
        try:
            blob = gzip.decompress(path.read_bytes())
        except (OSError, EOFError) as exc:
            raise SpecError(source, "<file>", source, f"cannot be read as gzip ({exc})") from None
        try:
            text = blob.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise SpecError(
                source, "<file>", f"offset {exc.start}", "not UTF-8 text; expected a UTF-8 CSV file"
            ) from None
    else:
        text = read_text(path, "CSV")
    header: list[str] | None = None
    rows: list[list[str]] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = _header(source, cells, number)
            continue
        if len(cells) != len(header):
            raise SpecError(
                source,
                f"line {number}",
                line[:60],
                f"expected {len(header)} comma-separated values, got {len(cells)}",
            )
        rows.append(cells)
        lines.append(number)
    if header is None:
        raise SpecError(source, "<file>", "", "no header row: expected the column names on the first line")
    if not rows:
        raise SpecError(source, "<file>", 0, "no data rows after the header")
    return header, np.array(rows, dtype=str), lines


def _numbers(source: str, column: str, cells: NDArray[np.str_], lines: list[int]) -> FloatArray:
    """A column's cells as finite floats."""
    try:
        values = cells.astype(np.float64)
    except ValueError:
        for k, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                raise _cell_error(source, lines[k], column, str(cell), "expected a number") from None
        raise
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        raise _cell_error(source, lines[k], column, str(cells[k]), "expected a finite number (no NaN or inf)")
    return values


def _check_range(
    source: str,
    column: str,
    values: FloatArray,
    lines: list[int],
    low: float,
    high: float,
    unit: str,
    scale: float,
) -> None:
    bad = np.flatnonzero((values < low) | (values > high))
    if bad.size:
        k = int(bad[0])
        raise _cell_error(
            source,
            lines[k],
            column,
            float(values[k] / scale),
            f"expected {low / scale:g} ... {high / scale:g} [{unit}] (the sensor's full scale, sidecar)",
        )


def _check_time(source: str, t: FloatArray, lines: list[int], rate_Hz: float | None) -> float:
    """Check the time column; returns the logger's rate [Hz]."""
    if t.size < 2:
        raise _cell_error(source, lines[0], TIME_COLUMN, float(t[0]), "expected at least 2 rows")
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        k = int(back[0]) + 1
        raise _cell_error(
            source,
            lines[k],
            TIME_COLUMN,
            float(t[k]),
            f"expected increasing time (the row before has {t[k - 1]:g} s)",
        )
    step = 1.0 / rate_Hz if rate_Hz is not None else float(np.median(dt))
    where = "1 / sampling_rate_Hz of the sidecar" if rate_Hz is not None else "the median step"
    gap = np.flatnonzero(dt >= 1.5 * step)
    off = np.flatnonzero(np.abs(dt / step - 1) > TIME_TOLERANCE)
    if gap.size and (not off.size or gap[0] <= off[0]):
        k = int(gap[0]) + 1
        raise _cell_error(
            source,
            lines[k],
            TIME_COLUMN,
            float(t[k]),
            f"a gap of {dt[k - 1]:.6g} s after {t[k - 1]:.6g} s: expected steps of {step:.6g} s ({where})",
        )
    if off.size:
        k = int(off[0]) + 1
        raise _cell_error(
            source,
            lines[k],
            TIME_COLUMN,
            float(t[k]),
            f"irregular time: a step of {dt[k - 1]:.6g} s, expected {step:.6g} s "
            f"+- {100 * TIME_TOLERANCE:g} % ({where})",
        )
    return 1.0 / step


def _plates(
    source: str, cells: NDArray[np.str_], lines: list[int], names: tuple[str, ...] | None
) -> NDArray[np.int64]:
    """The plate column as class indices."""
    if names is not None:
        index = {n: k for k, n in enumerate(names)}
        out = np.empty(cells.size, dtype=np.int64)
        for k, cell in enumerate(cells):
            if cell not in index:
                raise _cell_error(
                    source,
                    lines[k],
                    PLATE_COLUMN,
                    str(cell),
                    f"expected one of the sidecar's plates: {', '.join(names)}",
                )
            out[k] = index[cell]
        return out
    for k, cell in enumerate(cells):
        if not cell.isdigit():
            raise _cell_error(
                source,
                lines[k],
                PLATE_COLUMN,
                str(cell),
                "expected a class index 0, 1, ... (or list the labels as plates in log.toml)",
            )
    return cells.astype(np.int64)


def _read_file(path: Path, meta: LogMeta) -> tuple[list[Run], tuple[str, ...], float]:
    source = str(path)
    header, cells, lines = _read_csv(path)
    col = {name: cells[:, k] for k, name in enumerate(header)}
    t = _numbers(source, TIME_COLUMN, col[TIME_COLUMN], lines)
    rate = _check_time(source, t, lines, meta.sampling_rate_Hz)
    names: list[str] = []
    values: list[FloatArray] = []
    columns = _columns()
    for kind in CHANNEL_KINDS:
        low, high = kind.to_data(meta.full_scale[kind.name])
        for c in kind.channels:
            for unit in kind.log_units:
                name = log_column(c, unit)
                if name in col:
                    v = _numbers(source, name, col[name], lines) * columns[name]
                    _check_range(source, name, v, lines, low, high, unit, columns[name])
                    names.append(c)
                    values.append(v)
    motor_name = next(m for m in MOTOR_COLUMNS if m in col)
    motor = _numbers(source, motor_name, col[motor_name], lines) * columns[motor_name]
    plate = _plates(source, col[PLATE_COLUMN], lines, meta.plates)
    data = np.stack(values, axis=1)
    runs = []
    edges = [0, *(np.flatnonzero(np.diff(plate)) + 1).tolist(), len(plate)]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        runs.append(Run(source, lines[a], int(plate[a]), t[a:b], data[a:b], motor[a:b]))
    return runs, tuple(names), rate


def _files(paths: Sequence[str | Path]) -> list[tuple[Path, Path | None]]:
    """The CSV files of ``paths`` (files, or folders of ``*.csv``) with their sidecar (or None)."""
    out: list[tuple[Path, Path | None]] = []
    for given in paths:
        path = Path(given)
        if path.is_dir():
            found = sorted([*path.glob("*.csv"), *path.glob("*.csv.gz")])
            if not found:
                raise SpecError(str(path), "<folder>", str(path), "holds no *.csv (or *.csv.gz) log")
            sidecar = path / SIDECAR
            out += [(f, sidecar if sidecar.is_file() else None) for f in found]
        else:
            sidecar = path.parent / SIDECAR
            out.append((path, sidecar if sidecar.is_file() else None))
    if not out:
        raise SpecError("logs", "LOGS", [], "expected at least one CSV file or folder")
    return out


def read_logs(paths: Sequence[str | Path]) -> RobotLog:
    """Read and validate robot logs: CSV files, or folders of them, with their sidecar.

    Every file must have the same columns and rate, and every folder the same sidecar
    (``log.toml`` beside the files; read once per folder).

    Raises:
      SpecError: one line naming the file, the line and column (or the sidecar's field), the value
        and what is allowed: missing or unknown columns, a cell that is not a finite number, a
        value out of the sensor's full scale, time that goes back, is irregular or has a gap, an
        unknown plate label, a bad sidecar field.
    """
    files = _files(paths)
    sidecars = {s for _, s in files}
    if len(sidecars) > 1:
        found = sorted(str(s) for s in sidecars if s is not None)
        raise SpecError(str(files[0][0]), "sidecar", found, "expected the logs of one folder (one log.toml)")
    sidecar = next(iter(sidecars))
    meta = read_sidecar(sidecar) if sidecar is not None else LogMeta(source=str(files[0][0].parent))
    runs: list[Run] = []
    channels: tuple[str, ...] | None = None
    rate: float | None = None
    for path, _ in files:
        file_runs, names, file_rate = _read_file(path, meta)
        if channels is None:
            channels, rate = names, file_rate
        elif names != channels:
            raise SpecError(
                str(path),
                "header",
                list(names),
                f"expected the channels of {files[0][0]}: {', '.join(channels)}",
            )
        elif rate is not None and abs(file_rate / rate - 1) > TIME_TOLERANCE:
            raise SpecError(
                str(path),
                TIME_COLUMN,
                f"{file_rate:.6g} Hz",
                f"expected the rate of {files[0][0]} ({rate:.6g} Hz)",
            )
        runs += file_runs
    assert channels is not None and rate is not None
    n_class = max(r.plate for r in runs) + 1
    plates = meta.plates if meta.plates is not None else tuple(str(k) for k in range(n_class))
    missing = sorted(set(range(len(plates))) - {r.plate for r in runs})
    if missing:
        raise SpecError(
            meta.source,
            "plates",
            plates[missing[0]],
            "no run of this plate in the logs: expected a run of every plate",
        )
    return RobotLog(tuple(runs), meta, channels, rate, plates, tuple(str(p) for p, _ in files))


# --------------------------------------------------------------------------- periods


class MotorFit:
    """Least-squares fit of the cosine input to a run's motor signal, ``theta(t) ~ a cos(w t)
    + b sin(w t) + c`` at the given period: ``amplitude_rad``, ``offset_rad`` and
    ``phase_start_s``, the time in [0, T) where the cosine's phase is 0 (a period starts)."""

    def __init__(self, time_s: FloatArray, motor_rad: FloatArray, period_s: float) -> None:
        w = 2 * math.pi / period_s
        basis = np.stack([np.cos(w * time_s), np.sin(w * time_s), np.ones_like(time_s)], axis=1)
        (a, b, c), *_ = np.linalg.lstsq(basis, motor_rad, rcond=None)
        self.amplitude_rad = float(math.hypot(a, b))
        self.offset_rad = float(c)
        self.phase_start_s = float((math.atan2(b, a) / w) % period_s)
        self.residual_rad = float(np.sqrt(np.mean((basis @ np.array([a, b, c]) - motor_rad) ** 2)))


def motor_fit(run: Run, period_s: float) -> MotorFit:
    """The fit of the cosine input to ``run``'s motor signal (:class:`MotorFit`)."""
    return MotorFit(run.time_s, run.motor_rad, period_s)


def motor_period_s(run: Run, rate_Hz: float) -> float:
    """The motor signal's period [s]: the strongest frequency of its spectrum (zero-padded
    8 times), refined by a parabola through the peak's bins."""
    x = run.motor_rad - run.motor_rad.mean()
    n = 8 * x.size
    spectrum = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    k = int(np.argmax(spectrum[1:])) + 1
    if 1 <= k < spectrum.size - 1:
        y0, y1, y2 = np.log(spectrum[k - 1 : k + 2] + 1e-300)
        k_peak = k + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    else:
        k_peak = float(k)
    return float(n / (k_peak * rate_Hz))


@dataclass(frozen=True)
class LoggedRecording:
    """A robot log as a :class:`~codesign.sim.simulate.Recording` and how it was cut.

    ``recording.data`` is (n_plate, n_run, n_period, T f_a, n_channel) at the analysis rate f_a;
    ``runs`` the runs used, [plate][run]; ``period_starts_s`` the start time [s] of every
    period used, (n_plate, n_run, n_period), in the log's clock; ``dropped`` what was left out
    to make the block rectangular (runs beyond the fewest of any plate, periods beyond the
    fewest of any run), as sentences; ``run_phases_s`` the period start in [0, T) of every run
    of ``log.runs`` [s]."""

    recording: Recording
    log: RobotLog
    runs: tuple[tuple[Run, ...], ...]
    period_s: float
    period_source: str
    period_starts_s: FloatArray
    washout_periods: int
    dropped: tuple[str, ...]
    run_phases_s: tuple[float, ...] = ()


def _design(log: RobotLog, design: Morphology | None) -> Morphology:
    if design is not None:
        return design
    if log.meta.design is not None:
        return load_morphology(log.meta.design)
    return default_morphology()


def log_design(
    design: Morphology,
    log: RobotLog,
    rate_Hz: float,
    period_s: float,
    n_runs: int,
    n_periods: int,
    washout: int,
) -> Morphology:
    """``design`` with the log's plates (its class set, or its first plates), channels, input
    period T [s], the analysis rate [Hz] and the counts: ``n_runs`` initial states, ``n_periods``
    kept after ``washout``."""
    n_class = len(log.plates)
    changes: dict[str, Any] = {
        "sensors.sampling_rate_Hz": rate_Hz,
        "sensors.channels": [k.name for k in CHANNEL_KINDS if k.channels[0] in log.channels],
        "input.period_s": period_s,
        "acquisition.n_initial_states": n_runs,
        "acquisition.n_periods": washout + n_periods,
        "acquisition.n_washout": washout,
    }
    if design.environment.n_classes != n_class:
        named = [name for name, values in CLASS_SETS.items() if len(values) == n_class]
        if named:
            changes["environment.class_set"] = named[0]
        elif n_class <= design.environment.n_classes:
            changes["environment.class_set"] = "custom"
            env = design.environment
            changes[f"environment.{env.class_damping_key}"] = list(env.class_damping[:n_class])
        else:
            raise SpecError(
                log.meta.source,
                "plates",
                list(log.plates),
                f"expected at most the design's {design.environment.n_classes} plate classes",
            )
    return with_changes(design, changes)


def to_recording(
    log: RobotLog,
    rate_Hz: float,
    design: Morphology | None = None,
    *,
    washout_periods: int | None = None,
) -> LoggedRecording:
    """Cut every run of ``log`` into periods of the cosine input and resample them to ``rate_Hz``.

    The period T is the sidecar's ``period_s``, else the design's (given, else the sidecar's
    ``design``, else the default design) when the motor signal agrees within 1 %, else the motor
    signal's own (rounded to whole samples at ``rate_Hz``). A period starts where the cosine of
    eq. ``input`` has phase 0: at the sidecar's ``period_start_s`` (+ k T), else at the phase of a
    least-squares fit of the cosine to the run's motor signal (:class:`MotorFit`; the jitter of
    single periods averages out). The first ``washout_periods`` (default: the sidecar's) whole
    periods of every run are dropped. At the logger's own rate, periods start at the nearest
    sample and are copied as logged; at another rate each channel is linearly interpolated at
    the analysis times ``start + k / rate_Hz``.

    Every plate keeps as many runs as the plate with the fewest, every run as many periods as
    the run with the fewest (the rest is listed in ``dropped``).

    Raises:
      SpecError: a run with too few whole periods, a motor signal whose period disagrees with
        the given one, a period that is not a whole number of samples at ``rate_Hz``.
    """
    base = _design(log, design)
    washout = log.meta.washout_periods if washout_periods is None else washout_periods
    period, source, n_sample = _input_period(log, base, rate_Hz)
    cut: list[tuple[Run, FloatArray, FloatArray]] = []  # run, its periods (P, S, C), their starts
    phases = []
    for run in log.runs:
        if log.meta.period_start_s is not None:
            phase = log.meta.period_start_s % period
        else:
            phase = motor_fit(run, period).phase_start_s
        phases.append(phase)
        cut.append((run, *_cut_periods(log, run, rate_Hz, period, n_sample, source, phase, washout)))
    n_class = len(log.plates)
    by_plate = [[c for c in cut if c[0].plate == k] for k in range(n_class)]
    n_runs = min(len(b) for b in by_plate)
    n_periods = min(c[1].shape[0] for c in cut)
    dropped = _dropped(log, cut, by_plate, n_runs, n_periods)
    data = np.stack([np.stack([c[1][:n_periods] for c in b[:n_runs]]) for b in by_plate])
    starts_s = np.stack([np.stack([c[2][:n_periods] for c in b[:n_runs]]) for b in by_plate])
    morph = log_design(base, log, rate_Hz, period, n_runs, n_periods, washout)
    rec = Recording(
        morphology=morph,
        data=data,
        time_s=np.arange(n_sample) / rate_Hz,
        channels=log.channels,
        initial_qpos_rad=np.full((n_runs, len(JOINT_NAMES)), np.nan),  # a robot's initial state is not logged
        diagnostics={},
        seconds=0.0,
        washout_periods=washout,
    )
    runs = tuple(tuple(c[0] for c in b[:n_runs]) for b in by_plate)
    return LoggedRecording(rec, log, runs, period, source, starts_s, washout, tuple(dropped), tuple(phases))


def _input_period(log: RobotLog, base: Morphology, rate_Hz: float) -> tuple[float, str, int]:
    """The input's period T [s] (:func:`to_recording`), where it came from, and the samples per
    period at ``rate_Hz``; a SpecError where the motor signal disagrees with it by more than
    :data:`PERIOD_TOLERANCE` or it is not a whole number of samples."""
    longest = max(log.runs, key=lambda r: r.time_s.size)
    measured = motor_period_s(longest, log.sampling_rate_Hz)
    if log.meta.period_s is not None:
        period, source = log.meta.period_s, f"{log.meta.source}: period_s"
    elif abs(measured / base.input.period_s - 1) <= PERIOD_TOLERANCE:
        period, source = base.input.period_s, f"the design {base.name!r}: input.period_s"
    else:
        period = round(measured * rate_Hz) / rate_Hz
        source = f"the motor signal of {longest.source} (rounded to whole samples at {rate_Hz:g} Hz)"
    if abs(measured / period - 1) > PERIOD_TOLERANCE:
        raise SpecError(
            longest.source,
            "motor",
            f"period {measured:.6g} s",
            f"expected the input's period {period:g} s ({source}) +- {100 * PERIOD_TOLERANCE:g} %",
        )
    n_sample = period * rate_Hz
    if abs(n_sample - round(n_sample)) > 1e-6:
        raise SpecError(
            "--rate", "rate_Hz", rate_Hz, f"expected a whole number of samples per period of {period:g} s"
        )
    return period, source, int(round(n_sample))


def _cut_periods(
    log: RobotLog,
    run: Run,
    rate_Hz: float,
    period: float,
    n_sample: int,
    source: str,
    phase: float,
    washout: int,
) -> tuple[FloatArray, FloatArray]:
    """The whole periods of ``run`` after the first ``washout``, ``n_sample`` samples at ``rate_Hz``
    each, (P, S, C), and their start times [s] (P,); a period starts at ``phase`` + k ``period``
    [s] (``source``: where the period came from, for the error of a run with too few periods)."""
    same_rate = abs(log.sampling_rate_Hz / rate_Hz - 1) < 1e-9
    dt = 1.0 / log.sampling_rate_Hz
    t0 = run.time_s[0]
    # The first start at or after the run's first sample (half a sample early is on time).
    k0 = math.ceil((t0 - phase) / period - 0.5 * dt / period)
    first = phase + k0 * period
    # A period's last sample is one step before the next start (half a step short is whole).
    n_whole = int(math.floor((run.time_s[-1] - first + 1.5 * dt) / period + 1e-9))
    if same_rate:
        n_whole = min(n_whole, (run.time_s.size - int(round((first - t0) * rate_Hz))) // n_sample)
    if n_whole <= washout:
        raise SpecError(
            run.source,
            f"line {run.first_line}, plate {log.plates[run.plate]}",
            f"{max(n_whole, 0)} whole periods",
            f"expected more than the {washout} washout periods (period {period:g} s from {source})",
        )
    starts = first + period * np.arange(washout, n_whole)
    if same_rate:
        i0 = int(round((first - t0) * rate_Hz)) + washout * n_sample
        block = run.channels[i0 : i0 + (n_whole - washout) * n_sample]
        periods = block.reshape(n_whole - washout, n_sample, -1)
        starts = run.time_s[i0 + n_sample * np.arange(n_whole - washout)]
    else:
        times = starts[:, None] + np.arange(n_sample)[None, :] / rate_Hz
        times = np.minimum(times, run.time_s[-1])  # the last sample may be half a step short
        periods = np.stack(
            [np.interp(times, run.time_s, run.channels[:, c]) for c in range(run.channels.shape[1])],
            axis=-1,
        )
    return periods, starts


def _dropped(
    log: RobotLog,
    cut: list[tuple[Run, FloatArray, FloatArray]],
    by_plate: list[list[tuple[Run, FloatArray, FloatArray]]],
    n_runs: int,
    n_periods: int,
) -> list[str]:
    """What :func:`to_recording` leaves out: the runs of a plate beyond the ``n_runs`` of the
    plate with the fewest, and the periods of a run beyond the ``n_periods`` of the shortest."""
    dropped = []
    for k, b in enumerate(by_plate):
        for run, _, _ in b[n_runs:]:
            dropped.append(
                f"{run.source} (line {run.first_line}): plate {log.plates[k]} has more runs than the "
                f"fewest of any plate ({n_runs})"
            )
    for run, periods, _ in cut:
        if periods.shape[0] > n_periods:
            dropped.append(
                f"{run.source} (line {run.first_line}): its last {periods.shape[0] - n_periods} periods "
                f"(the shortest run has {n_periods})"
            )
    return dropped
