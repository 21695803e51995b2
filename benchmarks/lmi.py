"""Cost of the robust-stability tests (issue 4): one test, the Fig. 8 map, cost against N.

Run: ``.venv/bin/python benchmarks/lmi.py [--gains 1,...,10] [--ns 15,25,50,75,100,125]``.
Prints a table and, on its last line, one JSON object with ``test_n15_s``, ``map_bisection_s``,
``map_linear_s``, ``n125_s`` (and more).  Wall-clock figures depend on the machine and its load.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense matrices: threads only contend
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402

from repswitch.robustness import FirstOrderTest, LMITest, loop_polytope  # noqa: E402
from repswitch.robustness.region import gain_map  # noqa: E402

PAPER = (-0.325, 0.3)


def timed_test(test, interval=PAPER):
    """(result, seconds, peak MiB) of one test."""
    tracemalloc.start()
    start = time.perf_counter()
    r = test(*interval)
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    return r, seconds, peak


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", default="1,2,3,4,5,6,7,8,9,10")
    ap.add_argument("--ns", default="15,25,50,75,100,125")
    ap.add_argument("--reference", action=argparse.BooleanOptionalAction, default=True,
                    help="also time the interior-point (cvxpy/Clarabel) test at N = 15")
    ap.add_argument("--maps-json", default=None, help="also write the rows of both maps to this JSON file")
    args = ap.parse_args(argv)
    gains = [float(g) for g in args.gains.split(",")]
    out = {}

    print("== one quadratic test (16), N = 15, C = 4, delta in [-0.325, 0.3]")
    modes = loop_polytope(15, 4.0)
    for label, test in (("first-order (nominal start)", FirstOrderTest(modes)),
                        ("first-order (vertex start)", FirstOrderTest(modes, start="vertices"))):
        r, s, mem = timed_test(test)
        print(f"  {label:34s} {r.verdict:14s} margin {r.checked_margin:.2e}  {s:7.2f} s  {mem:7.1f} MiB")
        out.setdefault("test_n15_s", s)
        out.setdefault("test_n15_verdict", r.verdict)
    if args.reference:
        r, s, mem = timed_test(LMITest(modes))
        print(f"  {'cvxpy/CLARABEL (reference)':34s} {r.verdict:14s} margin {r.checked_margin:.2e}  {s:7.2f} s  "
              f"{mem:7.1f} MiB  ({r.solver_status}, {r.iterations} IP iterations)")
        out["test_n15_clarabel_s"] = s
        out["test_n15_clarabel_verdict"] = r.verdict

    print(f"== Fig. 8 map, N = 15, {len(gains)} gains")
    all_rows = {}
    for method in ("bisection", "linear"):
        start = time.perf_counter()
        rows = gain_map(15, gains, method=method)
        all_rows[method] = rows
        s = time.perf_counter() - start
        out[f"map_{method}_s"] = s
        out[f"map_{method}_solves"] = sum(r["solves"] for r in rows)
        best = max(rows, key=lambda r: r["delta_max"] - r["delta_min"])
        out[f"map_{method}_best"] = {k: best[k] for k in ("C", "delta_min", "delta_max")}
        print(f"  {method:9s} {s:7.1f} s  {out[f'map_{method}_solves']:4d} solves   best C = {best['C']:g}: "
              f"[{best['delta_min']:+.4f}, {best['delta_max']:+.4f}]")
        for r in rows:
            print(f"     C = {r['C']:4g}  [{r['delta_min']:+.4f}, {r['delta_max']:+.4f}]  {r['solves']:3d} solves "
                  f"{r['seconds']:6.1f} s")

    if args.maps_json:
        with open(args.maps_json, "w") as fh:
            json.dump(all_rows, fh, indent=1)
    print("== cost against N: one quadratic test on [-0.325, 0.3], C = 4 (first-order)")
    print(f"  {'N':>4s} {'order':>6s} {'unknowns':>9s} {'verdict':>14s} {'margin':>10s} {'seconds':>8s} {'peak MiB':>9s}")
    table = []
    for N in (int(n) for n in args.ns.split(",")):
        modes = loop_polytope(N, 4.0)
        r, s, mem = timed_test(FirstOrderTest(modes))
        unknowns = modes.n * (modes.n + 1) // 2
        table.append({"N": N, "order": modes.n, "unknowns": unknowns, "verdict": r.verdict,
                      "margin": r.checked_margin, "seconds": s, "peak_mib": mem})
        print(f"  {N:4d} {modes.n:6d} {unknowns:9d} {r.verdict:>14s} {r.checked_margin:10.2e} {s:8.2f} {mem:9.1f}")
        if N == 125:
            out["n125_s"], out["n125_verdict"], out["n125_peak_mib"] = s, r.verdict, mem
    out["cost_vs_N"] = table
    print(json.dumps(out))


if __name__ == "__main__":
    main()
