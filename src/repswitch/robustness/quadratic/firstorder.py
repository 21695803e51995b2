"""A first-order common-Lyapunov search with primal and dual certificates (fast, large N).

Interior point on the LMIs (16) is hopeless at the real ``N = 125`` (34 000 unknowns,
dense KKT).  A Lyapunov certificate only has to be *feasible*, and it is re-checked by
``eigvalsh`` anyway, so this module maximises the smallest eigenvalue of the Lyapunov
inequalities directly, working on ``n x n`` matrices at ``O(n^3)`` per step:

* the margin ``f(P) = min_c lambda_min(P_i - A_c' P_j A_c)`` under ``sum_k trace(P_k) = K n``
  is concave; its smooth under-estimate
  ``f_beta(P) = -(1/beta) log sum_c trace exp(-beta (P_i - A_c' P_j A_c))``
  (concave too, ``f - log(K n)/beta <= f_beta <= f``) is maximised with L-BFGS (scipy),
  with ``beta`` increased between rounds and each round warm-started;
* the gradient of ``f_beta`` gives, for free, the softmax weights
  ``W_c = U_c diag(w_c) U_c' >= 0`` with ``sum_c trace W_c = 1``; they are a dual point:
  for every admissible certificate, ``t <= K n max_k lambda_max(G_k)`` with
  ``G_k = sum_{c: i_c = k} W_c - sum_{c: j_c = k} A_c W_c A_c'`` (theorem of alternatives).
  ``max_k lambda_max(G_k) < eps / (K n)`` is therefore a certificate that no Lyapunov
  function of this form reaches the margin ``eps``: the test is *not certified*, proved.

A primal certificate is re-checked by :func:`~repswitch.robustness.certificate.recheck`, the
dual one by ``eigvalsh`` of the ``G_k``; when neither is reached within the round budget the
verdict is *inconclusive*.  This is the subgradient idea of Liberzon and Tempo (IEEE TAC
49(6), 2004) made smooth, with the duality bound added.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg
import scipy.optimize

from ..certificate import (
    CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, LyapunovResult, check_margin, prepared_modes, recheck,
    unstable_vertex, unstable_vertex_message)
from ..linalg import sym
from ..conditions import n_certificates, vertex_conditions
from ..polytope import AffineModes, check_interval
from ..._validate import check_choice, check_int

__all__ = ["FirstOrderTest"]


class _SoftMargin:
    """``-f_beta`` and its gradient over the free parameters ``X`` (see module docstring)."""

    def __init__(self, conditions, K, n):
        self.conditions, self.K, self.n = conditions, K, n

    def certificates(self, x):
        """``P_k = I + sym(X_k) - mean trace correction`` (so ``sum_k trace P_k = K n``)."""
        X = x.reshape(self.K, self.n, self.n)
        S = sym(X)
        shift = np.trace(S, axis1=1, axis2=2).sum() / (self.K * self.n)
        return [np.eye(self.n) * (1.0 - shift) + S[k] for k in range(self.K)]

    def evaluate(self, x, beta):
        """``(f_beta, [G_k])`` at ``x``: the smoothed margin and its gradient per certificate."""
        Ps = self.certificates(x)
        eigs = []
        for i, A, j in self.conditions:
            M = Ps[i] - A.T @ Ps[j] @ A
            eigs.append(np.linalg.eigh(sym(M)))
        lowest = min(lam[0] for lam, _ in eigs)
        weights = [np.exp(-beta * (lam - lowest)) for lam, _ in eigs]
        Z = sum(w.sum() for w in weights)
        f = lowest - np.log(Z) / beta
        G = [np.zeros((self.n, self.n)) for _ in range(self.K)]
        for (i, A, j), (lam, U), w in zip(self.conditions, eigs, weights):
            W = (U * (w / Z)) @ U.T
            G[i] += W
            G[j] -= A @ W @ A.T
        return f, G

    def objective(self, x, beta):
        f, G = self.evaluate(x, beta)
        grad = np.stack([sym(g) for g in G])
        grad -= np.eye(self.n) * (np.trace(grad, axis1=1, axis2=2).sum() / (self.K * self.n))
        return -f, -grad.ravel()


class FirstOrderTest:
    """Quadratic (16) or switched (Daafouz et al. 2002) Lyapunov test by smooth margin ascent.

    Same interface and verdicts as :class:`~repswitch.robustness.quadratic.lmi.LMITest`.

    Parameters
    ----------
    modes : AffineModes
        The switch modes ``A_i(delta)``.
    kind : {"quadratic", "switched"}
        One common ``P`` or one per mode.
    margin : float
        Normalised margin ``eps`` (smallest eigenvalue over mean eigenvalue of ``P``).
    scale : bool
        Start from the nominal Lyapunov function (state rescaled so that it is ``I``).
    rounds : int
        Number of smoothing levels ``beta = beta0, 8 beta0, 64 beta0, ...``.
    max_iter : int
        L-BFGS iterations per round.
    beta0 : float
        First smoothing level.
    warm_start : bool
        Start each test from the last certificate found (consecutive intervals of a search).
    start : {"nominal", "vertices"}
        Coordinates the ascent starts from ``P = I`` in: the nominal loop's Lyapunov function
        (fixed, allows warm starts), or, recomputed for each interval, the sum of the
        trace-normalised Lyapunov functions of the vertex matrices (better conditioned when
        the vertices are close to the unit circle, e.g. ``N = 125``; no warm start).
    """

    def __init__(self, modes: AffineModes, kind: str = "quadratic", margin: float = DEFAULT_MARGIN,
                 scale: bool = True, rounds: int = 7, max_iter: int = 200, beta0: float = 20.0,
                 warm_start: bool = True, start: str = "nominal"):
        self.margin = check_margin(margin)
        self.kind = kind
        self.modes, self.scaling = prepared_modes(modes, scale)
        self.K = n_certificates(kind, self.modes.n_modes)
        self.rounds = check_int(rounds, "rounds", minimum=1)
        self.max_iter = check_int(max_iter, "max_iter", minimum=1)
        if not (isinstance(beta0, (int, float)) and beta0 > 0):
            raise ValueError(f"beta0 must be > 0, got {beta0!r}")
        self.beta0 = float(beta0)
        check_choice(start, "start", ("nominal", "vertices"))
        self.start = start
        self.warm_start = bool(warm_start) and start == "nominal"
        self._x = None
        self.solver = f"first-order/{kind}"

    def _vertex_scaled(self, lo, hi):
        """The modes in coordinates where ``sum_v X_v / trace(X_v)`` is ``I`` (``A_v' X_v A_v - X_v = -I``)."""
        n = self.modes.n
        P0 = sum(X / np.trace(X) for X in
                 (scipy.linalg.solve_discrete_lyapunov(A.T, np.eye(n)) for A in self.modes.vertices(lo, hi)))
        w, V = np.linalg.eigh(sym(P0))
        S = (V * np.sqrt(w)) @ V.T
        return self.modes.transformed(S), S

    def __call__(self, delta_min: float, delta_max: float) -> LyapunovResult:
        """Test the interval ``[delta_min, delta_max]``."""
        lo, hi = check_interval(delta_min, delta_max)
        start = time.perf_counter()
        bad = unstable_vertex(self.modes, lo, hi)
        if bad is not None:
            return LyapunovResult(NOT_CERTIFIED, self.margin, None, None, self.solver, "unstable_vertex", [],
                                  time.perf_counter() - start, (lo, hi), unstable_vertex_message(bad), 0)
        modes, S = (self.modes, None) if self.start == "nominal" else self._vertex_scaled(lo, hi)
        conds = vertex_conditions(modes, self.kind, lo, hi)
        soft = _SoftMargin(conds, self.K, self.modes.n)
        size = self.K * self.modes.n ** 2
        # warm start from the last *certified* point: a refuted interval's iterate is a poor start
        x = self._x if (self.warm_start and self._x is not None and self._x.size == size) else np.zeros(size)
        beta, iterations = self.beta0, 0
        primal = dual = -np.inf
        for _ in range(self.rounds):
            res = scipy.optimize.minimize(soft.objective, x, args=(beta,), jac=True, method="L-BFGS-B",
                                          options={"maxiter": self.max_iter, "gtol": 1e-12, "ftol": 1e-15})
            x, iterations = res.x, iterations + res.nit
            Ps = soft.certificates(x)
            primal = recheck(Ps, conds)
            _, G = soft.evaluate(x, beta)
            dual = self.K * self.modes.n * max(np.linalg.eigvalsh(sym(g))[-1] for g in G)
            if primal >= self.margin or dual < self.margin:
                break
            beta *= 8.0
        seconds = time.perf_counter() - start
        if primal >= self.margin:
            self._x = x
        Ps = soft.certificates(x)
        if S is not None:  # back to the coordinates of self.modes
            Ps = [S.T @ P @ S for P in Ps]
        if primal >= self.margin:
            verdict, msg, status = CERTIFIED, f"certificate re-checked by eigvalsh: margin {primal:.3g}", "optimal"
        elif dual < self.margin:
            verdict, status = NOT_CERTIFIED, "infeasible"
            msg = (f"dual certificate (eigvalsh): no Lyapunov function reaches margin {self.margin:g}, "
                   f"best possible <= {dual:.3g}")
        else:
            verdict, status = INCONCLUSIVE, "max_rounds"
            msg = f"margin in [{primal:.3g}, {dual:.3g}] after {self.rounds} rounds: undecided"
        return LyapunovResult(verdict, self.margin, primal, primal, self.solver, status, Ps, seconds, (lo, hi),
                              msg, iterations, float(dual))
