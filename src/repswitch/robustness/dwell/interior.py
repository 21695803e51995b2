"""Is there a graph Lyapunov certificate?  The problem of :mod:`repswitch.robustness.dwell.barrier` by interior point
(cvxpy and Clarabel), for small loops.

Same normalised problem as :func:`~repswitch.robustness.dwell.barrier.solve_graph`::

    maximise t   subject to   sum_k trace(P_k) = K n,   P_k >= t I,   P_i - M' P_j M >= t I,

as a semidefinite programme on the ``K n (n + 1) / 2`` entries of the node matrices.  Its
Newton systems are dense (each condition couples every entry of ``P_i`` and ``P_j``), so the cost
grows like ``(K n^2)^3`` (:func:`interior_fits` bounds the size: the Geromel-Colaneri graph up
to ``N = 26``).  Where it applies it is more accurate than the barrier method near the boundary
of the certified set, which is what :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest` uses it for (``interior=True``).

Nothing the solver returns is trusted: the margin is :func:`~repswitch.robustness.certificate.recheck` of the node
matrices, and the dual bound is :func:`~repswitch.robustness.refute.certificate.dual_bound` of the solver's dual matrices
(projected onto the positive semidefinite cone, which keeps the bound valid), evaluated by
``eigvalsh`` with its rounding floor added.  Near the boundary Clarabel ends ``optimal_inaccurate``
and its dual matrices are loose (a checked dual bound above zero where the best primal margin is
below), so beyond the graph's reach it certifies nothing and refutes nothing.
"""
from __future__ import annotations

import time
import warnings

import cvxpy as cp
import numpy as np

from ..certificate import recheck
from ..linalg import sym
from .barrier import GraphSolution
from ..refute.certificate import dual_bound

__all__ = ["solve_graph_interior", "interior_fits", "INTERIOR_MAX_UNKNOWNS", "INTERIOR_MAX_CONDITIONS"]

#: Largest number of unknowns ``K n (n + 1) / 2`` solved by interior point (``N = 15``, gc: 1640).
INTERIOR_MAX_UNKNOWNS = 4000

#: Largest number of conditions solved by interior point (the dense Newton system grows with them).
INTERIOR_MAX_CONDITIONS = 16


def interior_fits(K: int, n: int, conditions: int) -> bool:
    """Whether a problem of ``K`` nodes of order ``n`` with ``conditions`` conditions is small
    enough for :func:`solve_graph_interior` (:data:`INTERIOR_MAX_UNKNOWNS`,
    :data:`INTERIOR_MAX_CONDITIONS`)."""
    return K * n * (n + 1) // 2 <= INTERIOR_MAX_UNKNOWNS and conditions <= INTERIOR_MAX_CONDITIONS


def _psd_duals(constraints) -> list:
    """The dual matrices of ``constraints`` projected onto the positive semidefinite cone, or ``[]``
    if the solver returned none."""
    if any(c.dual_value is None for c in constraints):
        return []
    out = []
    for c in constraints:
        W = np.asarray(c.dual_value, dtype=float)
        lam, V = np.linalg.eigh(sym(W))
        out.append((V * np.maximum(lam, 0.0)) @ V.T)
    return out


def solve_graph_interior(conditions, K: int, n: int, solver: str = "CLARABEL") -> GraphSolution:
    """Maximise the normalised margin of a graph Lyapunov problem by interior point (module docstring).

    Parameters
    ----------
    conditions : list of (i, M, j)
        ``P_i - M' P_j M > 0``, nodes ``0 .. K-1``.
    K, n : int
        Number of node matrices and state dimension.
    solver : str
        cvxpy conic solver.

    Returns
    -------
    GraphSolution
        ``status`` is the solver's (``"solver_error"`` if it failed); ``margin`` is
        :func:`recheck` of ``P`` (``-inf`` without a solution); ``dual_bound`` is the checked bound
        plus its rounding floor (``inf`` without dual matrices); ``iterations`` the solver's.
    """
    conditions = list(conditions)
    if not interior_fits(K, n, len(conditions)):
        raise ValueError(f"the problem is too large for interior point: {K} nodes of order {n} "
                         f"({K * n * (n + 1) // 2} unknowns, at most {INTERIOR_MAX_UNKNOWNS}) and "
                         f"{len(conditions)} conditions (at most {INTERIOR_MAX_CONDITIONS})")
    start = time.perf_counter()
    eye = np.eye(n)
    P = [cp.Variable((n, n), symmetric=True) for _ in range(K)]
    t = cp.Variable()
    nodes = [Pk - t * eye >> 0 for Pk in P]
    conds = []
    for i, M, j in conditions:
        M = np.asarray(M, dtype=float)
        E = P[i] - M.T @ P[j] @ M
        conds.append(sym(E) - t * eye >> 0)
    problem = cp.Problem(cp.Maximize(t), [sum(cp.trace(Pk) for Pk in P) == K * n] + nodes + conds)
    try:
        with warnings.catch_warnings():  # an inaccurate solution is reported by its status and re-checked
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver)
    except cp.error.SolverError:
        return GraphSolution([eye] * K, -np.inf, np.inf, "solver_error", 0, time.perf_counter() - start)
    status = str(problem.status)
    iterations = int(getattr(problem.solver_stats, "num_iters", 0) or 0)
    if any(Pk.value is None for Pk in P):
        return GraphSolution([eye] * K, -np.inf, np.inf, status, iterations, time.perf_counter() - start)
    Ps = [sym(Pk.value) for Pk in P]
    weights, node_weights = _psd_duals(conds), _psd_duals(nodes)
    bound = np.inf
    if weights and node_weights:
        try:
            check = dual_bound(conditions, K, weights, node_weights)
            bound = check.bound + check.floor
        except ValueError:  # all-zero weights prove nothing
            bound = np.inf
    return GraphSolution(Ps, recheck(Ps, conditions), bound, status, iterations, time.perf_counter() - start,
                         weights, node_weights)
