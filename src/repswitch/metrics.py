"""Performance measures of a run or a recorded trace (Fig. 13 and the comparison of the schemes).

Every function takes the time ``t`` (s, increasing) and a signal sampled on it
(usually the image error ``Yd - R`` in px); windows are half-open ``[t0, t1)``.
"""
from __future__ import annotations

import numpy as np

from ._validate import check_finite, check_positive

__all__ = ["window", "peak", "rms", "push_overshoot", "push_excess", "period_peaks", "period_rms", "residual_rms",
           "convergence_time", "rise_time", "switch_closings", "closings_per_minute",
           "closed_fraction"]

_EPS = 1e-9


def _arrays(t, x):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape != t.shape:
        raise ValueError(f"t and the signal must be 1-D arrays of the same length, got {t.shape} and {x.shape}")
    return t, x


def window(t, t0: float, t1: float) -> np.ndarray:
    """Mask of the samples with ``t0 <= t < t1`` (tolerant to rounding of ``t``)."""
    t = np.asarray(t, dtype=float)
    return (t >= t0 - _EPS) & (t < t1 - _EPS)


def _in(t, x, t0, t1):
    t, x = _arrays(t, x)
    m = window(t, t0, t1)
    if not m.any():
        raise ValueError(f"no sample in the window [{t0}, {t1}) s (data cover [{t[0]}, {t[-1]}] s)")
    return x[m]


def peak(t, x, t0: float, t1: float) -> float:
    """``max |x|`` over ``[t0, t1)``."""
    return float(np.max(np.abs(_in(t, x, t0, t1))))


def rms(t, x, t0: float, t1: float) -> float:
    """Root mean square of ``x`` over ``[t0, t1)``."""
    return float(np.sqrt(np.mean(_in(t, x, t0, t1) ** 2)))


def push_overshoot(t, error, t_push: float, period: float) -> float:
    """Peak image error (px) in the period that starts with the push: Fig. 13's "overshoot"."""
    return peak(t, error, t_push, t_push + check_positive(period, "period"))


def push_excess(t, effect, baseline, t_end: float, period: float, periods=(1, 2)) -> list[float]:
    """What a scheme adds to a push after it has ended, px: one value per period ``j`` of ``periods``::

        max |effect| - max |baseline|   over [t_end + j T, t_end + (j + 1) T)

    where ``effect`` is the image error of a run minus that of the same run without the push, and
    ``baseline`` the same difference for the reference controller (``C`` alone, the PRC never
    active).  ``t_end`` is the push's release (its start for a push that is held).  Positive: the
    push comes back (the PRC repeats or echoes it); at most 0: no more of it than ``C`` alone leaves.
    """
    period = check_positive(period, "period")
    t_end = check_finite(t_end, "t_end")
    return [peak(t, effect, t_end + j * period, t_end + (j + 1) * period)
            - peak(t, baseline, t_end + j * period, t_end + (j + 1) * period) for j in periods]


def _periods(t, t0, period):
    t = np.asarray(t, dtype=float)
    period = check_positive(period, "period")
    n = int(np.floor((t[-1] + t[1] - t[0] - t0) / period + _EPS))
    if n < 1:
        raise ValueError(f"no full period of {period} s after t0 = {t0} s (data end at {t[-1]} s)")
    return [(t0 + i * period, t0 + (i + 1) * period) for i in range(n)]


def period_peaks(t, error, t0: float, period: float) -> np.ndarray:
    """``max |error|`` in each full period ``[t0 + i T, t0 + (i+1) T)`` up to the end of the data."""
    return np.array([peak(t, error, a, b) for a, b in _periods(t, t0, period)])


def period_rms(t, error, t0: float, period: float) -> np.ndarray:
    """RMS of ``error`` in each full period after ``t0`` (as :func:`period_peaks`)."""
    return np.array([rms(t, error, a, b) for a, b in _periods(t, t0, period)])


def envelope_growth(t, error, t0: float, window: float) -> float:
    """Growth rate (1/s) of the envelope of ``error`` after ``t0``: the least-squares slope of
    ``ln max |error|`` over the full windows of ``window`` s (:func:`period_peaks`) against their
    midpoints.  For ``error = e^(a t)`` it is ``a``; a loop whose frozen eigenvalue ``lambda``
    dominates grows at ``ln |lambda| / Ts``."""
    peaks = period_peaks(t, error, t0, window)
    if peaks.size < 2 or not np.all(peaks > 0):
        raise ValueError(f"the envelope needs at least two windows of {window} s after t0 = {t0} s with a nonzero "
                         f"error, got {peaks.size} with peaks {peaks.tolist()}")
    mid = t0 + window * (np.arange(peaks.size) + 0.5)
    return float(np.polyfit(mid, np.log(peaks), 1)[0])


def residual_rms(t, error, t0: float, t1: float) -> float:
    """Steady-state residual: RMS of the error over ``[t0, t1)``, a window without events."""
    return rms(t, error, t0, t1)


def convergence_time(t, error, t_on: float, tol: float, t_end: float | None = None) -> float:
    """Time (s) after ``t_on`` from which ``|error| <= tol`` until ``t_end`` (settling-time definition).

    Returns 0 when the error is within the band from ``t_on`` on and ``inf`` when it is
    outside at the last sample before ``t_end``.
    """
    t, x = _arrays(t, error)
    tol = check_positive(tol, "tol")
    t_end = t[-1] + 1.0 if t_end is None else check_finite(t_end, "t_end")
    m = window(t, t_on, t_end)
    if not m.any():
        raise ValueError(f"no sample in [{t_on}, {t_end}) s")
    tt, out = t[m], np.abs(x[m]) > tol
    if not out.any():
        return 0.0
    last = int(np.flatnonzero(out)[-1])
    if last == tt.size - 1:
        return float("inf")
    return float(tt[last + 1] - t_on)


def _crossing(t, s, level, i0):
    idx = np.flatnonzero(s[i0:] >= level)
    if idx.size == 0:
        return None
    i = i0 + int(idx[0])
    if i == 0 or s[i - 1] >= level:
        return float(t[i])
    return float(t[i - 1] + (level - s[i - 1]) / (s[i] - s[i - 1]) * (t[i] - t[i - 1]))


def rise_time(t, y, t_step: float, y0: float, y1: float, lo: float = 0.1, hi: float = 0.9) -> float:
    """Rise time (s) of a step response from ``y0`` to ``y1``: from ``lo`` to ``hi`` of the step.

    Crossing instants are interpolated linearly between samples; ``inf`` if ``hi`` is
    never reached after ``t_step``.
    """
    t, y = _arrays(t, y)
    if not 0 <= lo < hi <= 1:
        raise ValueError(f"need 0 <= lo < hi <= 1, got lo = {lo}, hi = {hi}")
    if check_finite(y1, "y1") == check_finite(y0, "y0"):
        raise ValueError("y1 must differ from y0 (the step has no size)")
    s = (y - y0) / (y1 - y0)
    i0 = int(np.searchsorted(t, t_step - _EPS))
    a, b = _crossing(t, s, lo, i0), _crossing(t, s, hi, i0)
    if a is None or b is None:
        return float("inf")
    return b - a


def switch_closings(t, switch) -> np.ndarray:
    """Instants (s) at which the switch of Fig. 6 closes (rising edges of the 0/1 signal)."""
    t, sw = _arrays(t, switch)
    closed = sw > 0.5
    return t[np.flatnonzero(closed & ~np.concatenate([[False], closed[:-1]]))]


def closings_per_minute(t, switch, t0: float, t1: float) -> float:
    """Number of switch closings per minute in ``[t0, t1)``: a false-switch rate in a window without pushes."""
    if t1 <= t0:
        raise ValueError(f"need t1 > t0, got [{t0}, {t1})")
    tc = switch_closings(t, switch)
    return float(np.sum(window(tc, t0, t1)) * 60.0 / (t1 - t0))


def closed_fraction(t, switch, t0: float, t1: float) -> float:
    """Fraction of the samples of ``[t0, t1)`` during which the switch is closed (0 to 1)."""
    return float(np.mean(_in(t, np.asarray(switch, dtype=float) > 0.5, t0, t1)))
