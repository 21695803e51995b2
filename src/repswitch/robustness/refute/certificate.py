"""Refuting a Lyapunov test: a dual (infeasibility) certificate, checked without the solver.

A graph Lyapunov problem (:mod:`repswitch.robustness.dwell.barrier`) asks for node matrices ``P_1 .. P_K`` with

    ``P_i - M_c' P_j M_c > 0``  for every condition ``c = (i, M_c, j)``,   ``P_k > 0``;

the quadratic test (16) is the case ``K = 1`` with one condition ``(0, A_ij, 0)`` per vertex
``A_ij = A_i(delta_j)`` of the polytope.  Theorem of alternatives (weak duality): take weights
``W_c >= 0`` on the conditions and ``W_k >= 0`` on the nodes and form, for every node,

    ``G_k = sum_{c: i_c = k} W_c - sum_{c: j_c = k} M_c W_c M_c' + W_k``.

For every solution, scaled to ``sum_k trace P_k = K n`` with every condition and node matrix
``>= t I`` (the normalised margin ``t`` of :func:`~repswitch.robustness.certificate.recheck`),

    ``t * (sum of the traces of all W) <= sum_k <G_k, P_k> <= K n max_k lambda_max(G_k)``.

So ``max_k lambda_max(G_k) < 0`` proves that no solution with ``t >= 0`` exists: the strict
inequalities are infeasible, whatever solver was tried, and the problem is *refuted*; a
non-negative value bounds the margin any solution can reach.  :func:`dual_bound` checks a
candidate ``W`` with ``numpy`` only (``eigvalsh`` of each ``W``, then of each ``G_k``), with a
rounding floor, so the weights may come from anywhere (:func:`~repswitch.robustness.dwell.barrier.solve_graph` returns
its central-path weights).

:func:`check_multiplier_refutation` checks the other kind of refutation of (16), the dual of
the multiplier test (:mod:`repswitch.robustness.refute.multiplier`): a few frequencies and ``2 x 2`` weights, with
the frequency response recomputed here (``numpy.linalg.solve`` per frequency, not the Schur
form the search used) and bounded, by its residual and the smallest singular value of
``e^{jw} I - A``, together with every rounding, inside the margin the proof needs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linalg import sym

__all__ = ["DualCheck", "dual_bound", "MultiplierCheck", "check_multiplier_refutation"]


@dataclass(frozen=True)
class DualCheck:
    """What :func:`dual_bound` found.

    Attributes
    ----------
    bound : float
        ``K n max_k lambda_max(G_k) / (sum of the traces of the weights)``: no solution reaches a
        normalised margin above it.
    floor : float
        Rounding the computed ``bound`` may carry (same scale).
    refutes : bool
        ``bound < -floor``: the strict inequalities have no solution.
    weight_min : float
        Smallest eigenvalue of the weights over their largest one (``>= -1e-12`` required).
    """

    bound: float
    floor: float
    refutes: bool
    weight_min: float


def _psd(name, W):
    W = np.asarray(W, dtype=float)
    if W.ndim != 2 or W.shape[0] != W.shape[1] or not np.all(np.isfinite(W)):
        raise ValueError(f"{name} must be a finite square matrix, got shape {W.shape}")
    return sym(W)


def dual_bound(conditions, K: int, weights, node_weights=None) -> DualCheck:
    """Check the dual certificate ``weights`` of the graph problem ``conditions`` (module docstring).

    Parameters
    ----------
    conditions : list of (i, M, j)
        ``P_i - M' P_j M > 0``, nodes ``0 .. K-1``.
    K : int
        Number of node matrices.
    weights : sequence of (n, n) arrays
        ``W_c``, one per condition, positive semidefinite.
    node_weights : sequence of (n, n) arrays, optional
        ``W_k`` of ``P_k > 0`` (default zero).

    Returns
    -------
    DualCheck
    """
    conditions = list(conditions)
    if len(weights) != len(conditions):
        raise ValueError(f"weights must hold one matrix per condition ({len(conditions)}), got {len(weights)}")
    Ws = [_psd(f"weights[{c}]", W) for c, W in enumerate(weights)]
    n = Ws[0].shape[0]
    Wk = ([np.zeros((n, n))] * K if node_weights is None
          else [_psd(f"node_weights[{k}]", W) for k, W in enumerate(node_weights)])
    if len(Wk) != K or any(W.shape != (n, n) for W in Ws + Wk):
        raise ValueError(f"weights and node_weights must be {K} + {len(conditions)} matrices of order {n}")
    lam = [np.linalg.eigvalsh(W) for W in Ws + Wk]
    top = max(float(v[-1]) for v in lam)
    if not top > 0:
        raise ValueError("the weights are all zero: they prove nothing")
    weight_min = min(float(v[0]) for v in lam) / top
    if weight_min < -1e-12:
        raise ValueError(f"the weights must be positive semidefinite; the smallest eigenvalue is "
                         f"{weight_min:.3g} of the largest")
    G = [W.copy() for W in Wk]
    size = [np.linalg.norm(W, 2) for W in Wk]
    for (i, M, j), W in zip(conditions, Ws):
        M = np.asarray(M, dtype=float)
        G[i] += W
        G[j] -= M @ W @ M.T
        w = np.linalg.norm(W, 2)
        size[i] += w
        size[j] += np.linalg.norm(M, 2) ** 2 * w
    total = float(sum(np.trace(W) for W in Ws + Wk))
    eps = np.finfo(float).eps
    worst = max(float(np.linalg.eigvalsh(sym(g))[-1]) for g in G)
    bound = K * n * worst / total
    floor = K * n * 8.0 * n * eps * max(size) / total
    return DualCheck(bound, floor, bound < -floor, weight_min)


@dataclass(frozen=True)
class MultiplierCheck:
    """What :func:`check_multiplier_refutation` found (weights normalised to unit total trace).

    Attributes
    ----------
    h : float
        Smallest eigenvalue of the weights the argument needs positive definite, lowered by its
        rounding.
    threshold : float
        ``2 (||R||_F + error bounds) / sigma``: the proof needs ``h > threshold``.
    refutes : bool
        ``h > threshold``: no multiplier satisfies the frequency-domain inequality at the
        certificate's frequencies, hence (16) has no solution on the interval.
    argument : str
        ``"all weights"`` (every ``H_f`` and ``V_v`` positive definite; ``sigma`` of
        ``Pi -> ((L_f(Pi))_f, (M_v(Pi))_v)``) or ``"frequency weights"`` (the ``H_f`` positive
        definite, the negative part of the ``V_v`` moved into ``R``; ``sigma`` of
        ``Pi -> (L_f(Pi))_f``): the one that refutes, else the closer one.
    residual : float
        ``||R||_F`` of the identity as computed, before the error bounds are added.
    sigma : float
        Lower bound on the smallest singular value of the argument's map.
    response_error : float
        Largest bound on ``||G(e^{j w_f}) - G_computed||_2`` over the frequencies.
    frequencies : int
        Number of frequencies of the certificate.
    """

    h: float
    threshold: float
    refutes: bool
    argument: str
    residual: float
    sigma: float
    response_error: float
    frequencies: int

    def describe(self) -> str:
        """One line: the verdict, the margin against the one needed, and the error terms."""
        return (f"{'refuted' if self.refutes else 'NOT refuted'}: {self.frequencies} frequencies, smallest weight "
                f"eigenvalue h = {self.h:.2e} against {self.threshold:.2e} needed ({self.argument}; identity "
                f"residual {self.residual:.1e}, sigma {self.sigma:.3f}, frequency-response error bound "
                f"{self.response_error:.1e})")

    def summary(self) -> dict:
        """JSON-friendly fields."""
        return {"refutes": self.refutes, "h": self.h, "threshold": self.threshold, "argument": self.argument,
                "residual": self.residual, "sigma": self.sigma, "response_error": self.response_error,
                "frequencies": self.frequencies}


def _response(A, B, C, D, w):
    """``G(e^{jw})`` by one dense solve and a bound on its error (residual over ``sigma_min``)."""
    n = A.shape[0]
    eps = np.finfo(float).eps
    M = np.exp(1j * w) * np.eye(n) - A
    gamma = 4.0 * n * eps
    s_min = float(np.linalg.svd(M, compute_uv=False)[-1]) - gamma * np.linalg.norm(M)
    if not s_min > 0:
        raise ValueError(f"frequency {w!r} lies on a pole of the loop (e^jw I - A is numerically singular)")
    X = np.linalg.solve(M, B)
    r = B - M @ X
    r_bound = np.linalg.norm(r, 2) + gamma * (np.linalg.norm(M) * np.linalg.norm(X) + np.linalg.norm(B))
    err = np.linalg.norm(C, 2) * r_bound / s_min + gamma * np.linalg.norm(C) * np.linalg.norm(X)
    return C @ X + D, float(err)


def _sym4_basis() -> np.ndarray:
    """An orthonormal basis of the symmetric 4 x 4 matrices (Frobenius inner product)."""
    basis = []
    for i in range(4):
        for j in range(i, 4):
            E = np.zeros((4, 4))
            E[i, j] = E[j, i] = 1.0 if i == j else np.sqrt(0.5)
            basis.append(E)
    return np.array(basis)


def _coordinates(X) -> np.ndarray:
    """Orthonormal real coordinates ``(x11, x22, sqrt2 Re x12, sqrt2 Im x12)`` of 2 x 2 Hermitian
    matrices ``X[k, :, :]``: shape ``(4, K)``."""
    return np.stack([X[:, 0, 0].real, X[:, 1, 1].real, np.sqrt(2) * X[:, 0, 1].real, np.sqrt(2) * X[:, 0, 1].imag])


def _smallest_singular(rows, row_err) -> float:
    """Lower bound on the smallest singular value of the stacked rows (perturbed by ``row_err``)."""
    L = np.concatenate(rows, axis=0)
    if L.shape[0] < L.shape[1]:
        return 0.0
    sigma = float(np.linalg.svd(L, compute_uv=False)[-1])
    return sigma - float(np.sqrt(np.sum(np.square(row_err)))) - 8 * np.finfo(float).eps * np.linalg.norm(L)


def check_multiplier_refutation(lft, refutation) -> MultiplierCheck:
    """Check, with ``numpy`` only, the dual certificate of the multiplier test (:mod:`repswitch.robustness.refute.multiplier`).

    Parameters
    ----------
    lft : object with arrays ``A, B, C, D``
        ``x+ = A x + B w``, ``z = C x + D w``, ``w = diag(delta, s) z`` (:func:`~repswitch.robustness.quadratic.kyp.loop_lft`).
    refutation : object with ``delta_min, delta_max, frequencies, H, V``
        Frequencies ``w_f`` and weights ``H_f`` (Hermitian parts used), and the vertex weights
        ``V_v`` (symmetric parts used) for ``diag(delta, s)``, ``delta`` in (min, max), ``s`` in
        (0, 1), in that order.

    Returns
    -------
    MultiplierCheck
        Of the two arguments of :mod:`repswitch.robustness.refute.multiplier`, the one that refutes, else the closer.
    """
    A, B, C, D = (np.asarray(getattr(lft, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    if A.shape != (n, n) or B.shape != (n, 2) or C.shape != (2, n) or D.shape != (2, 2):
        raise ValueError(f"lft must have A (n, n), B (n, 2), C (2, n), D (2, 2); got {A.shape}, {B.shape}, "
                         f"{C.shape}, {D.shape}")
    w = np.asarray(refutation.frequencies, dtype=float).ravel()
    H = np.asarray(refutation.H, dtype=complex)
    V = np.asarray(refutation.V, dtype=float)
    if H.shape != (len(w), 2, 2) or V.shape != (4, 2, 2) or len(w) == 0:
        raise ValueError(f"refutation must hold H of shape (k, 2, 2) for its k frequencies and V of shape "
                         f"(4, 2, 2); got {H.shape} for {len(w)} frequencies and {V.shape}")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(H)) and np.all(np.isfinite(V))):
        raise ValueError("refutation must hold finite frequencies and weights")
    eps = np.finfo(float).eps
    H = sym(H)
    V = sym(V)
    scale = float(np.trace(H, axis1=1, axis2=2).real.sum() + np.trace(V, axis1=1, axis2=2).sum())
    if not scale > 0:
        raise ValueError("the weights H_f and V_v must have a positive total trace")
    H, V = H / scale, V / scale
    lam, Q = np.linalg.eigh(V)
    V_plus = np.einsum("vij,vj,vkj->vik", Q, np.clip(lam, 0.0, None), Q)
    basis = _sym4_basis()
    deltas = [np.diag([d, s]) for d in (refutation.delta_min, refutation.delta_max) for s in (0.0, 1.0)]
    Us = [np.vstack([np.eye(2), Dv]) for Dv in deltas]
    R_v = sum(Uv @ Vv @ Uv.T for Uv, Vv in zip(Us, V))
    moved = sum(np.linalg.norm(Uv @ (Vv - Vp) @ Uv.T) for Uv, Vv, Vp in zip(Us, V, V_plus))
    rounding = 8 * eps * sum(np.linalg.norm(Uv, 2) ** 2 * np.linalg.norm(Vv) for Uv, Vv in zip(Us, V))
    vertex_rows = [_coordinates(np.einsum("ai,kab,bj->kij", Uv, basis, Uv)) for Uv in Us]     # M_v(E_k)
    R_f, perturbation, rows, row_err, errors = 0.0, 0.0, [], [], []
    for wf, Hf in zip(w, H):
        G, e = _response(A, B, C, D, float(wf))
        errors.append(e)
        T = np.vstack([G, np.eye(2)])
        t = np.linalg.norm(T, 2)
        R_f = R_f + (T @ Hf @ T.conj().T).real
        rounding += 8 * eps * t ** 2 * np.linalg.norm(Hf)
        perturbation += np.linalg.norm(Hf) * (2 * e * t + e * e)
        rows.append(_coordinates(np.einsum("ai,kab,bj->kij", T.conj(), basis, T)))             # L_f(E_k)
        row_err.append(2 * e * t + e * e)
    residual = float(np.linalg.norm(R_v - R_f))
    h_freq = min(float(np.linalg.eigvalsh(X)[0]) - 4 * eps * np.linalg.norm(X, 2) for X in H)
    h_vert = min(float(np.linalg.eigvalsh(X)[0]) - 4 * eps * np.linalg.norm(X, 2) for X in V)
    checks = []
    for argument, h, sigma, extra in (
            ("all weights", min(h_freq, h_vert), _smallest_singular(vertex_rows + rows, [0.0] * 4 + row_err), 0.0),
            ("frequency weights", h_freq, _smallest_singular(rows, row_err), moved)):
        bound = residual + rounding + perturbation + extra
        threshold = 2.0 * bound / sigma if sigma > 0 else np.inf      # a factor 2 over every bound
        checks.append(MultiplierCheck(h, float(threshold), bool(h > threshold), argument, residual,
                                      max(sigma, 0.0), max(errors), len(w)))
    return max(checks, key=lambda c: (c.refutes, c.h - c.threshold))
