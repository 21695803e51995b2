"""The quadratic test (16) over a polygon of Jacobian errors by a multiplier and the KYP lemma, complex-gain channel.

One design on both axes and the common law: the two-axis loop of eq. (12) with ``M = a I + b E``
is the SISO loop of Figs. 9-10 with the complex gain ``g = a + j b``
(:mod:`~repswitch.jacobian.complexgain`): ``A_i(M) = [[X, -Y], [Y, X]]`` on ``x = [x_x; x_y]``
with ``X + j Y = A_i(delta) = A_i0 + delta A_id``, ``delta = g - 1`` the complex gain error of
eq. (21) (``M = I``, ``delta = 0``: the decoupled axes of eq. (13)).  This realification
``X + j Y -> [[X, -Y], [Y, X]]`` respects products and maps the conjugate transpose to the
transpose; a Hermitian ``P = P_r + j P_i`` gives the real symmetric ``[[P_r, -P_i], [P_i,
P_r]]`` with ``x' [[P_r, -P_i], [P_i, P_r]] x = xi^H P xi``, ``xi = x_x + j x_y``, and the
eigenvalues of the realification of a Hermitian matrix are its own, each twice.

So (16) on the two-axis matrices at the vertices of the polygon of
:class:`~repswitch.jacobian.uncertainty.RotationScaleSet` is, for such a ``P``,
``P > 0`` and ``P - A_i(delta_k)^H P A_i(delta_k) > 0`` for both modes and every vertex
``delta_k = g_k - 1``, with the same normalised margin.

Derivation.  The SISO loop is the LFT of :func:`~repswitch.robustness.quadratic.kyp.loop_lft`
(real ``A, B, C, D``): ``x+ = A x + B w``, ``z = C x + D w``, ``w = Delta z``, ``Delta =
diag(delta, s)``, ``s in {0, 1}`` the switch; the identity ``A_i(delta) = A + B Delta (I - D
Delta)^-1 C`` is affine in ``delta`` for each ``s`` and holds for complex ``delta``.  Let ``Pi``
be a Hermitian ``4 x 4`` multiplier on ``(z, w)`` with

1. ``[I; Delta_k]^H Pi [I; Delta_k] >= 0`` at every vertex ``Delta_k = diag(delta_k, s)`` of the
   polygon and ``s in {0, 1}``;
2. ``(Pi_ww)_11 <= 0`` and ``(Pi_ww)_22 <= 0``: the only term of ``xi^H [I; Delta]^H Pi [I;
   Delta] xi`` quadratic in ``delta`` is ``|delta|^2 (Pi_ww)_11 |xi_1|^2``, so the form is concave in
   ``(Re delta, Im delta)`` and, the polygon being convex, non-negative on all of it;
3. ``[G; I]^* Pi [G; I] < 0`` on the unit circle, ``G(z) = C (z I - A)^-1 B + D``.

The KYP lemma (Rantzer 1996; it holds for complex data) turns 3 into a Hermitian ``P`` with
``[A B; I 0]^H diag(P, -P) [A B; I 0] + [C D; 0 I]^H Pi [C D; 0 I] < 0``; along ``w = Delta z``,
``V(x+) - V(x) < -z^H [I; Delta]^H Pi [I; Delta] z <= 0`` with ``V = x^H P x``, for every ``delta``
of the polygon and both modes: (16) for the complex-gain loop, hence for the two-axis loop with
the real certificate ``[[Re P, -Im P], [Im P, Re P]]``.

The polygon is symmetric about the real axis and ``A, B, C, D`` are real: the complex conjugate
of each condition is the condition at ``conj(delta_k)``, a vertex too, with ``conj(Pi)`` and
``conj(P)``.  All conditions are convex in ``(Pi, P)``, so ``(Re Pi, Re P)`` satisfies them
whenever ``(Pi, P)`` does: a real symmetric ``Pi`` and a real ``P`` lose nothing (the same holds
for the ``P`` of (16) itself, which is why the averaged two-axis certificate of
:mod:`~repswitch.jacobian.certificate` has ``Y = 0`` at best).  With ``Pi`` real, condition 3 is
the frequency inequality of :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` (the
grid on ``[0, pi]`` suffices, ``G(e^-jw) = conj G(e^jw)``) and ``P`` is the stabilising solution of
its real Riccati equation; only condition 1 is new: with ``delta_k = u + j v``,

    ``f00 = Pi_00 + 2 u Pi_02 + |delta_k|^2 Pi_22``,
    ``f11 = Pi_11 + 2 s Pi_13 + s^2 Pi_33``,
    ``f01 = Pi_01 + s Pi_03 + (u - j v) (Pi_12 + s Pi_23)``,

``[[f00, f01], [conj f01, f11]] >= 0``, one second-order cone per vertex and ``s``.  For a real
``delta`` it is the interval condition of the scalar test, which :class:`ComplexGainMultiplierTest`
also is (``test(delta_min, delta_max)``).  The two-axis certificate is ``I_2 ⊗ P``.

The test is sufficient only, with 10 unknowns whatever ``N``; the polygon's vertices change two
cvxpy parameters per test.  Nothing it returns is trusted: the margin it reports is the
``eigvalsh`` margin of the Hermitian conditions (:func:`hermitian_margin`), and
:class:`~repswitch.jacobian.certificate.JacobianQuadraticTest` certifies only after the
independent re-check of ``I_2 ⊗ P`` on the two-axis mode matrices built anew
(:func:`~repswitch.jacobian.certificate.loop_recheck`).  Different axis designs or a switch per
axis (modes ``(1, 2)``, ``(2, 1)``) are no complex-gain loop: the test refuses them with a
``ValueError`` (:func:`~repswitch.jacobian.complexgain.check_similar`); the first-order test on the
two-axis states covers them.
"""
from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from ..closedloop import spectral_radius
from ..robustness.certificate import (CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, SPECTRAL_TOL,
                                      LyapunovResult, mean_eigenvalue, normalised_margin)
from ..robustness.linalg import sym
from ..robustness.quadratic.kyp import PI_BOUND, MultiplierTest
from .complexgain import check_similar

__all__ = ["hermitian_margin", "ComplexGainMultiplierTest", "check_deltas"]

#: Vertices the multiplier programme is first built for (more rebuild it with room for them).
CAPACITY = 16


def hermitian_margin(P: np.ndarray, matrices) -> float:
    """The normalised margin of ``P > 0`` and ``P - A^H P A > 0`` for every ``A`` of ``matrices``, by ``eigvalsh``.

    :func:`~repswitch.robustness.certificate.normalised_margin` of the Hermitian conditions (one ``P``): for
    complex ``A`` the margin of the realified conditions on the two-axis states (module
    docstring), without forming them.

    Parameters
    ----------
    P : (n, n) array
        Hermitian (its Hermitian part is taken).
    matrices : iterable of (n, n) arrays, real or complex

    Returns
    -------
    float
        Smallest eigenvalue over the mean eigenvalue of ``P``; ``-inf`` for non-finite input or a
        mean eigenvalue ``<= 0``.
    """
    P = sym(np.asarray(P))
    if not np.all(np.isfinite(P)) or not mean_eigenvalue([P]) > 0:
        return -np.inf
    return normalised_margin([P], (P - A.conj().T @ P @ A for A in matrices))


def check_deltas(deltas) -> np.ndarray:
    """The vertices ``delta_k`` of a polygon of complex gain errors as a 1-D complex array; refused
    unless finite and symmetric about the real axis (the real multiplier needs it: module docstring)."""
    try:
        d = np.asarray(deltas)
    except (TypeError, ValueError):
        raise ValueError("deltas must be a 1-D sequence of finite complex numbers, got a ragged sequence") from None
    if d.dtype.kind not in "iufc" or d.ndim != 1 or not d.size or not np.all(np.isfinite(d)):
        raise ValueError(f"deltas must be a non-empty 1-D sequence of finite complex numbers, got {deltas!r}")
    d = d.astype(complex)
    mirror = np.abs(d[:, None] - np.conj(d)[None, :]).min(axis=1)
    if mirror.max() > 1e-12 * max(1.0, np.abs(d).max()):
        raise ValueError(f"deltas must be symmetric about the real axis (every conj(delta_k) a vertex), got {d!r}")
    return d


class ComplexGainMultiplierTest(MultiplierTest):
    """(16) over a polygon of complex gain errors of the SISO loop, by a real multiplier and the KYP lemma.

    A :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` of the design's SISO loop
    (``test(delta_min, delta_max)`` is its interval test) whose multiplier programme takes the
    vertices of a polygon of complex ``delta`` (:meth:`polygon`; module docstring).

    Parameters
    ----------
    design : ControllerDesign
        The controller of both axes (:func:`~repswitch.jacobian.complexgain.check_similar`).
    gain_at : {"input", "output"}
    margin, points, solver
        As :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest`.
    """

    def __init__(self, design, gain_at: str = "input", margin: float = DEFAULT_MARGIN, points: int | None = None,
                 solver: str = "CLARABEL"):
        self.design, self.gain_at = check_similar(design), gain_at
        self._capacity = CAPACITY
        super().__init__(self.design.polytope(gain_at), margin, points, solver)

    def _build(self, G, F):
        self._response = (G, F)
        # rows: Re delta_k, Im delta_k, |delta_k|^2 (unused columns repeat a vertex)
        self._vertex = cp.Parameter((3, self._capacity), name="vertices")
        super()._build(G, F)

    def _constraints(self, pi, a, b, c):
        """The class of :meth:`MultiplierTest._constraints` on the interval ``[min Re delta_k, max Re
        delta_k]`` (implied: its ends are midpoints of conjugate vertices, inside the polygon) with
        condition 1 of the module docstring at the polygon's vertices (the columns of the vertex
        parameter)."""
        k = self._k
        P = lambda i, j: pi[k[i, j]]  # noqa: E731
        u, v, q = self._vertex[0], self._vertex[1], self._vertex[2]
        cons = super()._constraints(pi, a, b, c)
        for s in (0.0, 1.0):
            f00 = P(0, 0) + 2 * P(0, 2) * u + P(2, 2) * q
            f11 = (P(1, 1) + 2 * s * P(1, 3) + s * s * P(3, 3)) * np.ones(self._capacity)
            g = P(1, 2) + s * P(2, 3)
            re, im = P(0, 1) + s * P(0, 3) + g * u, -(g * v)
            cons.append(cp.SOC(f00 + f11, cp.vstack([2 * re, 2 * im, f00 - f11]), axis=0))
        return cons

    def _multiplier(self, *deltas):
        """The multiplier programme at the vertices ``deltas`` (an interval's two ends, or a polygon's)."""
        d = np.asarray(deltas, dtype=complex)
        if len(d) > self._capacity:
            self._capacity = max(len(d), 2 * self._capacity)
            self._build(*self._response)
        d = np.concatenate([d, np.full(self._capacity - len(d), d[0])])
        self._vertex.value = np.vstack([d.real, d.imag, np.abs(d) ** 2])
        return super()._multiplier(float(d.real.min()), float(d.real.max()))

    def _solve(self, Pi, eta, conditions):
        """The Riccati solution of :meth:`MultiplierTest._solve`, its margin on the Hermitian
        ``conditions`` ``(0, A, 0)`` (complex ``A``; :func:`hermitian_margin`)."""
        P, _ = super()._solve(Pi, eta, ())
        if P is None:
            return None, -np.inf
        return P, hermitian_margin(P, (A for _, A, _ in conditions))

    def vertex_matrices(self, deltas) -> list[np.ndarray]:
        """``A_i(delta_k)`` of both modes at every vertex, in the test's coordinates ``z = S x``."""
        return [a0 + d * ad for d in check_deltas(deltas) for a0, ad in zip(self.modes.A0, self.modes.Ad)]

    def polygon(self, deltas) -> LyapunovResult:
        """Test (16) on the polygon of complex gain errors with the vertices ``deltas``.

        Returns the :class:`~repswitch.robustness.certificate.LyapunovResult` of the SISO loop:
        ``P`` (real, coordinates ``z = S x``, :attr:`scaling`) and its Hermitian margin; ``interval``
        is the range of ``Re delta``.
        """
        d = check_deltas(deltas)
        start = time.perf_counter()
        name, span = f"kyp-complex/{self.solver}", (float(d.real.min()), float(d.real.max()))
        mats = self.vertex_matrices(d)
        for j, A in enumerate(mats):
            rho = spectral_radius(A)
            if not rho < 1.0 - SPECTRAL_TOL:
                return LyapunovResult(NOT_CERTIFIED, self.margin, None, None, name, "unstable_vertex", [],
                                      time.perf_counter() - start, span,
                                      f"mode {j % 2 + 1} is unstable or marginally stable at delta = "
                                      f"{d[j // 2]:.6g} (spectral radius {rho:.12g} >= 1 - {SPECTRAL_TOL:.1e}): "
                                      "no Lyapunov certificate is accepted")
        if not self.nominal_radius < 1.0 - SPECTRAL_TOL:
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, "unstable_nominal", [],
                                  time.perf_counter() - start, span,
                                  message=f"the multiplier test is built around mode 1 at delta = 0, whose loop has "
                                  f"spectral radius {self.nominal_radius:.12g}: nothing is certified")
        status, gamma = self._multiplier(*d)
        if gamma is None:
            return LyapunovResult(INCONCLUSIVE, self.margin, None, None, name, status, [],
                                  time.perf_counter() - start, span,
                                  message=f"multiplier programme status {status!r}: no multiplier returned")
        if gamma <= 0:
            capped = np.linalg.norm(self._pi.value) >= 0.99 * PI_BOUND
            verdict = NOT_CERTIFIED if status == "optimal" and not capped else INCONCLUSIVE
            return LyapunovResult(verdict, self.margin, gamma, None, name, status, [], time.perf_counter() - start,
                                  span, signed_margin=gamma,
                                  message=f"no multiplier of this class on the {len(self.frequencies)}-point grid "
                                  f"(best frequency margin {gamma:.3g}, status {status!r}); sufficient only: (16) "
                                  "is not refuted")
        conditions = [(0, A, 0) for A in mats]
        Pi = np.tensordot(self._pi.value, self._basis, axes=1)
        P, checked, eta, which = self._riccati(Pi, conditions, lambda: self._strict(conditions))
        seconds = time.perf_counter() - start
        if P is not None and checked >= self.margin:
            return LyapunovResult(CERTIFIED, self.margin, gamma, checked, name, status, [P], seconds, span,
                                  signed_margin=gamma, message=f"Riccati certificate ({which}, eta = {eta:.2e}), "
                                  f"Hermitian margin {checked:.3g} at the {len(d)} vertices, both modes")
        return LyapunovResult(INCONCLUSIVE, self.margin, gamma, None if P is None else checked, name, status,
                              [] if P is None else [P], seconds, span, signed_margin=gamma,
                              message=f"multiplier found (frequency margin {gamma:.3g}) but no Riccati solution "
                              f"passes the eigvalsh check (best {checked:.3g}): not certified")
