"""Exact percentiles of a sample too long to hold: radix selection over passes of a stream.

:func:`streamed_percentiles` gives what ``np.percentile(x, q, axis=0)`` (the default, linear
method) gives for the rows of ``x``, bit for bit, where ``x`` arrives as chunks that can be
drawn again (a seeded Monte Carlo). Besides one chunk, a pass holds per order statistic a
histogram of ``2**bits`` counts or at most ``gather`` values, whatever the number of rows.

Each order statistic is found by radix selection on the values' order-preserving unsigned keys
(the IEEE 754 bits, the sign bit set for a positive value and every bit flipped for a negative
one): a first pass takes each column's smallest and largest key; each later pass counts the keys
inside the statistic's key range in ``2**bits`` buckets and keeps the bucket that holds its
rank, until the range holds at most ``gather`` values (the next pass keeps and sorts them) or a
single key. Smooth data need about ``2 + log(n / gather) / log(2**bits)`` passes: 3 for 10^6
rows, 4 for 10^9.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["streamed_percentiles", "percentile_working_bytes"]

_SIGN = np.uint64(1 << 63)


def percentile_working_bytes(
    n_columns: int, n_percentiles: int, *, bits: int = 12, gather: int = 1 << 14
) -> int:
    """An upper estimate [bytes] of what :func:`streamed_percentiles` holds besides one chunk:
    per order statistic (two per percentile and column) a histogram or the gathered keys (and
    their sorted copy)."""
    per_statistic = max((1 << bits) * 8, gather * 8 * 2)
    return 2 * n_columns * n_percentiles * per_statistic


def _keys(x: np.ndarray) -> np.ndarray:
    """Unsigned keys (same shape) whose order is the order of the finite values ``x``."""
    raw = np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)
    keys: np.ndarray = np.where((raw & _SIGN) != 0, ~raw, raw | _SIGN)
    return keys


def _value(key: int) -> float:
    """The float of one key (:func:`_keys` inverted)."""
    raw = key & ~(1 << 63) if key >> 63 else ~key & ((1 << 64) - 1)
    return float(np.array([raw], dtype=np.uint64).view(np.float64)[0])


def _neighbours(n: int, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ranks below and above each percentile's virtual index and its weight (len(q),),
    computed as ``np.percentile``'s linear method does (index (n - 1) q / 100, clipped to the
    rows; numpy's -1 for "the last row" made n - 1)."""
    virtual = (n - 1) * np.true_divide(np.asarray(q, dtype=np.float64), 100)
    previous = np.floor(virtual)
    following = previous + 1
    above, below = virtual >= n - 1, virtual < 0
    previous[above], following[above] = -1, -1
    previous[below], following[below] = 0, 0
    gamma = virtual - previous
    lower = np.where(previous < 0, n - 1, previous).astype(np.int64)
    upper = np.where(following < 0, n - 1, following).astype(np.int64)
    return lower, upper, gamma


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``np.percentile``'s interpolation between neighbours ``a`` and ``b``: the same operations
    in the same order (from ``b`` where the weight is >= 0.5)."""
    diff = b - a
    out: np.ndarray = np.where(t >= 0.5, b - diff * (1 - t), a + diff * t)
    return out


@dataclass
class _Statistic:
    """The ``rank``-th smallest value (from 0) of ``column``: it lies in the key range
    [lo, hi], which holds ``count`` rows; ``below`` rows have smaller keys."""

    column: int
    rank: int
    lo: int
    hi: int
    count: int
    below: int = 0


# Statistics that share a column and a key range, (column, lo, hi), share a pass's histogram or
# kept keys.
_Group = tuple[int, int, int]


def _checked_chunks(
    chunks: Callable[[], Iterable[np.ndarray]], n: int, width: int = 0
) -> Iterator[np.ndarray]:
    """One pass over the rows: the non-empty chunks as float64 (m, width) arrays (``width`` 0:
    that of the first chunk).

    Raises:
      ValueError: a chunk of another width, a non-finite value, or rows that do not add up to
        ``n`` (once the pass has ended).
    """
    rows = 0
    for chunk in chunks():
        x = np.asarray(chunk, dtype=np.float64)
        if x.ndim != 2 or (width and x.shape[1] != width):
            raise ValueError(f"a chunk of shape {x.shape}: expected (rows, {width or 'columns'})")
        if not np.all(np.isfinite(x)):
            raise ValueError("a non-finite value among the samples")
        width, rows = x.shape[1], rows + len(x)
        if len(x):
            yield x
    if rows != n:
        raise ValueError(f"the samples came to {rows} rows, expected {n}")


def _range_pass(
    chunks: Callable[[], Iterable[np.ndarray]], n: int, gather: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The first pass: each column's smallest and largest key (n_columns,) and, where the rows
    are few (``n <= gather``), every key sorted per column (n, n_columns), else None."""
    lo_keys, hi_keys, kept = None, None, list[np.ndarray]()
    for x in _checked_chunks(chunks, n):
        keys = _keys(x)
        if n <= gather:
            kept.append(keys)
        lo_keys = keys.min(axis=0) if lo_keys is None else np.minimum(lo_keys, keys.min(axis=0))
        hi_keys = keys.max(axis=0) if hi_keys is None else np.maximum(hi_keys, keys.max(axis=0))
    assert lo_keys is not None and hi_keys is not None  # n >= 1 rows came
    every = np.sort(np.concatenate(kept), axis=0) if n <= gather else None
    return lo_keys, hi_keys, every


def _read_pass(
    chunks: Callable[[], Iterable[np.ndarray]], n: int, width: int, groups: Iterable[_Group],
    shifts: dict[_Group, int], gathering: set[_Group], bits: int,
) -> tuple[dict[_Group, np.ndarray], dict[_Group, list[np.ndarray]]]:  # fmt: skip
    """One counting pass: per group, the histogram (2**bits,) of its keys in ``2**bits`` buckets
    of ``2**shifts[g]`` keys each, or, for the groups in ``gathering``, the keys themselves."""
    counts = {g: np.zeros(1 << bits, dtype=np.int64) for g in groups if g not in gathering}
    kept: dict[_Group, list[np.ndarray]] = {g: [] for g in gathering}
    for x in _checked_chunks(chunks, n, width):
        keys = _keys(x)
        for g in groups:
            column = keys[:, g[0]]
            inside = column[(column >= np.uint64(g[1])) & (column <= np.uint64(g[2]))]
            if g in gathering:
                kept[g].append(inside)
            elif len(inside):
                bucket = ((inside - np.uint64(g[1])) >> np.uint64(shifts[g])).astype(np.int64)
                counts[g] += np.bincount(bucket, minlength=1 << bits)
    return counts, kept


def _narrow(members: list[_Statistic], group: _Group, counts: np.ndarray, shift: int) -> None:
    """Each statistic's key range made the bucket of ``counts`` (its group's histogram, buckets
    of ``2**shift`` keys) that holds its rank; ``below`` grows by the rows of the buckets under it."""
    cum = np.cumsum(counts)
    for s in members:
        j = int(np.searchsorted(cum, s.rank - s.below, side="right"))
        s.below += int(cum[j - 1]) if j else 0
        s.lo = group[1] + (j << shift)
        s.hi = min(group[2], s.lo + (1 << shift) - 1)
        s.count = int(counts[j])


def _counting_pass(
    chunks: Callable[[], Iterable[np.ndarray]], n: int, width: int, stats: list[_Statistic],
    found: dict[tuple[int, int], float], *, bits: int, gather: int,
) -> None:  # fmt: skip
    """One pass of the radix selection: a statistic whose range holds at most ``gather`` rows is
    found among its kept keys (into ``found``, keyed by (column, rank)); each other one has its
    range narrowed, in place, to the bucket that holds its rank."""
    groups: dict[_Group, list[_Statistic]] = {}
    for s in stats:
        groups.setdefault((s.column, s.lo, s.hi), []).append(s)
    shifts = {g: max(0, (g[2] - g[1]).bit_length() - bits) for g in groups}
    gathering = {g for g, members in groups.items() if members[0].count <= gather}
    counts, kept = _read_pass(chunks, n, width, groups, shifts, gathering, bits)
    for g, members in groups.items():
        if g in gathering:
            inside = np.sort(np.concatenate(kept[g]))
            for s in members:
                found[(s.column, s.rank)] = _value(int(inside[s.rank - s.below]))
        else:
            _narrow(members, g, counts[g], shifts[g])


def _unfound(stats: list[_Statistic], found: dict[tuple[int, int], float]) -> list[_Statistic]:
    """The statistics not yet in ``found``, after recording those whose range is a single key
    (that key's value)."""
    for s in stats:
        if (s.column, s.rank) not in found and s.lo == s.hi:
            found[(s.column, s.rank)] = _value(s.lo)
    return [s for s in stats if (s.column, s.rank) not in found]


def _select(
    chunks: Callable[[], Iterable[np.ndarray]], n: int, width: int, stats: list[_Statistic], *,
    bits: int, gather: int,
) -> dict[tuple[int, int], float]:  # fmt: skip
    """The value of each statistic, keyed by (column, rank), by the counting passes that follow
    the range pass (which set the statistics' ranges); rows of ``width`` columns."""
    found: dict[tuple[int, int], float] = {}
    # The range pass, then each counting pass shortens a range's key bits by ``bits`` (64 at
    # most), then the pass that keeps the values: the selection always ends.
    max_passes = 2 + -(-64 // bits) + 1
    passes, stats = 1, _unfound(stats, found)
    while stats:
        if passes == max_passes:
            raise RuntimeError(f"the percentiles were not selected in {max_passes} passes")
        _counting_pass(chunks, n, width, stats, found, bits=bits, gather=gather)
        passes, stats = passes + 1, _unfound(stats, found)
    return found


def streamed_percentiles(
    chunks: Callable[[], Iterable[np.ndarray]],
    n: int,
    q: Sequence[float],
    *,
    bits: int = 12,
    gather: int = 1 << 14,
) -> np.ndarray:
    """``np.percentile(x, q, axis=0)`` (len(q), n_columns) of the rows ``x`` (n, n_columns) that
    ``chunks()`` yields as (m, n_columns) float arrays, every call the same rows in the same
    order (it is called once per pass).

    Raises:
      ValueError: no rows, chunks of different widths, a non-finite value, or rows that do not
        add up to ``n``.
    """
    if n < 1:
        raise ValueError("percentiles of no samples")
    lower, upper, gamma = _neighbours(n, q)
    ranks = sorted({int(r) for r in np.concatenate([lower, upper])})
    lo_keys, hi_keys, every = _range_pass(chunks, n, gather)
    width = len(lo_keys)
    if every is not None:  # every key is here: no more passes
        found = {(c, r): _value(int(every[r, c])) for c in range(width) for r in ranks}
    else:
        stats = [_Statistic(c, r, int(lo_keys[c]), int(hi_keys[c]), n) for c in range(width) for r in ranks]
        found = _select(chunks, n, width, stats, bits=bits, gather=gather)
    a = np.array([[found[(c, int(r))] for c in range(width)] for r in lower])
    b = np.array([[found[(c, int(r))] for c in range(width)] for r in upper])
    return _lerp(a, b, gamma[:, None])
