"""The dwell certificates of the largest constant rotation of the Jacobian estimate: searched, stored, re-checked.

Run from the repository root::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/jacobian_dwell.py --out data/jacobian_dwell_n15_c4

Bisects, for both realisations (``M`` at the plant input and at its output), the largest constant
rotation ``R(theta)`` of the two-axis loop of ``ControllerDesign.paper(15, 4.0)`` certified under the
common law's dwell times (:func:`~repswitch.jacobian.dwell.dwell_rotation`, the gc graph, to
``--tol-deg``), writes ``OUT.npz`` and ``OUT.json``
(:func:`~repswitch.jacobian.stored.save_rotation_certificates`) and their ``MANIFEST`` lines, loads
them back and re-checks them (:func:`~repswitch.jacobian.stored.recheck_rotation_certificates`).
Prints, on its last line, one JSON object with the certified and destabilising rotations and
``search_s``, ``recheck_s`` (wall-clock seconds depend on the machine's load).
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from pathlib import Path

import repswitch
from repswitch.design import ControllerDesign
from repswitch.io.traces import write_manifest
from repswitch.jacobian.dwell import dwell_rotation
from repswitch.jacobian.stored import load_rotation_certificates, recheck_rotation_certificates, \
    save_rotation_certificates
from repswitch.plants import GAIN_AT


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="path of the files without suffix, e.g. data/jacobian_dwell_n15_c4")
    ap.add_argument("--N", type=int, default=15)
    ap.add_argument("--C", type=float, default=4.0)
    ap.add_argument("--tol-deg", type=float, default=0.02)
    ap.add_argument("--form", default="gc")
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    design = ControllerDesign.paper(args.N, args.C)
    searches = [dwell_rotation(design, 1.0, g, args.tol_deg, form=args.form) for g in GAIN_AT]
    search_s = time.perf_counter() - t0
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or None
    call = (f"dwell_rotation(ControllerDesign.paper({args.N}, {args.C:g}), 1.0, gain_at, {args.tol_deg:g}, "
            f"form={args.form!r}) for gain_at in {GAIN_AT}")
    measured = {"commit": commit, "version": repswitch.__version__, "calls": call,
                "machine": f"{platform.machine()}, OPENBLAS_NUM_THREADS=1", "search_seconds": round(search_s, 1)}
    regenerate = ("OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/jacobian_dwell.py "
                  f"--out data/{out.name}  (from the repository root; writes both files and their MANIFEST lines)")
    npz, sidecar = save_rotation_certificates(searches, design, out, measured, regenerate)
    write_manifest(out.parent, [npz.name, sidecar.name])
    t0 = time.perf_counter()
    check = recheck_rotation_certificates(load_rotation_certificates(out.name, out.parent), design)
    recheck_s = time.perf_counter() - t0
    for r in check.rows:
        print(f"{r['gain_at']}: certified {r['theta_deg']:.3f} deg (margin {r['margin']:.3g} >= {r['floor']:.2g}), "
              f"destabilising {r['theta_unstable_deg']:.3f} deg (|lambda| = {r['modulus']:.12f}), ok {r['ok']}")
    result = {"theta_deg": {r["gain_at"]: r["theta_deg"] for r in check.rows},
              "theta_unstable_deg": {r["gain_at"]: r["theta_unstable_deg"] for r in check.rows},
              "search_s": round(search_s, 2), "recheck_s": round(recheck_s, 2), "certified": check.certified}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
