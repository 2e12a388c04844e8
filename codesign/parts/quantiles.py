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

from collections.abc import Callable, Iterable, Sequence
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
    width, stats, found = 0, list[_Statistic](), dict[tuple[int, int], float]()
    # The range pass, then each counting pass shortens a range's key bits by ``bits`` (64 at
    # most), then the pass that keeps the values: the selection always ends.
    max_passes = 2 + -(-64 // bits) + 1
    for pass_number in range(max_passes):
        # Statistics that share a column and a key range share the pass's histogram or keys.
        groups: dict[tuple[int, int, int], list[_Statistic]] = {}
        for s in stats:
            groups.setdefault((s.column, s.lo, s.hi), []).append(s)
        shifts = {g: max(0, (g[2] - g[1]).bit_length() - bits) for g in groups}
        gathering = {g for g, members in groups.items() if members[0].count <= gather}
        counts = {g: np.zeros(1 << bits, dtype=np.int64) for g in groups if g not in gathering}
        kept: dict[tuple[int, int, int], list[np.ndarray]] = {g: [] for g in gathering}
        rows, lo_keys, hi_keys = 0, None, None
        for chunk in chunks():
            x = np.asarray(chunk, dtype=np.float64)
            if x.ndim != 2 or (width and x.shape[1] != width):
                raise ValueError(f"a chunk of shape {x.shape}: expected (rows, {width or 'columns'})")
            if not np.all(np.isfinite(x)):
                raise ValueError("a non-finite value among the samples")
            width, rows = x.shape[1], rows + len(x)
            if not len(x):
                continue
            keys = _keys(x)
            if pass_number == 0:  # each column's range, or every key where they are few
                if n <= gather:
                    kept.setdefault((-1, 0, 0), []).append(keys)
                lo_keys = keys.min(axis=0) if lo_keys is None else np.minimum(lo_keys, keys.min(axis=0))
                hi_keys = keys.max(axis=0) if hi_keys is None else np.maximum(hi_keys, keys.max(axis=0))
                continue
            for g in groups:
                column = keys[:, g[0]]
                inside = column[(column >= np.uint64(g[1])) & (column <= np.uint64(g[2]))]
                if g in gathering:
                    kept[g].append(inside)
                elif len(inside):
                    bucket = ((inside - np.uint64(g[1])) >> np.uint64(shifts[g])).astype(np.int64)
                    counts[g] += np.bincount(bucket, minlength=1 << bits)
        if rows != n:
            raise ValueError(f"the samples came to {rows} rows, expected {n}")
        if pass_number == 0:
            assert lo_keys is not None and hi_keys is not None
            if n <= gather:  # every key is here: sort them, no more passes
                every = np.sort(np.concatenate(kept[(-1, 0, 0)]), axis=0)
                found = {(c, r): _value(int(every[r, c])) for c in range(width) for r in ranks}
                break
            stats = [
                _Statistic(c, r, int(lo_keys[c]), int(hi_keys[c]), n) for c in range(width) for r in ranks
            ]
        else:
            for g, members in groups.items():
                if g in gathering:
                    inside = np.sort(np.concatenate(kept[g]))
                    for s in members:
                        found[(s.column, s.rank)] = _value(int(inside[s.rank - s.below]))
                    continue
                cum = np.cumsum(counts[g])
                for s in members:
                    j = int(np.searchsorted(cum, s.rank - s.below, side="right"))
                    s.below += int(cum[j - 1]) if j else 0
                    s.lo = g[1] + (j << shifts[g])
                    s.hi = min(g[2], s.lo + (1 << shifts[g]) - 1)
                    s.count = int(counts[g][j])
            stats = [s for s in stats if (s.column, s.rank) not in found]
        for s in stats:  # a range of one key is its value
            if s.lo == s.hi:
                found[(s.column, s.rank)] = _value(s.lo)
        stats = [s for s in stats if (s.column, s.rank) not in found]
        if not stats:
            break
    else:
        raise RuntimeError(f"the percentiles were not selected in {max_passes} passes")
    a = np.array([[found[(c, int(r))] for c in range(width)] for r in lower])
    b = np.array([[found[(c, int(r))] for c in range(width)] for r in upper])
    return _lerp(a, b, gamma[:, None])
