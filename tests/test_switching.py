"""The switching law's detector (:mod:`repswitch.switching`): its window's smallest admissible N
(``2 d - 1``), and its noise level equal to the direct convolution of the window with the
learning signal's impulse response, computed without an O(N^2) cost at long periods; the memory gate: a released push kept out of the
PRC's memory, the block and sample simulators agreeing on it, and the modes it adds."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q, unit_q
from repswitch.metrics import push_excess
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.scenarios import Scenario
from repswitch.schemes import simulate, simulate_signals
from repswitch.switching import SwitchingLaw, detector_noise_level, detector_window


def test_detector_window_states_its_smallest_n():
    assert detector_window(7, 4)[0] == 0 and detector_window(8, 4)[0] == 0 and detector_window(9, 4)[0] == 1
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7 .* got N = 6 with d = 4"):
        detector_window(6, 4)
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7"):
        simulate_signals("prc", ControllerDesign(endoscope_axis(), 6, q=unit_q()), np.zeros(50), np.zeros(50))


def test_detector_noise_level_is_the_direct_convolution_and_scales_to_long_periods():
    for N in (7, 15, 125):
        prc = RepetitiveController(endoscope_axis(), N, paper_q())
        lags = detector_window(N, prc.model.d)
        w = np.zeros(lags[-1] + 1)
        w[lags] = 1.0
        s = np.zeros(N + prc.q.m + 1)
        s[0] = 1.0
        s[N - prc.q.m:] -= prc.q.causal_taps
        assert detector_noise_level(prc) == pytest.approx(np.linalg.norm(np.convolve(w, s)), rel=1e-13)
    big = RepetitiveController(endoscope_axis(), 2_000_000, paper_q())   # O(N^2) before: hours
    assert np.isfinite(detector_noise_level(big))


STAGE = DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01)
LAG = DiscretePlant(b=[0.1], a=[1, -0.9], d=1, Ts=0.01)
PUSH = 20.0


def _push_excess(model, q, law, release):
    """Excess (px) over C alone of the push's effect in the periods +1 and +2 after it ends
    (:func:`repswitch.metrics.push_excess`, as ``benchmarks/push_echo.py``), and the runs with and
    without the push."""
    N, Ts = 50, model.Ts
    T = N * Ts
    steps = ((10.3 * T, PUSH),) if release is None else ((10.3 * T, PUSH), ((10.3 + release) * T, -PUSH))
    sc = Scenario("push", Ts=Ts, duration=16 * T, period=T, t_on=2 * T, amplitude=100.0, disturbance_steps=steps)
    sc0 = replace(sc, disturbance_steps=())
    des = ControllerDesign(model=model, N=N, q=q, C=2.0, Cref=2.0)
    des = replace(des, switching=replace(law, sigma=des.sigma))
    sw, sw0 = simulate("switching", sc, des), simulate("switching", sc0, des)
    ca, ca0 = (simulate("feedback", replace(s, t_on=1e9), des) for s in (sc, sc0))
    ex = push_excess(sw.t, sw.error - sw0.error, ca.error - ca0.error, (10.3 + (release or 0.0)) * T, T)
    return np.array(ex), sw, sw0


PAPER_LAW = SwitchingLaw(1.0)
EVENT_LAW = SwitchingLaw(1.0, hold="event", gate="memory")


@pytest.mark.parametrize("model", [STAGE, LAG, endoscope_axis(0.04)], ids=["stage", "lag", "endoscope"])
def test_the_memory_gate_neither_repeats_nor_echoes_a_push(model):
    for release in (0.5, 1.0):
        ex_paper, _, _ = _push_excess(model, unit_q(), PAPER_LAW, release)
        assert ex_paper.max() > 10.0                    # the paper's law replays the released push
        ex, sw, sw0 = _push_excess(model, unit_q(), EVENT_LAW, release)
        assert np.abs(ex).max() <= 0.02 * PUSH          # the goal: <= 2 % of the push
        # the analytic reason: the switch was closed over every sample of the push the PRC reads, it
        # learnt none of them, so its action is the push-free run's
        assert np.abs(sw.ur - sw0.ur).max() < 1e-9 * np.abs(sw0.ur).max()
        ex_q, _, _ = _push_excess(model, paper_q(), EVENT_LAW, release)
        assert np.abs(ex_q).max() <= 0.025 * PUSH       # Q's taps read 3 samples past the closed window
    ex_held, _, sw0 = _push_excess(model, paper_q(), EVENT_LAW, None)
    assert np.abs(ex_held).max() <= 0.02 * PUSH and sw0.switch.sum() == 0   # no closing without a push
    _, _, paper0 = _push_excess(model, paper_q(), PAPER_LAW, None)
    tail = slice(-4 * 50, None)                         # the periodic residual is the paper law's
    assert np.sqrt(np.mean(sw0.error[tail] ** 2)) == pytest.approx(np.sqrt(np.mean(paper0.error[tail] ** 2)), rel=1e-9)


@pytest.mark.parametrize("q", [unit_q(), paper_q()], ids=["unit", "paper"])
def test_memory_gate_block_and_sample_simulators_agree(q):
    import control

    for model, C in ((STAGE, 2.0), (endoscope_axis(0.04), control.tf([2.0, -1.8], [1, -1], 0.04))):
        T = 50 * model.Ts
        sc = Scenario("push", Ts=model.Ts, duration=14 * T, period=T, t_on=2 * T, amplitude=100.0,
                      disturbance_steps=((6.3 * T, 20.0), (6.8 * T, -20.0), (9.1 * T, 20.0)), noise_std=0.5)
        des = ControllerDesign(model=model, N=50, q=q, C=C, Cref=2.0)
        for law in (SwitchingLaw(des.sigma, gate="memory"), SwitchingLaw(des.sigma, "event", "memory", max_closed=80)):
            des = replace(des, switching=law)
            a = simulate("switching", sc, des, method="sample")
            b = simulate("switching", sc, des, method="block", delta=np.array([0.0, 0.3])).select(0)
            assert a.switch.sum() >= 50
            for c in ("y", "ur", "url", "u", "switch"):
                assert np.abs(getattr(a, c) - getattr(b, c)).max() < 1e-9 * max(1.0, np.abs(getattr(a, c)).max())


def test_memory_gate_modes():
    from repswitch.closedloop import spectral_radius, switched_loop

    for model, N, q in ((STAGE, 20, unit_q()), (endoscope_axis(), 15, paper_q())):
        prc = RepetitiveController(model, N, q)
        paper = [switched_loop(prc, 2.0, 0.1, m) for m in (1, 2)]
        gated = [switched_loop(prc, 2.0, 0.1, m, gate="memory") for m in (1, 2)]
        # mode 1: the paper's transfer functions (R, D -> Yd, E)
        for z in np.exp(1j * np.array([0.1, 0.7, 2.0])):
            assert np.allclose(gated[0](z), paper[0](z), rtol=1e-8, atol=1e-10)
        assert spectral_radius(gated[0].A) == pytest.approx(spectral_radius(paper[0].A), rel=1e-9)
        # mode 2: the memory repeats Ur[k - N]: the N-th roots of unity are eigenvalues
        eig2 = np.linalg.eigvals(gated[1].A)
        roots = np.exp(2j * np.pi * np.arange(N) / N)
        assert max(np.min(np.abs(eig2 - r)) for r in roots) < 1e-6
        assert spectral_radius(paper[1].A) < 1.0 == pytest.approx(spectral_radius(gated[1].A), abs=1e-9)
