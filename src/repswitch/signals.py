"""Resampling a recorded motion onto the loop's time grid ``t[0] + k Ts``.

Two resamplers, for two kinds of record:

* :func:`resample_linear` — linear interpolation, for a user's CSV of time and displacement
  or a trace of ``data/`` replayed through a scheme (:mod:`repswitch.cli.traces`): it makes up
  nothing between two samples, and refuses a hole or a time in the wrong unit;
* :func:`resample_polyphase` — cubic spline onto a uniform native grid, then the anti-aliased
  polyphase rate change of :func:`scipy.signal.resample_poly`, for the real breathing
  recordings (:func:`repswitch.io.recordings.load_breathing`, about 10 Hz to the loop's 25 Hz).

Both take the time ``t`` in s (strictly increasing, finite) and the samples ``x`` (real, finite,
same length) and return ``(t_k, x_k)``, finite: both are linear in ``x`` and work on ``x`` divided by
a power of two near its largest magnitude when that is far from one (:data:`MAX_SIZE`), so values
near the floating-point range neither overflow inside nor come back infinite (an overshoot beyond
it is a ``ValueError``).  :func:`resample_polyphase` mixes each sample into its neighbours, so it
refuses an outlier that would bury the rest of the signal in its rounding (:data:`MAX_OUTLIER`).

:func:`robust_peak_to_peak` is the size of a motion that isolated spikes do not set (the scaling to
px of :mod:`repswitch.io.recordings` and the outlier rule).
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import resample_poly

from ._validate import check_positive, check_signal

__all__ = ["resample_linear", "resample_polyphase", "robust_peak_to_peak", "binary_size", "MAX_GAP", "MAX_FACTOR",
           "MAX_DENOMINATOR", "MAX_SIZE", "MAX_OUTLIER", "PERCENTILES", "WINDOW"]

#: A step of more than this many median spacings (and, for :func:`resample_linear`, loop
#: periods) is a hole in the record: an error.
MAX_GAP = 5.0
#: Largest ratio between the record's median spacing and the loop period ``Ts`` (either way for
#: :func:`resample_polyphase`; spacing over ``Ts`` for :func:`resample_linear`).
MAX_FACTOR = 50.0
#: Largest denominator of the rational rate ratio of :func:`resample_polyphase`.
MAX_DENOMINATOR = 100
#: Window of the low-pass of :func:`resample_polyphase` (:func:`scipy.signal.resample_poly`): 73 dB of
#: attenuation above 1.25 times the lower Nyquist frequency, pass band flat to 5e-5 below 0.4 times it.
WINDOW = ("kaiser", 8.0)
#: Percentiles whose difference is the robust peak-to-peak of :func:`robust_peak_to_peak`.
PERCENTILES = (0.5, 99.5)
#: :func:`resample_polyphase` refuses a sample further than this many robust peaks to peak
#: (:func:`robust_peak_to_peak`) from the median: the spline and the low-pass spread it over its
#: neighbours, and the rest of the signal, about ``2.2e-16 * MAX_OUTLIER`` (2e-7) of it in size, would be
#: lost in its rounding.
MAX_OUTLIER = 1e9


def _samples(t, x, min_length: int) -> tuple[np.ndarray, np.ndarray]:
    """``t`` and ``x`` as float arrays: finite, 1-D, the same length ``>= min_length``, ``t`` increasing."""
    x = check_signal(x, "x")
    t = check_signal(t, "t", min_length)
    if x.size != t.size:
        raise ValueError(f"t and x must be 1-D arrays of the same length >= {min_length}, got shapes {t.shape} "
                         f"and {x.shape}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise ValueError(f"t must increase strictly, but t[{i}] = {t[i]:g} <= t[{i - 1}] = {t[i - 1]:g}")
    return t, x


#: Signals whose largest magnitude lies outside ``[1 / MAX_SIZE, MAX_SIZE]`` are resampled divided by a
#: power of two that brings them to order one (exact: the result is the same to the last bit).
MAX_SIZE = 1e100


def binary_size(x) -> float:
    """A power of two ``size`` near the largest ``|x|`` if it is outside ``[1 / MAX_SIZE, MAX_SIZE]``, else 1.

    Dividing by it is exact.  The resamplers and the scaling to px
    (:func:`repswitch.io.recordings.to_pixels`) are linear in ``x``, so they work on ``x / size``, where
    no intermediate (the spline's slopes, a mean, the interpolation) can overflow."""
    peak = float(np.max(np.abs(x)))
    if peak == 0 or 1.0 / MAX_SIZE <= peak <= MAX_SIZE:
        return 1.0
    return float(2.0 ** np.floor(np.log2(peak)))


def _scaled_back(y: np.ndarray, size: float) -> np.ndarray:
    """``y * size``; a ``ValueError`` if that leaves the floating-point range (an overshoot of values near it)."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = y * size
    if not np.all(np.isfinite(out)):
        raise ValueError(f"x: the resampled signal overflows (|x| of order {size:.3g}, the largest float is "
                         f"{np.finfo(float).max:.3g}); rescale x")
    return out


def robust_peak_to_peak(x) -> float:
    """Difference between the 99.5th and the 0.5th percentile of ``x`` (:data:`PERCENTILES`; isolated
    spikes ignored).

    Raises
    ------
    ValueError
        ``x`` not a finite real 1-D array of at least 2 samples; a difference beyond the largest float.
    """
    x = check_signal(x, "x", 2)
    size = binary_size(x)
    lo, hi = np.percentile(x / size, PERCENTILES)
    spread = float(hi - lo) * size
    if not math.isfinite(spread):
        raise ValueError(f"x: its robust peak to peak (99.5th minus 0.5th percentile) exceeds the largest float "
                         f"{np.finfo(float).max:.3g}; rescale x")
    return spread


def _outlier(x: np.ndarray):
    """Refuse a sample of ``x`` further than :data:`MAX_OUTLIER` robust peaks to peak from the median."""
    size = binary_size(x)
    y = x / size
    spread = robust_peak_to_peak(y)
    dev = np.abs(y - np.median(y))
    i = int(np.argmax(dev))
    if spread > 0 and dev[i] > MAX_OUTLIER * spread:
        raise ValueError(f"x[{i}] = {x[i]:.6g} lies {dev[i] / spread:.3g} robust peaks to peak (99.5th minus 0.5th "
                         f"percentile) from the median, more than {MAX_OUTLIER:g}: resampling would spread it over "
                         "the rest of x and lose that in its rounding; remove the outlier")


def resample_linear(t, x, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of ``x(t)`` on ``t[0] + k Ts`` over the recorded span.

    Interpolation makes up samples, so it is refused where it would make up much: a step of
    more than :data:`MAX_GAP` median spacings and loop periods (a hole in the recording), or a
    median spacing of more than :data:`MAX_FACTOR` loop periods (usually a time in ms read as s).

    Parameters
    ----------
    t : array_like
        Time, s, strictly increasing, finite, at least 2 samples.
    x : array_like
        Samples, finite, same length as ``t``.
    Ts : float
        Loop period, s, ``> 0``.

    Returns
    -------
    t_k : ndarray
        ``k Ts``, the time from the first sample (the loop's time axis).
    x_k : ndarray
        ``x`` interpolated at ``t[0] + k Ts``, for ``t[0] + k Ts <= t[-1]``.

    Raises
    ------
    ValueError
        ``Ts`` not positive and finite; ``t`` or ``x`` not finite 1-D arrays of the same length
        ``>= 2``; ``t`` not increasing; a hole; a median spacing above ``MAX_FACTOR * Ts``.
    """
    Ts = check_positive(Ts, "Ts")
    t, x = _samples(t, x, 2)
    dt = np.diff(t)
    spacing = float(np.median(dt))
    if spacing > MAX_FACTOR * Ts:
        raise ValueError(f"the time column's median spacing is {spacing:g} s, {spacing / Ts:.0f} loop periods "
                         f"(Ts = {Ts:g} s; at most {MAX_FACTOR:g}): is the time in ms? give its unit "
                         "(--time-unit ms)")
    longest = MAX_GAP * max(spacing, Ts)
    if dt.max() > longest:
        i = int(np.argmax(dt > longest))
        raise ValueError(f"gap of {dt[i]:g} s after t = {t[i]:g} s, more than {MAX_GAP:g} median spacings "
                         f"and loop periods ({longest:g} s): the recording has a hole; cut it into pieces "
                         "without gaps")
    n = int(np.floor((t[-1] - t[0]) / Ts + 1e-9)) + 1
    grid = t[0] + np.arange(n) * Ts
    size = binary_size(x)
    return grid - t[0], _scaled_back(np.interp(grid, t, x / size), size)


def resample_polyphase(t, x, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Anti-aliased resampling of ``x(t)`` onto the uniform grid ``t[0] + k Ts``.

    Two steps.  (1) A cubic spline through the (slightly irregular) samples gives ``x`` on a
    uniform native grid of spacing ``h = Ts * up / down``, where ``up / down`` is the rational
    approximation (denominator at most :data:`MAX_DENOMINATOR`) of ``median(diff(t)) / Ts``, so
    ``h`` is the median spacing to within 1 % and no rate mismatch is left to interpolate.
    (2) :func:`scipy.signal.resample_poly` changes the rate by ``up / down`` with the low-pass
    of :data:`WINDOW`: anti-aliased when downsampling (content above the new Nyquist frequency
    is removed), band-limited interpolation when upsampling.  The least-squares line of the
    signal is removed before and added back after (an offset would leak through the polyphase
    branches as a ripple at the higher rate), and the rest is extended beyond its ends by odd
    reflection (``padtype="antireflect"``: value and slope continue) instead of zeros, so the
    ends make no transient for a smooth signal.  The grid stops at the last native sample,
    within one native spacing of ``t[-1]``.

    Parameters
    ----------
    t : array_like
        Time, s, strictly increasing, finite, at least 4 samples.
    x : array_like
        Samples, finite, same length as ``t``.
    Ts : float
        New sampling period, s, within a factor :data:`MAX_FACTOR` of the median spacing of ``t``.

    Returns
    -------
    t_k : ndarray
        ``t[0] + k Ts``.
    x_k : ndarray
        The resampled signal.

    Raises
    ------
    ValueError
        ``Ts`` not positive and finite or out of the factor range; ``t`` or ``x`` not finite
        1-D arrays of the same length ``>= 4``; ``t`` not increasing; a sample of ``x`` further than
        :data:`MAX_OUTLIER` robust peaks to peak from the median; a result beyond the float range.
    """
    Ts = check_positive(Ts, "Ts")
    t, x = _samples(t, x, 4)
    _outlier(x)
    spacing = float(np.median(np.diff(t)))
    if not spacing / MAX_FACTOR <= Ts <= spacing * MAX_FACTOR:
        raise ValueError(f"Ts must be in [{spacing / MAX_FACTOR:g}, {spacing * MAX_FACTOR:g}] s (up- or downsampling "
                         f"at most {MAX_FACTOR:g}x the recording's {spacing:g} s), got {Ts:g} s")
    ratio = Fraction(spacing / Ts).limit_denominator(MAX_DENOMINATOR)
    up, down = ratio.numerator, ratio.denominator
    h = Ts * up / down
    n = int(np.floor((t[-1] - t[0]) / h + 1e-9)) + 1
    t_native = np.arange(n) * h
    size = binary_size(x)
    native = CubicSpline(t - t[0], x / size)(t_native)
    line = np.polynomial.Polynomial.fit(t_native, native, 1)
    t_k = np.arange(int(np.floor(t_native[-1] / Ts + 1e-9)) + 1) * Ts
    x_k = resample_poly(native - line(t_native), up, down, window=WINDOW, padtype="antireflect")[: t_k.size]
    return t[0] + t_k, _scaled_back(x_k + line(t_k), size)
