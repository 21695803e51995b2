"""Is a set of Jacobian errors certified by the quadratic test (16)?  How far does it reach for a rotation?

The quadratic test asks for one ``P > 0`` with ``A' P A - P < 0`` for every mode matrix of the
two-axis loop (:mod:`~repswitch.jacobian.loop`) at every vertex of the polygon of
:mod:`~repswitch.jacobian.uncertainty`, the two-axis counterpart of (16).  The mode matrices are
affine in ``M`` and the condition is convex in the matrix, so such a ``P`` is a common Lyapunov
function of every ``A_k(M)``, ``M`` in the polygon: the loop is stable for any Jacobian error that
varies in time within the set, under arbitrary switching of the law's modes (common law: both axes
open or both closed; a law per axis: the four combinations).

Two backends (:data:`TESTS`).  ``"first-order"``: the vertices enter the first-order test of
:mod:`repswitch.robustness.quadratic.firstorder` as the modes of an
:class:`~repswitch.robustness.polytope.AffineModes` without uncertainty (one common ``P`` for all
of them is exactly (16) over the polygon), on the two-axis matrices (``80 x 80`` at ``N = 15``:
3240 unknowns; the interior point of :mod:`repswitch.robustness.quadratic.lmi` needs minutes
already at ``N = 7``, 1176 unknowns, and ends inaccurate); any law and axis designs.
``"multiplier"``: one design and the common law only, the multiplier test of the complex-gain
channel (:mod:`~repswitch.jacobian.kyp`), sufficient only, with 10 unknowns whatever ``N`` and the
certificate ``I_2 ⊗ P``.  Whatever the test says, a set is
*certified* only if the certificate also passes an independent re-check: ``eigvalsh`` of ``P`` and
of ``P - A' P A`` at every vertex, with the mode matrices built anew by interconnection with ``M``
in the loop (:func:`~repswitch.jacobian.loop.two_axis_loop`), not from
the affine form the test used.

For one design on both axes and the common law, the vertices ``a I + b E`` commute with the
rotations ``R(phi) ⊗ I`` of both axes' states, so a certificate averaged over them,
``[[X, -Y], [Y, X]]`` with ``X`` the mean of the two diagonal blocks and ``Y`` skew, is one too with no
smaller margin (the eigenvalues of each condition are those of ``P``'s, and ``lambda_min`` is
concave): ``x' P x = xi^H (X + j Y) xi`` with ``xi = x_x + j x_y``, a Hermitian certificate of the
complex-gain loop of :mod:`~repswitch.jacobian.complexgain`; and since the polygon is its own complex
conjugate, ``I_2 ⊗ X`` (``Y = 0``) is one too (:mod:`~repswitch.jacobian.kyp`).

:func:`certified_rotation` bisects the largest certified ``theta_max`` at a fixed scale below the
destabilising rotation of the frozen spectra (:func:`~repswitch.jacobian.complexgain.destabilising_rotation`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._validate import check_choice, check_positive
from ..closedloop import spectral_radius
from ..robustness.bounds.spectral import first_crossing
from ..robustness.certificate import (CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, LyapunovResult, check_margin,
                                      recheck)
from ..robustness.maps.search import bisection_leg
from ..robustness.polytope import AffineModes
from ..robustness.quadratic.firstorder import FirstOrderTest
from .complexgain import check_similar, destabilising_rotation
from .kyp import ComplexGainMultiplierTest
from ..plants import check_gain_at
from .loop import CouplingModes, axis_designs, coupling_modes, law_modes, two_axis_loop
from .uncertainty import MAX_THETA, RotationScaleSet, rotation

__all__ = ["TESTS", "Rechecked", "JacobianCertificate", "JacobianQuadraticTest", "loop_recheck", "RotationSearch",
           "frozen_rotation_bound", "certified_rotation"]

#: Backends of :class:`JacobianQuadraticTest`.
TESTS = ("first-order", "multiplier")


class Rechecked:
    """The verdict of a certificate that an independent re-check must confirm.

    For result objects with ``result`` (the backend's answer: ``certified``, ``margin`` and
    ``verdict``) and ``rechecked_margin`` (the re-check's normalised margin, ``None`` without a
    certificate): :class:`JacobianCertificate`, :class:`~repswitch.jacobian.dwell.FrozenJacobianDwell`.
    """

    @property
    def certified(self) -> bool:
        """The backend certified and the independent re-check confirms its margin."""
        return (self.result.certified and self.rechecked_margin is not None
                and self.rechecked_margin >= self.result.margin)

    @property
    def verdict(self) -> str:
        """``"certified"``; the backend's verdict when it did not certify; ``"inconclusive"`` when the
        independent re-check refutes the backend's certificate."""
        if self.certified:
            return CERTIFIED
        return INCONCLUSIVE if self.result.certified else self.result.verdict


@dataclass
class JacobianCertificate(Rechecked):
    """The verdict of the quadratic test over a set of Jacobian errors.

    Attributes
    ----------
    region : RotationScaleSet
        The set tested.
    law, gain_at : str
        The two-axis loop's law and realisation.
    result : LyapunovResult
        The backend's answer (its ``P`` in the coordinates it ran in).
    vertices : int
        Vertices of the polygon (each with every mode of the law).
    excess : float
        How far the polygon reaches beyond the set's hull
        (:meth:`~repswitch.jacobian.uncertainty.RotationScaleSet.excess`).
    rechecked_margin : float or None
        The independent re-check's normalised margin (``None`` when there is no certificate).
    P : ndarray or None
        The certificate in the loop's own coordinates, ``x' P x`` (state of
        :func:`~repswitch.jacobian.loop.two_axis_loop`).
    """

    region: RotationScaleSet
    law: str
    gain_at: str
    result: LyapunovResult
    vertices: int
    excess: float
    rechecked_margin: float | None = None
    P: np.ndarray | None = field(default=None, repr=False)

    def summary(self) -> dict:
        """JSON-friendly fields (no matrices)."""
        return {"theta_max_deg": float(np.degrees(self.region.theta_max)), "s_min": self.region.s_min,
                "s_max": self.region.s_max, "excess": self.excess, "vertices": self.vertices, "law": self.law,
                "gain_at": self.gain_at, "certified": self.certified, "verdict": self.verdict,
                "rechecked_margin": self.rechecked_margin, "test": self.result.summary()}


class JacobianQuadraticTest:
    """The quadratic test (16) of the two-axis loop over ``RotationScaleSet`` s; the loop's affine form is built once.

    Parameters
    ----------
    design : ControllerDesign or pair of them
        The axes' controllers (:func:`~repswitch.jacobian.loop.axis_designs`).
    law : {"common", "per-axis"}
    gain_at : {"input", "output"}
    tol : float
        Largest excess of the polygon over the set's hull (``||.||_2`` of ``M``).
    margin : float
        Normalised margin a certificate must reach (:func:`~repswitch.robustness.certificate.check_margin`).
    test : {"first-order", "multiplier"}
        The backend (:data:`TESTS`): the first-order test of (16) on the ``2 n`` two-axis states
        (:class:`~repswitch.robustness.quadratic.firstorder.FirstOrderTest`; any law and designs), or
        the multiplier test of the complex-gain channel
        (:class:`~repswitch.jacobian.kyp.ComplexGainMultiplierTest`: one design and the common law
        only, any other is refused with a ``ValueError``; sufficient only, 10 unknowns whatever
        ``N``).  Either certificate passes :func:`loop_recheck` before it certifies.
    **options
        Passed to the backend (first-order: e.g. ``max_iter``; multiplier: ``points``, ``solver``).
    """

    def __init__(self, design, law: str = "common", gain_at: str = "input", tol: float = 1e-3,
                 margin: float = DEFAULT_MARGIN, test: str = "first-order", **options):
        axis_designs(design), law_modes(law), check_gain_at(gain_at)     # refused here, before any matrix is built
        self.design, self.law, self.gain_at = design, law, gain_at
        self.tol = check_positive(tol, "tol")
        self.margin = check_margin(margin)
        self.test = check_choice(test, "test", TESTS)
        self.options = options
        self.multiplier = None
        if self.test == "multiplier":
            try:
                one = check_similar(design, law)
            except ValueError as exc:
                raise ValueError(f"test 'multiplier' needs the complex-gain loop: {exc}; or use test 'first-order'") \
                    from None
            self.multiplier = ComplexGainMultiplierTest(one, gain_at, self.margin, **options)

    @cached_property
    def modes(self) -> CouplingModes:
        """The law's two-axis mode matrices ``A + B M C`` (:func:`~repswitch.jacobian.loop.coupling_modes`), built
        when first used (the first-order test's vertices; the multiplier test needs them not)."""
        return coupling_modes(self.design, self.law, self.gain_at)

    def vertex_matrices(self, region: RotationScaleSet) -> list[np.ndarray]:
        """Every mode matrix at every vertex of the polygon (the affine form ``A + B M C``)."""
        return [a for V in region.vertices(self.tol) for a in self.modes.at(V)]

    def __call__(self, region: RotationScaleSet) -> JacobianCertificate:
        """Test the set ``region``."""
        if not isinstance(region, RotationScaleSet):
            raise ValueError(f"region must be a RotationScaleSet, got {type(region).__name__}")
        vertices = region.vertices(self.tol)
        if self.multiplier is not None:
            return self._multiplier_certificate(region, vertices)
        modes = AffineModes.certain(*self.vertex_matrices(region))
        test = FirstOrderTest(modes, margin=self.margin, **self.options)
        result = test(0.0, 0.0)
        cert = JacobianCertificate(region, self.law, self.gain_at, result, len(vertices),
                                   region.excess(region.pieces(self.tol)))
        if result.certified:
            cert.rechecked_margin = loop_recheck(self.design, vertices, self.law, self.gain_at, result.P[0],
                                                 test.scaling)
            cert.P = test.scaling.T @ result.P[0] @ test.scaling
        return cert

    def _multiplier_certificate(self, region: RotationScaleSet, vertices) -> JacobianCertificate:
        """The complex-gain multiplier test on the polygon's gain errors ``g_k - 1``; its ``P`` (SISO)
        re-checked as ``I_2 ⊗ P`` on the two-axis matrices (:mod:`~repswitch.jacobian.kyp`)."""
        result = self.multiplier.polygon(region.polygon(self.tol) - 1.0)
        cert = JacobianCertificate(region, self.law, self.gain_at, result, len(vertices),
                                   region.excess(region.pieces(self.tol)))
        if result.certified:
            S = np.kron(np.eye(2), self.multiplier.scaling)
            P = np.kron(np.eye(2), result.P[0])
            cert.rechecked_margin = loop_recheck(self.design, vertices, self.law, self.gain_at, P, S)
            cert.P = S.T @ P @ S
        return cert


def loop_recheck(design, vertices, law: str, gain_at: str, P: np.ndarray, S: np.ndarray) -> float:
    """The independent re-check: the normalised margin (:func:`~repswitch.robustness.certificate.recheck`)
    of ``P`` (in the coordinates ``z = S x``) on ``P - A' P A`` for every mode of ``law`` at every
    vertex matrix, the loop built anew by :func:`~repswitch.jacobian.loop.two_axis_loop`."""
    Sinv = np.linalg.inv(S)
    fresh = [S @ np.asarray(two_axis_loop(design, V, m, gain_at).A) @ Sinv for V in vertices for m in law_modes(law)]
    return recheck([P], [(0, A, 0) for A in fresh])


@dataclass
class RotationSearch:
    """The largest certified rotation at a fixed scale, beside the destabilising one.

    Attributes
    ----------
    theta_max : float
        Largest certified ``theta_max`` found (rad; 0 if not even ``M = s I`` is certified).
    theta_unstable : float
        The destabilising constant rotation of the frozen spectra (rad, :func:`frozen_rotation_bound`).
    s : float
        The scale.
    certificate : JacobianCertificate or None
        The certificate of ``theta_max``.
    history : list of dict
        Every test: ``theta_deg``, ``verdict``, ``margin``, ``seconds``.
    seconds : float
    """

    theta_max: float
    theta_unstable: float
    s: float
    certificate: JacobianCertificate | None
    history: list
    seconds: float

    def summary(self) -> dict:
        """JSON-friendly fields: ``theta_max_deg`` (certified), ``theta_unstable_deg`` (destabilising)."""
        return {"theta_max_deg": float(np.degrees(self.theta_max)),
                "theta_unstable_deg": float(np.degrees(self.theta_unstable)), "s": self.s,
                "tests": len(self.history), "seconds": self.seconds,
                "certificate": None if self.certificate is None else self.certificate.summary()}


def frozen_rotation_bound(test: JacobianQuadraticTest, s: float = 1.0, step: float = np.radians(0.5),
                          reach: float = MAX_THETA) -> float:
    """The smallest constant rotation ``theta >= 0`` (rad) at which a mode of ``test``'s law has an
    eigenvalue on the unit circle, ``M = s R(theta)``.

    One design and the common law: the complex-gain loops
    (:func:`~repswitch.jacobian.complexgain.destabilising_rotation`).  Otherwise (a law per axis,
    different axes) the two-axis mode matrices as they are, scanned and refined by
    :func:`repswitch.robustness.bounds.spectral.first_crossing`; ``inf`` if no mode is unstable up to
    ``reach``.  Every mode may be held for ever under ``hold="period"``, so no certificate of the
    law's switching reaches beyond it.
    """
    s = check_positive(s, "s")
    try:
        check_similar(test.design, test.law)
    except ValueError:
        return min(float(first_crossing(lambda t, k=k: spectral_radius(test.modes.at(rotation(t, s))[k]) - 1.0,
                                        1.0, step, reach, 1e-10, 1)) for k in range(len(test.modes.modes)))
    return destabilising_rotation(test.design, s, test.gain_at, step, reach).theta_unstable


def certified_rotation(test: JacobianQuadraticTest, s: float = 1.0, tol_deg: float = 0.1) -> RotationSearch:
    """Bisect the largest ``theta_max`` of ``RotationScaleSet(theta_max, s, s)`` certified by ``test``.

    The bracket is ``[0, theta_unstable]`` (:func:`frozen_rotation_bound`: beyond it no certificate
    exists; at most :data:`~repswitch.jacobian.uncertainty.MAX_THETA`) and is narrowed by
    :func:`repswitch.robustness.maps.search.bisection_leg` to ``tol_deg`` degrees, its secant steps on
    the re-checked margin (the multiplier test: on its frequency margin ``gamma``, continuous in
    ``theta`` and of either sign); a test that is not certified (inconclusive included) counts as a
    failure.  ``history``'s ``margin`` is the re-checked one (``<= 0`` for a failure).

    Parameters
    ----------
    test : JacobianQuadraticTest
    s : float, > 0
    tol_deg : float, > 0
    """
    start = time.perf_counter()
    s = check_positive(s, "s")
    tol = np.radians(check_positive(tol_deg, "tol_deg"))
    bound = frozen_rotation_bound(test, s)
    history, best = [], {}

    def check(theta, _, leg):
        cert = test(RotationScaleSet(theta, s, s))
        r = cert.result
        margin = cert.rechecked_margin if cert.certified else min(r.checked_margin or -np.inf, 0.0)
        history.append({"theta_deg": float(np.degrees(theta)), "verdict": cert.verdict, "margin": margin,
                        "seconds": r.seconds})
        if cert.certified and theta >= best.get("theta", -1.0):
            best.update(theta=theta, cert=cert)
        return cert.certified, margin if r.signed_margin is None else r.signed_margin

    ok, m0 = check(0.0, 0.0, "rotation")
    if not ok:
        return RotationSearch(0.0, bound, s, None, history, time.perf_counter() - start)
    theta = bisection_leg(check, lambda x: (x, x), tol, "rotation", min(bound, MAX_THETA), m0)
    return RotationSearch(float(theta), bound, s, best.get("cert"), history, time.perf_counter() - start)
