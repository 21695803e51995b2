"""Is the two-axis loop stable for one constant Jacobian error under the common law's dwell times?

The quadratic test (:mod:`~repswitch.jacobian.certificate`) proves stability for every ``M`` of a
set varying in time and arbitrary switching.  A Jacobian error is a constant of the set-up, and the common law with
``hold="period"`` closes the switch of both axes for at least ``N`` samples
(:mod:`repswitch.switching`): the two-axis modes at one constant ``M`` enter
:class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest` (conditions (D1) on a graph of the
law's signals) as a certain pair of modes.  A certificate proves that one ``M`` only (e.g. one
rotation ``R(theta)``; ``R(-theta)`` is similar to it by the reflection ``diag(1, -1)`` of both
axes, which the identical axis controllers commute with).

Beside the dwell test's own ``eigvalsh`` re-check, the certificate is re-checked on the graph's
word products formed from mode matrices built anew by interconnection with ``M`` in the loop
(:func:`~repswitch.jacobian.loop.two_axis_loop`).

:func:`dwell_rotation` bisects the largest constant rotation ``s R(theta)`` with such a certificate
below the destabilising one of the frozen spectra
(:func:`~repswitch.jacobian.complexgain.destabilising_rotation`): both modes can be held for ever
under the law, so nothing beyond that bound is certifiable.  Its certificate proves the rotation
it returns (and ``R(-theta)``), not the rotations below it: each ``M`` needs its own.
:mod:`~repswitch.jacobian.stored` keeps it and re-checks it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._validate import check_positive
from ..robustness.certificate import recheck
from ..robustness.maps.search import bisection_leg
from ..robustness.dwell.lyapunov import DwellResult, FrozenDwellTest, Powers
from ..robustness.polytope import AffineModes
from ..switching import SwitchingLaw
from .certificate import Rechecked
from .complexgain import check_similar, destabilising_rotation
from .loop import check_coupling, coupling_modes, law_modes, two_axis_loop
from .uncertainty import rotation

__all__ = ["FrozenJacobianDwell", "check_dwell_law", "frozen_dwell", "DwellRotation", "dwell_rotation"]


@dataclass
class FrozenJacobianDwell(Rechecked):
    """A dwell certificate of the common law at one constant ``M``.

    Attributes
    ----------
    M : (2, 2) ndarray
    dwell : int
        Shortest closed run of the law (samples).
    result : DwellResult
        The dwell test's answer: its node matrices ``result.P`` in the coordinates ``z = S x`` of
        the test's scaling ``S``.
    rechecked_margin : float or None
        The re-check on matrices built anew (``None`` when there is no certificate).
    scaling : ndarray or None
        ``S`` (``x`` the state of :func:`~repswitch.jacobian.loop.two_axis_loop`).
    """

    M: np.ndarray
    dwell: int
    result: DwellResult
    rechecked_margin: float | None = None
    scaling: np.ndarray | None = None


def check_dwell_law(design):
    """The one design of both axes (:func:`~repswitch.jacobian.complexgain.check_similar`); raise unless its
    law has the dwell time of the dwell test (the paper's gate, ``hold="period"``)."""
    design = check_similar(design)
    law = design.law
    if not (isinstance(law, SwitchingLaw) and law.hold == "period" and law.gate == "action"):
        raise ValueError("the dwell test applies to the paper's gate with hold='period' (closed runs of at least N "
                         f"samples), got the law {law!r}")
    return design


def frozen_dwell(design, M, gain_at: str = "input", **options) -> FrozenJacobianDwell:
    """The dwell certificate (D1) of the two-axis loop at the constant ``M`` under the common law.

    Parameters
    ----------
    design : ControllerDesign
        One design for both axes whose law is :class:`~repswitch.switching.SwitchingLaw` with
        ``hold="period"`` (closed runs of at least ``N`` samples, no bound on open runs).
    M : (2, 2) array_like
    gain_at : {"input", "output"}
    **options
        Passed to :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`.
    """
    design = check_dwell_law(design)
    M = check_coupling(M)
    modes = coupling_modes(design, "common", gain_at)
    test = FrozenDwellTest(AffineModes.certain(*modes.at(M)), design.N, **options)
    result = test(0.0)
    out = FrozenJacobianDwell(M, design.N, result, scaling=test.scaling)
    if result.certified:
        S = test.scaling
        Sinv = np.linalg.inv(S)
        fresh = Powers([S @ np.asarray(two_axis_loop(design, M, m, gain_at).A) @ Sinv for m in law_modes("common")])
        out.rechecked_margin = recheck(result.P, [(e.source, fresh.word(e.runs), e.target) for e in result.graph.edges])
    return out


@dataclass
class DwellRotation:
    """The largest constant rotation certified under the common law's dwell times, beside the destabilising one.

    Attributes
    ----------
    theta : float
        Largest certified ``theta`` found (rad; 0 if not even ``M = s I`` is certified).
    theta_unstable : float
        The destabilising constant rotation of the frozen spectra (rad).
    s : float
    gain_at : str
    certificate : FrozenJacobianDwell or None
        The certificate at ``theta``.
    history : list of dict
        Every test: ``theta_deg``, ``verdict``, ``margin``.
    seconds : float
    """

    theta: float
    theta_unstable: float
    s: float
    gain_at: str
    certificate: FrozenJacobianDwell | None
    history: list
    seconds: float


def dwell_rotation(design, s: float = 1.0, gain_at: str = "input", tol_deg: float = 0.05,
                   **options) -> DwellRotation:
    """Bisect the largest ``theta`` whose constant ``M = s R(theta)`` has a dwell certificate (:func:`frozen_dwell`).

    The bracket is ``[0, theta_unstable]`` (:func:`~repswitch.jacobian.complexgain.destabilising_rotation`),
    narrowed by :func:`repswitch.robustness.maps.search.bisection_leg` on the re-checked margin to
    ``tol_deg`` degrees; a test that does not certify counts as a failure.

    Parameters
    ----------
    design : ControllerDesign
        As :func:`frozen_dwell`.
    s : float, > 0
    gain_at : {"input", "output"}
    tol_deg : float, > 0
    **options
        Passed to :func:`frozen_dwell` (e.g. ``form="gc"``).
    """
    start = time.perf_counter()
    s = check_positive(s, "s")
    tol = np.radians(check_positive(tol_deg, "tol_deg"))
    bound = destabilising_rotation(design, s, gain_at).theta_unstable
    history, best = [], {}

    def check(theta, _, leg):
        cert = frozen_dwell(design, rotation(theta, s), gain_at, **options)
        margin = cert.rechecked_margin if cert.certified else min(cert.result.checked_margin or -np.inf, 0.0)
        history.append({"theta_deg": float(np.degrees(theta)), "verdict": cert.verdict, "margin": margin})
        if cert.certified and theta >= best.get("theta", -1.0):
            best.update(theta=theta, cert=cert)
        return cert.certified, margin

    ok, m0 = check(0.0, 0.0, "rotation")
    theta = bisection_leg(check, lambda x: (x, x), tol, "rotation", bound, m0) if ok else 0.0
    return DwellRotation(float(theta), bound, s, gain_at, best.get("cert"), history, time.perf_counter() - start)
