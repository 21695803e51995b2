"""The predictive scheme (:mod:`repswitch.predictive.controller`): with the period memory it is the paper's
PRC + C (on the endoscope axis, a stable stage and a double integrator), with no predictor C alone; on
every plant in scope a periodic disturbance is cancelled; one run and a batch share one step, a batch
row is its own run whatever the switch; bad input to the scheme and its parts refused with a clear
message, the plants and predictors out of scope by name."""
import control
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.loop import close_loop, close_loop_batch
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.predictive.predictors import FeedbackBound, PeriodMemory, RLSPredictor, ZeroPredictor, make_predictor
from repswitch.predictive.controller import PredictiveBatch, PredictiveController, simulate_predictive
from repswitch.filters import unit_q
from repswitch.predictive.predictors import HarmonicKalman
from repswitch.schemes import simulate_signals
from repswitch.switching import FixedMode

Ts = 0.04
MODEL = endoscope_axis()
#: A stable second-order motion stage (no integrator), 100 Hz, and a stabilising gain.
STAGE = DiscretePlant([0.02, 0.015], [1.0, -1.6, 0.64], 2, 0.01)
C_STAGE = 2.0
#: A minimum-phase double integrator (zero at -2/3), 100 Hz, and a stabilising lead controller.
DOUBLE = DiscretePlant([0.006, 0.004], [1.0, -2.0, 1.0], 2, 0.01)
C_DOUBLE = control.tf([20.0, -18.0], [1.0, -0.2], 0.01)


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


@pytest.mark.parametrize("model, C", [(STAGE, C_STAGE), (DOUBLE, C_DOUBLE)], ids=["stable", "double-integrator"])
def test_with_the_period_memory_the_scheme_is_the_prc_plus_c_on_other_plants(model, C):
    n = 1500
    t = np.arange(n) * model.Ts
    d = 5 * np.sin(2 * np.pi * t / 0.5) + 2.0 * (t > 6) + 3.0
    r = 1.0 * (t > 4)
    noise = np.random.default_rng(2).normal(0, 0.05, n)
    res = simulate_predictive(PredictiveController(model, PeriodMemory(50, model.d), C, C), r, d, noise=noise,
                              delta=0.2)
    ref = simulate_signals("feedback", ControllerDesign(model, 50, C=C, Cref=C), r, d, noise=noise, delta=0.2,
                           k_on=0, method="sample")
    assert np.max(np.abs(ref.y)) > 3
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=1e-9)


@pytest.mark.parametrize("model, C, name, q, bound", [
    (STAGE, C_STAGE, "memory", unit_q(), 1e-9),          # exact model, Q = 1: exact cancellation
    (DOUBLE, C_DOUBLE, "memory", unit_q(), 1e-9),
    (DOUBLE, C_DOUBLE, "rls+memory", None, 1e-2),
], ids=["stable-memory", "double-memory", "double-rls+memory"])
def test_a_periodic_disturbance_is_cancelled_on_every_plant_in_scope(model, C, name, q, bound):
    n, N = 3000, 50
    t = np.arange(n) * model.Ts
    d = 5 * np.sin(2 * np.pi * t / 0.5) + 2 * np.sin(4 * np.pi * t / 0.5 + 1.0) + 3.0
    pred = make_predictor(name, model.d, N=N, q=q, loop=(model, C), **({"Ts": model.Ts} if "rls" in name else {}))
    res = simulate_predictive(PredictiveController(model, pred, C, C), np.zeros(n), d)
    alone = simulate_predictive(PredictiveController(model, ZeroPredictor(model.d), C, C), np.zeros(n), d)
    last = slice(n - 5 * N, n)
    rms = lambda x: np.sqrt(np.mean(x[last] ** 2))     # noqa: E731
    assert rms(alone.y) > 2.0                            # C alone leaves the disturbance
    assert rms(res.y) < bound * rms(alone.y)


def test_with_no_predictor_the_scheme_is_c_alone():
    r, d, noise = _signals()
    res = simulate_predictive(PredictiveController(MODEL, ZeroPredictor(4)), r, d, noise=noise, delta=0.2)
    ref = simulate_signals("feedback", ControllerDesign(MODEL, 125), r, d, noise=noise, delta=0.2, k_on=d.size,
                           method="sample")                # PRC never switched on
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-10)


# ------------------------------------------------------------------ bad input
def test_bad_input_is_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="horizon"):
        PredictiveController(MODEL, RLSPredictor(3))
    with pytest.raises(ValueError, match=r"stable or has integral effect .* 0 integrator\(s\) and the poles 1\.5 "):
        PredictiveController(DiscretePlant([1.0], [1.0, -1.5], 4, Ts), ZeroPredictor(4))       # unstable
    with pytest.raises(ValueError, match=r"1 integrator\(s\) and the poles -1 "):
        PredictiveController(DiscretePlant([1.0], [1.0, 0.0, -1.0], 4, Ts), ZeroPredictor(4))  # z = 1 and -1
    with pytest.raises(ValueError, match="minimum phase"):
        PredictiveController(DiscretePlant([1.0, 1.5], [1.0, -1.0], 4, Ts), ZeroPredictor(4))
    for pred in (RLSPredictor(2, Ts=0.01), HarmonicKalman(2, Ts=0.01)):
        with pytest.raises(ValueError, match=f"predictor {type(pred).__name__} learns from increments .* stable"):
            PredictiveController(STAGE, pred, C_STAGE)
    PredictiveController(STAGE, PeriodMemory(50, 2), C_STAGE)                                  # levels: fine
    with pytest.raises(ValueError, match="lags"):
        RLSPredictor(4, lags=(4, 2))
    with pytest.raises(ValueError, match=r"memory must be > Ts = 0.04 s \(a forgetting factor in \(0, 1\]\)"):
        RLSPredictor(4, memory=0.01)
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


# ------------------------------------------------------------------ one step for one run and a batch
def test_one_run_and_a_batch_share_one_step():
    assert PredictiveBatch.step is PredictiveController.step


@pytest.mark.parametrize("switching", [None, FixedMode(1), FixedMode(2), EventSwitch()])
def test_a_batch_row_is_its_own_run_whatever_the_switch(switching):
    n, k_on = 400, 60
    t = np.arange(n) * MODEL.Ts
    D = np.array([30 * np.sin(2 * np.pi * t / 2.0), 20 * np.sin(2 * np.pi * t / 2.0 + 1.0) + (t > 8) * 15.0])
    noise = np.random.default_rng(3).normal(0.0, 0.5, D.shape)

    def predictor():
        return make_predictor("rls", MODEL.d, loop=(MODEL, 4.0))

    batch = PredictiveBatch(MODEL, predictor(), switching=switching, size=2)
    rows = close_loop_batch(batch, MODEL, np.zeros(n), D, noise=noise, delta=[0.0, 0.2], pixel_size=1.0, k_on=k_on)
    for b in range(2):
        one = close_loop(PredictiveController(MODEL, predictor(), switching=switching), MODEL, np.zeros(n), D[b],
                         noise=noise[b], delta=[0.0, 0.2][b], pixel_size=1.0, k_on=k_on)
        for name in ("y", "u", "p_inc", "switch"):
            assert np.array_equal(np.asarray(rows[b][name], dtype=float), np.asarray(one[name], dtype=float)), name
    if switching == FixedMode(2):
        assert not np.asarray(rows[0]["switch"])[:k_on].any() and np.asarray(rows[0]["switch"])[k_on:].all()
