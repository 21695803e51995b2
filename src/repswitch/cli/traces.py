"""``repswitch record-traces`` (the emulated test-bed recordings of ``data/``) and ``repswitch replay``.

``replay`` follows the output policy of :mod:`repswitch.io.output`: every option is checked first, in
its own terms and with its allowed range (the loop period ``--Ts`` against the feedback ``C = 4`` the
replay uses, ``--period`` against the ``N`` it gives, ``--t-on`` against the record), the output path
next, then the trace is read and sized (``--scale``, ``--peak-to-peak``: at most
:data:`~repswitch.io.recordings.MAX_DISPLACEMENT_PX`), the loop simulated and checked (finite,
bounded, the RMS window inside the record), and only then is the CSV written, atomically.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from .._validate import check_finite, check_positive
from ..design import ControllerDesign, period_samples
from ..filters import paper_q
from ..plants import endoscope_axis
from ..io.output import check_finite_columns, check_output_dir, check_output_path, dumps
from ..predictive.design import PredictiveDesign
from ..predictive.predictors import PREDICTORS
from ..replay import WEAK_CORRELATION, estimate_period, replay, replay_predictive, rms_before_after
from ..signals import resample_linear
from ..schemes import CSV_COLUMNS, SCHEME_ALIASES, SCHEMES
from ..switching import DEFAULT_NOISE_STD
from ..io.paths import checkout_data_dir
from ..io.recordings import MAX_DISPLACEMENT_PX, MIN_MOTION_PX, is_extmarker
from ..io.traces import MAX_NOISE_PX, find_sidecar, load_motion, load_trace
from .design import add_design_option, design_file, record
from ..io.designfile import plant_record


#: Loop sampling period of ``replay`` without ``--Ts`` or ``--design`` (the endoscope's camera, §III-A).
REPLAY_TS = 0.04


def register(sub) -> None:
    p = sub.add_parser("record-traces", help="record the emulated test-bed experiments (Fig. 13) into DIR",
                       description="Run the Fig. 13 experiments and the open-loop recordings on the emulated "
                                   "test bed (repswitch.testbed) and write CSV + JSON sidecars + MANIFEST. "
                                   "Deterministic: `make data` regenerates data/ bit for bit.")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.set_defaults(func=run_record)

    p = sub.add_parser("replay", help="replay a recorded open-loop motion through a scheme",
                       description="Use a recorded target motion (a trace of data/ or any CSV of time and "
                                   "displacement, resampled to the loop rate) as the output disturbance of the "
                                   "control model and write the same columns as `repswitch simulate`.")
    p.add_argument("--trace", required=True, help="CSV file (with or without a JSON sidecar)")
    p.add_argument("--time-column", default=None, help="time column (default: the sidecar's, else 't')")
    p.add_argument("--value-column", default=None,
                   help="displacement column (default: the sidecar's primary column, else the only other column)")
    p.add_argument("--time-unit", choices=("s", "ms"), default=None,
                   help="unit of the time column for a CSV without sidecar (default s)")
    p.add_argument("--scale", type=float, default=1.0, help="factor from the value's unit to px (default 1)")
    p.add_argument("--period", default=None,
                   help="period of the motion, s, or 'auto' (lag correlation of the first 30 s, periods up to 15 s); "
                        "default: the sidecar's, else estimated from the whole record")
    p.add_argument("--scheme", choices=SCHEMES + tuple(SCHEME_ALIASES) + ("c-alone", "predictive"), default="switching",
                   help="the paper's schemes (feedback = prc+c: PRC + C, Fig. 4; switching = prc+c+switch: "
                        "Fig. 6), c-alone (C alone, the baseline) or predictive (repswitch.predictive.controller)")
    p.add_argument("--predictor", choices=PREDICTORS, default="rls+memory",
                   help="predictor of the predictive scheme (default rls+memory)")
    p.add_argument("--axis", default="auto", choices=("auto", "x", "y", "z"),
                   help="axis of an ExtMarker recording (default auto: the direction of the largest breathing motion, "
                        "repswitch.io.recordings.main_direction)")
    p.add_argument("--peak-to-peak", type=float, default=100.0,
                   help="robust peak to peak (px) an ExtMarker recording is scaled to (default 100)")
    p.add_argument("--delta", type=float, default=0.0, help="gain error of the plant, P = (1 + delta) P̂")
    p.add_argument("--t-on", type=float, default=None,
                   help="activation of the PRC, s (default: one period; predictive: 5 s)")
    p.add_argument("--Ts", type=float, default=None, help=f"loop sampling period, s (default {REPLAY_TS:g})")
    p.add_argument("--noise-std", type=float, default=None,
                   help=f"measurement noise (px) the switch threshold is set for (default: the sidecar's "
                        f"detection noise, else {DEFAULT_NOISE_STD:g})")
    p.add_argument("--out", required=True, help="output CSV file")
    add_design_option(p)
    p.set_defaults(func=run_replay)


def run_record(args) -> int:
    from ..testbed.fig13 import record

    out = Path(str(args.out))
    if str(args.out).strip() and out.resolve() == checkout_data_dir().resolve():
        pass                                  # the documented regeneration of the repository's data/
    else:                                     # anywhere else: a folder outside data/ and the notebooks
        check_output_dir(args.out, "--out", forbidden=[checkout_data_dir().parent / "notebooks"])
    written = record(args.out)
    print(json.dumps({"out": str(args.out), "files": [p.name for p in written]}))
    return 0


def _sidecar_noise(meta) -> float | None:
    """Detection noise plus quantisation (px) of an emulator recording, if the sidecar says (keys checked
    by :func:`~repswitch.io.traces.check_sidecar`)."""
    par = meta.get("emulator", {}).get("parameters", {})
    if "detection_noise_std_px" not in par:
        return None
    return math.hypot(par["detection_noise_std_px"], par.get("pixel_size_px", 0.0) / math.sqrt(12.0))  # no overflow


def _motion(args):
    """``(displacement px on the loop grid, period s or None, noise px or None, the option that sizes it)``
    from the trace file (``--peak-to-peak`` for an ExtMarker recording, ``--scale`` otherwise)."""
    path = Path(args.trace)
    if is_extmarker(path):
        from ..io.recordings import load_breathing

        _, d = load_breathing(path, Ts=args.Ts, axis=args.axis, peak_to_peak=args.peak_to_peak)   # resampled
        return d, None, None, "--peak-to-peak"
    if find_sidecar(path) is None:
        t, x = load_motion(path, args.time_column or "t", args.value_column, args.time_unit or "s", args.scale)
        return resample_linear(t, x, args.Ts)[1], None, None, "--scale"
    trace = load_trace(path)  # validated; its time column is converted to s
    meta = trace.metadata
    tcol = meta.get("time_column", "t")
    if args.time_column not in (None, tcol):
        raise ValueError(f"--time-column {args.time_column!r}: the sidecar's time column is {tcol!r}")
    if args.time_unit not in (None, meta["units"][tcol]):
        raise ValueError(f"--time-unit {args.time_unit} contradicts the sidecar's unit {meta['units'][tcol]!r}")
    vcol = args.value_column or meta.get("primary_column")
    if vcol is None:
        raise ValueError(f"give --value-column (one of {meta['columns']})")
    with np.errstate(over="ignore"):
        x = trace[vcol] * args.scale
    return resample_linear(trace.t, x, args.Ts)[1], meta.get("period_s"), _sidecar_noise(meta), "--scale"


AUTO_WINDOW_S = 30.0
#: Without a period, the RMS after activation is taken from this many s after it (two periods otherwise).
NO_PERIOD_SETTLE_S = 10.0


def _period_option(arg):
    """``--period`` as given: ``None`` (the default), ``"auto"`` or a number of s ``> 0``."""
    if arg is None or str(arg).strip().lower() == "auto":
        return None if arg is None else "auto"
    try:
        value = float(arg)
    except ValueError:
        raise ValueError(f"--period must be a number of seconds > 0 or 'auto', got {arg!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"--period must be a number of seconds > 0 or 'auto', got {arg!r}")
    return value


def _period(arg, sidecar_period, d, Ts) -> tuple[float, str, float | None]:
    """``--period`` (checked by :func:`_period_option`): a number of s, ``auto`` (first 30 s), or the default
    (sidecar's, else the record).  Returns the period, where it came from and, when estimated, its lag
    correlation."""
    if isinstance(arg, float):
        return arg, "given", None
    if arg is None and sidecar_period:
        return float(sidecar_period), "sidecar", None
    window = d if arg is None else d[:int(round(AUTO_WINDOW_S / Ts))]
    source = "estimated from the whole record" if arg is None else f"estimated from the first {AUTO_WINDOW_S:g} s"
    try:
        period, corr = estimate_period(window, Ts, full_output=True)
    except ValueError as exc:
        raise ValueError(f"--period {arg or '(default)'}: {exc} with --period SECONDS") from None
    if corr < WEAK_CORRELATION:
        print(f"warning: weak periodicity, the period {period:.3f} s {source} has a lag correlation of only "
              f"{corr:.2f} (< {WEAK_CORRELATION}); check it or give --period", file=sys.stderr)
    return period, source, corr


def _noise_std(arg, sidecar_noise, scheme: str) -> float:
    """``--noise-std`` as given (0 included), else the sidecar's, else the default."""
    value = arg if arg is not None else (sidecar_noise if sidecar_noise is not None else DEFAULT_NOISE_STD)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"--noise-std must be a finite number of px >= 0, got {value:g}")
    if value == 0 and scheme == "switching":
        raise ValueError("--noise-std must be > 0 px for the switching scheme (prc+c+switch): its threshold "
                         "sigma = kappa std(S) is designed from the noise level, got 0")
    return float(value)


#: The options a design file replaces (:func:`repswitch.cli.design.design_file`).
DESIGN_OPTIONS = {"--Ts": "Ts", "--period": "period", "--noise-std": "noise_std"}


def _check_options(args):
    """Every option of ``replay`` that can be checked before the trace is read, named with its range; the
    design file of ``--design`` read and checked (returned, else ``None``), ``args.Ts`` set."""
    source = design_file(args, DESIGN_OPTIONS)
    if source is not None and SCHEME_ALIASES.get(args.scheme, args.scheme) not in SCHEMES:
        raise ValueError(f"--scheme {args.scheme} cannot be combined with --design {args.design}: the design file is "
                         f"a design of the paper's schemes ({', '.join(SCHEMES)}); the predictive scheme and C alone "
                         "are replayed on the endoscope axis")
    if args.Ts is None:
        args.Ts = REPLAY_TS if source is None else source.design.Ts
    check_positive(args.Ts, "--Ts")
    if not (math.isfinite(args.scale) and args.scale != 0 and abs(args.scale) <= MAX_DISPLACEMENT_PX):
        raise ValueError(f"--scale must be a finite non-zero number of px per unit of the value column, at most "
                         f"{MAX_DISPLACEMENT_PX:g} in size, got {args.scale:g}")
    if not (math.isfinite(args.peak_to_peak) and MIN_MOTION_PX <= args.peak_to_peak <= MAX_DISPLACEMENT_PX):
        raise ValueError(f"--peak-to-peak must be a number of px in [{MIN_MOTION_PX:g}, {MAX_DISPLACEMENT_PX:g}], "
                         f"got {args.peak_to_peak:g}")
    check_finite(args.delta, "--delta")
    if args.t_on is not None and not (math.isfinite(args.t_on) and args.t_on >= 0):
        raise ValueError(f"--t-on must be a finite number of seconds >= 0, got {args.t_on:g}")
    if args.noise_std is not None and not (math.isfinite(args.noise_std) and 0 <= args.noise_std <= MAX_NOISE_PX):
        raise ValueError(f"--noise-std must be a number of px in [0, {MAX_NOISE_PX:g}], got {args.noise_std:g}")
    args.period = _period_option(args.period)
    path = Path(args.trace)
    if path.is_dir():
        raise ValueError(f"--trace {path}: is a directory; give a CSV file")
    if not path.is_file():
        raise ValueError(f"--trace {path}: file not found")
    if source is None:          # a design file's C is checked against its own model
        _check_loop_rate(args.Ts)
    return source


def _check_loop_rate(Ts: float) -> None:
    """Refuse a ``--Ts`` at which the replay's feedback ``C`` (the paper's 4; ``replay`` has no ``--C``) does not
    stabilise ``P̂ = Ts z^-4 / (1 - z^-1)``; the message gives the largest ``--Ts`` that it stabilises."""
    from ..predictive.predictors.bound import sensitivity

    def stable(h):
        try:
            sensitivity(endoscope_axis(h), REPLAY_C)
        except ValueError:
            return False
        return True

    if stable(Ts):
        return
    lo, hi = 0.0, Ts          # the loop is stable for a small enough Ts (C Ts -> 0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    raise ValueError(f"--Ts must be < {hi:.4g} s: at --Ts {Ts:g} s the feedback C = {REPLAY_C:g} of the replayed "
                     f"schemes (the paper's gain; replay has no --C) does not stabilise P̂ = Ts z^-4/(1 - z^-1)")


#: Feedback gain of every replayed scheme (the paper's ``C = 4``; ``replay`` has no option for it).
REPLAY_C = 4.0


def _check_record(d, period: float | None, Ts: float, scheme: str, predictor: str, t_on, period_from: str,
                  designed: bool = False) -> None:
    """Periods, record length and the RMS window in the options' terms, before the loop is simulated
    (``period`` None: a predictor that needs none, the RMS taken from :data:`NO_PERIOD_SETTLE_S` after ``t_on``;
    ``designed``: the period is a design file's ``N Ts``, whose ``N`` its design has checked)."""
    if period is None:
        k_on = int(round((5.0 if t_on is None else t_on) / Ts))
        t0 = k_on * Ts + NO_PERIOD_SETTLE_S
        if (d.size - 1) * Ts < t0 + Ts - 1e-9:
            raise ValueError(f"--t-on {'(default) ' if t_on is None else ''}{k_on * Ts:g} s: without a period the RMS "
                             f"under control is taken from t_on + {NO_PERIOD_SETTLE_S:g} s = {t0:g} s, but the record "
                             f"ends at {(d.size - 1) * Ts:g} s; give a smaller --t-on, or a longer trace")
        return
    if 2 * period > d.size * Ts:
        raise ValueError(f"--trace: the record gives {d.size} samples at --Ts {Ts:g} s ({d.size * Ts:g} s); two "
                         f"periods of {period:g} s ({period_from}) are needed: a longer trace or a shorter --period")
    N = int(round(period / Ts))
    if scheme in ("predictive", "c-alone") and predictor in ("memory", "rls+memory"):
        need = paper_q().m + endoscope_axis(Ts).d + (predictor == "rls+memory")
        who = f"the {predictor} predictor (Q z^-(N - h) causal{', one sample to fit' if predictor == 'rls+memory' else ''})"
    elif scheme in ("predictive", "c-alone"):
        need, who = 1, "the predictive scheme"
    else:
        need, who = (1 if designed else paper_q().m + endoscope_axis(Ts).d), "the PRC (P̂^-1 Q z^-N causal)"
    if N < need:
        raise ValueError(f"{period_from} {period:g} s at --Ts {Ts:g} s gives N = round(period / Ts) = {N} samples "
                         f"per period; {who} needs N >= {need}: a period >= {(need - 0.5) * Ts:g} s or "
                         f"--Ts <= {period / (need - 0.5):g} s")
    if d.size < 2 * N:
        raise ValueError(f"--trace: the record gives {d.size} samples at --Ts {Ts:g} s ({d.size * Ts:g} s); two "
                         f"periods of {period:g} s ({2 * N} samples) are needed: a longer trace or a shorter --period")
    default_on = 5.0 if scheme in ("predictive", "c-alone") else N * Ts
    k_on = int(round((default_on if t_on is None else t_on) / Ts))
    t0 = k_on * Ts + 2 * period
    if (d.size - 1) * Ts < t0 + Ts - 1e-9:
        raise ValueError(f"--t-on {'(default) ' if t_on is None else ''}{k_on * Ts:g} s: the RMS under control is "
                         f"taken from t_on + 2 periods = {t0:g} s, but the record ends at {(d.size - 1) * Ts:g} s; "
                         "give a smaller --t-on (or --period), or a longer trace")


def run_replay(args) -> int:
    source = _check_options(args)
    check_output_path(args.out, "--out", inputs=[args.trace])   # not the trace, its sidecar nor data/
    try:
        d, period, noise, size_option = _motion(args)
    except ValueError as exc:
        raise ValueError(f"--trace {args.trace} at --Ts {args.Ts:g} s: {exc}") from None
    peak = float(np.max(np.abs(d))) if d.size else 0.0
    if not peak <= MAX_DISPLACEMENT_PX:
        raise ValueError(f"{size_option}: the motion reaches {peak:.3g} px, more than {MAX_DISPLACEMENT_PX:g} px; "
                         f"give a smaller {size_option}")
    spread = float(np.ptp(d)) if d.size else 0.0
    if not spread >= MIN_MOTION_PX:
        raise ValueError(f"{size_option}: the motion's peak to peak is {spread:.3g} px, less than {MIN_MOTION_PX:g} px: "
                         f"nothing to cancel (check --value-column and {size_option})")
    scheme = SCHEME_ALIASES.get(args.scheme, args.scheme)
    if source is not None:
        design = source.design
        noise_std = design.noise_std
        _check_design_period(period, design, args.design)
        period, period_source, period_corr = design.N * design.Ts, "design file", None
        period_from = "the design file's N Ts"
    else:
        noise_std = _noise_std(args.noise_std, noise, scheme)
        period_from = "--period" if isinstance(args.period, float) else (
            "the sidecar's period_s" if args.period is None and period else "the estimated period")
        try:
            period, period_source, period_corr = _period(args.period, period, d, args.Ts)
        except ValueError as exc:               # no usable period: an error only for a scheme that needs one
            if args.period not in (None, "auto") or scheme not in ("predictive", "c-alone") \
                    or (scheme == "predictive" and args.predictor in ("memory", "rls+memory")):
                raise
            period, period_source, period_corr = None, f"not needed, none found ({exc})", None
    _check_record(d, period, args.Ts, scheme, "none" if scheme == "c-alone" else args.predictor, args.t_on,
                  period_from, designed=source is not None)
    period_text = "none" if period is None else f"{period:g} s"
    try:
        N = None if period is None else period_samples(period, args.Ts)      # the period in loop samples
        with np.errstate(over="ignore", invalid="ignore"):   # a diverged loop is reported below, once
            if scheme in ("predictive", "c-alone"):
                predictive = PredictiveDesign.for_recording(
                    period, args.Ts, predictor="none" if scheme == "c-alone" else args.predictor, noise_std=noise_std,
                    switching="none" if scheme == "c-alone" else "event")
                res = replay_predictive(d, args.Ts, predictive, t_on=args.t_on, delta=args.delta)
                design_entry = {"plant": plant_record(endoscope_axis(args.Ts)), "N": N, "period": period,
                                "predictive": dict(res.settings, N=N)}    # N: the period given, in samples
            else:
                if source is None:
                    design = ControllerDesign.for_recording(period, args.Ts, noise_std=noise_std)
                res = replay(d, args.Ts, scheme, design, t_on=args.t_on, delta=args.delta)
                design_entry = record(design, source)
    except ValueError as exc:   # the options of the run, in the user's terms, before the library's reason
        given = f"--design {args.design}" if source is not None else (
            f"--noise-std {noise_std:g}, --period {period_text}, --Ts {args.Ts:g} s")
        raise ValueError(f"--scheme {args.scheme}, --delta {args.delta:g}, {given}: {exc}") from None
    check_finite_columns(res, getattr(res, "COLUMNS", CSV_COLUMNS),
                         f"--scheme {args.scheme}, --delta {args.delta:g}, --noise-std {noise_std:g}, "
                         f"--period {period_text}, --scale {args.scale:g}", undefined=getattr(res, "UNDEFINED", ()))
    t0 = res.settings["t_on"] + (2 * period if period else NO_PERIOD_SETTLE_S)
    before, after = rms_before_after(res, t0)          # checked before anything is written
    summary = dumps({"out": args.out, "scheme": args.scheme, "period_s": period, "period_source": period_source,
                     "period_lag_correlation": None if period_corr is None else round(period_corr, 3),
                     "N": N if scheme in ("predictive", "c-alone") else res.settings["N"],
                     "samples": int(d.size), "rms_window_s": [round(t0, 6), round(float(res.t[-1]), 6)],
                     "rms_before_px": round(before, 4), "rms_after_px": round(after, 4),
                     "reduction_factor": round(before / after, 3) if after > 0 else None,
                     "design": design_entry})
    res.to_csv(args.out)
    print(summary)
    return 0


def _check_design_period(sidecar_period, design, path) -> None:
    """Warn when the trace's sidecar gives a period that is not the design file's ``N`` samples."""
    if sidecar_period and int(round(float(sidecar_period) / design.Ts)) != design.N:
        print(f"warning: the trace's sidecar gives the period {float(sidecar_period):g} s = "
              f"{float(sidecar_period) / design.Ts:.4g} samples of Ts = {design.Ts:g} s, the design file {path} has "
              f"N = {design.N} ({design.N * design.Ts:g} s): the PRC learns the design's period", file=sys.stderr)
