"""Bad input to the library: one table of calls a new user might make through the Python API.

Every row must raise a ``ValueError`` of one line naming the parameter and its allowed range,
never an error from inside numpy or scipy, never a silent answer.  After the table: the limits
themselves accepted (the certificate margin's floor, a stable plant, a marginal integrator) and
a ``Q`` of peak gain above one warned about, not refused.
"""
from __future__ import annotations

import warnings
from collections import Counter
from functools import partial

import numpy as np
import pytest

from repswitch.cli.budget import check_budget
from repswitch.design import ControllerDesign
from repswitch.filters import ZeroPhaseFIR, paper_q, unit_q
from repswitch.signals import MAX_FACTOR, resample_linear, resample_polyphase
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.predictive.design import PredictiveDesign
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.predictive.predictors import make_predictor
from repswitch.predictive.predictors import HarmonicKalman
from repswitch.predictive.predictors.base import MAX_INCREMENT
from repswitch.replay import estimate_period, lag_correlation, replay, replay_predictive
from repswitch.robustness.dwell.graphs import DwellGraph, Edge, check_graph, gc_graph
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.certificate import DEFAULT_MARGIN, MIN_MARGIN, check_margin
from repswitch.robustness.maps.region import make_test
from repswitch.robustness.polytope import AffineModes, loop_polytope
from repswitch.scenarios import get_scenario
from repswitch.schemes import simulate_signals
from repswitch.signals import MAX_OUTLIER, robust_peak_to_peak
from repswitch.switching import SwitchingLaw

AXIS = endoscope_axis()
DESIGN = ControllerDesign(AXIS, 15, q=paper_q())
TS = 0.04
PD = PredictiveDesign.for_recording
T30 = np.arange(0.0, 30.0, TS)
T30_GAP = np.r_[T30[:300], T30[300:] + 20.0]
NOISE_NAN = np.r_[np.zeros(250), np.nan, np.zeros(249)]
# a graph of a self-loop per mode, no edge between them (misses every signal that switches)
LOOPS_ONLY = DwellGraph("gc", 1, ("open", "closed"), (Edge(0, ((0, 1),), 0), Edge(1, ((1, 1),), 1)), {})
GROWING = AffineModes((0.81 * np.array([[1.0, 1.0], [0.0, 1.0]]), 0.81 * np.array([[1.0, 0.0], [1.0, 1.0]])),
                      (np.zeros((2, 2)), np.zeros((2, 2))))
D3000 = np.sin(2 * np.pi * np.arange(3000) * TS / 5.0)
MARGINS = [1e-300, 1e-20, 1e-10, 0.999e-9, 0.0, -1e-6, 1.0, 2.0, float("nan"), True, "1e-6"]
MODES = AffineModes.certain(0.5 * np.eye(2), 0.5 * np.eye(2))
S30 = 20.0 * np.sin(2 * np.pi * T30 / 5.0)
RAGGED = [[1.0, 2.0], [3.0]]
BOOL30 = np.ones(T30.size, dtype=bool)
R5 = ControllerDesign.for_recording(5.0, TS)

# (class, call, words the one-line message must contain)
API = [
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[0.0, 1.0], d=4, Ts=0.04), ["a"]),
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[1.0, -1.0], d=-1, Ts=0.04), ["d"]),
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[1.0, -1.0], d=4, Ts=0.0), ["Ts"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([0.2, 0.8]), ["odd length"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([0.1, 0.8, 0.2]), ["symmetric"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([np.nan]), ["finite"]),
    ("python: controller", lambda: RepetitiveController(AXIS, 6, paper_q()), ["N must be >= m + d"]),
    ("python: controller", lambda: RepetitiveController(AXIS, 15.5, paper_q()), ["N must be an integer"]),
    ("python: controller", lambda: RepetitiveController("P", 15), ["model must be a DiscretePlant"]),
    ("python: controller", lambda: RepetitiveController(AXIS.with_gain_error(0.2), 15), ["nominal"]),
    ("python: controller", lambda: SwitchingLaw(0.0), ["sigma", "> 0"]),
    ("python: controller", lambda: SwitchingLaw(1.0, "always"), ["hold"]),
    ("python: controller", lambda: EventSwitch(noise_std=-1.0), ["noise_std", ">= 0"]),
    ("python: controller", lambda: make_predictor("oracle", 4), ["oracle"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN, np.zeros(100), np.zeros(99)), ["same length"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN, np.zeros(100), np.full(100, np.nan)), ["finite"]),
    ("python: simulation", lambda: simulate_signals("lqr", DESIGN, np.zeros(100), np.zeros(100)), ["scheme"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN, np.zeros(100), np.zeros(100), delta=[]), ["delta"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN, np.zeros(10), np.zeros(10)), ["N = 15", "samples"]),
    ("python: simulation", lambda: replay(np.zeros(100), 0.04, "switching",
                                          ControllerDesign.for_recording(5.0, 0.04)), ["two periods"]),
    ("python: motion", lambda: estimate_period(np.ones(30), 0.04), ["too short"]),
    ("python: motion", lambda: estimate_period(np.zeros(3000), 0.04), ["x is constant"]),
    ("python: motion", lambda: resample_linear([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], 0.04), ["increase"]),
    ("python: motion", lambda: resample_linear([0.0, 1.0], [0.0], 0.04), ["same length"]),
    ("python: robustness", lambda: loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="middle"), ["gain_at"]),
    ("python: robustness", lambda: loop_polytope(ControllerDesign.paper(0, 4.0)), ["N must be >= 1"]),
    ("python: robustness", lambda: check_budget(2000, "kyp"), ["--N 2000", "GB", "--N <="]),
    ("python: robustness", lambda: check_budget(15, "mosek"), ["backend must be one of"]),
    ("python: simulation", lambda: simulate_signals("feedback", ControllerDesign(AXIS, 200, q=paper_q()),
                                                    np.zeros(200), np.ones(200), k_on=0),
     ["N = 200 must be smaller than the run's 200 samples"]),
    ("python: plant and filter", lambda: RepetitiveController(DiscretePlant(b=[0.04], a=[1.0, -(1 + 1e-5)], d=4, Ts=TS), 15),
     ["pole(s) 1.00001 on or outside the unit circle"]),
    ("python: motion", lambda: estimate_period(np.ones(40), TS), ["too short", "at least two periods"]),
    ("python: motion", lambda: estimate_period(np.r_[np.ones(100), np.nan], TS), ["x must be a finite 1-D array"]),
    ("python: motion", lambda: resample_linear(T30_GAP, np.sin(T30_GAP), TS), ["gap of 20.04 s after t = 11.96 s"]),
    ("python: motion", lambda: resample_linear(T30 * 1e3, np.sin(T30), TS),
     [f"1000 loop periods (Ts = 0.04 s; at most {MAX_FACTOR:g})", "ms"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.zeros(500), noise=NOISE_NAN),
     ["noise", "non-finite", "index 250"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.zeros(500), noise=np.zeros(5)),
     ["noise", "length of d (500)"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.zeros(500, complex)),
     ["d", "complex"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.zeros(500), k_on=-1),
     ["k_on", ">= 0"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.full(500, 1e308)),
     ["d must stay within +-1e+100 px"]),
    ("python: library signals", lambda: simulate_signals("prc", DESIGN, np.zeros(500), np.zeros(500),
                                                         noise=np.full(500, -1e200)), ["noise must stay within"]),
    ("python: library signals", lambda: resample_polyphase(T30, np.where(np.sin(T30) > 0, 1.7e308, -1.7e308), 0.03),
     ["x: the resampled signal overflows"]),
    ("python: library signals", lambda: resample_linear(T30, T30 * 1j, TS), ["x", "complex"]),
    ("python: library signals", lambda: resample_polyphase(T30, T30 + 0j, TS), ["x", "complex"]),
    ("python: library signals", lambda: resample_polyphase(T30 + 0j, T30, TS), ["t", "complex"]),
    ("python: library signals", lambda: resample_linear(T30, np.zeros((T30.size, 2)), TS), ["x", "1-D"]),
    ("python: library signals", lambda: replay(D3000 + 0j, TS, "switching", ControllerDesign.for_recording(5.0, TS)),
     ["d", "complex"]),
    ("python: library signals", lambda: replay(D3000, TS, "switching", ControllerDesign.for_recording(5.0, TS),
                                               reference=np.full(3000, np.inf)), ["reference", "non-finite"]),
    ("python: library signals", lambda: replay(D3000, TS, "switching", ControllerDesign.for_recording(5.0, TS),
                                               t_on=1e3), ["t_on must be in [0, 119.96] s"]),
    ("python: library signals", lambda: replay_predictive(np.zeros(0), TS, PD(5.0, TS)), ["d", "at least"]),
    ("python: library signals", lambda: replay_predictive(D3000, TS, ControllerDesign.for_recording(5.0, TS)),
     ["design must be a PredictiveDesign", "ControllerDesign"]),
    ("python: library signals", lambda: replay_predictive(np.zeros(10), TS, PD(5.0, TS)),
     ["d must cover", "two periods"]),
    ("python: library signals", lambda: replay_predictive(np.zeros(10), TS, PD(None, TS, "rls")), ["t_on"]),
    ("python: library signals", lambda: replay_predictive(D3000 + 0j, TS, PD(5.0, TS)), ["d", "complex"]),
    ("python: library signals", lambda: PD(1e-9, TS, "rls"),
     ["period must be >= Ts / 2", "N = round(period / Ts) >= 1"]),
    ("python: library signals", lambda: replay_predictive(np.r_[D3000, np.nan], TS, PD(5.0, TS)), ["d", "non-finite"]),
    ("python: dwell graph", lambda: FrozenDwellTest(GROWING, 1, graphs=[LOOPS_ONLY]),
     ["does not cover", "(open 1, closed 1)"]),
    ("python: dwell graph", lambda: check_graph(DwellGraph("gc", 3, ("open", "closed"),
                                                           gc_graph(3).edges[:3] + (Edge(1, ((1, 4),), 0),), {})),
     ["does not cover", "closed 3, open 1"]),
    ("python: dwell graph", lambda: check_graph(DwellGraph("x", 2, ("a",), (Edge(0, ((2, 1),), 0),), {})), ["mode"]),
    ("python: dwell graph", lambda: check_graph(DwellGraph("x", 2, ("a",), (Edge(0, ((0, 0),), 0),), {})),
     ["run length", ">= 1"]),
    ("python: dwell graph", lambda: check_graph(DwellGraph("x", 2, ("a",), (Edge(0, ((0, 1),), 1),), {})),
     ["target", "[0, 0]"]),
    # signals: real numbers, named before any conversion (booleans are not samples, nor ragged rows)
    *[("python: signal dtype and shape", call, words) for call, words in [
        (lambda: resample_linear(T30, BOOL30, TS), ["x", "booleans"]),
        (lambda: resample_polyphase(T30, BOOL30, TS), ["x", "booleans"]),
        (lambda: replay(BOOL30, TS, "switching", R5), ["d", "booleans"]),
        (lambda: replay_predictive(BOOL30, TS, PD(5.0, TS)), ["d", "booleans"]),
        (lambda: estimate_period(BOOL30, TS), ["x", "booleans"]),
        (lambda: resample_linear(T30[:2], RAGGED, TS), ["x", "ragged"]),
        (lambda: resample_polyphase(T30[:2], RAGGED, TS), ["x", "ragged"]),
        (lambda: estimate_period(RAGGED, TS), ["x", "ragged"]),
        (lambda: replay(RAGGED, TS, "switching", R5), ["d", "ragged"]),
        (lambda: replay_predictive(RAGGED, TS, PD(5.0, TS)), ["d", "ragged"]),
        (lambda: simulate_signals("prc", DESIGN, np.zeros(100), np.zeros(100), noise=RAGGED), ["noise", "ragged"]),
        (lambda: simulate_signals("prc", DESIGN, [None] * 100, np.zeros(100)), ["r", "object"]),
        (lambda: resample_linear(np.array([]), np.array([]), TS), ["x", "at least 1"]),
        (lambda: resample_polyphase(np.array([]), np.array([]), TS), ["x", "at least 1"]),
        (lambda: resample_polyphase(T30, np.r_[S30[:-1], 1e308], TS),
         ["x[749] = 1e+308", "robust peaks to peak", f"more than {MAX_OUTLIER:g}", "outlier"]),
        (lambda: resample_polyphase(T30, np.r_[S30[:-1], 1e12], TS), ["x[749]", "outlier"]),
        (lambda: robust_peak_to_peak(np.r_[np.full(10, 1.7e308), np.full(10, -1.7e308)]),
         ["x: its robust peak to peak", "exceeds the largest float"]),
    ]],
    # lags, the period estimate
    *[("python: period estimate", call, words) for call, words in [
        (lambda: lag_correlation(np.r_[S30[:-1], np.nan], [1, 2]), ["x", "non-finite"]),
        (lambda: lag_correlation(S30, [-1]), ["lags must be >= 0, got -1"]),
        (lambda: lag_correlation(S30, [10 ** 6]), ["lags must be in [0, 748] samples", "10000"]),
        (lambda: lag_correlation(S30, [1.5]), ["lags must be an integer, got 1.5"]),
        (lambda: lag_correlation(S30, 3), ["lags must be a sequence of integers"]),
        (lambda: lag_correlation(S30, [True]), ["lags must be an integer"]),
        (lambda: estimate_period(np.ones(1500), TS), ["x is constant (1)", "give the period"]),
        (lambda: estimate_period(S30[:10], TS), ["x: the record (10 samples, 0.4 s) is too short",
                                                 "min_period = 1 s"]),
    ]],
    # keyword arguments: the gain error, the scenario's fields, the predictors' increments
    *[("python: keyword arguments", call, words) for call, words in [
        (lambda: simulate_signals("switching", DESIGN, np.zeros(100), np.zeros(100), delta=1j),
         ["delta must be a finite real number, got 1j"]),
        (lambda: simulate_signals("switching", DESIGN, np.zeros(100), np.zeros(100), delta=[0.1, 1j]),
         ["delta", "complex"]),
        (lambda: simulate_signals("switching", DESIGN, np.zeros(100), np.zeros(100), delta="0.1"), ["delta", "'0.1'"]),
        (lambda: simulate_signals("switching", DESIGN, np.zeros(100), np.zeros(100), delta=[[0.1]]),
         ["delta", "1-D", "(1, 1)"]),
        (lambda: replay(D3000, TS, "switching", R5, delta=1j), ["delta must be a finite real number"]),
        (lambda: get_scenario("fig5", bogus=1), ["bogus: not a field of a Scenario", "the fields are name, Ts,"]),
        (lambda: get_scenario("fig5", noise_std="a"), ["noise_std must be a finite real number"]),
        (lambda: get_scenario("fig5", seed=1.5), ["seed must be an integer, got 1.5"]),
        (lambda: get_scenario("fig5", shape_n=0), ["shape_n must be >= 1"]),
        (lambda: get_scenario("fig5", reference_steps=((1.0, "a"),)), ["reference_steps", "(time, amplitude) pairs"]),
        (lambda: get_scenario("fig5", disturbance_steps=(3.0,)), ["disturbance_steps", "pairs"]),
        (lambda: HarmonicKalman(4).step(1e308), [f"v must be within +-{MAX_INCREMENT:g} px/sample", "1e+308"]),
        (lambda: make_predictor("rls", 4).step(-1e51), ["v must be within", "-1e+51"]),
        (lambda: make_predictor("memory", 4, N=125).step(np.float64(2e50)), ["v must be within"]),
    ]],
    *[("python: certificate margin", partial(make_test, MODES, "quadratic", backend, margin=margin),
       ["margin must be a number in [1e-09, 1)"])
      for margin in MARGINS for backend in ("kyp", "first-order", "cvxpy")],
]


@pytest.mark.parametrize("cls, call, words", API, ids=[f"{c}#{i}" for i, (c, _, _) in enumerate(API)])
def test_python_bad_input_is_a_value_error_naming_the_parameter(cls, call, words):
    with pytest.raises(ValueError) as exc:          # a numpy/scipy error instead is a failure
        call()
    message = str(exc.value)
    assert "\n" not in message.strip(), message
    for word in words:
        assert word in message, (word, message)


def test_the_table_covers_the_classes():
    classes = Counter(c for c, _, _ in API)
    assert len(API) >= 60 and len(classes) >= 6, (len(API), classes)


# ----------------------------------------------------------------------- limits accepted, warned

def test_the_default_margin_and_the_floor_are_accepted():
    assert MIN_MARGIN == 1e-9 and DEFAULT_MARGIN == 1e-6
    assert check_margin(DEFAULT_MARGIN) == 1e-6 and check_margin(MIN_MARGIN) == 1e-9
    assert check_margin(0.5) == 0.5


def test_a_q_of_peak_gain_above_one_warns_with_the_delta_it_still_covers():
    with pytest.warns(UserWarning, match=r"peak gain 5 > 1: .*\|delta\| < 0.2,"):
        RepetitiveController(endoscope_axis(), 15, ZeroPhaseFIR([5.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        RepetitiveController(endoscope_axis(), 15, paper_q())      # peak gain 1 (at DC): silent
        RepetitiveController(endoscope_axis(), 15, unit_q())


@pytest.mark.parametrize("a, order, stable", [([1.0, -1.0], 1, True), ([1.0, -2.0, 1.0], 2, True),
                                              ([1.0, -1.5, 0.5], 1, True), ([1.0, -(1 + 1e-5)], 0, False),
                                              ([1.0, -(1 - 1e-5)], 0, True), ([1.0, -0.9], 0, True)])
def test_integrators_are_exact_factors_not_poles_near_one(a, order, stable):
    plant = DiscretePlant(b=[0.04], a=a, d=4, Ts=0.04)
    assert plant.integrator_order() == order and plant.is_stable_or_integral() == stable
