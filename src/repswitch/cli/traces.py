"""``repswitch record-traces`` (the emulated test-bed recordings of ``data/``) and ``repswitch replay``."""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..replay import estimate_period, replay, resample, rms_before_after
from ..schemes import SCHEMES
from ..switching import DEFAULT_NOISE_STD
from ..traces import load_motion, load_trace, sidecar_path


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
    p.add_argument("--period", type=float, default=None,
                   help="period of the motion, s (default: the sidecar's, else estimated by autocorrelation)")
    p.add_argument("--scheme", choices=SCHEMES, default="switching")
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


def _motion(args):
    """``(t s, displacement px, period s or None, noise px or None)`` from the trace file."""
    path = Path(args.trace)
    if not sidecar_path(path).is_file():
        t, x = load_motion(path, args.time_column or "t", args.value_column, args.time_unit or "s", args.scale)
        return t, x, None, None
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
    return trace.t, trace[vcol] * args.scale, meta.get("period_s"), _sidecar_noise(meta)


def run_replay(args) -> int:
    if not (math.isfinite(args.scale) and args.scale != 0):
        raise ValueError(f"--scale must be a finite non-zero number, got {args.scale}")
    t, x, period, noise = _motion(args)
    tk, d = resample(t, x, args.Ts)
    period = args.period or period or estimate_period(d, args.Ts)
    noise_std = args.noise_std or noise or DEFAULT_NOISE_STD
    res = replay(d, args.Ts, args.scheme, period, t_on=args.t_on, delta=args.delta, noise_std=noise_std)
    res.to_csv(args.out)
    t0 = res.settings["t_on"] + 2 * period
    before, after = rms_before_after(res, t0)
    print(json.dumps({"out": args.out, "scheme": args.scheme, "period_s": period, "N": res.settings["N"],
                      "samples": int(d.size), "rms_window_s": [round(t0, 6), round(float(res.t[-1]), 6)],
                      "rms_before_px": round(before, 4), "rms_after_px": round(after, 4),
                      "reduction_factor": round(before / after, 3) if after > 0 else None}))
    return 0
