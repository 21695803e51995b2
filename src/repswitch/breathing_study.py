"""The real-breathing study: the paper's schemes, the honest baseline and the predictive scheme.

One place for what the benchmark (``benchmarks/breathing.py``) and notebook 09 run, so that both
show the same numbers:

* **schemes** (:data:`SCHEMES`): ``c-alone`` (the feedback controller ``C`` alone, the baseline
  every ratio is taken against), the paper's ``prc+c`` (Fig. 4, called ``feedback`` in
  :mod:`repswitch.schemes`) and ``prc+c+switch`` (Fig. 6 with its switching law), and the
  predictive scheme (:mod:`repswitch.predictive`) with several predictors and the event law;
* **signals**: recordings (:func:`repswitch.breathing.load_breathing`) and synthetic breathing
  with a given cycle-length spread (:class:`repswitch.testbed.motion.HumanBreathing`);
* **events**: a 50 px push (minimum-jerk, 0.3 s) released after 1 s or 3 s, or held;
* **measurement** of the test bed's camera: 0.5 px noise and 1 px quantisation (seeded);
* **metrics**: RMS and 95th percentile of the image error after 60 s, ``R`` = RMS / RMS of
  ``c-alone`` on the same signal, gain error and noise; the echo of a push one and two periods
  later (largest change of the error that the push causes in each of those periods, against the
  same run without the push); the time the switch is closed; the time per sample.
"""
from __future__ import annotations

import time

import numpy as np

from ._validate import check_finite, check_int, check_positive
from .eventswitch import EventSwitch
from .loop import close_loop
from .plants import endoscope_axis
from .prc import RepetitiveController
from .prediction import make_predictor
from .predictive import PredictiveController
from .schemes import SchemeController
from .switching import SwitchingLaw, default_sigma
from .testbed.motion import HumanBreathing

__all__ = ["SCHEMES", "LABELS", "PUSHES", "NOISE_STD", "PIXEL_SIZE", "T_SCORE", "T_ON", "build_controller",
           "synthetic_breathing", "push_profile", "run", "score", "push_echo", "signals", "study", "GOALS",
           "goals_met", "oracle_linear_R"]

#: Scheme names, in the order they are reported.
SCHEMES = ("c-alone", "prc+c", "prc+c+switch", "predictive-rls", "predictive-rls-noswitch", "predictive-kalman",
           "predictive-rls+memory")

#: What each scheme is, for tables and figures.
LABELS = {
    "c-alone": "C alone (baseline)",
    "prc+c": "paper Fig. 4: PRC + C",
    "prc+c+switch": "paper Fig. 6: PRC + C + switching",
    "predictive-rls": "predictive, RLS + event switch",
    "predictive-rls-noswitch": "predictive, RLS, no switch",
    "predictive-kalman": "predictive, harmonic Kalman + event switch",
    "predictive-rls+memory": "predictive, RLS with the period memory as a regressor + event switch",
}

#: Push cases: name -> hold time (s) before the release; ``None`` is held to the end.
PUSHES = {"push-1s": 1.0, "push-3s": 3.0, "held": None}

#: Goals of issue 9 on the summary figures (:func:`study`): name -> (comparison, bound).
GOALS = {"median_R": ("<=", 0.3), "worst_R": ("<=", 0.5), "median_R_gain_error": ("<=", 0.5),
         "worst_R_gain_error": ("<=", 0.8), "max_push_echo_px": ("<=", 5.0), "periodic_R": ("<=", 0.01),
         "switch_closed_fraction": ("<", 0.2)}

#: Measurement model of the test bed (px): detection noise and quantisation step.
NOISE_STD, PIXEL_SIZE = 0.5, 1.0
#: Scoring starts here (s); the PRC / predictor is switched on at T_ON (s).
T_SCORE, T_ON = 60.0, 5.0
#: Push: amplitude (px), duration of the movement (s).
PUSH_AMPLITUDE, PUSH_RAMP = 50.0, 0.3


def build_controller(scheme: str, N: int, C=4.0, Cref=4.0, noise_std: float = NOISE_STD, model=None):
    """A fresh per-sample controller of ``scheme`` for a period of ``N`` samples."""
    model = endoscope_axis() if model is None else model
    N = check_int(N, "N", minimum=1)
    if scheme in ("prc+c", "prc+c+switch"):
        prc = RepetitiveController(model, N)
        law = SwitchingLaw(default_sigma(prc)) if scheme == "prc+c+switch" else None
        return SchemeController("feedback" if scheme == "prc+c" else "switching", prc, C, Cref, law)
    law = EventSwitch(noise_std=noise_std)
    d = model.d
    if scheme == "c-alone":
        return PredictiveController(model, make_predictor("none", d), C, Cref)
    if scheme in ("predictive-rls", "predictive-rls-noswitch"):
        return PredictiveController(model, make_predictor("rls", d, loop=(model, C)), C, Cref,
                                    law if scheme == "predictive-rls" else None)
    if scheme == "predictive-kalman":
        return PredictiveController(model, make_predictor("kalman", d, N=N, Ts=model.Ts), C, Cref, law)
    if scheme == "predictive-rls+memory":
        return PredictiveController(model, make_predictor("rls+memory", d, N=N, loop=(model, C)), C, Cref, law)
    raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")


def synthetic_breathing(spread: float, duration: float, Ts: float = 0.04, seed: int = 1,
                        period: float = 5.0, peak_to_peak: float = 100.0) -> np.ndarray:
    """Breathing (px) whose cycle lengths vary with coefficient of variation ``spread`` (0: periodic)."""
    spread = check_finite(spread, "spread")
    if not 0.0 <= spread <= 0.3:
        raise ValueError(f"spread must lie in [0, 0.3], got {spread}")
    t = np.arange(int(round(check_positive(duration, "duration") / Ts))) * Ts
    motion = HumanBreathing(period=period, amplitude=(0.0, peak_to_peak), period_cv=spread, amplitude_cv=0.0,
                            seed=seed)
    return motion(t)[:, 1] - 0.5 * peak_to_peak


def push_profile(t, t_push: float, hold: float | None, amplitude: float = PUSH_AMPLITUDE,
                 ramp: float = PUSH_RAMP) -> np.ndarray:
    """A minimum-jerk push of ``amplitude`` px from ``t_push``, released after ``hold`` s (``None``: held)."""
    t = np.asarray(t, dtype=float)
    check_positive(ramp, "ramp")
    check_finite(t_push, "t_push")
    check_finite(amplitude, "amplitude")

    def mj(x):
        s = np.clip(x, 0.0, 1.0)
        return s ** 3 * (10 - 15 * s + 6 * s ** 2)

    out = amplitude * mj((t - t_push) / ramp)
    if hold is not None:
        out = out - amplitude * mj((t - t_push - ramp - check_positive(hold, "hold")) / ramp)
    return out


def run(scheme: str, d, N: int, *, delta: float = 0.0, seed: int = 0, noise_std: float = NOISE_STD,
        pixel_size: float = PIXEL_SIZE, Ts: float = 0.04) -> dict:
    """One closed-loop run of ``scheme`` on the disturbance ``d`` (px): error, switch, seconds per sample."""
    d = np.asarray(d, dtype=float)
    if check_finite(noise_std, "noise_std") < 0:
        raise ValueError(f"noise_std must be >= 0 px, got {noise_std}")
    controller = build_controller(scheme, N, noise_std=max(noise_std, 1e-3))
    noise = np.random.default_rng(seed).normal(0.0, noise_std, d.size) if noise_std else None
    start = time.perf_counter()
    sig = close_loop(controller, endoscope_axis(Ts), np.zeros_like(d), d, noise=noise, delta=delta,
                     pixel_size=pixel_size, k_on=int(round(T_ON / Ts)))
    seconds = time.perf_counter() - start
    return {"t": np.arange(d.size) * Ts, "error": sig["y"], "switch": np.asarray(sig["switch"], dtype=float),
            "seconds_per_sample": seconds / d.size}


def score(res: dict, t0: float = T_SCORE) -> dict:
    """RMS and 95th percentile of |error| (px) and the closed-switch fraction over ``t >= t0``."""
    k = res["t"] >= t0 - 1e-9
    if k.sum() < 2:
        raise ValueError(f"the run is too short to be scored after t0 = {t0} s")
    e = res["error"][k]
    return {"rms_px": float(np.sqrt(np.mean(e ** 2))), "p95_px": float(np.percentile(np.abs(e), 95)),
            "switch_closed": float(np.mean(res["switch"][k]))}


def push_echo(res_push: dict, res_ref: dict, t_push: float, period: float) -> dict:
    """Push peak and its echo one and two periods later, px: ``max |e_push - e_ref|`` per window.

    The windows are the period that starts with the push, ``[t_push, t_push + T)``, and the two
    periods after it: whatever the push (and its release) changes in the image error, against the
    same run without the push (same noise), anywhere in those periods.
    """
    diff = np.abs(res_push["error"] - res_ref["error"])
    t = res_push["t"]
    period = check_positive(period, "period")
    out = {}
    for j, name in enumerate(("push_peak_px", "echo_1_px", "echo_2_px")):
        w = (t >= t_push + j * period - 1e-9) & (t < t_push + (j + 1) * period - 1e-9)
        if not w.any() or t[-1] < t_push + (j + 1) * period - 2 * (t[1] - t[0]):
            raise ValueError(f"the run ends before the window {name} ends ({t_push + (j + 1) * period:.1f} s)")
        out[name] = float(diff[w].max())
    return out


def signals(paths=None, spreads=(0.0, 0.05, 0.1, 0.2), duration: float = 150.0, seed: int = 1,
            Ts: float = 0.04, period_window: float = 30.0) -> dict:
    """The study's disturbances: ``name -> {"d": px, "period": s, "kind": "recording" | "synthetic"}``.

    Recordings go through :func:`repswitch.breathing.load_breathing` (100 px robust peak to
    peak, resampled to ``Ts``); the period given to the period memories is estimated from the
    first ``period_window`` s (:func:`repswitch.replay.estimate_period`), as a user would.
    """
    from .breathing import load_breathing, recordings
    from .replay import estimate_period

    out = {}
    for path in (recordings() if paths is None else paths):
        _, d = load_breathing(path, Ts=Ts)
        name = getattr(path, "stem", str(path))
        out[name] = {"d": d, "period": estimate_period(d[:int(round(period_window / Ts))], Ts),
                     "kind": "recording"}
    for spread in spreads:
        d = synthetic_breathing(spread, duration, Ts, seed)
        out[f"synthetic-{100 * spread:g}%"] = {"d": d, "period": estimate_period(d[:int(round(period_window / Ts))], Ts),
                                              "kind": "synthetic", "spread": float(spread)}
    return out


def _task(args):
    scheme, name, d, period, delta, case, hold, t_push, seed, noise_std, pixel_size, Ts = args
    if case not in ("none", "exact"):
        d = d + push_profile(np.arange(d.size) * Ts, t_push, hold)
    res = run(scheme, d, int(round(period / Ts)), delta=delta, seed=seed, noise_std=noise_std,
              pixel_size=pixel_size, Ts=Ts)
    return (scheme, name, delta, case), res


def study(sigs: dict, schemes=SCHEMES, deltas=(-0.3, 0.0, 0.3), pushes=PUSHES, t_push: float = 90.0,
          workers: int = 2, seed: int = 0, Ts: float = 0.04) -> dict:
    """Every scheme on every signal: no push at every ``delta``, each push at ``delta = 0``, and the
    exactly periodic signal (``spread`` 0) without measurement noise.

    Returns ``{"runs": [...], "summary": {scheme: {...}}, "best": scheme}``; the summary holds
    ``median_R``, ``worst_R`` (recordings, ``delta = 0``), ``median_R_gain_error``,
    ``worst_R_gain_error`` (recordings, ``delta = ±0.3``), ``max_push_echo_px`` (every push on
    every signal), ``periodic_R``, ``switch_closed_fraction`` (largest over the recordings without
    push) and ``us_per_sample``.  ``best`` is the scheme other than the paper's and the baseline
    that meets most :data:`GOALS` (:func:`goals_met`), the lowest ``median_R`` among equals.  Runs
    are independent and seeded: the result does not depend on ``workers``.
    """
    from concurrent.futures import ProcessPoolExecutor

    if "c-alone" not in schemes:
        raise ValueError("schemes must include 'c-alone': every ratio R is taken against it")
    workers = check_int(workers, "workers", minimum=1)
    if 0.0 not in deltas:
        raise ValueError("deltas must include 0 (the reference of the push echoes)")
    tasks = []
    for scheme in schemes:
        for name, s in sigs.items():
            base = (scheme, name, s["d"], s["period"])
            tasks += [base + (float(dl), "none", None, t_push, seed, NOISE_STD, PIXEL_SIZE, Ts) for dl in deltas]
            tasks += [base + (0.0, case, hold, t_push, seed, NOISE_STD, PIXEL_SIZE, Ts) for case, hold in pushes.items()]
            if s.get("spread") == 0.0:
                tasks.append(base + (0.0, "exact", None, t_push, seed, 0.0, 0.0, Ts))
    if workers == 1:
        results = dict(map(_task, tasks))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = dict(pool.map(_task, tasks, chunksize=1))
    rows = []
    for (scheme, name, delta, case), res in results.items():
        row = dict(scheme=scheme, signal=name, kind=sigs[name]["kind"], spread=sigs[name].get("spread"), delta=delta,
                   case=case, **score(res),
                   us_per_sample=1e6 * res["seconds_per_sample"])
        base = results[("c-alone", name, delta, case)]
        row["R"] = row["rms_px"] / score(base)["rms_px"]
        if case in pushes:
            row.update(push_echo(res, results[(scheme, name, 0.0, "none")], t_push, sigs[name]["period"]))
        rows.append(row)
    summary = {s: _summary([r for r in rows if r["scheme"] == s]) for s in schemes}
    candidates = [s for s in schemes if s not in ("c-alone", "prc+c", "prc+c+switch")]
    best = min(candidates, key=lambda s: (-len(goals_met(summary[s])), summary[s]["median_R"])) if candidates else None
    return {"runs": rows, "summary": summary, "best": best}


def goals_met(summary: dict) -> list[str]:
    """The names of :data:`GOALS` that a scheme's summary meets."""
    ok = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b}
    return [k for k, (op, bound) in GOALS.items() if k in summary and ok[op](summary[k], bound)]


def _summary(rows) -> dict:
    rec0 = [r["R"] for r in rows if r["kind"] == "recording" and r["case"] == "none" and r["delta"] == 0.0]
    recd = [r["R"] for r in rows if r["kind"] == "recording" and r["case"] == "none" and r["delta"] != 0.0]
    echoes = [max(r["echo_1_px"], r["echo_2_px"]) for r in rows if "echo_1_px" in r]
    exact = [r["R"] for r in rows if r["case"] == "exact"]
    closed = [r["switch_closed"] for r in rows if r["kind"] == "recording" and r["case"] == "none"
              and r["delta"] == 0.0]
    nan = float("nan")
    return {"median_R": float(np.median(rec0)) if rec0 else nan, "worst_R": float(np.max(rec0)) if rec0 else nan,
            "median_R_gain_error": float(np.median(recd)) if recd else nan,
            "worst_R_gain_error": float(np.max(recd)) if recd else nan,
            "max_push_echo_px": float(np.max(echoes)) if echoes else nan,
            "periodic_R": float(exact[0]) if exact else nan,
            "switch_closed_fraction": float(np.max(closed)) if closed else nan,
            "us_per_sample": float(np.mean([r["us_per_sample"] for r in rows]))}


def oracle_linear_R(d, N: int, seed: int = 0, Ts: float = 0.04) -> dict:
    """What the best *fixed* predictor of the ``rls+memory`` structure would reach on ``d``.

    The regression of :class:`repswitch.prediction.RLSPredictor` (same regressors, same
    sensitivity weighting) is fitted by least squares on the whole record at once, with the
    *clean* future as target: a non-causal oracle, no adaptation, no robustness bound.  It is then
    frozen in the scheme and run under the study's measurement model.  Returns ``R`` (against C
    alone), the bound's ``scale`` that this predictor would need, and the fitted ``theta``: a
    reference for what is lost to causality, adaptation and the bound.
    """
    from scipy import signal as sps

    from .prediction import sensitivity
    from .predictive import simulate_predictive

    d = np.asarray(d, dtype=float)
    model = endoscope_axis(Ts)
    pred = make_predictor("rls+memory", model.d, N=check_int(N, "N", minimum=1), loop=(model, 4.0))
    noise = np.random.default_rng(seed).normal(0.0, NOISE_STD, d.size)
    measured = np.round((d + noise) / PIXEL_SIZE) * PIXEL_SIZE
    v = np.r_[measured[0], np.diff(measured)]
    h, L = model.d, pred._L
    ks = np.arange(L + h + 1, d.size)
    if ks.size < 10 * pred.order:
        raise ValueError(f"d is too short for the oracle fit ({d.size} samples for {L} lags)")
    X = np.array([pred._W @ np.cumsum(v[k - h - np.arange(L)]) for k in ks])
    Y = d[ks] - d[ks - h]
    S = sensitivity(model, 4.0)
    theta, *_ = np.linalg.lstsq(sps.lfilter(*S, X, axis=0), sps.lfilter(*S, Y), rcond=None)
    scale = pred.bound.scale_of(pred._bound_T0, pred._bound_R @ theta)
    pred.theta, pred.scale, pred.adapt = theta, 1.0, False
    rms = {}
    for name, p in (("oracle", pred), ("c-alone", make_predictor("none", h))):
        ctrl = PredictiveController(model, p, reset_predictor=False)
        res = simulate_predictive(ctrl, np.zeros_like(d), d, noise=noise, pixel_size=PIXEL_SIZE, Ts=Ts)
        rms[name] = score({"t": res.t, "error": res.error, "switch": res.switch})["rms_px"]
    return {"R": rms["oracle"] / rms["c-alone"], "scale_needed": scale, "theta": theta.tolist()}
