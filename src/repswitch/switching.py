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

Why a push comes back (exact model ``P = P̂``).  Whatever ``C`` and the switch, the paper's law
(``gate="action"``) has ``E = Ŷ - Yd = -P̂ Ur - D`` (the closed switch removes ``Url`` from the plant's
input and the model's alike), so with the PRC (2)

    E = -(1 - Q z^-N) D,        Ur = Cr E = -P̂^-1 Q z^-N D:

the PRC's action is last period's disturbance inverted, an FIR of ``D``.  A push ``Dp`` therefore
returns one period later as ``Ur = -P̂^-1 Q z^-N Dp``, whatever ``C`` has done meanwhile.  The switch
of (11) blocks ``Url`` for ``N`` samples only, from the detection on.  On an integral plant the
learnt action of a held step is an impulse (``A = 1 - z^-1`` differentiates it), blocked, and the model
keeps the injected ``-Url`` in its integrator; a released push's learning, a pulse of the push's
length, is not blocked.  On a stable plant (``A(1) != 0``) the learnt action of a held step is a step
``-Dp / P̂(1)`` that outlasts the closing and the model forgets what it received.

What a push should become.  A held push is the new normal: ``C`` rejects it (``Yd = S Dp``,
``S = 1 / (1 + P C)``, the response of ``C`` alone), the PRC replays neither the push nor its release,
and ``E`` returns to zero.  With ``Ur`` fixed by ``D`` alone, the only free choice is how ``Ur`` is
shared between the plant and the model: send ``Ue = -P̂^-1 Q z^-N Dp`` (the event's share of ``Ur``) to
the model and not to the plant, ``U = Uc + Ur - Ue`` and ``Ŷ = P̂ (Uc - Ue)``.  Then ``E`` is still
``-(1 - Q z^-N) D``, and the plant receives ``Uc + Ur - Ue``, the action of ``D - Dp``: the push's
effect is that of ``C`` alone, in every period (until the hand-over below), on stable and integral
plants alike.

The memory gate (``SwitchingLaw(gate="memory")``, :class:`~repswitch.prc.GatedRepetitiveLaw`) builds
``Ue`` from what the switch marks as the event.  ``Ur`` runs (10) unchanged.  On the error the learning
reads, ``Ed = z^-Ld E`` (``Ld = N - m - d``), a reference ``Rd`` repeats the last period while closed
and follows ``Ed`` while open; the event ``X = Ed - Rd`` (0 while open; while closed, ``Ed`` minus the
period before) is learnt into an event memory, ``Ue = G X / M`` with ``G = A Q_c / B`` and
``M = 1 - Q_c z^-(N-m)`` (``Cr = z^-Ld G / M``).  When the closing covers every sample at which
``Ed`` carries the event, ``X = z^-Ld (1 - Q z^-N) Dp`` and ``Ue = -P̂^-1 Q z^-N Dp`` exactly; the
reference removes the periodic residual ``-(1 - Q) D`` of a ``Q != 1`` from ``X``, and ``G``'s
recursion (``1 / B``) and ``Q``'s taps past the closing go to ``Ue`` as well.  A release is a second
event of opposite sign, learnt into ``Ue`` too, which returns ``Ue`` to zero.

What ``Ue`` keeps.  ``E`` does not see ``Ue`` (exact model), so nothing corrects what ``Ue`` learns:
while closed ``X`` also carries the noise of ``Ed`` and of the repeated ``Rd``, and ``1 / M`` keeps
it (for ever at the roots of ``M`` on the unit circle, ``z = 1`` for a stable model with ``Q(1) = 1``).
Two resets of the event memory bound what it keeps:

* a closing is an event once ``|S| > event_level sigma`` at one of its samples (default
  ``5 sigma``: ``20 std(S)`` at the design's noise level, ``6.7 std(S)`` at three times it; a held push
  of at least ``5 sigma / (2 floor(N/2) + 1)`` px, or a push of 20 px over at least ``sigma / 4``
  samples; a smaller push is a closing that is no event).  Before that the closed samples' whole ``Ed`` goes to ``Ue`` (the plant's share ``Ur - Ue`` learns nothing and
  repeats itself); when the closing becomes an event, ``Ue`` is set to what ``X = Ed - Rd`` over the
  closing would have given.  At the end of a closing that is no event, its share of ``Ue`` is removed
  and ``Rd`` over it set back to ``Ed``: from then on the plant gets (10) as if the switch had stayed
  open, and false closings leave no trace;
* ``handover`` periods (default 5) after the end of the last event's closing, ``Ue`` is cleared and the
  PRC's action reaches the plant in full: a push held that long is the new normal, learnt by the PRC
  as by the paper's law (on a stable plant ``C`` alone would leave ``S(1) Dp`` of it for ever; with a
  gain error ``Ue`` also reaches ``E``, through ``delta P̂ Ue``, and the hand-over's change of ``E`` can
  itself be an event).  A push released after the hand-over is itself an event: ``C``
  alone rejects its release until the next hand-over.

Measured with a breathing of 100 px, pushes of 20 px (released and held), ``C = 2``, the paper's ``Q``
and ``N = 50``: with 1 px of noise (the design's) and ``delta`` in ``{0, +-0.3}`` the periodic residual
is within 10 % of the paper's law's on the stage and the endoscope (tested at ``N = 20``); with a
threshold designed for 1 px and 3 px of noise the switch closes 18-38 % of the time and the residual is below that of a gate that only
freezes ``Ur`` while closed but on the endoscope with ``delta = 0`` (0.3 % above) and ``delta = -0.3``
(3 % above).

The switch rule for the memory gate is ``hold="event"``: closed while ``|S| > sigma`` and, in an
event, ``reopen_delay`` samples after, armed once the PRC has learnt its start, at most ``max_closed``
samples.  ``S`` (11) sums ``E`` over the samples ``Url`` reads, ``±floor(N/2)`` around ``Ed``, so it is
over ``sigma`` about ``floor(N/2) - 2 sigma / |Dp|`` samples before and after the event reaches
``Ed``.  A push released exactly one period after it starts has ``E = -Dp`` then ``+Dp``: ``S`` changes
sign inside the event and is below ``sigma`` for about ``sigma / |Dp|`` samples; the default
``reopen_delay = floor(N / 2)`` bridges that for every push above the detection limit ``2 sigma / N``.
Closing when ``E`` is periodic costs nothing (``X = 0`` but for noise), opening within an event lets
its learning reach the plant: the delay errs on the long side.  ``benchmarks/push_echo.py`` measures
the excess over ``C`` alone.

Modes of the memory gate (:func:`repswitch.closedloop.switched_loop` with ``gate="memory"``, state
``[Xp; Xd; Xg; Xm; Xx; Xge; Xe; Xp̂; Xc]``).  Only the reference block changes with the switch: open,
a shift register of ``Ed`` with output 0; closed, a repetition ``Rd[k] = Rd[k - N]`` with output
``Ed - Rd[k - N]``.

* Mode 1 has the transfer functions of the paper's mode 1 from ``R, D`` to ``Yd, E`` (``Cr`` realised
  as delay, ``G``, ``1 / M``) and adds two blocks: the event memory ``1 / M`` without input
  (eigenvalues: the roots of ``M``) and the reference's shift register (eigenvalues 0).  Its spectral
  radius is the larger of the paper's mode 1 and of the roots of ``M``.
* Mode 2 removes the dead-beat PRC loop ``1 + P̂ Cr`` of the paper's mode 2 and adds the reference's
  repetition: its eigenvalues are the ``N``-th roots of unity, the roots of ``M`` and of the denominator
  of ``G`` (the zeros of ``P̂``), and others strictly inside the unit circle.  In the coordinates
  ``Ur - Ue`` the plant's share ``G Rd / M`` has no input from ``E``; the rest is the loop of ``P`` and
  ``C`` (``1 + P C``) and the PRC's loop on the model, whose characteristic polynomial
  ``M + Q_c z^-(N-m) = 1`` leaves only the cancelled poles and zeros of ``P̂``.

The two resets of the event memory (a closing that is no event, the hand-over) are jumps of the
state ``[Xge; Xe]`` (and of ``Xx``) at one sample, not modes: between them the loop is one of the two
modes below.

So both modes have unit-circle eigenvalues wherever ``M`` has roots on the circle (``Q = 1``: the
``N``-th roots of unity, without ``1`` for an integral model; the paper's ``Q``: ``z = 1`` for a stable
model, none for an integral one), and mode 2 in addition the ``N``-th roots of unity of the reference.
Mode 2 is never Schur-stable, mode 1 is not when ``M`` has roots on the circle.  The quadratic test
(16), the switched test and the dwell tests of :mod:`repswitch.robustness.dwell` prove asymptotic
stability for sets of signals that contain mode 2 held for ever (the closed runs of ``hold="event"``
have no lower bound: ``dwell = 1``, arbitrary switching) and cannot hold here.

What :func:`repswitch.robustness.shared.shared_subspace`
checks on the modes: the unit-circle eigenspace ``V`` of mode 1 (periodic states with ``E = 0``, the
event memory and the PRC holding a pattern; ``X = 0`` there) is invariant under mode 2 too, both modes
act on ``V`` as the same map, and its eigenvalues, the roots of ``M`` on the circle, are distinct, so a
state in ``V`` stays bounded whatever the switch.  Not certified: the stability of the quotient (the
state modulo ``V``, whose mode 2 keeps the reference's ``N``-th roots of unity) under the switching
signals of ``hold="event"`` (closed runs of at most ``max_closed`` samples, each followed by an open
sample).  The memory gate's loop therefore has no stability certificate; its behaviour is measured by
simulation (``benchmarks/push_echo.py``).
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
        input and the model's, the PRC's memory keeps it.  ``"memory"``: what the PRC learns while
        the switch is closed goes to an event memory ``Ue`` that drives the model and not the plant
        (:class:`~repswitch.prc.GatedRepetitiveLaw`): plant ``Uc + Ur - Ue``, model ``Uc - Ue``.
        See the section "The memory gate" of the module docstring.
    max_closed : int, optional
        Longest closing of ``hold="event"`` (samples, ``>= 1``); default ``3 N``.
    reopen_delay : int, optional
        ``hold="event"``: samples the switch stays closed after the last sample with ``|S| > sigma``
        when the closing is an event (``|S| > event_level sigma`` in it; ``>= 0``); default
        ``floor(N / 2)``, which bridges the change of sign of ``S`` within an event for every push
        above the detection limit ``2 sigma / N`` (section "The memory gate").
    event_level : float, default 5
        A closing is an event once ``|S| > event_level sigma`` in it (``>= 1``): the memory gate keeps
        what it learnt of an event and forgets what it learnt of any other closing.  With the default
        ``sigma`` (``kappa = 4``) that is ``20 std(S)`` at the design's noise, ``6.7 std(S)`` at three times it.
    handover : int, default 5
        ``gate="memory"``: periods (``>= 1``) after the end of the last event's closing at which the event
        memory is cleared and the PRC's action reaches the plant in full (an event held that long is the
        new normal).
    """

    sigma: float
    hold: str = "period"
    gate: str = "action"
    max_closed: int | None = None
    reopen_delay: int | None = None
    event_level: float = 5.0
    handover: int = 5

    def __post_init__(self):
        object.__setattr__(self, "sigma", check_positive(self.sigma, "sigma"))
        check_hold(self.hold)
        check_choice(self.gate, "gate", GATES)
        if self.max_closed is not None:
            object.__setattr__(self, "max_closed", check_int(self.max_closed, "max_closed", minimum=1))
        if self.reopen_delay is not None:
            object.__setattr__(self, "reopen_delay", check_int(self.reopen_delay, "reopen_delay", minimum=0))
        level = check_positive(self.event_level, "event_level")
        if level < 1.0:
            raise ValueError(f"event_level must be >= 1 (a multiple of sigma), got {level!r}")
        object.__setattr__(self, "event_level", level)
        object.__setattr__(self, "handover", check_int(self.handover, "handover", minimum=1))

    def runner(self, N: int):
        """Per-sample state machine for a PRC of period ``N``: ``step(S[k], active) -> closed``."""
        if self.hold == "event":
            return _EventHoldRunner(self.sigma, N, self.closing_limit(N), self.reopen_samples(N),
                                    self.event_threshold)
        return _SwitchRunner(self.sigma, N if self.hold == "period" else 0)

    def closing_limit(self, N: int) -> int:
        """``max_closed``, default ``3 N`` (``hold="event"``)."""
        return 3 * N if self.max_closed is None else self.max_closed

    def reopen_samples(self, N: int) -> int:
        """``reopen_delay``, default ``floor(N / 2)`` (``hold="event"``)."""
        return N // 2 if self.reopen_delay is None else self.reopen_delay

    @property
    def event_threshold(self) -> float:
        """``event_level sigma``: the level of ``|S|`` that makes a closing an event (px samples)."""
        return self.event_level * self.sigma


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
    """``hold="event"``: armed after ``2 N`` active samples at ``|S| <= sigma``; closed while over and,
    in an event (``|S| > event`` in the closing), ``reopen`` samples after; cut after ``max_closed``
    samples and then open until ``|S| <= sigma``."""

    def __init__(self, sigma: float, N: int, max_closed: int, reopen: int, event: float):
        self.sigma, self.N, self.max_closed, self.reopen, self.event = sigma, N, max_closed, reopen, event
        self.n_active = 0
        self.armed = False
        self.closed_for = 0
        self.quiet = 0
        self.forced = False
        self.in_event = False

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
            closed = over or (self.in_event and self.closed_for > 0 and self.quiet <= self.reopen)
        self.in_event = closed and (self.in_event or abs(s) > self.event)
        self.closed_for = self.closed_for + 1 if closed else 0
        return closed
