"""Linear-algebra pieces shared by the tests of :mod:`repswitch.robustness` and the estimators that update a
covariance (:mod:`repswitch.predictive.predictors`).

* :func:`sym` — the symmetric (Hermitian) part of a matrix or of a stack of matrices, taken wherever a
  condition ``P_i - M' P_j M > 0`` (eq. (16), (D1)) is formed or re-checked, and wherever a covariance
  is updated;
* :func:`low_rank` — a factorisation ``D = B C'`` of the ``delta``-derivative ``A_d`` of a mode
  (eq. (21): ``A(delta) = A_0 + delta A_d``, of low rank), used by the bounds that expand a mode
  around a centre (:mod:`repswitch.robustness.dwell.path`, :mod:`repswitch.robustness.dwell.continuation`).

This module imports nothing from the package, so every other module may use it.
"""
from __future__ import annotations

import numpy as np

__all__ = ["sym", "low_rank"]


def sym(X):
    """Symmetric (Hermitian) part ``(X + X^H) / 2``.

    Parameters
    ----------
    X : array of shape (..., n, n), or a 2-D cvxpy expression
        A square matrix, or a stack of them (leading axes batched, the last two transposed); a complex
        array is also conjugated.

    Returns
    -------
    array or expression
        ``0.5 * (X + X^H)`` of the same shape.
    """
    if isinstance(X, np.ndarray) and np.iscomplexobj(X):
        return 0.5 * (X + np.conj(np.swapaxes(X, -1, -2)))
    if getattr(X, "ndim", 2) > 2:
        return 0.5 * (X + np.swapaxes(X, -1, -2))
    return 0.5 * (X + X.T)


def low_rank(D, tol: float = 1e-12):
    """Factors ``B, C`` with ``D = B C'`` and ``r`` columns each, ``r`` the numerical rank of ``D``.

    Parameters
    ----------
    D : (n, n) array
    tol : float
        Singular values ``<= tol * s_max`` are dropped.

    Returns
    -------
    B, C : (n, r) arrays
        ``B = U_r diag(s_r)``, ``C = V_r`` from the SVD ``D = U diag(s) V'``; ``r = 0`` (empty
        factors) for ``D = 0``.
    """
    U, s, Vt = np.linalg.svd(D)
    if s[0] == 0:
        return np.zeros((D.shape[0], 0)), np.zeros((D.shape[0], 0))
    r = int(np.sum(s > tol * s[0]))
    return U[:, :r] * s[:r], Vt[:r].T
