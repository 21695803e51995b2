"""Benchmark: the hot spots of ``make reproduce``, old and new path in the same process.

* the per-mode spectral intervals (:func:`repswitch.robustness.bounds.spectral.mode_intervals`) of
  notebook 09's frozen predictive loops (the ``rls+memory`` predictor trained on each recording,
  as :func:`repswitch.studies.breathing.frozen_certificate` does) and of notebook 06's gain maps
  (``N = 15``, ``C = 1 ... 10``, both realisations), scanned at every grid point (``stride=1``,
  the old path) and strided (the default), with the results compared for exact equality;
* the quantisation of :func:`repswitch.loop.close_loop`, ``np.round(y / q) * q`` (old) against
  ``np.rint(y / q) * q`` (new), per sample.

CPU time (``time.process_time``).  ``--quick``: one recording, four gains.  The last line is one
JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from repswitch.io.recordings import recordings  # noqa: E402
from repswitch.studies.breathing import NOISE_STD, PIXEL_SIZE, signals  # noqa: E402
from repswitch.design import ControllerDesign  # noqa: E402
from repswitch.predictive.eventswitch import EventSwitch  # noqa: E402
from repswitch.plants import endoscope_axis  # noqa: E402
from repswitch.predictive.predictors import make_predictor  # noqa: E402
from repswitch.predictive.controller import simulate_predictive  # noqa: E402
from repswitch.predictive.design import PredictiveDesign  # noqa: E402
from repswitch.robustness.bounds.spectral import mode_intervals  # noqa: E402


def frozen_loops(paths, Ts: float = 0.04, C: float = 4.0) -> dict:
    """Notebook 09's frozen loops: ``name -> AffineModes`` (the training of ``frozen_certificate``)."""
    model = endoscope_axis(Ts)
    out = {}
    for name, s in signals(paths, spreads=(), Ts=Ts).items():
        d = s["d"]
        pred = make_predictor("rls+memory", model.d, N=int(round(s["period"] / Ts)), loop=(model, C))
        design = PredictiveDesign(model, pred, C, switching=EventSwitch())
        simulate_predictive(design.controller(), np.zeros_like(d), d,
                            noise=np.random.default_rng(0).normal(0, NOISE_STD, d.size), pixel_size=PIXEL_SIZE)
        out[name] = design.polytope()
    return out


def timed(fn):
    t0 = time.process_time()
    value = fn()
    return value, time.process_time() - t0


def spectral(loops: dict) -> dict:
    """Old (``stride=1``) and new ``mode_intervals(modes, reach=1.5)`` of every loop: seconds, equality."""
    rows = {}
    for name, modes in loops.items():
        old, t_old = timed(lambda: mode_intervals(modes, reach=1.5, stride=1))
        new, t_new = timed(lambda: mode_intervals(modes, reach=1.5))
        rows[name] = {"old_s": t_old, "new_s": t_new, "identical": old == new}
    return rows


def rounding(samples: int = 200_000) -> dict:
    """Seconds per sample of the loop's quantisation, old and new, and whether they agree bit for bit."""
    y = np.random.default_rng(0).normal(0.0, 50.0, samples)
    ys = [np.float64(v) for v in y]
    q = PIXEL_SIZE
    old, t_old = timed(lambda: [np.round(v / q) * q for v in ys])
    new, t_new = timed(lambda: [np.rint(v / q) * q for v in ys])
    return {"old_us": 1e6 * t_old / samples, "new_us": 1e6 * t_new / samples,
            "identical": np.array(old).tobytes() == np.array(new).tobytes()}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one recording, four gains")
    args = ap.parse_args(argv)
    lac = [p for p in recordings() if "-LAC-" in p.name]          # the recordings notebook 09 certifies
    paths = lac[1:2] if args.quick else lac
    gains = (1.0, 4.0, 7.0, 10.0) if args.quick else tuple(float(c) for c in range(1, 11))
    design = ControllerDesign.paper(15)
    groups = {"09 frozen loops": frozen_loops(paths),
              "06 gain maps": {f"C = {C:g}, delta at {g}": replace(design, C=C).polytope(g)
                               for g in ("output", "input") for C in gains}}
    result = {"spectral": {}, "rounding": rounding()}
    for group, loops in groups.items():
        rows = spectral(loops)
        old, new = sum(r["old_s"] for r in rows.values()), sum(r["new_s"] for r in rows.values())
        result["spectral"][group] = {"old_s": old, "new_s": new, "ratio": old / new,
                                     "identical": all(r["identical"] for r in rows.values()), "loops": rows}
        print(f"mode_intervals, {group:16s}: old {old:7.2f} s  new {new:6.2f} s  ratio {old / new:5.1f}  "
              f"identical {result['spectral'][group]['identical']}")
    r = result["rounding"]
    print(f"close_loop quantisation: old {r['old_us']:.2f} us  new {r['new_us']:.2f} us per sample  "
          f"ratio {r['old_us'] / r['new_us']:.1f}  identical {r['identical']}")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
