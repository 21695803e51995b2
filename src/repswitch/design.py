"""The controller design of the paper as one object: what is simulated is what is analysed.

A :class:`ControllerDesign` holds everything the control law is made of:

* the nominal model ``P̂ = z^-d B/A`` (eq. (1)) the controller is built on;
* the robustness filter ``Q`` and the period ``N`` of the PRC ``Cr = P̂^-1 Q z^-N / (1 - Q z^-N)``
  (eq. (2) with ``Q``, law (10));
* the feedback controller ``C`` (Fig. 4, eqs. (6)-(9)) and the feedforward controller ``Cref``
  (Fig. 3);
* the switching rule of Fig. 6 on the detector ``S`` (11), with its default threshold
  ``sigma = kappa std(S)`` (:mod:`repswitch.switching`).

The simulator (:func:`repswitch.schemes.simulate`), the closed-loop builder
(:func:`repswitch.closedloop.mode_matrices`, Figs. 9-10, eqs. (14)-(20)), the polytope of the LMI
tests (:func:`repswitch.robustness.polytope.loop_polytope`, eq. (16)), the Fig. 8 map
(:func:`repswitch.robustness.maps.region.gain_map`), the dwell-time maps
(:mod:`repswitch.robustness.maps.dwell`, :mod:`repswitch.robustness.maps.distributed`),
:func:`repswitch.replay.replay`, the test bed and the command line all take it; a map over gains
analyses the designs ``dataclasses.replace(design, C=gain)``.  The analysis asks a design for its
mode matrices only (:meth:`AnalysedDesign.mode_matrices`): another controller that provides them
(:class:`repswitch.predictive.design.PredictiveDesign`) is analysed by the same code.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_finite, check_positive
from .closedloop import check_controller, check_stabilises, mode_matrices, scheme_controller
from .filters import ZeroPhaseFIR, paper_q
from .plants import DiscretePlant, check_gain_at, endoscope_axis
from .prc import RepetitiveController
from .robustness.polytope import AffineModes, loop_polytope
from .switching import DEFAULT_KAPPA, DEFAULT_NOISE_STD, FixedMode, SwitchingLaw, check_hold, default_sigma

__all__ = ["AnalysedDesign", "ControllerDesign", "MEMO_SIZE", "DEFAULT_GAIN", "MAX_PERIOD_SAMPLES", "period_samples"]

#: ``C`` and ``Cref`` of a design that leaves them out: the paper's gains for the endoscope axis (§III).
DEFAULT_GAIN = 4.0

#: Longest period of a design made for a recording (:meth:`ControllerDesign.for_recording`,
#: :meth:`repswitch.predictive.design.PredictiveDesign.for_recording`), in loop periods: a memory of
#: that many samples.
MAX_PERIOD_SAMPLES = 1e8

#: Loops a :class:`ControllerDesign` keeps (:meth:`ControllerDesign.mode_matrices`); a loop at
#: ``N = 125`` is 2 x 0.5 MB.
MEMO_SIZE = 16


def period_samples(period: float, Ts: float) -> int:
    """``N = round(period / Ts)``: a motion's period (s) in loop periods ``Ts`` (s), for a design made for a
    recording.

    Raises
    ------
    ValueError
        ``period`` or ``Ts`` not positive, ``period`` below ``Ts / 2`` (``N = 0``) or above
        :data:`MAX_PERIOD_SAMPLES` loop periods.
    """
    period, Ts = check_positive(period, "period"), check_positive(Ts, "Ts")
    if not period / Ts < MAX_PERIOD_SAMPLES:
        raise ValueError(f"period must be below {MAX_PERIOD_SAMPLES:g} loop periods Ts = {Ts:g} s, "
                         f"got {period!r} s")
    N = int(round(period / Ts))
    if N < 1:
        raise ValueError(f"period must be >= Ts / 2 = {Ts / 2:g} s (N = round(period / Ts) >= 1 sample), "
                         f"got {period!r} s")
    return N


class AnalysedDesign:
    """A design the robustness analysis takes: it gives the two mode matrices of its loop.

    Subclasses define ``mode_matrices(delta, gain_at)``, the closed loops of Figs. 9 (switch open)
    and 10 (closed) for the gain error ``P = (1 + delta) P̂`` of eq. (21), affine in ``delta``.
    """

    def mode_matrices(self, delta: float, gain_at: str = "input") -> tuple[np.ndarray, np.ndarray]:
        """``(A_1(delta), A_2(delta))`` of eqs. (14)-(20)."""
        raise NotImplementedError(f"{type(self).__name__} must define mode_matrices(delta, gain_at)")

    def polytope(self, gain_at: str = "input") -> AffineModes:
        """Both modes as the :class:`~repswitch.robustness.polytope.AffineModes` ``A_i0 + delta A_id``
        whose vertices enter the LMIs (16) (:func:`repswitch.robustness.polytope.loop_polytope`)."""
        return loop_polytope(self, gain_at)


@dataclass(frozen=True)
class ControllerDesign(AnalysedDesign):
    """The switched repetitive controller of the paper: model, PRC, ``C``, ``Cref`` and switch rule.

    Parameters
    ----------
    model : DiscretePlant
        Nominal model ``P̂ = z^-d B/A`` (eq. (1), gain 1) the PRC inverts and the schemes simulate
        (``Yth = P̂ Uref``, ``Ŷ = P̂ Uc``); minimum phase, stable or with integral effect.
    N : int
        Samples per disturbance period, ``N >= m + d``.
    q : ZeroPhaseFIR, default :func:`~repswitch.filters.paper_q`
        Robustness filter ``Q`` of the PRC (§II-A); ``Q = 1`` gives eq. (2).
    C, Cref : float or discrete SISO LTI, default :data:`DEFAULT_GAIN`
        Feedback controller (Fig. 4, eqs. (6)-(9)) and feedforward controller (Fig. 3); the paper
        uses gains 4.  Neither may destabilise the model: no root of ``1 + P̂ C`` (or of
        ``1 + P̂ Cref``) outside the unit circle (:func:`~repswitch.closedloop.loop_poles`).
    switching : SwitchingLaw, FixedMode or None
        Switch rule of Fig. 6; ``None``: ``SwitchingLaw(sigma, hold)`` with the default threshold
        :attr:`sigma`.  ``FixedMode(1 | 2)`` holds the switch open or closed (Figs. 9, 10).
    hold : {"period", "level", "event"}
        Rule of the default law (:class:`~repswitch.switching.SwitchingLaw`).
    noise_std : float, >= 0
        Measurement noise (px) the default threshold is designed for (> 0 when it is used).
    kappa : float, > 0
        Default threshold in standard deviations of the detector ``S`` (11) in steady state.

    defaulted : tuple of str
        The parameters among ``q``, ``C``, ``Cref`` left out, so set to the paper's values (set by the
        design; :func:`dataclasses.replace` keeps a name while its value is still the default).

    Attributes
    ----------
    prc : RepetitiveController
        The PRC ``Cr`` of eq. (2) on ``model``, ``N`` and ``q``; building it checks them.

    Notes
    -----
    The defaults are the paper's design for the endoscope axis; on another model they are a
    starting point, named in :attr:`defaulted` (an attribute rather than a warning: the paper's own
    notebooks use them, and a warning would print on every page of the book) and in the error when
    they destabilise the model.

    The design keeps the last :data:`MEMO_SIZE` loops it built (:meth:`mode_matrices`, keyed by
    ``(delta, gain_at)``): the analyses ask for the same loop many times (the polytope of each
    realisation, the tests of one gain of a map).  The memo belongs to the instance; a design made
    by ``dataclasses.replace`` starts with an empty one.

    Raises
    ------
    ValueError
        Naming the parameter and its allowed range.
    """

    model: DiscretePlant
    N: int
    q: ZeroPhaseFIR | None = None
    C: object = None
    Cref: object = None
    switching: SwitchingLaw | FixedMode | None = None
    hold: str = "period"
    noise_std: float = DEFAULT_NOISE_STD
    kappa: float = DEFAULT_KAPPA
    defaulted: tuple = field(default=(), repr=False, compare=False)
    prc: RepetitiveController = field(init=False, repr=False, compare=False)
    _memo: OrderedDict = field(init=False, repr=False, compare=False, default_factory=OrderedDict)

    def __post_init__(self):
        still = {"q": lambda q: isinstance(q, ZeroPhaseFIR) and np.array_equal(q.taps, paper_q().taps),
                 "C": lambda c: c is DEFAULT_GAIN or c == DEFAULT_GAIN, "Cref": lambda c: c is DEFAULT_GAIN or c == DEFAULT_GAIN}
        defaulted = [n for n in ("q", "C", "Cref")
                     if getattr(self, n) is None or (n in self.defaulted and still[n](getattr(self, n)))]
        prc = RepetitiveController(self.model, self.N, self.q)
        object.__setattr__(self, "prc", prc)
        object.__setattr__(self, "N", prc.N)
        object.__setattr__(self, "q", prc.q)
        object.__setattr__(self, "defaulted", tuple(defaulted))
        for name in ("C", "Cref"):
            value = DEFAULT_GAIN if getattr(self, name) is None else getattr(self, name)
            value = check_controller(value, prc.Ts, name)
            check_stabilises(self.model, value, name, " (the default: the paper's gain for the endoscope axis)"
                             if name in defaulted else "")
            object.__setattr__(self, name, value)
        if self.switching is not None and not isinstance(self.switching, (SwitchingLaw, FixedMode)):
            raise ValueError(f"switching must be a SwitchingLaw or FixedMode, got {type(self.switching).__name__}")
        check_hold(self.hold)
        noise_std = check_finite(self.noise_std, "noise_std")
        if noise_std < 0:
            raise ValueError(f"noise_std must be >= 0 px, got {noise_std!r}")
        object.__setattr__(self, "noise_std", noise_std)
        object.__setattr__(self, "kappa", check_positive(self.kappa, "kappa"))

    # ------------------------------------------------------------ constructors
    @classmethod
    def paper(cls, N: int, C=4.0, **fields) -> "ControllerDesign":
        """The paper's design: endoscope axis ``Ts z^-4/(1 - z^-1)``, ``Ts = 0.04`` s (§III-A), its ``Q``,
        ``C = Cref = 4``; ``N = 15`` for the LMI map of Fig. 8, ``N = 125`` (5 s) for the simulations."""
        return cls(endoscope_axis(), N, C=C, **fields)

    @classmethod
    def for_recording(cls, period: float, Ts: float, **fields) -> "ControllerDesign":
        """The design a recorded motion is replayed with: the endoscope axis sampled at the loop period
        ``Ts`` (s), the paper's ``Q`` and ``N = round(period / Ts)`` for the motion's ``period`` (s)."""
        N = period_samples(period, Ts)
        return cls(endoscope_axis(Ts), N, **fields)

    # ----------------------------------------------------------------- the law
    @property
    def Ts(self) -> float:
        """Sampling period of the model, s."""
        return self.prc.Ts

    @property
    def sigma(self) -> float:
        """Default threshold ``kappa std(S)`` on ``|S|`` (px samples) for white noise of ``noise_std`` px
        (:func:`~repswitch.switching.default_sigma`): the threshold of the default law."""
        return default_sigma(self.prc, check_positive(self.noise_std, "noise_std"), self.kappa)

    @property
    def law(self) -> SwitchingLaw | FixedMode:
        """The switch rule run by the switching scheme (Fig. 6): :attr:`switching`, else the default law."""
        return self.switching if self.switching is not None else SwitchingLaw(self.sigma, self.hold)

    # ---------------------------------------------------------------- export
    def controller_ss(self, mode: int = 1):
        """The controller of the switching scheme in switch mode ``mode`` (1 open, 2 closed) as one
        python-control ``StateSpace``, inputs ``[r, yd]``, outputs ``[u, e]``
        (:func:`repswitch.closedloop.scheme_controller`): Cref, the two models, the PRC and C,
        sample for sample the simulator's controller with the PRC active from ``k = 0``."""
        return scheme_controller(self, mode)

    # ---------------------------------------------------------------- analysis
    def mode_matrices(self, delta: float, gain_at: str = "input") -> tuple[np.ndarray, np.ndarray]:
        """``(A_1(delta), A_2(delta))``: the closed loops of Figs. 9 (switch open) and 10 (closed), eqs.
        (14)-(20), for the gain error ``P = (1 + delta) P̂`` of eq. (21)
        (:func:`repswitch.closedloop.mode_matrices`).

        ``control.interconnect`` linearises the interconnection numerically (0.1 s at ``N = 15``, 0.5 s
        at ``N = 125``); the design keeps the last :data:`MEMO_SIZE` loops, keyed by ``(delta,
        gain_at)``, least recently used first out.  The build is deterministic: a kept loop is the
        arrays a new build returns; copies are returned.
        """
        key = (check_finite(delta, "delta"), check_gain_at(gain_at))
        if key in self._memo:
            self._memo.move_to_end(key)
        else:
            self._memo[key] = mode_matrices(self, *key)
            while len(self._memo) > MEMO_SIZE:
                self._memo.popitem(last=False)
        return tuple(a.copy() for a in self._memo[key])
