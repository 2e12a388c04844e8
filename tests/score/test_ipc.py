"""Information processing capacity (codesign.score.ipc) on systems with known answers."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from codesign.score import ipc


def _delay_line(n_time: int, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """u i.i.d. uniform on [-1, 1] and the state [u(t), u(t - 1), ..., u(t - k + 1)]."""
    u = np.random.default_rng(seed).uniform(-1, 1, n_time)
    return u, np.stack([np.roll(u, j) for j in range(k)], axis=1)


def _esn(n_time: int = 3000, n: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A small tanh echo state network (spectral radius 0.9, input scale 0.5): the data of the
    ipc-module oracle below."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, n_time)
    w = rng.normal(size=(n, n))
    w *= 0.9 / np.abs(np.linalg.eigvals(w)).max()
    w_in = rng.uniform(-1, 1, n)
    x = np.zeros((n_time, n))
    s = np.zeros(n)
    for t in range(n_time):
        s = np.tanh(w @ s + 0.5 * w_in * u[t])
        x[t] = s
    return u, x


def test_legendre_is_orthonormal_for_uniform_inputs() -> None:
    # Gauss-Legendre quadrature integrates degree <= 2 * 20 - 1 exactly: mean over U[-1, 1].
    nodes, weights = np.polynomial.legendre.leggauss(20)
    p = ipc.legendre(nodes, 5)
    gram = (p * weights) @ p.T / 2.0
    np.testing.assert_allclose(gram, np.eye(6), atol=1e-12)


def test_basis_terms_enumerate_every_product_once() -> None:
    assert ipc.exponent_patterns(3) == [(3,), (2, 1), (1, 1, 1)]
    terms = ipc.basis_terms(3, 9)
    assert len(terms) == len(set(terms)) == 10 + 10 * 9 + 120 == ipc._n_terms(3, 9)
    assert ((0, 2), (3, 1)) in ipc.basis_terms(3, 3) and ((0, 1), (3, 2)) in ipc.basis_terms(3, 3)
    assert all(sum(e for _, e in t) == 2 for t in ipc.basis_terms(2, 4))


def test_delay_line_has_memory_capacity_k_and_nothing_else() -> None:
    # (a) The state is the last K inputs exactly: C = 1 at delays 0 ... K - 1 (to round-off),
    # every other target is independent of the state and thresholded away (a chance survivor
    # adds about K / T = 0.001 each: the tolerance allows a few).
    k = 5
    u, x = _delay_line(5000, k, seed=1)
    prof = ipc.capacity_profile(u, x, max_degree=3, max_delay=12)
    np.testing.assert_allclose(prof.by_delay()[0, :k], 1.0, atol=1e-9)
    assert prof.rank == k
    assert prof.by_degree()[0] == pytest.approx(k, abs=0.01)
    assert prof.total == pytest.approx(k, abs=0.02)
    assert prof.by_degree()[1:].sum() < 0.02


def _linear_memory(a: np.ndarray, max_delay: int) -> np.ndarray:
    """Analytic memory function of x_i(t) = a_i x_i(t - 1) + u(t), u i.i.d. of variance s^2:
    cov(x_i, u(t - k)) = a_i^k s^2, cov(x_i, x_j) = s^2 / (1 - a_i a_j), so
    m(k) = r_k^T R^-1 r_k with r_k = a^k, R_ij = 1 / (1 - a_i a_j)."""
    r = a[None, :] ** np.arange(max_delay + 1)[:, None]
    cov = 1.0 / (1.0 - np.outer(a, a))
    m: np.ndarray = np.einsum("ki,ki->k", r, np.linalg.solve(cov, r.T).T)
    return m


def test_linear_filters_match_the_analytic_memory_function() -> None:
    # (b) Four exponential filters: per delay within 0.01 (measured: at most 0.008 over seeds
    # 2 ... 8 at T = 5e4), the memory capacity within 0.06 of the analytic sum over the same
    # delays (4 less the tail beyond delay 40, ~3e-7): the per-delay errors share the sample's
    # input covariance, so the total's spread does not average out (+-0.05 over those seeds).
    a = np.array([0.0, 0.3, 0.6, 0.8])
    n_time = 20000
    u = np.random.default_rng(2).uniform(-1, 1, n_time)
    x = np.zeros((n_time, a.size))
    for t in range(1, n_time):
        x[t] = a * x[t - 1] + u[t]
    x[0] = u[0]
    prof = ipc.capacity_profile(u, x, max_degree=2, max_delay=40, n_surrogate=200)
    exact = _linear_memory(a, 40)
    np.testing.assert_allclose(prof.by_delay(2)[0], exact, atol=0.01)
    assert prof.by_degree()[0] == pytest.approx(exact.sum(), abs=0.06)
    assert exact.sum() == pytest.approx(4.0, abs=1e-6)
    assert prof.by_degree()[1] < 0.01  # a linear system has no nonlinear capacity


#: ipc-module 1.0.1 (K. Inoue; Python 3.12, numpy 2.x) on :func:`_esn`'s data:
#: ``UnivariateProfiler(u[:, None], x, poly_name="Legendre", surrogate_num=1000,
#: surrogate_seed=0, offset=15)``, ``calc([1, 2, 3], [16] * 3)``; "raw" the sum of the base IPCs
#: of each degree (``results[...][1]``), "thresholded" ``total(method=d)`` (max_scale 1).
IPC_MODULE_ORACLE: dict[str, Any] = {
    "raw": (6.9246890497727955, 0.31447837464457357, 4.18400991543104),
    "thresholded": (6.9246890497727955, 0.0, 1.4023301053343145),
    "rank": 8,
}


def _check_against(reference: dict[str, Any], prof: ipc.CapacityProfile) -> None:
    # ipc-module divides by the uncentred <y^2> where we divide by the variance (the readout's
    # bias), a relative difference of about <y>^2 / <y^2> ~ 1 / T = 3e-4: tolerance 2e-3 relative.
    # The thresholded sums use the same surrogates (same permutations from the same seed);
    # a term within that relative difference of its threshold could flip: 0.01 absolute.
    raw = np.bincount(prof.degree, weights=prof.raw)[1:]
    np.testing.assert_allclose(raw, reference["raw"], rtol=2e-3)
    np.testing.assert_allclose(prof.by_degree(), reference["thresholded"], atol=0.01)
    assert prof.rank == reference["rank"]


def test_per_degree_capacities_agree_with_ipc_module_oracle() -> None:
    # (c) The stored numbers, so that the check runs where ipc-module cannot be installed
    # (it needs Python >= 3.12).
    u, x = _esn()
    _check_against(IPC_MODULE_ORACLE, ipc.capacity_profile(u, x, max_degree=3, max_delay=15, seed=0))


def test_per_degree_capacities_agree_with_ipc_module_live() -> None:
    pytest.importorskip("ipc_module")
    from ipc_module import config
    from ipc_module.profiler import UnivariateProfiler

    config.set_progress_bar(False)
    u, x = _esn()
    ref = UnivariateProfiler(
        u[:, None], x, poly_name="Legendre", surrogate_num=1000, surrogate_seed=0, offset=15
    )
    ref.calc([1, 2, 3], [16] * 3)
    reference = {
        "raw": [
            sum(float(np.sum(b)) for key, (_, b, _) in ref.results.items() if sum(key) == d)
            for d in (1, 2, 3)
        ],
        "thresholded": [float(np.sum(ref.total(method=d))) for d in (1, 2, 3)],
        "rank": int(np.sum(ref.rank)),
    }
    _check_against(reference, ipc.capacity_profile(u, x, max_degree=3, max_delay=15, seed=0))


def test_surrogate_threshold_removes_the_capacity_of_noise() -> None:
    # (d) States independent of the input: unthresholded, each of the 363 targets still gets
    # about rank / T = 0.0033 (1.2 in all); the threshold leaves less than 0.05.
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, 3000)
    x = rng.normal(size=(3000, 10))
    prof = ipc.capacity_profile(u, x, max_degree=3, max_delay=10)
    assert prof.raw.sum() > 0.8
    assert prof.total < 0.05
    assert prof.rank == 10


def test_same_seed_same_profile_and_bad_shapes() -> None:
    u, x = _delay_line(500, 3, seed=4)
    a = ipc.capacity_profile(u, x, max_degree=2, max_delay=5, n_surrogate=50, seed=7)
    b = ipc.capacity_profile(u, x, max_degree=2, max_delay=5, n_surrogate=50, seed=7)
    np.testing.assert_array_equal(a.threshold, b.threshold)
    message = (
        "states must be (n_time, n_feature) or (n_segment, n_time, n_feature) with "
        "(n_segment, n_time) = (1, 500), got (499, 3)"
    )
    with pytest.raises(ValueError, match=re.escape(message)):
        ipc.capacity_profile(u, x[1:])


def test_segments_are_independent_runs() -> None:
    # Two delay lines run separately, one readout: the memory is K as for one long run, and no
    # target reaches across the boundary (each segment's past is its own).
    u, x = _delay_line(4000, 4, seed=5)
    prof = ipc.capacity_profile(u.reshape(2, 2000), x.reshape(2, 2000, 4), max_degree=2, max_delay=8)
    assert prof.by_degree()[0] == pytest.approx(4.0, abs=0.01)
    assert prof.n_time == 2 * (2000 - 8)
