"""The frozen predictive loop (:mod:`repswitch.predictive.closedloop`): the increment loop is the paper's
loop (no hidden mode at one, the same transfer function), a frozen predictor is its two-mode LTI
snapshot, the state space of both modes is the simulated loop under switching, the frozen loop
is certified on the paper's interval, and the predictive polytope is the affine fit of the frozen loops.
On a stable plant and a double integrator as well: the loop is python-control's ``feedback`` of the
same pieces and has the closed-form transfer function and poles, the simulation is its state space
sample for sample under switching, and the frozen loop is certified."""
import copy
import functools

import control
import numpy as np
import pytest

from repswitch.io.paths import data_dir
from repswitch.io.recordings import load_breathing
from repswitch.closedloop import spectral_radius
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.prc import RepetitiveController, direct_form_ss
from repswitch.schemes import lti_zinv
from repswitch.predictive.predictors import PeriodMemory, make_predictor
from repswitch.predictive.controller import PredictiveController, simulate_predictive
from repswitch.predictive.closedloop import frozen_modes, predictive_loop
from repswitch.predictive.design import PredictiveDesign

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
    if hasattr(q, "_since_closed"):
        q._since_closed = q.commit_delay + 1            # no event in its memory either
    return q


def _modes(p, schedule):
    """The frozen mode of each sample for the switch ``schedule``: the event mode where the switch was
    closed at any of the last ``D + 1`` samples (``D`` the RLS predictor's commit delay, 0 for the others)."""
    D = getattr(p, "commit_delay", 0)
    return np.array([schedule[max(0, k - D):k + 1].any() for k in range(schedule.size)], dtype=int)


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
    for xv, ev in zip(sig, _modes(p, schedule)):
        F = f[ev]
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
    modes = _modes(p, schedule)
    for k in range(n):
        L = loops[modes[k]]
        u = np.array([sim.yth[k], d[k]])
        y.append(float(np.asarray(L.C)[0] @ x + np.asarray(L.D)[0] @ u))
        x = np.asarray(L.A) @ x + np.asarray(L.B) @ u
    assert np.max(np.abs(sim.switch)) == 1
    np.testing.assert_allclose(sim.y, y, rtol=0, atol=1e-8)


@pytest.mark.slow
def test_frozen_predictive_loop_is_certified_on_the_papers_interval():
    from repswitch.robustness.quadratic.kyp import MultiplierTest

    _, d = load_breathing(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
    pred = make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0))
    simulate_predictive(PredictiveController(MODEL, pred, switching=EventSwitch()), np.zeros(1500), d[:1500],
                        noise=np.random.default_rng(0).normal(0, 0.5, 1500), pixel_size=1.0)
    modes = PredictiveDesign(MODEL, pred, 4.0).polytope()
    test = MultiplierTest(modes)
    result = test(-0.325, 0.3)
    assert result.certified
    # independent re-check here: one P > 0 with A' P A - P < 0 at both modes and both ends
    P = 0.5 * (result.P[0] + result.P[0].T)                # in the test's (scaled) coordinates
    assert np.linalg.eigvalsh(P).min() > 0
    for A in test.modes.vertices(-0.325, 0.3):
        assert np.linalg.eigvalsh(P - A.T @ P @ A).min() > 0


def test_the_designs_polytope_is_the_affine_fit_of_the_frozen_loops():
    pred = make_predictor("rls+memory", MODEL.d, N=25, loop=(MODEL, 4.0))
    modes = PredictiveDesign(MODEL, pred, 4.0).polytope()
    for f, a0, a_half in zip(frozen_modes(pred), modes.A0, modes.at(0.3)):
        assert np.array_equal(a0, np.asarray(predictive_loop(MODEL, f, 4.0, 0.0).A))
        np.testing.assert_allclose(a_half, np.asarray(predictive_loop(MODEL, f, 4.0, 0.3).A), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ every plant in the paper's scope
STAGE = DiscretePlant([0.02, 0.015], [1.0, -1.6, 0.64], 2, 0.01)          # stable, no integrator
DOUBLE = DiscretePlant([0.006, 0.004], [1.0, -2.0, 1.0], 2, 0.01)         # two integrators, zero at -2/3
C_DOUBLE = control.tf([20.0, -18.0], [1.0, -0.2], 0.01)
IN_SCOPE = [(STAGE, 2.0, "memory"), (DOUBLE, C_DOUBLE, "memory"), (DOUBLE, C_DOUBLE, "rls+memory"),
            (MODEL, 4.0, "rls+memory")]
IDS = ["stable-memory", "double-memory", "double-rls+memory", "endoscope-rls+memory"]


def _feedback_reference(model, F, C, delta):
    """``(Yd/D, Yd/R)`` of the frozen loop by python-control's ``feedback`` and series / parallel
    algebra of the pieces (not :func:`control.interconnect`): ``p̃ = F (x + z^-d p̃)`` with
    ``x = Δ^n Yd - Mi Uc``, ``Ur = Inv p̃``, ``U = Uc + Ur``, ``Uc = C (R - Yd)``, ``Yd = P U + D``."""
    Ts, d, b0 = model.Ts, model.d, model.b[0]
    n, a0 = model.integrator_order(), model.reduced_denominator()
    ss = lambda mats: control.ss(*mats, Ts)                                    # noqa: E731
    P = ss(model.with_gain_error(delta).state_space())
    Cs = control.ss(C) if not isinstance(C, float) else control.ss([], [], [], [[C]], Ts)
    Dy = ss(direct_form_ss(np.polynomial.polynomial.polypow([1.0, -1.0], n), [1.0]))       # (1 - z^-1)^n
    Mi = ss(direct_form_ss(np.r_[np.zeros(d), model.b], a0))
    Z = ss(direct_form_ss(np.r_[np.zeros(d), 1.0], [1.0]))
    Inv = ss(direct_form_ss(-a0 / b0, model.b / b0))
    loop_f = control.feedback(ss(F.state_space()), Z, sign=1)
    k_y, k_uc = Inv * loop_f * Dy, -1 * (Inv * loop_f * Mi)                  # Yd -> Ur, Uc -> Ur
    k_fb = (1 + k_uc) * Cs - k_y                                              # U = (1 + k_uc) C R - k_fb Yd
    one = control.ss([], [], [], [[1.0]], Ts)
    return control.feedback(one, P * k_fb), control.feedback(P, k_fb) * ((1 + k_uc) * Cs)


def _characteristic(model, F, C, delta):
    """Coefficients (powers of ``z^-1``) of ``A Dc Df + (1 + delta) z^-d B Nc Df + delta z^-d Nf A Dc``:
    ``1 + (1 + delta) P̂ C + delta F z^-d`` with ``C = Nc/Dc``, ``F = Nf/Df`` cleared of denominators."""
    nc, dc = lti_zinv(C, model.Ts, "C")
    tf = control.ss2tf(*F.state_space(), model.Ts)
    nf, df = (np.atleast_1d(np.squeeze(x[0][0])) for x in (tf.num, tf.den))
    nf, df = np.r_[np.zeros(df.size - nf.size), nf] / df[0], df / df[0]
    zd = np.r_[np.zeros(model.d), 1.0]
    conv = lambda *ps: functools.reduce(np.convolve, ps)                     # noqa: E731
    terms = [conv(model.a, dc, df), (1 + delta) * conv(zd, model.b, nc, df), delta * conv(zd, nf, model.a, dc)]
    out = np.zeros(max(t.size for t in terms))
    for t in terms:
        out[:t.size] += t
    return out


@pytest.mark.parametrize("model, C, name", IN_SCOPE, ids=IDS)
@pytest.mark.parametrize("delta", [0.0, 0.3, -0.3])
@pytest.mark.slow
def test_the_frozen_loop_of_every_plant_in_scope_is_the_python_control_loop(model, C, name, delta):
    f1, _ = frozen_modes(make_predictor(name, model.d, N=12, loop=(model, C)))
    ours = predictive_loop(model, f1, C, delta)
    yd_d, yd_r = _feedback_reference(model, f1, C, delta)
    t = np.arange(300) * model.Ts
    for j, ref in ((1, yd_d), (0, yd_r)):                                     # inputs [R, D], output Yd
        y_ours = control.forced_response(ours[0, j], T=t, U=np.ones(t.size)).outputs
        y_ref = control.forced_response(ref, T=t, U=np.ones(t.size)).outputs
        assert np.max(np.abs(y_ref)) > 0.5
        np.testing.assert_allclose(y_ours, y_ref, rtol=0, atol=1e-10)
    # Yd / D = (1 - F z^-d) / (1 + (1 + delta) P̂ C + delta F z^-d)
    z = np.exp(1j * np.linspace(0.05, 3.0, 13))
    F, zd = f1.frequency_response(np.angle(z)), z ** -model.d
    PC = model.with_gain_error(delta).frequency_response(np.angle(z) / model.Ts) * (C if isinstance(C, float) else C(z))
    np.testing.assert_allclose(ours[0, 1](z), (1 - F * zd) / (1 + PC + delta * F * zd), rtol=0, atol=1e-10)
    # poles: the roots of the characteristic polynomial, every other eigenvalue hidden and stable, none at 1
    eig = np.linalg.eigvals(np.asarray(ours.A))
    roots = np.roots(_characteristic(model, f1, C, delta))
    assert spectral_radius(ours.A) == pytest.approx(np.max(np.abs(roots)), abs=1e-9)
    assert spectral_radius(ours.A) < 1.0 and np.min(np.abs(eig - 1.0)) > 0.05
    if delta:                                                                 # simple roots: each an eigenvalue
        for root in roots[np.abs(roots) > 0.05]:
            assert np.min(np.abs(eig - root)) < 1e-9


def _trained_on(model, C, name, n=1500):
    """The predictor ``name`` after a run of the scheme on ``model`` (period 0.5 s plus a push), frozen."""
    t = np.arange(n) * model.Ts
    d = 5 * np.sin(2 * np.pi * t / 0.5) + 2 * np.sin(4 * np.pi * t / 0.5 + 1.0) + 4.0 * (t > 9)
    pred = make_predictor(name, model.d, N=50, loop=(model, C), **({"Ts": model.Ts} if "rls" in name else {}))
    simulate_predictive(PredictiveController(model, pred, C, C), np.zeros(n), d,
                        noise=np.random.default_rng(1).normal(0, 0.05, n))
    pred.adapt = False
    return pred


@pytest.mark.parametrize("model, C, name", IN_SCOPE[:3], ids=IDS[:3])
@pytest.mark.slow
def test_on_every_plant_in_scope_the_simulated_loop_is_the_state_space_sample_for_sample(model, C, name):
    p = _trained_on(model, C, name)
    n = 1200
    t = np.arange(n) * model.Ts
    r = 1.0 * (t > 2)
    d = 5 * np.sin(2 * np.pi * t / 0.5) + 3.0 * (t > 5)
    schedule = (t > 3) & (t < 3.5) | (t > 5) & (t < 5.3) | (t > 8) & (t < 9)

    class Scripted:
        k = 0

        def step(self, residual):
            closed = bool(schedule[Scripted.k])
            Scripted.k += 1
            return 0.0, 0.0, closed

    ctrl = PredictiveController(model, _zero_signal_state(p), C, C, reset_predictor=False)
    ctrl._runner = Scripted()
    sim = simulate_predictive(ctrl, r, d, delta=0.2)
    loops = [predictive_loop(model, F, C, 0.2) for F in frozen_modes(p)]
    x = np.zeros(loops[0].A.shape[0])
    y = []
    modes = _modes(p, schedule)
    for k in range(n):
        L = loops[modes[k]]
        u = np.array([sim.yth[k], d[k]])                                      # R plays Yth (module docstring)
        y.append(float(np.asarray(L.C)[0] @ x + np.asarray(L.D)[0] @ u))
        x = np.asarray(L.A) @ x + np.asarray(L.B) @ u
    assert np.max(np.abs(sim.y)) > 1.0
    np.testing.assert_allclose(sim.y, y, rtol=0, atol=1e-9)


@pytest.mark.parametrize("model, C, name, reach", [case + (reach,) for case, reach in zip(IN_SCOPE[:3], (0.1, 0.3, 0.25))],
                         ids=IDS[:3])
def test_the_frozen_loop_of_every_plant_in_scope_is_certified(model, C, name, reach):
    from repswitch.robustness.quadratic.kyp import MultiplierTest

    # RLS lags of 0.01-0.16 s: at Ts = 0.01 the default lags (to 5 s) make a 512-state loop whose
    # certificate costs minutes; the structure certified (integrators, RLS and memory) is the same
    short = {"lags": (0.01, 0.02, 0.04, 0.08, 0.16)} if "rls" in name else {}
    predictor = make_predictor(name, model.d, N=12, loop=(model, C), **short)
    test = MultiplierTest(PredictiveDesign(model, predictor, C).polytope())
    result = test(-reach, reach)
    assert result.certified
    P = 0.5 * (result.P[0] + result.P[0].T)                   # independent re-check: one P for both modes
    assert np.linalg.eigvalsh(P).min() > 0
    for A in test.modes.vertices(-reach, reach):
        assert np.linalg.eigvalsh(P - A.T @ P @ A).min() > 0


def test_certified_interval_refuses_what_is_not_a_predictive_design():
    from repswitch.design import ControllerDesign
    from repswitch.predictive.closedloop import certified_interval

    for design in (ControllerDesign.paper(15), MODEL):
        with pytest.raises(ValueError, match=f"design must be a PredictiveDesign .*got {type(design).__name__}"):
            certified_interval(design)
