"""Fixtures of the predictive tests: predictors trained on a noisy breathing-like increment signal."""
import numpy as np
import pytest

from repswitch.plants import endoscope_axis
from repswitch.predictive.predictors import make_predictor

TS = 0.04
MODEL = endoscope_axis()


def _trained(name):
    """A predictor ``name`` (``make_predictor(name, 4, N=100, loop=(MODEL, 4.0))``) after 1500 increments
    of ``30 sin(2 pi t / 4.3)`` plus noise, adaptation then stopped; returned with those increments."""
    rng = np.random.default_rng(0)
    t = np.arange(1500) * TS
    v = np.diff(np.r_[0.0, 30 * np.sin(2 * np.pi * t / 4.3) + rng.normal(0, 0.5, t.size)])
    p = make_predictor(name, 4, N=100, loop=(MODEL, 4.0), **({"Ts": TS} if name == "kalman" else {}))
    for x in v:
        p.step(x)
    p.adapt = False
    return p, v


@pytest.fixture
def trained():
    """``trained(name)``: ``(predictor, increments)``, the predictor ``name`` trained and frozen (a new one each call)."""
    return _trained
