"""Do two frozen dwell certificates, interpolated, certify every constant ``delta`` between them?

The Taylor bounds of :func:`segment_margins` and the bisection of :func:`cover_segment` answer it;
:func:`~repswitch.robustness.dwell.continuation.path_interval` walks a side by such intervals.

A frozen certificate (D1) proves one ``delta``.  For a *constant* unknown ``delta`` (the
Jacobian error is a constant of the set-up) each ``delta`` may have its own matrices.  Between two
frozen certificates ``P^a`` at ``delta_a`` and ``P^b`` at ``delta_b`` of the same graph, take the
interpolation

    ``P_k(delta) = P^a_k + (delta - delta_a) P1_k``,  ``P1_k = (P^b_k - P^a_k) / (delta_b - delta_a)``,

and prove ``F_e(delta) = P_i(delta) - M_w(delta)' P_j(delta) M_w(delta) > 0`` for every edge
``e = (i, w, j)`` and every ``delta`` of ``[delta_a, delta_b]``, by segments ``[g - s, g + s]``:

* Taylor at ``g``: ``F(g + t) = F(g) + t F'(g) + R``, ``||R|| <= t^2 / 2 sup ||F''||`` on the
  segment; ``lambda_min(F(g) + t F'(g))`` is concave in ``t``, so for ``|t| <= s``

      ``lambda_min F(g + t) >= min(lambda_min(F(g) + s F'(g)), lambda_min(F(g) - s F'(g))) - s^2 B / 2``;

  ``F(g)`` and ``F'(g) = P1_i - M1' P_j M - M' P_j M1 - M' P1_j M`` are exact (``M1 = dM/d delta``
  by the product rule along the word).
* Each edge is bounded in the frame ``W = P_i(g)^(-1/2)``, ``V = P_j(g)^(1/2)``: ``W F W > l I``
  implies ``F > l P_i(g)``, and there the products of the word are near contractions (in the
  coordinates of the test they need not be, and the bound ``B`` below would be far larger).  With ``Z_r = V M^(r) W``,
  ``Pi = W_j P1_j W_j`` and ``P_j(g + t) = V (I + t Pi) V``,
  ``||W F'' W|| <= (1 + s ||Pi||) (2 zeta2 zeta0 + 2 zeta1^2) + 4 ||Pi|| zeta1 zeta0 = B``,
  ``zeta_r >= sup ||Z_r||`` on the segment.
* The word is a product of ``L`` factors ``A_m(g + t) = A_m(g) + t D_m`` (the modes are affine in
  ``delta``, ``D_m = B_m C_m'`` of low rank): ``M(g + t) = sum_k t^k T_k``, ``T_0 = M``,
  ``T_1 = M1``, ``T_2 = M2 / 2`` exact at ``g``, and for ``k >= 3`` ``T_k`` is a sum over
  positions ``t_1 < .. < t_k`` of the derivative factors, so
  ``||V T_k W|| <= lam' H^(k-1) rho`` with the norms ``lam_t = ||V (factors after t) B||``,
  ``rho_t = ||C' (factors before t) W||``, ``H_uv = ||C' (factors between v and u) B||``
  (strictly lower triangular, non-negative); the series in ``s`` are summed in closed form
  with ``(I - s H)^-1`` (:meth:`NormTables.tails`).  Hence
  ``zeta_r <= sum_{k <= 2} k! / (k - r)! s^(k - r) ||V T_k W|| + (the tail, k >= 3)``.
* Nodes: ``P_k(delta)`` is affine, ``lambda_min`` concave: positive on the interval iff at its
  ends (both frozen certificates).

Every norm is a spectral norm from an SVD, inflated by :data:`NORM_SLACK`; the eigenvalues carry
the rounding floor of :func:`~repswitch.robustness.dwell.lazy.edge_margins` (widened by the ``s F'`` term).  A segment
that fails on some edges is halved and only those edges are checked again (a bound on a segment
holds on its halves).  What it covers: **every constant ``delta``** of the interval, each with
its own certificate ``P(delta)``; not a ``delta`` that varies in time.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..certificate import MIN_MARGIN, mean_eigenvalue
from ..linalg import low_rank, sym

__all__ = ["NORM_SLACK", "Derivatives", "NormTables", "segment_margins", "cover_segment"]

#: Relative inflation of computed spectral norms (an SVD's rounding) so that the bounds stay upper bounds.
NORM_SLACK = 1e-10


def _norms(X):
    """Spectral norms of a stack, slightly inflated (upper bounds)."""
    return np.linalg.norm(X, 2, axis=(-2, -1)) * (1.0 + NORM_SLACK)


class Derivatives:
    """``A^k``, ``d/dt (A + tD)^k`` and ``d^2/dt^2 (A + tD)^k`` at ``t = 0``, ``k = 0..kmax``, per mode."""

    def __init__(self, mats, Ds, kmax: int):
        n = mats[0].shape[0]
        self.X = []
        for A, D in zip(mats, Ds):
            X = np.empty((3, kmax + 1, n, n))
            X[0, 0], X[1, 0], X[2, 0] = np.eye(n), 0.0, 0.0
            for k in range(1, kmax + 1):
                X[0, k] = A @ X[0, k - 1]
                X[1, k] = A @ X[1, k - 1] + D @ X[0, k - 1]
                X[2, k] = A @ X[2, k - 1] + 2.0 * (D @ X[1, k - 1])
            self.X.append(X)

    def word(self, runs):
        """``(M, M1, M2)`` of the word (runs applied in order), by the product rule."""
        n = self.X[0].shape[-1]
        M, M1, M2 = np.eye(n), np.zeros((n, n)), np.zeros((n, n))
        for m, k in runs:
            Y, Y1, Y2 = self.X[m][:, k]
            M, M1, M2 = Y @ M, Y1 @ M + Y @ M1, Y2 @ M + 2.0 * (Y1 @ M1) + Y @ M2
        return M, M1, M2


def _run_limits(edges) -> tuple[int, int]:
    """Longest open and closed run of any edge's word; every word must be one run or an open run
    then a closed one (as in every graph of :mod:`repswitch.robustness.dwell.graphs` but the clock graph's single steps)."""
    longest = [0, 0]
    for e in edges:
        modes = tuple(m for m, _ in e.runs)
        if modes not in ((0,), (1,), (0, 1)):
            raise ValueError(f"each word must be one run or an open run then a closed one, got {e.runs!r}")
        for m, k in e.runs:
            longest[m] = max(longest[m], k)
    return longest[0], longest[1]


def _open_closed(runs) -> tuple[int, int]:
    """``(a, b)`` of a word ``A_2^b A_1^a`` (one run: the other length is 0)."""
    a = sum(k for m, k in runs if m == 0)
    return a, sum(k for _, k in runs) - a


def _root(P, power):
    w, U = np.linalg.eigh(sym(P))
    return (U * w ** power) @ U.T


class NormTables:
    """Norms of the products between two ``delta``-derivatives of a word (``D_m = B_m C_m'``), at one centre.

    ``g11[q] = ||C_1' A_1^q B_1||``, ``g22[p] = ||C_2' A_2^p B_2||``, ``g21[p, q] =
    ||C_2' A_2^p A_1^q B_1||``; per node ``k`` (``V_k = P_k^(1/2)``, ``W_k = P_k^(-1/2)``): the left
    ends ``lo[k][p, q] = ||V_k A_2^p A_1^q B_1||``, ``lc[k][p] = ||V_k A_2^p B_2||`` and the right
    ends ``ro[k][q] = ||C_1' A_1^q W_k||``, ``rc[k][p, q] = ||C_2' A_2^p A_1^q W_k||``.
    """

    def __init__(self, der, factors, V, W, qmax, pmax):
        (B1, C1), (B2, C2) = factors
        X1, X2 = der.X[0][0, :qmax + 1], der.X[1][0, :pmax + 1]
        X1B1, CX1 = X1 @ B1, C1.T @ X1
        X2B2, CX2 = X2 @ B2, C2.T @ X2
        self.g11 = _norms(CX1 @ B1)
        self.g22 = _norms(CX2 @ B2)
        self.g21 = _norms(CX2[:, None] @ X1B1[None])
        self.lo = [_norms((v @ X2)[:, None] @ X1B1[None]) for v in V]
        self.lc = [_norms(v @ X2B2) for v in V]
        self.ro = [_norms(CX1 @ w) for w in W]
        self.rc = [_norms(CX2[:, None] @ (X1 @ w)[None]) for w in W]

    def tails(self, a: int, b: int, i: int, j: int, s: float) -> np.ndarray:
        """``sum_{k >= 3} k! / (k - r)! s^(k - r) ||V_j T_k W_i||`` bounds, ``r = 0, 1, 2``, for ``A_2^b A_1^a``.

        ``||V_j T_k W_i|| <= lam' H^(k-1) rho`` (chains of ``k`` derivative positions ``t_1 < .. < t_k``
        along the word, the products between them bounded by their norms), summed in closed form
        with ``R = (I - s H)^-1`` (``H`` strictly lower triangular, non-negative):
        ``s^3 eta R rho``, ``s^2 eta (R^2 + 2 R) rho``, ``s eta (2 R^3 + 2 R^2 + 2 R) rho``,
        ``eta = lam' H^2``.
        """
        L = a + b
        if L < 3 or s == 0.0:
            return np.zeros(3)
        t = np.arange(1, L + 1)
        op = t <= a

        def at(table, *index):  # entries where the mask selects them; clipped indices elsewhere
            return table[tuple(np.clip(k, 0, n - 1) for k, n in zip(index, table.shape))]

        lam = np.where(op, at(self.lo[j], b, a - t), at(self.lc[j], L - t))
        rho = np.where(op, at(self.ro[i], t - 1), at(self.rc[i], t - a - 1, a))
        u, v = np.meshgrid(t, t, indexing="ij")
        uo, vo = u <= a, v <= a
        H = np.where(uo & vo, at(self.g11, u - v - 1), 0.0)
        H = np.where(~uo & ~vo, at(self.g22, u - v - 1), H)
        H = np.where(~uo & vo, at(self.g21, u - a - 1, a - v), H)
        H = np.tril(H, -1)
        IsH = np.eye(L) - s * H
        z1 = scipy.linalg.solve_triangular(IsH, rho, lower=True, unit_diagonal=True)
        z2 = scipy.linalg.solve_triangular(IsH, z1, lower=True, unit_diagonal=True)
        z3 = scipy.linalg.solve_triangular(IsH, z2, lower=True, unit_diagonal=True)
        eta = (lam @ H) @ H
        out = np.array([s ** 3 * eta @ z1, s ** 2 * eta @ (z2 + 2.0 * z1), s * eta @ (2.0 * (z3 + z2 + z1))])
        return out * (1.0 + 1e-8)  # non-negative sums: relative rounding below L eps


def segment_margins(modes, edges, Pa, Pb, delta_a: float, delta_b: float, center: float, s: float):
    """Lower bounds of ``lambda_min F_e(delta)`` on ``[center - s, center + s]`` (module docstring).

    Each edge ``(i, w, j)`` is bounded in the frame of ``W = P_i(center)^(-1/2)``,
    ``V = P_j(center)^(1/2)`` (a congruence: ``W F W >= l I`` implies ``F >= l P_i(center)``),
    where the products of the word are near contractions and the bounds tight.

    Parameters
    ----------
    modes : AffineModes
        The modes in the certificates' coordinates (e.g. ``FrozenDwellTest.modes``).
    edges : sequence of Edge
    Pa, Pb : sequences of (n, n) arrays
        Node matrices of the frozen certificates at ``delta_a`` and ``delta_b``.
    delta_a, delta_b : float
        The ends of the interpolation (``delta_a != delta_b``).
    center, s : float
        The segment, inside ``[delta_a, delta_b]``.

    Returns
    -------
    margins : ndarray
        Per edge, ``l lambda_min(P_i(center)) / sc``, ``sc`` the larger mean eigenvalue of the two
        ends, ``l`` the lower bound of ``lambda_min(W F W)`` on the segment.
    floor : ndarray
        Per edge, the rounding floor on the same scale.
    nodes : float
        ``min_k min(lambda_min(P^a_k), lambda_min(P^b_k)) / sc``.
    """
    if getattr(modes, "n_modes", None) != 2:
        raise ValueError("modes must be an AffineModes with two switch modes (open, closed)")
    lo, hi = sorted((float(delta_a), float(delta_b)))
    s = float(s)
    if not (hi > lo and s >= 0 and lo - 1e-12 <= center - s and center + s <= hi + 1e-12):
        raise ValueError(f"the segment [{center - s:g}, {center + s:g}] must lie in [delta_a, delta_b] = "
                         f"[{lo:g}, {hi:g}] with delta_a != delta_b")
    Pa = [sym(np.asarray(P, dtype=float)) for P in Pa]
    Pb = [sym(np.asarray(P, dtype=float)) for P in Pb]
    n = Pa[0].shape[0]
    sc = max(mean_eigenvalue(Q) for Q in (Pa, Pb))
    nodes = min(min(float(np.linalg.eigvalsh(P)[0]) for P in Q) for Q in (Pa, Pb)) / sc
    margins, floor = np.full(len(edges), -np.inf), np.full(len(edges), np.inf)
    if nodes <= 0:
        return margins, floor, nodes
    theta = (center - delta_a) / (delta_b - delta_a)
    Pg = [(1.0 - theta) * A + theta * B for A, B in zip(Pa, Pb)]
    P1 = [(B - A) / (delta_b - delta_a) for A, B in zip(Pa, Pb)]
    V = [_root(P, 0.5) for P in Pg]
    W = [_root(P, -0.5) for P in Pg]
    low = [float(np.linalg.eigvalsh(P)[0]) for P in Pg]
    pi = _norms(np.array([w @ p @ w for w, p in zip(W, P1)]))
    # P_j(center + t) = V (I + t Pi + E) V with ||E|| <= ||V V - P_j|| / lambda_min(P_j)
    err = _norms(np.array([v @ v - P for v, P in zip(V, Pg)])) / np.array(low)
    qmax, pmax = _run_limits(edges)
    der = Derivatives(modes.at(center), modes.Ad, max(qmax, pmax))
    factors = [low_rank(D) for D in modes.Ad]  # D_m = B_m C_m' (a zero D_m: one zero column)
    factors = [(B, C) if B.shape[1] else (np.zeros((n, 1)), np.zeros((n, 1))) for B, C in factors]
    tables = NormTables(der, factors, V, W, qmax, pmax)
    eps = np.finfo(float).eps
    for idx, e in enumerate(edges):
        M, M1, M2 = der.word(e.runs)
        i, j = e.source, e.target
        PjM = Pg[j] @ M
        F = Pg[i] - M.T @ PjM
        F1 = P1[i] - M1.T @ PjM - PjM.T @ M1 - M.T @ P1[j] @ M
        G, G1 = W[i] @ F @ W[i], W[i] @ F1 @ W[i]
        z = _norms(np.array([V[j] @ X @ W[i] for X in (M, M1, M2)]))
        tail = tables.tails(*_open_closed(e.runs), i, j, s)
        zeta0 = z[0] + s * z[1] + 0.5 * s * s * z[2] + tail[0]
        zeta1 = z[1] + s * z[2] + tail[1]
        zeta2 = z[2] + tail[2]
        grow = 1.0 + s * pi[j] + err[j]
        B = grow * (2.0 * zeta2 * zeta0 + 2.0 * zeta1 ** 2) + 4.0 * pi[j] * zeta1 * zeta0
        lam = min(float(np.linalg.eigvalsh(sym(G + s * G1))[0]), float(np.linalg.eigvalsh(sym(G - s * G1))[0]))
        margins[idx] = (lam - 0.5 * s * s * B) * low[i] / sc
        size = _norms(G[None])[0] + s * _norms(G1[None])[0] + 2.0 * grow * zeta0 ** 2
        floor[idx] = 8.0 * n * eps * size * low[i] / sc
    return margins, floor, nodes


def cover_segment(modes, edges, Pa, Pb, delta_a: float, delta_b: float, margin: float, s_min: float):
    """Prove every ``F_e > 0`` on ``[delta_a, delta_b]`` by segments halved where they fail.

    Returns ``(ok, segments, worst)``: whether it is proved, the number of segments checked and the
    smallest accepted bound (normalised; ``-inf`` if not proved).
    """
    margin = max(float(margin), MIN_MARGIN)
    lo, hi = sorted((float(delta_a), float(delta_b)))
    stack = [(lo, hi, np.arange(len(edges)))]
    checked, worst = 0, np.inf
    while stack:
        a, b, idx = stack.pop()
        c, s = 0.5 * (a + b), 0.5 * (b - a)
        sub = [edges[k] for k in idx]
        m, floor, nodes = segment_margins(modes, sub, Pa, Pb, delta_a, delta_b, c, s)
        checked += 1
        if nodes < margin:
            return False, checked, -np.inf
        ok = m >= np.maximum(floor, margin)
        worst = min(worst, float(np.min(m[ok]))) if ok.any() else worst
        if ok.all():
            continue
        if s < 2.0 * s_min:
            return False, checked, -np.inf
        bad = idx[~ok]
        stack += [(c, b, bad), (a, c, bad)]
    return True, checked, worst

