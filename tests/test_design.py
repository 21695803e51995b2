"""One design object for simulation and analysis (:mod:`repswitch.design`).

* the design path and the former loose arguments give the same numbers, bit for bit
  (``np.array_equal``): closed-loop matrices, polytopes, certificates, simulations, replays,
  test-bed runs;
* the default threshold is, in each of the four places that used to build it (the simulator, the
  replay, ``repswitch simulate``, the test bed), the formula of :mod:`repswitch.switching`
  computed here independently;
* bad designs are one-line ``ValueError``\\ s naming the parameter;
* a non-default model reaches the Fig. 8 map.
"""
import json
from dataclasses import replace

import control
import numpy as np
import pytest

from repswitch import closedloop
from repswitch.cli import main
from repswitch.design import ControllerDesign, as_design
from repswitch.filters import paper_q, unit_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.replay import replay
from repswitch.robustness.polytope import loop_polytope
from repswitch.robustness.maps.region import gain_map, make_test, search_limits
from repswitch.scenarios import get_scenario
from repswitch.schemes import CSV_COLUMNS, SchemeController, simulate, simulate_signals
from repswitch.switching import FixedMode, SwitchingLaw, default_sigma
from repswitch.testbed import Experiment, Push, TestBed, run_experiment

#: Another minimum-phase model with integral effect: one zero, one sample less of delay.
OTHER_MODEL = DiscretePlant(b=[0.03, 0.01], a=[1.0, -1.0], d=3, Ts=0.04)


def formula_sigma(N, d, q, noise_std=1.0, kappa=4.0):
    """``kappa noise_std ||W (1 - Q_c z^-(N-m))||_2``: the detector (11) on white noise, by direct convolution."""
    h = N // 2
    window = np.zeros(N - d + h + 1)
    window[N - d - h:] = 1.0
    memory = np.zeros(N + q.m + 1)
    memory[0] = 1.0
    memory[N - q.m:] -= q.taps
    return kappa * noise_std * np.linalg.norm(np.convolve(window, memory))


def same_result(a, b):
    return all(np.array_equal(getattr(a, c), getattr(b, c)) for c in CSV_COLUMNS) and a.settings == b.settings


# ------------------------------------------------------------------ the design path is the loose path
@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.parametrize("model", [None, OTHER_MODEL], ids=["axis", "other"])
def test_mode_matrices_of_a_design_are_the_loose_ones(gain_at, model):
    design = ControllerDesign(endoscope_axis() if model is None else model, 15, C=3.0)
    closedloop._CACHE.clear()
    loose = closedloop.mode_matrices(15, 3.0, 0.3, model=model, gain_at=gain_at)
    closedloop._CACHE.clear()                       # a new build, not the loop kept by the first call
    ours = design.mode_matrices(0.3, gain_at)
    assert all(np.array_equal(a, b) for a, b in zip(loose, ours))
    assert all(np.array_equal(a, b) for a, b in zip(closedloop.mode_matrices(design, delta=0.3, gain_at=gain_at),
                                                    ours))


def test_mode_matrices_with_an_lti_feedback_controller():
    C = control.tf([4.0, -2.0], [1.0, -0.5], 0.04)           # not kept: built twice
    design = ControllerDesign.paper(15, C=C)
    loose = closedloop.mode_matrices(15, C, -0.2)
    assert all(np.array_equal(a, b) for a, b in zip(loose, design.mode_matrices(-0.2)))


def test_polytope_and_certificate_of_a_design_are_the_loose_ones():
    design = ControllerDesign.paper(7)
    closedloop._CACHE.clear()
    loose = loop_polytope(7, 4.0, gain_at="output")
    closedloop._CACHE.clear()
    ours = design.polytope("output")
    assert all(np.array_equal(a, b) for a, b in zip(loose.A0 + loose.Ad, ours.A0 + ours.Ad))
    a, b = make_test(loose)(-0.2, 0.2), make_test(ours)(-0.2, 0.2)
    assert a.verdict == b.verdict == "certified"
    assert a.checked_margin == b.checked_margin and a.signed_margin == b.signed_margin
    assert len(a.P) == len(b.P) and all(np.array_equal(p, r) for p, r in zip(a.P, b.P))


@pytest.mark.parametrize("method", ["block", "sample"])
@pytest.mark.parametrize("scheme", ["prc", "feedforward", "feedback", "switching"])
def test_simulation_of_a_design_is_the_loose_one(scheme, method):
    sc = get_scenario("fig5", duration=70.0)
    prc = RepetitiveController(endoscope_axis(), 125, paper_q())
    loose = simulate(scheme, sc, prc, delta=0.2, C=3.0, Cref=5.0, method=method)
    ours = simulate(scheme, sc, ControllerDesign.paper(125, C=3.0, Cref=5.0), delta=0.2, method=method)
    assert same_result(loose, ours)


@pytest.mark.parametrize("switching", [SwitchingLaw(30.0, "level"), FixedMode(2)], ids=["level", "closed"])
def test_simulated_switch_rules_and_batches_are_the_loose_ones(switching):
    sc = get_scenario("fig5", duration=70.0)
    deltas = np.array([-0.3, 0.0, 0.3])
    prc = RepetitiveController(endoscope_axis(), 125, unit_q())
    loose = simulate("switching", sc, prc, delta=deltas, switching=switching)
    ours = simulate("switching", sc, ControllerDesign.paper(125, q=unit_q(), switching=switching), delta=deltas)
    assert same_result(loose, ours)


def _motion(n=1500, Ts=0.04):
    t = np.arange(n) * Ts
    return 30.0 * np.sin(2 * np.pi * t / 5.0) ** 4 + 40.0 * (t >= 35.0)


def test_replay_of_a_design_is_the_loose_replay_and_the_former_code():
    d = _motion()
    loose = replay(d, 0.04, "switching", 5.0, delta=0.1, noise_std=0.577)
    ours = replay(d, 0.04, "switching", ControllerDesign.for_recording(5.0, 0.04, noise_std=0.577), delta=0.1)
    assert same_result(loose, ours)
    prc = RepetitiveController(endoscope_axis(0.04), 125)      # what replay computed before the design
    former = simulate_signals("switching", prc, np.zeros_like(d), d, Ts=0.04, k_on=125, delta=0.1,
                              switching=SwitchingLaw(default_sigma(prc, 0.577)))
    former.settings["delta"] = 0.1
    assert same_result(loose, former)


def _short(scheme="switching", **kw):
    return Experiment("short", scheme, duration=kw.pop("duration", 12.0), t_on=5.0,
                      reference_steps=((7.0, (20.0, -30.0)),), pushes=(Push(9.0, (5.0, 40.0)),), **kw)


def test_test_bed_run_with_a_design_is_the_run_of_the_experiment():
    bed = TestBed(seed=3)
    exp = _short(C=3.0, kappa=5.0)
    loose = run_experiment(bed, exp)
    design = ControllerDesign.paper(125, C=3.0, noise_std=bed.camera.equivalent_noise_std, kappa=5.0)
    ours = run_experiment(bed, replace(exp, N=15, C=9.0), design)   # the design, not the experiment's fields
    assert loose.columns.keys() == ours.columns.keys()
    assert all(np.array_equal(loose.columns[c], ours.columns[c]) for c in loose.columns)
    assert loose.metadata == ours.metadata


# ------------------------------------------------------------------ the default threshold
def test_default_sigma_of_the_design_is_the_formula():
    for N, q, noise, kappa in [(15, paper_q(), 1.0, 4.0), (125, paper_q(), 0.577, 4.0), (124, unit_q(), 2.0, 3.0)]:
        design = ControllerDesign.paper(N, q=q, noise_std=noise, kappa=kappa)
        assert design.sigma == pytest.approx(formula_sigma(N, 4, q, noise, kappa), rel=1e-12)
        assert design.law == SwitchingLaw(design.sigma, "period")
    law = SwitchingLaw(12.0, "level")
    assert ControllerDesign.paper(15, switching=law).law is law


def test_default_sigma_in_the_simulator_is_the_formula(prc125):
    expected = formula_sigma(125, 4, paper_q())
    assert SchemeController("switching", prc125).switching.sigma == pytest.approx(expected, rel=1e-12)
    res = simulate("switching", get_scenario("fig5", duration=20.0), prc125)
    assert res.settings["sigma"] == pytest.approx(expected, rel=1e-12) and res.settings["hold"] == "period"


def test_default_sigma_in_the_replay_is_the_formula():
    res = replay(_motion(400), 0.04, "switching", 5.0, noise_std=0.577)
    assert res.settings["sigma"] == pytest.approx(formula_sigma(125, 4, paper_q(), 0.577), rel=1e-12)


def test_default_sigma_of_repswitch_simulate_is_the_formula(tmp_path, capsys):
    assert main(["simulate", "--N", "100", "--q", "unit", "--out", str(tmp_path / "s.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sigma"] == pytest.approx(formula_sigma(100, 4, unit_q()), rel=1e-12)


def test_default_sigma_of_the_test_bed_is_the_formula():
    bed = TestBed()
    meta = run_experiment(bed, _short(duration=6.0, kappa=3.5)).metadata["controller"]
    noise = bed.camera.equivalent_noise_std
    assert meta["sigma"] == pytest.approx(formula_sigma(125, 4, paper_q(), noise, 3.5), rel=1e-12)
    assert meta["kappa"] == 3.5 and meta["noise_std_for_sigma_px"] == noise


# ------------------------------------------------------------------ bad designs
AXIS = endoscope_axis()
DESIGN = ControllerDesign.paper(15)
BAD = [
    (lambda: ControllerDesign(AXIS, 6), ["N must be >= m + d"]),
    (lambda: ControllerDesign(AXIS, 15.5), ["N must be an integer"]),
    (lambda: ControllerDesign("P", 15), ["model must be a DiscretePlant"]),
    (lambda: ControllerDesign(AXIS, 15, q=[1.0]), ["q must be a ZeroPhaseFIR"]),
    (lambda: ControllerDesign(AXIS, 15, C=float("inf")), ["C must be finite"]),
    (lambda: ControllerDesign(AXIS, 15, C="four"), ["C must be a real gain or a python-control LTI system"]),
    (lambda: ControllerDesign(AXIS, 15, Cref=True), ["Cref must be a real gain"]),
    (lambda: ControllerDesign(AXIS, 15, C=control.tf([1.0], [1.0, -0.5], 0.1)), ["C must be discrete", "Ts = 0.04"]),
    (lambda: ControllerDesign(AXIS, 15, C=control.ss(np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((1, 1)),
                                                     np.zeros((1, 2)), 0.04)), ["C must be SISO"]),
    (lambda: ControllerDesign(AXIS, 15, switching="always"), ["switching must be a SwitchingLaw or FixedMode"]),
    (lambda: ControllerDesign(AXIS, 15, hold="always"), ["hold must be 'period' or 'level'"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=-1.0), ["noise_std must be >= 0"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=float("nan")), ["noise_std must be finite"]),
    (lambda: ControllerDesign(AXIS, 15, kappa=0.0), ["kappa must be > 0"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=0.0).sigma, ["noise_std must be > 0"]),
    (lambda: ControllerDesign.for_recording(0.0, 0.04), ["period must be > 0"]),
    (lambda: ControllerDesign.for_recording(5.0, -0.04), ["Ts must be > 0"]),
    (lambda: as_design(DESIGN, C=5.0, q=paper_q()), ["C, q must not be given with a ControllerDesign"]),
    (lambda: closedloop.mode_matrices(DESIGN, 0.3), ["C must not be given with a ControllerDesign"]),
    (lambda: loop_polytope(DESIGN, model=AXIS), ["model must not be given"]),
    (lambda: simulate("feedback", get_scenario("fig5"), DESIGN, Cref=2.0), ["Cref must not be given"]),
    (lambda: SchemeController("feedback", 125), ["prc must be a ControllerDesign or a RepetitiveController"]),
    (lambda: replay(_motion(400), 0.04, "switching", DESIGN, noise_std=0.5), ["noise_std must not be given"]),
    (lambda: replay(_motion(400), 0.02, "switching", DESIGN), ["mismatched sampling periods"]),
    (lambda: run_experiment(TestBed(Ts=0.05), _short(), DESIGN), ["mismatched sampling periods"]),
    (lambda: gain_map(DESIGN, [4.0], q=paper_q()), ["q must not be given"]),
]


@pytest.mark.parametrize("call, words", BAD, ids=[w[0] for _, w in BAD])
def test_bad_design_is_a_one_line_value_error_naming_the_parameter(call, words):
    with pytest.raises(ValueError) as exc:
        call()
    message = str(exc.value)
    assert "\n" not in message.strip(), message
    for word in words:
        assert word in message, (word, message)


# ------------------------------------------------------------------ the model reaches the Fig. 8 map
def test_gain_map_keeps_the_model_of_the_design():
    modes = loop_polytope(7, 4.0, model=OTHER_MODEL)
    limits = search_limits(modes)
    assert limits != search_limits(loop_polytope(7, 4.0))      # the model changes the loop
    for rows in (gain_map(ControllerDesign(OTHER_MODEL, 7, C=1.0), [4.0]), gain_map(7, [4.0], model=OTHER_MODEL)):
        (row,) = rows
        assert row["C"] == 4.0 and (row["spectral_min"], row["spectral_max"]) == limits
        assert row["certified_nominal"] and row["delta_min"] < 0 < row["delta_max"] < limits[1]
