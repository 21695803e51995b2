"""Quadratic stability (16) through a multiplier and the KYP lemma: no ``n x n`` unknown to search.

Both uncertainties of the switched loop are scalar and enter through rank-one channels:
``A(delta, s) = A0 + B Delta (I - D Delta)^-1 C`` with ``Delta = diag(delta, s)``, ``s = 0``
switch open (Fig. 9), ``s = 1`` closed (Fig. 10).  With ``z = C x + D w`` and ``w = Delta z``,
a symmetric multiplier ``Pi`` (4 x 4, on ``(z, w)``) with

* ``[I; Delta]' Pi [I; Delta] >= 0`` at the four vertices of the box
  ``[delta_min, delta_max] x [0, 1]`` and ``(Pi_ww)_ii <= 0`` (concave along each parameter, so
  the vertices suffice: ``(z, w)' Pi (z, w) >= 0`` for every admissible pair), and
* the frequency-domain inequality ``[G; I]* Pi [G; I] < 0`` on the unit circle, ``G(z) = C (zI -
  A0)^-1 B + D``,

gives, by the KYP lemma (Rantzer, Systems & Control Letters 28(1), 1996), a ``P`` with ``[A0 B; I 0]' diag(P, -P) [A0 B; I 0] + [C D; 0 I]' Pi
[C D; 0 I] < 0``, hence ``V(x+) - V(x) < -(z, w)' Pi (z, w) <= 0``: ``P`` is a common Lyapunov
function of *every* ``A(delta, s)`` of the box, in particular of the four vertices of (16)
(``P > 0`` follows because the box contains a Schur-stable matrix, the nominal loop, and the
re-check tests ``lambda_min(P)`` anyway).  Concavity is needed along ``delta`` only (``s``
takes the values 0 and 1); ``(Pi_ww)_22 <= 0`` is kept so that the certificate also covers
every convex combination of the two modes, and was inactive in every case measured.
This is the full-block S-procedure (Scherer, Automatica 37(3), 2001) with a concavity
restriction: a *sufficient* condition for (16), with 10 unknowns instead of ``n (n + 1) / 2``
(34 000 at ``N = 125``), whatever the state dimension.  The gain error ``delta`` is the one of
eq. (21); the switch enters through the learning output ``Url`` of Fig. 10.

:class:`MultiplierTest` finds ``Pi`` by maximising the frequency-domain margin ``gamma`` on a
grid (a second-order-cone programme in cvxpy; ``Pi`` is normalised by ``trace Pi_ww = -1``, so
that ``gamma`` is a *signed* margin, continuous in the interval, which the bisection's secant
step uses; no loss of generality, since with ``(Pi_ww)_ii <= 0`` a valid multiplier with zero
trace can be perturbed into one with negative trace.  The class is restricted by the bound
``||pi|| <= 1000`` that keeps the programme bounded: a failure at that bound is reported as
inconclusive), constructs ``P`` from the stabilising solution
of the discrete Riccati equation of that KYP inequality (:func:`~repswitch.robustness.quadratic.riccati.solve_dare`: the
doubling algorithm, else ``scipy.linalg.solve_discrete_are``; ``O(n^3)``) with the strictness
``eta`` of the last certificate (``V(x+) - V(x) <= -eta |x|^2``), or else from the multiplier of
the same class that maximises ``eta`` (a second programme of the same kind,
:meth:`MultiplierTest._strict`); an ``eta`` at which the multiplier's Popov function is not
negative semidefinite on the grid admits no such solution and is not tried
(:meth:`MultiplierTest._popov_violated`: at ``N = 125`` half the Riccati solves of a map, most
of them the slow QZ fall-back, with the same bounds).

It certifies only if :func:`~repswitch.robustness.certificate.recheck` (``eigvalsh``) confirms the four vertex LMIs of (16) with the
required margin: the frequency grid, the solver's accuracy and the Riccati solver are never
trusted.

A failure (``gamma <= 0``, verdict *not certified*)
means that no multiplier of this class exists on the grid (hence none on the unit circle); it
does not refute (16).  :mod:`repswitch.robustness.refute.multiplier` does: the dual of the same programme without the
concavity restriction, checked by :func:`~repswitch.robustness.refute.certificate.check_multiplier_refutation`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg

from ..._validate import check_choice, check_int
from ...closedloop import spectral_radius
from ..certificate import (
    CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, SPECTRAL_TOL, LyapunovResult, check_margin,
    prepared_modes, recheck, unstable_vertex, unstable_vertex_message)
from ..linalg import sym
from ..conditions import vertex_conditions
from ..polytope import AffineModes, check_interval
from .riccati import solve_dare

__all__ = ["UncertainLFT", "loop_lft", "frequency_grid", "MultiplierTest"]

#: Bound on ``||pi||`` that keeps the multiplier programme bounded (with ``trace Pi_ww = -1``).
PI_BOUND = 1e3

#: Riccati strictness terms, a grid of decades (``V(x+) - V(x) <= -eta |x|^2``).
ETAS = tuple(10.0 ** -k for k in range(1, 10))

#: Refinement steps on ``log(eta)`` around the best grid ``eta``.
REFINE = 2

#: Names of the two multipliers a certificate can come from (its message says which).
GAMMA_MULTIPLIER, STRICT_MULTIPLIER = "largest-gamma multiplier", "largest-strictness multiplier"

#: From this state dimension on the largest-strictness multiplier is tried right after the first
#: Riccati attempt, not after all the decades of ``eta``: one Riccati solve then costs about a
#: multiplier programme (measured on the endoscope loop: 155 ms each at ``n = 110``, ``N = 50``;
#: 12 ms against 45 ms at ``n = 40``, 1.1 s against 0.43 s at ``n = 260``).
STRICT_EARLY_STATES = 100

#: Fractions of the largest strictness ``eta`` on the grid at which the Riccati equation is
#: solved (:meth:`MultiplierTest._strict`; the frequency inequality may peak between grid points).
STRICT_FRACTIONS = (0.9, 0.5, 0.25)

#: Relative size of a positive eigenvalue of the Popov function ``[G; I]* Pi [G; I] + eta F`` on
#: the grid, beyond rounding, at which the Riccati equation with strictness ``eta`` is not solved
#: (:meth:`MultiplierTest._popov_violated`).
POPOV_RTOL = 1e-9


@dataclass(frozen=True)
class UncertainLFT:
    """``x+ = A x + B w``, ``z = C x + D w``, ``w = diag(delta, s) z`` (two scalar channels)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def closed(self, delta: float, s: float) -> np.ndarray:
        """``A + B Delta (I - D Delta)^-1 C``: the state matrix at ``(delta, s)``."""
        Delta = np.diag([delta, s])
        return self.A + self.B @ Delta @ np.linalg.solve(np.eye(2) - self.D @ Delta, self.C)

    def frequency_response(self, w: np.ndarray, gram: bool = False):
        """``G(e^{jw}) = C (e^{jw} I - A)^-1 B + D`` for every ``w``: an array ``(len(w), 2, 2)``.

        Evaluated on the complex Schur form ``A = Z T Z^H`` (one unitary similarity, then a
        triangular solve per frequency, ``O(n^2)`` instead of ``O(n^3)``): backward stable, and
        accurate where an eigendecomposition of the nearly defective loop is not.  With
        ``gram=True`` also ``F(e^{jw}) = X^H X``, ``X = (e^{jw} I - A)^-1 B`` (the state's
        response to ``w``; ``Z`` is unitary), as a second array of the same shape.
        """
        T, Z = scipy.linalg.schur(self.A, output="complex")
        ZB, CZ = Z.conj().T @ self.B, self.C @ Z
        eye = np.eye(T.shape[0])
        out = np.empty((len(w), 2, 2), dtype=complex)
        F = np.empty_like(out)
        for k, z in enumerate(np.exp(1j * np.asarray(w, dtype=float))):
            X = scipy.linalg.solve_triangular(z * eye - T, ZB, check_finite=False)
            out[k] = CZ @ X + self.D
            F[k] = X.conj().T @ X
        return (out, F) if gram else out


def _rank_one(M: np.ndarray, what: str):
    U, s, Vt = np.linalg.svd(M)
    if s[0] == 0 or (len(s) > 1 and s[1] > 1e-9 * s[0]):
        raise ValueError(f"the {what} direction of the loop must have rank one, singular values {s[:3]}")
    r = np.sqrt(s[0])
    return U[:, 0] * r, Vt[0] * r


def loop_lft(modes: AffineModes) -> UncertainLFT:
    """The LFT of a two-mode loop whose gain error and switch enter through rank-one channels.

    ``A_mode(delta) = A0[mode] + delta Ad[mode]`` with ``Ad[0] = b1 c1'`` (gain error),
    ``A0[1] - A0[0] = b2 c2'`` (switch) and a possible cross term ``Ad[1] - Ad[0]``, either
    ``d12 b1 c2'`` (the gain error also scales the switched signal: ``delta`` at the plant
    input) or ``d21 b2 c1'`` (the switched signal sees the gain error through a feedthrough of
    the learning filter, ``N = m + d``); reconstructed exactly or rejected.
    """
    if not isinstance(modes, AffineModes) or modes.n_modes != 2:
        raise ValueError("modes must be an AffineModes with two switch modes")
    b1, c1 = _rank_one(modes.Ad[0], "gain-error")
    b2, c2 = _rank_one(modes.A0[1] - modes.A0[0], "switch")
    cross = modes.Ad[1] - modes.Ad[0]
    # the cross term is d12 b1 c2' (z1 = c1' x + d12 w2) or d21 b2 c1' (z2 = c2' x + d21 w1);
    # in this two-channel LFT not both (1 / (1 - d12 d21 delta s) is not affine in delta), and
    # any other cross term (e.g. b1 c1') is no such LFT: the residual check below rejects it
    fits = []
    for u, v, at in ((b1, c2, (0, 1)), (b2, c1, (1, 0))):
        d = float(u @ cross @ v) / float((u @ u) * (v @ v))
        fits.append((np.abs(cross - d * np.outer(u, v)).max(), d, at))
    _, d, at = min(fits, key=lambda f: f[0])
    D = np.zeros((2, 2))
    D[at] = d
    lft = UncertainLFT(modes.A0[0], np.column_stack([b1, b2]), np.vstack([c1, c2]), D)
    scale = max(1.0, max(np.abs(a).max() for a in modes.A0 + modes.Ad))
    for delta in (-0.5, 0.5):
        for s in (0, 1):
            err = np.abs(lft.closed(delta, s) - modes.at(delta)[s]).max()
            if err > 1e-9 * scale:
                raise ValueError(f"the loop is not an LFT in (delta, switch) of this form (residual {err:.2e})")
    return lft


def frequency_grid(A: np.ndarray, points: int) -> np.ndarray:
    """``points`` uniform frequencies in ``[0, pi]`` plus the pole angles of ``A`` and their neighbours."""
    points = check_int(points, "points", minimum=2)
    ang = np.abs(np.angle(np.linalg.eigvals(A)))
    near = [np.clip(ang + d, 0.0, np.pi) for d in (-1e-4, 0.0, 1e-4)]
    return np.unique(np.concatenate([np.linspace(0.0, np.pi, points)] + near))


def _symmetric_basis(m: int):
    """Basis ``E_k`` of the symmetric ``m x m`` matrices and the index ``k`` of each entry ``(i, j)``."""
    basis, index = [], {}
    for i in range(m):
        for j in range(i, m):
            E = np.zeros((m, m))
            E[i, j] = E[j, i] = 1.0
            index[i, j] = index[j, i] = len(basis)
            basis.append(E)
    return np.array(basis), index


def _psd2(p00, p11, p01):
    """``[[p00, p01], [p01, p11]] >= 0`` as one second-order cone (vectorised over rows)."""
    return cp.SOC(p00 + p11, cp.vstack([2 * p01, p00 - p11]), axis=0)


class MultiplierTest:
    """Quadratic-stability test (16) by a full-block multiplier, the KYP lemma and a Riccati equation.

    Same interface and verdicts as :class:`~repswitch.robustness.quadratic.lmi.LMITest` (``kind`` is
    always ``"quadratic"``); see the module docstring.  The frequency response and the
    multiplier programme are built once per loop; each interval only changes two cvxpy
    parameters.

    Parameters
    ----------
    modes : AffineModes
        The two switch modes ``A_i(delta)`` (rank-one gain-error and switch channels).
    margin : float
        Normalised margin the re-checked certificate must reach.
    points : int, optional
        Uniform frequency points in ``[0, pi]`` (default ``12 n``), plus the pole angles.
    solver : str
        cvxpy conic solver of the multiplier programme.
    """

    kind = "quadratic"

    def __init__(self, modes: AffineModes, margin: float = DEFAULT_MARGIN, points: int | None = None,
                 solver: str = "CLARABEL"):
        self.margin = check_margin(margin)
        check_choice(solver, "solver", cp.installed_solvers())
        self.solver = solver
        self.modes, self.scaling = prepared_modes(modes, True)
        self.lft = loop_lft(self.modes)
        self.frequencies = frequency_grid(self.lft.A, 12 * self.modes.n if points is None else points)
        self._last_eta, self._warm = None, False
        # the LFT is closed around delta = 0 in mode 1: its frequency response needs that loop stable
        self.nominal_radius = spectral_radius(self.lft.A)
        if self.nominal_radius < 1.0 - SPECTRAL_TOL:
            self._build(*self.lft.frequency_response(self.frequencies, gram=True))

    def state(self) -> dict:
        """What the next interval of a search takes over from the previous ones: the grid ``eta``
        of the last certificate (the first Riccati attempt).  JSON-friendly; with
        :meth:`restore` a search can be split into tasks that run the same attempts
        (:mod:`repswitch.robustness.maps.distributed`)."""
        return {"last_eta": self._last_eta, "warm": self._warm}

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` of a test of the same loop.

        ``warm``: the multiplier programmes have been solved before.  cvxpy then hands the next
        interval to the same Clarabel solver by a data update, whose answer differs from a fresh
        solver's in the last digits but not with the interval solved before (checked bit for bit);
        a solve of the nominal interval (both programmes, as a search's first test does) puts a
        new test in that state.
        """
        eta = state["last_eta"]
        if eta is not None and eta not in ETAS:
            raise ValueError(f"last_eta must be None or one of {ETAS}, got {eta!r}")
        self._last_eta = eta
        if state["warm"] and not self._warm and self.nominal_radius < 1.0 - SPECTRAL_TOL:
            self._multiplier(0.0, 0.0)
            self._strict_problem.solve(solver=self.solver)

    def _build(self, G, F):
        basis, k = _symmetric_basis(4)
        T = np.concatenate([G, np.broadcast_to(np.eye(2), G.shape)], axis=1)  # [G; I], (F, 4, 2)
        self._popov = (T, F, np.linalg.norm(T, 2, axis=(1, 2)).max() ** 2, np.linalg.norm(F, 2, axis=(1, 2)).max())
        H = np.einsum("fai,kab,fbj->fijk", np.conj(T), basis, T)  # [G; I]* E_k [G; I], (F, 2, 2, 10)
        # frequency margin: -([G; I]* Pi [G; I] + gamma I) >= 0 at every frequency (Hermitian 2 x 2 cone)
        pi, gamma = cp.Variable(len(basis), name="pi"), cp.Variable(name="gamma")
        self._d, self._d2 = cp.Parameter(2, name="delta_ends"), cp.Parameter(2, name="delta_ends_squared")
        self._k, self._basis = k, basis
        a, b = -(H[:, 0, 0].real @ pi) - gamma, -(H[:, 1, 1].real @ pi) - gamma
        c = -(H[:, 0, 1] @ pi)
        self._pi, self._gamma = pi, gamma
        self._problem = cp.Problem(cp.Maximize(gamma), self._constraints(pi, a, b, c))
        # strictness: -([G; I]* Pi [G; I] + eta F) >= 0, the KYP inequality with -eta |x|^2 (docstring of _strict)
        pi, eta = cp.Variable(len(basis), name="pi_strict"), cp.Variable(name="eta")
        a = -(H[:, 0, 0].real @ pi) - cp.multiply(F[:, 0, 0].real, eta)
        b = -(H[:, 1, 1].real @ pi) - cp.multiply(F[:, 1, 1].real, eta)
        c = -(H[:, 0, 1] @ pi) - cp.multiply(F[:, 0, 1], eta)
        self._strict_pi, self._eta = pi, eta
        self._strict_problem = cp.Problem(cp.Maximize(eta), self._constraints(pi, a, b, c))

    def _constraints(self, pi, a, b, c):
        """The multiplier class on the interval of the parameters: the frequency cone ``[[a, c], [c*, b]]
        >= 0`` (every frequency), concavity, ``trace Pi_ww = -1``, ``||pi|| <= PI_BOUND`` and
        ``[I; Delta]' Pi [I; Delta] >= 0`` at the four vertices."""
        k = self._k
        cons = [cp.SOC(a + b, cp.vstack([2 * cp.real(c), 2 * cp.imag(c), a - b]), axis=0),
                pi[k[2, 2]] <= 0, pi[k[3, 3]] <= 0, pi[k[2, 2]] + pi[k[3, 3]] == -1, cp.norm(pi) <= PI_BOUND]
        P = lambda i, j: pi[k[i, j]]  # noqa: E731
        for e in range(2):
            d, d2 = self._d[e], self._d2[e]
            for s in (0.0, 1.0):
                # [I; Delta]' Pi [I; Delta] >= 0 at the vertex Delta = diag(d, s)
                f00 = P(0, 0) + 2 * d * P(0, 2) + d2 * P(2, 2)
                f11 = P(1, 1) + 2 * s * P(1, 3) + s * s * P(3, 3)
                f01 = P(0, 1) + s * P(0, 3) + d * P(1, 2) + s * d * P(2, 3)
                cons.append(_psd2(f00, f11, f01))
        return cons

    def _popov_violated(self, Pi, eta) -> bool:
        """Whether the Popov function ``Phi = [G; I]* Pi [G; I] + eta F`` has a positive eigenvalue
        (beyond :data:`POPOV_RTOL` of its scale) at a frequency of the grid.

        For ``x = (e^{jw} I - A)^-1 B w`` on the unit circle the quadratic form of the KYP matrix
        ``[A B; I 0]' diag(P, -P) [A B; I 0] + [C D; 0 I]' Pi [C D; 0 I] + diag(eta I, 0)`` is
        ``w* Phi(e^{jw}) w``, the ``P`` terms cancelling; so where ``Phi`` has a positive eigenvalue
        no ``P`` satisfies that inequality, and the Riccati equation of :meth:`_solve` (the
        inequality made an equation, ``B' P B + R < 0``) has no stabilising solution.  A matrix
        the solvers may still return then solves no KYP inequality, though it may pass the (16)
        re-check by chance: measured once in the 519 Riccati solves of the ``N = 15`` Fig. 8 map
        (both realisations), in a test that another ``eta`` certified too.  Skipping these solves
        left every bound of that map the same (they took 4.5 s of its 7.4 s of Riccati solves),
        and of the ``N = 125`` rows ``C = 2, 4, 9`` (input: 275 of 563 solves, 583 s of 834 s,
        mostly the QZ fall-back; none reached a margin above 5.7e-7).
        """
        T, F, t2, f2 = self._popov
        Phi = np.einsum("fai,ab,fbj->fij", np.conj(T), Pi, T) + eta * F
        a, b, c = Phi[:, 0, 0].real, Phi[:, 1, 1].real, Phi[:, 0, 1]
        peak = np.max(0.5 * (a + b) + np.sqrt(0.25 * (a - b) ** 2 + np.abs(c) ** 2))
        return bool(peak > POPOV_RTOL * (np.linalg.norm(Pi, 2) * t2 + abs(eta) * f2))

    def _solve(self, Pi, eta, conditions):
        """``(P, margin re-checked on conditions)`` from the Riccati equation of the multiplier
        ``Pi`` with strictness ``eta``.

        ``(None, -inf)`` if the equation has no stabilising solution, or if the Popov function
        shows on the grid that it cannot have one (:meth:`_popov_violated`: not solved).
        """
        if self._popov_violated(Pi, eta):
            return None, -np.inf
        Q, S, R = self._kyp_weights(Pi)
        A, B = self.lft.A, self.lft.B
        try:
            # P solves A'PA - P - (A'PB + S)(B'PB + R)^-1 (B'PA + S') + Q + eta I = 0 with
            # B'PB + R < 0 (the KYP inequality made an equation); scipy's X = -P solves its DARE
            # A'XA - X - (A'XB + s)(r + B'XB)^-1 (B'XA + s') + q = 0 with (q, r, s) = (-(Q + eta I), -R, -S)
            X = solve_dare(A, B, -(Q + eta * np.eye(A.shape[0])), -R, -S)
        except (np.linalg.LinAlgError, ValueError):
            return None, -np.inf
        P = -sym(X)
        return P, recheck([P], conditions)

    def _kyp_weights(self, Pi):
        """``(Q, S, R)``: the multiplier's quadratic form ``[C D; 0 I]' Pi [C D; 0 I]`` on ``(x, w)``, split."""
        C, D = self.lft.C, self.lft.D
        n = C.shape[1]
        CD = np.block([[C, D], [np.zeros((2, n)), np.eye(2)]])
        Th = CD.T @ Pi @ CD
        return Th[:n, :n], Th[:n, n:], Th[n:, n:]

    def _strict(self, conditions):
        """``(P, re-checked margin, eta)`` from the multiplier of largest strictness, or ``None``.

        The Riccati equation of :meth:`_solve` with strictness ``eta`` is the KYP inequality
        ``[A B; I 0]' diag(P, -P) [A B; I 0] + [C D; 0 I]' Pi [C D; 0 I] + diag(eta I, 0) <= 0``,
        whose frequency-domain form is ``[G; I]* Pi [G; I] + eta F <= 0`` with ``F = X^H X``, ``X =
        (e^{jw} I - A)^-1 B`` (the state's response: ``x = X w`` on the circle).  Maximising ``eta``
        on the grid (same multiplier class, a second-order-cone programme like ``gamma``'s) gives
        the largest strictness for which the equation has a stabilising solution, up to the grid
        (the re-checked margin grows with it: ``P >= eta I`` and ``P - A' P A >= eta I`` at the
        vertices): it is solved at the fractions :data:`STRICT_FRACTIONS` of that ``eta`` until
        one passes the re-check.  The multiplier of largest ``gamma`` leaves ``eta`` to a search
        over decades (:meth:`_riccati`, whose first attempt, at the ``eta`` of the last
        certificate, certifies most intervals of a search in one solve); at ``N = 125`` the
        decades often find no ``eta`` large enough for the margin where this programme does, in
        a dozen solves instead of one (e.g. ``C = 2``, ``[-0.58, 0.0051]``, input).  Neither
        dominates: ``eta`` is largest for the normalisation ``trace
        Pi_ww = -1``, not the re-checked margin, which is relative to the mean eigenvalue of
        ``P``, and ``eta`` on the grid can exceed the one on the unit circle (between grid
        points, near the poles), where the equation then has no stabilising solution (``C =
        4``, ``[-0.325, 0.3]``, input: only ``0.25 eta`` gives a certificate, margin ``1.8e-6``,
        where the decades give ``3e-6``).  So the decades follow where this one falls short.
        """
        try:
            self._strict_problem.solve(solver=self.solver)
        except cp.error.SolverError:
            return None
        eta, pi = self._eta.value, self._strict_pi.value
        if eta is None or pi is None or not eta > 0:
            return None
        Pi = np.tensordot(pi, self._basis, axes=1)
        best = (None, -np.inf, None)
        for f in STRICT_FRACTIONS:
            P, m = self._solve(Pi, f * float(eta), conditions)
            if m > best[1]:
                best = (P, m, f * float(eta))
            if m >= self.margin:
                break
        return best

    def _riccati(self, Pi, conditions, strict=None):
        """``(P, re-checked margin, eta, which multiplier)``: the first Riccati certificate of the
        vertex ``conditions`` of (16) that passes, else the best one found.

        ``strict()`` (:meth:`_strict`, if given) runs after the first attempt on ``Pi`` (the
        multiplier of largest ``gamma``) on loops of at least :data:`STRICT_EARLY_STATES` states,
        after all the decades of ``eta`` on smaller ones, where a Riccati solve costs less than a
        multiplier programme.  A certificate of it ends the search (and makes the largest grid
        ``eta`` below its own the next first attempt); otherwise the decades go on, and the
        best solution of either is returned: every interval the decades certify is certified.
        """
        # The re-checked margin is ~ eta for small eta, and for too large an eta the Riccati
        # equation is unsolvable or its solution is no certificate (B'PB + R no longer < 0), not
        # always in that order.  Order of the attempts: the eta of the last certificate
        # (consecutive intervals of a search are alike; else the largest), then the smaller etas
        # of the grid ETAS, then the larger ones; if none reaches the margin, refine around the
        # best eta on a log scale.  If the first attempt is unsolvable and so is the smallest
        # eta, stop: solvability only shrinks as eta grows (the frequency inequality then fails
        # between grid points).
        best = [None, -np.inf, None]

        solved = {}

        def attempt(eta):
            if eta not in solved:
                solved[eta] = self._solve(Pi, eta, conditions)
            P, m = solved[eta]
            if m > best[1]:
                best[:] = [P, m, eta]
            if m >= self.margin:
                if eta in ETAS:  # only grid values: the refinement below never depends on history
                    self._last_eta = eta
                return True
            return False

        def strictest():
            """``strict()``'s solution, or ``None``; a certificate sets the next first attempt."""
            found = strict()
            if found is None or found[0] is None:
                return None
            below = [e for e in ETAS if e <= found[2]]
            if found[1] >= self.margin and below:  # the next interval's first attempt: the grid eta below it
                self._last_eta = below[0]
            return found

        def finish(found):
            """The better of ``found`` (the strictness programme's) and the best decade."""
            if found is not None and found[1] >= best[1]:
                return (*found, STRICT_MULTIPLIER)
            return (*best, GAMMA_MULTIPLIER)

        early = strict is not None and self.lft.A.shape[0] >= STRICT_EARLY_STATES
        first = self._last_eta if self._last_eta is not None else ETAS[0]
        if attempt(first):
            return (*best, GAMMA_MULTIPLIER)
        found = strictest() if early else None
        if found is not None and found[1] >= self.margin:
            return (*found, STRICT_MULTIPLIER)
        late = strict is not None and not early
        if best[0] is None and not attempt(ETAS[-1]) and solved[ETAS[-1]][0] is None:
            return finish(strictest() if late else found)
        # near a boundary the next certificate needs a smaller eta than the last one
        rest = [e for e in ETAS if e < first] + [e for e in reversed(ETAS) if e > first]
        for eta in rest:
            if attempt(eta):
                return (*best, GAMMA_MULTIPLIER)
        if best[1] > 0:
            step = np.log(10.0) / 2  # half a grid step, halved REFINE times
            for _ in range(REFINE):
                for eta in (best[2] * np.exp(step), best[2] * np.exp(-step)):
                    if attempt(float(eta)):
                        return (*best, GAMMA_MULTIPLIER)
                step /= 2
        return finish(strictest() if late else found)

    def _multiplier(self, lo, hi):
        """Solve the multiplier programme on ``[lo, hi]``: ``(status, gamma or None)``."""
        self._d.value = np.array([lo, hi])
        self._d2.value = np.array([lo * lo, hi * hi])
        try:
            self._warm = True  # cvxpy now updates this solver's data for the next interval
            self._problem.solve(solver=self.solver)
        except cp.error.SolverError as exc:  # the variables may still hold another interval's values
            return f"solver_error: {exc}", None
        status = str(self._problem.status)
        if self._pi.value is None or self._gamma.value is None:
            return status, None
        return status, float(self._gamma.value)

    def screen(self, delta_min: float, delta_max: float) -> float | None:
        """The first stage of the test alone: the frequency margin ``gamma`` of the multiplier
        programme on ``[delta_min, delta_max]`` (``> 0`` is necessary for a certificate), or
        ``None`` where the test could not certify anyway (an unstable vertex or nominal loop, a
        solver failure, no multiplier returned).  An ``optimal_inaccurate`` answer counts, as in
        the full test, which goes on to the Riccati equation and its re-check with it (Clarabel
        returns it now and then deep inside the certified region, e.g. ``N = 125``, ``C = 2``,
        ``[-0.001, 0.001]``).  No Riccati equation is solved: the cheap stage of the ``screened``
        search (:mod:`repswitch.robustness.maps.search`)."""
        lo, hi = check_interval(delta_min, delta_max)
        if unstable_vertex(self.modes, lo, hi) is not None or not self.nominal_radius < 1.0 - SPECTRAL_TOL:
            return None
        status, gamma = self._multiplier(lo, hi)
        return gamma if status in ("optimal", "optimal_inaccurate") else None

    def __call__(self, delta_min: float, delta_max: float) -> LyapunovResult:
        """Test the interval ``[delta_min, delta_max]``."""
        lo, hi = check_interval(delta_min, delta_max)
        start = time.perf_counter()
        name = f"kyp/{self.solver}"
        bad = unstable_vertex(self.modes, lo, hi)
        if bad is not None:
            return LyapunovResult(NOT_CERTIFIED, self.margin, None, None, name, "unstable_vertex", [],
                                  time.perf_counter() - start, (lo, hi), unstable_vertex_message(bad), 0)
        if not self.nominal_radius < 1.0 - SPECTRAL_TOL:
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, "unstable_nominal", [],
                                  time.perf_counter() - start, (lo, hi),
                                  message=f"the multiplier test is built around mode 1 at delta = 0, whose loop "
                                  f"has spectral radius {self.nominal_radius:.12g} >= 1 - {SPECTRAL_TOL:.1e}: "
                                  "nothing is certified (use the first-order or cvxpy backend)")
        status, gamma = self._multiplier(lo, hi)
        if status.startswith("solver_error"):
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, status, [],
                                  time.perf_counter() - start, (lo, hi),
                                  message=f"multiplier programme failed ({status}): nothing is certified")
        if gamma is None:
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, status, [],
                                  time.perf_counter() - start, (lo, hi),
                                  message=f"multiplier programme status {status!r}: no multiplier returned")
        if gamma <= 0:
            capped = np.linalg.norm(self._pi.value) >= 0.99 * PI_BOUND
            verdict = NOT_CERTIFIED if status == "optimal" and not capped else INCONCLUSIVE
            return LyapunovResult(verdict, self.margin, gamma, None, name, status, [], time.perf_counter() - start,
                                  (lo, hi), signed_margin=gamma,
                                  message=f"no multiplier of this class (||pi|| <= {PI_BOUND:g}"
                                  f"{', bound reached' if capped else ''}) on the {len(self.frequencies)}-point "
                                  f"grid, hence none on the unit circle (best frequency margin {gamma:.3g}, status "
                                  f"{status!r}); the multiplier test is sufficient only: (16) is not refuted by it "
                                  "(robustness.multiplier_dual.refute_quadratic tries to)")
        conditions = vertex_conditions(self.modes, "quadratic", lo, hi)
        Pi = np.tensordot(self._pi.value, self._basis, axes=1)
        P, checked, eta, which = self._riccati(Pi, conditions, lambda: self._strict(conditions))
        seconds = time.perf_counter() - start
        if P is not None and checked >= self.margin:
            return LyapunovResult(CERTIFIED, self.margin, gamma, checked, name, status, [P], seconds, (lo, hi),
                                  signed_margin=gamma, message=f"Riccati certificate ({which}, eta = {eta:.2e}) "
                                  f"re-checked by eigvalsh on the four vertex LMIs (16): margin {checked:.3g} "
                                  f"(multiplier status {status!r})")
        return LyapunovResult(INCONCLUSIVE, self.margin, gamma, None if P is None else checked, name, status,
                              [] if P is None else [P], seconds, (lo, hi), signed_margin=gamma,
                              message=f"multiplier found (frequency margin {gamma:.3g}) but no Riccati solution passes "
                              f"the eigvalsh re-check (best {checked:.3g}): not certified")
