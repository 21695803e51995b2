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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robustness.certificate import recheck
from ..robustness.dwell.lyapunov import DwellResult, FrozenDwellTest, Powers
from ..robustness.polytope import AffineModes
from ..switching import SwitchingLaw
from .certificate import Rechecked
from .complexgain import check_similar
from .loop import check_coupling, coupling_modes, law_modes, two_axis_loop

__all__ = ["FrozenJacobianDwell", "frozen_dwell"]


@dataclass
class FrozenJacobianDwell(Rechecked):
    """A dwell certificate of the common law at one constant ``M``.

    Attributes
    ----------
    M : (2, 2) ndarray
    dwell : int
        Shortest closed run of the law (samples).
    result : DwellResult
        The dwell test's answer (coordinates of its scaling).
    rechecked_margin : float or None
        The re-check on matrices built anew (``None`` when there is no certificate).
    """

    M: np.ndarray
    dwell: int
    result: DwellResult
    rechecked_margin: float | None = None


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
    design = check_similar(design)
    law = design.law
    if not (isinstance(law, SwitchingLaw) and law.hold == "period" and law.gate == "action"):
        raise ValueError("the dwell test applies to the paper's gate with hold='period' (closed runs of at least N "
                         f"samples), got the law {law!r}")
    M = check_coupling(M)
    modes = coupling_modes(design, "common", gain_at)
    test = FrozenDwellTest(AffineModes.certain(*modes.at(M)), design.N, **options)
    result = test(0.0)
    out = FrozenJacobianDwell(M, design.N, result)
    if result.certified:
        S = test.scaling
        Sinv = np.linalg.inv(S)
        fresh = Powers([S @ np.asarray(two_axis_loop(design, M, m, gain_at).A) @ Sinv for m in law_modes("common")])
        out.rechecked_margin = recheck(result.P, [(e.source, fresh.word(e.runs), e.target) for e in result.graph.edges])
    return out
