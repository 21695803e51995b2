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
All three are available (``hold="event"`` goes with the memory gate below); notebook 05
compares the first two.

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
* ``SwitchingLaw(hold="event")``: every closed run lasts at most ``max_closed`` samples and is
  followed by at least one open sample; open and closed runs have no lower bound.
* :class:`FixedMode`: never switches (the stability of one mode: its spectral radius).

The memory gate (``SwitchingLaw(gate="memory")``).  With an exact model the paper's law
(``gate="action"``) has ``E = Ŷ - Yd = -P̂ Ur - D`` whatever ``C`` and the switch (the closed
switch removes ``Url`` from the plant's input and the model's alike), so ``E = -(1 - Q z^-N) D``
and ``Ur = -P̂^-1 Q z^-N D``: every event enters the PRC's memory, and the switch only keeps its
learning ``Url`` from the plant while closed.  An event the memory keeps longer than the closed
switch reaches the plant: a push of ``L < N`` samples released comes back one period after its
release and is un-learnt one period later (the learnt action of a pulse is not an impulse, on any
plant); on an integral plant the learnt action of a held step is an impulse, blocked, and its
replay is cancelled by the un-learning.

The memory gate places the switch between the period
delay and the learning filter (:class:`~repswitch.prc.GatedRepetitiveLaw`): while closed the PRC
repeats last period's action ``Ur[k - N]`` and learns nothing, so the samples of ``E`` read
meanwhile never enter the memory; the plant gets ``Uc + Ur`` and the model ``Uc``.  It needs a
closing that lasts as long as the event: ``hold="event"`` (closed while ``|S| > sigma``, armed once
the PRC has learnt its start, at most ``max_closed`` samples).  Then a push released within
``max_closed`` samples of its detection is never learnt; a push held longer is learnt from the cut
on, as the new normal (on an integral plant, where ``C`` has already rejected it, that learning is
an echo of the push).  ``benchmarks/push_echo.py`` measures the excess over ``C`` alone.

Modes of the memory gate (:func:`repswitch.closedloop.switched_loop` with ``gate="memory"``):
mode 1 has the transfer functions of the paper's mode 1 (``Cr`` realised as the delay ``z^-Ld``,
``G`` and ``1 / M`` in series, :meth:`~repswitch.prc.RepetitiveController.gated_tf`, instead of the
minimal ``Cr`` and the unobservable ``L``); mode 2 is the loop of ``P`` and ``C`` with the model
open and the memory repeating itself: it adds the ``N``-th roots of unity (the repetition
``Ur[k] = Ur[k - N]``) and the poles of ``P̂``, and removes the dead-beat PRC loop ``1 + P̂ Cr`` of
the paper's mode 2.  Mode 2 is therefore not Schur-stable (its repetition keeps its norm, it does
not grow): the switched loop's stability rests on mode 1 and on the closed runs being bounded
(``hold="event"``: at most ``max_closed`` samples, then open for at least one sample; open runs
have no lower bound).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve

from ._validate import check_choice, check_int, check_positive
from .difference import DifferenceEquation
from .prc import RepetitiveController

__all__ = ["SwitchingLaw", "FixedMode", "HOLDS", "GATES", "check_hold", "detector_window", "detector_filter", "detector_noise_level", "default_sigma",
           "DEFAULT_NOISE_STD", "DEFAULT_KAPPA"]

#: Feature-tracking noise (px, one standard deviation) the default threshold is designed for.
DEFAULT_NOISE_STD = 1.0
#: Threshold in standard deviations of the detector's steady-state noise.
DEFAULT_KAPPA = 4.0
#: Switch rules of :class:`SwitchingLaw` (see the module docstring).
HOLDS = ("period", "level", "event")
#: What the closed switch acts on (:class:`SwitchingLaw`): the paper's ``"action"`` or ``"memory"``.
GATES = ("action", "memory")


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
        ``"event"``: closed while ``|S| > sigma``, at most ``max_closed`` samples in a row (then open
        until ``|S| <= sigma``), and never before it is armed: at the first sample with
        ``|S| <= sigma`` after ``2 N`` samples of PRC activity (the PRC's own start is not an event).
    gate : {"action", "memory"}
        ``"action"`` (Fig. 6, the paper's): the closed switch subtracts ``Url`` from the plant's
        input and the model's, the PRC's memory keeps it.  ``"memory"``: the closed switch keeps
        the samples of ``E`` being learnt out of the learning filter and the memory
        (:class:`~repswitch.prc.GatedRepetitiveLaw`); the model's input is ``Uc`` in both modes.
        See the section "The memory gate" of the module docstring.
    max_closed : int, optional
        Longest closing of ``hold="event"`` (samples, ``>= 1``); default ``3 N``.
    reopen_delay : int, optional
        ``hold="event"``: samples the switch stays closed after the last sample with ``|S| > sigma``
        (``>= 0``); default ``floor(N / 2)``, which bridges the change of sign of ``S`` within an
        event for every push above the detection limit ``2 sigma / N`` (section "The memory gate").
    """

    sigma: float
    hold: str = "period"
    gate: str = "action"
    max_closed: int | None = None
    reopen_delay: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "sigma", check_positive(self.sigma, "sigma"))
        check_hold(self.hold)
        check_choice(self.gate, "gate", GATES)
        if self.max_closed is not None:
            object.__setattr__(self, "max_closed", check_int(self.max_closed, "max_closed", minimum=1))
        if self.reopen_delay is not None:
            object.__setattr__(self, "reopen_delay", check_int(self.reopen_delay, "reopen_delay", minimum=0))

    def runner(self, N: int):
        """Per-sample state machine for a PRC of period ``N``: ``step(S[k], active) -> closed``."""
        if self.hold == "event":
            return _EventHoldRunner(self.sigma, N, self.closing_limit(N), self.reopen_samples(N))
        return _SwitchRunner(self.sigma, N if self.hold == "period" else 0)

    def closing_limit(self, N: int) -> int:
        """``max_closed``, default ``3 N`` (``hold="event"``)."""
        return 3 * N if self.max_closed is None else self.max_closed

    def reopen_samples(self, N: int) -> int:
        """``reopen_delay``, default ``floor(N / 2)`` (``hold="event"``)."""
        return N // 2 if self.reopen_delay is None else self.reopen_delay


@dataclass(frozen=True)
class FixedMode:
    """The switch held in one position: mode 1 (open) or mode 2 (closed) of Figs. 9-10.

    Runs the loop of one mode only, e.g. to compare the simulator with the state
    space of that mode.

    Parameters
    ----------
    mode : {1, 2}
        Switch open (1) or closed (2).
    gate : {"action", "memory"}
        What the closed switch acts on, as in :class:`SwitchingLaw`.
    """

    mode: int
    gate: str = "action"

    def __post_init__(self):
        if self.mode not in (1, 2):
            raise ValueError(f"mode must be 1 (switch open) or 2 (switch closed), got {self.mode!r}")
        check_choice(self.gate, "gate", GATES)

    def runner(self, N: int) -> "_FixedRunner":
        """Per-sample "state machine" returning the fixed position."""
        return _FixedRunner(self.mode == 2)


class _FixedRunner:
    def __init__(self, closed: bool):
        self.closed = closed

    def step(self, s, active=True):
        return self.closed


class _SwitchRunner:
    """``closed[k]`` from ``S[k]``; works on floats and on arrays (a batch of runs)."""

    def __init__(self, sigma: float, hold: int):
        self.sigma, self.hold = sigma, hold
        self.prev_over = False
        self.remaining = 0

    def step(self, s, active=True):
        over = abs(s) > self.sigma
        if not self.hold:
            return over
        trigger = over > self.prev_over
        left = self.remaining - (self.remaining > 0)
        self.remaining = left + trigger * (self.hold - left)
        self.prev_over = over
        return self.remaining > 0


class _EventHoldRunner:
    """``hold="event"``: armed after ``2 N`` active samples at ``|S| <= sigma``; closed while over and
    ``reopen`` samples after, cut after ``max_closed`` samples and then open until ``|S| <= sigma``."""

    def __init__(self, sigma: float, N: int, max_closed: int, reopen: int):
        self.sigma, self.N, self.max_closed, self.reopen = sigma, N, max_closed, reopen
        self.n_active = 0
        self.armed = False
        self.closed_for = 0
        self.quiet = 0
        self.forced = False

    def step(self, s, active=True):
        self.n_active += bool(active)
        over = abs(s) > self.sigma
        if not self.armed:
            self.armed = self.n_active > 2 * self.N and not over
            return False
        if self.closed_for >= self.max_closed:
            self.forced = True
        self.quiet = 0 if over else self.quiet + 1
        if self.forced:
            self.forced = over
            closed = False
        else:
            closed = over or (self.closed_for > 0 and self.quiet <= self.reopen)
        self.closed_for = self.closed_for + 1 if closed else 0
        return closed
