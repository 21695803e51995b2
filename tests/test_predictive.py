"""The predictive scheme (issue 9): reduction to the paper's PRC + C, the frozen predictors and the
closed-loop state space of both switch modes against the simulator, known processes recovered,
the event switching law on pushes and releases, the robustness bound and its certificate."""
import copy

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.io.recordings import load_breathing, recordings
from repswitch.studies.breathing import push_echo, push_profile, run, synthetic_breathing
from repswitch.closedloop import spectral_radius
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.predictive.predictors import (FeedbackBound, HarmonicKalman, LinearPredictor, PeriodMemory, RLSPredictor,
                                  ZeroPredictor, make_predictor, sensitivity)
from repswitch.predictive.controller import PredictiveController, simulate_predictive
from repswitch.predictive.closedloop import frozen_modes, predictive_loop, predictive_polytope
from repswitch.schemes import simulate_signals
from repswitch.switching import FixedMode

Ts = 0.04
MODEL = endoscope_axis()


def _signals(n=3000, seed=1):
    t = np.arange(n) * Ts
    d = 50 * np.sin(2 * np.pi * t / 5) ** 4 + 30.0 * (t > 60)
    r = 20.0 * (t > 40)
    return r, d, np.random.default_rng(seed).normal(0, 0.5, n)


# ------------------------------------------------------------------ reductions to the paper
@pytest.mark.parametrize("delta", [0.0, 0.3, -0.3])
def test_with_the_period_memory_the_scheme_is_the_papers_prc_plus_c(delta):
    r, d, noise = _signals()
    res = simulate_predictive(PredictiveController(MODEL, PeriodMemory(125, 4)), r, d, noise=noise, delta=delta)
    ref = simulate_signals("feedback", ControllerDesign(MODEL, 125), r, d, noise=noise, delta=delta, k_on=0,
                           method="sample")
    assert np.max(np.abs(ref.y)) > 40                                  # a real run, not a zero signal
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.yth, ref.yth, rtol=0, atol=1e-12)


def test_with_no_predictor_the_scheme_is_c_alone():
    r, d, noise = _signals()
    res = simulate_predictive(PredictiveController(MODEL, ZeroPredictor(4)), r, d, noise=noise, delta=0.2)
    ref = simulate_signals("feedback", ControllerDesign(MODEL, 125), r, d, noise=noise, delta=0.2, k_on=d.size,
                           method="sample")                # PRC never switched on
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-10)


def test_the_increment_loop_has_no_hidden_mode_at_one_and_the_papers_transfer_function():
    from repswitch.closedloop import switched_loop

    prc = RepetitiveController(MODEL, 15)
    f1, _ = frozen_modes(PeriodMemory(15, 4))
    for delta in (0.0, 0.3, -0.3):
        ours, paper = predictive_loop(MODEL, f1, 4.0, delta), switched_loop(prc, 4.0, delta, 1)
        assert spectral_radius(ours.A) == pytest.approx(spectral_radius(paper.A), abs=1e-9)
        assert spectral_radius(ours.A) < 1.0
        z = np.exp(1j * np.linspace(0.05, 3.0, 11))
        np.testing.assert_allclose(ours(z), paper(z), atol=1e-9)


# ------------------------------------------------------------------ frozen predictors
def _trained(name):
    rng = np.random.default_rng(0)
    t = np.arange(1500) * Ts
    v = np.diff(np.r_[0.0, 30 * np.sin(2 * np.pi * t / 4.3) + rng.normal(0, 0.5, t.size)])
    p = make_predictor(name, 4, N=100, loop=(MODEL, 4.0), **({"Ts": Ts} if name == "kalman" else {}))
    for x in v:
        p.step(x)
    p.adapt = False
    return p, v


def _zero_signal_state(p):
    """The same parameters, no signal memory: what frozen() describes."""
    q = copy.deepcopy(p)
    for name in ("_v", "_buf", "_out", "x"):
        if hasattr(q, name):
            getattr(q, name)[:] = 0.0
    for name in ("_c_prev",):
        if hasattr(q, name):
            setattr(q, name, 0.0)
    return q


@pytest.mark.parametrize("name", ["memory", "rls", "rls+memory", "kalman"])
def test_frozen_predictor_is_its_two_mode_lti_snapshot_in_shared_coordinates(name):
    p, v = _trained(name)
    schedule = np.zeros(600, dtype=bool)
    schedule[200:260] = schedule[400:420] = True                        # two events
    sig = np.random.default_rng(3).normal(0, 2.0, schedule.size)
    q = _zero_signal_state(p)
    ours = np.array([q.step(x, learn=not ev) for x, ev in zip(sig, schedule)])
    f = frozen_modes(p)
    x = np.zeros(f[0].A.shape[0])
    lti = []
    for xv, ev in zip(sig, schedule):
        F = f[int(ev)]
        lti.append(float(F.C[0] @ x + F.D[0, 0] * xv))
        x = F.A @ x + F.B[:, 0] * xv
    assert np.max(np.abs(ours)) > 0.1
    np.testing.assert_allclose(ours, lti, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["rls+memory", "kalman"])
def test_state_space_of_both_modes_matches_the_simulated_loop_under_switching(name):
    p, _ = _trained(name)
    n = 900
    t = np.arange(n) * Ts
    r = 10.0 * (t > 8)
    d = 30 * np.sin(2 * np.pi * t / 4.3)
    schedule = (t > 12) & (t < 14) | (t > 25) & (t < 26)

    class Scripted:
        k = 0

        def step(self, residual):
            closed = bool(schedule[Scripted.k])
            Scripted.k += 1
            return 0.0, 0.0, closed

    ctrl = PredictiveController(MODEL, _zero_signal_state(p), 4.0, 4.0, reset_predictor=False)
    ctrl._runner = Scripted()
    sim = simulate_predictive(ctrl, r, d, delta=0.2)
    # the reference enters C directly in the state space (R plays Yth): feed it Yth
    f = frozen_modes(p)
    loops = [predictive_loop(MODEL, F, 4.0, 0.2) for F in f]
    x = np.zeros(loops[0].A.shape[0])
    y = []
    for k in range(n):
        L = loops[int(schedule[k])]
        u = np.array([sim.yth[k], d[k]])
        y.append(float(np.asarray(L.C)[0] @ x + np.asarray(L.D)[0] @ u))
        x = np.asarray(L.A) @ x + np.asarray(L.B) @ u
    assert np.max(np.abs(sim.switch)) == 1
    np.testing.assert_allclose(sim.y, y, rtol=0, atol=1e-8)


# ------------------------------------------------------------------ known processes
def test_rls_recovers_a_known_ar_process():
    a1, a2 = 0.6, -0.3                           # v[k+1] = a1 v[k] + a2 v[k-1] + e
    rng = np.random.default_rng(5)
    v = np.zeros(6000)
    for k in range(2, v.size):
        v[k] = a1 * v[k - 1] + a2 * v[k - 2] + rng.normal()
    p = RLSPredictor(1, lags=(1, 2), lam=1.0)
    for x in v:
        p.step(x)
    # c[k] = theta1 v[k] + theta2 (v[k] + v[k-1]) must equal a1 v[k] + a2 v[k-1]
    np.testing.assert_allclose([p.theta[0] + p.theta[1], p.theta[1]], [a1, a2], atol=0.03)


def test_kalman_tracks_the_breathing_frequency():
    t = np.arange(3000) * Ts
    level = 40 * np.sin(2 * np.pi * t / 4.6) + 10 * np.sin(4 * np.pi * t / 4.6 + 1)
    v = np.diff(np.r_[0.0, level + np.random.default_rng(2).normal(0, 0.5, t.size)])
    p = HarmonicKalman(4, Ts=Ts, period=4.0)
    for x in v:
        p.step(x)
    assert p.period == pytest.approx(4.6, rel=0.01)


def test_rls_with_the_memory_regressor_equals_the_prc_on_exactly_periodic_motion():
    d = synthetic_breathing(0.0, 120.0)
    ours = run("predictive-rls+memory", d, 125, noise_std=0.0, pixel_size=0.0)
    base = run("c-alone", d, 125, noise_std=0.0, pixel_size=0.0)
    prc = run("prc+c", d, 125, noise_std=0.0, pixel_size=0.0)
    k = ours["t"] >= 60
    rms = lambda res: np.sqrt(np.mean(res["error"][k] ** 2))  # noqa: E731
    assert rms(ours) / rms(base) <= 0.01
    assert rms(ours) <= rms(prc) + 0.01


# ------------------------------------------------------------------ the event switching law
def test_push_and_release_both_close_the_switch_and_leave_no_echo():
    d = synthetic_breathing(0.05, 110.0)
    t = np.arange(d.size) * Ts
    ref = run("predictive-rls+memory", d, 125)
    res = run("predictive-rls+memory", d + push_profile(t, 80.0, 1.0), 125)
    closings = np.flatnonzero(np.diff(res["switch"]) > 0) * Ts
    assert np.any(np.abs(closings - 80.0) < 0.3) and np.any(np.abs(closings - 81.3) < 0.3)   # push and release
    echo = push_echo(res, ref, 80.0, 5.0)
    assert echo["push_peak_px"] > 20 and echo["echo_1_px"] <= 5 and echo["echo_2_px"] <= 5
    periodic = synthetic_breathing(0.0, 110.0)                          # the issue's measurement: even on
    paper = push_echo(run("prc+c+switch", periodic + push_profile(t, 80.0, 1.0), 125),   # periodic motion the
                      run("prc+c+switch", periodic, 125), 80.0, 5.0)                   # paper's law repeats it
    assert max(paper["echo_1_px"], paper["echo_2_px"]) > 10


def test_on_real_breathing_the_switch_is_closed_less_than_a_fifth_of_the_time():
    _, d = load_breathing(recordings()[1])
    res = run("predictive-rls", d, 168)
    assert np.mean(res["switch"][res["t"] >= 60]) < 0.2
    paper = run("prc+c+switch", d, 168)
    assert np.mean(paper["switch"][paper["t"] >= 60]) > 0.5              # the issue's measurement


# ------------------------------------------------------------------ robustness bound and certificate
def test_bound_admits_the_prc_and_keeps_every_snapshot_stable_in_its_interval():
    bound = FeedbackBound(MODEL, 4.0)
    p = RLSPredictor(4, period=125)
    assert bound.scale(p._taps(p.theta0)) == 1.0                          # theta0 is the PRC
    p, _ = _trained("rls")
    modes = predictive_polytope(MODEL, p, 4.0)
    for delta in (-0.37, 0.37):                                           # inside [-0.4, 0.4] (1 - slack)
        assert spectral_radius(modes.at(delta)[0]) < 1.0


def test_frozen_predictive_loop_is_certified_on_the_papers_interval():
    from repswitch.robustness.quadratic.kyp import MultiplierTest

    _, d = load_breathing(recordings()[1])
    pred = make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0))
    simulate_predictive(PredictiveController(MODEL, pred, switching=EventSwitch()), np.zeros(1500), d[:1500],
                        noise=np.random.default_rng(0).normal(0, 0.5, 1500), pixel_size=1.0)
    modes = predictive_polytope(MODEL, pred, 4.0)
    test = MultiplierTest(modes)
    result = test(-0.325, 0.3)
    assert result.certified
    # independent re-check here: one P > 0 with A' P A - P < 0 at both modes and both ends
    P = 0.5 * (result.P[0] + result.P[0].T)                # in the test's (scaled) coordinates
    assert np.linalg.eigvalsh(P).min() > 0
    for A in test.modes.vertices(-0.325, 0.3):
        assert np.linalg.eigvalsh(P - A.T @ P @ A).min() > 0


def test_the_bound_holds_at_every_sample_on_a_fine_grid_and_for_long_memories():
    from repswitch.predictive.closedloop import predictive_polytope

    bound = FeedbackBound(MODEL, 4.0)
    _, d = load_breathing(recordings()[0])
    for name, N in (("rls", None), ("rls+memory", 250)):                 # a 10 s memory: 250 taps
        p = make_predictor(name, 4, N=N, loop=(MODEL, 4.0))
        ctrl = PredictiveController(MODEL, p, switching=EventSwitch())
        worst = []
        for k, x in enumerate(d[:1800]):
            ctrl.step(0.0, x + np.sin(k), k >= 125)
            if k % 97 == 0 and k > 600:                                  # not aligned with any period
                g = p.fir()
                fine = np.linspace(1e-3, np.pi, 20 * g.size)
                zi = np.exp(-1j * fine)
                T0, R = FeedbackBound(MODEL, 4.0, points=fine.size).real_map(g[:, None])
                worst.append((T0 + R[:, 0]).min() * 0.4 > -1 and (T0 + R[:, 0]).max() * 0.4 < 1)
        assert all(worst)
        modes = predictive_polytope(MODEL, p, 4.0)
        assert max(spectral_radius(a) for a in (modes.at(-0.4)[0], modes.at(0.4)[0])) < 1.0


def test_event_switch_cut_at_max_closed_stays_open_until_the_statistic_falls():
    law = EventSwitch(hold=5, max_closed=20, scale_window=100, update=25)
    runner = law.runner()
    rng = np.random.default_rng(0)
    closed = [runner.step(x)[2] for x in rng.normal(0, 0.3, 200)]          # learn the scale
    assert not any(closed[100:])
    closed = [runner.step(3.0)[2] for _ in range(200)]                     # a lasting change
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, closed, 0])))[::2]
    assert any(closed[:2]) and max(runs) <= 20 and sum(closed) <= 60        # cut at max_closed, mostly open
    closed = [runner.step(x)[2] for x in rng.normal(0, 0.3, 50)]
    closed += [runner.step(x)[2] for x in (8.0, 8.0)]                      # a new event after it fell
    assert closed[-1]
    with pytest.raises(ValueError, match="finite"):
        runner.step(float("nan"))


# ------------------------------------------------------------------ bad input
def test_bad_input_is_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="horizon"):
        PredictiveController(MODEL, RLSPredictor(3))
    with pytest.raises(ValueError, match="one integrator"):
        PredictiveController(DiscretePlant([1.0], [1.0, -0.5], 4, Ts), ZeroPredictor(4))
    with pytest.raises(ValueError, match="lags"):
        RLSPredictor(4, lags=(4, 2))
    with pytest.raises(ValueError, match="lam"):
        RLSPredictor(4, lam=1.5)
    with pytest.raises(ValueError, match="max_closed"):
        EventSwitch(hold=10, max_closed=5)
    with pytest.raises(ValueError, match="out of reach"):
        FeedbackBound(MODEL, 4.0, delta_min=-0.9, delta_max=0.9)
    with pytest.raises(ValueError, match="weight"):
        RLSPredictor(4, weight=([1.0], [2.0]))
    with pytest.raises(ValueError, match="period"):
        make_predictor("memory", 4)
    with pytest.raises(ValueError, match="C = -1"):
        FeedbackBound(MODEL, -1.0)
    with pytest.raises(ValueError, match="finite"):
        PredictiveController(MODEL, ZeroPredictor(4)).step(0.0, float("nan"))
    with pytest.raises(ValueError, match="k_on"):
        simulate_predictive(PredictiveController(MODEL, ZeroPredictor(4)), np.zeros(50), np.ones(50), k_on=2.5)
    with pytest.raises(ValueError, match="period"):
        RLSPredictor(4, q=PeriodMemory(20, 4).q)
    with pytest.raises(ValueError, match="rls"):
        make_predictor("rls", 4, unknown_option=1)
    with pytest.raises(ValueError, match="diverged"):
        simulate_predictive(PredictiveController(MODEL, ZeroPredictor(4)), np.zeros(500), np.ones(500), delta=5.0)


# ------------------------------------------------------------------ command line
def test_replay_runs_the_predictive_scheme_on_a_recording_with_period_auto(tmp_path, capsys):
    import json

    from repswitch.cli import main

    rec = str(recordings()[1])
    out = {}
    for scheme in ("c-alone", "prc+c", "predictive"):
        assert main(["replay", "--trace", rec, "--scheme", scheme, "--period", "auto", "--t-on", "5",
                     "--out", str(tmp_path / f"{scheme}.csv")]) == 0
        out[scheme] = json.loads(capsys.readouterr().out)
    assert out["predictive"]["N"] == out["prc+c"]["N"] and 150 <= out["predictive"]["N"] <= 190   # ~6.7 s breaths
    assert out["predictive"]["rms_after_px"] < 0.4 * out["c-alone"]["rms_after_px"]
    assert out["prc+c"]["rms_after_px"] > 0.8 * out["c-alone"]["rms_after_px"]          # the paper's PRC + C: no gain
    with pytest.raises(SystemExit):
        main(["replay", "--trace", rec, "--period", "abc", "--out", str(tmp_path / "x.csv")])
    assert "--period must be a number of seconds > 0 or 'auto'" in capsys.readouterr().err


def test_short_benchmark_run_prints_the_goals_of_the_issue_as_one_json_line():
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "breathing.py"
    out = subprocess.run([sys.executable, str(script), "--quick", "--workers", "2"], capture_output=True, text=True,
                         check=True, env=dict(os.environ, OPENBLAS_NUM_THREADS="1")).stdout
    line = json.loads(out.strip().splitlines()[-1])
    assert line["best"] == "predictive-rls+memory"
    for key in ("median_R", "worst_R", "median_R_gain_error", "worst_R_gain_error", "max_push_echo_px", "periodic_R",
                "switch_closed_fraction", "seconds"):
        assert key in line
    assert line["median_R"] < 0.3 and line["max_push_echo_px"] <= 5 and line["periodic_R"] <= 0.01
    paper = line["schemes"]["prc+c+switch"]
    assert paper["median_R"] > 1.0 and paper["switch_closed_fraction"] > 0.5     # the issue's measurement
    assert line["schemes"]["c-alone"]["median_R"] == 1.0
