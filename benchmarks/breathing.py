"""Benchmark: the real-breathing study: every scheme on every recording in ``data/`` (or on the
recordings given) and on synthetic breathing (cycle-length spread 0, 5, 10, 20 % and the belt-like
signal: 3.25 s, 25 % spread, drift); gain error delta in {-0.3, 0, 0.3}; no push, a 50 px push
released after 1 s or 3 s, a held step; the test bed's measurement model (0.5 px noise, 1 px
quantisation, seeded).  Ratios R are against the feedback controller C alone on the same signal,
run in the same process pool.  ``--recordings FILE...``: only those ExtMarker files (no synthetic
signals unless ``--synthetic``).  ``--quick`` runs a short subset (tests).

The last line is one JSON object: the best scheme's summary, ``best``, ``seconds``, ``workers``,
``signals``, ``schemes`` (every scheme's summary) and ``runs``: one row per run with ``scheme``,
``signal`` (the file's stem), ``marker``, ``case``, ``delta``, ``R`` (``null`` for a run that could
not be made) and ``reason`` (why not).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from repswitch.io.output import dumps
from repswitch.io.recordings import recordings
from repswitch.studies.breathing import LABELS, SCHEMES, signals, study

KEYS = ("median_R", "worst_R", "median_R_LAC", "belt_R", "median_R_gain_error", "worst_R_gain_error",
        "max_push_echo_px", "periodic_R", "switch_closed_fraction", "us_per_sample", "not_run")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--quick", action="store_true",
                    help="one recording and the exactly periodic synthetic signal (110 s)")
    ap.add_argument("--recordings", nargs="+", metavar="FILE", default=None,
                    help="ExtMarker CSV files to study instead of those of data/ (no synthetic signals unless "
                         "--synthetic)")
    ap.add_argument("--synthetic", action="store_true", help="with --recordings: add the synthetic signals")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    if args.synthetic and args.recordings is None:
        ap.error("--synthetic goes with --recordings (the default study has the synthetic signals)")
    start = time.perf_counter()
    if args.recordings is not None:
        missing = [f for f in args.recordings if not Path(f).is_file()]
        if missing:
            ap.error(f"--recordings: not a file: {', '.join(missing)}")
        synthetic = {} if args.synthetic else {"spreads": (), "belt": False}
        sigs = signals([Path(f) for f in args.recordings], **synthetic)
    elif args.quick:
        sigs = signals([p for p in recordings() if "-LAC-1-N-138-6" in p.name], spreads=(0.0,), duration=110.0,
                       belt=False)
    else:
        sigs = signals()
    out = study(sigs, workers=args.workers)
    seconds = time.perf_counter() - start
    print(f"{'scheme':58s}" + "".join(f"{k[:13]:>14s}" for k in KEYS))
    for s in SCHEMES:
        print(f"{LABELS[s]:58s}" + "".join(f"{out['summary'][s].get(k, float('nan')):14.3f}" for k in KEYS))
    print("\nR per signal (no push, delta = 0):")
    for name, sig in sigs.items():
        cells = [f"{r['scheme']} " + ("-" if r["R"] is None else f"{r['R']:.3f}") for r in out["runs"]
                 if r["signal"] == name and r["case"] == "none" and r["delta"] == 0.0]
        period = "no usable period" if sig["period"] is None else f"period {sig['period']:.2f} s"
        print(f"  {name} ({period}): " + ", ".join(cells))
    for r in out["runs"]:
        if r["R"] is None and r["case"] == "none" and r["delta"] == 0.0:
            print(f"  not run: {r['scheme']} on {r['signal']}: {r['reason']}")
    best = out["best"]
    if best is None:
        print("breathing: no scheme other than the paper's and C alone could be scored on the signals given "
              "(the reasons above)", file=sys.stderr)
        raise SystemExit(2)
    runs = [{k: r.get(k) for k in ("scheme", "signal", "marker", "case", "delta", "R", "reason")} for r in out["runs"]]
    line = dict(out["summary"][best], best=best, seconds=round(seconds, 1), workers=args.workers,
                signals=list(sigs), schemes=out["summary"], runs=runs)
    print(dumps(line))
    return line


if __name__ == "__main__":
    main()
