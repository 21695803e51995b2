"""A robustness filter ``Q`` proposed from the model (§II-A): band, model error, learning gain.

The PRC of eq. (2) with ``Q`` on a true plant ``P = P̂ (1 + Δ)`` (``Δ`` a stable multiplicative model
error; the gain error of eq. (21) is ``Δ = delta``) has the characteristic factor::

    1 - Q z^-N + (1 + Δ) Q z^-N = 1 + Δ Q z^-N,

so the loop of Fig. 1 is stable for every such ``Δ`` with ``|Δ(e^{jw})| <= margin(w)`` when::

    max_w margin(w) |Q(e^{jw})| < 1                                    (small-gain condition)

(a constant ``margin = |delta|`` gives §II-A's ``|delta| max |Q| < 1``).  Three things set ``Q``:

* the disturbance band: ``Q`` must pass the harmonics to be cancelled, ``|1 - Q| <= band_error`` up
  to ``band`` Hz (``Q(1) = 1`` exactly, for the cancellation of eq. (2));
* the model error ``margin(w)``, which grows at high frequency for a real plant (an unmodelled delay
  of one sample is ``|Δ| = 2 |sin(w Ts / 2)|``, up to 2): ``Q`` must roll off where it exceeds 1;
* the gain of the learning action ``P̂^-1 Q`` per px of error, ``max_w |P̂^-1 Q|``: ``P̂^-1`` alone
  has the high-frequency gain ``|A(-1) / B(-1)|`` (:func:`inverse_gain`), 648 for a stage whose
  zero is at ``-0.75``, so that a ``Q = 1`` learns a step as a spike.

:func:`design_q` takes the Hann-window FIR ``q_i ∝ cos^2(pi i / (2 (m + 1)))``, ``|i| <= m``, taps
summing to 1: its taps are positive, so ``|Q(e^{jw})| <= Q(1) = 1`` (``delta in (-1, 1)`` stays
covered), and its band narrows as ``m`` grows.  It returns the smallest ``m`` (the widest band) that
meets the small-gain condition and the learning-gain bound, and refuses a band that ``Q`` cannot
then pass.
"""
from __future__ import annotations

import numbers

import numpy as np

from ._validate import check_finite, check_int, check_positive
from .filters import ZeroPhaseFIR
from .plants import DiscretePlant

__all__ = ["hann_q", "design_q", "inverse_gain", "learning_gain", "small_gain_level", "GRID"]

#: Frequencies of ``[0, pi]`` (rad/sample) the conditions are checked on.
GRID = 4097


def hann_q(m: int) -> ZeroPhaseFIR:
    """The Hann-window ``Q`` of half-length ``m``: taps ``cos^2(pi i / (2 (m + 1)))``, ``|i| <= m``,
    summing to 1 (``m = 0`` is ``Q = 1``)."""
    m = check_int(m, "m", minimum=0)
    taps = np.cos(np.pi * np.arange(-m, m + 1) / (2 * (m + 1))) ** 2
    return ZeroPhaseFIR(taps / taps.sum())


def _omega(n: int = GRID) -> np.ndarray:
    return np.linspace(0.0, np.pi, n)


def _inverse_response(model: DiscretePlant, w) -> np.ndarray:
    zinv = np.exp(-1j * w)
    return np.polyval(model.a[::-1], zinv) / np.polyval(model.b[::-1], zinv)   # |P̂^-1| (the delay drops out)


def inverse_gain(model: DiscretePlant) -> float:
    """``max_w |P̂^-1(e^{jw})| = max_w |A / B|`` of the model (px of action per px of error, eq. (2))."""
    return float(np.max(np.abs(_inverse_response(model, _omega()))))


def learning_gain(model: DiscretePlant, q: ZeroPhaseFIR) -> float:
    """``max_w |P̂^-1(e^{jw}) Q(e^{jw})|``: the largest gain of the learning action ``Url = P̂^-1 Q z^-N E``."""
    w = _omega()
    return float(np.max(np.abs(_inverse_response(model, w) * q.frequency_response(w))))


def _margin(margin, Ts: float):
    if callable(margin):
        return lambda w: np.abs(np.broadcast_to(np.asarray(margin(w / Ts), dtype=float), w.shape))
    if not isinstance(margin, numbers.Real) or isinstance(margin, bool):
        raise ValueError(f"margin must be a number > 0 or a function of omega (rad/s), got {type(margin).__name__}")
    value = check_positive(margin, "margin")
    return lambda w: np.full(w.shape, value)


def small_gain_level(q: ZeroPhaseFIR, margin, Ts: float) -> float:
    """``max_w margin(w) |Q(e^{jw})|``: the PRC loop is stable for every model error within ``margin``
    when it is below 1 (module docstring).  ``margin``: a number or a function of ``omega`` (rad/s)."""
    w = _omega()
    return float(np.max(_margin(margin, Ts)(w) * np.abs(q.frequency_response(w))))


def design_q(model: DiscretePlant, band: float, margin=0.5, max_learning_gain: float | None = None,
             band_error: float = 0.05, max_m: int = 200) -> ZeroPhaseFIR:
    """Propose a zero-phase FIR ``Q`` for the PRC on ``model`` (the conditions of the module docstring).

    Parameters
    ----------
    model : DiscretePlant
        The model ``P̂`` of the PRC.
    band : float
        Highest frequency (Hz) of the disturbance to cancel, ``0 <= band < 1 / (2 Ts)``:
        ``|1 - Q| <= band_error`` up to it.
    margin : float or callable, default 0.5
        Bound of the model error ``|Δ(e^{jw})|`` (``P = P̂ (1 + Δ)``): a number (a gain error) or a
        function of ``omega`` (rad/s); below 1 at ``omega = 0``, where ``Q = 1``.
    max_learning_gain : float, optional
        Bound of ``max_w |P̂^-1 Q|`` (:func:`learning_gain`); none by default.
    band_error : float, default 0.05
        Allowed ``|1 - Q|`` in the band, in ``(0, 1)``.
    max_m : int, default 200
        Longest half-length tried.

    Returns
    -------
    ZeroPhaseFIR
        :func:`hann_q` of the smallest ``m`` with ``small_gain_level(Q, margin, Ts) < 1`` and
        ``learning_gain(model, Q) <= max_learning_gain``.  The PRC needs ``N >= m + d``.

    Raises
    ------
    ValueError
        Naming the parameter: a bad value, a margin of 1 or more at ``omega = 0``, no ``m <= max_m``
        meeting the conditions, or the band not passed by the ``Q`` that meets them.
    """
    if not isinstance(model, DiscretePlant):
        raise ValueError(f"model must be a DiscretePlant, got {type(model).__name__}")
    Ts = model.Ts
    band = check_finite(band, "band")
    if not 0.0 <= band < 0.5 / Ts:
        raise ValueError(f"band must be in [0, {0.5 / Ts:g}) Hz (below the Nyquist frequency), got {band!r}")
    band_error = check_finite(band_error, "band_error")
    if not 0.0 < band_error < 1.0:
        raise ValueError(f"band_error must be in (0, 1), got {band_error!r}")
    if max_learning_gain is not None:
        max_learning_gain = check_positive(max_learning_gain, "max_learning_gain")
    max_m = check_int(max_m, "max_m", minimum=0)
    bound = _margin(margin, Ts)
    if bound(np.zeros(1))[0] >= 1.0:
        raise ValueError(f"margin must be below 1 at omega = 0 (where Q = 1 for exact cancellation), got "
                         f"{bound(np.zeros(1))[0]:g}")
    for m in range(max_m + 1):
        q = hann_q(m)
        if small_gain_level(q, margin, Ts) < 1.0 and (max_learning_gain is None
                                                       or learning_gain(model, q) <= max_learning_gain):
            break
    else:
        raise ValueError(f"no Hann Q with m <= max_m = {max_m} meets margin and max_learning_gain = "
                         f"{max_learning_gain}; raise max_m or relax them")
    w = np.linspace(0.0, 2 * np.pi * band * Ts, 257)
    miss = float(np.max(np.abs(1.0 - q.frequency_response(w))))
    if miss > band_error:
        raise ValueError(f"band = {band:g} Hz is not passed by the Q that meets the margin and the learning gain "
                         f"(m = {m}: |1 - Q| = {miss:.3g} > band_error = {band_error:g}); lower band, or relax "
                         "margin or max_learning_gain")
    return q
