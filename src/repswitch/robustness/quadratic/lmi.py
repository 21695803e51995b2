"""The Lyapunov LMIs solved by an SDP solver through cvxpy: the reference implementation.

Compiled once per loop with cvxpy ``Parameter`` s and re-solved for each interval.
``A(delta)`` is affine, so ``A' P A = A0' P A0 + delta (A0' P Ad + Ad' P A0) + delta^2 Ad' P Ad``
is linear in ``P`` with the scalar parameters ``delta`` and ``delta^2`` (DPP-compliant: no
re-canonicalisation between solves).  The normalised problem is::

    maximise t   subject to   sum_k trace(P_k) = K n,   P_k >= 0,   P_i - A' P_j A >= t I

for every condition of the test (:mod:`repswitch.robustness.conditions`), so ``t`` is the margin relative to the
mean eigenvalue of the certificate; it is bounded and its optimum is positive iff the
strict LMIs (16) (or their switched counterpart) are feasible.

Interior point on these LMIs costs ``O((n^2)^3)`` per iteration with a dense KKT system
(820 unknowns at ``N = 15``): seconds to minutes per test; use it at small ``N`` and as the
cross-check of :class:`~repswitch.robustness.quadratic.firstorder.FirstOrderTest`.
"""
from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from ..._validate import check_choice
from ..certificate import (
    DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, LyapunovResult, check_margin, decide, prepared_modes, recheck,
    unstable_vertex, unstable_vertex_message)
from ..linalg import sym
from ..conditions import lyapunov_conditions, n_certificates, vertex_conditions
from ..polytope import AffineModes, check_interval

__all__ = ["LMITest"]

class LMITest:
    """Compiled Lyapunov test (quadratic (16) or switched) solved with cvxpy.

    Parameters
    ----------
    modes : AffineModes
        The switch modes ``A_i(delta)``.
    kind : {"quadratic", "switched"}
        One common ``P`` (16), or one ``P_i`` per mode (Daafouz et al. 2002).
    margin : float
        Normalised margin ``eps`` a certificate must reach.
    solver : str
        A cvxpy SDP solver (``"CLARABEL"`` interior point, ``"SCS"`` first order).
    scale : bool
        Rescale the state by the nominal Lyapunov function first (well-conditioned ``P``).
    solver_options : dict, optional
        Passed to ``Problem.solve`` (e.g. ``max_iter`` for Clarabel, ``max_iters`` for SCS).
    """

    def __init__(self, modes: AffineModes, kind: str = "quadratic", margin: float = DEFAULT_MARGIN,
                 solver: str = "CLARABEL", scale: bool = True, solver_options: dict | None = None):
        self.margin = check_margin(margin)
        check_choice(solver, "solver", cp.installed_solvers())
        self.kind, self.solver = kind, solver
        self.solver_options = dict(solver_options or {})
        self.modes, self.scaling = prepared_modes(modes, scale)
        n, K = self.modes.n, n_certificates(kind, self.modes.n_modes)
        self._P = [cp.Variable((n, n), symmetric=True, name=f"P{k}") for k in range(K)]
        self._t = cp.Variable(name="t")
        self._delta = cp.Parameter(2, name="delta")
        self._delta2 = cp.Parameter(2, name="delta_squared")
        eye = np.eye(n)
        cons = [sum(cp.trace(P) for P in self._P) == K * n] + [P >> 0 for P in self._P]
        for i, m, e, j in lyapunov_conditions(kind, self.modes.n_modes):
            A0, Ad = self.modes.A0[m], self.modes.Ad[m]
            Pj = self._P[j]
            E = A0.T @ Pj @ A0
            if np.any(Ad):
                cross = A0.T @ Pj @ Ad
                E = E + self._delta[e] * (cross + cross.T) + self._delta2[e] * (Ad.T @ Pj @ Ad)
            M = self._P[i] - E
            cons.append(sym(M) >> self._t * eye)
        self.problem = cp.Problem(cp.Maximize(self._t), cons)

    def __call__(self, delta_min: float, delta_max: float) -> LyapunovResult:
        """Test the interval ``[delta_min, delta_max]``."""
        lo, hi = check_interval(delta_min, delta_max)
        bad = unstable_vertex(self.modes, lo, hi)
        if bad is not None:
            return LyapunovResult(NOT_CERTIFIED, self.margin, None, None, f"cvxpy/{self.solver}", "unstable_vertex",
                                  [], 0.0, (lo, hi), unstable_vertex_message(bad), 0)
        self._delta.value = np.array([lo, hi])
        self._delta2.value = np.array([lo * lo, hi * hi])
        start = time.perf_counter()
        try:
            self.problem.solve(solver=self.solver, **self.solver_options)
            status = str(self.problem.status)
        except cp.error.SolverError as exc:
            status = f"solver_error: {exc}"
        seconds = time.perf_counter() - start
        Ps = [P.value for P in self._P]
        return self.result(status, self._t.value, Ps, (lo, hi), seconds)

    def result(self, status, t, Ps, interval, seconds) -> LyapunovResult:
        """The verdict from a solver answer; the certificate is re-checked by eigvalsh."""
        iterations = getattr(getattr(self.problem, "solver_stats", None), "num_iters", None)
        name = f"cvxpy/{self.solver}"
        if any(P is None for P in Ps):
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, status, [], seconds,
                                  interval, f"solver status {status!r}: no certificate returned", iterations)
        checked = recheck(Ps, vertex_conditions(self.modes, self.kind, *interval))
        t = None if t is None else float(t)
        verdict, message = decide(status, t, checked, self.margin)
        return LyapunovResult(verdict, self.margin, t, checked, name, status, [np.array(P) for P in Ps],
                              seconds, interval, message, iterations)
