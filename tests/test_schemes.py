"""The four architectures (Figs. 1, 3, 4, 6), the detector (11), the switching law and bad input."""
import json
from dataclasses import replace

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.filters import paper_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.scenarios import Scenario, get_scenario
from repswitch.schemes import CSV_COLUMNS, simulate
from repswitch.switching import SwitchingLaw, default_sigma, detector_noise_level, detector_window

T_PUSH = 60.0  # fig5: output step at 60 s, period 5 s


@pytest.mark.parametrize("delta", [0.0, 0.3])
def test_fig5_repetition_and_its_removal_by_switching(prc125, delta):
    sc = get_scenario("fig5")
    fb = simulate("feedback", sc, ControllerDesign.paper(125), delta=delta)
    sw = simulate("switching", sc, ControllerDesign.paper(125), delta=delta)
    step = sc.disturbance_steps[0][1]
    before = fb.peak_error(T_PUSH - 5, T_PUSH)
    assert before < 0.05 * step  # converged before the push
    # without switching the push reappears about one period later, at its full size
    rep = fb.peak_error(T_PUSH + 5, T_PUSH + 10)
    assert rep > 0.9 * step
    k = np.argmax(np.abs(fb.error[fb.window(T_PUSH + 2.5, T_PUSH + 10)]))
    t_rep = fb.t[fb.window(T_PUSH + 2.5, T_PUSH + 10)][k]
    assert abs(t_rep - (T_PUSH + 5.0)) < 0.5
    # with the switching law it does not (at least 5 times smaller)
    assert sw.peak_error(T_PUSH + 5, T_PUSH + 10) < rep / 5
    assert sw.peak_error(T_PUSH + 10, T_PUSH + 30) < 0.05 * step
    # both reject the push itself at once, through C
    assert fb.peak_error(T_PUSH, T_PUSH + 5) == pytest.approx(sw.peak_error(T_PUSH, T_PUSH + 5), rel=1e-2)


def test_literal_level_rule_reinjects_the_push_two_periods_later(prc125):
    sc = get_scenario("fig5")
    law = SwitchingLaw(default_sigma(prc125), hold="level")
    sw = simulate("switching", sc, ControllerDesign.paper(125, switching=law))
    assert sw.peak_error(T_PUSH + 5, T_PUSH + 10) < 25
    assert sw.peak_error(T_PUSH + 10, T_PUSH + 15) > 0.8 * sc.disturbance_steps[0][1]


def test_feedforward_reference_change_is_invisible_to_the_prc(prc125):
    sc = get_scenario("fig5", disturbance_steps=())
    on = simulate("feedforward", sc, ControllerDesign.paper(125))
    off = simulate("feedforward", sc.with_(amplitude=0.0, t_on=1e3), ControllerDesign.paper(125))
    w = on.window(40, 60)
    # tracking is that of Cref on the model alone: y - (periodic part) equals Yth
    assert np.max(np.abs(on.e[..., w])) < 0.5
    assert np.allclose(on.yth, off.y, atol=1e-12)
    assert np.max(np.abs(on.y[w] - on.yth[w])) < 0.5


def test_detector_is_the_windowed_sum_of_e(prc125):
    res = simulate("switching", get_scenario("fig5"), ControllerDesign.paper(125), delta=0.3)
    e = np.where(res.t >= 5.0 - 1e-9, res.e, 0.0)
    lags = detector_window(125, 4)
    direct = np.array([sum(e[k - l] for l in lags if k - l >= 0) for k in range(0, e.size, 7)])
    assert np.allclose(res.detector[::7], direct, atol=1e-8)
    assert lags.size == 125 and lags[0] == 125 - 4 - 62


def test_detector_noise_level_matches_a_monte_carlo_estimate(prc125):
    predicted = detector_noise_level(prc125, 1.0)
    measured = []
    for seed in (1, 2):
        sc = Scenario("noise", duration=3000.0, amplitude=0.0, noise_std=1.0, seed=seed)
        measured.append(simulate("feedback", sc, ControllerDesign.paper(125)).detector[2000:].std())
    assert np.mean(measured) == pytest.approx(predicted, rel=0.1)
    assert default_sigma(prc125) == pytest.approx(4 * predicted)


def test_default_sigma_gives_no_false_switch_under_noise(prc125):
    sc = Scenario("noise", duration=200.0, noise_std=1.0, seed=7)
    res = simulate("switching", sc, ControllerDesign.paper(125))
    assert res.switch[res.t > 40].sum() == 0
    assert res.peak_error(150, 200) < 6.0  # the noise (1 px std) is all that is left


def test_batch_over_delta_equals_single_runs(prc125):
    sc = get_scenario("fig5")
    deltas = np.array([-0.3, 0.1, 0.3])
    batch = simulate("switching", sc, ControllerDesign.paper(125), delta=deltas)
    assert batch.y.shape == (3, sc.t.size)
    for i, d in enumerate(deltas):
        single = simulate("switching", sc, ControllerDesign.paper(125), delta=float(d))
        assert np.array_equal(batch.select(i).y, single.y)
        assert np.array_equal(batch.select(i).switch, single.switch)


def test_delta_outside_the_interval_is_simulated_and_diverges(prc125):
    res = simulate("prc", Scenario("p", duration=60.0), ControllerDesign.paper(125), delta=-1.2)
    assert res.peak_error(55, 60) > 2 * res.peak_error(10, 15)


@pytest.mark.parametrize("make, match", [
    (lambda p: simulate("switching", get_scenario("fig5"), p, delta=float("nan")), "delta must be finite"),
    (lambda p: simulate("switching", get_scenario("fig5"), replace(p, switching=SwitchingLaw(0.0))),
     "sigma must be > 0"),
    (lambda p: SwitchingLaw(-3.0), "sigma must be > 0"),
    (lambda p: simulate("switching", get_scenario("fig5", Ts=0.02), p), "mismatched sampling periods"),
    (lambda p: simulate("prc", get_scenario("fig5"), p,
                        plant=DiscretePlant([0.05], [1, -1], 4, 0.05)), "mismatched sampling periods"),
    (lambda p: Scenario("x", period=5.01), "whole number of samples"),
    (lambda p: simulate("pid", get_scenario("fig5"), p), "scheme must be one of"),
    (lambda p: simulate("feedback", get_scenario("fig5"), replace(p, C=float("inf"))), "C must be finite"),
    (lambda p: get_scenario("fig99"), "scenario must be one of"),
])
def test_bad_input_names_the_parameter(make, match):
    with pytest.raises(ValueError, match=match):
        make(ControllerDesign.paper(125))


def test_cli_simulate_writes_every_column(tmp_path, capsys, prc125):
    out = tmp_path / "fig12.csv"
    assert main(["simulate", "--scheme", "switching", "--scenario", "fig12", "--delta", "0.3",
                 "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["sigma"] == pytest.approx(default_sigma(prc125))
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.dtype.names == CSV_COLUMNS
    ref = simulate("switching", get_scenario("fig12"), ControllerDesign.paper(125), delta=0.3)
    assert np.array_equal(data["y"], ref.y) and np.array_equal(data["switch"], ref.switch)


def test_cli_reports_bad_input_without_traceback(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--N", "5", "--out", str(tmp_path / "x.csv")])
    assert exc.value.code == 2
    assert "N must be >= m + d" in capsys.readouterr().err


@pytest.mark.parametrize("N", [15, 125])
@pytest.mark.parametrize("scheme", ["prc", "feedforward", "feedback", "switching"])
def test_block_simulator_equals_the_per_sample_controller(N, scheme):
    import control

    prc = RepetitiveController(endoscope_axis(), N, paper_q())
    sc = get_scenario("fig5", period=N * 0.04, noise_std=0.5, seed=2, t_on=5.02)
    C = control.tf([3.0, -2.4], [1.0, -0.5], 0.04)  # a dynamic C as well as the paper's gain
    for delta, c in ((-0.3, 4.0), (0.3, C)):
        design = ControllerDesign(prc.model, N, prc.q, C=c, Cref=c)
        a = simulate(scheme, sc, design, delta=delta, method="block")
        b = simulate(scheme, sc, design, delta=delta, method="sample")
        assert np.array_equal(a.switch, b.switch)
        for col in CSV_COLUMNS:
            assert np.max(np.abs(getattr(a, col) - getattr(b, col))) < 1e-9, col


@pytest.mark.slow
def test_python_dash_m_runs_the_cli(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "fig2.csv"
    proc = subprocess.run([sys.executable, "-m", "repswitch", "simulate", "--scheme", "prc", "--scenario", "fig2",
                           "--out", str(out)], capture_output=True, text=True, check=True)
    assert json.loads(proc.stdout)["samples"] == 2501
    assert out.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
