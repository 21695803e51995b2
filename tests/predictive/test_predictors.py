"""The predictors (:mod:`repswitch.predictive.predictors`): known processes recovered (an AR process by
RLS, the breathing frequency by the Kalman filter, the PRC by RLS with the memory regressor), the
feedback bound admitting the PRC and holding at every sample; their fast paths and batches give the
numbers of the plain algorithms, bit for bit.

:class:`RLSPredictor` (regressors of the learnt pair kept from ``h`` samples earlier, the
sensitivity weighting without ``scipy.signal.lfilter``'s per-call overhead, the bound's scale
with its strip distances precomputed) and :class:`HarmonicKalman` (the model of an ``omega``
computed once) against the straightforward code (``PlainRLS``, ``PlainKalman`` here, the
reference); :meth:`RLSPredictor.batch` and :meth:`HarmonicKalman.batch` against one run at a
time, row by row.

Equality is exact (``np.array_equal``): the same operations in the same order, so the same
floating-point numbers.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy import signal

from repswitch.closedloop import spectral_radius
from repswitch.io.recordings import load_breathing, recordings
from repswitch.plants import endoscope_axis
from repswitch.predictive.design import PredictiveDesign
from repswitch.predictive.controller import PredictiveController
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.predictive.predictors import FeedbackBound, HarmonicKalman, RLSPredictor, make_predictor, sensitivity
from repswitch.predictive.predictors.base import MAX_INCREMENT
from repswitch.studies.breathing import run, synthetic_breathing

Ts = 0.04
MODEL = endoscope_axis()


class PlainRLS(RLSPredictor):
    """The RLS predictor as first written: every product recomputed, ``lfilter``, the history shifted by
    concatenation (the bound's projection is checked on its own, :func:`test_projection_is_the_constrained_optimum`)."""

    def change(self, v, learn):
        D = self.commit_delay
        if self._seen == 0:
            self._learnt = []                           # the switch state of every sample
        self._learnt.append(learn)
        self._v = np.r_[v, self._v[:-1]]
        if not all(self._learnt[-(D + 1):]):            # closed at v[k - D] or since
            self._v[D] = self._expected(self._v[D + 1:])
        self._measured = self._measured + 1 if learn else 0
        self._seen += 1
        h, L = self.horizon, self._L
        if self._seen == 1:
            self._used = []                             # the regressors each prediction was made with
        if self._seen > L + h:
            # the regressors of the prediction made h samples ago (an increment committed as an event
            # sample since then does not change what that prediction was made from)
            pair = np.r_[self._used[-h], self._v[:h].sum()]
            if self.weight is not None:
                pair, self._zi = signal.lfilter(*self.weight, pair[:, None], axis=1, zi=self._zi)
                pair = pair[:, 0]
            if learn and self.adapt and self._measured >= self.clean:
                self._update(pair[:-1], float(pair[-1]))
        self._used.append(self._W @ np.cumsum(self._v[:L]))
        return float(self.theta_used @ self._used[-1])

    def _update(self, phi, target):
        Pphi = self.P @ phi
        gain = Pphi / (self.lam + phi @ Pphi)
        self.theta = self.theta + gain * (target - self.theta @ phi)
        self.P = (self.P - np.outer(gain, Pphi)) / self.lam
        self.P = 0.5 * (self.P + self.P.T)
        tr = np.trace(self.P)
        if tr > self.max_trace:
            self.P *= self.max_trace / tr
        dev = self.theta - self.theta0
        norm = np.linalg.norm(dev)
        if norm > self.radius:
            self.theta = self.theta0 + dev * (self.radius / norm)
        if self.bound is not None:
            self.theta_used, self.scale, self._active = self._project(self.theta, self.P, self._active)
        else:
            self.theta_used = self.theta
        self.updates += 1


class PlainKalman(HarmonicKalman):
    """The harmonic Kalman predictor as first written: ``Phi`` and ``H Phi^h`` rebuilt at every use."""

    def step(self, v, learn=True):
        n = 2 * self.harmonics
        Phi = self._phi(self.omega)
        xp = Phi @ self.x
        if not self.adapt:
            self.x = xp + self.K * (v - self._H @ xp) if learn else xp
            return float(self._horizon_row(self.omega) @ self.x)
        J = np.zeros((n + 1, n + 1))
        J[:n, :n] = Phi
        J[n, n] = 1.0
        for i in range(self.harmonics):
            c, s = np.cos((i + 1) * self.omega), np.sin((i + 1) * self.omega)
            dR = (i + 1) * self.rho * np.array([[-s, -c], [c, -s]])
            J[2 * i:2 * i + 2, n] = dR @ self.x[2 * i:2 * i + 2]
        P = J @ self.P @ J.T + self._Q
        if learn:
            Hf = np.r_[self._H, 0.0]
            PH = P @ Hf
            gain = PH / (Hf @ PH + self.r ** 2)
            state = np.r_[xp, self.omega] + gain * (v - self._H @ xp)
            self.P = P - np.outer(gain, PH)
            self.P = 0.5 * (self.P + self.P.T)
            self.x = state[:n]
            self.omega = float(np.clip(state[n], *self.omega_range))
            self.K = gain[:n]
        else:
            self.P = 0.5 * (P + P.T)
            self.x = xp
        return float(self._horizon_row(self.omega) @ self.x)


def _rls(kind, cls=RLSPredictor):
    """The predictor ``make_predictor(kind, 4, N=129, loop=(MODEL, 4.0))`` builds, as ``cls``."""
    return cls(4, period=129 if kind == "rls+memory" else None, weight=sensitivity(MODEL, 4.0),
               bound=FeedbackBound(MODEL, 4.0))


@pytest.mark.parametrize("kind", ["rls", "rls+memory"])
def test_rls_fast_path_is_the_plain_algorithm(kind, breathing_increments):
    v, learn = breathing_increments()
    fast, plain = _rls(kind), _rls(kind, PlainRLS)
    a = [fast.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    b = [plain.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    assert np.array_equal(a, b)
    assert np.array_equal(fast.theta, plain.theta) and np.array_equal(fast.P, plain.P)
    assert fast.scale == plain.scale and fast.updates == plain.updates > 1000


def test_bound_scaler_is_scale_of():
    bound = FeedbackBound(MODEL, 4.0)
    pred = make_predictor("rls+memory", 4, N=129, loop=(MODEL, 4.0))
    T0, R = pred._bound_T0, pred._bound_R
    scaler = bound.scaler(T0, R)
    rng = np.random.default_rng(2)
    thetas = [np.zeros(pred.order), pred.theta0] + [rng.normal(0, s, pred.order) for s in (0.01, 0.1, 1, 10) for _ in range(5)]
    for th in thetas:
        assert scaler(th) == bound.scale_of(T0, R @ th)
    assert np.array_equal(scaler.many(np.array(thetas)), [bound.scale_of(T0, R @ th) for th in thetas])
    with pytest.raises(ValueError, match="finite"):
        scaler(np.full(pred.order, np.nan))


def test_kalman_fast_path_is_the_plain_algorithm(breathing_increments):
    v, learn = breathing_increments()
    fast, plain = HarmonicKalman(4, period=5.0), PlainKalman(4, period=5.0)
    a = [fast.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    b = [plain.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    assert np.array_equal(a, b)
    assert np.array_equal(fast.P, plain.P) and fast.omega == plain.omega and np.array_equal(fast.x, plain.x)
    fast.adapt = plain.adapt = False                  # frozen: the cached model of omega is still its own
    a = [fast.step(float(x), bool(l)) for x, l in zip(v[0][:300], learn[0][:300])]
    b = [plain.step(float(x), bool(l)) for x, l in zip(v[0][:300], learn[0][:300])]
    assert np.array_equal(a, b)


@pytest.mark.parametrize("kind", ["rls", "rls+memory", "kalman"])
@pytest.mark.slow
def test_predictor_batch_is_each_run_alone(kind, breathing_increments):
    v, learn = breathing_increments(n=1500, runs=4, seed=1)
    make = (lambda: make_predictor("kalman", 4, N=129, Ts=0.04)) if kind == "kalman" else (lambda: _rls(kind))
    alone = []
    for i in range(v.shape[0]):
        p = make()
        alone.append([p.step(float(x), bool(l)) for x, l in zip(v[i], learn[i])])
    batch = make().batch(v.shape[0])
    together = np.array([batch.step(v[:, k], learn[:, k]) for k in range(v.shape[1])]).T
    assert np.array_equal(together, alone)


# ------------------------------------------------------------------ known processes
def test_rls_recovers_a_known_ar_process():
    a1, a2 = 0.6, -0.3                           # v[k+1] = a1 v[k] + a2 v[k-1] + e
    rng = np.random.default_rng(5)
    v = np.zeros(6000)
    for k in range(2, v.size):
        v[k] = a1 * v[k - 1] + a2 * v[k - 2] + rng.normal()
    p = RLSPredictor(1, lags=(0.04, 0.08), memory=math.inf)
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


# ------------------------------------------------------------------ robustness bound and certificate
def test_bound_admits_the_prc_and_keeps_every_snapshot_stable_in_its_interval(trained):
    bound = FeedbackBound(MODEL, 4.0)
    p = RLSPredictor(4, period=125)
    assert bound.scale(p._taps(p.theta0)) == 1.0                          # theta0 is the PRC
    p, _ = trained("rls")
    modes = PredictiveDesign(MODEL, p, 4.0).polytope()
    for delta in (-0.37, 0.37):                                           # inside [-0.4, 0.4] (1 - slack)
        assert spectral_radius(modes.at(delta)[0]) < 1.0


@pytest.mark.slow
def test_the_bound_holds_at_every_sample_on_a_fine_grid_and_for_long_memories():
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
        modes = PredictiveDesign(MODEL, p, 4.0).polytope()
        assert max(spectral_radius(a) for a in (modes.at(-0.4)[0], modes.at(0.4)[0])) < 1.0


# ------------------------------------------------------------------ settings in seconds, bad increments
def test_lags_and_memories_are_seconds_the_same_at_every_rate():
    from repswitch.predictive.predictors.rls import lags_in_samples

    assert lags_in_samples((0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.0), 0.04) == (1, 2, 4, 8, 16, 32, 64, 125)
    assert lags_in_samples((0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.0), 0.1) == (1, 2, 3, 6, 13, 26, 50)
    fast, slow = RLSPredictor(4), RLSPredictor(2, Ts=0.1)
    assert fast.lam == 0.999 and slow.lam == pytest.approx(0.9975, abs=1e-15)        # 40 s either way
    assert (fast.lags[-1] * fast.Ts, slow.lags[-1] * slow.Ts) == pytest.approx((5.0, 5.0))
    assert HarmonicKalman(4).rho == 0.998 and HarmonicKalman(2, Ts=0.1).rho == pytest.approx(0.995, abs=1e-15)
    with pytest.raises(ValueError, match="lags must be a non-empty, strictly increasing sequence of seconds > 0"):
        RLSPredictor(4, lags=(0.5, 0.2))
    with pytest.raises(ValueError, match=r"memory must be > Ts = 0.04 s, got 0.01 s"):
        HarmonicKalman(4, memory=0.01)


@pytest.mark.parametrize("make", [lambda: make_predictor("none", 4), lambda: make_predictor("memory", 4, N=129),
                                  lambda: make_predictor("rls", 4, loop=(MODEL, 4.0)),
                                  lambda: make_predictor("rls+memory", 4, N=129, loop=(MODEL, 4.0)),
                                  lambda: make_predictor("kalman", 4), lambda: make_predictor("kalman", 4).frozen()])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1 + 2j, np.complex128(1), "1"])
def test_a_bad_increment_is_refused_and_poisons_nothing(make, bad):
    rng = np.random.default_rng(3)
    v = np.diff(40 * np.sin(2 * np.pi * np.arange(400) * Ts / 4.0)) + rng.normal(0, 0.3, 399)
    a, b = make(), make()
    for x in v[:200]:
        a.step(x)
        b.step(x)
    with pytest.raises(ValueError, match="v must be a finite real number"):
        a.step(bad)
    out_a = [a.step(x) for x in v[200:]]
    out_b = [b.step(x) for x in v[200:]]
    assert np.all(np.isfinite(out_a))
    np.testing.assert_array_equal(out_a, out_b)          # the refused sample changed nothing


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(["none", "memory", "rls", "rls+memory", "kalman", "kalman-frozen"]),
       seed=st.integers(0, 2 ** 16), amplitude=st.one_of(st.floats(1e-6, 1e4), st.sampled_from([1e-300, 1e20, 1e49])),
       spikes=st.lists(st.sampled_from([1e2, 1e20, 1e49, -1e50, 1.01e50, 1e200, 1e308, -1e308]), max_size=5))
def test_property_finite_increments_give_finite_predictions_or_a_named_refusal(name, seed, amplitude, spikes):
    """Finite in, finite out; an increment beyond ``MAX_INCREMENT`` is refused naming ``v`` and changes nothing
    (the predictor then gives the numbers of a twin that never saw it)."""
    rng = np.random.default_rng(seed)
    v = amplitude * rng.standard_normal(600)
    for value in spikes:
        v[rng.integers(0, 600)] = value

    def make():
        p = make_predictor(name.removesuffix("-frozen"), 4, N=129 if "memory" in name else None, loop=(MODEL, 4.0))
        return p.frozen() if name.endswith("frozen") else p

    p, twin = make(), make()
    out, ref = [], []
    for k, x in enumerate(v):
        learn = bool(k % 50)
        if abs(x) > MAX_INCREMENT:
            with pytest.raises(ValueError, match=r"v must be within \+-1e\+50 px/sample"):
                p.step(x, learn=learn)
            continue
        out.append(p.step(x, learn=learn))
        ref.append(twin.step(x, learn=learn))
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(out, ref)


def test_a_regressor_far_beyond_the_data_is_not_learnt_from_and_predictions_stay_finite():
    """One increment of 1e40 in unit noise: the pairs whose regressors hold it have an energy ``phi' P phi``
    beyond ``MAX_ENERGY lam``, where the update's rounding would leave ``P`` indefinite; they are not learnt
    from.  Every prediction stays finite, ``P`` positive definite, and a batch gives each run's numbers."""
    rng = np.random.default_rng(10779)
    v = rng.standard_normal((2, 600))
    v[0, 47] = 1e40
    learn = np.ones(v.shape, dtype=bool)
    learn[:, ::50] = False
    make = lambda: make_predictor("rls+memory", 4, N=129, loop=(MODEL, 4.0))  # noqa: E731
    alone = []
    for i in range(2):
        p = make()
        alone.append([p.step(float(x), bool(l)) for x, l in zip(v[i], learn[i])])
        assert np.all(np.isfinite(alone[-1])) and np.linalg.eigvalsh(p.P).min() > 0
    batch = make().batch(2)
    assert np.array_equal(np.array([batch.step(v[:, k], learn[:, k]) for k in range(600)]).T, alone)


def test_a_kalman_update_that_overflows_is_refused_and_leaves_the_filter_unchanged(monkeypatch,
                                                                                  breathing_increments):
    """Beyond the bound on ``v`` the filter's own check after the update holds: an update whose state or
    covariance is not finite is refused naming ``v``, the filter's state exactly as before the call."""
    from repswitch.predictive.predictors import base

    monkeypatch.setattr(base, "MAX_INCREMENT", math.inf)
    v = breathing_increments(300)[0][0]
    for big in (1e300, 1.7e308):
        p = HarmonicKalman(4)
        for x in v[:100]:
            p.step(x)
        with pytest.raises(ValueError, match=re.escape(f"v = {big!r} px/sample overflows the filter's state")), \
                np.errstate(over="ignore", invalid="ignore"):
            for _ in range(3):              # the covariance overflows at the latest one step after the state
                before = (p.x.copy(), p.P.copy(), p.omega, p.K.copy())
                p.step(big)
        np.testing.assert_array_equal(p.x, before[0])
        np.testing.assert_array_equal(p.P, before[1])
        assert p.omega == before[2] and np.array_equal(p.K, before[3])


@pytest.mark.parametrize("Ts", [0.02, 0.04, 0.05])
def test_a_predictor_of_a_loop_runs_at_the_loop_models_sampling_period(Ts):
    from repswitch.predictive.predictors.rls import LAGS_S, lags_in_samples

    model = endoscope_axis(Ts)
    rls = make_predictor("rls", model.d, loop=(model, 4.0))
    assert rls.Ts == Ts and rls.lags.tolist() == list(lags_in_samples(LAGS_S, Ts))   # lags in s -> samples at Ts
    assert make_predictor("kalman", model.d, N=int(round(4.0 / Ts)), loop=(model, 4.0)).Ts == Ts
    with pytest.raises(ValueError, match=re.escape(f"Ts = 0.5 s differs from the loop model's Ts = {Ts:g} s")):
        make_predictor("rls+memory", model.d, N=int(round(4.0 / Ts)), loop=(model, 4.0), Ts=0.5)


def test_projection_is_the_constrained_optimum():
    """The bound's projection in the metric ``P^-1`` against scipy's SLSQP on the same quadratic program,
    for learnt parameters far outside the strip: inside the strip on the grid, the same optimum, and
    closer to the learnt parameters in that metric than the radial scaling."""
    from scipy import optimize

    pred = make_predictor("rls+memory", 4, N=60, loop=(MODEL, 4.0))
    T0, R, bound = pred._bound_T0, pred._bound_R, pred.bound
    rng = np.random.default_rng(3)
    for _ in range(3):
        theta = rng.normal(0.0, 1.0, pred.order)
        M = rng.normal(size=(pred.order, pred.order))
        P = M @ M.T + 0.1 * np.eye(pred.order)
        assert bound.scale_of(T0, R @ theta) < 0.5                          # far outside
        x, t, active = pred._project(theta, P)
        re = T0 + R @ x
        assert t > 1 - 1e-6 and bound.lower - 1e-12 <= re.min() and re.max() <= bound.upper + 1e-12
        H = np.linalg.inv(P)
        cost = lambda y: (y - theta) @ H @ (y - theta)                     # noqa: E731
        ref = optimize.minimize(cost, np.zeros(pred.order), jac=lambda y: 2 * H @ (y - theta), method="SLSQP",
                                constraints=[{"type": "ineq", "fun": lambda y: bound.upper - T0 - R @ y, "jac": lambda y: -R},
                                             {"type": "ineq", "fun": lambda y: T0 + R @ y - bound.lower, "jac": lambda y: R}],
                                options={"maxiter": 500, "ftol": 1e-14})
        assert ref.success
        np.testing.assert_allclose(cost(x), ref.fun, rtol=1e-5)
        np.testing.assert_allclose(x, ref.x, atol=1e-3 * np.linalg.norm(ref.x))
        radial = bound.scale_of(T0, R @ theta) * theta
        assert cost(x) < cost(radial)
        # started from another active set (its own, another point's, a part of its own): the same optimum
        other = pred._project(rng.normal(0.0, 1.0, pred.order), P)[2]
        assert len(active) > 1 and other
        for start in (active, other, active[::2]):
            y, _, end = pred._project(theta, P, start)
            np.testing.assert_allclose(y, x, atol=1e-9 * np.linalg.norm(x))
            assert sorted(end) == sorted(active)


def test_a_sample_is_committed_as_an_event_if_the_switch_closes_within_d_samples():
    """Without a period an event sample is committed as 0; which samples are is decided ``D`` samples after
    their measurement: the committed history equals the measured increments with the samples ``j`` for
    which the switch was closed at any of ``j, ..., j + D`` set to 0 (written out here), the ``D`` newest
    as measured."""
    p = RLSPredictor(4, Ts=Ts)
    D = p.commit_delay
    assert D == round(0.4 / Ts) == 10
    rng = np.random.default_rng(5)
    v = rng.normal(size=120)
    learn = np.ones(120, dtype=bool)
    learn[[40, 41, 42, 43, 70, 100]] = False
    for x, l in zip(v, learn):
        p.step(float(x), bool(l))
    k = v.size - 1
    expect = [v[k - i] if i < D or learn[k - i:k - i + D + 1].all() else 0.0 for i in range(k + 1)]
    np.testing.assert_array_equal(p._v[:k + 1], expect)
    assert RLSPredictor(4, Ts=0.1).commit_delay == 4                        # in seconds: 0.4 s at 10 Hz
    with pytest.raises(ValueError, match="commit_delay must be >= 0 s"):
        RLSPredictor(4, commit_delay=-0.1)


@pytest.mark.parametrize("period", [None, 60])
def test_frozen_modes_are_the_predictor_with_adaptation_off(period):
    """The two frozen LTI modes (:meth:`RLSPredictor.frozen`), stepped on one shared state with the mode of
    each sample (the event mode where the switch was closed at any of the last ``D + 1`` samples), give the
    predictor's own outputs with its parameters frozen, for any switching sequence."""
    p = make_predictor("rls+memory" if period else "rls", 4, N=period, loop=(MODEL, 4.0))
    rng = np.random.default_rng(2)
    for x in rng.normal(size=600):                                          # learn something
        p.step(float(x))
    p.adapt = False
    modes = [p.frozen(False).state_space(), p.frozen(True).state_space()]
    n = modes[0][0].shape[0] - 1                                           # [f[k-1], ..., f[k-n]; c[k-1]]
    state = np.r_[p._v[:n], p._c_prev]
    v = rng.normal(size=200)
    learn = rng.random(200) > 0.05
    learn[:p.commit_delay + 1] = True                                       # the predictor's past: all learnt
    for k, (vk, lk) in enumerate(zip(v, learn)):
        A, B, C, Dm = modes[0 if learn[max(0, k - p.commit_delay):k + 1].all() else 1]
        out = float(C[0] @ state + Dm[0, 0] * vk)
        state = A @ state + B[:, 0] * vk
        assert math.isclose(p.step(float(vk), bool(lk)), out, rel_tol=1e-9, abs_tol=1e-9)
