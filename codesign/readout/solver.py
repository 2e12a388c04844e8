"""The softmax solver of the readout: one L-BFGS fit in an orthogonal basis of the data's span.

Shared by the offline readout (:mod:`codesign.readout.accuracy`) and the real-time one
(:mod:`codesign.readout.realtime`). Paper: the supporting information's section "Softmax
Classifier" (softmax score, softmax, cross-entropy ``learning``).

Public interface
----------------
- :class:`SoftmaxReadout`: the estimator (scikit-learn API) on features given as they are.
- :func:`fit_node_sets`: one model per node set of a bank of virtual nodes ``(n_trial, n_node,
  n_channel)``, standardized with training statistics (:func:`standardization`), each
  warm-started from the previous one; returns a :class:`NodeSetFit` (test predictions, the
  true-class probability and cross-entropy on test labels, optionally the coefficients).
- :func:`_check_settings` (``C``, ``tol``, ``max_iter`` of :class:`SoftmaxReadout`, checked at
  ``fit`` as scikit-learn does; the readout calls take a
  :class:`codesign.readout.settings.ReadoutSettings`, checked when it is made) and
  :func:`check_recordings` (the ``(n_class, n_initial_state, n_period, n_sample, n_channel)``
  array, checked by every entry point), with the messages the user sees.
- The building blocks: :func:`softmax`, :func:`orthogonal_basis` (:func:`kernel_basis` its kernel route),
  :func:`solve_whitened`,
  :func:`true_class_scores`; the defaults :data:`DEFAULT_C`, :data:`DEFAULT_TOL`,
  :data:`DEFAULT_MAX_ITER` and the inner-product type :data:`CURVE_DTYPE` of
  :func:`fit_node_sets`.

Why the fast path is exact
--------------------------
The softmax regression of every interval is solved in an orthogonal basis of the training data's
span: for ``d <= n`` features from the eigendecomposition of ``X^T X``; for ``d > n`` from the
kernel ``K = X X^T`` (L2-penalized linear models only depend on the data through that span, the
representer theorem), which is updated node by node (``K_i = K_{i-1} + B_i B_i^T``) instead of
rebuilt. In that basis the penalty stays ``||W||^2``, the problem has at most ``n`` dimensions
instead of ``(i + 1) n_channel``, a diagonal preconditioner removes the data's spectrum from the
conditioning, and interval ``i`` is warm-started from the scores of interval ``i - 1``. The
optimum is the same as that of :func:`codesign.readout.accuracy.reference_accuracy_curve` (per
interval scikit-learn ``LogisticRegression``, same features, same ``C``); no component is
truncated beyond numerical rank. Combinations of held-out initial states run in parallel with
joblib, one BLAS thread each (several threads are slower at these sizes).

Cost, measured on 2 cores for recordings of shape (9, 10, 8, 700, 19), 5 combinations,
``n_jobs=-1``: 9 to 12 s for simulated bodies whose simulation took 13 to 18 s; 23 s on the
harder synthetic array of :mod:`codesign.app.readout_bench`, where the scikit-learn reference took
2506 s and the mean curves differed by at most 0.007. A combination count that is a multiple
of the cores balances the workers.

Where the time goes (cProfile of one paper-fidelity combination, 70 fits, one thread): the
LAPACK eigendecompositions of ``orthogonal_basis`` / :func:`kernel_basis` about 40 %, the L-BFGS
objective and its Fortran step about 35 % (about 38 evaluations per warm-started fit), the rest
the kernel updates and test projections. The kernel route copies a node set's features out of
the bank only where they are used (the first kernel, the coefficients).

How close to scikit-learn: both solvers stop at a tolerance, not at the optimum, and a held-out
trial near a decision boundary flips with an objective difference of about 1e-5. On a paper
fidelity recording (the default design, one held-out combination, 144 test trials, C = 0.1) the
fast curve differs from ``LogisticRegression(tol=1e-4, max_iter=1000)`` by at most one trial
(0.0069) at the default tolerance; solved to 1e-6 (its accuracy then equals, interval by
interval, that of a float64 solve to 1e-8) it differs by two trials (0.0139). The reference's
own distance from the optimum (its objective up to 2.4e-4 above it; the fast one's up to
2.5e-4 at 1e-4) is the floor of that comparison: solving more exactly does not bring the two
closer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

__all__ = ["DEFAULT_C", "DEFAULT_MAX_ITER", "DEFAULT_TOL", "check_recordings", "fit_node_sets"]

DEFAULT_C = 1.0  # inverse L2 strength, scikit-learn's convention and default
DEFAULT_TOL = 1e-4  # L-BFGS gtol in the preconditioned variables (as good as sklearn's 1e-4)
DEFAULT_MAX_ITER = 1000
#: The inner products of :func:`fit_node_sets` (the accuracy curve) run in float32: at these
#: sizes they are memory bound (12 % faster), and the gradient error (~1e-6 relative) is far
#: below the default tolerance. :class:`SoftmaxReadout` stays in float64 so that it can be
#: solved to any tolerance.
CURVE_DTYPE: type[np.floating] = np.float32
# Curvature per unit of data variance assumed by the preconditioner (Boehning's bound on the
# softmax Hessian is 1/2; 1/4 needed the fewest iterations).
_CURVATURE = 0.25
_MAXCOR = 10  # L-BFGS memory; more did not reduce iterations

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


# ---------------------------------------------------------------------------------------------
# Checks every entry point runs


def _check_settings(c: float, tol: float, max_iter: int) -> None:
    """Refuse solver settings that cannot work: ``C`` and ``tol`` positive finite numbers,
    ``max_iter`` an integer >= 1 (``ValueError`` naming the setting)."""
    if not (isinstance(c, int | float) and math.isfinite(c) and c > 0):
        raise ValueError(f"C = {c!r}: must be a positive finite number")
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol = {tol!r}: must be a positive finite number")
    if not (isinstance(max_iter, int | np.integer) and max_iter >= 1):
        raise ValueError(f"max_iter = {max_iter!r}: must be an integer >= 1")


def check_recordings(recordings: ArrayLike) -> FloatArray:
    """Recordings as a float array ``(n_class, n_initial_state, n_period, n_sample,
    n_channel)`` with at least 2 classes and finite values, else ``ValueError``."""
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


# ---------------------------------------------------------------------------------------------
# The solver


def softmax(scores: FloatArray) -> FloatArray:
    """Row-wise softmax (eq. ``softmax``) of scores ``(n_sample, n_class)``."""
    shifted = scores - scores.max(axis=1, keepdims=True)
    np.exp(shifted, out=shifted)
    shifted /= shifted.sum(axis=1, keepdims=True)
    out: FloatArray = shifted
    return out


def orthogonal_basis(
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
    return kernel_basis(x @ x.T if kernel is None else kernel)


def kernel_basis(kernel: FloatArray) -> tuple[FloatArray, FloatArray, None, FloatArray]:
    """The kernel route of :func:`orthogonal_basis` from ``kernel = x x^T`` ``(n, n)`` alone
    (the data itself is not needed): ``(z, lam, None, q_scaled)``."""
    n = kernel.shape[0]
    lam, q = scipy.linalg.eigh(kernel, driver="evd", check_finite=False)
    keep = lam > max(lam[-1], 0.0) * n * np.finfo(float).eps * 10
    lam, q = lam[keep], q[:, keep]
    root = np.sqrt(lam)
    return q * root, lam, None, q / root


def solve_whitened(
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
        z, lam, v, q_scaled = orthogonal_basis(xc)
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
        w_z, b, n_iter = solve_whitened(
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
        scores: FloatArray = self._check_x(X) @ self.coef_.T + self.intercept_
        return scores

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Class probabilities ``(n_sample, n_class)`` (eq. ``softmax``)."""
        return softmax(self.decision_function(X))

    def predict(self, X: ArrayLike) -> NDArray[np.generic]:
        """Labels ``(n_sample,)`` with the highest probability (eq. ``probability estimation``)."""
        scores = self.decision_function(X)  # refuses to run before fit
        labels: NDArray[np.generic] = self.classes_[np.argmax(scores, axis=1)]
        return labels


# ---------------------------------------------------------------------------------------------
# One model per node set, fast


class NodeSetFit(NamedTuple):
    """What :func:`fit_node_sets` returns: one entry per node set's model."""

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


def standardization(bank: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean and standard deviation over the trials (axis 0) of ``bank``; a constant feature
    gets scale 1, as in scikit-learn's ``StandardScaler``."""
    mean = bank.mean(axis=0)
    scale = bank.std(axis=0)
    scale[scale < 1e-12 * np.maximum(1.0, np.abs(mean))] = 1.0  # constant feature
    return mean, scale


def fit_node_sets(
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
) -> NodeSetFit:
    """Fit one softmax model per node set, each warm-started from the previous one.

    ``bank`` ``(n_train, n_node, n_channel)`` and ``bank_test`` ``(n_test, n_node, n_channel)``
    hold the virtual nodes; model ``i`` uses nodes ``node_sets[i]`` (standardized with training
    statistics) as features. Successive node sets should overlap (accumulating or sliding):
    the kernel is updated by the nodes that enter and leave. With test labels ``y_test``
    ``(n_test,)``, each model's mean probability of the true class and mean cross-entropy
    [bit] on the test trials are returned too.
    """
    n_train, _, n_channel = bank.shape
    mean, scale = standardization(bank)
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

    bases = _NodeSetBases(xs, xs_test)
    prev_scores: FloatArray | None = None  # training scores without intercept, (n_train, K)
    prev_b: FloatArray | None = None
    for i, nodes in enumerate(node_sets):
        d = nodes.size * n_channel
        # The features of this node set, copied out of the bank only where they are used: the
        # primal route, the first kernel and the coefficients (the kernel updates do without).
        x: FloatArray | None = None
        if d <= n_train or bases.kernel is None or return_coef:
            x = xs[:, nodes, :].reshape(n_train, d)
        z, lam, v, q_scaled, z_test = bases.basis(nodes, x)
        # Warm start: the coefficients whose training scores are closest (least squares) to
        # the previous model's; exact when the node set only grew.
        w0 = None if prev_scores is None else (z.T @ prev_scores) / lam[:, None]
        w_z, b, n_iter[i] = solve_whitened(
            z,
            lam,
            y,
            n_class,
            c,
            w0,
            prev_b,
            tol,
            max_iter,
            CURVE_DTYPE,
        )
        prev_scores = z @ w_z
        prev_b = b
        if predictions is not None and z_test is not None:
            scores = z_test @ w_z + b
            predictions[i] = np.argmax(scores, axis=1)
            if true_probability is not None and cross_entropy_bits is not None:
                true_probability[i], cross_entropy_bits[i] = true_class_scores(scores, y_test)
        if coefs is not None and intercepts is not None:
            assert x is not None  # copied for the coefficients
            weights = v @ w_z if v is not None else x.T @ (np.asarray(q_scaled) @ w_z)
            coefs.append(weights)
            intercepts[i] = b
    return NodeSetFit(
        predictions,
        true_probability,
        cross_entropy_bits,
        coefs,
        intercepts,
        mean,
        scale,
        n_iter,
    )


class _NodeSetBases:
    """The orthogonal basis of each node set of :func:`fit_node_sets` in turn, with the test
    trials' coordinates in it, from the standardized banks ``xs`` ``(n_train, n_node,
    n_channel)`` and ``xs_test`` ``(n_test, n_node, n_channel)`` (or None).

    A node set of at most ``n_train`` features takes the primal route (:func:`orthogonal_basis`);
    a wider one the kernel route (:func:`kernel_basis`), whose kernel ``x x^T`` (and test kernel
    ``x_test x^T``) over the nodes in ``current`` carries over to the next wide node set and is
    updated by the nodes that enter and leave."""

    def __init__(self, xs: FloatArray, xs_test: FloatArray | None) -> None:
        self.xs, self.xs_test = xs, xs_test
        self.kernel: FloatArray | None = None
        self.kernel_test: FloatArray | None = None
        self.current: set[int] = set()

    def basis(
        self, nodes: IntArray, x: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray | None, FloatArray | None]:
        """``(z, lam, v, q_scaled, z_test)`` of :func:`orthogonal_basis` for ``nodes``, and the
        test coordinates (None without test trials); ``x`` the node set's features ``(n_train,
        d)``, needed on the primal route and for a first kernel (else None)."""
        xs, xs_test = self.xs, self.xs_test
        n_train, _, n_channel = xs.shape
        d = nodes.size * n_channel
        if d <= n_train:
            assert x is not None
            x_test = None if xs_test is None else xs_test[:, nodes, :].reshape(-1, d)
            z, lam, v, q_scaled = orthogonal_basis(x)
            assert v is not None  # the primal route
            self.kernel = self.kernel_test = None
            return z, lam, v, q_scaled, None if x_test is None else x_test @ v
        wanted = {int(k) for k in nodes}
        if self.kernel is None:
            assert x is not None
            self.kernel = x @ x.T
            self.kernel_test = None if xs_test is None else xs_test[:, nodes, :].reshape(-1, d) @ x.T
        else:  # low-rank updates by the nodes that enter and leave
            for moved, sign in ((sorted(wanted - self.current), 1.0), (sorted(self.current - wanted), -1.0)):
                if not moved:
                    continue
                block = _node_block(xs, moved)
                self.kernel += sign * (block @ block.T)
                if self.kernel_test is not None and xs_test is not None:
                    self.kernel_test += sign * (_node_block(xs_test, moved) @ block.T)
        self.current = wanted
        z, lam, v, q_scaled = kernel_basis(self.kernel)
        assert q_scaled is not None  # the kernel route
        z_test = None if self.kernel_test is None else self.kernel_test @ q_scaled
        return z, lam, v, q_scaled, z_test


def _node_block(xs: FloatArray, nodes: list[int]) -> FloatArray:
    """The features of ``nodes`` of a standardized bank ``(n, n_node, n_channel)`` as one
    ``(n, len(nodes) n_channel)`` block: one product per kernel update however many nodes move
    (``"all"`` samples of :mod:`codesign.readout.accuracy` move ``Delta t`` at a time). One node
    is the bank's own view, as the update was before nodes moved in blocks (same numbers)."""
    if len(nodes) == 1:
        view: FloatArray = xs[:, nodes[0], :]
        return view
    block: FloatArray = xs[:, nodes, :].reshape(xs.shape[0], -1)
    return block


def true_class_scores(scores: FloatArray, y: IntArray | None) -> tuple[float, float]:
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
