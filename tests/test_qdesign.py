"""The proposed robustness filter (:mod:`repswitch.qdesign`): the small-gain condition it states,
checked on a fine grid from its taps and by simulating the PRC on a plant with the model error it
covers; the learning-gain bound; the widest band (the smallest ``m``); refusals naming the parameter."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import unit_q
from repswitch.plants import DiscretePlant
from repswitch.qdesign import design_q, hann_q, inverse_gain, learning_gain, small_gain_level
from repswitch.scenarios import Scenario
from repswitch.schemes import simulate

STAGE = DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01)
DELAY_ERROR = lambda omega: 2 * np.abs(np.sin(omega * STAGE.Ts / 2))  # noqa: E731  |z^-1 - 1|: one sample of delay


def _response(q, w):
    """``Q(e^{jw})`` summed from the taps directly."""
    return np.array([np.sum(q.taps * np.exp(-1j * wk * np.arange(-q.m, q.m + 1))) for wk in w])


def test_inverse_and_learning_gains_of_the_stage():
    assert inverse_gain(STAGE) == pytest.approx((1 + 1.6 + 0.64) / (0.02 - 0.015))    # |A(-1) / B(-1)| = 648
    assert learning_gain(STAGE, unit_q()) == pytest.approx(648.0)
    q = design_q(STAGE, band=1.0, max_learning_gain=20.0)
    w = np.linspace(0, np.pi, 20001)
    inv = np.polyval(STAGE.a[::-1], np.exp(-1j * w)) / np.polyval(STAGE.b[::-1], np.exp(-1j * w))
    assert np.max(np.abs(inv * _response(q, w))) <= 20.0 * (1 + 1e-6)
    assert learning_gain(STAGE, hann_q(q.m - 1)) > 20.0                              # the smallest m
    assert np.all(q.taps > 0) and q.dc_gain == pytest.approx(1.0, abs=1e-15)


def test_the_small_gain_condition_holds_and_the_loop_with_that_model_error_is_stable():
    q = design_q(STAGE, band=2.0, margin=DELAY_ERROR)
    w = np.linspace(0, np.pi, 20001)
    assert np.max(2 * np.abs(np.sin(w / 2)) * np.abs(_response(q, w))) < 1.0
    assert small_gain_level(q, DELAY_ERROR, STAGE.Ts) < 1.0 <= small_gain_level(hann_q(q.m - 1), DELAY_ERROR, STAGE.Ts)
    assert np.max(np.abs(1 - _response(q, np.linspace(0, 2 * np.pi * 2.0 * STAGE.Ts, 200)))) <= 0.05
    late = DiscretePlant(b=STAGE.b, a=STAGE.a, d=STAGE.d + 1, Ts=STAGE.Ts)            # P = P̂ z^-1: Δ = z^-1 - 1
    sc = Scenario("p", Ts=0.01, duration=40.0, period=0.5, t_on=1.0, amplitude=20.0)
    peaks = {}
    for name, filt in (("unit", unit_q()), ("designed", q)):
        res = simulate("prc", sc, ControllerDesign(STAGE, 50, filt, C=1.0, Cref=1.0), plant=late)
        peaks[name] = (res.peak_error(1.0, 3.0), res.peak_error(35.0, 40.0))
    assert peaks["unit"][1] > 10 * peaks["unit"][0]           # Q = 1 misses the condition: the loop diverges
    assert peaks["designed"][1] < 0.1 * peaks["designed"][0]  # the designed Q: it converges


@pytest.mark.parametrize("kwargs, match", [
    (dict(band=10.0, margin=DELAY_ERROR), r"band = 10 Hz is not passed .*\(m = 1:"),
    (dict(band=60.0), r"band must be in \[0, 50\) Hz"),
    (dict(band=1.0, margin=1.0), r"margin must be below 1 at omega = 0"),
    (dict(band=1.0, margin=-1.0), r"margin must be > 0"),
    (dict(band=1.0, band_error=0.0), r"band_error must be in \(0, 1\)"),
    (dict(band=1.0, max_learning_gain=1e-3, max_m=5), r"no Hann Q with m <= max_m = 5"),
])
def test_refusals_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        design_q(STAGE, **kwargs)
