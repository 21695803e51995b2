"""Disturbance prediction over the loop's short horizon: the layer below the predictive scheme.

The PRC's period memory is one predictor of the disturbance ``d`` ``h = d`` samples ahead
(paper §II-A: ``P̂ Ur = -Q z^-N D``, "the value one period earlier").  This package makes
that role explicit and offers predictors that learn online, all with one interface
(:class:`~repswitch.predictive.predictors.base.Predictor`):

* :mod:`repswitch.predictive.predictors.base` — the contract (increments in, predicted increments out), frozen LTI snapshots;
* :mod:`repswitch.predictive.predictors.memory` — :class:`PeriodMemory`, the PRC's memory ``Q z^-(N-h)`` (reduces the
  predictive scheme to the paper's PRC + C exactly);
* :mod:`repswitch.predictive.predictors.rls` — :class:`RLSPredictor`, a recursive least-squares autoregressive predictor
  (weighted by the loop's sensitivity, bounded for robustness);
* :mod:`repswitch.predictive.predictors.harmonic` — :class:`HarmonicKalman`, a Kalman filter on a harmonic oscillator whose
  frequency is tracked online (extended Kalman filter);
* :mod:`repswitch.predictive.predictors.bound` — the loop the predictor works in: the sensitivity that weights the RLS fit and
  a bound that keeps every frozen snapshot stable for a constant gain error in an interval;
* the combination of the period memory with a short-horizon correction is the RLS predictor
  given the period (``"rls+memory"``): the memory is one of its regressors, weighed online.
"""
import math

from ..._validate import check_choice
from .base import LinearPredictor, Predictor, ZeroPredictor
from .bound import FeedbackBound, sensitivity
from .harmonic import HarmonicKalman
from .memory import PeriodMemory
from .rls import RLSPredictor

__all__ = ["Predictor", "LinearPredictor", "ZeroPredictor", "FeedbackBound", "sensitivity", "PeriodMemory", "RLSPredictor", "HarmonicKalman",
           "PREDICTORS", "make_predictor"]

#: Names accepted by :func:`make_predictor` (and the CLI / benchmark).
PREDICTORS = ("none", "memory", "rls", "rls+memory", "kalman")


def make_predictor(name: str, horizon: int, N: int | None = None, q=None, loop=None, **options) -> Predictor:
    """A fresh predictor by name: ``"none"`` (C alone), ``"memory"`` (the PRC's, needs ``N``),
    ``"rls"``, ``"rls+memory"`` (needs ``N``) or ``"kalman"``; ``options`` go to its constructor.

    ``loop=(model, C)``: the RLS fit is weighted by the loop's sensitivity and bounded by
    :class:`FeedbackBound` (``delta`` in ``[-0.4, 0.4]``), the default of the predictive scheme; the
    sampling period ``Ts`` of the RLS and Kalman predictors (their lags, memory and period range are
    in seconds) is then the model's, and a different ``Ts`` is refused.
    """
    check_choice(name, "predictor", PREDICTORS)
    if loop is not None and name in ("rls", "rls+memory", "kalman"):
        model, C = loop
        if "Ts" in options and not math.isclose(options["Ts"], model.Ts, rel_tol=1e-9):
            raise ValueError(f"predictor {name!r}: Ts = {options['Ts']!r} s differs from the loop model's "
                             f"Ts = {model.Ts:g} s")
        options = dict(options, Ts=model.Ts)
        if name != "kalman":
            options = dict(dict(weight=sensitivity(model, C), bound=FeedbackBound(model, C)), **options)
    try:
        return _make(name, horizon, N, q, options)
    except TypeError as exc:                    # an option the predictor does not have
        raise ValueError(f"predictor {name!r}: {exc}") from None


def _make(name, horizon, N, q, options):
    if name == "none":
        return ZeroPredictor(horizon)
    if name == "rls":
        return RLSPredictor(horizon, **options)
    if name == "kalman":
        if N is not None:                       # the period is the filter's initial guess
            options = dict(dict(period=N * options.get("Ts", 0.04)), **options)
        return HarmonicKalman(horizon, **options)
    if name in ("memory", "rls+memory"):
        if N is None:
            raise ValueError(f"predictor {name!r} needs the period N (samples)")
        if name == "memory":
            return PeriodMemory(N, horizon, q, **options)
        return RLSPredictor(horizon, period=N, q=q, **options)
