"""The unit-circle subspace two switch modes share, as in the memory gate's loop.  (Beyond §III-B.)

Both modes of the memory gate (:func:`repswitch.closedloop.switched_loop` with ``gate="memory"``)
have the roots of the memory polynomial ``M = 1 - Q_c z^-(N-m)`` on the unit circle as eigenvalues
(the event memory holds what it learnt), and mode 2 in addition the ``N``-th roots of unity of the
event's reference (section "Modes of the memory gate" of :mod:`repswitch.switching`).  The quadratic
test (16), the switched test and the dwell tests of :mod:`repswitch.robustness.dwell` prove asymptotic
stability for sets of signals that contain mode 2 held for ever (``hold="event"`` has no shortest closed
run), which mode 2's unit-circle eigenvalues exclude.

:func:`shared_subspace` checks, at one constant ``delta``, the part of the switched loop that does not
depend on the switching signal: with ``V`` the unit-circle eigenspace of mode 1 (the leading real Schur
vectors ``Z = [V, W]`` of ``A_1``),

* ``W' A_1 V = 0`` and ``A_2 V = A_1 V`` (:attr:`SharedSubspace.residual`): ``V`` is invariant under
  both modes and both act on it as one map ``V' A_1 V``; in the coordinates ``[V, W]`` both modes are
  block upper triangular with this common diagonal block;
* the eigenvalues of ``V' A_1 V`` have modulus 1 and are distinct (:attr:`SharedSubspace.separation`
  far above the rounding level): the map is diagonalisable, so a state in ``V`` stays in ``V`` and
  bounded under every switching signal.

Not checked here: the stability of the rest, the quotient modes ``W' A_i W`` (the state modulo ``V``),
under the switching signals of the law (``SwitchingLaw(hold="event")``: closed runs of at most
``max_closed`` samples, each followed by an open sample).  Mode 2's quotient keeps the ``N``-th roots
of unity of the reference, so it is not Schur-stable on its own; without a certificate of the quotient
under that dwell constraint, the memory gate's loop has no stability certificate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["SharedSubspace", "shared_subspace"]

#: A mode-1 eigenvalue within this distance of the unit circle belongs to ``V``.
CIRCLE_TOL = 1e-7


@dataclass(frozen=True)
class SharedSubspace:
    """The unit-circle subspace of mode 1 and how mode 2 acts on it.

    Attributes
    ----------
    V : ndarray
        Orthonormal basis of ``V`` (``n x k``).
    W : ndarray
        Orthonormal basis of its orthogonal complement (``n x (n - k)``): the coordinates of the quotient.
    residual : float
        Largest entry of ``|A_2 V - A_1 V|`` and ``|W' A_1 V|`` over the largest entry of ``|A_1|``,
        ``|A_2|`` (at least 1): 0 for a ``V`` invariant under both modes with ``A_2 = A_1`` on it.
    eigenvalues : ndarray
        The eigenvalues of ``V' A_1 V`` (modulus 1).
    separation : float
        Smallest distance between two of them (``inf`` for ``k <= 1``).  Far above the rounding level:
        distinct eigenvalues, so the map on ``V`` is diagonalisable and its powers are bounded (a Jordan
        block on the circle splits into eigenvalues about ``sqrt(eps)`` apart).
    """

    V: np.ndarray
    W: np.ndarray
    residual: float
    eigenvalues: np.ndarray
    separation: float


def shared_subspace(A1, A2, tol: float = CIRCLE_TOL) -> SharedSubspace:
    """The unit-circle eigenspace ``V`` of ``A1`` (mode 1), checked against ``A2`` (module docstring).

    Parameters
    ----------
    A1, A2 : (n, n) array
        Mode 1 (open) and mode 2 (closed).
    tol : float
        An eigenvalue ``lambda`` of ``A1`` with ``| |lambda| - 1 | <= tol`` belongs to ``V``.

    Returns
    -------
    SharedSubspace
        ``V`` is shared by both modes, with a bounded common action, when ``residual`` is at the
        rounding level and ``separation`` far above it.
    """
    A1, A2 = np.asarray(A1, dtype=float), np.asarray(A2, dtype=float)
    _, Z, k = scipy.linalg.schur(A1, output="real", sort=lambda re, im: abs(np.hypot(re, im) - 1.0) <= tol)
    V, W = Z[:, :k], Z[:, k:]
    scale = max(np.abs(A1).max(), np.abs(A2).max(), 1.0)
    residual = max(np.abs(A2 @ V - A1 @ V).max(initial=0.0), np.abs(W.T @ A1 @ V).max(initial=0.0)) / scale
    lam = np.linalg.eigvals(V.T @ A1 @ V) if k else np.zeros(0)
    gaps = np.abs(lam[:, None] - lam[None, :]) + np.diag(np.full(k, np.inf)) if k > 1 else np.full((1, 1), np.inf)
    return SharedSubspace(V, W, float(residual), lam, float(gaps.min()))
