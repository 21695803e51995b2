"""The real-breathing study: the paper's schemes, the honest baseline and the predictive scheme.

One place for what the benchmark (``benchmarks/breathing.py``) and notebook 09 run, so that both
show the same numbers:

* **schemes** (:data:`SCHEMES`): ``c-alone`` (the feedback controller ``C`` alone, the baseline
  every ratio is taken against), the paper's ``prc+c`` (Fig. 4, called ``feedback`` in
  :mod:`repswitch.schemes`) and ``prc+c+switch`` (Fig. 6 with its switching law), and the
  predictive scheme (:mod:`repswitch.predictive.controller`) with several predictors and the event law;
* **signals**: recordings (:func:`repswitch.io.recordings.load_breathing`, every marker, projected
  onto its main direction), synthetic breathing with a given cycle-length spread
  (:class:`repswitch.testbed.motion.HumanBreathing`) and the belt-like signal :data:`BELT`; the
  period the period memories need is estimated as a user would (:func:`signals`), and a scheme
  that needs a period (:data:`NEEDS_PERIOD`) on a signal without a usable one, or a signal
  outside a predictor's range, is a row with its reason (:func:`study`);
* **events**: a 50 px push (minimum-jerk, 0.3 s) released after 1 s or 3 s, or held;
* **measurement** of the test bed's camera: 0.5 px noise and 1 px quantisation (seeded);
* **metrics**: RMS and 95th percentile of the image error after 60 s, ``R`` = RMS / RMS of
  ``c-alone`` on the same signal, gain error and noise, summarised per marker; the echo of a push one and two periods
  later (largest change of the error that the push causes in each of those periods, against the
  same run without the push); the time the switch is closed; the time per sample.
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_finite, check_int, check_positive
from ..design import ControllerDesign
from ..predictive.eventswitch import EventSwitch
from ..loop import close_loop, close_loop_batch
from ..plants import endoscope_axis
from ..predictive.predictors import make_predictor
from ..predictive.controller import PredictiveBatch, PredictiveController
from ..schemes import SchemeController
from ..testbed.motion import HumanBreathing

__all__ = ["SCHEMES", "LABELS", "PUSHES", "NOISE_STD", "PIXEL_SIZE", "T_SCORE", "T_ON", "build_controller",
           "synthetic_breathing", "BELT", "NEEDS_PERIOD", "push_profile", "run", "score", "push_echo", "signals", "study", "GOALS",
           "goals_met", "oracle_linear_R", "run_batch", "BATCHED", "stored_run", "delta_sweep", "frozen_certificate",
           "frozen_certificates", "CERTIFICATE_TOL", "RunTask"]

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

#: The schemes that need the period of the motion (the period memories); the others run without one.
NEEDS_PERIOD = ("prc+c", "prc+c+switch", "predictive-rls+memory")


def _check_period(scheme: str, N):
    """``N`` as an integer >= 1, or ``None`` for a scheme that needs no period."""
    if N is None:
        if scheme in NEEDS_PERIOD:
            raise ValueError(f"scheme {scheme!r} needs the period N of the motion (its period memory), got None")
        return None
    return check_int(N, "N", minimum=1)


#: Push cases: name -> hold time (s) before the release; ``None`` is held to the end.
PUSHES = {"push-1s": 1.0, "push-3s": 3.0, "held": None}

#: Goals on the summary figures (:func:`study`): name -> (comparison, bound).  Over every marker of
#: every recording at ``delta = 0`` (median and worst), over the lower-abdomen (``LAC``) ones, on
#: the belt-like synthetic signal, at ``delta = ±0.3``, for the pushes, on exactly periodic motion
#: and for the time the switch is closed.
GOALS = {"median_R": ("<=", 0.4), "worst_R": ("<=", 0.6), "median_R_LAC": ("<=", 0.3), "belt_R": ("<=", 0.35),
         "median_R_gain_error": ("<=", 0.45), "worst_R_gain_error": ("<=", 0.8), "max_push_echo_px": ("<=", 5.0),
         "periodic_R": ("<=", 0.01), "switch_closed_fraction": ("<", 0.2)}

#: Measurement model of the test bed (px): detection noise and quantisation step.
NOISE_STD, PIXEL_SIZE = 0.5, 1.0
#: Scoring starts here (s); the PRC / predictor is switched on at T_ON (s).
T_SCORE, T_ON = 60.0, 5.0
#: Push: amplitude (px), duration of the movement (s).
PUSH_AMPLITUDE, PUSH_RAMP = 50.0, 0.3


def build_controller(scheme: str, N: int | None, C=4.0, Cref=4.0, noise_std: float = NOISE_STD, model=None):
    """A fresh per-sample controller of ``scheme`` for a period of ``N`` samples (``None``: no
    period known, for the schemes that need none, :data:`NEEDS_PERIOD`).

    The paper's schemes run the :class:`~repswitch.design.ControllerDesign` of ``model``, ``N``,
    the paper's ``Q``, ``C`` and ``Cref`` (Fig. 4; Fig. 6 with the design's default law
    ``sigma = kappa std(S)`` on the detector (11)); ``noise_std`` (px) is the floor of the
    predictive schemes' event law.
    """
    model = endoscope_axis() if model is None else model
    check_choice(scheme, "scheme", SCHEMES)
    N = _check_period(scheme, N)
    if scheme in ("prc+c", "prc+c+switch"):
        design = ControllerDesign(model, N, C=C, Cref=Cref)
        return SchemeController("feedback" if scheme == "prc+c" else "switching", design)
    law = EventSwitch(noise_std=noise_std)
    predictor, event = _predictor(scheme, N, model, C)
    return PredictiveController(model, predictor, C, Cref, None if event is None else law)


def synthetic_breathing(spread: float, duration: float, Ts: float = 0.04, seed: int = 1,
                        period: float = 5.0, peak_to_peak: float = 100.0, amplitude_spread: float = 0.0,
                        drift: float = 0.0) -> np.ndarray:
    """Breathing (px) whose cycle lengths vary with coefficient of variation ``spread`` (0: periodic).

    ``amplitude_spread``: the same for the cycles' amplitudes; ``drift``: peak to peak (px) of a
    slow baseline wander added to it (two sines of 90 s and 210 s with seeded phases, as a
    respiratory belt or a marker drifts).
    """
    spread = check_finite(spread, "spread")
    if not 0.0 <= spread <= 0.3:
        raise ValueError(f"spread must lie in [0, 0.3], got {spread}")
    t = np.arange(int(round(check_positive(duration, "duration") / Ts))) * Ts
    motion = HumanBreathing(period=period, amplitude=(0.0, peak_to_peak), period_cv=spread,
                            amplitude_cv=amplitude_spread, seed=seed)
    d = motion(t)[:, 1] - 0.5 * peak_to_peak
    if check_finite(drift, "drift"):
        phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, 2)
        d = d + 0.25 * drift * (np.sin(2 * np.pi * t / 90.0 + phase[0]) + np.sin(2 * np.pi * t / 210.0 + phase[1]))
    return d


#: The belt-like synthetic signal of the study: faster breathing (3.25 s) with 25 % cycle spread,
#: 15 % amplitude spread and a 50 px baseline drift (the arguments of :func:`synthetic_breathing`).
BELT = {"spread": 0.25, "period": 3.25, "amplitude_spread": 0.15, "drift": 50.0}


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


def run(scheme: str, d, N: int | None, *, delta: float = 0.0, seed: int = 0, noise_std: float = NOISE_STD,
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
            "seconds_per_sample": seconds / d.size, "N": N}


#: Schemes :func:`run_batch` runs together (the predictive ones and C alone; the paper's are cheap).
BATCHED = ("c-alone", "predictive-rls", "predictive-rls-noswitch", "predictive-kalman", "predictive-rls+memory")


def _predictor(scheme: str, N: int | None, model, C):
    """The fresh predictor of ``scheme`` (one of :data:`BATCHED`) and its event law (default noise floor),
    or ``None`` for a scheme without switch; :func:`build_controller` and :func:`run_batch` build on it."""
    d = model.d
    if scheme == "c-alone":
        return make_predictor("none", d), None
    if scheme in ("predictive-rls", "predictive-rls-noswitch"):
        return make_predictor("rls", d, loop=(model, C)), EventSwitch() if scheme == "predictive-rls" else None
    if scheme == "predictive-kalman":                   # the period, when known, is its initial guess
        return make_predictor("kalman", d, N=N, Ts=model.Ts), EventSwitch()
    if scheme == "predictive-rls+memory":
        return make_predictor("rls+memory", d, N=N, loop=(model, C)), EventSwitch()
    raise ValueError(f"run_batch runs the schemes {BATCHED}, got {scheme!r}")


def run_batch(scheme: str, d, N: int | None, *, delta=0.0, seed=0, noise_std=NOISE_STD, pixel_size=PIXEL_SIZE,
              Ts: float = 0.04, errors: str = "raise") -> list:
    """:func:`run` of ``scheme`` (one of :data:`BATCHED`) for every row of ``d`` (``(B, n)`` px), all at once.

    ``delta``, ``seed``, ``noise_std`` and ``pixel_size`` are one value per row or one for all.  The
    runs are stepped together (:class:`repswitch.predictive.controller.PredictiveBatch`,
    :func:`repswitch.loop.close_loop_batch`): each result has the arrays :func:`run` returns for
    that row alone, the same numbers, in about half the time per run.  A run that
    diverges raises the ``ValueError`` :func:`run` raises (``errors="return"``: that error takes
    its place in the list, the other runs are complete).  ``seconds_per_sample`` is the batch's
    time per sample and run, not the controller's (:func:`run` measures that).
    """
    check_choice(errors, "errors", ("raise", "return"))
    d = np.atleast_2d(np.asarray(d, dtype=float))
    B, n = d.shape
    per_row = lambda x: np.broadcast_to(np.asarray(x, dtype=float), (B,))  # noqa: E731
    delta, noise_std, pixel_size = per_row(delta), per_row(noise_std), per_row(pixel_size)
    seeds = np.broadcast_to(np.asarray(seed), (B,))
    if not np.all(np.isfinite(noise_std)) or np.any(noise_std < 0):
        raise ValueError(f"noise_std must be >= 0 px, got {noise_std}")
    N = _check_period(scheme, N)
    model = endoscope_axis()
    predictor, law = _predictor(scheme, N, model, 4.0)
    controller = PredictiveBatch(model, predictor, 4.0, 4.0, law, size=B,
                                 noise_std=np.maximum(noise_std, 1e-3) if law is not None else None)
    noise = np.array([np.random.default_rng(int(sd)).normal(0.0, ns, n) if ns else np.zeros(n)
                      for sd, ns in zip(seeds, noise_std)])
    start = time.perf_counter()
    sigs = close_loop_batch(controller, endoscope_axis(Ts), np.zeros(n), d, noise=noise, delta=delta,
                            pixel_size=pixel_size, k_on=int(round(T_ON / Ts)))
    seconds = time.perf_counter() - start
    for sig in sigs:
        if isinstance(sig, ValueError) and errors == "raise":
            raise sig
    return [sig if isinstance(sig, ValueError) else
            {"t": np.arange(n) * Ts, "error": sig["y"].copy(), "switch": np.array(sig["switch"], dtype=float),
             "seconds_per_sample": seconds / (B * n), "N": N} for sig in sigs]     # copies: not views of the batch


def score(res: dict, t0: float = T_SCORE) -> dict:
    """RMS and 95th percentile of ``|error|`` (px) and the closed-switch fraction over ``t >= t0``."""
    k = res["t"] >= t0 - 1e-9
    if k.sum() < 2:
        raise ValueError(f"the run is too short to be scored after t0 = {t0} s")
    e = res["error"][k]
    return {"rms_px": float(np.sqrt(np.mean(e ** 2))), "p95_px": float(np.percentile(np.abs(e), 95)),
            "switch_closed": float(np.mean(res["switch"][k]))}


#: The push's own transitions (its start, its release) and this many s after each are not an echo.
PUSH_SETTLE = 1.0


def push_echo(res_push: dict, res_ref: dict, t_push: float, period: float, hold: float | None = None,
              ramp: float = PUSH_RAMP) -> dict:
    """Push peak and its echo one and two periods later, px: ``max |e_push - e_ref|`` per window.

    The windows are the period that starts with the push, ``[t_push, t_push + T)``, and the two
    periods after it: whatever the push changes in the image error, against the same run without
    the push (same noise), anywhere in those periods.  The echo windows leave out the push's own
    transitions — its movement and, released after ``hold`` s, its release, each with the
    :data:`PUSH_SETTLE` s after it — which a breathing period shorter than the hold would
    otherwise count as an echo.
    """
    diff = np.abs(res_push["error"] - res_ref["error"])
    t = res_push["t"]
    period = check_positive(period, "period")
    own = (t >= t_push - 1e-9) & (t < t_push + ramp + PUSH_SETTLE)
    if hold is not None:
        release = t_push + ramp + check_positive(hold, "hold")
        own |= (t >= release - 1e-9) & (t < release + ramp + PUSH_SETTLE)
    out = {}
    for j, name in enumerate(("push_peak_px", "echo_1_px", "echo_2_px")):
        w = (t >= t_push + j * period - 1e-9) & (t < t_push + (j + 1) * period - 1e-9)
        if not w.any() or t[-1] < t_push + (j + 1) * period - 2 * (t[1] - t[0]):
            raise ValueError(f"the run ends before the window {name} ends ({t_push + (j + 1) * period:.1f} s)")
        if j:
            w &= ~own
        out[name] = float(diff[w].max()) if w.any() else 0.0
    return out


def signals(paths=None, spreads=(0.0, 0.05, 0.1, 0.2), duration: float = 150.0, seed: int = 1,
            Ts: float = 0.04, period_window: float = 30.0, belt: bool = True, axis: str = "auto") -> dict:
    """The study's disturbances: ``name -> {"d": px, "period": s or None, "period_note": str,
    "echo_period": s, "kind": "recording" | "synthetic", "marker": str or None, ...}``.

    Recordings go through :func:`repswitch.io.recordings.load_breathing` (``axis``, default the
    main direction; 100 px robust peak to peak, resampled to ``Ts``); synthetic breathing is
    :func:`synthetic_breathing` at each of ``spreads`` and, with ``belt``, the belt-like signal
    :data:`BELT` (``duration`` s each).  The period given to the period memories is estimated
    from the first ``period_window`` s (:func:`repswitch.replay.estimate_period`), as a user
    would; when that gives no usable period, ``period`` is ``None`` and ``period_note`` says why
    (the schemes that need one, :data:`NEEDS_PERIOD`, are then reported as not run).
    ``echo_period`` sets the windows of :func:`push_echo`: the period, else the median cycle
    length (:func:`repswitch.io.recordings.cycle_lengths`).  ``marker``: the recording's marker
    (its sidecar's ``"marker"``, e.g. ``"LAC"``), ``None`` for synthetic signals.
    """
    from ..io.recordings import cycle_lengths, load_breathing, load_extmarker, recordings

    out = {}
    for path in (recordings() if paths is None else paths):
        _, d = load_breathing(path, Ts=Ts, axis=axis)
        name = getattr(path, "stem", str(path))
        out[name] = dict(_period_of(d, Ts, period_window), d=d, kind="recording",
                         marker=load_extmarker(path).metadata.get("marker"))
    synthetic = [(f"synthetic-{100 * spread:g}%", dict(spread=spread)) for spread in spreads]
    if belt:
        synthetic.append(("synthetic-belt", BELT))
    for name, kw in synthetic:
        d = synthetic_breathing(kw["spread"], duration, Ts, seed, period=kw.get("period", 5.0),
                                amplitude_spread=kw.get("amplitude_spread", 0.0), drift=kw.get("drift", 0.0))
        out[name] = dict(_period_of(d, Ts, period_window), d=d, kind="synthetic", marker=None,
                         spread=float(kw["spread"]))
    for sig in out.values():
        sig["echo_period"] = sig["period"] or float(np.median(cycle_lengths(sig["d"], Ts)))
    return out


def _period_of(d, Ts: float, window: float) -> dict:
    """``{"period": s or None, "period_note": str}`` of the first ``window`` s of ``d``."""
    from ..replay import estimate_period

    try:
        period, corr = estimate_period(d[:int(round(window / Ts))], Ts, full_output=True)
    except ValueError as exc:
        return {"period": None, "period_note": f"first {window:g} s: {exc}"}
    return {"period": period, "period_note": f"first {window:g} s, lag correlation {corr:.2f}"}


def _N(period, Ts: float):
    """The period in samples, ``None`` without one."""
    return None if period is None else int(round(period / Ts))


@dataclass(frozen=True, eq=False)
class RunTask:
    """One run of :func:`study` (a process of its pool runs it, or a batch of its scheme).

    Attributes
    ----------
    scheme, signal : str
        The scheme (:data:`SCHEMES`) and the name of the signal.
    d : ndarray
        The signal's samples, px.
    period : float or None
        The period given to the period memories, s.
    delta : float
        Gain error, eq. (21).
    case : str
        ``"none"``, a push of :data:`PUSHES`, or ``"exact"`` (the periodic signal without measurement noise).
    hold : float or None
        The push's hold, s (:func:`push_profile`; ``None``: held).
    t_push : float
        Start of the push, s.
    seed : int
        Seed of the measurement noise.
    noise_std, pixel_size : float
        The measurement's noise and quantisation, px.
    Ts : float
        Loop period, s.
    """

    scheme: str
    signal: str
    d: np.ndarray
    period: float | None
    delta: float
    case: str
    hold: float | None
    t_push: float
    seed: int
    noise_std: float
    pixel_size: float
    Ts: float

    @property
    def key(self) -> tuple:
        """``(scheme, signal, delta, case)``: the run's row in the study."""
        return self.scheme, self.signal, self.delta, self.case

    def disturbance(self) -> np.ndarray:
        """``d``, with the push of the case added."""
        if self.case in ("none", "exact"):
            return self.d
        return self.d + push_profile(np.arange(self.d.size) * self.Ts, self.t_push, self.hold)


def _task(task: RunTask):
    try:
        res = run(task.scheme, task.disturbance(), _N(task.period, task.Ts), delta=task.delta, seed=task.seed,
                  noise_std=task.noise_std, pixel_size=task.pixel_size, Ts=task.Ts)
    except ValueError as exc:                       # a run that diverges is a row with its reason
        res = exc
    return task.key, res


def _batch_task(args):
    """Runs (:class:`RunTask`) of one scheme with one period ``N`` on signals of one length, stepped together
    (:func:`run_batch`): ``[(key, res), ...]``."""
    scheme, N, tasks, Ts = args
    res = run_batch(scheme, np.array([t.disturbance() for t in tasks]), N, delta=[t.delta for t in tasks],
                    seed=[t.seed for t in tasks], noise_std=[t.noise_std for t in tasks],
                    pixel_size=[t.pixel_size for t in tasks], Ts=Ts, errors="return")
    return [(t.key, r) for t, r in zip(tasks, res)]


def _uses_period(scheme: str) -> bool:
    """Whether the controller of ``scheme`` depends on the period (the period memories; the Kalman
    filter's initial guess)."""
    return scheme in NEEDS_PERIOD or scheme == "predictive-kalman"


def _timing_task(args):
    """Seconds per sample of ``scheme``'s controller, one run of its own on the first ``n`` samples of ``d``."""
    scheme, d, period, n, Ts = args
    return scheme, run(scheme, d[:n], _N(period, Ts), Ts=Ts)["seconds_per_sample"]


def _study_task(args):
    kind, job = args
    if kind == "batch":
        return _batch_task(job)
    if kind == "timing":
        return [_timing_task(job)]
    return [_task(job)]


def _pool_map(fn, tasks, workers: int):
    """``list(map(fn, tasks))``, in ``workers`` processes when ``workers > 1`` (order kept)."""
    if workers == 1 or len(tasks) < 2:
        return list(map(fn, tasks))
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
        return list(pool.map(fn, tasks, chunksize=1))


def study(sigs: dict, schemes=SCHEMES, deltas=(-0.3, 0.0, 0.3), pushes=PUSHES, t_push: float = 90.0,
          workers: int = 2, seed: int = 0, Ts: float = 0.04, keep_runs: bool = False, grid_signals=None) -> dict:
    """Every scheme on every signal: no push at every ``delta``, each push at ``delta = 0``, and the
    exactly periodic signal (``spread`` 0) without measurement noise.

    ``grid_signals``: the names of the signals that get the gain errors and the pushes (default
    all; the others only the run without push at ``delta = 0``), to keep a study of many
    recordings cheap.

    Returns ``{"runs": [...], "summary": {scheme: {...}}, "best": scheme}``.  A row of ``runs``
    has ``scheme``, ``signal``, ``kind``, ``marker``, ``spread``, ``delta``, ``case``, ``R`` and
    the scores; a run that cannot be made — a scheme that needs the period (:data:`NEEDS_PERIOD`)
    on a signal without a usable one, a signal outside a predictor's range, a loop that diverges
    — is a row with ``R`` ``None`` and its ``reason``, never an error of the whole study.  The
    summary holds ``median_R``, ``worst_R`` (recordings, ``delta = 0``), ``median_R_<marker>``
    (the recordings of each marker, e.g. ``median_R_LAC``), ``belt_R`` (the belt-like synthetic
    signal), ``median_R_gain_error``, ``worst_R_gain_error`` (recordings, ``delta = ±0.3``),
    ``max_push_echo_px`` (every push on every signal), ``periodic_R``, ``switch_closed_fraction``
    (largest over the recordings without push), ``us_per_sample`` and ``not_run`` (rows without
    ``R``).  ``best`` is the scheme other than the paper's and the baseline that meets most
    :data:`GOALS` (:func:`goals_met`), the lowest ``median_R`` among equals.  Runs are independent
    and seeded: the result does not depend on ``workers``.  ``keep_runs``: also ``"traces"``,
    every run's :func:`run` result keyed by ``(scheme, signal, delta, case)``, for figures and
    further ratios without running them again (:func:`stored_run`, :func:`delta_sweep`).

    The runs of a scheme of :data:`BATCHED` with one period on signals of one length (the markers of
    one session) are simulated together (:func:`run_batch`, the same numbers as one :func:`run`
    each, in a fraction of the time); their
    ``us_per_sample`` is the controller's time per sample measured on a run of its own (the first
    signal it can run on, at most 100 s), since a run of a batch has no time of its own.  The
    paper's schemes (plain float arithmetic, a few microseconds per sample) run one at a time,
    timed each.
    """
    if "c-alone" not in schemes:
        raise ValueError("schemes must include 'c-alone': every ratio R is taken against it")
    workers = check_int(workers, "workers", minimum=1)
    if 0.0 not in deltas:
        raise ValueError("deltas must include 0 (the reference of the push echoes)")
    grid = set(sigs) if grid_signals is None else set(grid_signals)
    if not grid <= set(sigs):
        raise ValueError(f"grid_signals must be names of sigs, got {sorted(grid - set(sigs))}")
    tasks, reasons = [], {}
    for scheme in schemes:
        for name, s in sigs.items():
            reason = _cannot_run(scheme, s, Ts)
            base = dict(scheme=scheme, signal=name, d=s["d"], period=s["period"], t_push=t_push, seed=seed, Ts=Ts)
            todo = [RunTask(**base, delta=float(dl), case="none", hold=None, noise_std=NOISE_STD, pixel_size=PIXEL_SIZE)
                    for dl in (deltas if name in grid else (0.0,))]
            if name in grid:
                todo += [RunTask(**base, delta=0.0, case=case, hold=hold, noise_std=NOISE_STD, pixel_size=PIXEL_SIZE)
                         for case, hold in pushes.items()]
            if s.get("spread") == 0.0:
                todo.append(RunTask(**base, delta=0.0, case="exact", hold=None, noise_std=0.0, pixel_size=0.0))
            for t in todo:
                why = reason or _too_short(s["d"].size * Ts, t.case, t_push, s.get("echo_period", s["period"]), pushes)
                if why is None:
                    tasks.append(t)
                else:
                    reasons[t.key] = why
    # the runs of a scheme of BATCHED on signals of one length are stepped together (run_batch: the same numbers);
    # their controller's time per sample is measured on a run of its own (100 s)
    jobs, cost = [], []
    groups = {}
    for t in tasks:
        if t.scheme in BATCHED:                     # one batch per scheme, period and length of the signals
            N = _N(t.period, Ts) if _uses_period(t.scheme) else None
            groups.setdefault((t.scheme, N, t.d.size), []).append(t)
        else:
            jobs.append(("task", t))
            cost.append(_cost(t.scheme) * t.d.size)
    for (scheme, N, n), ts in groups.items():
        jobs.append(("batch", (scheme, N, ts, Ts)))
        cost.append(_cost(scheme) * n * (0.5 + 0.5 * len(ts)))
    for scheme in dict.fromkeys(t.scheme for t in tasks if t.scheme in BATCHED):
        first = sigs[next(t.signal for t in tasks if t.scheme == scheme)]
        n_time = min(first["d"].size, int(round(100.0 / Ts)))
        jobs.append(("timing", (scheme, first["d"], first["period"], n_time, Ts)))
        cost.append(_cost(scheme) * n_time)
    order = sorted(range(len(jobs)), key=lambda i: -cost[i])          # the longest first
    done = dict(pair for out_ in _pool_map(_study_task, [jobs[i] for i in order], workers) for pair in out_)
    timing = {k: v for k, v in done.items() if isinstance(k, str)}
    results = {}
    for t in tasks:                                                     # the order of the tasks
        res = done[t.key]
        if isinstance(res, ValueError):
            reasons[t.key] = f"the run failed: {res}"
            continue
        if t.scheme in timing:
            res = dict(res, seconds_per_sample=timing[t.scheme])
        results[t.key] = res
    rows = []
    for scheme in schemes:
        for name, s in sigs.items():
            for key in [k for k in list(results) + list(reasons) if k[:2] == (scheme, name)]:
                delta, case = key[2:]
                row = dict(scheme=scheme, signal=name, kind=s["kind"], marker=s.get("marker"), spread=s.get("spread"),
                           delta=delta, case=case)
                base = results.get(("c-alone", name, delta, case))
                if key in reasons or base is None:
                    rows.append(dict(row, R=None, reason=reasons.get(key, "C alone failed on this run")))
                    continue
                res = results[key]
                row.update(score(res), us_per_sample=1e6 * res["seconds_per_sample"])
                row["R"] = row["rms_px"] / score(base)["rms_px"]
                ref = results.get((scheme, name, 0.0, "none"))
                if case in pushes and ref is not None:
                    row.update(push_echo(res, ref, t_push, s.get("echo_period", s["period"]), pushes[case]))
                rows.append(row)
    summary = {s: _summary([r for r in rows if r["scheme"] == s]) for s in schemes}
    candidates = [s for s in schemes if s not in ("c-alone", "prc+c", "prc+c+switch")
                  and np.isfinite(summary[s]["median_R"])]             # a scheme that ran on some recording
    best = min(candidates, key=lambda s: (-len(goals_met(summary[s])), summary[s]["median_R"])) if candidates else None
    out = {"runs": rows, "summary": summary, "best": best}
    if keep_runs:
        out["traces"] = results
    return out


def _too_short(duration: float, case: str, t_push: float, period: float | None, pushes: dict) -> str | None:
    """Why a record of ``duration`` s cannot be scored for ``case``, or ``None``: a run is scored
    from :data:`T_SCORE` s on (:func:`score`), a push at ``t_push`` by three periods of echo
    windows from there (:func:`push_echo`)."""
    need, what = T_SCORE, f"scored from t = {T_SCORE:g} s on"
    if case in pushes and period:
        need, what = max(need, t_push + 3 * period), f"a push at {t_push:g} s and three periods of {period:.2f} s after it"
    if duration <= need:
        return f"the record ({duration:.1f} s) is too short for {case!r}: it must last more than {need:.1f} s ({what})"
    return None


def _cannot_run(scheme: str, sig: dict, Ts: float) -> str | None:
    """Why ``scheme`` cannot run on the signal ``sig`` (no usable period for a scheme that needs one,
    a period outside its predictor's range), or ``None``."""
    if scheme in NEEDS_PERIOD and sig["period"] is None:
        return f"no usable period ({sig['period_note']})"
    return _build_error(scheme, _N(sig["period"], Ts))


@functools.lru_cache(maxsize=None)
def _build_error(scheme: str, N: int | None) -> str | None:
    """The error :func:`build_controller` raises for ``(scheme, N)``, or ``None``."""
    try:
        build_controller(scheme, N)
    except ValueError as exc:
        return str(exc)
    return None


def _cost(scheme: str) -> float:
    """Relative cost per sample of a scheme (for the order of the study's tasks only)."""
    return 1.0 if scheme.startswith("predictive") else 0.15


def stored_run(out: dict, scheme: str, name: str, N: int, delta: float = 0.0, case: str = "none"):
    """The run of ``study(..., keep_runs=True)`` for ``(scheme, name, delta, case)`` if it was made with
    period ``N`` (samples; any ``N`` for a scheme whose controller does not use it), else ``None``:
    :func:`run` with the same arguments returns the same arrays
    (runs are seeded and deterministic), so a figure may use it instead of running it again."""
    res = out.get("traces", {}).get((scheme, name, float(delta), case))
    return res if res is not None and (res.get("N") == N or not _uses_period(scheme)) else None


def _sweep_task(args):
    """RMS after :data:`T_SCORE` of ``scheme`` at each of ``deltas`` (``None``: diverged), one batch or one run each."""
    scheme, d, N, deltas, Ts, must_run = args
    if scheme in BATCHED and len(deltas) > 1:
        runs = run_batch(scheme, np.tile(d, (len(deltas), 1)), N, delta=deltas, Ts=Ts, errors="return")
    else:
        runs = []
        for dl in deltas:
            try:
                runs.append(run(scheme, d, N, delta=dl, Ts=Ts))
            except ValueError as exc:
                runs.append(exc)
    out = []
    for res in runs:
        if not isinstance(res, ValueError):
            try:
                out.append(score(res)["rms_px"])
                continue
            except ValueError as exc:               # too short to be scored
                res = exc
        if must_run:
            raise res
        out.append(None)
    return out


def delta_sweep(d, N: int, schemes, deltas, out: dict | None = None, name: str | None = None,
                workers: int = 2, Ts: float = 0.04) -> dict:
    """``{scheme: [R(delta) for delta in deltas]}`` with adaptation on: the RMS image error after
    :data:`T_SCORE` of ``scheme`` over that of ``c-alone`` at the same constant gain error, on the
    disturbance ``d`` with period ``N``; a run that diverges gives ``inf`` (``c-alone`` must not).

    Runs already in ``out`` (``study(..., keep_runs=True)``, signal ``name``, no push) are taken
    from it, the others are run in ``workers`` processes (those of a scheme of :data:`BATCHED`
    together, :func:`run_batch`); ``c-alone`` is run once per ``delta``.  The same numbers as
    ``score(run(scheme, d, N, delta=delta))["rms_px"] / score(run("c-alone", d, N, delta=delta))["rms_px"]``.
    """
    d = np.asarray(d, dtype=float)
    deltas = [float(x) for x in deltas]
    workers = check_int(workers, "workers", minimum=1)
    rms, tasks = {}, []
    for scheme in ("c-alone",) + tuple(s for s in schemes if s != "c-alone"):
        todo = []
        for dl in deltas:
            res = stored_run(out, scheme, name, N, dl) if out is not None and name is not None else None
            if res is not None:
                rms[scheme, dl] = score(res)["rms_px"]
            elif dl not in todo:
                todo.append(dl)
        if todo:
            tasks.append((scheme, d, N, todo, Ts, scheme == "c-alone"))
    tasks.sort(key=lambda t: -_cost(t[0]) * (0.5 + 0.5 * len(t[3]) if t[0] in BATCHED else len(t[3])))
    for t, values in zip(tasks, _pool_map(_sweep_task, tasks, workers)):
        rms.update({(t[0], dl): v for dl, v in zip(t[3], values)})
    return {scheme: [np.inf if rms[scheme, dl] is None else rms[scheme, dl] / rms["c-alone", dl] for dl in deltas]
            for scheme in schemes}


#: Resolution of the bisection of :func:`frozen_certificate` on each side of the certified interval.
CERTIFICATE_TOL = 0.001


def frozen_certificate(name: str, d, period: float, C: float = 4.0, Ts: float = 0.04, stored: dict | None = None) -> dict:
    """The frozen-loop certificate of the ``rls+memory`` predictor trained on the recording ``d``.

    The predictor (period ``round(period / Ts)`` samples) runs once over ``d`` in the scheme with the
    event law from ``k = 0`` (0.5 px noise, seed 0, 1 px quantisation) and is frozen with what it
    learnt; its loop (the polytope of its :class:`~repswitch.predictive.design.PredictiveDesign`) is then
    certified by the multiplier test (:func:`repswitch.predictive.closedloop.certified_interval`, bisection to
    :data:`CERTIFICATE_TOL`) inside the per-mode spectral-radius intervals (``mode_intervals(modes,
    reach=1.5)``).

    ``stored``: a row of an earlier search, ``delta_min``, ``delta_max`` and ``loop_sha256`` (the
    :attr:`~repswitch.robustness.polytope.AffineModes.sha256` of the loop it was found for).  If the
    loop trained here is that loop, bit for bit, the stored interval is certified again by one
    multiplier test (its certificate re-checked by ``eigvalsh`` like every other) instead of being
    searched: the interval is the same, only its maximality is not searched again.  Otherwise (another
    loop, or a certificate that fails) the interval is searched.

    Returns the notebook's row: ``recording``, ``scale``, ``delta_min``, ``delta_max``, both modes'
    stable intervals, ``loop_sha256``, ``certificate`` (``"stored interval"`` or ``"searched"``),
    ``solves`` and ``seconds`` (the certification alone).
    """
    from ..predictive.closedloop import certified_interval
    from ..predictive.controller import simulate_predictive
    from ..predictive.design import PredictiveDesign
    from ..robustness.bounds.spectral import mode_intervals
    from ..robustness.quadratic.kyp import MultiplierTest

    model = endoscope_axis(Ts)
    d = np.asarray(d, dtype=float)
    predictor = make_predictor("rls+memory", model.d, N=int(round(period / Ts)), loop=(model, C))
    design = PredictiveDesign(model, predictor, C, switching=EventSwitch())
    simulate_predictive(design.controller(), np.zeros_like(d), d,
                        noise=np.random.default_rng(0).normal(0, NOISE_STD, d.size), pixel_size=PIXEL_SIZE)
    t0 = time.perf_counter()
    modes = design.polytope("input")
    intervals = mode_intervals(modes, reach=1.5)
    found = None
    digest = modes.sha256
    if stored is not None and stored.get("loop_sha256") == digest:
        lo, hi = float(stored["delta_min"]), float(stored["delta_max"])
        if MultiplierTest(modes)(lo, hi).certified:
            found = (lo, hi, 1, "stored interval")
    if found is None:
        res = certified_interval(design, tol=CERTIFICATE_TOL, modes=modes, intervals=intervals)
        found = (res.delta_min, res.delta_max, res.solves, "searched")
    (lo1, hi1), (lo2, hi2) = intervals
    return dict(recording=name, scale=design.predictor.scale, delta_min=found[0], delta_max=found[1],
                open_mode_stable=f"[{lo1:.3f}, {hi1:.3f}]", event_mode_stable=f"[{lo2:.3f}, {hi2:.3f}]",
                loop_sha256=digest, certificate=found[3], solves=found[2], seconds=time.perf_counter() - t0)


def _certificate_task(args):
    return frozen_certificate(*args)


def frozen_certificates(sigs: dict, names, workers: int = 2, C: float = 4.0, Ts: float = 0.04,
                        stored: dict | None = None) -> list[dict]:
    """:func:`frozen_certificate` of every recording in ``names`` (in that order), ``workers`` at a time.

    ``stored``: the ``values`` of a stored search (``data/frozen_certificates_rls_memory.json``,
    written by ``benchmarks/frozen_certificates.py``): ``C``, ``Ts``, ``tol`` and ``rows``, one per
    recording name; a recording without a row is searched.  A stored search of another ``C``,
    ``Ts`` or tolerance is refused.
    """
    workers = check_int(workers, "workers", minimum=1)
    rows = {}
    if stored is not None:
        for key, value in (("C", C), ("Ts", Ts), ("tol", CERTIFICATE_TOL)):
            if key not in stored or not np.isclose(float(stored[key]), float(value), rtol=0.0, atol=1e-12):
                raise ValueError(f"stored: the stored certificates are for {key} = {stored.get(key)!r}, "
                                 f"these for {key} = {value!r}")
        rows = stored.get("rows", {})
    tasks = [(n, sigs[n]["d"], sigs[n]["period"], C, Ts, rows.get(n)) for n in names]
    order = sorted(range(len(tasks)), key=lambda i: -tasks[i][2])    # the longest period (largest loop) first
    done = dict(zip(order, _pool_map(_certificate_task, [tasks[i] for i in order], workers)))
    return [done[i] for i in range(len(tasks))]


def goals_met(summary: dict) -> list[str]:
    """The names of :data:`GOALS` that a scheme's summary meets."""
    ok = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b}
    return [k for k, (op, bound) in GOALS.items() if k in summary and ok[op](summary[k], bound)]


def _summary(rows) -> dict:
    ran = [r for r in rows if r["R"] is not None]
    rec = [r for r in ran if r["kind"] == "recording" and r["case"] == "none"]
    rec0 = [r["R"] for r in rec if r["delta"] == 0.0]
    recd = [r["R"] for r in rec if r["delta"] != 0.0]
    echoes = [max(r["echo_1_px"], r["echo_2_px"]) for r in ran if "echo_1_px" in r]
    exact = [r["R"] for r in ran if r["case"] == "exact"]
    belt = [r["R"] for r in ran if r["signal"] == "synthetic-belt" and r["case"] == "none" and r["delta"] == 0.0]
    closed = [r["switch_closed"] for r in rec if r["delta"] == 0.0]
    nan = float("nan")
    out = {"median_R": float(np.median(rec0)) if rec0 else nan, "worst_R": float(np.max(rec0)) if rec0 else nan}
    for marker in sorted({r["marker"] for r in rec if r["marker"]}):
        out[f"median_R_{marker}"] = float(np.median([r["R"] for r in rec if r["delta"] == 0.0 and r["marker"] == marker]))
    out.update({"belt_R": float(belt[0]) if belt else nan,
                "median_R_gain_error": float(np.median(recd)) if recd else nan,
                "worst_R_gain_error": float(np.max(recd)) if recd else nan,
                "max_push_echo_px": float(np.max(echoes)) if echoes else nan,
                "periodic_R": float(exact[0]) if exact else nan,
                "switch_closed_fraction": float(np.max(closed)) if closed else nan,
                "us_per_sample": float(np.mean([r["us_per_sample"] for r in ran])) if ran else nan,
                "not_run": len(rows) - len(ran)})
    return out


def oracle_linear_R(d, N: int, seed: int = 0, Ts: float = 0.04, baseline: dict | None = None) -> dict:
    """What the best *fixed* predictor of the ``rls+memory`` structure would reach on ``d``.

    The regression of :class:`repswitch.predictive.predictors.RLSPredictor` (same regressors, same
    sensitivity weighting) is fitted by least squares on the whole record at once, with the
    *clean* future as target: a non-causal oracle, no adaptation, no robustness bound.  It is then
    frozen in the scheme and run under the study's measurement model.  Returns ``R`` (against C
    alone), the bound's ``scale`` that this predictor would need, and the fitted ``theta``: a
    reference for what is lost to causality, adaptation and the bound.  ``baseline``: the run of
    ``c-alone`` on ``d`` with the same ``seed`` if already made (:func:`run`, e.g. from
    :func:`stored_run`); C alone does not depend on the activation time, so it is the same run.
    """
    from scipy import signal as sps

    from ..predictive.predictors import sensitivity
    from ..predictive.controller import simulate_predictive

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
    pred.theta, pred.theta_used, pred.scale, pred.adapt = theta, theta, 1.0, False
    rms = {}
    if baseline is not None:
        if np.asarray(baseline["error"]).shape != d.shape:
            raise ValueError("baseline must be the run of c-alone on d")
        rms["c-alone"] = score(baseline)["rms_px"]
    for name, p in (("oracle", pred), ("c-alone", make_predictor("none", h))):
        if name in rms:
            continue
        ctrl = PredictiveController(model, p, reset_predictor=False)
        res = simulate_predictive(ctrl, np.zeros_like(d), d, noise=noise, pixel_size=PIXEL_SIZE, Ts=Ts)
        rms[name] = score({"t": res.t, "error": res.error, "switch": res.switch})["rms_px"]
    return {"R": rms["oracle"] / rms["c-alone"], "scale_needed": scale, "theta": theta.tolist()}
