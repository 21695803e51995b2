"""Is the loop of the memory gate stable under its own switching signals?  (Beyond §III-B.)

Both modes of the memory gate (:func:`repswitch.closedloop.switched_loop` with ``gate="memory"``)
have the roots of the memory polynomial ``M = 1 - Q_c z^-(N-m)`` on the unit circle as eigenvalues
(the event memory holds what it learnt), and mode 2 in addition the ``N``-th roots of unity of the
event's reference (module docstring of :mod:`repswitch.switching`).  Neither the quadratic test (16)
nor a dwell test of :mod:`repswitch.robustness.dwell` can certify such modes.  The certificate here
has three parts, at one constant ``delta``:

1. the unit-circle eigenspace ``V`` of mode 1 (real Schur vectors ``Z = [V, W]``) is invariant under
   mode 2 and both modes act on it alike, ``A_2 V = A_1 V``; the eigenvalues of ``V' A_1 V`` have
   modulus 1 and are simple, so that the part of the state in ``V`` stays bounded;
2. the quotient modes ``B_i = W' A_i W`` (the state modulo ``V``);
3. one ``P > 0`` with ``P - (B_1 B_2^j)' P (B_1 B_2^j) > 0`` for ``j = 0 .. max_closed``: every
   signal whose closed runs last at most ``max_closed`` samples and are followed by an open sample
   (``SwitchingLaw(hold="event")``) is a sequence of such words, along which ``x' P x`` decreases;
   within a word the state is bounded by the powers of ``B_2``.

Then every state converges to ``V`` (a periodic state with ``E = 0``) and stays bounded.  The
certificate ``P`` is re-checked by :func:`~repswitch.robustness.certificate.recheck` on the words
rebuilt from the mode matrices, and part 1 by its residuals.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._validate import check_finite, check_int
from .certificate import CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, check_margin, recheck

__all__ = ["SharedSubspace", "shared_subspace", "QuotientResult", "quotient_certificate", "event_words"]

#: A mode-1 eigenvalue within this distance of the unit circle belongs to ``V``.
CIRCLE_TOL = 1e-7


@dataclass(frozen=True)
class SharedSubspace:
    """The shared unit-circle subspace of two modes and the quotient modes.

    Attributes
    ----------
    V : ndarray
        Orthonormal basis of ``V`` (``n x k``).
    W : ndarray
        Orthonormal basis of its complement (``n x (n - k)``).
    residual : float
        ``max(||A_2 V - A_1 V||, ||W' A_1 V||) / max ||A_i||``: 0 for a shared invariant ``V``.
    eigenvalues : ndarray
        The eigenvalues of ``V' A_1 V`` (modulus 1).
    separation : float
        Smallest distance between two of them (``> 0``: simple, so the part in ``V`` is bounded).
    quotient : tuple of ndarray
        ``(W' A_1 W, W' A_2 W)``.
    """

    V: np.ndarray
    W: np.ndarray
    residual: float
    eigenvalues: np.ndarray
    separation: float
    quotient: tuple


def shared_subspace(A1, A2, tol: float = CIRCLE_TOL) -> SharedSubspace:
    """The unit-circle eigenspace ``V`` of ``A1`` (mode 1), checked against ``A2``, and the quotient.

    Parameters
    ----------
    A1, A2 : (n, n) array
        Mode 1 (open) and mode 2 (closed).
    tol : float
        An eigenvalue ``lambda`` of ``A1`` with ``| |lambda| - 1 | <= tol`` belongs to ``V``.
    """
    A1, A2 = np.asarray(A1, dtype=float), np.asarray(A2, dtype=float)
    T, Z, k = scipy.linalg.schur(A1, output="real", sort=lambda re, im: abs(np.hypot(re, im) - 1.0) <= tol)
    V, W = Z[:, :k], Z[:, k:]
    scale = max(np.abs(A1).max(), np.abs(A2).max(), 1.0)
    residual = max(np.abs(A2 @ V - A1 @ V).max(initial=0.0), np.abs(W.T @ A1 @ V).max(initial=0.0)) / scale
    lam = np.linalg.eigvals(V.T @ A1 @ V) if k else np.zeros(0)
    gaps = np.abs(lam[:, None] - lam[None, :]) + np.diag(np.full(k, np.inf)) if k > 1 else np.full((1, 1), np.inf)
    return SharedSubspace(V, W, float(residual), lam, float(gaps.min()), (W.T @ A1 @ W, W.T @ A2 @ W))


def event_words(B1, B2, max_closed: int) -> list:
    """``[B1 B2^j for j = 0 .. max_closed]``: a closed run of ``j`` samples, then one open sample
    (the product applied to the state, so the open sample's matrix on the left)."""
    out, power = [], np.eye(B1.shape[0])
    for _ in range(check_int(max_closed, "max_closed", minimum=0) + 1):
        out.append(B1 @ power)
        power = B2 @ power
    return out


@dataclass(frozen=True)
class QuotientResult:
    """Verdict of :func:`quotient_certificate`.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"not certified"`` or ``"inconclusive"``.
    shared : SharedSubspace
        Part 1 of the certificate (module docstring).
    P : ndarray or None
        The quotient's Lyapunov matrix (trace ``n``).
    margin : float
        Its re-checked normalised margin (:func:`~repswitch.robustness.certificate.recheck`).
    message : str
        Why, when not certified.
    """

    status: str
    shared: SharedSubspace
    P: np.ndarray | None
    margin: float
    message: str

    @property
    def certified(self) -> bool:
        """True when all three parts hold."""
        return self.status == CERTIFIED

    def summary(self) -> dict:
        """JSON-serialisable verdict."""
        return {"status": self.status, "shared_dimension": int(self.shared.V.shape[1]),
                "quotient_dimension": int(self.shared.W.shape[1]), "residual": self.shared.residual,
                "separation": self.shared.separation, "margin": self.margin, "message": self.message}


def quotient_certificate(A1, A2, max_closed: int, margin: float = DEFAULT_MARGIN,
                         solver: str = "CLARABEL") -> QuotientResult:
    """Certify the memory gate's loop ``(A1, A2)`` for closed runs of at most ``max_closed`` samples.

    Parameters
    ----------
    A1, A2 : (n, n) array
        The modes at one constant ``delta`` (e.g. ``design.mode_matrices(delta)`` of a design whose law
        has ``gate="memory"``).
    max_closed : int
        Longest closed run (:meth:`~repswitch.switching.SwitchingLaw.closing_limit`).
    margin : float
        Normalised margin the re-checked ``P`` must reach.
    solver : str
        A cvxpy SDP solver.
    """
    import cvxpy as cp

    margin = check_margin(margin)
    for A in (A1, A2):
        check_finite(float(np.abs(np.asarray(A, dtype=float)).sum()), "mode matrices")
    shared = shared_subspace(A1, A2)
    if shared.residual > 1e-9 or (shared.eigenvalues.size and shared.separation < 1e-6):
        return QuotientResult(NOT_CERTIFIED, shared, None, -np.inf,
                              f"the unit-circle eigenspace of mode 1 is not shared by mode 2 as one map with simple "
                              f"eigenvalues (residual {shared.residual:.2e}, separation {shared.separation:.2e})")
    words = event_words(*shared.quotient, max_closed)
    n = words[0].shape[0]
    P, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    cons = [cp.trace(P) == n, P >> t * np.eye(n)]
    cons += [(P - Wj.T @ P @ Wj + (P - Wj.T @ P @ Wj).T) / 2 >> t * np.eye(n) for Wj in words]
    problem = cp.Problem(cp.Maximize(t), cons)
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        return QuotientResult(INCONCLUSIVE, shared, None, -np.inf, f"solver error: {exc}")
    if P.value is None:
        return QuotientResult(INCONCLUSIVE, shared, None, -np.inf, f"solver status {problem.status!r}")
    checked = recheck([P.value], [(0, Wj, 0) for Wj in words])
    if checked >= margin:
        return QuotientResult(CERTIFIED, shared, np.array(P.value), checked, "")
    status = NOT_CERTIFIED if problem.status == "optimal" else INCONCLUSIVE
    return QuotientResult(status, shared, np.array(P.value), checked,
                          f"re-checked margin {checked:.3e} below {margin:.1e} (solver {problem.status!r})")
