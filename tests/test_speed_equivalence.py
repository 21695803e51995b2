"""The fast paths of the study give the numbers of the code they replace, bit for bit.

Notebook 09 and ``benchmarks/breathing.py`` spend their time in the per-sample loops of the
predictive schemes.  These tests pin the faster implementations to the plain ones:

* :class:`RLSPredictor` (regressors of the learnt pair kept from ``h`` samples earlier, the
  sensitivity weighting without ``scipy.signal.lfilter``'s per-call overhead, the bound's scale
  with its strip distances precomputed) and :class:`HarmonicKalman` (the model of an ``omega``
  computed once) against the straightforward code they replaced (kept here as a reference);
* the batches (:meth:`RLSPredictor.batch`, :meth:`HarmonicKalman.batch`,
  :meth:`EventSwitch.batch_runner`, :func:`repswitch.studies.breathing.run_batch`) against one run at
  a time, row by row;
* the study's reuse of its runs (:func:`stored_run`, :func:`delta_sweep`, the oracle's baseline)
  and the loops kept by :func:`repswitch.closedloop.mode_matrices` against new computations.

Equality is exact (``np.array_equal``): the same operations in the same order, so the same
floating-point numbers.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from repswitch.design import ControllerDesign
from repswitch import closedloop
from repswitch.studies.breathing import (BATCHED, delta_sweep, oracle_linear_R, push_profile, run, run_batch,
                                       score, stored_run, study, synthetic_breathing)
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.plants import endoscope_axis
from repswitch.predictive.predictors import FeedbackBound, HarmonicKalman, RLSPredictor, make_predictor, sensitivity

MODEL = endoscope_axis()


# ----------------------------------------------------------------- reference implementations
class PlainRLS(RLSPredictor):
    """The RLS predictor as first written: every product recomputed, ``lfilter`` and ``scale_of``."""

    def change(self, v, learn):
        w = v if learn else self._expected(self._v)
        self._v[1:] = self._v[:-1]
        self._v[0] = w
        self._measured = self._measured + 1 if learn else 0
        self._seen += 1
        h, L = self.horizon, self._L
        if self._seen > L + h:
            pair = np.r_[self._W @ np.cumsum(self._v[h:h + L]), self._v[:h].sum()]
            if self.weight is not None:
                pair, self._zi = signal.lfilter(*self.weight, pair[:, None], axis=1, zi=self._zi)
                pair = pair[:, 0]
            if learn and self.adapt and self._measured >= self.clean:
                self._update(pair[:-1], float(pair[-1]))
        return float(self.scale * (self.theta @ (self._W @ np.cumsum(self._v[:L]))))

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
            self.scale = self.bound.scale_of(self._bound_T0, self._bound_R @ self.theta)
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


def _inputs(n=2500, runs=1, seed=0):
    """Increments of breathing-like motion with noise, and event masks (about 6 % events, in bursts)."""
    rng = np.random.default_rng(seed)
    d = synthetic_breathing(0.1, n * 0.04)
    v = np.array([np.r_[0.0, np.diff(d)] * (1 + 0.2 * i) + rng.normal(0, 0.7, d.size) for i in range(runs)])
    learn = np.ones(v.shape, dtype=bool)
    for i in range(runs):
        for k in rng.integers(0, n - 20, size=n // 150):
            learn[i, k:k + rng.integers(1, 15)] = False
    return v, learn


def _rls(kind, cls=RLSPredictor):
    """The predictor ``make_predictor(kind, 4, N=129, loop=(MODEL, 4.0))`` builds, as ``cls``."""
    return cls(4, period=129 if kind == "rls+memory" else None, weight=sensitivity(MODEL, 4.0),
               bound=FeedbackBound(MODEL, 4.0))


# ----------------------------------------------------------------- scalar fast paths
@pytest.mark.parametrize("kind", ["rls", "rls+memory"])
def test_rls_fast_path_is_the_plain_algorithm(kind):
    v, learn = _inputs()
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


def test_kalman_fast_path_is_the_plain_algorithm():
    v, learn = _inputs()
    fast, plain = HarmonicKalman(4, period=5.0), PlainKalman(4, period=5.0)
    a = [fast.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    b = [plain.step(float(x), bool(l)) for x, l in zip(v[0], learn[0])]
    assert np.array_equal(a, b)
    assert np.array_equal(fast.P, plain.P) and fast.omega == plain.omega and np.array_equal(fast.x, plain.x)
    fast.adapt = plain.adapt = False                  # frozen: the cached model of omega is still its own
    a = [fast.step(float(x), bool(l)) for x, l in zip(v[0][:300], learn[0][:300])]
    b = [plain.step(float(x), bool(l)) for x, l in zip(v[0][:300], learn[0][:300])]
    assert np.array_equal(a, b)


# ----------------------------------------------------------------- batches, row by row
@pytest.mark.parametrize("kind", ["rls", "rls+memory", "kalman"])
def test_predictor_batch_is_each_run_alone(kind):
    v, learn = _inputs(n=1500, runs=4, seed=1)
    make = (lambda: make_predictor("kalman", 4, N=129, Ts=0.04)) if kind == "kalman" else (lambda: _rls(kind))
    alone = []
    for i in range(v.shape[0]):
        p = make()
        alone.append([p.step(float(x), bool(l)) for x, l in zip(v[i], learn[i])])
    batch = make().batch(v.shape[0])
    together = np.array([batch.step(v[:, k], learn[:, k]) for k in range(v.shape[1])]).T
    assert np.array_equal(together, alone)


def test_event_switch_batch_is_each_run_alone():
    v, learn = _inputs(n=2000, runs=3, seed=3)
    res = v * 3.0
    res[1, 900:930] += 40.0                           # a push and its release: the law closes and re-arms
    res[2, 1200:1400] += np.linspace(0, 60, 200)      # a long change: cut at max_closed
    noise = [0.5, 0.5, 1e-3]
    law = EventSwitch()
    alone = []
    for i in range(3):
        r = EventSwitch(noise_std=noise[i]).runner()
        alone.append(np.array([r.step(float(x)) for x in res[i]], dtype=float))
    batch = law.batch_runner(3, noise)
    out = [batch.step(res[:, k]) for k in range(res.shape[1])]
    for j in range(3):                                # S_w, sigma, closed
        assert np.array_equal(np.array([o[j] for o in out], dtype=float).T, np.array([a[:, j] for a in alone]))
    assert any(np.array([o[2] for o in out])[:, 1].tolist())


@pytest.mark.parametrize("scheme", BATCHED)
def test_run_batch_is_each_run_alone(scheme):
    d = synthetic_breathing(0.1, 70.0)
    t = np.arange(d.size) * 0.04
    cases = [(-0.3, d, 0.5, 1.0, 0), (0.3, d, 0.5, 1.0, 0), (0.0, d + push_profile(t, 50.0, 1.0), 0.5, 1.0, 0),
             (0.0, d, 0.0, 0.0, 0), (0.1, d, 0.5, 1.0, 7)]
    alone = [run(scheme, dd, 125, delta=dl, noise_std=ns, pixel_size=px, seed=sd) for dl, dd, ns, px, sd in cases]
    together = run_batch(scheme, np.array([c[1] for c in cases]), 125, delta=[c[0] for c in cases],
                         noise_std=[c[2] for c in cases], pixel_size=[c[3] for c in cases], seed=[c[4] for c in cases])
    for a, b in zip(alone, together):
        assert np.array_equal(a["error"], b["error"]) and np.array_equal(a["switch"], b["switch"])
        assert np.array_equal(a["t"], b["t"]) and a["N"] == b["N"]


def test_run_batch_raises_what_the_diverging_run_raises():
    d = synthetic_breathing(0.0, 60.0)
    with pytest.raises(ValueError) as alone:
        run("predictive-rls+memory", d, 125, delta=3.0)
    with pytest.raises(ValueError) as together:
        run_batch("predictive-rls+memory", np.array([d, d]), 125, delta=[0.0, 3.0])
    assert str(together.value) == str(alone.value) and "diverged" in str(alone.value)


# ----------------------------------------------------------------- the study's reuse of its runs
@pytest.fixture(scope="module")
def small_study():
    d = synthetic_breathing(0.1, 110.0)
    sigs = {"s10": {"d": d, "period": 5.0, "kind": "recording"},
            "s0": {"d": synthetic_breathing(0.0, 110.0), "period": 5.0, "kind": "synthetic", "spread": 0.0}}
    return sigs, study(sigs, deltas=(-0.3, 0.0, 0.3), workers=2, keep_runs=True)


def test_study_rows_and_stored_runs_are_the_runs_themselves(small_study):
    sigs, out = small_study
    for scheme in ("c-alone", "prc+c+switch", "predictive-rls+memory"):
        for delta in (-0.3, 0.0):
            res = run(scheme, sigs["s10"]["d"], 125, delta=delta)
            kept = stored_run(out, scheme, "s10", 125, delta)
            assert np.array_equal(kept["error"], res["error"]) and np.array_equal(kept["switch"], res["switch"])
            row = next(r for r in out["runs"] if (r["scheme"], r["signal"], r["delta"], r["case"]) == (scheme, "s10", delta, "none"))
            assert row["rms_px"] == score(res)["rms_px"]
    pushed = run("predictive-rls+memory", sigs["s0"]["d"] + push_profile(np.arange(2750) * 0.04, 90.0, 1.0), 125)
    assert np.array_equal(stored_run(out, "predictive-rls+memory", "s0", 125, case="push-1s")["error"], pushed["error"])
    assert stored_run(out, "prc+c", "s10", 124) is None       # another period: not the same run


def test_delta_sweep_is_the_ratio_of_two_runs(small_study):
    sigs, out = small_study
    d, deltas = sigs["s10"]["d"], [-0.3, 0.0, 0.45]
    sweep = delta_sweep(d, 125, ("prc+c", "predictive-rls+memory"), deltas, out=out, name="s10", workers=2)
    for scheme, values in sweep.items():
        want = [score(run(scheme, d, 125, delta=dl))["rms_px"] / score(run("c-alone", d, 125, delta=dl))["rms_px"]
                for dl in deltas]
        assert values == want
    assert delta_sweep(d, 125, ("prc+c",), deltas, workers=1)["prc+c"] == sweep["prc+c"]


def test_delta_sweep_batches_and_reports_divergence_as_inf():
    d = synthetic_breathing(0.1, 80.0)
    deltas = [-0.5, 0.35, 0.7, 0.9]

    def ratio(scheme, dl):
        base = score(run("c-alone", d, 125, delta=dl))["rms_px"]
        try:
            return score(run(scheme, d, 125, delta=dl))["rms_px"] / base
        except ValueError:
            return np.inf

    sweep = delta_sweep(d, 125, ("prc+c+switch", "predictive-rls+memory"), deltas, workers=2)
    for scheme, values in sweep.items():
        assert values == [ratio(scheme, dl) for dl in deltas]
    assert np.isinf(sweep["predictive-rls+memory"]).any() and np.isfinite(sweep["predictive-rls+memory"]).any()


def test_oracle_with_the_study_baseline_is_the_oracle(small_study):
    sigs, out = small_study
    d = sigs["s10"]["d"]
    a = oracle_linear_R(d, 125)
    b = oracle_linear_R(d, 125, baseline=stored_run(out, "c-alone", "s10", 125))
    assert a["R"] == b["R"] and a["scale_needed"] == b["scale_needed"]


def test_kept_loops_are_new_builds():
    design = ControllerDesign.paper(15, 4.0)
    first = design.mode_matrices(0.3, gain_at="output")
    again = design.mode_matrices(0.3, gain_at="output")
    fresh = closedloop.mode_matrices(design, 0.3, gain_at="output")
    assert all(np.array_equal(a, b) and np.array_equal(a, c) for a, b, c in zip(first, again, fresh))
    again[0][0, 0] += 1.0                             # callers get copies
    assert np.array_equal(design.mode_matrices(0.3, gain_at="output")[0], fresh[0])
    i0, o0 = (design.mode_matrices(0.0, gain_at=g) for g in ("input", "output"))
    assert all(np.array_equal(a, b) for a, b in zip(i0, o0))      # one loop at delta = 0
    i1, o1 = (design.mode_matrices(0.5, gain_at=g) for g in ("input", "output"))
    assert not np.array_equal(i1[0], o1[0])
