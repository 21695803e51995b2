"""The Jacobian errors ``M = s R(theta)``, ``|theta| <= theta_max``, ``s in [s_min, s_max]``, and a polygon of them.

A rotation by ``theta`` and a scale ``s`` of the estimate give ``M = J Ĵ^-1 = s R(theta) = a I + b E``
with ``E = [[0, -1], [1, 0]]`` and ``a + j b = s e^(j theta)``: the set is the annular sector
``{s e^(j theta)}`` of the ``(a, b)`` plane, and ``||a I + b E||_2 = |a + j b|`` measures distances
between such matrices.  The mode matrices are affine in ``M`` (:class:`repswitch.jacobian.loop.CouplingModes`),
so a quadratic Lyapunov function that holds at the vertices of a polygon holds on all of it
(``x' A' P A x`` is convex in ``A``), in particular on the convex hull of the sector: for the
quadratic test (16) the sector *is* its convex hull.

:meth:`RotationScaleSet.polygon` circumscribes that hull: the two ends of the inner arc
``s_min e^(+-j theta_max)``, the two ends of the outer arc, and between them the corners
``s_max sec(h) e^(j phi_k)`` of the tangents to the outer arc at the ends of ``K`` equal pieces
(half-width ``h = theta_max / K``, centres ``phi_k``).  The polygon contains the sector; every
point of the polygon lies within ``s_max (sec h - 1)`` (:meth:`RotationScaleSet.excess`) of the
hull; ``K`` is the least for which this is at most the tolerance asked for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_positive

__all__ = ["rotation", "as_matrix", "RotationScaleSet", "MAX_THETA"]

#: Largest ``theta_max`` (rad) of a set: below 90 degrees the sector's hull keeps away from ``M = 0``.
MAX_THETA = np.radians(80.0)


def rotation(theta: float, s: float = 1.0) -> np.ndarray:
    """``s R(theta)``: the Jacobian error of an estimate turned by ``theta`` (rad) and scaled by ``1 / s``."""
    theta, s = check_finite(theta, "theta"), check_finite(s, "s")
    c, k = np.cos(theta), np.sin(theta)
    return s * np.array([[c, -k], [k, c]])


def as_matrix(lam: complex) -> np.ndarray:
    """``a I + b E`` for ``lam = a + j b``: the real 2 x 2 matrix with eigenvalues ``lam`` and ``conj(lam)``."""
    lam = complex(lam)
    return np.array([[lam.real, -lam.imag], [lam.imag, lam.real]])


@dataclass(frozen=True)
class RotationScaleSet:
    """``{s R(theta) : |theta| <= theta_max, s_min <= s <= s_max}``.

    Parameters
    ----------
    theta_max : float
        Largest rotation of the estimate, rad, in ``[0, MAX_THETA]``.
    s_min, s_max : float
        Scale interval, ``0 < s_min <= s_max`` (``1, 1``: a pure rotation).
    """

    theta_max: float
    s_min: float = 1.0
    s_max: float = 1.0

    def __post_init__(self):
        theta = check_finite(self.theta_max, "theta_max")
        if not 0.0 <= theta <= MAX_THETA:
            raise ValueError(f"theta_max must lie in [0, {np.degrees(MAX_THETA):g} deg] (rad: [0, {MAX_THETA:.6g}]), "
                             f"got {theta!r} rad")
        lo, hi = check_positive(self.s_min, "s_min"), check_positive(self.s_max, "s_max")
        if lo > hi:
            raise ValueError(f"s_min must be <= s_max, got s_min = {lo} > s_max = {hi}")
        object.__setattr__(self, "theta_max", theta)
        object.__setattr__(self, "s_min", lo)
        object.__setattr__(self, "s_max", hi)

    def pieces(self, tol: float) -> int:
        """The least number of pieces ``K >= 1`` with :meth:`excess` ``<= tol`` (``tol > 0``, in
        ``||.||_2`` of ``M``)."""
        tol = check_positive(tol, "tol")
        if self.theta_max == 0.0:
            return 1
        h = np.arccos(self.s_max / (self.s_max + tol))          # sec h - 1 = tol / s_max
        return max(1, int(np.ceil(self.theta_max / h - 1e-12)))

    def excess(self, pieces: int) -> float:
        """``s_max (sec(theta_max / K) - 1)``: how far a point of the polygon of ``K`` pieces may lie
        from the sector's hull, in ``||.||_2`` of ``M``."""
        return float(self.s_max * (1.0 / np.cos(self.theta_max / pieces) - 1.0))

    def polygon(self, tol: float = 1e-3) -> np.ndarray:
        """The polygon's vertices ``a + j b``, counter-clockwise from ``s_min e^(-j theta_max)``.

        ``K = pieces(tol)`` pieces; without rotation the segment ``[s_min, s_max]`` (a point if
        ``s_min = s_max``).  Duplicate vertices are dropped.
        """
        t, K = self.theta_max, self.pieces(tol)
        if t == 0.0:
            return np.unique(np.array([self.s_min, self.s_max], dtype=complex))
        h = t / K
        corners = self.s_max / np.cos(h) * np.exp(1j * (-t + (2 * np.arange(K) + 1) * h))
        outer = [self.s_max * np.exp(-1j * t), *corners, self.s_max * np.exp(1j * t)]
        if self.s_min == self.s_max:
            return np.array(outer)
        return np.array([self.s_min * np.exp(-1j * t), *outer, self.s_min * np.exp(1j * t)])

    def vertices(self, tol: float = 1e-3) -> list[np.ndarray]:
        """The polygon's vertices as matrices ``a I + b E`` (:func:`as_matrix`)."""
        return [as_matrix(v) for v in self.polygon(tol)]
