"""Identical axis controllers and one common switch: the two-axis loop is two SISO loops with complex gains.

With the same design on both axes, the two-axis loop of :mod:`~repswitch.jacobian.loop` (state ``[x_x; x_y]``) is
``A_i(M) = I ⊗ A_i(0) + (M - I) ⊗ A_id`` in each common mode ``i`` (``A_i(delta) = A_i(0) + delta
A_id``: the SISO loop of Figs. 9-10 with the gain error of eq. (21), either realisation).  A
triangularisation ``M = U T U^H`` (Schur) carries it by ``U ⊗ I`` into a block-triangular matrix
whose diagonal blocks are the SISO loops with the complex gain errors ``delta = lambda_k - 1``,
``lambda_k`` the eigenvalues of ``M`` (block-diagonal when ``M`` is diagonalisable; for
``M = s R(theta)``, ``lambda = s e^(+-j theta)``).  Hence, for a constant ``M`` and a frozen switch,

    ``eig(A_i(M)) = eig(A_i(lambda_1 - 1)) ∪ eig(A_i(lambda_2 - 1))``,

the SISO loop with a complex gain: an exact oracle for the two-axis loop, and a fast path (two
``n x n`` eigenvalue problems instead of one ``2n x 2n``).  For a real ``M`` the eigenvalues come in
conjugate pairs and so do the two spectra: ``theta`` and ``-theta`` give the same spectrum.

The similarity needs both: identical axis controllers (else ``A_i(0)`` differs per axis) and one
switch (a law per axis has the modes ``(1, 2)`` and ``(2, 1)``, not of the form ``I ⊗ X + M ⊗ Y``).
Otherwise the two-axis matrices are analysed as they are (:func:`repswitch.jacobian.loop.coupling_modes`).
And it is a statement about one ``M``: a set of ``M`` needs one certificate for the whole set
(:mod:`~repswitch.jacobian.certificate`), since each ``M`` has its own eigenvectors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_positive
from ..closedloop import spectral_radius
from ..design import ControllerDesign
from ..plants import check_gain_at
from ..robustness.bounds.spectral import first_crossing
from .loop import check_coupling, law_modes

__all__ = ["coupling_gains", "check_similar", "ComplexGainLoop", "RotationBound", "destabilising_rotation"]


def coupling_gains(M) -> np.ndarray:
    """``lambda(M)``: the eigenvalues of ``M``, the gains of the two complex SISO loops (ascending
    imaginary part)."""
    lam = np.linalg.eigvals(check_coupling(M))
    return lam[np.argsort(lam.imag, kind="stable")]


def check_similar(design, law: str = "common") -> ControllerDesign:
    """The one design of both axes; raise unless the loop is similar to the complex SISO loops
    (identical axis controllers, the common law)."""
    law_modes(law)
    if law != "common":
        raise ValueError("law must be 'common' for the complex-gain loops: with a law per axis the modes (1, 2) "
                         "and (2, 1) are not similar to SISO loops (analyse coupling_modes(design, 'per-axis'))")
    if isinstance(design, (tuple, list)) and len(design) == 2 and design[0] is design[1]:
        design = design[0]
    if not isinstance(design, ControllerDesign):
        raise ValueError("design must be one ControllerDesign (identical axis controllers) for the complex-gain "
                         f"loops, got {type(design).__name__}; analyse coupling_modes(design) for different axes")
    return design


@dataclass(frozen=True)
class ComplexGainLoop:
    """The SISO loop of a design with a complex gain ``lambda``: ``A_i(lambda - 1)``, both switch modes.

    Parameters
    ----------
    design : ControllerDesign
        The controller of both axes.
    gain_at : {"input", "output"}
        The realisation (of the two-axis loop and of the SISO loop alike).
    """

    design: ControllerDesign
    gain_at: str = "input"

    def __post_init__(self):
        check_similar(self.design)
        check_gain_at(self.gain_at)

    def modes(self, lam: complex) -> list[np.ndarray]:
        """``[A_1(lambda - 1), A_2(lambda - 1)]`` (complex unless ``lambda`` is real)."""
        lam = complex(lam)
        if not np.isfinite(lam):
            raise ValueError(f"lambda must be a finite complex number, got {lam!r}")
        poly = self.design.polytope(self.gain_at)
        return [a0 + (lam - 1.0) * ad for a0, ad in zip(poly.A0, poly.Ad)]

    def radii(self, lam: complex) -> list[float]:
        """Spectral radius of each mode at the gain ``lambda``."""
        return [spectral_radius(a) for a in self.modes(lam)]

    def spectrum(self, M) -> list[np.ndarray]:
        """The eigenvalues of each common mode of the two-axis loop with ``M``: the union over
        ``lambda(M)`` of the SISO loops' (module docstring)."""
        per_gain = [[np.linalg.eigvals(a) for a in self.modes(lam)] for lam in coupling_gains(M)]
        return [np.concatenate([g[i] for g in per_gain]) for i in range(2)]


@dataclass(frozen=True)
class RotationBound:
    """The smallest constant rotation ``s R(theta)`` at which a frozen mode is unstable.

    Attributes
    ----------
    theta : tuple of float
        Per mode (open, closed): the smallest ``theta >= 0`` (rad) with ``rho(A_i(s e^(j theta) - 1))
        = 1``; ``inf`` if none up to the reach.  ``-theta`` gives the same spectrum.
    s : float
        The scale.
    """

    theta: tuple
    s: float

    @property
    def theta_unstable(self) -> float:
        """The smaller of the two, rad: a constant rotation beyond it has an unstable frozen mode."""
        return float(min(self.theta))

    @property
    def theta_unstable_deg(self) -> float:
        """:attr:`theta_unstable` in degrees."""
        return float(np.degrees(self.theta_unstable))


def destabilising_rotation(design, s: float = 1.0, gain_at: str = "input", step: float = np.radians(0.5),
                           reach: float = np.radians(90.0), xtol: float = 1e-10) -> RotationBound:
    """The destabilising constant rotation of the common law by frozen spectra of the complex-gain loop.

    Under the common law either mode can be held for ever (mode 1 without detection; mode 2 under
    ``hold="period"`` re-armed, or ``hold="level"``), so a constant ``M = s R(theta)`` at which a mode
    has an eigenvalue on or outside the unit circle admits a diverging (or non-decaying) response: no
    certificate of that switching class can reach it.

    Parameters
    ----------
    design : ControllerDesign
        Identical axis controllers (:func:`check_similar`).
    s : float, > 0
        Scale of ``M`` (``s = 1``: a pure rotation); the loop with the real gain error ``s - 1`` must
        be stable in both modes.
    gain_at : {"input", "output"}
    step, reach, xtol : float
        Scan step, largest ``theta`` and accuracy (rad) of
        :func:`repswitch.robustness.bounds.spectral.first_crossing`.
    """
    loop = ComplexGainLoop(check_similar(design), gain_at)
    s = check_positive(s, "s")
    r0 = loop.radii(s)
    if max(r0) >= 1.0:
        raise ValueError(f"the loop with the scale s = {s:g} (no rotation) is unstable (spectral radii "
                         f"{r0[0]:.6f}, {r0[1]:.6f}): no rotation bound around it")
    theta = tuple(float(first_crossing(lambda t, i=i: spectral_radius(loop.modes(s * np.exp(1j * t))[i]) - 1.0, 1.0,
                                       check_positive(step, "step"), check_positive(reach, "reach"), xtol, 1))
                  for i in range(2))
    return RotationBound(theta, s)
