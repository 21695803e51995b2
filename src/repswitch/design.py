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
(:func:`repswitch.robustness.maps.region.gain_map`), :func:`repswitch.replay.replay`, the test bed and the
command line all take it.  Their former loose arguments (``N``, ``C``, ``q``, ``model``, ...) build
one with :func:`as_design`, so both forms run the same code.  The analysis asks a design for its
mode matrices only (:meth:`ControllerDesign.mode_matrices`): another controller that provides them
is analysed by the same code.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_finite, check_positive
from .filters import ZeroPhaseFIR
from .plants import DiscretePlant, endoscope_axis
from .prc import RepetitiveController
from .switching import DEFAULT_KAPPA, DEFAULT_NOISE_STD, FixedMode, SwitchingLaw, check_hold, default_sigma

__all__ = ["ControllerDesign", "as_design", "check_controller"]


def check_controller(C, Ts: float, name: str):
    """Return the controller ``C`` (a gain as a float); raise unless it is a finite real gain or a
    discrete SISO python-control system with ``dt = Ts``."""
    if isinstance(C, numbers.Real) and not isinstance(C, bool):
        return check_finite(C, name)
    import control

    if not isinstance(C, (control.TransferFunction, control.StateSpace)):
        raise ValueError(f"{name} must be a real gain or a python-control LTI system, got {type(C).__name__}")
    if C.ninputs != 1 or C.noutputs != 1:
        raise ValueError(f"{name} must be SISO, got {C.ninputs} inputs and {C.noutputs} outputs")
    if not C.isdtime() or not np.isclose(C.dt, Ts):
        raise ValueError(f"{name} must be discrete with dt = Ts = {Ts}, got dt = {C.dt}")
    return C


@dataclass(frozen=True)
class ControllerDesign:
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
    C, Cref : float or discrete SISO LTI, default 4
        Feedback controller (Fig. 4, eqs. (6)-(9)) and feedforward controller (Fig. 3); the paper
        uses gains 4.
    switching : SwitchingLaw, FixedMode or None
        Switch rule of Fig. 6; ``None``: ``SwitchingLaw(sigma, hold)`` with the default threshold
        :attr:`sigma`.  ``FixedMode(1 | 2)`` holds the switch open or closed (Figs. 9, 10).
    hold : {"period", "level"}
        Rule of the default law (:class:`~repswitch.switching.SwitchingLaw`).
    noise_std : float, >= 0
        Measurement noise (px) the default threshold is designed for (> 0 when it is used).
    kappa : float, > 0
        Default threshold in standard deviations of the detector ``S`` (11) in steady state.

    Attributes
    ----------
    prc : RepetitiveController
        The PRC ``Cr`` of eq. (2) on ``model``, ``N`` and ``q``; building it checks them.

    Raises
    ------
    ValueError
        Naming the parameter and its allowed range.
    """

    model: DiscretePlant
    N: int
    q: ZeroPhaseFIR | None = None
    C: object = 4.0
    Cref: object = 4.0
    switching: SwitchingLaw | FixedMode | None = None
    hold: str = "period"
    noise_std: float = DEFAULT_NOISE_STD
    kappa: float = DEFAULT_KAPPA
    prc: RepetitiveController = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        prc = RepetitiveController(self.model, self.N, self.q)
        object.__setattr__(self, "prc", prc)
        object.__setattr__(self, "N", prc.N)
        object.__setattr__(self, "q", prc.q)
        object.__setattr__(self, "C", check_controller(self.C, prc.Ts, "C"))
        object.__setattr__(self, "Cref", check_controller(self.Cref, prc.Ts, "Cref"))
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
        period = check_positive(period, "period")
        Ts = check_positive(Ts, "Ts")
        return cls(endoscope_axis(Ts), int(round(period / Ts)), **fields)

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

    # ---------------------------------------------------------------- analysis
    def mode_matrices(self, delta: float, gain_at: str = "input") -> tuple[np.ndarray, np.ndarray]:
        """``(A_1(delta), A_2(delta))``: the closed loops of Figs. 9 (switch open) and 10 (closed), eqs.
        (14)-(20), for the gain error ``P = (1 + delta) P̂`` of eq. (21)
        (:func:`repswitch.closedloop.mode_matrices`)."""
        from .closedloop import mode_matrices

        return mode_matrices(self, delta=delta, gain_at=gain_at)

    def polytope(self, gain_at: str = "input"):
        """Both modes as the :class:`~repswitch.robustness.polytope.AffineModes` ``A_i0 + delta A_id``
        whose vertices enter the LMIs (16) (:func:`repswitch.robustness.polytope.loop_polytope`)."""
        from .robustness.polytope import loop_polytope

        return loop_polytope(self, gain_at=gain_at)


def as_design(value, build=None, **loose) -> ControllerDesign:
    """The design ``value``, or the design built from the loose arguments of the former signatures.

    Parameters
    ----------
    value : ControllerDesign, RepetitiveController or int
        A design (then none of ``loose`` may be given: the design holds them), a PRC (its model,
        ``N`` and ``Q``) or ``N`` (the model is ``loose["model"]``, default the endoscope axis).
    build : callable, optional
        ``build(value, **loose)`` builds the design from another kind of ``value`` (e.g. a period).
    **loose
        Fields of :class:`ControllerDesign`; ``None`` stands for the field's default.
    """
    given = {name: v for name, v in loose.items() if v is not None}
    if isinstance(value, ControllerDesign):
        if given:
            raise ValueError(f"{', '.join(given)} must not be given with a ControllerDesign, whose fields they "
                             "are: change the design (dataclasses.replace) and give the other arguments by keyword")
        return value
    if build is not None:
        return build(value, **given)
    if isinstance(value, RepetitiveController):
        return ControllerDesign(value.model, value.N, value.q, **given)
    model = given.pop("model", None)
    return ControllerDesign(endoscope_axis() if model is None else model, value, **given)
