"""Replay a recorded open-loop target motion through any scheme of the paper.

The recorded displacement (the emulator's, or a user's own CSV of time and
displacement) is resampled to the loop rate (:func:`repswitch.signals.resample_linear`) and
used as the output disturbance ``D`` of the control model ``Yd = (1 + delta) P̂ U + D`` with
``P̂ = Ts z^-4 / (1 - z^-1)`` (§III-A, eq. (21)) and simulated by :func:`repswitch.schemes.simulate_signals`.
"""
from __future__ import annotations

import numpy as np

from ._validate import check_finite, check_int, check_positive, check_same_ts, check_signal
from .design import ControllerDesign
from .schemes import SimulationResult, simulate_signals

__all__ = ["lag_correlation", "estimate_period", "MIN_CORRELATION", "MIN_PROMINENCE", "WEAK_CORRELATION", "replay",
           "replay_predictive", "rms_before_after"]


#: A lag correlation peak is taken as a periodicity when it reaches :data:`MIN_CORRELATION` and
#: rises :data:`MIN_PROMINENCE` above the troughs around it (``scipy.signal.find_peaks``).  A
#: clean breathing trace gives about (0.95, 1.8), the most irregular ExtMarker recording
#: (0.34, 0.55) over its first 30 s; white, low-pass filtered noise and random walks of 30 s stay
#: below (see ``tests/test_replay.py``).
MIN_CORRELATION = 0.25
MIN_PROMINENCE = 0.4
#: Below this peak correlation the periodicity is weak: 30 s of low-pass noise can reach it, so
#: the command line warns that the period is uncertain (the first 30 s of the irregular
#: ExtMarker recording give 0.34).
WEAK_CORRELATION = 0.75
#: Relative half-width of the spectral band of :func:`estimate_period` (a band ``[f / w, f w]``).
SPECTRAL_WIDTH = 1.15
#: The lag correlation peak is searched within this factor of the spectral period.
SEARCH_FACTOR = 1.35


def lag_correlation(x, lags) -> np.ndarray:
    """Correlation coefficient of ``x[:n-l]`` and ``x[l:]`` for each lag ``l`` (each segment with its
    own mean and energy, so that neither the record's length nor its drift biases the peak); 0 where a
    segment is constant.

    Parameters
    ----------
    x : 1-D array
        The record, ``n >= 2`` finite real samples.
    lags : sequence of int
        Lags in samples, each in ``[0, n - 2]`` (two samples overlap at least).

    Raises
    ------
    ValueError
        ``x`` not a finite real 1-D array of at least 2 samples; a lag not an integer of that range.
    """
    x = check_signal(x, "x", 2)
    if isinstance(lags, (str, bytes)) or not hasattr(lags, "__len__"):
        raise ValueError(f"lags must be a sequence of integers, got {lags!r}")
    lags = [check_int(lag, "lags", minimum=0) for lag in lags]
    if lags and max(lags) > x.size - 2:
        raise ValueError(f"lags must be in [0, {x.size - 2}] samples (two samples of x overlap at least), got "
                         f"{max(lags)}")
    out = np.empty(len(lags))
    for j, lag in enumerate(lags):
        a = x[: x.size - lag] - x[: x.size - lag].mean()
        b = x[lag:] - x[lag:].mean()
        den = np.sqrt(np.dot(a, a) * np.dot(b, b))
        out[j] = np.dot(a, b) / den if den > 0 else 0.0
    return out


def estimate_period(x, Ts: float, min_period: float = 1.0, max_period: float = 20.0, full_output: bool = False):
    """Dominant period (s) of ``x``: the breathing band's spectral peak, refined by the lag correlation.

    Real breathing is not periodic: its cycle length varies by 10-25 % from one breath to the
    next and its baseline drifts, so the multiples of the period correlate less than the period
    itself and a slow drift can dominate the lag correlation.  Two steps:

    1. **Where.**  The power spectrum of ``x`` (least-squares line removed, Hann window), summed
       over a band of relative width :data:`SPECTRAL_WIDTH` around each frequency of
       ``[1 / max_period, 1 / min_period]``: the most powerful band gives the period's
       neighbourhood (a jitter of the cycles widens the peak, it does not move it; a drift
       slower than ``max_period`` is outside).
    2. **How much.**  The lag correlation (:func:`lag_correlation`) has its highest local
       maximum within a factor :data:`SEARCH_FACTOR` of that neighbourhood; it is refined by
       parabolic interpolation and is the estimate (1 at the period of an exactly periodic
       record whatever its length).

    Lags up to half the record are searched (a period is seen twice).

    Returns
    -------
    float or (float, float)
        The period, s; with ``full_output`` also the lag correlation at that period (below
        :data:`WEAK_CORRELATION` the period is uncertain).

    Raises
    ------
    ValueError
        ``x`` not a finite real 1-D array, or constant; ``Ts`` not positive; ``min_period`` / ``max_period``
        not positive and increasing; the record shorter than two ``min_period``; no usable
        period: no lag correlation peak near the spectral peak that reaches
        :data:`MIN_CORRELATION` and stands :data:`MIN_PROMINENCE` above its troughs (white or
        low-pass noise, a random walk, a weak marker's quantisation noise: give the period
        instead, or use a predictor that needs none).
    """
    Ts = check_positive(Ts, "Ts")
    x = check_signal(x, "x")
    min_period, max_period = check_positive(min_period, "min_period"), check_positive(max_period, "max_period")
    if not min_period < max_period:
        raise ValueError(f"min_period must be < max_period, got {min_period:g} s and {max_period:g} s")
    lo = max(1, int(np.ceil(min_period / Ts)))
    hi = min(int(max_period / Ts), x.size // 2)
    if hi <= lo + 1:
        raise ValueError(f"x: the record ({x.size} samples, {x.size * Ts:g} s) is too short to estimate a period "
                         f">= min_period = {min_period:g} s: it must last at least two periods")
    if np.ptp(x) == 0:
        raise ValueError(f"x is constant ({x[0]:g}): it has no period to estimate; give the period")
    from scipy.signal import find_peaks

    guess = _spectral_period(x, Ts, lo * Ts, hi * Ts)
    lags = np.arange(0, hi + 2)             # from lag 0, so the first trough counts in the prominence
    ac = lag_correlation(x, lags)
    peaks, _ = find_peaks(ac, height=MIN_CORRELATION, prominence=MIN_PROMINENCE)
    near = (lags[peaks] >= max(lo, guess / SEARCH_FACTOR / Ts)) & (lags[peaks] <= min(hi, guess * SEARCH_FACTOR / Ts))
    if not near.any():
        found, _ = find_peaks(ac[: hi + 1])
        found = found[(lags[found] >= lo) & (np.abs(np.log(lags[found] * Ts / guess)) <= np.log(SEARCH_FACTOR))]
        best = f"its highest lag correlation there {ac[found].max():.2f}" if found.size else "no lag correlation peak there"
        raise ValueError(f"x: no periodicity found between {min_period:g} s and {hi * Ts:g} s (no usable period: the "
                         f"spectrum peaks at {guess:.2f} s, {best}; a period needs a lag correlation >= "
                         f"{MIN_CORRELATION} standing {MIN_PROMINENCE} above its troughs); give the period")
    peaks = peaks[near]
    i = int(peaks[np.argmax(ac[peaks])])
    den = ac[i - 1] - 2 * ac[i] + ac[i + 1]
    shift = 0.5 * (ac[i - 1] - ac[i + 1]) / den if den < 0 else 0.0
    period = float((lags[i] + shift) * Ts)
    return (period, float(ac[i])) if full_output else period


def _spectral_period(x, Ts: float, shortest: float, longest: float) -> float:
    """The period (s) in ``[shortest, longest]`` whose band ``[f / w, f w]`` (``w`` =
    :data:`SPECTRAL_WIDTH`) holds the most power of ``x`` (line removed, Hann window, zero-padded)."""
    n = x.size
    t = np.arange(n)
    y = x - np.polyval(np.polyfit(t, x, 1), t)
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    power = np.abs(np.fft.rfft(y * np.hanning(n), nfft)) ** 2
    f = np.fft.rfftfreq(nfft, Ts)
    cum = np.r_[0.0, np.cumsum(0.5 * (power[1:] + power[:-1]))]       # trapezoid integral from f = 0
    grid = np.geomspace(1 / longest, 1 / shortest, 400)
    band = np.interp(grid * SPECTRAL_WIDTH, f, cum) - np.interp(grid / SPECTRAL_WIDTH, f, cum)
    return float(1 / grid[np.argmax(band)])


def replay(d, Ts: float, scheme: str, design: ControllerDesign, *, t_on: float | None = None, delta: float = 0.0,
           reference=None) -> SimulationResult:
    """Close the loop of ``scheme`` on the design's model with the motion ``d`` (px, sampled at ``Ts``) as ``D``.

    Parameters
    ----------
    d : 1-D array
        Output disturbance (px) at the loop rate.
    Ts : float
        Loop sampling period, s.
    scheme : {"prc", "feedforward", "feedback", "switching"}
    design : ControllerDesign
        The design run, its model sampled at ``Ts``; its period is ``N Ts``.  For a recorded motion of
        period ``period`` (s): :meth:`ControllerDesign.for_recording(period, Ts, ...)
        <repswitch.design.ControllerDesign.for_recording>` (endoscope axis at ``Ts``, paper's ``Q``,
        ``N = round(period / Ts)``, the default threshold for its ``noise_std``).
    t_on : float, optional
        Activation of the PRC, s; default one period.
    delta : float
        Gain error of the plant, eq. (21).
    reference : 1-D array, optional
        Reference ``R`` (px); default 0.
    """
    if not isinstance(design, ControllerDesign):
        raise ValueError(f"design must be a ControllerDesign, got {type(design).__name__}")
    Ts = check_same_ts(Ts=check_positive(Ts, "Ts"), model=design.Ts)
    N = design.N
    d, r = _record(d, reference, 2 * N, f"two periods ({2 * N} samples)")
    k_on = N if t_on is None else _activation(t_on, Ts, d.size)
    res = simulate_signals(scheme, design, r, d, Ts=Ts, k_on=k_on, delta=check_finite(delta, "delta"))
    res.settings["delta"] = delta
    return res


def replay_predictive(d, Ts: float, design, *, t_on: float | None = None, delta: float = 0.0, reference=None):
    """Close the loop of the predictive scheme (:mod:`repswitch.predictive.controller`) on the motion ``d``.

    Parameters
    ----------
    d : 1-D array
        Output disturbance (px) at the loop rate; it must cover two periods of the predictor's period
        memory, if it has one.
    Ts : float
        Loop sampling period, s.
    design : PredictiveDesign
        The design run (:class:`~repswitch.predictive.design.PredictiveDesign`), its model sampled at
        ``Ts``; its controller is what runs.  For a recorded motion of period ``period`` (s):
        :meth:`PredictiveDesign.for_recording(period, Ts, ...)
        <repswitch.predictive.design.PredictiveDesign.for_recording>` (endoscope axis at ``Ts``, the
        predictor fitted to the loop, the event law).
    t_on : float, optional
        Activation of the predictor, s (default 5 s).
    delta, reference
        As for :func:`replay`.

    Raises
    ------
    ValueError
        ``design`` is not a :class:`~repswitch.predictive.design.PredictiveDesign` or is sampled at another
        ``Ts``; ``d`` too short, not finite or not 1-D; ``t_on`` outside the record.
    """
    from .predictive.controller import simulate_predictive
    from .predictive.design import PredictiveDesign

    if not isinstance(design, PredictiveDesign):
        raise ValueError(f"design must be a PredictiveDesign, got {type(design).__name__}")
    Ts = check_same_ts(Ts=check_positive(Ts, "Ts"), model=design.model.Ts)
    N = design.predictor.period_samples
    d, r = _record(d, reference, 2 * N if N else 2, f"two periods ({2 * N} samples)" if N else "2 samples")
    k_on = _activation(5.0 if t_on is None else t_on, Ts, d.size)
    res = simulate_predictive(design.controller(), r, d, delta=check_finite(delta, "delta"), k_on=k_on, Ts=Ts)
    res.settings.update(t_on=k_on * Ts, N=N)
    return res


def _record(d, reference, min_length: int, what: str):
    """``d`` and the reference (default zeros) as real, finite 1-D arrays of one length ``>= min_length``."""
    d = check_signal(d, "d")
    if d.size < min_length:
        raise ValueError(f"d must cover at least {what}, got {d.size} samples")
    r = np.zeros_like(d) if reference is None else check_signal(reference, "reference")
    if r.shape != d.shape:
        raise ValueError(f"reference must have the shape of d {d.shape}, got {r.shape}")
    return d, r


def _activation(t_on, Ts: float, samples: int) -> int:
    """The sample of ``t_on`` (s), which must fall inside the record of ``samples`` samples."""
    t_on = check_finite(t_on, "t_on")
    k_on = int(round(t_on / Ts))
    if not 0 <= k_on < samples:
        raise ValueError(f"t_on must be in [0, {(samples - 1) * Ts:g}] s (inside the record of {samples} samples), "
                         f"got {t_on:g} s")
    return k_on


def rms_before_after(result: SimulationResult, t0: float) -> tuple[float, float]:
    """RMS (px) of the motion about its mean, and of the error ``Yd - R`` under control, over ``t >= t0``."""
    m = result.t >= t0 - 1e-9
    if m.sum() < 2:
        raise ValueError(f"no data after t0 = {t0} s")
    before = float(np.std(result.d[m]))
    after = float(np.sqrt(np.mean(result.error[m] ** 2)))
    return before, after
