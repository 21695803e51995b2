"""The frozen predictive loop (:mod:`repswitch.predictive.closedloop`): the increment loop is the paper's
loop (no hidden mode at one, the same transfer function), a frozen predictor is its two-mode LTI
snapshot, the state space of both modes is the simulated loop under switching, the frozen loop
is certified on the paper's interval, and the predictive polytope is the affine fit of the frozen loops."""
import copy

import numpy as np
import pytest

from repswitch.io.paths import data_dir
from repswitch.io.recordings import load_breathing
from repswitch.closedloop import spectral_radius
from repswitch.plants import endoscope_axis
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.prc import RepetitiveController
from repswitch.predictive.predictors import PeriodMemory, make_predictor
from repswitch.predictive.controller import PredictiveController, simulate_predictive
from repswitch.predictive.closedloop import frozen_modes, predictive_loop, predictive_polytope

Ts = 0.04
MODEL = endoscope_axis()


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
def test_frozen_predictor_is_its_two_mode_lti_snapshot_in_shared_coordinates(trained, name):
    p, v = trained(name)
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
def test_state_space_of_both_modes_matches_the_simulated_loop_under_switching(trained, name):
    p, _ = trained(name)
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


def test_frozen_predictive_loop_is_certified_on_the_papers_interval():
    from repswitch.robustness.quadratic.kyp import MultiplierTest

    _, d = load_breathing(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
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


def test_predictive_polytope_is_the_affine_fit_of_the_frozen_loops():
    pred = make_predictor("rls+memory", MODEL.d, N=25, loop=(MODEL, 4.0))
    modes = predictive_polytope(MODEL, pred, 4.0)
    for f, a0, a_half in zip(frozen_modes(pred), modes.A0, modes.at(0.3)):
        assert np.array_equal(a0, np.asarray(predictive_loop(MODEL, f, 4.0, 0.0).A))
        np.testing.assert_allclose(a_half, np.asarray(predictive_loop(MODEL, f, 4.0, 0.3).A), rtol=0, atol=1e-12)
