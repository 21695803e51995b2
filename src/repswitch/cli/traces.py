"""``repswitch record-traces`` (the emulated test-bed recordings of ``data/``) and ``repswitch replay``."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from ..design import ControllerDesign
from ..io.output import check_finite_columns, check_output_path, dumps
from ..predictive.predictors import PREDICTORS
from ..replay import WEAK_CORRELATION, estimate_period, replay, replay_predictive, rms_before_after
from ..signals import resample_linear
from ..schemes import CSV_COLUMNS, SCHEME_ALIASES, SCHEMES
from ..switching import DEFAULT_NOISE_STD
from ..io.paths import sidecar_path
from ..io.traces import load_motion, load_trace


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
    p.add_argument("--t-on", type=float, default=None, help="activation of the PRC, s (default: one period)")
    p.add_argument("--Ts", type=float, default=0.04, help="loop sampling period, s (default 0.04)")
    p.add_argument("--noise-std", type=float, default=None,
                   help=f"measurement noise (px) the switch threshold is set for (default: the sidecar's "
                        f"detection noise, else {DEFAULT_NOISE_STD:g})")
    p.add_argument("--out", required=True, help="output CSV file")
    p.set_defaults(func=run_replay)


def run_record(args) -> int:
    from ..testbed.fig13 import record

    written = record(args.out)
    print(json.dumps({"out": str(args.out), "files": [p.name for p in written]}))
    return 0


def _sidecar_noise(meta) -> float | None:
    """Detection noise plus quantisation (px) of an emulator recording, if the sidecar says."""
    par = meta.get("emulator", {}).get("parameters", {})
    if "detection_noise_std_px" not in par:
        return None
    return (par["detection_noise_std_px"] ** 2 + par.get("pixel_size_px", 0.0) ** 2 / 12) ** 0.5


def _is_extmarker(path: Path) -> bool:
    side = sidecar_path(path)
    if side.is_file():
        try:
            return json.loads(side.read_text()).get("format") == "extmarker"
        except (OSError, json.JSONDecodeError):
            return False
    with open(path, "rb") as fh:
        return fh.readline().replace(b'"', b"").strip().startswith(b"Frame;Timestamp;")


def _motion(args):
    """``(displacement px on the loop grid, period s or None, noise px or None)`` from the trace file."""
    path = Path(args.trace)
    if not path.is_file():
        raise ValueError(f"--trace: file not found: {path}")
    if _is_extmarker(path):
        from ..io.recordings import load_breathing

        _, d = load_breathing(path, Ts=args.Ts, axis=args.axis, peak_to_peak=args.peak_to_peak)   # resampled
        return d, None, None
    if not sidecar_path(path).is_file():
        t, x = load_motion(path, args.time_column or "t", args.value_column, args.time_unit or "s", args.scale)
        return resample_linear(t, x, args.Ts)[1], None, None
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
    return resample_linear(trace.t, trace[vcol] * args.scale, args.Ts)[1], meta.get("period_s"), _sidecar_noise(meta)


AUTO_WINDOW_S = 30.0
#: Without a period, the RMS after activation is taken from this many s after it (two periods otherwise).
NO_PERIOD_SETTLE_S = 10.0


def _period(arg, sidecar_period, d, Ts) -> tuple[float, str, float | None]:
    """``--period``: a number of s, ``auto`` (first 30 s), or the default (sidecar's, else the record).

    Returns the period, where it came from and, when estimated, its lag correlation.
    """
    if arg is None and sidecar_period:
        return float(sidecar_period), "sidecar", None
    if arg is None or str(arg).strip().lower() == "auto":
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
    try:
        value = float(arg)
    except ValueError:
        raise ValueError(f"--period must be a number of seconds > 0 or 'auto', got {arg!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"--period must be a number of seconds > 0 or 'auto', got {arg!r}")
    return value, "given", None


def _noise_std(arg, sidecar_noise, scheme: str) -> float:
    """``--noise-std`` as given (0 included), else the sidecar's, else the default."""
    value = arg if arg is not None else (sidecar_noise if sidecar_noise is not None else DEFAULT_NOISE_STD)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"--noise-std must be a finite number of px >= 0, got {value:g}")
    if value == 0 and scheme == "switching":
        raise ValueError("--noise-std must be > 0 px for the switching scheme (prc+c+switch): its threshold "
                         "sigma = kappa std(S) is designed from the noise level, got 0")
    return float(value)


def run_replay(args) -> int:
    if not (math.isfinite(args.scale) and args.scale != 0):
        raise ValueError(f"--scale must be a finite non-zero number, got {args.scale}")
    check_output_path(args.out, "--out", inputs=[args.trace])   # not the trace, its sidecar nor data/
    d, period, noise = _motion(args)
    scheme = SCHEME_ALIASES.get(args.scheme, args.scheme)
    noise_std = _noise_std(args.noise_std, noise, scheme)
    try:
        period, period_source, period_corr = _period(args.period, period, d, args.Ts)
    except ValueError as exc:               # no usable period: an error only for a scheme that needs one
        if args.period not in (None, "auto") or scheme not in ("predictive", "c-alone") \
                or (scheme == "predictive" and args.predictor in ("memory", "rls+memory")):
            raise
        period, period_source, period_corr = None, f"not needed, none found ({exc})", None
    with np.errstate(over="ignore", invalid="ignore"):   # a diverged loop is reported below, once
        if scheme in ("predictive", "c-alone"):
            res = replay_predictive(d, args.Ts, period, predictor="none" if scheme == "c-alone" else args.predictor,
                                    t_on=args.t_on, delta=args.delta, noise_std=noise_std,
                                    switching="none" if scheme == "c-alone" else "event")
        else:
            res = replay(d, args.Ts, scheme, ControllerDesign.for_recording(period, args.Ts, noise_std=noise_std),
                         t_on=args.t_on, delta=args.delta)
    # the predictive threshold `sigma` is NaN by design until the detector has a scale
    columns = [c for c in getattr(res, "COLUMNS", CSV_COLUMNS) if not (scheme in ("predictive", "c-alone") and c == "sigma")]
    check_finite_columns(res, columns, f"--scheme {args.scheme}, --delta {args.delta:g}, --noise-std {noise_std:g}, "
                                       f"--period {'none' if period is None else f'{period:g} s'}, --scale {args.scale:g}")
    res.to_csv(args.out)
    t0 = res.settings["t_on"] + (2 * period if period else NO_PERIOD_SETTLE_S)
    before, after = rms_before_after(res, t0)
    print(dumps({"out": args.out, "scheme": args.scheme, "period_s": period, "period_source": period_source,
                 "period_lag_correlation": None if period_corr is None else round(period_corr, 3), "N": res.settings["N"],
                 "samples": int(d.size), "rms_window_s": [round(t0, 6), round(float(res.t[-1]), 6)],
                 "rms_before_px": round(before, 4), "rms_after_px": round(after, 4),
                 "reduction_factor": round(before / after, 3) if after > 0 else None}))
    return 0
