"""The spectral intervals of the modes (:mod:`repswitch.robustness.bounds.spectral`): a scalar family's
interval in closed form, the endoscope loop's intervals exact and the same for either realisation of
the gain error, and the strided scan giving the interval of the scan of every point, bit for bit.

:func:`mode_intervals` looks at every ``stride``-th grid point first; ``stride=1`` is the scan
of every point.  Both must hand Brent's method the same bracket, hence return the same
interval (notebooks 06, 08 and 09 take their search limits from it, and the bisection path of
the certified interval depends on those limits to the last bit).  Equality is exact (``==`` on
the floats).
"""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.closedloop import mode_matrices, spectral_radius
from repswitch.design import ControllerDesign
from repswitch.plants import endoscope_axis
from repswitch.predictive.design import PredictiveDesign
from repswitch.predictive.controller import PredictiveController, simulate_predictive
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.predictive.predictors import make_predictor
from repswitch.robustness.bounds.spectral import first_crossing, mode_interval, mode_intervals
from repswitch.robustness.polytope import AffineModes, loop_polytope


@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.parametrize("C", [1.0, 4.0, 10.0])
def test_strided_scan_is_the_scan_of_every_point_on_the_paper_loop(C, gain_at):
    modes = loop_polytope(ControllerDesign.paper(15, C), gain_at=gain_at)
    for kwargs in ({}, {"reach": 1.5}):
        assert mode_intervals(modes, **kwargs) == mode_intervals(modes, stride=1, **kwargs)


def test_strided_scan_is_the_scan_of_every_point_on_a_frozen_predictive_loop():
    """An adapted RLS + memory predictor frozen in its loop; its regressors' lags end at 1.28 s (67 states:
    the default lags, up to 5 s, make 138, and the reference scan of every point costs ~10 s there)."""
    model = endoscope_axis()
    pred = make_predictor("rls+memory", model.d, N=40, loop=(model, 4.0), lags=(0.04, 0.08, 0.16, 0.32, 0.64, 1.28))
    t = np.arange(1500) * model.Ts
    d = 50.0 * np.sin(2 * np.pi * t / (40 * model.Ts)) + 5.0 * np.sin(2 * np.pi * 0.37 * t)
    simulate_predictive(PredictiveController(model, pred, switching=EventSwitch()), np.zeros_like(d), d,
                        noise=np.random.default_rng(0).normal(0, 0.5, d.size), pixel_size=1.0)
    modes = PredictiveDesign(model, pred, 4.0).polytope()
    assert modes.n == 67
    assert mode_intervals(modes, reach=1.5) == mode_intervals(modes, reach=1.5, stride=1)


@pytest.mark.parametrize("root", [0.001, 0.005, 0.0375, 0.04, 0.0412, 0.3, 0.99, 1.0, 1.4999, 2.0])
@pytest.mark.parametrize("stride", [2, 3, 8, 1000])
def test_strided_bracket_is_the_first_unstable_grid_point(root, stride):
    """Wherever the first unstable grid point lies (first point, a looked-at point, between two,
    the last point, none), the strided scan returns the root of the scan of every point."""
    f = lambda x: abs(x) - root  # noqa: E731
    for direction in (-1.0, 1.0):
        assert first_crossing(f, direction, 0.005, 1.5, 1e-9, stride) == first_crossing(f, direction, 0.005, 1.5, 1e-9, 1)


def test_each_point_is_computed_once():
    calls = []

    def f(x):
        calls.append(x)
        return abs(x) - 0.3

    first_crossing(f, 1.0, 0.005, 1.5, 1e-9, 8)
    assert len(calls) == len(set(calls))


def test_spectral_interval_of_a_scalar_family():
    modes = AffineModes((np.array([[0.5]]),), (np.array([[1.0]]),))  # eigenvalue 0.5 + delta
    lo, hi = mode_interval(modes, 0)
    assert lo == pytest.approx(-1.5, abs=1e-8) and hi == pytest.approx(0.5, abs=1e-8)


def test_spectral_intervals_are_realisation_invariant_and_exact(input15):
    out = loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")
    for (a, b), (c, d) in zip(mode_intervals(input15), mode_intervals(out)):
        assert a == pytest.approx(c, abs=1e-7) and b == pytest.approx(d, abs=1e-7)
    for m, (lo, hi) in enumerate(mode_intervals(input15)):
        assert spectral_radius(mode_matrices(ControllerDesign.paper(15, 4.0), hi - 1e-4)[m]) < 1 < spectral_radius(
            mode_matrices(ControllerDesign.paper(15, 4.0), hi + 1e-4)[m])
