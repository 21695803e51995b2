"""The dwell-time certificates of notebook 06: searched, stored, re-checked; the cost of each.

Run from the repository root::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/dwell_certificates.py --out data/dwell_certificates_n15_c4

Searches the row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` at notebook 06's full
settings (``ControllerDesign.paper(15, 4.0)``, ``DwellSettings`` with ``delta`` at the plant input,
gc graph, gc path, ``h_min = 0.002``, ``tol = 0.001``, margin ``1e-9``), the clock-dependent certificate of a time-varying ``delta`` in
``[-0.35, 0.35]`` (``delta`` at the output) and the bounds of arbitrary switching with ``delta`` at the
input (the switched Lyapunov function, linear search in steps of 0.025, margin ``1e-6``; the
destabilising sequences, step 0.01, reach 1.2, words up to 6 samples, dwell words up to 20) with
:func:`~repswitch.robustness.dwell.stored.search_certificates`, writes ``OUT.npz`` and ``OUT.json``
(:func:`~repswitch.robustness.dwell.stored.save_certificates`) and their ``MANIFEST`` lines, loads
them back and re-checks them (:func:`~repswitch.robustness.dwell.stored.recheck_certificates`).
Prints the row's bounds, the smallest re-checked margins and, on its last line, one JSON object with
``search_s``, ``recheck_s`` and their ratio (wall-clock seconds depend on the machine's load; the
ratio carries over).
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
from repswitch.robustness.dwell.lyapunov import DWELL_MARGIN
from repswitch.robustness.dwell.stored import load_certificates, recheck_certificates, save_certificates, \
    search_certificates
from repswitch.robustness.maps.dwell import DwellSettings


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True,
                    help="path of the files without suffix, e.g. data/dwell_certificates_n15_c4")
    ap.add_argument("--N", type=int, default=15)
    ap.add_argument("--C", type=float, default=4.0)
    ap.add_argument("--h-min", type=float, default=0.002)
    ap.add_argument("--tol", type=float, default=0.001)
    ap.add_argument("--form", default="gc")
    ap.add_argument("--tv-interval", type=float, nargs=2, default=(-0.35, 0.35))
    ap.add_argument("--switched-step", type=float, default=0.025)
    ap.add_argument("--switched-margin", type=float, default=1e-6)
    ap.add_argument("--falsify-step", type=float, default=0.01)
    ap.add_argument("--falsify-dwell", type=int, default=20)
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    design = ControllerDesign.paper(args.N, args.C)
    settings = DwellSettings(gain_at="input", form=args.form, margin=DWELL_MARGIN, tol=args.tol, h_min=args.h_min,
                             path=args.form)
    switched = {"gain_at": "input", "step": args.switched_step, "margin": args.switched_margin}
    falsify = {"gain_at": "input", "step": args.falsify_step, "reach": 1.2, "max_length": 6,
               "max_dwell": args.falsify_dwell}
    stored = search_certificates(design, settings, tv_interval=args.tv_interval, tv_gain_at="output",
                                 switched=switched, falsify=falsify)
    search_s = time.perf_counter() - t0
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or None
    call = (f"search_certificates(ControllerDesign.paper({args.N}, {args.C:g}), DwellSettings(gain_at='input', "
            f"form={args.form!r}, margin={DWELL_MARGIN:g}, tol={args.tol:g}, h_min={args.h_min:g}, path={args.form!r}), "
            f"tv_interval={tuple(args.tv_interval)}, tv_gain_at='output', switched={switched!r}, falsify={falsify!r})")
    measured = {"commit": commit, "version": repswitch.__version__, "calls": call,
                "machine": f"{platform.machine()}, OPENBLAS_NUM_THREADS=1",
                "search_seconds": round(search_s, 1)}
    regenerate = ("OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/dwell_certificates.py "
                  f"--out data/{out.name}  (from the repository root; writes both files and their MANIFEST lines)")
    npz, sidecar = save_certificates(stored, out, measured, regenerate)
    write_manifest(out.parent, [npz.name, sidecar.name])
    t0 = time.perf_counter()
    check = recheck_certificates(load_certificates(out.name, out.parent), design)
    recheck_s = time.perf_counter() - t0
    s = check.summary()
    row = stored.row
    print(f"row: certified [{row['delta_min']:+.4f}, {row['delta_max']:+.4f}], destabilising "
          f"{row['unstable_min']} / {row['unstable_max']}, {row['solves']} solves")
    print(f"re-checked: {check.certified}, [{check.delta_min:+.4f}, {check.delta_max:+.4f}]")
    for key, v in s.items():
        if isinstance(v, dict) and v.get("count"):
            print(f"  {key:16s} {v['count']:4d} certificates, smallest margin {v['smallest_margin']:.3g}, "
                  f"{v['segments']} segments")
    for key in ("time_varying", "switched", "destabilising_min", "destabilising_max"):
        print(f"  {key}: {s.get(key)}")
    print(f"files: {npz} ({npz.stat().st_size / 1e6:.2f} MB), {sidecar} ({sidecar.stat().st_size / 1e3:.0f} kB)")
    result = {"search_s": round(search_s, 2), "recheck_s": round(recheck_s, 2),
              "ratio": round(search_s / recheck_s, 1), "certified": check.certified}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
