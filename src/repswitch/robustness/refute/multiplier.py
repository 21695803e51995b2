"""Refuting the quadratic test (16) through the multiplier test's dual: a few frequencies and weights.

The multiplier test (:mod:`repswitch.robustness.quadratic.kyp`) looks for a symmetric ``Pi`` (4 x 4, on ``(z, w)``) with

* ``M_v(Pi) = U_v' Pi U_v >= 0`` at the four vertices ``Delta_v = diag(delta, s)``,
  ``delta`` in ``{delta_min, delta_max}``, ``s`` in ``{0, 1}``, ``U_v = [I; Delta_v]``, and
* the strict frequency-domain inequality ``L_f(Pi) = T_f^* Pi T_f < 0``, ``T_f = [G(e^{j w_f}); I]``.

Why its failure decides (16).  (16) asks for ``P > 0`` with ``A_v' P A_v < P`` at the four
vertex matrices ``A_v = A + B Delta_v (I - D Delta_v)^-1 C`` (:func:`~repswitch.robustness.quadratic.kyp.loop_lft`).  Such a
``P`` gives a ``Pi`` of this class with the KYP inequality of :mod:`repswitch.robustness.quadratic.kyp`,

    ``Q(x, w) + (z, w)' Pi (z, w) < 0`` for all ``(x, w) != 0``,
    ``Q(x, w) = (A x + B w)' P (A x + B w) - x' P x``:

this is the full-block S-procedure (Scherer, "LPV control and full block multipliers",
Automatica 37(3), 2001), lossless for a compact set of uncertainties, here the four vertices.
(If no ``Pi`` existed, a theorem of alternatives would give ``Phi = sum_k phi_k phi_k' >= 0``,
``Phi != 0``, with ``<Q, Phi> >= 0`` and ``(z, w)``-moments ``sum_v U_v Y_v U_v'``, ``Y_v >= 0``;
two factorisations of one positive semidefinite matrix differ by an orthogonal matrix, so
``Phi`` can be refactored into vectors ``phi_k`` each with ``w = Delta_v z``, one of which has
``Q(phi_k) >= 0``: a contradiction with ``A_v' P A_v < P``.)  Evaluated at
``x = (e^{jw} I - A)^-1 B w``, where ``Q = 0`` because ``|e^{jw}| = 1``, the KYP inequality is the
strict frequency-domain inequality at every frequency that is not a pole of ``A``.  So a proof
that *no* ``Pi`` of this class satisfies ``L_f(Pi) < 0`` at finitely many frequencies refutes
(16), for every symmetric ``P`` (definite or not).  Unlike :mod:`repswitch.robustness.quadratic.kyp`'s search, no concavity is
imposed on ``Pi`` (only the vertices matter for (16)), and no bound on ``||Pi||``.

Not every infeasible case has such a proof in floating point: it needs a margin (below), and a
loop whose two channels decouple (e.g. a diagonal one) admits nonzero ``Pi`` with non-strict
inequalities, so that no positive definite weights exist.  The paper's loop at ``N = 15`` and
``N = 125`` is refuted wherever the multiplier test's re-checked certificates stop, within the
bisection tolerance (``tests/robustness/refute/test_multiplier.py``, notebook 08).

The proof (theorem of alternatives).  Weights ``H_f`` (Hermitian 2 x 2) at frequencies
``w_1 .. w_k`` and ``V_v >= 0`` (real 2 x 2) with the ``H_f`` positive definite and

    ``R = sum_v U_v V_v U_v' - sum_f Re(T_f H_f T_f^*) = 0``            (a 4 x 4 identity)

exclude every such ``Pi``: ``<Pi, R> = sum_v <V_v, M_v(Pi)> + sum_f <H_f, -L_f(Pi)>`` would be
``> 0``.  In floating point ``R`` is not exactly zero; :func:`~repswitch.robustness.refute.certificate.check_multiplier_refutation`
accounts for it (and for the error of the computed frequency response) by one of two arguments.
With ``h`` the smallest eigenvalue of the ``H_f``, ``tau = sum_f trace(-L_f(Pi)) > 0`` and
``sigma`` the smallest singular value of ``Pi -> (L_f(Pi))_f`` (Frobenius norms; three
frequencies at least), ``h tau <= <Pi, R> <= ||R|| ||Pi|| <= ||R|| tau / sigma`` (the norm of a
positive semidefinite matrix is at most its trace), so ``h > ||R|| / sigma`` is a contradiction.
When the ``V_v`` are positive definite too, the same holds with ``h`` the smallest eigenvalue of
all the weights, ``tau`` adding ``sum_v trace M_v(Pi)`` and ``sigma`` that of ``Pi -> ((L_f(Pi))_f,
(M_v(Pi))_v)``, which needs fewer frequencies.

:func:`find_refutation` computes such weights: the Lagrange dual of the multiplier programme on a
frequency grid (a second-order-cone programme in cvxpy), which names the frequencies that carry
weight; then the programme on those frequencies alone, maximising ``h``; then a least-squares
correction of the ``H_f`` that makes ``R`` zero to rounding.  Nothing it returns is trusted: the checker decides.
"""
from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ..certificate import unstable_vertex
from ..quadratic.kyp import MultiplierTest, UncertainLFT
from ..polytope import check_interval
from .certificate import MultiplierCheck, check_multiplier_refutation

__all__ = ["MultiplierRefutation", "vertex_deltas", "frequency_terms", "find_refutation", "refute_quadratic",
           "refuted_bounds"]

#: Frequencies whose dual weight is below this fraction of the largest are dropped ...
SUPPORT = 1e-6

#: ... but, when only the frequency weights are strict, at least this many are kept (the
#: heaviest): ``Pi -> (L_f(Pi))_f`` (10 unknowns, 4 real equations per frequency) must be injective.
MIN_FREQUENCIES = 3


@dataclass(frozen=True)
class MultiplierRefutation:
    """Weights that exclude every multiplier of (16) on ``[delta_min, delta_max]`` (module docstring).

    Attributes
    ----------
    delta_min, delta_max : float
        The interval; the vertices are ``diag(delta, s)``, ``delta`` at either end, ``s`` in {0, 1}.
    frequencies : ndarray, shape (k,)
        ``w_f`` in rad/sample, in ``[0, pi]``.
    H : ndarray, shape (k, 2, 2), complex
        ``H_f``, Hermitian positive definite.
    V : ndarray, shape (4, 2, 2)
        ``V_v``, symmetric positive definite, in the order of :func:`vertex_deltas`.
    """

    delta_min: float
    delta_max: float
    frequencies: np.ndarray
    H: np.ndarray
    V: np.ndarray

    def to_dict(self) -> dict:
        """JSON-friendly: the interval, the frequencies and the weights (real and imaginary parts)."""
        return {"delta_min": self.delta_min, "delta_max": self.delta_max,
                "frequencies": self.frequencies.tolist(), "H_real": self.H.real.tolist(),
                "H_imag": self.H.imag.tolist(), "V": self.V.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "MultiplierRefutation":
        """The certificate :meth:`to_dict` wrote (e.g. read back from ``repswitch certify --json``)."""
        return cls(float(d["delta_min"]), float(d["delta_max"]), np.asarray(d["frequencies"], dtype=float),
                   np.asarray(d["H_real"], dtype=float) + 1j * np.asarray(d["H_imag"], dtype=float),
                   np.asarray(d["V"], dtype=float))


def vertex_deltas(delta_min: float, delta_max: float) -> list[np.ndarray]:
    """``Delta_v = diag(delta, s)`` for ``delta`` in (min, max), ``s`` in (0, 1), in that order."""
    return [np.diag([d, s]) for d in (delta_min, delta_max) for s in (0.0, 1.0)]


def frequency_terms(lft: UncertainLFT, frequencies) -> np.ndarray:
    """``T_f = [G(e^{j w_f}); I]``, shape ``(k, 4, 2)``."""
    G = lft.frequency_response(np.asarray(frequencies, dtype=float))
    return np.concatenate([G, np.broadcast_to(np.eye(2), G.shape)], axis=1)


def _upper(X) -> np.ndarray:
    """The 10 entries ``i <= j`` of symmetric 4 x 4 matrices (last two axes)."""
    i, j = np.triu_indices(4)
    return X[..., i, j]


def _hermitian_parts(T) -> np.ndarray:
    """``Re(T E T^*)`` for the real coordinates ``(a, b, c_re, c_im)`` of ``H = [[a, c], [c*, b]]``:
    shape ``(k, 4, 10)`` (upper entries)."""
    t1, t2 = T[:, :, 0], T[:, :, 1]
    o11 = np.einsum("fa,fb->fab", t1, t1.conj())
    o22 = np.einsum("fa,fb->fab", t2, t2.conj())
    o12 = np.einsum("fa,fb->fab", t1, t2.conj())
    o21 = np.einsum("fa,fb->fab", t2, t1.conj())
    parts = [o11.real, o22.real, (o12 + o21).real, (1j * (o12 - o21)).real]
    return np.stack([_upper(p) for p in parts], axis=1)


def _vertex_parts(deltas) -> np.ndarray:
    """``U_v E U_v'`` for the coordinates ``(p, q, r)`` of ``V = [[p, r], [r, q]]``: ``(4, 3, 10)``."""
    out = []
    for Dv in deltas:
        U = np.vstack([np.eye(2), Dv])
        u1, u2 = U[:, 0], U[:, 1]
        out.append([_upper(np.outer(u1, u1)), _upper(np.outer(u2, u2)),
                    _upper(np.outer(u1, u2) + np.outer(u2, u1))])
    return np.array(out)


def _hermitian_psd(a, b, cr, ci, shift=0.0):
    """``[[a, c], [c*, b]] - shift I >= 0`` (vectorised) as one second-order cone."""
    return cp.SOC(a + b - 2 * shift, cp.vstack([2 * cr, 2 * ci, a - b]), axis=0)


def _solve(T, deltas, mode: str, solver: str):
    """The dual programme on the frequencies of ``T``; ``(h, (a, b, cr, ci), (p, q, r))`` or ``None``.

    * ``"support"``: the Lagrange dual of the multiplier programme normalised by the mean trace
      of the ``L_f``: ``H_f = H'_f + (h / k) I`` with ``H'_f >= 0``, ``V_v >= 0``,
      ``sum_f trace H_f = 1``; the frequencies where ``H'_f`` carries weight are the support;
    * ``"all"``: ``H_f >= h I`` and ``V_v >= h I``, ``sum_f trace H_f + sum_v trace V_v = 1``;
    * ``"frequencies"``: ``H_f >= h I``, ``V_v >= 0``, ``sum_f trace H_f = 1``.
    """
    k = T.shape[0]
    Kf, Kv = _hermitian_parts(T), _vertex_parts(deltas)
    a, b, cr, ci = (cp.Variable(k) for _ in range(4))
    p, q, r = (cp.Variable(4) for _ in range(3))
    h = cp.Variable()
    identity = (Kv[:, 0].T @ p + Kv[:, 1].T @ q + Kv[:, 2].T @ r
                - Kf[:, 0].T @ a - Kf[:, 1].T @ b - Kf[:, 2].T @ cr - Kf[:, 3].T @ ci)
    shift, v_shift = {"support": (h / k, 0.0), "all": (h, h), "frequencies": (h, 0.0)}[mode]
    total = cp.sum(a + b) + (cp.sum(p + q) if mode == "all" else 0.0)
    cons = [identity == 0, total == 1, _hermitian_psd(a, b, cr, ci, shift),
            cp.SOC(p + q - 2 * v_shift, cp.vstack([2 * r, p - q]), axis=0)]
    problem = cp.Problem(cp.Maximize(h), cons)
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError:
        return None
    if problem.status != "optimal" or h.value is None:
        return None
    return float(h.value), tuple(v.value for v in (a, b, cr, ci)), tuple(v.value for v in (p, q, r))


def _assemble(vals) -> np.ndarray:
    a, b, cr, ci = vals
    H = np.empty((len(a), 2, 2), dtype=complex)
    H[:, 0, 0], H[:, 1, 1] = a, b
    H[:, 0, 1], H[:, 1, 0] = cr + 1j * ci, cr - 1j * ci
    return H


def _polish(T, deltas, Hv, V):
    """Least-squares correction of the ``H_f`` (real coordinates) that zeroes the identity ``R``
    for the vertex weights ``V`` (kept as they are)."""
    Kf, Kv = _hermitian_parts(T), _vertex_parts(deltas)
    x = np.concatenate([np.asarray(v, dtype=float) for v in Hv])     # (4k,): a, b, cr, ci blocks
    y = np.concatenate([V[:, 0, 0], V[:, 1, 1], V[:, 0, 1]])        # (12,): p, q, r blocks
    k = T.shape[0]
    Af = np.concatenate([Kf[:, j].T for j in range(4)], axis=1)     # (10, 4k)
    Av = np.concatenate([Kv[:, j].T for j in range(3)], axis=1)     # (10, 12)
    for _ in range(3):                                              # iterative refinement
        R = Av @ y - Af @ x
        x = x + np.linalg.lstsq(Af, R, rcond=None)[0]
    return tuple(x[j * k:(j + 1) * k] for j in range(4))


def find_refutation(lft: UncertainLFT, delta_min: float, delta_max: float, frequencies,
                    solver: str = "CLARABEL") -> MultiplierRefutation | None:
    """Weights that refute (16) on ``[delta_min, delta_max]``, or ``None`` if the programme finds none.

    Parameters
    ----------
    lft : UncertainLFT
        The loop (:func:`~repswitch.robustness.quadratic.kyp.loop_lft`).
    delta_min, delta_max : float
        The interval of the gain error.
    frequencies : array_like
        The grid the dual programme is solved on (e.g. ``MultiplierTest.frequencies``);
        the certificate keeps the frequencies that carry weight.
    solver : str
        cvxpy conic solver.

    Returns
    -------
    MultiplierRefutation or None
        The first candidate that :func:`~repswitch.robustness.refute.certificate.check_multiplier_refutation` accepts, else the
        last one built (which it does not), else ``None``.
    """
    return _search(lft, delta_min, delta_max, frequencies, solver)[0]


def _search(lft, delta_min, delta_max, frequencies, solver):
    """:func:`find_refutation`'s candidate and its check (``(None, None)`` if none was built)."""
    deltas = vertex_deltas(delta_min, delta_max)
    grid = np.asarray(frequencies, dtype=float)
    first = _solve(frequency_terms(lft, grid), deltas, "support", solver)
    if first is None or not first[0] > 0:
        return None, None
    weight = first[1][0] + first[1][1] - 2 * first[0] / len(grid)      # trace of H'_f (without the shift)
    order = np.argsort(weight)[::-1]
    support = order[:max(int(np.sum(weight > SUPPORT * weight.max())), 1)]
    candidate, check = None, None
    # first every weight positive definite (the check's first argument), else the frequency
    # weights only, on at least MIN_FREQUENCIES frequencies (its second argument)
    for mode, keep in (("all", support), ("frequencies", order[:max(len(support), MIN_FREQUENCIES)])):
        w = np.sort(grid[keep])
        T = frequency_terms(lft, w)
        res = _solve(T, deltas, mode, solver)
        if res is None or not res[0] > 0:
            continue
        p, q, r = res[2]
        V = np.stack([np.array([[p[v], r[v]], [r[v], q[v]]]) for v in range(4)])
        candidate = MultiplierRefutation(float(delta_min), float(delta_max), w,
                                         _assemble(_polish(T, deltas, res[1], V)), V)
        check = check_multiplier_refutation(lft, candidate)
        if check.refutes:
            break
    return candidate, check


def refute_quadratic(test: MultiplierTest, delta_min: float, delta_max: float
                     ) -> tuple[MultiplierRefutation | None, MultiplierCheck | None]:
    """Try to refute (16) on ``[delta_min, delta_max]`` for the loop of a multiplier test.

    Parameters
    ----------
    test : MultiplierTest
        Gives the loop's LFT (in its Lyapunov-scaled coordinates: a similarity, which changes
        nothing in (16)'s feasibility) and its frequency grid.
    delta_min, delta_max : float
        The interval.

    Returns
    -------
    (MultiplierRefutation or None, MultiplierCheck or None)
        The candidate and its independent check; ``(None, None)`` if the dual programme found no
        candidate.  (16) is refuted only if ``check.refutes``.
    """
    if not isinstance(test, MultiplierTest):
        raise ValueError(f"test must be a MultiplierTest, got {type(test).__name__}")
    lo, hi = check_interval(delta_min, delta_max)
    return _search(test.lft, lo, hi, test.frequencies, test.solver)


def refuted_bounds(test: MultiplierTest, delta_min: float, delta_max: float, step: float, tries: int = 2) -> dict:
    """Is a certified ``[delta_min, delta_max]`` the end of (16)?  Each bound moved out by ``step``
    alone, the other kept: refuted or not; if not, moved out by ``2 step``, ... up to ``tries``
    steps (just beyond the boundary of the certified region (16) is infeasible only marginally,
    and the checked dual certificate may not be found there: measured at ``N = 15``, ``C = 4``,
    ``delta`` at the output, refuted 0.0007 beyond the boundary but not 0.0002 beyond it).

    Returns
    -------
    dict
        ``refuted_min``: the first ``delta_min - k step`` (``k = 1 .. tries``) at which
        ``[delta_min - k step, delta_max]`` is refuted (a checked refutation, or a vertex that is
        not Schur stable), else ``None``; ``refuted_max`` likewise for ``[delta_min, delta_max +
        k step]``; ``refutations``: how each was decided (the last attempt's check if none).
    """
    if not (isinstance(tries, int) and tries >= 1):
        raise ValueError(f"tries must be an integer >= 1, got {tries!r}")
    out, how = {}, {}
    for key in ("refuted_min", "refuted_max"):
        out[key] = None
        for k in range(1, tries + 1):
            lo, hi = (delta_min - k * step, delta_max) if key == "refuted_min" else (delta_min, delta_max + k * step)
            moved = lo if key == "refuted_min" else hi
            if unstable_vertex(test.modes, lo, hi) is not None:
                out[key], how[key] = moved, "unstable vertex"
                break
            _, check = refute_quadratic(test, lo, hi)
            how[key] = None if check is None else check.summary()
            if check is not None and check.refutes:
                out[key] = moved
                break
    out["refutations"] = how
    return out
