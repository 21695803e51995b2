"""The predictive scheme as one design object: what is simulated is what is analysed.

The counterpart of :class:`repswitch.design.ControllerDesign` for the predictive scheme of
:mod:`repswitch.predictive.controller` (beyond the paper: the learnt predictor replaces the period memory of
the PRC ``Cr``, eq. (2), in the architecture of Fig. 6).  A :class:`PredictiveDesign` holds the
nominal model ``P̂`` (eq. (1)), the predictor, ``C``, ``Cref`` and the switch rule.  The
simulator takes its :meth:`~PredictiveDesign.controller`; the analysis takes the design itself:
:meth:`~PredictiveDesign.mode_matrices` gives the two modes of the loop with the predictor frozen
as it is now (:mod:`repswitch.predictive.closedloop`), so :func:`repswitch.robustness.polytope.loop_polytope`
and every Lyapunov test of :mod:`repswitch.robustness` analyse the loop the simulator runs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_finite, check_positive
from ..closedloop import check_controller
from ..design import DEFAULT_GAIN, AnalysedDesign, period_samples
from .eventswitch import EventSwitch
from ..plants import DiscretePlant, endoscope_axis
from .predictors import Predictor
from .controller import PredictiveController, check_predictive_parts
from ..switching import FixedMode

__all__ = ["PredictiveDesign"]


@dataclass(frozen=True, eq=False)
class PredictiveDesign(AnalysedDesign):
    """The predictive scheme: model, predictor, ``C``, ``Cref`` and switch rule.

    Parameters
    ----------
    model : DiscretePlant
        Nominal model ``P̂ = z^-d B/A`` (eq. (1)), minimum phase, stable or with integrators
        (:func:`~repswitch.predictive.controller.check_predictive_model`; the endoscope axis has one).
    predictor : Predictor
        Predictor of the disturbance over the loop's delay, horizon ``d``.  The design shares it
        with the controllers it builds: what a run learns is what :meth:`mode_matrices` freezes.
    C, Cref : float or discrete SISO LTI, default 4
        Feedback controller (Fig. 4) and feedforward controller (Fig. 3).
    switching : EventSwitch, FixedMode or None
        ``None``: never closed; ``FixedMode(1 | 2)``: held open / closed; ``EventSwitch``: the
        law for real motion.

    Raises
    ------
    ValueError
        Naming the parameter and its allowed range.
    """

    model: DiscretePlant
    predictor: Predictor
    C: object = 4.0
    Cref: object = 4.0
    switching: EventSwitch | FixedMode | None = None

    def __post_init__(self):
        check_predictive_parts(self.model, self.predictor, self.switching)
        object.__setattr__(self, "C", check_controller(self.C, self.model.Ts, "C"))
        object.__setattr__(self, "Cref", check_controller(self.Cref, self.model.Ts, "Cref"))

    @classmethod
    def for_recording(cls, period: float | None, Ts: float, predictor: str = "rls+memory", C=DEFAULT_GAIN,
                      Cref=DEFAULT_GAIN, switching: str = "event", noise_std: float = 0.5) -> "PredictiveDesign":
        """The design a recorded motion is replayed with (:func:`repswitch.replay.replay_predictive`).

        Parameters
        ----------
        period : float or None
            The motion's period, s: ``N = round(period / Ts)`` samples for the predictors that use one
            (``"memory"``, ``"rls+memory"``); ``None`` for the others.
        Ts : float
            Loop sampling period, s: the model is the endoscope axis sampled at ``Ts``.
        predictor : str
            One of :data:`repswitch.predictive.predictors.PREDICTORS`, fitted to the loop ``(P̂, C)``
            (:func:`~repswitch.predictive.predictors.make_predictor`).
        C, Cref : float or discrete SISO LTI
            Feedback and feedforward controllers (default 4).
        switching : {"event", "none"}
            The event law of :mod:`repswitch.predictive.eventswitch`, or none.
        noise_std : float
            Measurement noise, px: the event law's threshold floor (default 0.5, the test bed's).

        Returns
        -------
        PredictiveDesign

        Raises
        ------
        ValueError
            A ``period`` out of range (:func:`~repswitch.design.period_samples`); a predictor that needs a
            period without one; any other argument out of its range.
        """
        from .predictors import make_predictor

        check_choice(switching, "switching", ("event", "none"))
        Ts = check_positive(Ts, "Ts")
        model = endoscope_axis(Ts)
        N = None if period is None else period_samples(period, Ts)
        noise_std = check_finite(noise_std, "noise_std")
        law = EventSwitch(noise_std=noise_std) if switching == "event" else None
        return cls(model, make_predictor(predictor, model.d, N=N, loop=(model, C)), C, Cref, law)

    def controller(self, reset_predictor: bool = True) -> PredictiveController:
        """The controller the simulator runs (:class:`~repswitch.predictive.controller.PredictiveController`);
        ``reset_predictor=False`` keeps what the predictor has learnt (a frozen, trained run)."""
        return PredictiveController(self.model, self.predictor, self.C, self.Cref, self.switching,
                                    reset_predictor=reset_predictor)

    def mode_matrices(self, delta: float, gain_at: str = "input") -> tuple[np.ndarray, np.ndarray]:
        """``(A_1(delta), A_2(delta))``: the loop with the predictor frozen as it is now, switch open
        and closed (:func:`~repswitch.predictive.closedloop.predictive_loop`), for ``P = (1 + delta) P̂`` (eq. (21))."""
        from .closedloop import frozen_modes, predictive_loop

        return tuple(np.asarray(predictive_loop(self.model, f, self.C, delta, gain_at).A)
                     for f in frozen_modes(self.predictor))
