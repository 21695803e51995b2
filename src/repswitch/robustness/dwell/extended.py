"""Is a certificate whose margin lies within the double-precision rounding floor a certificate?
The re-check with its conditions formed in extended precision.

:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor` bounds what rounding could do when the conditions
``F = P_i - M_w' P_j M_w`` of a certificate (D1) are formed in double precision:
``4 n eps (||P_i|| + ||M_w||^2 ||P_j||)`` over the mean eigenvalue ``s``.  For long words of a
non-normal loop that bound is large although ``F`` itself is small (at ``N = 125`` it exceeds
the margins near the boundary of the certified set), and a certificate can then be neither
accepted nor refuted.

Here the words ``M_w`` (products of the exact double mode matrices) and ``F`` are formed in
``numpy.longdouble`` (on x86-64 the 80-bit format, ``eps = 2^-63``, 2048 times smaller than
double's), ``F`` is rounded to double and its eigenvalues are taken by ``eigvalsh``.  The floor
then adds, per condition (Higham, *Accuracy and Stability of Numerical Algorithms*, 2002, §3.5,
``|fl(XY) - XY| <= gamma_n |X| |Y|``, and ``|| |X| ||_2 <= ||X||_F``; first order in ``eps``):

* the words' products: a word computed as ``X_t = fl(A_{m_t} X_{t-1})`` is ``M + sum_t Phi_t d_t``
  with ``|d_t| <= gamma_n |A_{m_t}| |X_{t-1}|`` and ``Phi_t`` the factors after step ``t``; its
  effect on ``M' P_j M`` is at most ``2 sum_t ||Phi_t' P_j M||_F ||gamma_n |A_{m_t}| |X_{t-1}| ||_F``
  (the rounding weighed as the condition sees it: ``||M||`` can be large where ``P_j M`` is not);
* ``M' (P_j M)`` and the difference: ``gamma_n (||P_j||_F ||M||_F + ||P_j M||_F) ||M||_F + eps_ld ||F||_F``;
* rounding ``F`` to double, ``eps / 2 ||F||_F``, and ``eigvalsh``'s backward error ``4 n eps ||F||_2``,

with ``gamma_n = n eps_ld / (1 - n eps_ld)``; the node matrices' own eigenvalues carry
``4 n eps ||P_k||_2``.  Where ``longdouble`` is double (some platforms), nothing is gained:
:data:`GAIN` is then 1 and :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest` does not re-check.
"""
from __future__ import annotations

import numpy as np

from ..certificate import mean_eigenvalue
from ..linalg import sym

__all__ = ["LONG", "GAIN", "extended_margin"]

#: The extended type used, and how many times smaller its unit roundoff is than double's.
LONG = np.longdouble
GAIN = float(np.finfo(float).eps / np.finfo(LONG).eps)


class _LongWords:
    """Words ``M_w`` formed step by step in ``longdouble`` from the exact double mode matrices,
    ``X_t = fl(A_{m_t} X_{t-1})``, with the elementwise bounds ``gamma_n |A_{m_t}| |X_{t-1}|`` of
    each step's rounding (prefixes of complete runs are shared between words)."""

    def __init__(self, mats, gamma: float, dtype=LONG):
        self.A = [np.asarray(A, dtype=float) for A in mats]
        self.AL = [A.astype(dtype) for A in self.A]
        self.absA = [np.abs(A) for A in self.A]
        self.gamma = gamma
        self.cache = {(): (np.eye(self.A[0].shape[0], dtype=dtype), [], [])}

    def steps(self, runs):
        """``(M_w, modes, step bounds)``: the step modes in order and ``||gamma |A| |X_{t-1}| ||_F``."""
        runs = tuple((int(m), int(k)) for m, k in runs if k > 0)
        done = next(r for r in range(len(runs), -1, -1) if runs[:r] in self.cache)
        X, modes, bounds = self.cache[runs[:done]]
        modes, bounds = list(modes), list(bounds)
        for r in range(done, len(runs)):
            m, k = runs[r]
            for _ in range(k):
                bounds.append(self.gamma * float(np.linalg.norm(self.absA[m] @ np.abs(X.astype(float)))))
                modes.append(m)
                X = self.AL[m] @ X
            self.cache[runs[:r + 1]] = (X, tuple(modes), tuple(bounds))
        return X, modes, bounds

    def error(self, modes, bounds, Y) -> float:
        """``2 sum_t ||Phi_t' Y||_F ||delta_t||_F``: the first-order effect on ``M' P_j M`` of the steps'
        rounding, ``Y = P_j M`` and ``Phi_t`` the factors after step ``t`` (``Phi_t' Y`` backwards)."""
        total, Z = 0.0, np.asarray(Y, dtype=float)
        for m, b in zip(reversed(modes), reversed(bounds)):
            total += float(np.linalg.norm(Z)) * b
            Z = self.A[m].T @ Z
        return 2.0 * total


def extended_margin(Ps, mats, edges, dtype=LONG) -> tuple[float, float]:
    """Normalised margin of a dwell certificate and its rounding floor, the conditions formed in ``dtype``.

    Parameters
    ----------
    Ps : sequence of (n, n) arrays
        Node matrices ``P_k`` of the certificate (symmetrised here).
    mats : sequence of (n, n) arrays
        The mode matrices ``A_1(delta), A_2(delta)`` in the certificate's coordinates.
    edges : sequence of Edge
        The graph's conditions ``P_i - M_w' P_j M_w > 0`` (``source``, ``runs``, ``target``).
    dtype : numpy floating type
        The precision the conditions are formed in (``float``: the same bounds for double, e.g.
        to compare them with double's actual rounding).

    Returns
    -------
    margin : float
        ``min(min_k lambda_min(P_k), min_e lambda_min(F_e)) / s``, ``s`` the mean eigenvalue of
        the ``P_k`` (as :func:`~repswitch.robustness.certificate.recheck`), ``F_e`` formed in ``dtype``.
    floor : float
        The largest bound of the module docstring over the nodes and conditions, on the same
        scale: a certificate is proved where ``margin`` exceeds it.  ``inf`` for non-finite input.
    """
    Pd = [sym(np.asarray(P, dtype=float)) for P in Ps]
    if not Pd or not all(np.all(np.isfinite(P)) for P in Pd):
        return -np.inf, np.inf
    n = Pd[0].shape[0]
    scale = mean_eigenvalue(Pd)
    if not scale > 0:
        return -np.inf, np.inf
    eps, eps_l = np.finfo(float).eps, float(np.finfo(dtype).eps)
    gamma = n * eps_l / (1.0 - n * eps_l)
    Pl = [P.astype(dtype) for P in Pd]
    pf = [float(np.linalg.norm(P)) for P in Pd]
    worst, floor = np.inf, 0.0
    for P in Pd:
        lam = np.linalg.eigvalsh(P)
        worst = min(worst, float(lam[0]))
        floor = max(floor, 4.0 * n * eps * float(np.max(np.abs(lam))))
    words = _LongWords(mats, gamma, dtype)
    for e in edges:
        M, modes, bounds = words.steps(e.runs)
        PM = Pl[e.target] @ M
        F = sym(Pl[e.source] - M.T @ PM)
        Fd = F.astype(float)
        if not np.all(np.isfinite(Fd)):
            return -np.inf, np.inf
        lam = np.linalg.eigvalsh(Fd)
        ff, mf = float(np.linalg.norm(Fd)), float(np.linalg.norm(M.astype(float)))
        PMd = PM.astype(float)
        formed = (gamma * (pf[e.target] * mf + float(np.linalg.norm(PMd))) * mf
                  + words.error(modes, bounds, PMd) + eps_l * ff)
        floor = max(floor, formed + 0.5 * eps * ff + 4.0 * n * eps * float(np.max(np.abs(lam))))
        worst = min(worst, float(lam[0]))
    return float(worst / scale), float(floor / scale)
