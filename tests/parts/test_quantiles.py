"""Exact percentiles of a stream (codesign.parts.quantiles): numpy's own numbers, bit for bit."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from codesign.parts.quantiles import streamed_percentiles

Q = (50.0, 5.0, 95.0, 0.0, 100.0, 33.3, 99.99)


def _chunks(x: np.ndarray, rows: int):
    def chunks() -> Iterator[np.ndarray]:
        for start in range(0, len(x), rows):
            yield x[start : start + rows]

    return chunks


def _samples(kind: str, rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    if kind == "uniform":
        return rng.random((n, width))
    if kind == "normal":  # negative values, and scales far from 1
        return rng.normal(size=(n, width)) * 10.0 ** rng.integers(-8, 8, size=width)
    if kind == "ties":  # a few values many times over
        return rng.integers(0, 3, size=(n, width)).astype(float)
    x = np.exp(rng.uniform(-3, 3, (n, width)))  # log-uniform, one column all zero
    x[:, 0] = 0.0
    return x


@pytest.mark.parametrize("kind", ["uniform", "normal", "ties", "zeros"])
@pytest.mark.parametrize("n", [1, 2, 17, 1000, 2500])
def test_the_streamed_percentiles_are_numpys_bit_for_bit(kind: str, n: int) -> None:
    rng = np.random.default_rng(n)
    x = _samples(kind, rng, n, 3)
    expected = np.percentile(x, Q, axis=0)
    # Small buckets and gathers force many counting passes; a large gather keeps every value.
    for rows, bits, gather in ((7, 3, 8), (64, 4, 100), (1000, 12, 1 << 14)):
        got = streamed_percentiles(_chunks(x, rows), n, Q, bits=bits, gather=gather)
        np.testing.assert_array_equal(got.view(np.uint64), expected.view(np.uint64))


def test_a_stream_that_is_not_what_it_says_is_refused() -> None:
    x = np.ones((10, 2))
    with pytest.raises(ValueError, match="came to 10 rows, expected 11"):
        streamed_percentiles(_chunks(x, 4), 11, Q)
    x[3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        streamed_percentiles(_chunks(x, 4), 10, Q)
    with pytest.raises(ValueError, match="no samples"):
        streamed_percentiles(_chunks(x[:0], 4), 0, Q)
