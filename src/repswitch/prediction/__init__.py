"""Disturbance prediction over the loop's short horizon: the layer below the predictive scheme.

The PRC's period memory is one predictor of the disturbance ``d`` ``h = d`` samples ahead
(paper §II-A: ``P̂ Ur = -Q z^-N D``, "the value one period earlier").  This package makes
that role explicit and offers predictors that learn online, all with one interface
(:class:`~.base.Predictor`):

* :mod:`.base` — the contract (increments in, predicted increments out), frozen LTI snapshots;
* :mod:`.memory` — :class:`PeriodMemory`, the PRC's memory ``Q z^-(N-h)`` (reduces the
  predictive scheme to the paper's PRC + C exactly);
* :mod:`.rls` — :class:`RLSPredictor`, a recursive least-squares autoregressive predictor;
* :mod:`.harmonic` — :class:`HarmonicKalman`, a Kalman filter on a harmonic oscillator whose
  frequency is tracked online (extended Kalman filter);
* :mod:`.bound` — the loop the predictor works in: the sensitivity that weights the RLS fit and
  a small-gain bound that keeps every frozen snapshot robust to the gain error;
* :mod:`.combined` — :class:`MemoryWithCorrection`, the period memory plus a short-horizon
  correction learnt on its residual.
"""
from .base import LinearPredictor, Predictor, ZeroPredictor
from .bound import FeedbackBound, sensitivity
from .combined import MemoryWithCorrection
from .harmonic import HarmonicKalman
from .memory import PeriodMemory
from .rls import RLSPredictor

__all__ = ["Predictor", "LinearPredictor", "ZeroPredictor", "FeedbackBound", "sensitivity", "PeriodMemory", "RLSPredictor", "HarmonicKalman",
           "MemoryWithCorrection", "PREDICTORS", "make_predictor"]

#: Names accepted by :func:`make_predictor` (and the CLI / benchmark).
PREDICTORS = ("none", "memory", "rls", "kalman", "memory+rls")


def make_predictor(name: str, horizon: int, N: int | None = None, q=None, loop=None, **options) -> Predictor:
    """A fresh predictor by name: ``"none"`` (C alone), ``"memory"`` (needs ``N``), ``"rls"``,
    ``"kalman"`` or ``"memory+rls"`` (needs ``N``); ``options`` go to its constructor.

    ``loop=(model, C)``: the RLS fit is weighted by the loop's sensitivity and bounded by
    :class:`FeedbackBound` (``delta_bar`` 0.4), the default of the predictive scheme.
    """
    if loop is not None and name in ("rls", "memory+rls"):
        model, C = loop
        options = dict(dict(weight=sensitivity(model, C), bound=FeedbackBound(model, C)), **options)
    if name == "none":
        return ZeroPredictor(horizon)
    if name == "rls":
        return RLSPredictor(horizon, **options)
    if name == "kalman":
        return HarmonicKalman(horizon, **options)
    if name in ("memory", "memory+rls"):
        if N is None:
            raise ValueError(f"predictor {name!r} needs the period N (samples)")
        mem = PeriodMemory(N, horizon, q)
        return mem if name == "memory" else MemoryWithCorrection(mem, RLSPredictor(horizon, **options))
    raise ValueError(f"predictor must be one of {PREDICTORS}, got {name!r}")
