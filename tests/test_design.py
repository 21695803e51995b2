"""One design object for simulation and analysis (:mod:`repswitch.design`).

* the analysis of a design is that of its loop built here from its parts, bit for bit
  (``np.array_equal``): closed-loop matrices, polytopes, certificates, the Fig. 8 map of a design
  with another model, ``N`` and ``Q``; the design keeps its loops (a bounded memo of its own);
* the simulator, the replay and the test bed run the design's fields;
* the default threshold is, in each of the four places that build it (the simulator, the
  replay, ``repswitch simulate``, the test bed), the formula of :mod:`repswitch.switching`
  computed here independently;
* bad designs are one-line ``ValueError``\\ s naming the parameter; a ``C`` or ``Cref`` that
  destabilises the model is refused with its closed-loop poles (computed here independently), the
  defaults are named, a scenario's period other than ``N`` warns, the map refuses a dynamic ``C``;
"""
import json
import warnings
from dataclasses import replace

import control
import numpy as np
import pytest

from repswitch import closedloop
from repswitch import design as design_module
from repswitch.cli import main
from repswitch.closedloop import switched_loop
from repswitch.design import DEFAULT_GAIN, MEMO_SIZE, ControllerDesign
from repswitch.filters import paper_q, unit_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.replay import replay
from repswitch.robustness.maps.dwell import DwellSettings, quadratic_sides, quadratic_tests
from repswitch.robustness.maps.region import MapSettings, gain_map, make_test, search_limits
from repswitch.robustness.maps.search import search_interval
from repswitch.robustness.polytope import affine_modes, loop_polytope
from repswitch.scenarios import Scenario, get_scenario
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


# ------------------------------------------------------------------ the analysis of a design
def direct_loop(model, N, q, C, delta, gain_at="input"):
    """``(A1, A2)`` interconnected here from the PRC (:func:`repswitch.closedloop.switched_loop`), no design."""
    prc = RepetitiveController(model, N, q)
    return tuple(np.asarray(switched_loop(prc, C, delta, m, gain_at).A) for m in (1, 2))


def direct_polytope(model, N, q, C, gain_at="input"):
    return affine_modes(lambda delta: direct_loop(model, N, q, C, delta, gain_at))


@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.parametrize("model", [endoscope_axis(), OTHER_MODEL], ids=["axis", "other"])
def test_mode_matrices_of_a_design_are_its_loop(gain_at, model):
    design = ControllerDesign(model, 15, C=3.0)
    direct = direct_loop(model, 15, paper_q(), 3.0, 0.3, gain_at)
    assert all(np.array_equal(a, b) for a, b in zip(direct, design.mode_matrices(0.3, gain_at)))
    assert all(np.array_equal(a, b) for a, b in zip(direct, closedloop.mode_matrices(design, 0.3, gain_at)))


def test_mode_matrices_with_an_lti_feedback_controller():
    C = control.tf([4.0, -2.0], [1.0, -0.5], 0.04)
    design = ControllerDesign.paper(15, C=C)
    direct = direct_loop(endoscope_axis(), 15, paper_q(), C, -0.2)
    assert direct[0].shape == (41, 41)
    for _ in range(2):                                     # built, then from the memo
        assert all(np.array_equal(a, b) for a, b in zip(direct, design.mode_matrices(-0.2)))


def test_polytope_and_certificate_of_a_design_are_those_of_its_loop():
    design = ControllerDesign.paper(7)
    direct = direct_polytope(endoscope_axis(), 7, paper_q(), 4.0, "output")
    ours = design.polytope("output")
    assert all(np.array_equal(a, b) for a, b in zip(direct.A0 + direct.Ad, ours.A0 + ours.Ad))
    a, b = make_test(direct)(-0.2, 0.2), make_test(ours)(-0.2, 0.2)
    assert a.verdict == b.verdict == "certified"
    assert a.checked_margin == b.checked_margin and a.signed_margin == b.signed_margin
    assert len(a.P) == len(b.P) and all(np.array_equal(p, r) for p, r in zip(a.P, b.P))


# ------------------------------------------------------------------ the memo of a design
@pytest.fixture
def builds(monkeypatch):
    """The loops built by :func:`repswitch.closedloop.mode_matrices` for the designs' memos, in order."""
    made = []

    def counted(design, delta, gain_at):
        made.append((id(design), delta, gain_at))
        return closedloop.mode_matrices(design, delta, gain_at)

    monkeypatch.setattr(design_module, "mode_matrices", counted)
    return made


def test_the_memo_returns_the_built_matrices_as_copies(builds):
    design = ControllerDesign.paper(7, 3.0)
    first = design.mode_matrices(0.3, "output")
    first[0][0, 0] += 1.0                                  # a caller's copy
    again = design.mode_matrices(0.3, "output")
    assert len(builds) == 1
    fresh = direct_loop(endoscope_axis(), 7, paper_q(), 3.0, 0.3, "output")
    assert all(np.array_equal(a, b) for a, b in zip(again, fresh))
    assert not np.array_equal(first[0], again[0])


def test_the_memo_is_per_design_and_keyed_by_delta_and_realisation(builds):
    design = ControllerDesign.paper(7, 3.0)
    design.mode_matrices(0.3, "input")
    design.mode_matrices(0.3, "output")
    design.mode_matrices(-0.3, "input")
    assert len(builds) == 3
    twin = ControllerDesign.paper(7, 3.0)                  # the same fields, its own memo
    twin.mode_matrices(0.3, "input")
    other = replace(design, C=5.0)                         # another gain: another loop, built
    A_other = other.mode_matrices(0.3, "input")
    assert len(builds) == 5
    assert not np.array_equal(A_other[0], design.mode_matrices(0.3, "input")[0])
    assert len(builds) == 5                                # design's loop is still kept
    assert all(np.array_equal(a, b) for a, b in zip(A_other, direct_loop(endoscope_axis(), 7, paper_q(), 5.0, 0.3)))


def test_the_memo_is_bounded_least_recently_used_first_out(builds):
    design = ControllerDesign.paper(7)
    deltas = [0.01 * k for k in range(MEMO_SIZE + 1)]
    for delta in deltas:
        design.mode_matrices(delta)
    assert len(builds) == MEMO_SIZE + 1
    design.mode_matrices(deltas[-1])                       # kept
    assert len(builds) == MEMO_SIZE + 1
    design.mode_matrices(deltas[0])                        # the oldest went out: built again
    assert len(builds) == MEMO_SIZE + 2


@pytest.mark.slow
def test_one_design_builds_each_polytope_once(builds):
    design = ControllerDesign.paper(7)
    tests = quadratic_tests(design)
    quadratic_sides(design, tol=0.05, tests=tests)
    design.polytope("input"), design.polytope("output")
    # three loops (delta = 0, 1, -0.5: affine_modes) per realisation, however often the polytope is asked for
    assert sorted(b[1:] for b in builds) == sorted((d, g) for g in ("input", "output") for d in (0.0, 1.0, -0.5))


# ------------------------------------------------------------------ the simulation of a design
@pytest.mark.parametrize("scheme", ["prc", "feedforward", "feedback", "switching"])
def test_simulation_runs_the_fields_of_the_design(scheme):
    sc = get_scenario("fig5", duration=70.0)
    design = ControllerDesign.paper(125, C=3.0, Cref=5.0)
    block = simulate(scheme, sc, design, delta=0.2)
    sample = simulate(scheme, sc, design, delta=0.2, method="sample")
    assert block.settings["C"] == 3.0 and block.settings["Cref"] == 5.0 and block.settings["N"] == 125
    assert block.settings["q_taps"] == paper_q().taps.tolist()
    for col in CSV_COLUMNS:
        assert np.max(np.abs(getattr(block, col) - getattr(sample, col))) < 1e-9, col
    if scheme in ("feedback", "switching"):                # C acts: another gain, another run
        other = simulate(scheme, sc, replace(design, C=4.0), delta=0.2)
        assert np.max(np.abs(other.y - block.y)) > 1e-3


@pytest.mark.parametrize("switching", [SwitchingLaw(30.0, "level"), FixedMode(2)], ids=["level", "closed"])
def test_simulated_switch_rules_and_batches_are_the_designs(switching):
    sc = get_scenario("fig5", duration=70.0)
    deltas = np.array([-0.3, 0.0, 0.3])
    design = ControllerDesign.paper(125, q=unit_q(), switching=switching)
    batch = simulate("switching", sc, design, delta=deltas)
    for k, delta in enumerate(deltas):
        single = simulate("switching", sc, design, delta=float(delta))
        assert np.array_equal(batch.y[k], single.y) and np.array_equal(batch.switch[k], single.switch)
    if isinstance(switching, FixedMode):
        assert np.all(batch.switch)
    else:
        assert batch.settings["sigma"] == 30.0 and batch.settings["hold"] == "level"


def _motion(n=1500, Ts=0.04):
    t = np.arange(n) * Ts
    return 30.0 * np.sin(2 * np.pi * t / 5.0) ** 4 + 40.0 * (t >= 35.0)


def test_replay_of_a_design_is_the_simulation_of_the_motion():
    d = _motion()
    ours = replay(d, 0.04, "switching", ControllerDesign.for_recording(5.0, 0.04, noise_std=0.577), delta=0.1)
    prc = RepetitiveController(endoscope_axis(0.04), 125)      # the motion as D, PRC on from one period
    direct = simulate_signals("switching", ControllerDesign(prc.model, 125, switching=SwitchingLaw(
        default_sigma(prc, 0.577))), np.zeros_like(d), d, Ts=0.04, k_on=125, delta=0.1)
    direct.settings["delta"] = 0.1
    assert same_result(ours, direct)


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


def test_default_sigma_in_the_simulator_is_the_formula():
    expected = formula_sigma(125, 4, paper_q())
    assert SchemeController("switching", ControllerDesign.paper(125)).switching.sigma == pytest.approx(expected,
                                                                                                      rel=1e-12)
    res = simulate("switching", get_scenario("fig5", duration=20.0), ControllerDesign.paper(125))
    assert res.settings["sigma"] == pytest.approx(expected, rel=1e-12) and res.settings["hold"] == "period"


def test_default_sigma_in_the_replay_is_the_formula():
    res = replay(_motion(400), 0.04, "switching", ControllerDesign.for_recording(5.0, 0.04, noise_std=0.577))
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
    (lambda: ControllerDesign(AXIS, 15, hold="always"), ["hold must be one of 'period', 'level', 'event'"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=-1.0), ["noise_std must be >= 0"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=float("nan")), ["noise_std must be finite"]),
    (lambda: ControllerDesign(AXIS, 15, kappa=0.0), ["kappa must be > 0"]),
    (lambda: ControllerDesign(AXIS, 15, noise_std=0.0).sigma, ["noise_std must be > 0"]),
    (lambda: ControllerDesign.for_recording(0.0, 0.04), ["period must be > 0"]),
    (lambda: ControllerDesign.for_recording(5.0, -0.04), ["Ts must be > 0"]),
    (lambda: ControllerDesign.for_recording(0.01, 0.04), ["period must be >= Ts / 2 = 0.02 s", "got 0.01 s"]),
    (lambda: ControllerDesign.for_recording(1e7, 0.04), ["period must be below 1e+08 loop periods"]),
    (lambda: DESIGN.mode_matrices(0.3, "middle"), ["gain_at must be 'input' or 'output'"]),
    (lambda: DESIGN.mode_matrices(float("nan")), ["delta must be finite"]),
    (lambda: loop_polytope(15), ["design must be a design with mode_matrices", "int"]),
    (lambda: loop_polytope(DESIGN, "middle"), ["gain_at must be 'input' or 'output'"]),
    (lambda: MapSettings(method="golden"), ["method must be one of"]),
    (lambda: DwellSettings(dwell=0), ["dwell must be >= 1"]),
    (lambda: DwellSettings(gain_at="middle"), ["gain_at must be 'input' or 'output'"]),
    (lambda: DwellSettings(start="middle"), ["start must be one of"]),
    (lambda: DwellSettings(path="middle"), ["path must be None or one of"]),
    (lambda: DwellSettings(tol=0.0), ["tol must be > 0"]),
    (lambda: simulate("feedback", get_scenario("fig5"), RepetitiveController(AXIS, 125)),
     ["design must be a ControllerDesign", "RepetitiveController"]),
    (lambda: SchemeController("feedback", 125), ["design must be a ControllerDesign", "int"]),
    (lambda: replay(_motion(400), 0.04, "switching", 5.0), ["design must be a ControllerDesign", "float"]),
    (lambda: replay(_motion(400), 0.02, "switching", DESIGN), ["mismatched sampling periods"]),
    (lambda: run_experiment(TestBed(Ts=0.05), _short(), DESIGN), ["mismatched sampling periods"]),
    (lambda: gain_map(DESIGN, []), ["gains must contain at least one gain"]),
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
@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.slow
def test_gain_map_of_a_design_is_the_direct_search_of_each_gain(gain_at):
    design = ControllerDesign(OTHER_MODEL, 7, q=unit_q(), C=1.0)
    settings = MapSettings(tol=0.01)
    rows = gain_map(design, [4.0], settings, gain_at)
    assert search_limits(direct_polytope(OTHER_MODEL, 7, unit_q(), 4.0)) != search_limits(
        direct_polytope(endoscope_axis(), 7, unit_q(), 4.0))   # the model changes the loop
    for C, row in zip([4.0], rows, strict=True):
        modes = direct_polytope(OTHER_MODEL, 7, unit_q(), C, gain_at)
        limits = search_limits(modes)
        direct = search_interval(make_test(modes), "bisection", tol=0.01, limits=limits).summary()
        assert row["C"] == C and (row["spectral_min"], row["spectral_max"]) == limits
        assert {k: row[k] for k in direct if k != "seconds"} == {k: v for k, v in direct.items() if k != "seconds"}
        assert row["certified_nominal"] and row["delta_min"] < 0 < row["delta_max"] < limits[1]


STAGE = DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01)


def test_a_destabilising_c_or_cref_is_refused_with_its_closed_loop_poles():
    # 1 + P̂ C = 0 with C = 10: z (z^2 - 1.6 z + 0.64) + 10 (0.02 z + 0.015) = 0, independently
    poles = np.roots([1.0, -1.6, 0.64 + 0.2, 0.15])
    worst = np.abs(poles).max()
    assert worst > 1
    with pytest.raises(ValueError, match=rf"C must not destabilise the model .* C = 10 gives the pole\(s\) .*"
                                         rf"\|p\| = {worst:.6g}"):
        ControllerDesign(STAGE, 50, C=10.0)
    with pytest.raises(ValueError, match=r"the TransferFunction C gives"):
        ControllerDesign(STAGE, 50, C=control.tf([20.0, -18.0], [1.0, -1.0], 0.01))
    with pytest.raises(ValueError, match=r"Cref must not destabilise the model .* Cref = 30"):
        ControllerDesign(STAGE, 50, C=2.0, Cref=30.0)
    ControllerDesign(endoscope_axis(), 15, C=0.0)       # a pole on the circle: no feedback is allowed


def test_defaults_are_named():
    design = ControllerDesign(STAGE, 50)
    assert design.defaulted == ("q", "C", "Cref") and design.C == design.Cref == DEFAULT_GAIN
    assert replace(design, C=2.0).defaulted == ("q", "Cref")
    assert ControllerDesign(STAGE, 50, unit_q(), C=2.0, Cref=2.0).defaulted == ()
    with pytest.raises(ValueError, match=r"C = 4 \(the default: the paper's gain for the endoscope axis\)"):
        ControllerDesign(DiscretePlant(b=[0.5, 0.25], a=[1.0, -0.8], d=2, Ts=0.04), 50)


def test_a_scenario_whose_period_is_not_n_warns():
    design = ControllerDesign(STAGE, 50, unit_q(), C=2.0, Cref=2.0)
    sc = Scenario("p", Ts=0.01, duration=3.0, period=0.49, t_on=0.5)
    with pytest.warns(UserWarning, match=r"period 0.49 s is 49 samples of Ts = 0.01 s, the design's N = 50"):
        simulate("feedback", sc, design)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate("feedback", replace(sc, period=0.5), design)
        simulate("feedback", replace(sc, amplitude=0.0), design)    # no periodic disturbance: no period


def test_gain_map_refuses_a_dynamic_c_and_reports_a_destabilising_gain():
    pi = ControllerDesign(endoscope_axis(), 15, C=control.tf([2.0, -1.8], [1.0, -1.0], 0.04))
    with pytest.raises(ValueError, match=r"gain_map sweeps a gain C: the design's C is a TransferFunction"):
        gain_map(pi, [2.0])
    assert np.abs(np.roots([1.0, -1.0, 0, 0, 12 * 0.04])).max() == pytest.approx(1.015667, abs=1e-6)
    row, = gain_map(ControllerDesign.paper(15), [12.0])   # 1 + P̂ 12 has poles of modulus 1.0157
    assert not row["certified_nominal"] and "C = 12 gives the pole(s)" in row["note"]
