"""The predictive scheme as one design (repswitch.predictive.design): the loop the simulator runs is
the loop the LMI tests analyse, bit for bit, and bad designs are refused by name."""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.io.paths import data_dir
from repswitch.io.recordings import load_breathing
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.plants import endoscope_axis
from repswitch.predictive.predictors import RLSPredictor, make_predictor
from repswitch.predictive.controller import PredictiveController, simulate_predictive
from repswitch.predictive.design import PredictiveDesign
from repswitch.predictive.closedloop import frozen_modes, predictive_loop
from repswitch.robustness.polytope import affine_modes, loop_polytope
from repswitch.switching import SwitchingLaw

MODEL = endoscope_axis()


def _trained(design, n=800):
    _, d = load_breathing(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
    return simulate_predictive(design.controller(), np.zeros(n), d[:n],
                               noise=np.random.default_rng(0).normal(0, 0.5, n), pixel_size=1.0)


def _frozen_loops(model, predictor, C, gain_at="input"):
    """The affine fit of the loops with ``predictor`` frozen, built from its parts (not from a design)."""
    f1, f2 = frozen_modes(predictor)
    return affine_modes(lambda delta: tuple(np.asarray(predictive_loop(model, f, C, delta, gain_at).A)
                                            for f in (f1, f2)))


def _equal_modes(a, b):
    return (all(np.array_equal(x, y) for x, y in zip(a.A0, b.A0))
            and all(np.array_equal(x, y) for x, y in zip(a.Ad, b.Ad)))


def test_the_simulated_controller_is_the_one_built_from_the_same_parts():
    design = PredictiveDesign(MODEL, make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0)), switching=EventSwitch())
    via_design = _trained(design)
    twin = make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0))
    _, d = load_breathing(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
    direct = simulate_predictive(PredictiveController(MODEL, twin, switching=EventSwitch()), np.zeros(800), d[:800],
                                 noise=np.random.default_rng(0).normal(0, 0.5, 800), pixel_size=1.0)
    assert np.array_equal(via_design.y, direct.y) and np.array_equal(via_design.u, direct.u)
    assert np.array_equal(via_design.switch, direct.switch)


@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.slow
def test_the_analysed_loop_is_the_trained_predictor_frozen(gain_at):
    design = PredictiveDesign(MODEL, make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0)), switching=EventSwitch())
    before = design.polytope(gain_at)
    _trained(design)                                     # the run adapts the design's predictor
    after = design.polytope(gain_at)
    assert _equal_modes(after, _frozen_loops(MODEL, design.predictor, 4.0, gain_at))
    assert _equal_modes(after, loop_polytope(design, gain_at=gain_at))
    assert not _equal_modes(before, after)               # what was learnt is what is analysed


def test_bad_designs_are_refused_naming_the_parameter():
    pred = RLSPredictor(4)
    with pytest.raises(ValueError, match="model must be"):
        PredictiveDesign("axis", pred)
    with pytest.raises(ValueError, match="predictor must be"):
        PredictiveDesign(MODEL, object())
    with pytest.raises(ValueError, match="horizon must be the model delay d = 4"):
        PredictiveDesign(MODEL, RLSPredictor(3))
    with pytest.raises(ValueError, match="C must be"):
        PredictiveDesign(MODEL, pred, C="four")
    with pytest.raises(ValueError, match="switching must be an EventSwitch"):
        PredictiveDesign(MODEL, pred, switching=SwitchingLaw(1.0))
    with pytest.raises(ValueError, match="gain_at must be 'input' or 'output'"):
        loop_polytope(PredictiveDesign(MODEL, pred), "middle")


@pytest.mark.slow
def test_a_stable_plant_and_a_double_integrator_are_designs_the_lmi_tests_analyse():
    import control

    from repswitch.plants import DiscretePlant

    cases = [(DiscretePlant([0.02, 0.015], [1.0, -1.6, 0.64], 2, 0.01), 2.0, "memory"),
             (DiscretePlant([0.006, 0.004], [1.0, -2.0, 1.0], 2, 0.01), control.tf([20.0, -18.0], [1.0, -0.2], 0.01),
              "rls+memory")]
    for model, C, name in cases:
        design = PredictiveDesign(model, make_predictor(name, 2, N=12, loop=(model, C), **({"Ts": 0.01} if "rls" in name
                                                                                           else {})), C, C)
        A1, A2 = design.mode_matrices(0.1)
        f1, f2 = frozen_modes(design.predictor)
        assert np.array_equal(A1, np.asarray(predictive_loop(model, f1, design.C, 0.1).A))
        assert np.array_equal(A2, np.asarray(predictive_loop(model, f2, design.C, 0.1).A))
        assert _equal_modes(loop_polytope(design), _frozen_loops(model, design.predictor, design.C))
        assert max(np.max(np.abs(np.linalg.eigvals(A))) for A in (A1, A2)) < 1.0
