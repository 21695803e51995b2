"""A bound on the predictor that keeps every frozen snapshot of the loop robust to the gain error.

With the predictor frozen, ``p̃ = F v``, the switch-open loop has the characteristic factor
``1 + (1 + delta) P̂ C + delta F z^-d`` (:mod:`repswitch.predictive`), i.e.
``(1 + P̂ C) (1 + delta T_F)`` with

    T_F = (P̂ C + F z^-d) / (1 + P̂ C).

By the small-gain theorem the loop stays stable for every (even complex) ``|delta| <= delta_bar``
if ``delta_bar |T_F(e^jw)| < 1`` at all frequencies.  For a change predictor
``F = 1 + (1 - z^-1) G`` the map ``G -> T_F`` is affine, ``T_F = T_0 + T_1(G)``, where ``T_0`` (the
"hold" predictor ``F = 1``) has ``max |T_0| ≈ 2.01`` for the endoscope loop with ``C = 4`` (so any
``delta_bar < 0.496`` is reachable).  :meth:`FeedbackBound.scale` returns the largest ``t`` in
``[0, 1]`` with ``delta_bar |T_0 + t T_1(G)| <= 1 - slack`` on a frequency grid: scaling the
learnt ``G`` by ``t`` is a projection onto a convex set along the segment to the hold predictor.
The grid only shapes the predictor; stability of a snapshot is certified exactly by the
multiplier test of :mod:`repswitch.robustness.kyp` on the frozen loop's state space.
"""
from __future__ import annotations

import numpy as np

from .._validate import check_finite, check_int

__all__ = ["FeedbackBound", "sensitivity"]


def sensitivity(model, C):
    """``(num, den)`` in powers of ``z^-1`` of ``S = 1 / (1 + P̂ C) = A Dc / (A Dc + z^-d B Nc)``.

    The weighting of the RLS fit (:class:`~.rls.RLSPredictor`): at ``delta = 0`` the image error
    is ``S`` times the prediction error.
    """
    from ..schemes import lti_zinv

    nc, dc = lti_zinv(C, model.Ts, "C")
    num = np.convolve(model.a, dc)
    bz = np.r_[np.zeros(model.d), model.b]
    other = np.convolve(bz, nc)
    den = np.zeros(max(num.size, other.size))
    den[:num.size] += num
    den[:other.size] += other
    return num / den[0], den / den[0]


class FeedbackBound:
    """Small-gain bound ``delta_bar |T_F| <= 1 - slack`` for change predictors (module docstring).

    Parameters
    ----------
    model : DiscretePlant
        ``P̂``.
    C : float or discrete SISO LTI
        Feedback controller.
    delta_bar : float
        Gain-error radius to keep every snapshot robust to, in ``(0, 1)``.
    points : int
        Frequency grid on ``(0, pi]``.
    slack : float
        Safety factor in ``[0, 0.5)``.
    """

    def __init__(self, model, C, delta_bar: float = 0.4, points: int = 512, slack: float = 0.05):
        from ..schemes import lti_zinv

        self.delta_bar = check_finite(delta_bar, "delta_bar")
        if not 0.0 < self.delta_bar < 1.0:
            raise ValueError(f"delta_bar must lie in (0, 1), got {self.delta_bar}")
        self.slack = check_finite(slack, "slack")
        if not 0.0 <= self.slack < 0.5:
            raise ValueError(f"slack must lie in [0, 0.5), got {self.slack}")
        points = check_int(points, "points", minimum=16)
        self.omega = np.linspace(np.pi / points, np.pi, points)
        zi = np.exp(-1j * self.omega)
        nc, dc = lti_zinv(C, model.Ts, "C")
        PC = model.frequency_response(self.omega / model.Ts) * np.polyval(nc[::-1], zi) / np.polyval(dc[::-1], zi)
        self._zi = zi
        self._T0 = (PC + zi ** model.d) / (1.0 + PC)
        self._T1_unit = (1.0 - zi) * zi ** model.d / (1.0 + PC)      # times G(e^jw)
        self.limit = (1.0 - self.slack) / self.delta_bar
        worst = float(np.abs(self._T0).max())
        if worst >= self.limit:
            raise ValueError(f"delta_bar = {self.delta_bar} is out of reach for this loop: even the hold predictor "
                             f"has max |T_F| = {worst:.3f}; delta_bar must be < {(1 - self.slack) / worst:.3f}")
        self._powers = {}

    def _G(self, taps):
        n = taps.size
        if n not in self._powers:
            self._powers[n] = self._zi[:, None] ** np.arange(n)[None, :]
        return self._powers[n] @ taps

    def gain(self, taps) -> float:
        """``max_w |T_F(e^jw)|`` for the change predictor ``G = sum taps[i] z^-i``."""
        return float(np.abs(self._T0 + self._T1_unit * self._G(np.asarray(taps, dtype=float))).max())

    def scale(self, taps) -> float:
        """Largest ``t`` in ``[0, 1]`` with ``|T_0 + t T_1(G)| <= limit`` on the grid."""
        T1 = self._T1_unit * self._G(np.asarray(taps, dtype=float))
        a = np.abs(T1) ** 2
        b = np.real(self._T0 * np.conj(T1))
        c = np.abs(self._T0) ** 2 - self.limit ** 2                    # < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            roots = np.where(a > 0, (-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / a, np.inf)
        return float(min(1.0, roots.min()))
