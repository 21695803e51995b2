"""The PRC (2), its minimal realisation and the per-sample law (10)."""
import numpy as np
import pytest
from scipy import signal

from repswitch.design import ControllerDesign
from repswitch.closedloop import prc_loop, spectral_radius, switched_loop
from repswitch.filters import ZeroPhaseFIR, paper_q, unit_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.scenarios import Scenario
from repswitch.schemes import simulate


def _direct_cr(prc, w):
    """Cr = P̂^-1 Q z^-N / (1 - Q z^-N) evaluated from its definition (no cancellation)."""
    z = np.exp(1j * w)
    qz = prc.q.frequency_response(w)
    return (1.0 / prc.model.frequency_response(w / prc.Ts)) * qz * z**-prc.N / (1 - qz * z**-prc.N)


@pytest.mark.parametrize("N", [15, 125])
def test_minimal_cr_equals_the_definition_off_the_harmonics(N):
    prc = RepetitiveController(endoscope_axis(), N, paper_q())
    w = (np.arange(1, 40) + 0.37) * 2 * np.pi / N / 3  # avoid the harmonics 2 pi k / N
    assert np.allclose(prc.frequency_response(w / prc.Ts), _direct_cr(prc, w), rtol=1e-9)
    num, den = prc.repetitive_tf()
    # one factor 1 - z^-1 divided out: order N + m - 1, no pole at z = 1
    Ar, Br, Cr, Dr = prc.repetitive_ss()
    assert Ar.shape == (N + 2, N + 2)
    assert abs(np.polyval(den[::-1], 1.0)) > 0.1
    assert np.min(np.abs(np.linalg.eigvals(Ar) - 1.0)) > 1e-3


def test_law_10_has_the_impulse_response_of_the_minimal_cr():
    prc = RepetitiveController(endoscope_axis(), 15, paper_q())
    num, den = prc.repetitive_tf()
    lnum, _ = prc.learning_tf()
    n = 400
    imp = np.zeros(n)
    imp[0] = 1.0
    law = prc.law()
    ur, url = np.array([law.step(x) for x in imp]).T
    assert np.allclose(ur, signal.lfilter(num, den, imp), atol=1e-9)
    assert np.allclose(url, signal.lfilter(lnum, [1.0], imp), atol=1e-12)
    # repetition: Ur[k] = Q Ur[k-N] + Url[k]
    q = prc.q.causal_taps
    rep = np.array([sum(q[j] * ur[k - prc.N + 3 - j] for j in range(7) if k - prc.N + 3 - j >= 0) for k in range(n)])
    assert np.allclose(ur, rep + url, atol=1e-12)


def test_q1_exact_model_cancels_a_periodic_disturbance_after_one_period(prc_unit125):
    sc = Scenario("periodic", duration=40.0, t_on=5.0)
    res = simulate("prc", sc, ControllerDesign.paper(125, q=unit_q()), delta=0.0)
    k0 = sc.k_on + sc.N + prc_unit125.model.d
    assert np.max(np.abs(res.error[k0:])) < 1e-9
    assert np.max(np.abs(res.error[sc.k_on: sc.k_on + sc.N])) > 50  # not cancelled during the first period


def test_paper_q_residual_decays(prc125):
    sc = Scenario("periodic", duration=60.0, t_on=5.0)
    res = simulate("prc", sc, ControllerDesign.paper(125), delta=0.3)
    peaks = [res.peak_error(t, t + 5) for t in np.arange(10, 60, 5)]
    assert all(b < a for a, b in zip(peaks[:4], peaks[1:5]))  # decreasing while converging
    assert peaks[-1] < 0.01 * peaks[0]


@pytest.mark.parametrize("N", [15, 125])
@pytest.mark.parametrize("delta", [-0.9, -0.5, -0.1, 0.2, 0.6, 0.95])
def test_prc_alone_pole_radius_is_delta_to_the_1_over_N(N, delta):
    prc = RepetitiveController(endoscope_axis(), N, unit_q())
    eig = np.linalg.eigvals(np.asarray(prc_loop(prc, delta).A))
    assert np.max(np.abs(eig)) == pytest.approx(abs(delta) ** (1 / N), abs=1e-9)
    # the N poles z^N = -delta (5), the others at the origin
    big = eig[np.abs(eig) > 1e-3]
    assert big.size == N and np.allclose(big**N, -delta, atol=1e-8)


@pytest.mark.parametrize("delta", [-1.3, 1.05, 2.0])
def test_prc_alone_is_unstable_outside_the_unit_interval(delta):
    prc = RepetitiveController(endoscope_axis(), 125, unit_q())
    assert spectral_radius(prc_loop(prc, delta).A) > 1.0
    res = simulate("prc", Scenario("p", duration=60.0), ControllerDesign(prc.model, prc.N, prc.q), delta=delta)
    # Q = 1, exact shape: the error is multiplied by -delta every period (5)
    assert res.peak_error(55, 60) / res.peak_error(50, 55) == pytest.approx(abs(delta), rel=1e-6)


@pytest.mark.parametrize("q", [unit_q(), paper_q()], ids=["Q=1", "paper Q"])
@pytest.mark.parametrize("delta", [-0.3, 0.0, 0.3])
def test_no_closed_loop_eigenvalue_at_one(q, delta):
    prc = RepetitiveController(endoscope_axis(), 15, q)
    loops = [prc_loop(prc, delta)] + [switched_loop(prc, 4.0, delta, m) for m in (1, 2)]
    for loop in loops:
        assert np.min(np.abs(np.linalg.eigvals(np.asarray(loop.A)) - 1.0)) > 1e-3


def test_n_too_small_for_q_and_delay():
    with pytest.raises(ValueError, match=r"N must be >= m \+ d = 3 \+ 4 = 7"):
        RepetitiveController(endoscope_axis(), 6, paper_q())
    RepetitiveController(endoscope_axis(), 7, paper_q())


def test_non_minimum_phase_or_unstable_model_is_rejected():
    nmp = DiscretePlant(b=[1.0, -2.0], a=[1.0, -1.0], d=1, Ts=0.04)
    with pytest.raises(ValueError, match="minimum phase"):
        RepetitiveController(nmp, 125)
    unstable = DiscretePlant(b=[1.0], a=[1.0, -1.2], d=1, Ts=0.04)
    with pytest.raises(ValueError, match="stable or have integral effect"):
        RepetitiveController(unstable, 125)


def test_q_with_dc_gain_not_one_warns():
    with pytest.warns(UserWarning, match="exact cancellation"):
        RepetitiveController(endoscope_axis(), 125, ZeroPhaseFIR([0.2, 0.5, 0.2]))


def test_stable_non_integral_model_and_dynamic_numerator():
    model = DiscretePlant(b=[0.5, 0.25], a=[1.0, -0.8], d=2, Ts=0.04)
    prc = RepetitiveController(model, 50, paper_q())
    sc = Scenario("p", duration=30.0, t_on=2.0, period=2.0)
    res = simulate("prc", sc, ControllerDesign(prc.model, prc.N, prc.q, C=0.2, Cref=0.2))
    assert res.peak_error(25, 30) < 0.02 * res.peak_error(2, 4)


@pytest.mark.parametrize("model", [DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01), endoscope_axis()],
                         ids=["stage", "endoscope"])
def test_gated_law_keeps_an_events_learning_until_the_handover_and_forgets_any_other_closing(model):
    N, handover = 12, 2
    prc = RepetitiveController(model, N, paper_q())
    gnum, gden, memory = prc.gated_tf()
    n = 12 * N
    e = np.random.default_rng(4).normal(size=n)
    closed = np.zeros(n, bool)
    closed[3 * N: 3 * N + 7] = True                     # a closing shorter than N: Rd[k - N] = Ed[k - N]
    ed = np.r_[np.zeros(prc.learning_delay), e][:n]
    plain = prc.law()
    ur_ref, _ = np.array([plain.step(v) for v in e]).T
    end = 3 * N + 7
    for s_level, kept in ((5.0, True), (0.5, False)):
        # an event from its first sample: X = Ed - Rd; no event: X = Ed (Ur - Ue repeats itself)
        x = closed * (ed - np.r_[np.zeros(N), ed][:n]) if kept else closed * ed
        ue_ref = signal.lfilter([1.0], memory, signal.lfilter(gnum, gden, x))   # Ue = G X / M
        law = prc.law("memory", event_threshold=1.0, handover=handover)
        ur, _, ue = np.array([law.step(v, c, s_level) for v, c in zip(e, closed)]).T
        assert np.allclose(ur, ur_ref, atol=1e-12)       # (10) runs whatever the switch
        assert np.allclose(ue[:end], ue_ref[:end], atol=1e-9)
        if kept:        # an event (|S| > threshold): G X / M until handover periods after its closing
            assert np.allclose(ue[end: end + handover * N], ue_ref[end: end + handover * N], atol=1e-9)
            assert np.abs(ue_ref[end: end + handover * N]).max() > 0.1
            assert np.abs(ue[end + handover * N + 1:]).max() == 0.0
        else:           # any other closing: removed at its end, Ur - Ue is (10) again
            assert np.abs(ue[end:]).max() == 0.0
