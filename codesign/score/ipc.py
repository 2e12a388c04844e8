"""Information processing capacity (IPC) of a reservoir: pure functions from arrays to numbers.

Dambre, Verstraeten, Schrauwen and Massar, "Information processing capacity of dynamical
systems", Sci. Rep. 2, 514 (2012). The capacity of a target y from states X is what a linear
readout with a bias recovers of it:

    C[y] = 1 - min_w <(y - w.[X, 1])^2> / <(y - <y>)^2>                      (Dambre et al.'s capacity)

which, for the least-squares w, equals the squared norm of the projection of the centred y onto
the column space of the centred X over the squared norm of the centred y. The targets are the
products of orthonormal polynomials of the input's distribution (Legendre for u uniform on
[-1, 1]) at distinct delays, ``y(t) = prod_k P_{d_k}(u(t - k))``; the degree is ``sum d_k``, and
degree 1 is the linear memory function (its sum the memory capacity). Each capacity is
estimated on finite data, so a target independent of the states still gets about rank / T;
as ``ipc-module`` (K. Inoue, 1.0.1) does, a capacity counts only if it exceeds the largest
capacity of surrogate targets built alike from a randomly permuted input (the same exponents
at delays 1 ... k), and is set to 0 otherwise. The total is at most the rank of the centred
states (Dambre et al.'s bound: for a system with fading memory, equal to it).

Shapes: ``u`` (n_time,) the inputs, one per sample, i.i.d. on [-1, 1]; ``states``
(n_time, n_feature), row t the state after input u(t) (standardised or not: capacities do not
depend on the scale of a feature). No I/O, no global state; the surrogates take a seed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["CapacityProfile", "IPC_DEFAULT_SURROGATES", "capacity_profiles", "profile_bytes"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Surrogates per exponent pattern (ipc-module's default ``surrogate_num``).
IPC_DEFAULT_SURROGATES = 1000
_TARGET_BLOCK = 2048  # targets projected at once (bounds memory at n_time x this)


def legendre(u: FloatArray, max_degree: int) -> FloatArray:
    """Legendre polynomials orthonormal for u uniform on [-1, 1]: ``sqrt(2n + 1) P_n(u)``.

    ``u`` (n_time,) in [-1, 1]. Returns (max_degree + 1, n_time), row n of degree n, so that
    the mean of P_m(u) P_n(u) over a uniform u is 1 for m = n and 0 otherwise. Bonnet's
    recurrence (n + 1) P_{n+1} = (2n + 1) u P_n - n P_{n-1}."""
    u = np.asarray(u, dtype=float)
    p = np.empty((max_degree + 1, u.size))
    p[0] = 1.0
    if max_degree >= 1:
        p[1] = u
    for n in range(1, max_degree):
        p[n + 1] = ((2 * n + 1) * u * p[n] - n * p[n - 1]) / (n + 1)
    scale = np.sqrt(2 * np.arange(max_degree + 1) + 1.0)
    out: FloatArray = p * scale[:, None]
    return out


def exponent_patterns(degree: int) -> list[tuple[int, ...]]:
    """The partitions of ``degree`` into exponents, largest first: 3 -> (3,), (2, 1), (1, 1, 1)."""

    def parts(s: int, most: int) -> Iterator[tuple[int, ...]]:
        if s == 0:
            yield ()
            return
        for d in range(min(s, most), 0, -1):
            for rest in parts(s - d, d):
                yield (d, *rest)

    return list(parts(degree, degree))


def basis_terms(degree: int, max_delay: int) -> list[tuple[tuple[int, int], ...]]:
    """Every product basis function of ``degree`` over delays 0 ... ``max_delay``.

    A term is a tuple of (delay, exponent) pairs with distinct delays, increasing, exponents
    >= 1 summing to ``degree``: ``((0, 2), (3, 1))`` is P_2(u(t)) P_1(u(t - 3)). Degree d over
    D + 1 delays gives sum over the patterns of d of the ways to place them."""
    out: list[tuple[tuple[int, int], ...]] = []
    delays = range(max_delay + 1)
    for pattern in exponent_patterns(degree):
        k = len(pattern)
        for chosen in itertools.combinations(delays, k):
            # Every distinct assignment of the pattern's exponents to the chosen delays.
            for exps in sorted(set(itertools.permutations(pattern))):
                out.append(tuple(zip(chosen, exps, strict=True)))
    return out


def _lagged(poly: FloatArray, max_delay: int, start: int) -> FloatArray:
    """``poly`` (max_degree + 1, n_segment, n_time) at every delay: (max_degree + 1,
    max_delay + 1, n_segment, n_time - start), entry [e, k, s, t] = P_e(u_s(start + t - k))."""
    n_time = poly.shape[2]
    return np.stack([poly[:, :, start - k : n_time - k] for k in range(max_delay + 1)], axis=1)


def _term_targets(lagged: FloatArray, terms: list[tuple[tuple[int, int], ...]]) -> FloatArray:
    """The targets of ``terms`` as rows, (n_term, n_segment (n_time - start)), from
    :func:`_lagged`: one gather per factor over all terms with as many factors."""
    n_rows = lagged.shape[2] * lagged.shape[3]
    flat = lagged.reshape(lagged.shape[0], lagged.shape[1], n_rows)
    out = np.empty((len(terms), n_rows))
    by_len: dict[int, list[int]] = {}
    for j, term in enumerate(terms):
        by_len.setdefault(len(term), []).append(j)
    for k, rows in by_len.items():
        pairs = np.array([terms[j] for j in rows], dtype=np.int64)  # (n, k, 2): delay, exponent
        y = flat[pairs[:, 0, 1], pairs[:, 0, 0]].copy()
        for f in range(1, k):
            y *= flat[pairs[:, f, 1], pairs[:, f, 0]]
        out[rows] = y
    return out


def product_targets(poly: FloatArray, terms: list[tuple[tuple[int, int], ...]], start: int) -> FloatArray:
    """The targets of ``terms`` at samples t = start ... n_time - 1 of every segment.

    ``poly`` (max_degree + 1, n_time) from :func:`legendre`, or (max_degree + 1, n_segment,
    n_time) for independent runs; every delay of a term must be at most ``start``. Returns
    (n_segment (n_time - start), n_term), segment by segment."""
    p3 = poly[:, None, :] if poly.ndim == 2 else poly
    max_delay = max((d for t in terms for d, _ in t), default=0)
    targets: FloatArray = _term_targets(_lagged(p3, max_delay, start), terms).T
    return targets


def _orthonormal_basis(states: FloatArray) -> tuple[FloatArray, int]:
    """An orthonormal basis (n_time, rank) of the column space of the centred states, and its
    rank (singular values above numpy's ``matrix_rank`` tolerance, S_max max(n, m) eps)."""
    x = np.asarray(states, dtype=float)
    x = x - x.mean(axis=0)
    if x.shape[1] == 0:
        return np.zeros((x.shape[0], 0)), 0
    u, s, _ = np.linalg.svd(x, full_matrices=False)
    tol = (s.max() if s.size else 0.0) * max(x.shape) * np.finfo(float).eps
    rank = int(np.sum(s > tol))
    return u[:, :rank], rank


def state_rank(states: FloatArray) -> int:
    """The numerical rank of the centred states (n_time, n_feature): the bound of the total
    capacity (Dambre et al.: the total of all capacities is at most the number of independent
    features)."""
    return _orthonormal_basis(states)[1]


def _project(bases: list[FloatArray], targets: FloatArray) -> list[FloatArray]:
    """Capacities of targets (n_target, n_time), one row each, on each orthonormal basis
    (n_time, rank) of ``bases``: |q^T y_c|^2 / |y_c|^2 with y_c the centred target (the bias of
    the readout). Returns one (n_target,) array in [0, 1] per basis."""
    y = targets - targets.mean(axis=1, keepdims=True)
    den = np.einsum("ij,ij->i", y, y)
    ok = den > 0
    out: list[FloatArray] = []
    for q in bases:
        qy = y @ q
        num = np.einsum("ij,ij->i", qy, qy)
        c = np.where(ok, num / np.where(ok, den, 1.0), 0.0)
        out.append(np.clip(c, 0.0, 1.0))
    return out


def capacities(states: FloatArray, targets: FloatArray) -> FloatArray:
    """C[y] for every target (Dambre et al.'s capacity): ``states`` (n_time, n_feature),
    ``targets`` (n_time, n_target). Returns (n_target,) in [0, 1], unthresholded. One SVD of
    the states serves all targets."""
    q, _ = _orthonormal_basis(states)
    return _project([q], np.asarray(targets, dtype=float).T)[0]


class CapacityProfile(NamedTuple):
    """The IPC of one set of states, thresholded.

    ``terms`` the basis functions (see :func:`basis_terms`), ``degree`` (n_term,) the degree of
    each and ``capacity`` (n_term,) its capacity (0 below its threshold), ``raw`` the same
    before thresholding, ``threshold`` (n_term,) the surrogate threshold of each term's
    exponent pattern; ``rank`` the rank of the centred states; ``n_time`` the samples used."""

    terms: list[tuple[tuple[int, int], ...]]
    degree: IntArray
    capacity: FloatArray
    raw: FloatArray
    threshold: FloatArray
    rank: int
    n_time: int

    @property
    def total(self) -> float:
        """The total capacity (sum over every term): at most ``rank``."""
        return float(self.capacity.sum())

    def by_degree(self, max_degree: int | None = None) -> FloatArray:
        """Total capacity of each degree 1 ... max_degree, (max_degree,); entry 0 is the linear
        memory capacity."""
        top = int(self.degree.max(initial=0)) if max_degree is None else max_degree
        sums = np.bincount(self.degree, weights=self.capacity, minlength=top + 1)
        out: FloatArray = np.asarray(sums[1 : top + 1], dtype=np.float64)
        return out

    def by_delay(self, max_degree: int | None = None) -> FloatArray:
        """Capacity by degree and largest delay of the term, (max_degree, max_delay + 1):
        entry [d - 1, k] sums the terms of degree d whose oldest input is u(t - k)."""
        top = int(self.degree.max(initial=0)) if max_degree is None else max_degree
        last = np.array([t[-1][0] for t in self.terms], dtype=np.int64)
        n_delay = int(last.max(initial=0)) + 1
        out = np.zeros((top, n_delay))
        np.add.at(out, (self.degree - 1, last), self.capacity)
        return out


def surrogate_permutations(n_time: int, n_surrogate: int, seed: int) -> IntArray:
    """``n_surrogate`` permutations of 0 ... n_time - 1, (n_surrogate, n_time): child
    generators spawned from ``seed``, each shuffling the time axis once, as ipc-module draws
    them (``surrogate_seed``), so that the same seed gives the same surrogates there."""
    out = np.empty((n_surrogate, n_time), dtype=np.int64)
    for i, child in enumerate(np.random.default_rng(seed).spawn(n_surrogate)):
        perm = np.arange(n_time)
        child.shuffle(perm)
        out[i] = perm
    return out


def _surrogate_thresholds(
    bases: list[FloatArray], poly: FloatArray, perms: IntArray, degree: int, start: int
) -> list[dict[tuple[int, ...], float]]:
    """The largest surrogate capacity of each exponent pattern of ``degree``, per basis.

    ``poly`` (max_degree + 1, n_segment, n_time) from :func:`legendre`, ``perms``
    (n_surrogate, n_segment n_time) permutations of all the samples; the surrogate of pattern
    (d_1 ... d_k) is prod_j P_{d_j}(u_perm(t - j)) (delays 1 ... k, as ipc-module builds it),
    independent of the states by construction. Surrogates go in blocks, so memory stays at a
    block's targets."""
    out: list[dict[tuple[int, ...], float]] = [{} for _ in bases]
    n_deg, n_seg, n_time = poly.shape
    flat = poly.reshape(n_deg, n_seg * n_time)
    block = max(1, _TARGET_BLOCK // 4)
    for pattern in exponent_patterns(degree):
        best = [0.0] * len(bases)
        for i in range(0, len(perms), block):
            p = perms[i : i + block]
            y = np.ones((len(p), n_seg, n_time - start))
            for j, e in enumerate(pattern, start=1):
                y *= flat[e][p].reshape(len(p), n_seg, n_time)[:, :, start - j : n_time - j]
            for g, c in enumerate(_project(bases, y.reshape(len(p), -1))):
                best[g] = max(best[g], float(c.max(initial=0.0)))
        for g in range(len(bases)):
            out[g][pattern] = best[g]
    return out


def capacity_profile(
    u: FloatArray,
    states: FloatArray,
    *,
    max_degree: int = 3,
    max_delay: int = 20,
    n_surrogate: int = IPC_DEFAULT_SURROGATES,
    threshold_scale: float = 1.0,
    seed: int = 0,
) -> CapacityProfile:
    """The thresholded capacities of every basis function up to ``max_degree`` over delays
    0 ... ``max_delay``.

    ``u`` (n_time,) i.i.d. uniform on [-1, 1] and ``states`` (n_time, n_feature), row t after
    u(t); or ``u`` (n_segment, n_time) and ``states`` (n_segment, n_time, n_feature) for
    independent runs of one system (one readout for all: each segment's targets come from its
    own inputs). Samples t < ``max(max_delay, max_degree)`` of a segment only serve as the past
    of its later targets. The threshold of a term is ``threshold_scale`` times the largest
    capacity over ``n_surrogate`` surrogates of its exponent pattern (ipc-module's
    ``max_scale`` and ``surrogate_num``); ``n_surrogate = 0`` thresholds nothing. ``seed``
    draws the permutations.

    Raises:
      ValueError: shapes that disagree, too few samples, degrees or delays < 1 / < 0."""
    kw = {"max_degree": max_degree, "max_delay": max_delay, "n_surrogate": n_surrogate}
    return capacity_profiles(u, [states], threshold_scale=threshold_scale, seed=seed, **kw)[0]


def capacity_profiles(
    u: FloatArray,
    groups: list[FloatArray],
    *,
    max_degree: int = 3,
    max_delay: int = 20,
    n_surrogate: int = IPC_DEFAULT_SURROGATES,
    threshold_scale: float = 1.0,
    seed: int = 0,
) -> list[CapacityProfile]:
    """:func:`capacity_profile` of several sets of states of the same run (channel groups),
    each (n_time, n_feature_g) or (n_segment, n_time, n_feature_g): the targets and the
    surrogates are built once and projected onto each group's states. Same seed, same
    surrogates as one group alone."""
    u = np.asarray(u, dtype=float)
    xs = [np.asarray(x, dtype=float) for x in groups]
    if u.ndim == 1:
        u = u[None]
        xs = [x[None] for x in xs]
    for x, given in zip(xs, groups, strict=True):
        if u.ndim != 2 or x.ndim != 3 or x.shape[:2] != u.shape:
            raise ValueError(
                f"states must be (n_time, n_feature) or (n_segment, n_time, n_feature) with "
                f"(n_segment, n_time) = {u.shape}, got {np.shape(given)}"
            )
    if max_degree < 1 or max_delay < 0 or n_surrogate < 0:
        raise ValueError("need max_degree >= 1, max_delay >= 0 and n_surrogate >= 0")
    start = max(max_delay, max_degree)
    n_seg, n_time = u.shape
    if n_time - start < 2:
        raise ValueError(f"need more than {start + 1} samples a segment, got {n_time}")
    fitted = [_orthonormal_basis(x[:, start:].reshape(-1, x.shape[2])) for x in xs]
    bases = [q for q, _ in fitted]
    poly = legendre(u.ravel(), max_degree).reshape(max_degree + 1, n_seg, n_time)
    lagged = _lagged(poly, max_delay, start)
    perms = surrogate_permutations(u.size, n_surrogate, seed) if n_surrogate else None
    terms: list[tuple[tuple[int, int], ...]] = []
    degrees: list[int] = []
    raws: list[list[FloatArray]] = [[] for _ in xs]
    thresholds: list[list[FloatArray]] = [[] for _ in xs]
    for d in range(1, max_degree + 1):
        t_d = basis_terms(d, max_delay)
        blocks = [
            _project(bases, _term_targets(lagged, t_d[i : i + _TARGET_BLOCK]))
            for i in range(0, len(t_d), _TARGET_BLOCK)
        ]
        limits = [{} for _ in xs] if perms is None else _surrogate_thresholds(bases, poly, perms, d, start)
        keys = [tuple(sorted((e for _, e in t), reverse=True)) for t in t_d]
        for g in range(len(xs)):
            raws[g].append(np.concatenate([b[g] for b in blocks]))
            thresholds[g].append(np.array([threshold_scale * limits[g].get(k, 0.0) for k in keys]))
        terms += t_d
        degrees += [d] * len(t_d)
    out: list[CapacityProfile] = []
    for g, (_, rank) in enumerate(fitted):
        raw_all = np.concatenate(raws[g])
        thr_all = np.concatenate(thresholds[g])
        out.append(
            CapacityProfile(
                terms=terms,
                degree=np.array(degrees, dtype=np.int64),
                capacity=np.where(raw_all > thr_all, raw_all, 0.0),
                raw=raw_all,
                threshold=thr_all,
                rank=rank,
                n_time=n_seg * (n_time - start),
            )
        )
    return out


def profile_bytes(n_time: int, n_feature: int, max_degree: int, max_delay: int, n_surrogate: int) -> int:
    """An upper estimate [bytes] of what :func:`capacity_profile` allocates at once for
    ``n_time`` samples in all: the states and their basis, a block of targets and its
    temporaries, the permutations, a block of surrogates (the polynomials of the permuted
    inputs of every degree) and the list of terms with their capacities."""
    block = min(_TARGET_BLOCK, max(_n_terms(d, max_delay) for d in range(1, max_degree + 1)))
    states = 8 * n_time * n_feature * 4
    targets = 8 * n_time * block * 3
    perms = 8 * n_time * n_surrogate
    surrogates = 8 * n_time * (_TARGET_BLOCK // 4) * (max_degree + 3)
    # The terms (a tuple of pairs each, about 300 bytes) and three values a term.
    terms = sum(_n_terms(d, max_delay) for d in range(1, max_degree + 1)) * (300 + 3 * 8)
    lagged = 8 * n_time * (max_degree + 1) * (max_delay + 2)  # the inputs' polynomials at every delay
    return states + targets + perms + surrogates + terms + lagged


def _n_terms(degree: int, max_delay: int) -> int:
    """How many basis functions :func:`basis_terms` gives (for memory estimates)."""
    n = max_delay + 1
    total = 0
    for pattern in exponent_patterns(degree):
        counts = [pattern.count(e) for e in sorted(set(pattern))]
        ways, left = 1, n
        for c in counts:
            ways *= math.comb(left, c)
            left -= c
        total += ways
    return total
