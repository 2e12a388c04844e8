"""Softmax readout of the physical reservoir, time multiplexing and the accuracy curve.

Paper: section "Accuracy Curve" (eq. ``from_zero_to_it`` and eq. 3) and the supporting
information's section "Softmax Classifier" (softmax score, softmax, cross-entropy ``learning``).

Recordings are float arrays of shape ``(n_class, n_initial_state, n_period, n_sample,
n_channel)``: ``n_sample = T f_s`` samples per pecking period, channels are the 17 joint angles
[rad] and then the 2 beak force components [N]; washout periods are already discarded. The
label of a trial is its class index.

Time multiplexing (the feature vector of ``x([0, i Delta t])``)
-----------------------------------------------------------------
A period is cut into ``L = ceil(n_sample / Delta t)`` intervals. The *virtual node* ``k`` is the
sensor vector (all channels) at the interval boundary, sample ``k Delta t`` of the period, i.e. at
``t_k = k Delta t / f_s``. The feature vector of interval ``i`` (``i = 0 .. L - 1``) concatenates
the virtual nodes ``0 .. i`` (node-major, channel-minor), so model ``sigma_i`` only sees data up
to ``t_i`` (causal) and has ``(i + 1) n_channel`` features (1330 for 70 nodes x 19 channels).
``p(0)`` uses the sample at the period start alone. The paper's ``i = L`` would be the first
sample of the next period and is left out. Every feature is standardized with the mean and
standard deviation of the training trials only (constant features get scale 1, as in
scikit-learn's ``StandardScaler``).

Beyond accuracy
---------------
The same held-out scores also give, per interval, the mean softmax probability of the true
class and the mean cross-entropy ``-log2 p(true class)`` [bit] (fields of
:class:`AccuracyCurve`): continuous companions of ``p(i)`` that keep ranking readouts whose
accuracy has saturated at 1 (see :func:`codesign.score.metrics.score_curve`).

Why the fast path is exact
--------------------------
The softmax regression of every interval is solved in an orthogonal basis of the training data's
span: for ``d <= n`` features from the eigendecomposition of ``X^T X``; for ``d > n`` from the
kernel ``K = X X^T`` (L2-penalized linear models only depend on the data through that span, the
representer theorem), which is updated node by node (``K_i = K_{i-1} + B_i B_i^T``) instead of
rebuilt. In that basis the penalty stays ``||W||^2``, the problem has at most ``n`` dimensions
instead of ``(i + 1) n_channel``, a diagonal preconditioner removes the data's spectrum from the
conditioning, and interval ``i`` is warm-started from the scores of interval ``i - 1``. The
optimum is the same as that of :func:`reference_accuracy_curve` (per interval scikit-learn
``LogisticRegression``, same features, same ``C``); no component is truncated beyond numerical
rank. Combinations of held-out initial states run in parallel with joblib, one BLAS thread
each (several threads are slower at these sizes).

Cost, measured on 2 cores for recordings of shape (9, 10, 8, 700, 19), 5 combinations,
``n_jobs=-1``: 9 to 12 s for simulated bodies whose simulation took 13 to 18 s; 23 s on the
harder synthetic array of :mod:`codesign.app.readout_bench`, where the scikit-learn reference took
2506 s and the mean curves differed by at most 0.007. A combination count that is a multiple
of the cores balances the workers.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize
from joblib import Parallel, delayed
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

__all__ = [
    "AccuracyCurve",
    "SoftmaxReadout",
    "accuracy_curve",
    "held_out_combinations",
    "multiplex_features",
    "node_indices",
    "reference_accuracy_curve",
]

DEFAULT_DELTA_T = 10  # samples per interval, the paper's Delta t (simulation and robot)
DEFAULT_C = 1.0  # inverse L2 strength, scikit-learn's convention and default
DEFAULT_TOL = 1e-4  # L-BFGS gtol in the preconditioned variables (as good as sklearn's 1e-4)
DEFAULT_MAX_ITER = 1000
DEFAULT_N_COMBINATIONS = 5
REFERENCE_TOL = 1e-4  # scikit-learn's default
REFERENCE_MAX_ITER = 1000  # scikit-learn's 100 stops far from the optimum on this problem
# Solver internals. Curvature per unit of data variance assumed by the preconditioner
# (Boehning's bound on the softmax Hessian is 1/2; 1/4 needed the fewest iterations).
_CURVATURE = 0.25
_MAXCOR = 10  # L-BFGS memory; more did not reduce iterations
# The accuracy curve's inner products run in float32: at these sizes they are memory bound
# (12 % faster), and the gradient error (~1e-6 relative) is far below the default tolerance.
# SoftmaxReadout stays in float64 so that it can be solved to any tolerance.
_CURVE_DTYPE = np.float32

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


# ---------------------------------------------------------------------------------------------
# The softmax solver (shared by the estimator and the accuracy curve)


def _softmax(scores: FloatArray) -> FloatArray:
    """Row-wise softmax (eq. ``softmax``) of scores ``(n_sample, n_class)``."""
    shifted = scores - scores.max(axis=1, keepdims=True)
    np.exp(shifted, out=shifted)
    shifted /= shifted.sum(axis=1, keepdims=True)
    return shifted


def _orthogonal_basis(
    x: FloatArray, kernel: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
    """An orthogonal basis of the span of centered training data ``x (n, d)``.

    Returns ``(z, lam, v, q_scaled)`` with ``z`` of shape ``(n, r)`` and ``z^T z = diag(lam)``,
    ``r`` the numerical rank. Primal route (``d <= n`` and no ``kernel``): ``z = x v`` with
    ``v (d, r)`` orthonormal and ``q_scaled`` None. Kernel route: from ``kernel = x x^T``
    (computed when not given), ``v`` None and ``q_scaled = Q / sqrt(lam)`` ``(n, r)`` maps a
    test kernel ``x_test x^T`` to test coordinates, and ``x^T q_scaled`` is the implicit ``v``.
    """
    n, d = x.shape
    eps = np.finfo(float).eps
    if kernel is None and d <= n:
        lam, v = scipy.linalg.eigh(x.T @ x, driver="evd", check_finite=False)
        keep = lam > max(lam[-1], 0.0) * max(n, d) * eps * 10
        lam, v = lam[keep], v[:, keep]
        return x @ v, lam, v, None
    if kernel is None:
        kernel = x @ x.T
    lam, q = scipy.linalg.eigh(kernel, driver="evd", check_finite=False)
    keep = lam > max(lam[-1], 0.0) * n * eps * 10
    lam, q = lam[keep], q[:, keep]
    root = np.sqrt(lam)
    return q * root, lam, None, q / root


def _solve_whitened(
    z: FloatArray,
    lam: FloatArray,
    y: IntArray,
    n_class: int,
    c: float,
    w0: FloatArray | None,
    b0: FloatArray | None,
    tol: float,
    max_iter: int,
    dtype: type[np.floating] = np.float64,
) -> tuple[FloatArray, FloatArray, int]:
    """Minimize the L2-penalized cross-entropy (eq. ``learning``) in an orthogonal basis.

    Objective, as scikit-learn scales it: ``mean_m CE_m + ||W||^2 / (2 C M)`` with scores
    ``z W + b`` and an unpenalized intercept ``b``. ``z`` is ``(M, r)`` with
    ``z^T z = diag(lam)``, so the Hessian is nearly diagonal and the variables are rescaled by
    its diagonal at the start (Jacobi): L-BFGS then does not see the data's spectrum.
    ``dtype`` is that of the two inner products per evaluation (the sums stay float64).
    Returns ``(W (r, K), b (K,), n_iter)``.
    """
    m, r = z.shape
    reg = 1.0 / (c * m)
    onehot = np.zeros((m, n_class))
    onehot[np.arange(m), y] = 1.0
    rows = np.arange(m)
    scale = (1.0 / np.sqrt(_CURVATURE * lam / m + reg))[:, None]
    zs = np.ascontiguousarray(z * scale.T, dtype=dtype)  # scores = zs @ u
    reg_u = reg * scale * scale  # penalty reg ||w||^2 / 2 with w = scale u

    def fun(theta: FloatArray) -> tuple[float, FloatArray]:
        u = theta[: r * n_class].reshape(r, n_class)
        b = theta[r * n_class :]
        scores = (zs @ u.astype(dtype)).astype(float) + b
        scores -= scores.max(axis=1, keepdims=True)
        expo = np.exp(scores)
        total = expo.sum(axis=1)
        reg_grad = reg_u * u
        loss = (np.log(total).sum() - scores[rows, y].sum()) / m + 0.5 * np.vdot(u, reg_grad)
        g_scores = (expo / total[:, None] - onehot) / m
        g_u = (zs.T @ g_scores.astype(dtype)) + reg_grad
        return float(loss), np.concatenate([g_u.ravel(), g_scores.sum(axis=0)])

    theta0 = np.zeros(r * n_class + n_class)
    if w0 is not None:
        theta0[: r * n_class] = (w0 / scale).ravel()
    if b0 is not None:
        theta0[r * n_class :] = b0
    result = scipy.optimize.minimize(
        fun,
        theta0,
        jac=True,
        method="L-BFGS-B",
        options={
            "maxiter": max_iter,
            "gtol": tol,
            "ftol": 64 * np.finfo(float).eps,
            "maxcor": _MAXCOR,
        },
    )
    theta = result.x
    w = theta[: r * n_class].reshape(r, n_class) * scale
    return w, theta[r * n_class :].copy(), int(result.nit)


def _check_settings(c: float, tol: float, max_iter: int) -> None:
    if not (isinstance(c, int | float) and math.isfinite(c) and c > 0):
        raise ValueError(f"C = {c!r}: must be a positive finite number")
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol = {tol!r}: must be a positive finite number")
    if not (isinstance(max_iter, int | np.integer) and max_iter >= 1):
        raise ValueError(f"max_iter = {max_iter!r}: must be an integer >= 1")


# ---------------------------------------------------------------------------------------------
# The estimator


class SoftmaxReadout(ClassifierMixin, BaseEstimator):
    """Softmax (multinomial logistic) regression with an L2 penalty, in numpy and L-BFGS.

    Scores ``s_k(x) = x^T theta^(k) + b_k`` (eq. ``softmax score``), probabilities by the
    softmax (eq. ``softmax``), class by the arg max (eq. ``probability estimation``), trained by
    minimizing the cross-entropy (eq. ``learning``) plus ``||theta||^2 / (2 C M)``, the same
    objective as scikit-learn's ``LogisticRegression(C=C)`` with ``n_class >= 3`` (a symmetric
    parametrization with one row per class is used for 2 classes too). The intercept is not
    penalized. Features are used as given: standardize them before (the accuracy curve does).

    Parameters
    ----------
    C : inverse regularization strength (> 0).
    tol : L-BFGS gradient tolerance in the solver's preconditioned variables.
    max_iter : most L-BFGS iterations.

    Attributes (after ``fit``)
    --------------------------
    classes_ : ``(n_class,)`` the labels seen in ``fit``.
    coef_ : ``(n_class, n_feature)``; intercept_ : ``(n_class,)``.
    n_features_in_ : int; n_iter_ : L-BFGS iterations used.
    """

    def __init__(
        self, C: float = DEFAULT_C, tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER
    ) -> None:
        self.C = C
        self.tol = tol
        self.max_iter = max_iter

    def fit(
        self,
        X: ArrayLike,
        y: ArrayLike,
        coef_init: ArrayLike | None = None,
        intercept_init: ArrayLike | None = None,
    ) -> SoftmaxReadout:
        """Fit on ``X (n_sample, n_feature)`` and labels ``y (n_sample,)``; return self.

        ``coef_init (n_class, n_feature)`` and ``intercept_init (n_class,)`` warm-start the
        solver, e.g. from the model of the previous interval (pad new features with zeros).
        """
        _check_settings(self.C, self.tol, self.max_iter)
        x = np.asarray(X, dtype=float)
        if x.ndim != 2:
            raise ValueError(f"X has shape {x.shape}: expected (n_sample, n_feature)")
        if not np.all(np.isfinite(x)):
            raise ValueError("X contains NaN or infinity")
        labels = np.asarray(y)
        if labels.shape != (x.shape[0],):
            raise ValueError(f"y has shape {labels.shape}: expected ({x.shape[0]},)")
        classes, y_idx = np.unique(labels, return_inverse=True)
        if classes.size < 2:
            raise ValueError(f"y has {classes.size} class: at least 2 are needed")
        n_class = classes.size
        mean = x.mean(axis=0)
        xc = x - mean  # centering keeps the unpenalized intercept apart from the data
        z, lam, v, q_scaled = _orthogonal_basis(xc)
        # v maps basis coefficients to feature weights: W = v W_z
        v_map = v if v is not None else xc.T @ q_scaled
        w0 = b0 = None
        if coef_init is not None:
            coef0 = np.asarray(coef_init, dtype=float)
            if coef0.shape != (n_class, x.shape[1]):
                raise ValueError(
                    f"coef_init has shape {coef0.shape}: expected {(n_class, x.shape[1])}",
                )
            w0 = v_map.T @ coef0.T
            b0 = mean @ coef0.T
        if intercept_init is not None:
            inter0 = np.asarray(intercept_init, dtype=float)
            if inter0.shape != (n_class,):
                raise ValueError(f"intercept_init has shape {inter0.shape}: expected ({n_class},)")
            b0 = inter0 if b0 is None else b0 + inter0
        w_z, b, n_iter = _solve_whitened(
            z, lam, y_idx, n_class, float(self.C), w0, b0, float(self.tol), int(self.max_iter)
        )
        weights = v_map @ w_z  # (n_feature, n_class)
        self.classes_ = classes
        self.coef_ = weights.T.copy()
        self.intercept_ = b - mean @ weights
        self.n_features_in_ = x.shape[1]
        self.n_iter_ = n_iter
        return self

    def _check_x(self, X: ArrayLike) -> FloatArray:
        check_is_fitted(self, "coef_")
        x = np.asarray(X, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n_features_in_:
            raise ValueError(f"X has shape {x.shape}: expected (n_sample, {self.n_features_in_})")
        return x

    def decision_function(self, X: ArrayLike) -> FloatArray:
        """Scores ``(n_sample, n_class)`` (eq. ``softmax score``)."""
        return self._check_x(X) @ self.coef_.T + self.intercept_

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Class probabilities ``(n_sample, n_class)`` (eq. ``softmax``)."""
        return _softmax(self.decision_function(X))

    def predict(self, X: ArrayLike) -> NDArray[np.generic]:
        """Labels ``(n_sample,)`` with the highest probability (eq. ``probability estimation``)."""
        scores = self.decision_function(X)  # refuses to run before fit
        return self.classes_[np.argmax(scores, axis=1)]


# ---------------------------------------------------------------------------------------------
# Time multiplexing


def node_indices(n_sample: int, delta_t: int = DEFAULT_DELTA_T) -> IntArray:
    """Sample indices of the virtual nodes of one period: ``0, Delta t, 2 Delta t, ...``.

    ``L = ceil(n_sample / Delta t)`` nodes; node ``i`` is at ``t_i = i Delta t / f_s`` [s].
    """
    if not (isinstance(delta_t, int | np.integer) and delta_t >= 1):
        raise ValueError(f"delta_t = {delta_t!r}: must be an integer >= 1 (samples)")
    if n_sample < 1:
        raise ValueError(f"n_sample = {n_sample}: must be >= 1")
    return np.arange(0, n_sample, delta_t, dtype=np.int64)


def multiplex_features(
    x: ArrayLike, i: int, delta_t: int = DEFAULT_DELTA_T, max_nodes: int | None = None
) -> FloatArray:
    """Feature vector of ``x([0, i Delta t])`` by time multiplexing (eq. ``from_zero_to_it``).

    ``x`` is ``(..., n_sample, n_channel)`` (one period per trial). Returns
    ``(..., n_node * n_channel)``: the sensor vectors at samples ``0, Delta t, ..., i Delta t``
    concatenated node-major (``n_node = i + 1``); with ``max_nodes`` only the latest
    ``max_nodes`` of them. Not standardized.
    """
    arr = np.asarray(x, dtype=float)
    nodes = node_indices(arr.shape[-2], delta_t)
    if not 0 <= i < nodes.size:
        raise ValueError(f"i = {i}: must be in [0, {nodes.size - 1}] for {arr.shape[-2]} samples")
    first = 0 if max_nodes is None else max(0, i + 1 - max_nodes)
    picked = arr[..., nodes[first : i + 1], :]
    return picked.reshape(*arr.shape[:-2], -1)


def _node_sets(n_node: int, max_nodes: int | None) -> list[IntArray]:
    """Nodes used by each interval's model: ``0..i``, or the latest ``max_nodes``."""
    if max_nodes is not None and max_nodes < 1:
        raise ValueError(f"max_nodes = {max_nodes}: must be >= 1 or None")
    out = []
    for i in range(n_node):
        first = 0 if max_nodes is None else max(0, i + 1 - max_nodes)
        out.append(np.arange(first, i + 1))
    return out


# ---------------------------------------------------------------------------------------------
# Fitting one model per interval, fast


class _Fit(NamedTuple):
    predictions: IntArray | None  # (n_model, n_test) class indices
    # Mean over the test trials of the probability of the true class and of -log2 of it [bit],
    # (n_model,) each; None without test labels.
    true_probability: FloatArray | None
    cross_entropy_bits: FloatArray | None
    coefs: list[FloatArray] | None  # per model (n_node_i * n_channel, n_class), standardized x
    intercepts: FloatArray | None  # (n_model, n_class)
    mean: FloatArray  # (n_node, n_channel) training mean of each feature
    scale: FloatArray  # (n_node, n_channel) training standard deviation (1 where constant)
    n_iter: IntArray  # (n_model,)


def _standardization(bank: FloatArray) -> tuple[FloatArray, FloatArray]:
    mean = bank.mean(axis=0)
    scale = bank.std(axis=0)
    scale[scale < 1e-12 * np.maximum(1.0, np.abs(mean))] = 1.0  # constant feature
    return mean, scale


def _fit_node_sets(
    bank: FloatArray,
    y: IntArray,
    n_class: int,
    node_sets: Sequence[IntArray],
    bank_test: FloatArray | None,
    c: float,
    tol: float,
    max_iter: int,
    return_coef: bool = False,
    y_test: IntArray | None = None,
) -> _Fit:
    """Fit one softmax model per node set, each warm-started from the previous one.

    ``bank`` ``(n_train, n_node, n_channel)`` and ``bank_test`` ``(n_test, n_node, n_channel)``
    hold the virtual nodes; model ``i`` uses nodes ``node_sets[i]`` (standardized with training
    statistics) as features. Successive node sets should overlap (accumulating or sliding):
    the kernel is updated by the nodes that enter and leave. With test labels ``y_test``
    ``(n_test,)``, each model's mean probability of the true class and mean cross-entropy
    [bit] on the test trials are returned too.
    """
    n_train, _, n_channel = bank.shape
    mean, scale = _standardization(bank)
    xs = (bank - mean) / scale
    xs_test = None if bank_test is None else (bank_test - mean) / scale
    n_model = len(node_sets)
    predictions = None if xs_test is None else np.empty((n_model, xs_test.shape[0]), np.int64)
    with_labels = xs_test is not None and y_test is not None
    true_probability = np.empty(n_model) if with_labels else None
    cross_entropy_bits = np.empty(n_model) if with_labels else None
    coefs: list[FloatArray] | None = [] if return_coef else None
    intercepts = np.empty((n_model, n_class)) if return_coef else None
    n_iter = np.zeros(n_model, dtype=np.int64)

    kernel: FloatArray | None = None  # x x^T over the nodes in `current` (kernel route)
    kernel_test: FloatArray | None = None  # x_test x^T over the same nodes
    current: set[int] = set()
    prev_scores: FloatArray | None = None  # training scores without intercept, (n_train, K)
    prev_b: FloatArray | None = None
    for i, nodes in enumerate(node_sets):
        d = nodes.size * n_channel
        x = xs[:, nodes, :].reshape(n_train, d)
        x_test = None if xs_test is None else xs_test[:, nodes, :].reshape(-1, d)
        if d <= n_train:
            z, lam, v, q_scaled = _orthogonal_basis(x)
            z_test = None if x_test is None else x_test @ v
            kernel = kernel_test = None
        else:
            wanted = {int(k) for k in nodes}
            if kernel is None:
                kernel = x @ x.T
                kernel_test = None if x_test is None else x_test @ x.T
            else:  # rank-n_channel updates by the nodes that enter and leave
                entering = [(k, 1.0) for k in wanted - current]
                leaving = [(k, -1.0) for k in current - wanted]
                for k, sign in entering + leaving:
                    kernel += sign * (xs[:, k, :] @ xs[:, k, :].T)
                    if kernel_test is not None and xs_test is not None:
                        kernel_test += sign * (xs_test[:, k, :] @ xs[:, k, :].T)
            current = wanted
            z, lam, v, q_scaled = _orthogonal_basis(x, kernel=kernel)
            z_test = None if kernel_test is None else kernel_test @ q_scaled
        # Warm start: the coefficients whose training scores are closest (least squares) to
        # the previous model's; exact when the node set only grew.
        w0 = None if prev_scores is None else (z.T @ prev_scores) / lam[:, None]
        w_z, b, n_iter[i] = _solve_whitened(
            z,
            lam,
            y,
            n_class,
            c,
            w0,
            prev_b,
            tol,
            max_iter,
            _CURVE_DTYPE,
        )
        prev_scores = z @ w_z
        prev_b = b
        if predictions is not None and z_test is not None:
            scores = z_test @ w_z + b
            predictions[i] = np.argmax(scores, axis=1)
            if true_probability is not None and cross_entropy_bits is not None:
                true_probability[i], cross_entropy_bits[i] = _true_class_scores(scores, y_test)
        if coefs is not None and intercepts is not None:
            weights = v @ w_z if v is not None else x.T @ (q_scaled @ w_z)
            coefs.append(weights)
            intercepts[i] = b
    return _Fit(
        predictions,
        true_probability,
        cross_entropy_bits,
        coefs,
        intercepts,
        mean,
        scale,
        n_iter,
    )


def _true_class_scores(scores: FloatArray, y: IntArray | None) -> tuple[float, float]:
    """Mean probability of the true class and mean cross-entropy [bit] of softmax scores.

    ``scores`` ``(n, K)``, ``y`` ``(n,)``. ``-log2 p_y = (logsumexp(s) - s_y) / ln 2``, from the
    scores without forming ``p`` (no underflow to ``log 0``, no clipping).
    """
    if y is None:
        raise ValueError("test labels are needed")
    top = scores.max(axis=1)
    lse = top + np.log(np.exp(scores - top[:, None]).sum(axis=1))
    nats = lse - scores[np.arange(y.size), y]  # -ln p_y >= 0
    return float(np.exp(-nats).mean()), float(nats.mean() / math.log(2.0))


# ---------------------------------------------------------------------------------------------
# The accuracy curve (eq. 3) with generalization over initial states


class AccuracyCurve(NamedTuple):
    """Accuracy curve p(i) (eq. 3) over combinations of held-out initial states, and its
    continuous companions from the same held-out predictions.

    ``mean``, ``std``: ``(L,)``; ``per_combination``: ``(n_combination, L)``; ``held_out``:
    ``(n_combination, n_eval)`` indices of the initial states evaluated in each combination.
    ``probability_per_combination`` ``(n_combination, L)``: mean over the held-out trials of
    the softmax probability that model ``sigma_i`` gives the true class (in [0, 1]; 1 / K for
    a readout that knows nothing). ``cross_entropy_bits_per_combination`` ``(n_combination,
    L)``: mean over the held-out trials of ``-log2 p(true class)`` [bit], unclipped (a
    confidently wrong trial weighs a lot). Entry ``i`` belongs to the time
    ``t_i = i Delta t / f_s`` [s] of the period.
    """

    mean: FloatArray
    std: FloatArray
    per_combination: FloatArray
    held_out: IntArray
    probability_per_combination: FloatArray
    cross_entropy_bits_per_combination: FloatArray

    @property
    def probability(self) -> FloatArray:
        """``(L,)`` mean over combinations of the true-class probability."""
        return self.probability_per_combination.mean(axis=0)

    @property
    def cross_entropy_bits(self) -> FloatArray:
        """``(L,)`` mean over combinations of the held-out cross-entropy [bit]."""
        return self.cross_entropy_bits_per_combination.mean(axis=0)

    def information_bits(self, n_class: int) -> FloatArray:
        """``(L,)`` information [bit] about the class, ``max(0, log2 K - CE)`` of the mean
        cross-entropy (:func:`codesign.score.metrics.information_bits`), ``K = n_class``."""
        from codesign.score.metrics import information_bits

        return np.asarray(information_bits(self.cross_entropy_bits, n_class), dtype=float)


def _make_curve(
    per: FloatArray, held: IntArray, probability: FloatArray, cross_entropy_bits: FloatArray
) -> AccuracyCurve:
    return AccuracyCurve(per.mean(axis=0), per.std(axis=0), per, held, probability, cross_entropy_bits)


def _check_recordings(recordings: ArrayLike) -> FloatArray:
    arr = np.asarray(recordings, dtype=float)
    if arr.ndim != 5:
        raise ValueError(
            f"recordings have shape {arr.shape}: expected "
            "(n_class, n_initial_state, n_period, n_sample, n_channel)"
        )
    if arr.shape[0] < 2:
        raise ValueError(f"recordings hold {arr.shape[0]} class: at least 2 are needed")
    if not np.all(np.isfinite(arr)):
        raise ValueError("recordings contain NaN or infinity")
    return arr


def _default_n_train(n_initial_state: int, n_train: int | None) -> int:
    if n_initial_state < 2:
        raise ValueError(
            f"n_initial_state = {n_initial_state}: at least 2 are needed to hold one out",
        )
    if n_train is None:
        n_train = n_initial_state - max(1, n_initial_state // 5)
    if not 1 <= n_train < n_initial_state:
        raise ValueError(f"n_train = {n_train}: must be in [1, {n_initial_state - 1}]")
    return n_train


def held_out_combinations(
    n_initial_state: int,
    n_eval: int,
    n_combinations: int,
    seed: int,
) -> IntArray:
    """Seeded distinct combinations of held-out initial states, ``(n_comb, n_eval)``, sorted.

    All ``comb(n_initial_state, n_eval)`` of them when ``n_combinations`` is at least that many.
    """
    if n_combinations < 1:
        raise ValueError(f"n_combinations = {n_combinations}: must be >= 1")
    total = math.comb(n_initial_state, n_eval)
    rng = np.random.default_rng(seed)
    if total <= max(n_combinations, 100_000):
        every = np.array(list(itertools.combinations(range(n_initial_state), n_eval)))
        if n_combinations >= total:
            return every.astype(np.int64)
        pick = np.sort(rng.choice(total, size=n_combinations, replace=False))
        return every[pick].astype(np.int64)
    seen: set[tuple[int, ...]] = set()
    while len(seen) < n_combinations:
        seen.add(tuple(sorted(rng.choice(n_initial_state, n_eval, replace=False).tolist())))
    return np.array(sorted(seen), dtype=np.int64)


def _split(
    bank: FloatArray,
    held_out: IntArray,
) -> tuple[FloatArray, IntArray, FloatArray, IntArray]:
    """Trials of the kept and the held-out initial states.

    ``bank`` is ``(n_class, n_initial_state, n_period, n_node, n_channel)``; returns
    ``(x_train (n, n_node, n_channel), y_train, x_test, y_test)``.
    """
    n_class, n_state, n_period = bank.shape[:3]
    test_mask = np.zeros(n_state, dtype=bool)
    test_mask[held_out] = True

    def take(mask: NDArray[np.bool_]) -> tuple[FloatArray, IntArray]:
        part = bank[:, mask]
        labels = np.repeat(np.arange(n_class), part.shape[1] * n_period)
        return part.reshape(-1, *bank.shape[3:]), labels

    x_train, y_train = take(~test_mask)
    x_test, y_test = take(test_mask)
    return x_train, y_train, x_test, y_test


def _curve_one(
    bank: FloatArray,
    held_out: IntArray,
    node_sets: Sequence[IntArray],
    c: float,
    tol: float,
    max_iter: int,
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """On one held-out combination, per node set's model: the accuracy, the mean true-class
    probability and the mean cross-entropy [bit]; and how many fits stopped at ``max_iter``."""
    x_train, y_train, x_test, y_test = _split(bank, held_out)
    # Multithreaded BLAS is several times slower than one thread at these sizes (n ~ 600):
    # parallelism goes over combinations instead.
    with threadpool_limits(limits=1):
        fit = _fit_node_sets(
            x_train,
            y_train,
            bank.shape[0],
            node_sets,
            x_test,
            c,
            tol,
            max_iter,
            y_test=y_test,
        )
    hits = (np.asarray(fit.predictions) == y_test[None, :]).mean(axis=1)
    probability = np.asarray(fit.true_probability, dtype=float)
    cross_entropy = np.asarray(fit.cross_entropy_bits, dtype=float)
    return hits, probability, cross_entropy, int(np.sum(fit.n_iter >= max_iter))


def _warn_not_converged(n_stopped: int, n_fit: int, max_iter: int) -> None:
    if n_stopped:
        warnings.warn(
            f"{n_stopped} of {n_fit} softmax fits stopped at max_iter = {max_iter} before "
            "reaching tol; raise max_iter",
            ConvergenceWarning,
            stacklevel=3,
        )


def _curve_from_bank(
    bank: FloatArray,
    node_sets: Sequence[IntArray],
    n_train: int | None,
    n_combinations: int,
    seed: int,
    c: float,
    tol: float,
    max_iter: int,
    n_jobs: int | None,
) -> AccuracyCurve:
    """Accuracy curve of per-node-set models over held-out initial states, from a node bank
    ``(n_class, n_initial_state, n_period, n_node, n_channel)``."""
    _check_settings(c, tol, max_iter)
    n_state = bank.shape[1]
    n_train = _default_n_train(n_state, n_train)
    held = held_out_combinations(n_state, n_state - n_train, n_combinations, seed)
    if n_jobs == 1 or held.shape[0] == 1:
        rows = [_curve_one(bank, h, node_sets, c, tol, max_iter) for h in held]
    else:
        rows = Parallel(n_jobs=n_jobs)(
            delayed(_curve_one)(bank, h, node_sets, c, tol, max_iter) for h in held
        )
    per = np.asarray([row[0] for row in rows], dtype=float)
    probability = np.asarray([row[1] for row in rows], dtype=float)
    cross_entropy = np.asarray([row[2] for row in rows], dtype=float)
    _warn_not_converged(sum(row[3] for row in rows), per.size, max_iter)
    return _make_curve(per, held, probability, cross_entropy)


def accuracy_curve(
    recordings: ArrayLike,
    delta_t: int = DEFAULT_DELTA_T,
    n_train: int | None = None,
    n_combinations: int = DEFAULT_N_COMBINATIONS,
    seed: int = 0,
    *,
    C: float = DEFAULT_C,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    max_nodes: int | None = None,
    n_jobs: int | None = 1,
) -> AccuracyCurve:
    """Accuracy curve p(i) (eq. ``from_zero_to_it`` and eq. 3), mean and std over held-out
    initial states.

    ``recordings``: ``(n_class, n_initial_state, n_period, n_sample, n_channel)``. For each of
    ``n_combinations`` seeded combinations, the softmax models ``sigma_i`` (``i = 0 .. L-1``,
    features as in :func:`multiplex_features`) are trained on every period of ``n_train``
    initial states (default: 80 %, at least one held out) and ``p(i)`` is the hit rate over
    every period of the others. ``max_nodes`` keeps only the latest virtual nodes (None: all,
    the paper's accumulation). ``n_jobs`` runs combinations in parallel (joblib; -1: all
    cores). Returns an :class:`AccuracyCurve` with ``L = ceil(n_sample / delta_t)`` entries.
    """
    arr = _check_recordings(recordings)
    nodes = node_indices(arr.shape[3], delta_t)
    bank = np.ascontiguousarray(arr[:, :, :, nodes, :])
    return _curve_from_bank(
        bank,
        _node_sets(nodes.size, max_nodes),
        n_train,
        n_combinations,
        seed,
        C,
        tol,
        max_iter,
        n_jobs,
    )


def reference_accuracy_curve(
    recordings: ArrayLike,
    delta_t: int = DEFAULT_DELTA_T,
    n_train: int | None = None,
    n_combinations: int = DEFAULT_N_COMBINATIONS,
    seed: int = 0,
    *,
    C: float = DEFAULT_C,
    tol: float = REFERENCE_TOL,
    max_iter: int = REFERENCE_MAX_ITER,
    max_nodes: int | None = None,
) -> AccuracyCurve:
    """The slow, obvious accuracy curve: a plain scikit-learn pipeline per interval.

    Same trials, combinations and features as :func:`accuracy_curve`; for each interval
    ``StandardScaler`` then ``LogisticRegression(C=C, tol=tol, max_iter=max_iter)`` (lbfgs,
    multinomial) fitted from scratch. ``max_iter`` is raised from scikit-learn's 100 so that
    the reference is closer to the optimum; fits that still stop at ``max_iter`` are counted
    in one ``ConvergenceWarning`` instead of one each. The true-class probability and the
    cross-entropy come from ``predict_proba`` and ``predict_log_proba``. For 2 classes
    scikit-learn fits one binary model (another optimum than the symmetric softmax of
    :func:`accuracy_curve`); compare the two for 3 classes or more.
    """
    curve, n_stopped = _reference_curve(
        recordings, delta_t, n_train, n_combinations, seed, C, tol, max_iter, max_nodes
    )
    _warn_not_converged(n_stopped, curve.per_combination.size, max_iter)
    return curve


def _reference_curve(
    recordings: ArrayLike,
    delta_t: int,
    n_train: int | None,
    n_combinations: int,
    seed: int,
    c: float,
    tol: float,
    max_iter: int,
    max_nodes: int | None,
) -> tuple[AccuracyCurve, int]:
    """:func:`reference_accuracy_curve` and the number of its fits that hit ``max_iter``."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    arr = _check_recordings(recordings)
    n_state = arr.shape[1]
    n_train = _default_n_train(n_state, n_train)
    held = held_out_combinations(n_state, n_state - n_train, n_combinations, seed)
    n_node = node_indices(arr.shape[3], delta_t).size
    per = np.empty((held.shape[0], n_node))
    probability = np.empty_like(per)
    cross_entropy = np.empty_like(per)
    n_stopped = 0
    for row, h in enumerate(held):
        x_train, y_train, x_test, y_test = _split(arr, h)
        for i in range(n_node):
            model = make_pipeline(
                StandardScaler(),
                LogisticRegression(C=c, tol=tol, max_iter=max_iter),
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                model.fit(multiplex_features(x_train, i, delta_t, max_nodes), y_train)
            n_stopped += int(model[-1].n_iter_.max() >= max_iter)
            features = multiplex_features(x_test, i, delta_t, max_nodes)
            guess = model.predict(features)
            per[row, i] = np.mean(guess == y_test)
            # classes_ are 0 .. K - 1 (every class is in the training trials): column = label
            trials = np.arange(y_test.size)
            probability[row, i] = np.mean(model.predict_proba(features)[trials, y_test])
            log_p = model.predict_log_proba(features)[trials, y_test]
            cross_entropy[row, i] = -np.mean(log_p) / math.log(2.0)
    return _make_curve(per, held, probability, cross_entropy), n_stopped
