"""The switching law's detector (:mod:`repswitch.switching`): its window's smallest admissible N
(``2 d - 1``), and its noise level equal to the direct convolution of the window with the
learning signal's impulse response, computed without an O(N^2) cost at long periods; the memory gate: a push,
held or released, sent to the model and not to the plant (E = -(1 - Q z^-N) D whatever the switch), the block
and sample simulators agreeing on it, and the modes it adds."""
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


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize("model", [STAGE, LAG, endoscope_axis(0.04)], ids=["stage", "lag", "endoscope"])
@pytest.mark.parametrize("q", [unit_q(), paper_q()], ids=["unit", "paper"])
def test_the_memory_gate_neither_repeats_nor_echoes_a_push(model, q):
    from scipy.signal import lfilter

    prc = RepetitiveController(model, 50, q)
    for release in (None, 0.25, 1.0, 3.0):
        ex, sw, sw0 = _push_excess(model, q, EVENT_LAW, release)
        assert np.abs(ex).max() <= 0.02 * PUSH          # the goal: <= 2 % of the push
        # E does not depend on the switch: E = -(1 - Q z^-N) D for the exact model
        push = sw.d - sw0.d
        e_push = -lfilter(prc.memory_polynomial(), [1.0], push)
        assert np.abs((sw.e - sw0.e) - e_push).max() < 1e-8 * PUSH
        # the plant's share of the PRC, Ur - Ue = U - Uc, is the push-free run's (the push went to the
        # model) but at the closed samples before the closing is an event (|S| > event_level sigma),
        # where it repeats itself
        share, share0 = sw.u - sw.uc, sw0.u - sw0.uc
        frozen, in_event = np.zeros(share.size, bool), False
        for k, (c, s) in enumerate(zip(sw.switch, np.abs(sw.detector))):
            in_event = bool(c) and (in_event or s > sw.settings["event_level"] * sw.settings["sigma"])
            frozen[k] = bool(c) and not in_event
        assert np.abs(share - share0)[~frozen].max() < 1e-6 * np.abs(share0).max()
        assert 0 < frozen.sum() < 0.2 * sw.switch.sum()
    ex_paper, _, _ = _push_excess(model, q, PAPER_LAW, 1.0)
    assert ex_paper.max() > 5.0                         # the paper's law replays the released push
    assert sw0.switch.sum() == 0                        # no closing without a push
    _, _, paper0 = _push_excess(model, q, PAPER_LAW, None)
    tail = slice(-4 * 50, None)                         # the periodic residual is the paper law's
    assert np.abs(sw0.error[tail] - paper0.error[tail]).max() < 1e-9


@pytest.mark.parametrize("model", [STAGE, endoscope_axis(0.04)], ids=["stage", "endoscope"])
def test_memory_gate_keeps_the_papers_residual_under_noise_and_model_error(model):
    # 1 px noise, pushes released and held (to the end), delta in {0, +-0.3}: the RMS error over the last
    # 10 periods within 10 % of the paper's law's; with the hand-over pushed beyond the run, the held push
    # stays with C alone (on the stage, a stable plant, C = 2 leaves S(1) Dp = 7.3 px of it)
    N = 20
    T = N * model.Ts
    sc = Scenario("noise", Ts=model.Ts, duration=40 * T, period=T, t_on=2 * T, amplitude=100.0, noise_std=1.0,
                  seed=3, disturbance_steps=((10.3 * T, 20.0), (10.55 * T, -20.0), (15.3 * T, 20.0)))
    des = ControllerDesign(model, N, paper_q(), C=2.0, Cref=2.0)
    deltas = np.array([0.0, 0.3, -0.3])

    def rms_end(law):
        r = simulate("switching", sc, replace(des, switching=law), delta=deltas)
        return np.sqrt(np.mean(r.error[:, -10 * N:] ** 2, axis=1))

    paper = rms_end(SwitchingLaw(des.sigma))
    assert np.all(rms_end(SwitchingLaw(des.sigma, "event", "memory")) <= 1.1 * paper)
    if model is STAGE:
        assert rms_end(SwitchingLaw(des.sigma, "event", "memory", handover=100))[0] > 1.5 * paper[0]


def test_event_hold_bridges_the_sign_change_of_s_and_is_cut_at_max_closed():
    s = [0.0] * 5 + [5.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0] + [5.0] * 9 + [0.0]
    law = SwitchingLaw(1.0, hold="event", max_closed=20, reopen_delay=2, event_level=3.0)
    run = law.runner(2)
    # armed at the 5th sample (> 2 N active, |S| <= 1); a gap of 2 below sigma is bridged, 3 reopen
    assert [run.step(v) for v in s] == [False] * 5 + [True] * 6 + [False] * 2 + [True] * 10
    run = replace(law, max_closed=6).runner(2)
    # cut after 6 closed samples, then open while |S| > sigma
    assert [run.step(v) for v in s] == [False] * 5 + [True] * 6 + [False] * 2 + [True] * 6 + [False] * 4
    # a closing that is no event (|S| never above event_level sigma = 3) is not bridged
    low = [2.0 if v else 0.0 for v in s]
    run = law.runner(2)
    assert [run.step(v) for v in low] == [False] * 5 + [True, False, False, True] + [False] * 4 + [True] * 9 + [False]
    assert law.reopen_samples(50) == 2 and SwitchingLaw(1.0, "event").reopen_samples(51) == 25
    with pytest.raises(ValueError, match="reopen_delay"):
        SwitchingLaw(1.0, "event", reopen_delay=-1)
    for bad in (dict(event_level=0.5), dict(handover=0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SwitchingLaw(1.0, "event", "memory", **bad)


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
    from repswitch.robustness.shared import shared_subspace

    for model, N, q in ((STAGE, 20, unit_q()), (STAGE, 12, paper_q()), (endoscope_axis(), 15, paper_q())):
        prc = RepetitiveController(model, N, q)
        paper = [switched_loop(prc, 2.0, 0.1, m) for m in (1, 2)]
        gated = [switched_loop(prc, 2.0, 0.1, m, gate="memory") for m in (1, 2)]
        # mode 1: the paper's transfer functions (R, D -> Yd, E)
        for z in np.exp(1j * np.array([0.1, 0.7, 2.0])):
            assert np.allclose(gated[0](z), paper[0](z), rtol=1e-8, atol=1e-10)
        # and its eigenvalues on the circle are the roots of M on the circle (the event memory's)
        memory = prc.gated_tf()[2]
        roots = np.roots(memory)
        on_circle = roots[np.abs(np.abs(roots) - 1) < 1e-9]
        eig1 = np.linalg.eigvals(gated[0].A)
        assert np.sum(np.abs(np.abs(eig1) - 1) < 1e-7) == on_circle.size
        assert spectral_radius(gated[0].A) == pytest.approx(max(spectral_radius(paper[0].A),
                                                                np.abs(roots).max()), rel=1e-9)
        # mode 2: the N-th roots of unity (the reference repeats Rd[k - N]), the roots of M and of G's
        # denominator (the zeros of the model); every other eigenvalue strictly inside the circle
        rest = list(np.linalg.eigvals(gated[1].A))
        unity = np.exp(2j * np.pi * np.arange(N) / N)
        for r in [*unity, *roots, *np.roots(prc.gated_tf()[1])]:
            i = int(np.argmin(np.abs(np.array(rest) - r)))
            assert abs(rest.pop(i) - r) < 1e-6
        assert np.abs(rest).max() < 0.9
        # the roots of M on the circle span a subspace both modes share and act on alike, distinct
        shared = shared_subspace(gated[0].A, gated[1].A)
        assert shared.V.shape[1] == on_circle.size and shared.residual < 1e-12
        assert np.allclose(np.sort_complex(shared.eigenvalues), np.sort_complex(on_circle), atol=1e-7)
        assert on_circle.size < 2 or shared.separation > 1e-3
