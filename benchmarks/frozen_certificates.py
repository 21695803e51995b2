"""The certified intervals of notebook 09's frozen predictive loops: searched, stored, certified again.

Run from the repository root::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/frozen_certificates.py --out data/frozen_certificates_rls_memory

For every recording of ``data/`` with a usable period (:func:`repswitch.studies.breathing.signals`),
trains the ``rls+memory`` predictor on it, freezes it and bisects the largest interval of gain
errors on which its loop is certified by the multiplier test
(:func:`repswitch.studies.breathing.frozen_certificate`, ``C = 4``, ``Ts = 0.04``, to
:data:`~repswitch.studies.breathing.CERTIFICATE_TOL`), ``--workers`` at a time.  Writes
certifies every interval found again on the loop trained anew
(:func:`~repswitch.studies.breathing.frozen_certificates` with ``stored``: each must be the same
loop, bit for bit, and certified by one test), and only then writes ``OUT.json`` (a stored
measurement: ``description``, ``measured``, ``regenerate``, ``values``) and its ``MANIFEST``
line.  The last line is one JSON object with
the intervals, ``search_s`` and ``recheck_s`` (wall-clock seconds, machine-dependent).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import repswitch  # noqa: E402
from repswitch.io.output import write_text  # noqa: E402
from repswitch.io.traces import load_measurement, write_manifest  # noqa: E402
from repswitch.studies.breathing import CERTIFICATE_TOL, frozen_certificates, signals  # noqa: E402

C, TS = 4.0, 0.04

#: What the stored rows keep of :func:`frozen_certificate`'s rows.
KEPT = ("delta_min", "delta_max", "scale", "loop_sha256", "solves", "seconds")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True,
                    help="path of the file without suffix, e.g. data/frozen_certificates_rls_memory")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if not out.parent.is_dir():
        sys.exit(f"--out: no folder {out.parent}")
    sigs = signals(spreads=(), belt=False, Ts=TS)
    names = [n for n, s in sigs.items() if s["period"]]
    t0 = time.perf_counter()
    rows = frozen_certificates(sigs, names, workers=args.workers, C=C, Ts=TS)
    search_s = time.perf_counter() - t0
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or None
    measurement = {
        "description": ("Per recording of data/ with a usable period: the largest interval [delta_min, delta_max] "
                        "of gain errors (eq. (21), at the plant input) on which the loop of the rls+memory "
                        "predictor, trained on the recording with the event law and frozen, is certified by the "
                        "quadratic test (16) through the multiplier test, bisection to tol on each side; "
                        "loop_sha256 identifies the frozen loop (AffineModes.sha256)."),
        "measured": {"commit": commit, "version": repswitch.__version__,
                     "calls": f"frozen_certificates(signals(spreads=(), belt=False), names, C={C:g}, Ts={TS:g})",
                     "machine": f"{platform.machine()}, OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}",
                     "search_seconds": round(search_s, 1)},
        "regenerate": ("OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/frozen_certificates.py "
                       f"--out data/{out.name}  (from the repository root; writes the file and its MANIFEST line)"),
        "units": {"delta_min": "1", "delta_max": "1", "seconds": "s"},
        "values": {"C": C, "Ts": TS, "tol": CERTIFICATE_TOL,
                   "rows": {r["recording"]: {k: r[k] for k in KEPT} for r in rows}},
    }
    t0 = time.perf_counter()
    again = frozen_certificates(sigs, names, workers=args.workers, C=C, Ts=TS, stored=measurement["values"])
    recheck_s = time.perf_counter() - t0
    for r, a in zip(rows, again):
        print(f"{r['recording']}: [{r['delta_min']:+.3f}, {r['delta_max']:+.3f}] in {r['solves']} solves; "
              f"certified again: {a['certificate']}, [{a['delta_min']:+.3f}, {a['delta_max']:+.3f}]")
    if not all(a["certificate"] == "stored interval" for a in again):
        sys.exit("a stored interval was not certified again on the loop trained anew: nothing written")
    path = out.with_suffix(".json")
    write_text(path, json.dumps(measurement, indent=1, sort_keys=True) + "\n")
    write_manifest(path.parent, [path.name])
    if load_measurement(out.name, out.parent)["values"] != json.loads(json.dumps(measurement["values"])):
        sys.exit(f"{path}: the file read back differs from what was written")
    result = {"intervals": {r["recording"]: [r["delta_min"], r["delta_max"]] for r in rows},
              "search_s": round(search_s, 1), "recheck_s": round(recheck_s, 1)}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
