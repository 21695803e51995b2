"""A bound on the predictor that keeps every frozen snapshot of the loop robust to the gain error.

With the predictor frozen, ``p̃ = F v``, the switch-open loop has the characteristic factor
``1 + (1 + delta) P̂ C + delta F z^-d`` (:mod:`repswitch.predictive`), i.e.
``(1 + P̂ C) (1 + delta T_F)`` with

    T_F = (P̂ C + F z^-d) / (1 + P̂ C).

The nominal loop (``delta = 0``) is stable; as a *real* ``delta`` grows from 0, a root reaches the
unit circle only where ``1 + delta T_F(e^jw) = 0``, i.e. where ``T_F`` is real and equal to
``-1 / delta``.  So if ``-1 / delta_max < Re T_F(e^jw) < 1 / |delta_min|`` at every frequency
(a vertical strip, a convex set) the frozen loop is stable for every constant
``delta in [delta_min, delta_max]``.  For a change predictor ``F = 1 + (1 - z^-1) G`` the map
``G -> T_F`` is affine, ``T_F = T_0 + T_1(G)``, with ``T_0`` the "hold" predictor ``F = 1``.
:meth:`FeedbackBound.scale` returns the largest ``t`` in ``[0, 1]`` that keeps
``T_0 + t T_1(G)`` in the strip shrunk by ``1 - slack`` on a frequency grid: scaling the learnt
``G`` by ``t`` is a projection onto a convex set along the segment to the hold predictor.  The
grid only shapes the predictor; a snapshot's stability (also under switching and a time-varying
``delta``) is certified exactly by the multiplier test of :mod:`repswitch.robustness.kyp` on the
frozen loop's state space.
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
    """Strip bound ``-1/delta_max < Re T_F < 1/|delta_min|`` for change predictors (module docstring).

    Parameters
    ----------
    model : DiscretePlant
        ``P̂``.
    C : float or discrete SISO LTI
        Feedback controller.
    delta_min, delta_max : float
        Gain-error interval every frozen snapshot must stay stable in, ``-1 < delta_min < 0 <
        delta_max``.
    points : int
        Frequency grid on ``(0, pi]``.
    slack : float
        Safety factor in ``[0, 0.5)``: the strip is shrunk to ``1 - slack`` of its width.
    """

    def __init__(self, model, C, delta_min: float = -0.4, delta_max: float = 0.4, points: int = 512,
                 slack: float = 0.05):
        from ..schemes import lti_zinv

        self.delta_min = check_finite(delta_min, "delta_min")
        self.delta_max = check_finite(delta_max, "delta_max")
        if not -1.0 < self.delta_min < 0.0 < self.delta_max:
            raise ValueError(f"the interval must satisfy -1 < delta_min < 0 < delta_max, got "
                             f"[{self.delta_min}, {self.delta_max}]")
        self.slack = check_finite(slack, "slack")
        if not 0.0 <= self.slack < 0.5:
            raise ValueError(f"slack must lie in [0, 0.5), got {self.slack}")
        points = check_int(points, "points", minimum=16)
        self.omega = np.linspace(np.pi / points, np.pi, points)
        zi = np.exp(-1j * self.omega)
        nc, dc = lti_zinv(C, model.Ts, "C")
        PC = model.frequency_response(self.omega / model.Ts) * np.polyval(nc[::-1], zi) / np.polyval(dc[::-1], zi)
        self._T0 = ((PC + zi ** model.d) / (1.0 + PC)).real
        self._T1_unit = (1.0 - zi) * zi ** model.d / (1.0 + PC)      # times G(e^jw)
        self.lower = -(1.0 - self.slack) / self.delta_max
        self.upper = (1.0 - self.slack) / -self.delta_min
        if not (self.lower < self._T0.min() and self._T0.max() < self.upper):
            raise ValueError(f"[{self.delta_min}, {self.delta_max}] is out of reach for this loop: even the hold "
                             f"predictor has Re T_F in [{self._T0.min():.3f}, {self._T0.max():.3f}]")
        self._powers = {}

    def _G(self, taps):
        """``G(e^jw)`` on the grid (real and imaginary parts as two real products: fast BLAS)."""
        n = taps.size
        if n not in self._powers:
            k = np.arange(n)[None, :]
            self._powers[n] = (np.ascontiguousarray(np.cos(self.omega[:, None] * k)),
                               np.ascontiguousarray(-np.sin(self.omega[:, None] * k)))
        re, im = self._powers[n]
        return re @ taps + 1j * (im @ taps)

    def real_part(self, taps) -> np.ndarray:
        """``Re T_F(e^jw)`` on the grid for the change predictor ``G = sum taps[i] z^-i``."""
        return self._T0 + (self._T1_unit * self._G(np.asarray(taps, dtype=float))).real

    def scale(self, taps) -> float:
        """Largest ``t`` in ``[0, 1]`` with ``lower <= Re(T_0 + t T_1(G)) <= upper`` on the grid."""
        r1 = (self._T1_unit * self._G(np.asarray(taps, dtype=float))).real
        with np.errstate(divide="ignore", invalid="ignore"):
            t_up = np.where(r1 > 0, (self.upper - self._T0) / r1, np.inf)
            t_lo = np.where(r1 < 0, (self.lower - self._T0) / r1, np.inf)
        return float(min(1.0, t_up.min(), t_lo.min()))
