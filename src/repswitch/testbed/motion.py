"""Target motion of the test bed (paper §IV, Fig. 13): breathing-like periodic motion and a manual push.

All positions are image displacements of the tracked feature in pixels (px), times in
seconds (s); a motion is a function of an array of times returning an array of shape
``(len(t), 2)`` (columns: image axes x and y).

* :class:`DeviceMotion`: the motorized device carrying the organ model, strictly
  periodic (``T = 5 s`` in the paper) with a breathing-like, non-sinusoidal shape.
* :class:`HumanBreathing`: the same shape, but the period and amplitude of each
  cycle are drawn at random (seeded) around their means: what a fixed-``N`` PRC
  does not model.
* :class:`Push`: the surgeon's hand pushing the tissue, a minimum-jerk displacement
  (the classic model of a human reaching movement) that is then held.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_int, check_positive

__all__ = ["breathing_shape", "DeviceMotion", "HumanBreathing", "Push", "TargetMotion"]


def breathing_shape(phase, n: int = 2, asymmetry: float = 0.3):
    """Unit breathing cycle ``sin^(2n)(pi w(phase))``, 0 at end-expiration, peak 1.

    A Lujan-type profile (the ``cos^(2n)`` model of :func:`repswitch.scenarios.breathing`
    shifted so that the cycle starts at rest) on a warped phase
    ``w = phase + asymmetry sin(2 pi phase) / (2 pi)``: inspiration (rise) is shorter than
    expiration when ``asymmetry > 0``.  ``w`` is monotone for ``|asymmetry| < 1`` and the
    profile is ``2n - 1`` times continuously differentiable across cycle boundaries.

    Parameters
    ----------
    phase : array_like
        Phase in cycles; the shape is 1-periodic.
    n : int
        Exponent (>= 1); larger ``n`` gives a longer rest at end-expiration.
    asymmetry : float
        Inspiration/expiration asymmetry in ``(-1, 1)``.
    """
    phase = np.asarray(phase, dtype=float) % 1.0
    w = phase + asymmetry * np.sin(2 * np.pi * phase) / (2 * np.pi)
    return np.sin(np.pi * w) ** (2 * n)


def _check_shape(n, asymmetry):
    check_int(n, "shape_n", minimum=1)
    a = check_finite(asymmetry, "asymmetry")
    if not -1.0 < a < 1.0:
        raise ValueError(f"asymmetry must lie in (-1, 1) for a monotone phase warp, got {a}")


def _pair(values, name):
    arr = np.asarray(values, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be two finite numbers (x, y), got {values!r}")
    return arr


@dataclass(frozen=True)
class DeviceMotion:
    """Strictly periodic motion of the motorized device.

    Parameters
    ----------
    period : float
        Period ``T`` in s (the paper's device: 5 s).
    amplitude : (float, float)
        Peak-to-peak displacement along the image axes x and y, px.
    shape_n, asymmetry
        Shape of the cycle, see :func:`breathing_shape`.
    lag : float
        Delay of the x motion behind the y motion, in cycles (a slightly open loop path
        in the image, as an organ seen obliquely).
    """

    period: float = 5.0
    amplitude: tuple = (30.0, 90.0)
    shape_n: int = 2
    asymmetry: float = 0.3
    lag: float = 0.05

    def __post_init__(self):
        check_positive(self.period, "period")
        _pair(self.amplitude, "amplitude")
        _check_shape(self.shape_n, self.asymmetry)
        check_finite(self.lag, "lag")

    def __call__(self, t) -> np.ndarray:
        """Displacement (px), shape ``(len(t), 2)``."""
        phase = np.asarray(t, dtype=float) / self.period
        amp = _pair(self.amplitude, "amplitude")
        x = breathing_shape(phase - self.lag, self.shape_n, self.asymmetry)
        y = breathing_shape(phase, self.shape_n, self.asymmetry)
        return np.column_stack([amp[0] * x, amp[1] * y])


@dataclass(frozen=True)
class HumanBreathing:
    """Breathing with cycle-to-cycle variability of period and amplitude.

    Cycle ``i`` lasts ``T_i = period (1 + period_cv eps_i)`` and has the amplitude
    ``amplitude (1 + amplitude_cv eta_i)``, with ``eps_i, eta_i`` independent standard
    normal draws clipped to ``[-3, 3]``; the cycles follow each other without a gap and
    each starts and ends at rest, so the motion stays smooth.

    Parameters
    ----------
    period : float
        Mean period in s.
    amplitude : (float, float)
        Mean peak-to-peak displacement along x and y, px.
    period_cv, amplitude_cv : float
        Coefficients of variation (standard deviation / mean, dimensionless) of the
        cycle's period and amplitude, in ``[0, 0.3]``.
    shape_n, asymmetry, lag
        As for :class:`DeviceMotion` (``lag`` in cycles).
    seed : int
        Seed of the cycle generator.
    """

    period: float = 5.0
    amplitude: tuple = (30.0, 90.0)
    period_cv: float = 0.05
    amplitude_cv: float = 0.05
    shape_n: int = 2
    asymmetry: float = 0.3
    lag: float = 0.05
    seed: int = 0

    def __post_init__(self):
        check_positive(self.period, "period")
        _pair(self.amplitude, "amplitude")
        for name in ("period_cv", "amplitude_cv"):
            v = check_finite(getattr(self, name), name)
            if not 0.0 <= v <= 0.3:
                raise ValueError(f"{name} must lie in [0, 0.3], got {v}")
        _check_shape(self.shape_n, self.asymmetry)
        check_finite(self.lag, "lag")
        check_int(self.seed, "seed", minimum=0)

    def cycles(self, duration: float):
        """Start times (s), periods (s) and amplitude factors of the cycles covering ``[-period, duration]``."""
        rng = np.random.default_rng(self.seed)
        n = int(np.ceil((duration + self.period) / (self.period * (1 - 3 * self.period_cv)))) + 2
        draws = np.clip(rng.standard_normal((n, 2)), -3, 3)  # row i: cycle i, whatever n is
        eps, eta = draws[:, 0], draws[:, 1]
        periods = self.period * (1 + self.period_cv * eps)
        starts = -self.period + np.concatenate([[0.0], np.cumsum(periods[:-1])])
        return starts, periods, 1 + self.amplitude_cv * eta

    def __call__(self, t) -> np.ndarray:
        """Displacement (px), shape ``(len(t), 2)``."""
        t = np.asarray(t, dtype=float)
        starts, periods, gains = self.cycles(float(t.max(initial=0.0)))
        i = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, starts.size - 1)
        phase = (t - starts[i]) / periods[i]
        amp = _pair(self.amplitude, "amplitude")
        x = breathing_shape(phase - self.lag, self.shape_n, self.asymmetry)
        y = breathing_shape(phase, self.shape_n, self.asymmetry)
        return gains[i, None] * np.column_stack([amp[0] * x, amp[1] * y])


@dataclass(frozen=True)
class Push:
    """A manual push: minimum-jerk displacement from 0 to ``amplitude``, then held.

    ``p(t) = amplitude (10 s^3 - 15 s^4 + 6 s^5)``, ``s = clip((t - time) / duration, 0, 1)``.

    Parameters
    ----------
    time : float
        Start of the push, s.
    amplitude : (float, float)
        Held displacement along x and y, px.
    duration : float
        Duration of the movement, s (> 0).
    """

    time: float
    amplitude: tuple = (0.0, 100.0)
    duration: float = 0.3

    def __post_init__(self):
        check_finite(self.time, "push time")
        _pair(self.amplitude, "push amplitude")
        check_positive(self.duration, "push duration")

    def __call__(self, t) -> np.ndarray:
        """Displacement (px), shape ``(len(t), 2)``."""
        s = np.clip((np.asarray(t, dtype=float) - self.time) / self.duration, 0.0, 1.0)
        profile = s**3 * (10 - 15 * s + 6 * s**2)
        return profile[:, None] * _pair(self.amplitude, "push amplitude")


@dataclass(frozen=True)
class TargetMotion:
    """Sum of a breathing source and any number of pushes (px)."""

    breathing: object
    pushes: tuple = ()

    def __call__(self, t) -> np.ndarray:
        out = np.asarray(self.breathing(t), dtype=float)
        for push in self.pushes:
            out = out + push(t)
        return out
