"""The stabilising solution of the discrete Riccati equation of the KYP certificate, fast for large ``n``.

:class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` builds its Lyapunov matrix from the stabilising solution ``X`` of

    ``A' X A - X - (A' X B + S)(R + B' X B)^-1 (B' X A + S') + Q = 0``

(``B`` has two columns; ``Q``, ``R`` indefinite).  ``scipy.linalg.solve_discrete_are`` solves it
by a QZ decomposition of a pencil of order ``2 n + 2``: about a second at ``n = 260`` (``N =
125``), up to a dozen times per test near the boundary of the certified region (fewer since
the multiplier test stopped asking for equations its Popov function shows unsolvable:
:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest._popov_violated`).  The
structure-preserving doubling algorithm (Chu, Fan and Lin, "A structure-preserving doubling
algorithm for discrete-time algebraic Riccati equations", Linear Algebra Appl. 396, 2005) reaches
the same solution by ``n x n`` products and solves, squaring the closed loop at every step
(``A_k = A_c^(2^k)``): with closed-loop poles at radius 0.9975 it converges in about 14 steps,
0.13 s at ``n = 260``, and agrees with scipy to about 1e-13 (relative).

:func:`solve_dare` tries the doubling first and uses scipy whenever the doubling does not
converge within :data:`MAX_STEPS`: poles too close to the unit circle, no stabilising
solution, or, since ``Q`` and ``R`` are indefinite here (the convergence theory of the doubling
assumes semidefinite ones), an iteration that wanders (measured at ``N = 15``, ``eta = 1e-4``);
scipy then decides, as before.  Whatever it returns is only a candidate: the
certificate is the ``eigvalsh`` re-check of (16).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..linalg import sym

__all__ = ["doubling_dare", "solve_dare", "MAX_STEPS"]

#: Doubling steps before giving up (the closed loop is then squared 2^30 times: its poles would
#: have to lie within 2e-8 of the unit circle).
MAX_STEPS = 30

#: Convergence: the relative change of the iterate and the norm of the squared closed loop.
TOL = 1e-13


def doubling_dare(A, B, Q, R, S):
    """The stabilising ``X`` by the structure-preserving doubling algorithm, or ``None``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    Q : (n, n) symmetric array
    R : (m, m) symmetric invertible array
    S : (n, m) array
        The cross term of the equation in the module docstring.

    Returns
    -------
    ndarray or None
        ``X`` (symmetric), or ``None`` if ``R`` is singular, a step's ``I + G_k H_k`` is, or the
        iteration has not converged within :data:`MAX_STEPS`.
    """
    n = A.shape[0]
    try:
        RiS = np.linalg.solve(R, S.T)
        RiB = np.linalg.solve(R, B.T)
    except np.linalg.LinAlgError:
        return None
    Ak = A - B @ RiS                     # the cross term removed: A - B R^-1 S'
    H = Q - S @ RiS                      # Q - S R^-1 S'
    G = B @ RiB                          # B R^-1 B'
    I = np.eye(n)
    for _ in range(MAX_STEPS):
        try:
            WA, WG = np.split(np.linalg.solve(I + G @ H, np.hstack([Ak, G])), 2, axis=1)
        except np.linalg.LinAlgError:
            return None
        H_next = H + Ak.T @ H @ WA
        G = G + Ak @ WG @ Ak.T
        Ak = Ak @ WA
        H_next, G = sym(H_next), sym(G)
        if not np.all(np.isfinite(H_next)):
            return None
        change = np.linalg.norm(H_next - H) / max(np.linalg.norm(H_next), np.finfo(float).tiny)
        H = H_next
        if change < TOL and np.linalg.norm(Ak) < TOL * max(1.0, np.linalg.norm(A)):
            return H
    return None


def solve_dare(A, B, Q, R, S):
    """The stabilising ``X``: :func:`doubling_dare`, else ``scipy.linalg.solve_discrete_are``.

    Raises
    ------
    numpy.linalg.LinAlgError, ValueError
        As scipy's solver, when the doubling did not converge and scipy finds no stabilising
        solution.
    """
    X = doubling_dare(A, B, Q, R, S)
    if X is not None:
        return X
    return scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
