"""Benchmark: the real-breathing study (issue 9): every scheme on every recording in ``data/`` and on
synthetic breathing with cycle-length spread 0, 5, 10, 20 %; gain error delta in {-0.3, 0, 0.3};
no push, a 50 px push released after 1 s or 3 s, a held step; the test bed's measurement model
(0.5 px noise, 1 px quantisation, seeded).  Ratios R are against the feedback controller C alone
on the same signal, run in the same process pool.  ``--quick`` runs a short subset (tests).
The last line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import time

from repswitch.io.recordings import recordings
from repswitch.studies.breathing import LABELS, SCHEMES, signals, study


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--quick", action="store_true", help="one recording, two synthetic spreads, 100 s")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    if args.quick:
        sigs = signals(recordings()[1:2], spreads=(0.0, 0.1), duration=110.0)
    else:
        sigs = signals()
    out = study(sigs, workers=args.workers)
    seconds = time.perf_counter() - start
    keys = ("median_R", "worst_R", "median_R_gain_error", "worst_R_gain_error", "max_push_echo_px", "periodic_R",
            "switch_closed_fraction", "us_per_sample")
    print(f"{'scheme':58s}" + "".join(f"{k:>14s}" for k in keys))
    for s in SCHEMES:
        print(f"{LABELS[s]:58s}" + "".join(f"{out['summary'][s][k]:14.3f}" for k in keys))
    print("\nR per signal (no push, delta = 0):")
    for name in sigs:
        cells = [f"{r['scheme']} {r['R']:.3f}" for r in out["runs"] if r["signal"] == name and r["case"] == "none"
                 and r["delta"] == 0.0]
        print(f"  {name}: " + ", ".join(cells))
    best = out["best"]
    line = dict(out["summary"][best], best=best, seconds=round(seconds, 1), workers=args.workers,
                signals=list(sigs), schemes=out["summary"])
    print(json.dumps(line))
    return line


if __name__ == "__main__":
    main()
