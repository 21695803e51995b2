"""Is there a certificate of a graph with thousands of edges?  Constraint generation, checked on every edge.

The cycle-boundary graph of :func:`~repswitch.robustness.dwell.graphs.cycles_graph` has one condition (D1) per cycle
``(a, b)`` of the switching law up to long runs: tens of thousands of conditions, of which only
a few dozen are active at the optimum.  Solving them all at once is out of reach; here

1. the node matrices are solved for an *active* subset of the edges by
   :func:`~repswitch.robustness.dwell.barrier.solve_graph` (margin maximised, warm-started from the last round);
2. every edge of the graph is evaluated, its product ``M_w`` rebuilt from the mode matrices,
   its margin ``lambda_min(P_i - M_w' P_j M_w)`` computed by ``eigvalsh``
   (:func:`edge_margins`, batched);
3. the worst edges below the floor are added (at most ``add`` per round, one per neighbourhood of
   run lengths) and the solve repeats.

It stops when every edge passes (a certificate: the check of step 2 on every edge is the same
quantity as :func:`~repswitch.robustness.certificate.recheck`, with the rounding floor of
:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor` bounded through Frobenius norms, which only raises it), when the
solve on the active subset has a checked dual bound below the margin (no certificate of this
graph exists: dropping conditions only enlarges the feasible set), or after ``rounds`` rounds
(undecided).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..._validate import check_int
from ..certificate import mean_eigenvalue
from ..linalg import sym
from .barrier import GraphSolution, solve_graph

__all__ = ["edge_margins", "solve_lazy", "LazySolution"]

#: Edges evaluated per batch (memory: ``batch n^2`` doubles per array).
BATCH = 2048


def edge_margins(Ps, words, edges) -> tuple[np.ndarray, float, float]:
    """Margins of every edge and the certificate's normalisation and rounding floor.

    Parameters
    ----------
    Ps : sequence of (n, n) arrays
        Node matrices.
    words : callable
        ``runs -> M_w`` (e.g. :meth:`~repswitch.robustness.dwell.lyapunov.Powers.word` at the frozen ``delta``).
    edges : sequence of Edge

    Returns
    -------
    margins : ndarray
        ``lambda_min(P_i - M_w' P_j M_w) / s`` per edge, ``s`` the mean eigenvalue of the node
        matrices (as :func:`~repswitch.robustness.certificate.recheck`).
    nodes : float
        ``min_k lambda_min(P_k) / s``.
    floor : float
        ``4 n eps max(||P_i||_2 + ||M_w||_F^2 ||P_j||_2) / s`` (:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`
        with the Frobenius norm, an upper bound of the spectral one).
    """
    Ps = [sym(np.asarray(P, dtype=float)) for P in Ps]
    n = Ps[0].shape[0]
    scale = mean_eigenvalue(Ps)
    if not (scale > 0 and all(np.all(np.isfinite(P)) for P in Ps)):
        return np.full(len(edges), -np.inf), -np.inf, np.inf
    norms = np.array([np.linalg.norm(P, 2) for P in Ps])
    nodes = min(float(np.linalg.eigvalsh(P)[0]) for P in Ps) / scale
    out = np.empty(len(edges))
    worst = float(norms.max())
    P_stack = np.array(Ps)
    for lo in range(0, len(edges), BATCH):
        chunk = edges[lo:lo + BATCH]
        M = np.array([words(e.runs) for e in chunk])
        src = np.array([e.source for e in chunk])
        dst = np.array([e.target for e in chunk])
        F = P_stack[src] - np.swapaxes(M, 1, 2) @ P_stack[dst] @ M
        out[lo:lo + len(chunk)] = np.linalg.eigvalsh(sym(F))[:, 0] / scale
        fro = np.einsum("kij,kij->k", M, M)
        worst = max(worst, float(np.max(norms[src] + fro * norms[dst])))
    return out, nodes, float(4.0 * n * np.finfo(float).eps * worst / scale)


@dataclass
class LazySolution(GraphSolution):
    """A :class:`~repswitch.robustness.dwell.barrier.GraphSolution` on the whole graph: ``margin`` is the smallest checked
    margin over every edge and node, ``floor`` the rounding floor, ``active`` the edges solved for,
    ``rounds`` the solves made."""

    floor: float = np.inf
    active: list = field(default_factory=list, repr=False)
    rounds: int = 0


def _result(sol: GraphSolution, status: str, margin: float, floor: float, active, r: int, start: float):
    return LazySolution(sol.P, margin, sol.dual_bound, status, sol.iterations, time.perf_counter() - start,
                        sol.weights, sol.node_weights, floor, list(active), r)


def _key(e):
    return (e.source, e.target, tuple(m for m, _ in e.runs))


def _pick(margins, edges, active, floor: float, add: int, spacing: int) -> list:
    """Up to ``add`` worst edges below ``floor`` not yet active, at most one per neighbourhood
    (same nodes and modes, run lengths within ``spacing`` in total)."""
    chosen = []
    for k in np.argsort(margins):
        if margins[k] >= floor or len(chosen) >= add:
            break
        e = edges[k]
        if e in active:
            continue
        if not any(_key(c) == _key(e) and sum(abs(x - y) for (_, x), (_, y) in zip(c.runs, e.runs)) <= spacing
                   for c in chosen):
            chosen.append(e)
    return chosen


def _initial(edges, first: int) -> list:
    """The single-run edges (tails) and the ``first`` shortest cycles: a start that bounds every node."""
    single = [e for e in edges if len(e.runs) == 1]
    multi = sorted((e for e in edges if len(e.runs) > 1), key=lambda e: e.length)
    return single + multi[:first]


def solve_lazy(edges, words, K: int, n: int, margin: float, starts=None, active=None, rounds: int = 40,
               add: int = 6, spacing: int = 6, first: int = 4, max_newton: int = 60,
               warm: bool = False, deadline: float | None = None) -> LazySolution:
    """Constraint generation for ``P_i - M_w' P_j M_w > 0`` on every edge (module docstring).

    Parameters
    ----------
    edges : sequence of Edge
    words : callable
        ``runs -> M_w`` at the frozen ``delta``.
    K, n : int
        Number of node matrices and state dimension.
    margin : float
        Normalised margin every edge must reach (the rounding floor is enforced on top).
    starts : list of (n, n) arrays, optional
        Node matrices to start the first solve from (e.g. the last certificate).
    active : sequence of Edge, optional
        The first active set (e.g. the last certificate's, in a continuation); default: the
        single-run edges and the ``first`` shortest cycles.
    rounds : int
        Largest number of solves.
    add : int
        Largest number of edges added per round.
    spacing : int
        Edges with the same nodes and modes and run lengths within ``spacing`` of an added one are
        not added in the same round (the violations come in ridges along ``a`` or ``b``).
    first : int
        Shortest cycles in the first active set.
    max_newton : int
        Newton steps per solve (:func:`~repswitch.robustness.dwell.barrier.solve_graph`, margin maximised).
    warm : bool
        ``starts`` is a certificate of the active set (``warm`` of :func:`~repswitch.robustness.dwell.barrier.solve_graph`).
    deadline : float, optional
        A ``time.perf_counter()`` value after which no further round starts (status
        ``"time_limit"``): near the boundary of the certified set the active set grows round after
        round.

    Returns
    -------
    LazySolution
        ``status``: ``"certified"`` (every edge and node at or above ``max(margin, floor)``),
        ``"infeasible"`` (the checked dual bound of an active subset is below ``margin``), else the
        last solve's status.
    """
    edges = list(edges)
    rounds = check_int(rounds, "rounds", minimum=1)
    add = check_int(add, "add", minimum=1)
    start = time.perf_counter()
    active = _initial(edges, check_int(first, "first", minimum=0)) if active is None else list(active)
    Ms = {}
    for r in range(1, rounds + 1):
        for e in active:
            if e not in Ms:
                Ms[e] = words(e.runs)
        sol = solve_graph([(e.source, Ms[e], e.target) for e in active], K, n, starts=starts, target=margin,
                          max_newton=max_newton, stop_on_target=False, warm=warm and r == 1)
        if sol.dual_bound < margin:
            return _result(sol, "infeasible", min(sol.margin, 0.0), np.inf, active, r, start)
        if sol.margin > 0:
            starts = sol.P
        margins, nodes, floor = edge_margins(sol.P, words, edges)
        worst = min(float(margins.min()), nodes)
        need = max(margin, floor)
        if worst >= need:
            return _result(sol, "certified", worst, floor, active, r, start)
        new = _pick(margins, edges, set(active), need, add, spacing)
        if not new:  # only active edges fail: the solve on them did not reach the margin
            return _result(sol, sol.status, worst, floor, active, r, start)
        active = active + new
        if deadline is not None and time.perf_counter() > deadline:
            return _result(sol, "time_limit", worst, floor, active, r, start)
    return _result(sol, sol.status, worst, floor, active, rounds, start)
