"""Is there a graph Lyapunov certificate with a given margin?  A barrier method with matrix-free Newton steps.

A *graph Lyapunov problem* has node matrices ``P_1 .. P_K`` and conditions ``(i, M, j)`` meaning
``P_i - M' P_j M > 0`` (as in :func:`~repswitch.robustness.certificate.recheck`); the dwell-time
tests of :mod:`repswitch.robustness.dwell.lyapunov` are of this form, with ``M`` a product of mode matrices along a word the
switching law can produce.  The normalised problem is the one of :mod:`repswitch.robustness.quadratic.lmi`::

    maximise t   subject to   sum_k trace(P_k) = K n,   P_k > 0,   P_k >= t I,   P_i - M' P_j M >= t I,

so that ``t`` is the margin :func:`recheck` measures (smallest eigenvalue over the mean one).

Interior point through cvxpy forms a dense KKT system (``O((K n^2)^3)``,
:mod:`repswitch.robustness.dwell.interior`).  Here the log-det barrier ``phi_mu = -t - mu sum_c log det F_c``
(``F_c`` every cone matrix above) is minimised for a decreasing ``mu`` by damped Newton steps whose
system is solved by conjugate gradients on Hessian-vector products, each of which costs six
stacked ``n x n`` products per condition (``G_c = mu F_c^-1 dF_c F_c^-1``, then ``G_c -> P_i``,
``-M G_c M' -> P_j``): the cost of a step grows like (number of conditions) x ``n^3``.  The gradients are preconditioned by the node blocks of the Hessian (one Kronecker
product ``S_k (x) S_k`` per node, inverted by two products: :meth:`Barrier.preconditioner`);
near the boundary of the feasible set the cones' inverses are large and badly conditioned, and
plain conjugate gradients then stall.  The start is strictly
feasible by construction (``t`` below every eigenvalue), the
iterates stay interior (the line search rejects any step that leaves the cone), and
:func:`recheck` of the iterate is the only thing that decides; the solver is never trusted.
The relative scale of the starting node matrices is set by a small linear programme
(:func:`scalar_weights`).

Dual bound.  On the central path the weights ``W_c = mu F_c^-1`` of the cones that contain ``t``,
normalised to unit total trace, are positive semidefinite; for every admissible ``(P, t)``,
``t <= K n max_k lambda_max(G_k)`` with ``G_k = sum_{c: i_c = k} W_c - sum_{c: j_c = k} M_c W_c M_c'``
(theorem of alternatives, as in :mod:`repswitch.robustness.quadratic.firstorder`), checked by ``eigvalsh``: when it is below the
margin no certificate of this form exists (*not certified*, proved).  Off the central path the
bound stays valid (any ``W_c >= 0`` gives it) but is loose.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from ..certificate import mean_eigenvalue, recheck
from ..linalg import sym

__all__ = ["GraphSolution", "Barrier", "solve_graph", "scalar_weights", "NEAR"]

#: A ``warm`` start violating its conditions by less than this normalised margin starts the
#: barrier just below that margin instead of one unit below (a continuation's last certificate).
NEAR = 1e-2


@dataclass
class GraphSolution:
    """Result of :func:`solve_graph`.

    Attributes
    ----------
    P : list of ndarray
        Node matrices in the coordinates of the conditions passed in.
    margin : float
        :func:`recheck` of ``P`` on the conditions (normalised smallest eigenvalue).
    dual_bound : float
        Upper bound on the best normalised margin any certificate of this form can reach (in the
        coordinates solved in).
    status : str
        ``"target"`` (margin reached), ``"infeasible"`` (dual bound below the target),
        ``"max_iter"`` (budget spent), ``"stalled"``.
    iterations : int
        Newton steps.
    seconds : float
    weights, node_weights : list of ndarray
        The central-path weights of the last iterate (``mu F^-1`` of every cone), mapped to the
        coordinates of ``conditions``: one per condition, and one per node (its cones
        ``P_k >= t I`` and ``P_k > 0`` together): a dual point, checked by
        :func:`~repswitch.robustness.refute.certificate.dual_bound` without trusting this solver.
    """

    P: list = field(repr=False)
    margin: float
    dual_bound: float
    status: str
    iterations: int
    seconds: float
    weights: list = field(default_factory=list, repr=False)
    node_weights: list = field(default_factory=list, repr=False)


class Barrier:
    """The barrier of the module docstring on ``(P_1 .. P_K, t)``: conditions (with ``t``), then nodes.

    The conditions are stacked (``M`` as one ``(C, n, n)`` array) so that every product is one
    batched ``matmul``, and node sums are products with incidence matrices.
    """

    def __init__(self, conditions, K, n):
        self.M = np.array([np.asarray(M, dtype=float) for _, M, _ in conditions])
        self.MT = np.ascontiguousarray(self.M.transpose(0, 2, 1))
        self.I = np.array([i for i, _, _ in conditions], dtype=int)
        self.J = np.array([j for _, _, j in conditions], dtype=int)
        self.K, self.n = K, n
        self.eye = np.eye(n)
        C = len(self.I)
        self.SI = np.zeros((K, C))
        self.SI[self.I, np.arange(C)] = 1.0   # node <- condition incidence (sources)
        self.SJ = np.zeros((K, C))
        self.SJ[self.J, np.arange(C)] = 1.0   # (targets)

    def cones(self, Ps, t):
        """Every cone matrix ``F`` (conditions minus ``t I``, then the nodes), one ``(C + K, n, n)`` array."""
        Ps = np.asarray(Ps)
        F = np.concatenate([Ps[self.I] - self.MT @ Ps[self.J] @ self.M - t * self.eye, Ps])
        return sym(F)

    def margin(self, Ps) -> float:
        """:func:`recheck` of ``Ps`` (batched ``eigvalsh``)."""
        Ps = np.asarray(Ps)
        scale = float(np.trace(Ps, axis1=1, axis2=2).sum()) / (self.K * self.n)
        if not (scale > 0 and np.all(np.isfinite(Ps))):
            return -np.inf
        return float(np.linalg.eigvalsh(self.cones(Ps, 0.0))[:, 0].min()) / scale

    def inverses(self, Ps, t):
        F = self.cones(Ps, t)
        try:
            L = np.linalg.cholesky(F)
        except np.linalg.LinAlgError:
            return None
        Li = np.linalg.inv(L)
        return Li.transpose(0, 2, 1) @ Li

    def value(self, Ps, t, mu):
        try:
            L = np.linalg.cholesky(self.cones(Ps, t))
        except np.linalg.LinAlgError:
            return np.inf
        d = np.diagonal(L, axis1=1, axis2=2)
        if not np.all(d > 0):
            return np.inf
        return -t - mu * 2.0 * float(np.sum(np.log(d)))

    def _scatter(self, Wc, Wk):
        """``sum_{c: i_c = k} W_c - sum_{c: j_c = k} M_c W_c M_c' + W_k`` for every node ``k``."""
        n, C = self.n, len(self.I)
        return Wk + (self.SI @ Wc.reshape(C, n * n) - self.SJ @ (self.M @ Wc @ self.MT).reshape(C, n * n)).reshape(
            self.K, n, n)

    def gradient(self, invs, mu):
        nc = len(self.I)
        G = -mu * self._scatter(invs[:nc], invs[nc:])
        gt = -1.0 + mu * float(np.trace(invs[:nc], axis1=1, axis2=2).sum())
        return G, gt

    def hess(self, invs, mu, V, tau):
        V = np.asarray(V)
        nc = len(self.I)
        dF = np.concatenate([V[self.I] - self.MT @ V[self.J] @ self.M - tau * self.eye, V])
        Gc = mu * (invs @ dF @ invs)
        H = self._scatter(Gc[:nc], Gc[nc:])
        return sym(H), -float(np.trace(Gc[:nc], axis1=1, axis2=2).sum())

    def preconditioner(self, invs, mu):
        """The inverse of the block-diagonal majorant of the Hessian (module docstring), as a function.

        The Hessian's block of node ``k`` is ``X -> mu sum_a W_a X W_a`` (plus cross terms of the
        self-loops), the ``W_a`` being ``F_c^-1`` of the conditions leaving ``k``, ``M_c F_c^-1 M_c'``
        of those entering it, and the node cones' inverses.  With ``S_k = sum_a W_a``,
        ``sum_a W_a (x) W_a <= S_k (x) S_k <= m sum_a W_a (x) W_a`` (``m`` terms; the cross
        products ``W_a (x) W_b`` are positive semidefinite), so ``X -> S_k^-1 X S_k^-1 / mu`` is
        exact up to a factor ``m`` on the block-diagonal part, at two ``n x n`` products a node.
        ``t``: the inverse of its diagonal entry ``mu sum_c trace(F_c^-2)``.
        """
        nc, n = len(self.I), self.n
        Wc = invs[:nc]
        S = invs[nc:] + (self.SI @ Wc.reshape(nc, n * n) + self.SJ @ (self.M @ Wc @ self.MT).reshape(nc, n * n)
                         ).reshape(self.K, n, n)
        Sinv = np.linalg.inv(sym(S))
        Sinv = sym(Sinv)
        htt = mu * float(np.einsum("kij,kji->", Wc, Wc))
        return lambda R, rt: (self.project(Sinv @ R @ Sinv / mu), rt / htt)

    def project(self, V):
        """Remove the component that changes ``sum_k trace(P_k)``."""
        V = np.asarray(V)
        s = float(np.trace(V, axis1=1, axis2=2).sum()) / (self.K * self.n)
        return V - s * self.eye

    def dual_bound(self, invs, mu):
        """``K n max_k lambda_max(G_k)`` with the central-path weights of the ``t`` cones (module docstring).

        Only the cones that contain ``t`` (the conditions, among them ``P_k >= t I``) enter: for any
        admissible point ``t sum_c trace W_c <= sum_c <W_c, F_c(P)> = sum_k <G_k, P_k>``.
        """
        nc = len(self.I)
        W = invs[:nc]
        total = float(np.trace(W, axis1=1, axis2=2).sum())
        if not total > 0:
            return np.inf
        G = self._scatter(W, np.zeros((self.K, self.n, self.n))) / total
        G = sym(G)
        return float(self.K * self.n * max(np.linalg.eigvalsh(G)[:, -1].max(), 0.0))


def _dot(A, B, a, b):
    return float(np.vdot(np.asarray(A), np.asarray(B))) + a * b


def _cg(barrier, invs, mu, g, gt, iters, tol=1e-6, block_jacobi: bool = True):
    """Approximate Newton direction ``H d = -g`` (projected) by conjugate gradients, preconditioned
    by :meth:`Barrier.preconditioner` (``block_jacobi``)."""
    prec = barrier.preconditioner(invs, mu) if block_jacobi else (lambda R, rt: (R, rt))
    r = barrier.project(-np.asarray(g))
    rt = -gt
    d = np.zeros_like(r)
    dt = 0.0
    z, zt = prec(r, rt)
    p, pt = z.copy(), zt
    rz = _dot(r, z, rt, zt)
    r0 = _dot(r, r, rt, rt)
    for _ in range(iters):
        Hp, Hpt = barrier.hess(invs, mu, p, pt)
        Hp = barrier.project(Hp)
        pHp = _dot(p, Hp, pt, Hpt)
        if not (pHp > 0 and rz > 0):
            break
        alpha = rz / pHp
        d = d + alpha * p
        dt += alpha * pt
        r = r - alpha * Hp
        rt -= alpha * Hpt
        if _dot(r, r, rt, rt) <= tol * tol * r0:
            break
        z, zt = prec(r, rt)
        rz_new = _dot(r, z, rt, zt)
        p = z + (rz_new / rz) * p
        pt = zt + (rz_new / rz) * pt
        rz = rz_new
    if _dot(d, d, dt, dt) == 0.0:  # no curvature information: steepest descent
        d, dt = r, rt
    return d, dt


def scalar_weights(conditions, Ps):
    """Best positive scalars ``a_k`` for fixed node matrices: maximise the worst ``log`` slack.

    Condition ``(i, M, j)`` holds for ``a_i P_i`` and ``a_j P_j`` iff
    ``log a_j - log a_i < -log lambda_max(M' P_j M, P_i)``: a linear programme in ``y = log a``
    (a potential on the graph, ``|y_k| <= 8``), solved by :func:`scipy.optimize.linprog`.
    Returns ``a`` (mean ``log a`` zero) and the optimal worst slack ``theta`` (``> 0``: the scaled
    matrices are already a certificate).
    """
    K = len(Ps)
    rows, rhs = [], []
    for i, M, j in conditions:
        lam = scipy.linalg.eigh(sym(M.T @ Ps[j] @ M), sym(Ps[i]), eigvals_only=True)[-1]
        row = np.zeros(K + 1)
        row[j] += 1.0
        row[i] -= 1.0
        row[K] = 1.0  # y_j - y_i + theta <= -log lambda
        rows.append(row)
        rhs.append(-np.log(max(lam, 1e-300)))
    A_eq = np.zeros((1, K + 1))
    A_eq[0, :K] = 1.0
    c = np.zeros(K + 1)
    c[K] = -1.0
    bounds = [(-8.0, 8.0)] * K + [(None, 50.0)]
    res = scipy.optimize.linprog(c, A_ub=np.array(rows), b_ub=np.array(rhs), A_eq=A_eq, b_eq=[0.0],
                                 bounds=bounds, method="highs")
    if res.status != 0:
        return np.ones(K), -np.inf
    return np.exp(res.x[:K]), float(res.x[K])


def solve_graph(conditions, K: int, n: int, starts=None, target: float = 1e-6, max_newton: int = 120,
                cg_iters: int = 60, mu_factor: float = 0.3, stop_on_target: bool = True,
                polish: int = 0, precondition: bool | None = None, warm: bool = False,
                block_jacobi: bool = True, verbose: bool = False) -> GraphSolution:
    """Maximise the normalised margin of a graph Lyapunov problem (module docstring).

    Parameters
    ----------
    conditions : list of (i, M, j)
        ``P_i - M' P_j M > 0``.
    K, n : int
        Number of node matrices and state dimension.
    starts : list of (n, n) arrays, optional
        Positive definite starting node matrices (e.g. the previous certificate of a
        continuation), rescaled relative to each other by :func:`scalar_weights`.
    target : float
        Normalised margin at which to stop (``stop_on_target``) and below which the dual bound
        proves infeasibility.
    max_newton : int
        Budget of Newton steps.
    cg_iters : int
        Conjugate-gradient iterations per Newton step.
    mu_factor : float
        Reduction of the barrier parameter after each centred step.
    stop_on_target : bool
        Stop once the target is reached (after ``polish`` more steps).
    polish : int
        Newton steps to continue after the target is reached (a larger margin: larger pieces
        in :func:`~repswitch.robustness.dwell.continuation.constant_interval`).
    precondition : bool, optional
        Solve in the coordinates in which the starts are ``I`` (well conditioned from rough
        starts such as Lyapunov functions of the modes); without it the margin is maximised in
        the coordinates of ``conditions``, the ones it is reported in (what a continuation
        needs: warm starts then keep their margin).  Default ``True`` without ``starts``.
    warm : bool
        If the (rescaled) starts already satisfy every condition with margin ``t0 > 0``, start
        at ``t = t0 / 2`` with the barrier parameter at the same scale (``t0 / 2`` over the cone
        dimension) instead of ``t = t0 - 1`` (a path from far inside, which from a certificate
        near the boundary of the feasible set can end below it), and
        keep the start as the best point so far.  For a start known to be a certificate (e.g.
        of (16), :meth:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest.seed`).  If they violate the conditions by less
        than :data:`NEAR` (margin ``t0 <= 0``, e.g. the last certificate of a continuation at the
        next ``delta``), start at ``t = 3 t0`` with the barrier parameter at the scale ``2 |t0|``
        (a continuation then needs a few Newton steps per ``delta``).
    block_jacobi : bool
        Precondition the conjugate gradients by the node blocks of the Hessian
        (:meth:`Barrier.preconditioner`): near the boundary of the certified set it reaches
        margins that unpreconditioned conjugate gradients do not within the Newton budget.
    verbose : bool
        Print one line per Newton step.

    Returns
    -------
    GraphSolution
        ``P`` in the coordinates of ``conditions``; ``margin`` by :func:`recheck`.
    """
    start = time.perf_counter()
    if precondition is None:
        precondition = starts is None
    if starts is None:
        starts = [np.eye(n)] * K
    starts = [sym(np.asarray(P0, dtype=float)) for P0 in starts]
    if len(starts) != K:
        raise ValueError(f"starts must hold K = {K} matrices, got {len(starts)}")
    if K > 1:  # relative scales of the starting matrices: the best scalar multiples (an LP)
        a, _ = scalar_weights(conditions, starts)
        starts = [w * P0 for w, P0 in zip(a, starts)]
    total = mean_eigenvalue(starts)
    starts = [P0 / total for P0 in starts]
    if precondition:  # solve in the coordinates in which the starts are I (per node)
        scal = []
        for P0 in starts:
            w, V = np.linalg.eigh(P0)
            if not w[0] > 0:
                raise ValueError("starting node matrices must be positive definite")
            scal.append(((V * np.sqrt(w)) @ V.T, (V / np.sqrt(w)) @ V.T))
        conds = [(i, scal[j][0] @ M @ scal[i][1], j) for i, M, j in conditions]
        P_init = np.array([np.eye(n) for _ in range(K)])
    else:  # start at the given matrices, in the coordinates of the conditions (margins measured there)
        if any(np.linalg.eigvalsh(P0)[0] <= 0 for P0 in starts):
            raise ValueError("starting node matrices must be positive definite")
        scal = [(np.eye(n), np.eye(n))] * K
        conds = [(i, np.asarray(M, dtype=float), j) for i, M, j in conditions]
        P_init = np.array(starts)
    # P_k >= t I as conditions with M = 0 (so that the margin is recheck's), P_k > 0 as node cones
    bar = Barrier(conds + [(k, np.zeros((n, n)), k) for k in range(K)], K, n)
    Ps = P_init
    t0 = float(np.linalg.eigvalsh(bar.cones(Ps, 0.0)[:len(conds)])[:, 0].min())
    n_cones = len(conds) + 2 * K
    best_P, best_margin, dual, best_t = Ps, -np.inf, np.inf, -np.inf
    if warm and t0 > 0:  # a certificate: start on its central path, at the scale of its own margin
        t = 0.5 * t0
        mu = 0.5 * t0 / (n_cones * n)
        best_margin = bar.margin(Ps)
    elif warm and t0 > -NEAR:  # nearly one (the last certificate of a continuation): just below its margin
        t = 3.0 * t0 if t0 < 0 else -1e-9
        mu = (t0 - t) / (n_cones * n)
    else:
        t = min(t0 - 1.0, 0.5)
        mu = max(1.0, abs(t)) / (n_cones * n)  # starts normalised to mean eigenvalue 1: unit scale
    status, it, last_dual, reached = "max_iter", 0, -10, None
    while it < max_newton:
        invs = bar.inverses(Ps, t)
        if invs is None:  # cannot happen (the line search keeps the iterate interior): stop safely
            status = "stalled"
            break
        g, gt = bar.gradient(invs, mu)
        d, dt = _cg(bar, invs, mu, g, gt, cg_iters, block_jacobi=block_jacobi)
        slope = _dot(g, d, gt, dt)
        if slope >= 0:  # CG gave no descent direction: projected steepest descent
            d, dt = bar.project(-np.asarray(g)), -gt
            slope = _dot(g, d, gt, dt)
        f0 = bar.value(Ps, t, mu)
        step, accepted = 1.0, False
        for _ in range(40):  # backtracking inside the cone (value = inf outside)
            Pn = Ps + step * d
            tn = t + step * dt
            fn = bar.value(Pn, tn, mu)
            if np.isfinite(fn) and fn <= f0 + 0.25 * step * slope:
                accepted = True
                break
            step *= 0.5
        it += 1
        if accepted:
            Ps, t = sym(Pn), tn
        if verbose:
            print(f"  newton {it:4d} t {t:+.3e} mu {mu:.2e} step {step:.3g} decrement {-slope:.2e}")
        if t > best_t:  # t is a lower bound on every cone's eigenvalues: measure when it improved
            best_t = t
            margin = bar.margin(Ps)
            if margin > best_margin:
                best_P, best_margin = Ps.copy(), margin
            if stop_on_target and best_margin >= target and reached is None:
                reached = it
        if reached is not None and it - reached >= polish:
            status = "target"
            break
        if -slope < 0.1 * mu * n_cones or not accepted:  # (approximately) centred: reduce mu
            if it - last_dual >= 10:
                invs = bar.inverses(Ps, t)
                if invs is not None:
                    dual = min(dual, bar.dual_bound(invs, mu))
                    last_dual = it
                if dual < target:
                    status = "infeasible"
                    break
            mu *= mu_factor
            if mu < 1e-16:
                status = "stalled"
                break
    margin = bar.margin(Ps)
    if margin > best_margin:
        best_P, best_margin = Ps.copy(), margin
    if status == "max_iter" and best_margin >= target:
        status = "target"
    P_out = [scal[k][0].T @ best_P[k] @ scal[k][0] for k in range(K)]
    weights, node_weights = _weights(bar, Ps, t, mu, conditions, scal, K)
    return GraphSolution(P_out, recheck(P_out, conditions), dual, status, it, time.perf_counter() - start,
                         weights, node_weights)


def _weights(bar, Ps, t, mu, conditions, scal, K):
    """``mu F^-1`` of the last iterate in the coordinates of ``conditions`` (see :class:`GraphSolution`).

    A cone of node ``k`` is ``R_k^-1 F R_k^-1`` in the solved coordinates (``R_k = scal[k][0]``, the
    square root of the start), so its weight there, ``W``, is ``R_k^-1 W R_k^-1`` here.
    """
    invs = bar.inverses(Ps, t)
    if invs is None:
        return [], []
    nc = len(conditions)
    Rinv = [np.linalg.inv(scal[k][0]) for k in range(K)]
    back = lambda k, W: Rinv[k] @ (mu * W) @ Rinv[k].T  # noqa: E731
    weights = [back(i, invs[c]) for c, (i, _, _) in enumerate(conditions)]
    node_weights = [back(k, invs[nc + k] + invs[nc + K + k]) for k in range(K)]
    return weights, node_weights
