"""Closed-loop state space of both switch modes (Figs. 9-10) against python-control and the simulator."""
import control
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.closedloop import mode_matrices, spectral_radius, switched_loop
from repswitch.filters import paper_q
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.scenarios import Scenario
from repswitch.schemes import simulate
from repswitch.switching import FixedMode

Ts = 0.04


def _tf_z(num_zinv, den_zinv):
    """python-control TF from polynomials in z^-1 (both padded to the same length)."""
    n = max(len(num_zinv), len(den_zinv))
    num = np.zeros(n)
    den = np.zeros(n)
    num[: len(num_zinv)] = num_zinv
    den[: len(den_zinv)] = den_zinv
    return control.tf(num, den, Ts)


def _freq(sys, z, i, j):
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    return np.array([(C[i] @ np.linalg.solve(zk * np.eye(n) - A, B[:, j]) + D[i, j]) for zk in z])


@pytest.fixture
def prc15():
    return RepetitiveController(endoscope_axis(), 15, paper_q())


@pytest.fixture
def zgrid():
    w = np.linspace(0.013, 3.1, 61)  # rad/sample, off the harmonics 2 pi k / 15
    return np.exp(1j * w)


def test_eq9_at_delta_zero_against_python_control(prc15, zgrid):
    P = endoscope_axis().to_tf()
    Cr = _tf_z(*prc15.repetitive_tf())
    C = control.tf(4.0, 1, Ts)
    d_to_y = control.feedback(1, P * C) * control.feedback(1, P * Cr)      # 1/((1+PC)(1+PCr))
    yth_to_y = control.feedback(P * C, 1)                                  # PC/(1+PC)
    loop = switched_loop(prc15, 4.0, 0.0, mode=1)
    assert np.allclose(_freq(loop, zgrid, 0, 1), np.squeeze(d_to_y(zgrid)), rtol=1e-8, atol=1e-10)
    assert np.allclose(_freq(loop, zgrid, 0, 0), np.squeeze(yth_to_y(zgrid)), rtol=1e-8, atol=1e-10)


def test_eq8_with_a_gain_error(prc15, zgrid):
    delta = 0.3
    Ph = endoscope_axis().to_tf()
    P = (1 + delta) * Ph
    Cr = _tf_z(*prc15.repetitive_tf())
    C = control.tf(4.0, 1, Ts)
    den = 1 + P * C + P * Cr + P * Cr * Ph * C
    loop = switched_loop(prc15, 4.0, delta, mode=1)
    assert np.allclose(_freq(loop, zgrid, 0, 1), np.squeeze((1 / den)(zgrid)), rtol=1e-7)
    assert np.allclose(_freq(loop, zgrid, 0, 0), np.squeeze(((P * C + P * Cr * Ph * C) / den)(zgrid)), rtol=1e-7)


def test_mode_matrices_are_the_loops_A_and_affine_in_delta():
    A1, A2 = mode_matrices(ControllerDesign.paper(15, 4.0), 0.2)
    assert A1.shape == A2.shape == (40, 40)
    assert not np.allclose(A1, A2)
    a = [mode_matrices(ControllerDesign.paper(15, 4.0), d) for d in (-0.3, 0.0, 0.3)]
    for m in (0, 1):
        assert np.allclose(a[0][m] + a[2][m], 2 * a[1][m], atol=1e-12)
    assert spectral_radius(A1) < 1 and spectral_radius(A2) < 1


def _scenario(N, duration=60.0):
    return Scenario("agreement", period=N * Ts, duration=duration, t_on=0.0,
                    reference_steps=((10.0, 50.0),), disturbance_steps=((31.0, -40.0),))


def _run_state_space(loop, r, d):
    A, B, C, D = (np.asarray(m) for m in (loop.A, loop.B, loop.C, loop.D))
    x = np.zeros(A.shape[0])
    y = np.empty((2, r.size))
    for k in range(r.size):
        w = np.array([r[k], d[k]])
        y[:, k] = C @ x + D @ w
        x = A @ x + B @ w
    return y


@pytest.mark.parametrize("N", [15, 125])
@pytest.mark.parametrize("delta", [-0.3, 0.3])
@pytest.mark.parametrize("mode", [1, 2])
def test_state_space_modes_agree_with_the_simulator(N, delta, mode):
    prc = RepetitiveController(endoscope_axis(), N, paper_q())
    sim = simulate("switching", _scenario(N), ControllerDesign(prc.model, N, prc.q, switching=FixedMode(mode)),
                   delta=delta)
    assert np.all(sim.switch == (mode == 2))
    # the state space has R where the simulator has Yth (Figs. 9-10: no feedforward model)
    y = _run_state_space(switched_loop(prc, 4.0, delta, mode), sim.yth, sim.d)
    assert np.max(np.abs(y[0] - sim.y)) < 1e-9
    assert np.max(np.abs(y[1] - (sim.yth - sim.y))) < 1e-9
    assert np.max(np.abs(sim.y)) > 50  # a non-trivial run


@pytest.mark.parametrize("mode", [1, 2])
def test_forced_response_agrees_with_the_simulator_at_N15(mode):
    prc = RepetitiveController(endoscope_axis(), 15, paper_q())
    sim = simulate("switching", _scenario(15, 30.0), ControllerDesign(prc.model, 15, prc.q, switching=FixedMode(mode)),
                   delta=0.3)
    loop = switched_loop(prc, 4.0, 0.3, mode)
    resp = control.forced_response(loop, T=sim.t, U=np.vstack([sim.yth, sim.d]))
    assert np.max(np.abs(resp.outputs[0] - sim.y)) < 1e-9


def test_dynamic_controller_is_interconnected():
    prc = RepetitiveController(endoscope_axis(), 15, paper_q())
    C = control.tf([3.0, -2.4], [1.0, -0.5], Ts)  # a lead-lag C(z)
    design = ControllerDesign(prc.model, 15, prc.q, C=C, switching=FixedMode(1))
    sim = simulate("switching", _scenario(15, 30.0), design, delta=-0.2)
    loop = switched_loop(prc, C, -0.2, 1)
    assert loop.nstates == 41
    y = _run_state_space(loop, sim.yth, sim.d)
    assert np.max(np.abs(y[0] - sim.y)) < 1e-9


def test_bad_mode_and_controller():
    prc = RepetitiveController(endoscope_axis(), 15, paper_q())
    with pytest.raises(ValueError, match="mode"):
        switched_loop(prc, 4.0, 0.0, 3)
    with pytest.raises(ValueError, match="C must be"):
        switched_loop(prc, "four", 0.0, 1)
    with pytest.raises(ValueError, match="delta"):
        mode_matrices(ControllerDesign.paper(15, 4.0), float("nan"))


@pytest.mark.parametrize("gate", ["action", "memory"])
@pytest.mark.parametrize("mode", [1, 2])
def test_exported_controller_matches_the_simulator_sample_for_sample(gate, mode):
    from dataclasses import replace

    from repswitch.plants import DiscretePlant
    from repswitch.switching import SwitchingLaw

    stage = DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01)
    for model, C, Cref in ((endoscope_axis(), 4.0, 4.0),
                           (stage, control.tf([2.0, -1.8], [1, -1], 0.01), control.tf([1.5, 0.3], [1, -0.2], 0.01))):
        design = ControllerDesign(model, 20, q=paper_q(), C=C, Cref=Cref)
        design = replace(design, switching=SwitchingLaw(1.0, gate=gate))
        T = 20 * model.Ts
        sc = Scenario("export", Ts=model.Ts, duration=8 * T, period=T, t_on=0.0, amplitude=30.0,
                      reference_steps=((2.3 * T, 10.0),), disturbance_steps=((4.6 * T, 5.0),), noise_std=0.3)
        run = simulate("switching", sc, replace(design, switching=FixedMode(mode, gate)), method="sample")
        K = design.controller_ss(mode)
        assert K.ninputs == 2 and K.noutputs == 2 and K.dt == model.Ts
        out = control.forced_response(K, U=np.vstack([run.r, run.y])).outputs
        assert np.abs(out[0] - run.u).max() < 1e-9 * np.abs(run.u).max()
        assert np.abs(out[1] - run.e).max() < 1e-9 * max(1.0, np.abs(run.e).max())
