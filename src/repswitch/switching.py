"""The switching law of §II-C-2 (Fig. 6): detector ``S`` (11) and threshold ``sigma``.

Detector (11): ``S(z^-1) = (z^d + sum_{i=1}^{floor(N/2)} (z^(-i+d) + z^(i+d))) z^-N``,
the sum of ``E`` over a window of ``2 floor(N/2) + 1`` samples centred on
``k - N + d``: exactly the samples that the learning action ``Url[k]`` learns from.
Over one full period a converged periodic residual integrates to its mean, which
is zero when ``Q(1) = 1``; a non-periodic disturbance does not.

Switching rule.  The paper closes the switch "when the integral is above a chosen
threshold" and subtracts ``Url`` "on the next period".  Read literally
(``hold="level"``: closed while ``|S| > sigma``) the switch stays closed for about
two periods after a held step, because the window still sees half of the step's
error when the PRC *un-learns* it one period later; subtracting that second
``Url`` re-injects the step two periods later.  The default ``hold="period"``
closes the switch for exactly ``N`` samples at each upward crossing of ``sigma``
(the "next period"), which covers the learning event and not the un-learning one.
Both are available; notebook 05 compares them.

Threshold.  ``sigma`` is set from the detector's steady-state level: with the PRC
converged and an exact model, ``E = -(1 - Q z^-N) n`` for white measurement noise
``n``, so ``S`` is ``n`` through the FIR ``h = W (1 - Q z^-N)`` and its standard
deviation is ``sigma_n ||h||_2`` (:func:`detector_noise_level`).  The default
``sigma = 4 sigma_n ||h||_2`` with ``sigma_n = 1 px`` (a sub-pixel feature tracker)
makes a false switch a 4-standard-deviation event, while any held step larger than
``2 sigma / N`` (about 1 px at ``N = 125``) is detected in time.

Dwell times (the switching signals each rule can produce, which the stability analysis of
:mod:`repswitch.robustness.dwell.lyapunov` may assume; mode 1 = open, mode 2 = closed):

* ``SwitchingLaw(hold="period")``: an upward crossing closes the switch for ``N`` samples, the
  crossing sample included, and a crossing while closed re-arms it for ``N`` more.  Every
  closed run therefore lasts at least ``N`` samples, with no upper bound.  An open run lasts at
  least one sample: a crossing needs ``|S| <= sigma`` on the sample before.  The first run may
  be of either mode.
* ``SwitchingLaw(hold="level")``: no dwell time in either mode (arbitrary switching: the
  quadratic test (16) and the switched test are the ones that apply).
* :class:`FixedMode`: never switches (the stability of one mode: its spectral radius).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve

from ._validate import check_choice, check_positive
from .difference import DifferenceEquation
from .prc import RepetitiveController

__all__ = ["SwitchingLaw", "FixedMode", "HOLDS", "check_hold", "detector_window", "detector_filter", "detector_noise_level", "default_sigma",
           "DEFAULT_NOISE_STD", "DEFAULT_KAPPA"]

#: Feature-tracking noise (px, one standard deviation) the default threshold is designed for.
DEFAULT_NOISE_STD = 1.0
#: Threshold in standard deviations of the detector's steady-state noise.
DEFAULT_KAPPA = 4.0
#: Switch rules of :class:`SwitchingLaw` (see the module docstring).
HOLDS = ("period", "level")


def check_hold(hold) -> str:
    """Return ``hold``; raise unless it is one of :data:`HOLDS`."""
    check_choice(hold, "hold", HOLDS)
    return hold


def detector_window(N: int, d: int) -> np.ndarray:
    """Lags (samples) of ``E`` summed by ``S`` (11): ``N - d - floor(N/2) ... N - d + floor(N/2)``.

    Parameters
    ----------
    N : int
        Samples per period.
    d : int
        Delay of the model ``P̂``.

    Returns
    -------
    ndarray
        The lags, ascending.  The smallest is ``ceil(N/2) - d``; it is 0 (``S[k]`` reads
        ``E[k]``, known at sample ``k``) for ``N = 2 d - 1`` and ``N = 2 d``.

    Raises
    ------
    ValueError
        If ``N < 2 d - 1``: ``S`` would read ``E`` after sample ``k`` (not causal).
    """
    h = N // 2
    lo = N - d - h
    if lo < 0:
        raise ValueError(f"N must be >= 2 d - 1 = {2 * d - 1} for a causal detector S (11) (its window "
                         f"must not read E after sample k), got N = {N} with d = {d}")
    return np.arange(lo, N - d + h + 1)


def detector_filter(N: int, d: int) -> DifferenceEquation:
    """``S`` as a running sum: ``(z^-lo - z^-(hi+1)) / (1 - z^-1)`` on the window lags."""
    lags = detector_window(N, d)
    return DifferenceEquation([(lags[0], 1.0), (lags[-1] + 1, -1.0)], [(1, -1.0)])


def detector_noise_level(prc: RepetitiveController, noise_std: float = DEFAULT_NOISE_STD) -> float:
    """Steady-state standard deviation of ``S`` under white measurement noise (px samples).

    Exact model, converged PRC: ``E = -(1 - Q_c z^-(N-m)) n`` in every scheme and both
    switch modes, so ``S = -W (1 - Q_c z^-(N-m)) n`` is a FIR of ``n``.
    """
    lags = detector_window(prc.N, prc.model.d)
    w = np.zeros(lags[-1] + 1)
    w[lags] = 1.0
    return float(noise_std * np.linalg.norm(fftconvolve(w, prc.memory_polynomial())))   # O(N log N): N may be large


def default_sigma(prc: RepetitiveController, noise_std: float = DEFAULT_NOISE_STD,
                  kappa: float = DEFAULT_KAPPA) -> float:
    """``sigma = kappa * std(S)`` in steady state (see the module docstring)."""
    return kappa * detector_noise_level(prc, noise_std)


@dataclass(frozen=True)
class SwitchingLaw:
    """Switch rule of Fig. 6 on the detector ``|S| > sigma``.

    Parameters
    ----------
    sigma : float
        Threshold on ``|S|`` in px samples, ``> 0``.
    hold : {"period", "level"}
        ``"period"``: closed for ``N`` samples from each upward crossing of ``sigma``;
        ``"level"``: closed while ``|S| > sigma`` (the literal reading).
    """

    sigma: float
    hold: str = "period"

    def __post_init__(self):
        object.__setattr__(self, "sigma", check_positive(self.sigma, "sigma"))
        check_hold(self.hold)

    def runner(self, N: int) -> "_SwitchRunner":
        """Per-sample state machine for a PRC of period ``N``."""
        return _SwitchRunner(self.sigma, N if self.hold == "period" else 0)


@dataclass(frozen=True)
class FixedMode:
    """The switch held in one position: mode 1 (open) or mode 2 (closed) of Figs. 9-10.

    Runs the loop of one mode only, e.g. to compare the simulator with the state
    space of that mode.
    """

    mode: int

    def __post_init__(self):
        if self.mode not in (1, 2):
            raise ValueError(f"mode must be 1 (switch open) or 2 (switch closed), got {self.mode!r}")

    def runner(self, N: int) -> "_FixedRunner":
        """Per-sample "state machine" returning the fixed position."""
        return _FixedRunner(self.mode == 2)


class _FixedRunner:
    def __init__(self, closed: bool):
        self.closed = closed

    def step(self, s):
        return self.closed


class _SwitchRunner:
    """``closed[k]`` from ``S[k]``; works on floats and on arrays (a batch of runs)."""

    def __init__(self, sigma: float, hold: int):
        self.sigma, self.hold = sigma, hold
        self.prev_over = False
        self.remaining = 0

    def step(self, s):
        over = abs(s) > self.sigma
        if not self.hold:
            return over
        trigger = over > self.prev_over
        left = self.remaining - (self.remaining > 0)
        self.remaining = left + trigger * (self.hold - left)
        self.prev_over = over
        return self.remaining > 0
