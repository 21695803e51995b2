"""Cost of the robust-stability tests: one test, the Fig. 8 map, cost against N.

Run: ``.venv/bin/python benchmarks/lmi.py [--gains 1,...,10] [--ns 15,25,50,75,100,125]``.
Prints tables and, on its last line, one JSON object with ``test_n15_s``, ``map_bisection_s``, ``dwell_n15_s``,
``map_linear_s``, ``n125_s`` (and more).  All methods run side by side in this one process;
the ratios are what carries over to another machine, wall-clock figures depend on its load.

* one quadratic test (16) at ``N = 15``, ``C = 4``, on the paper's interval: the multiplier /
  KYP test (:class:`~repswitch.robustness.quadratic.kyp.MultiplierTest`, the default backend), the
  first-order Lyapunov search and, with ``--reference``, interior point (cvxpy/Clarabel);
* the Fig. 8 map over ``--gains`` by the paper's linear search (step 0.025) and by bisection to
  0.001, both with the default backend, for each realisation of the gain error;
* cost against ``N``: time of building the loop and the test and of running it, and the peak
  memory traced by ``tracemalloc`` in a second, traced, run (tracing slows Python down);
* with ``--n125-map`` (at all 10 gains, bisection: 35 min serial and 19 min on 2 workers on
  2026-12-15, 27 min on 2 workers on 2026-12-18 with the same code; with the Popov guard, 16 min
  serial and 13 min on 2 workers on 2026-12-23, ratio 1.24, ``data/lmi_map_n125.json``; choose ``--n125-gains``), the Fig. 8 map at ``N = 125``
  for both realisations by the serial :func:`~repswitch.robustness.maps.region.gain_map`, with the
  bisection and with the ``screened`` search (the multiplier programme alone first, one Riccati
  certificate per leg: :mod:`repswitch.robustness.maps.search`), and by the latter as tasks
  (:mod:`repswitch.robustness.maps.distributed`) on local clusters of ``--n125-workers`` processes, the
  rows checked identical, the speed-ups measured in this process, and the expected wall time on 64
  cores from the measured cost of every task (sum of the task times / 64, bounded below by the
  longest chain of one gain's legs);
* one dwell-time test (the signals of the switching law, closed runs of at least ``N``
  samples, constant ``delta``, :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`) at ``N = 15``
  and ``N = 125``, ``C = 4``, and the destabilising bound under the same constraint
  (:func:`~repswitch.robustness.bounds.falsify.dwell_falsification_bound`), side by side; and one frozen
  problem at ``N = 15`` where the barrier method stops, solved again by interior point
  (``FrozenDwellTest(interior=True)``, :mod:`repswitch.robustness.dwell.interior`), with the time ratio;
  and the lower side at ``N = 15`` beyond the quadratic interval, by Geromel-Colaneri dwell pieces
  and by pieces of (16) (:mod:`repswitch.robustness.dwell.continuation`): bound reached and time ratio
  (2026-12-18: -0.8925 in 54 s against -0.9200 in 5 s);
* with ``--popov`` (the default), the ``N = 125`` map legs at ``--popov-gains`` (input) with every
  Riccati equation solved and with those the multiplier's Popov function shows unsolvable
  skipped (:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest._popov_violated`): rows compared,
  time ratio (2026-12-23, ``C = 4``: 80 s against 38 s, ratio 2.1, rows identical).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense matrices: threads only contend
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402

from repswitch.design import ControllerDesign  # noqa: E402
from repswitch.robustness import FirstOrderTest, LMITest, loop_polytope  # noqa: E402
from repswitch.robustness.quadratic import kyp
from repswitch.robustness.quadratic.kyp import MultiplierTest  # noqa: E402
from repswitch.robustness.dwell.continuation import constant_interval  # noqa: E402
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest  # noqa: E402
from repswitch.robustness.maps.dwell import quadratic_sides, quadratic_tests  # noqa: E402
from repswitch.robustness.bounds.falsify import dwell_falsification_bound  # noqa: E402
from repswitch.robustness.maps import distributed
from repswitch.robustness.dwell.continuation import quadratic_pieces  # noqa: E402
from repswitch.robustness.maps.region import MapSettings, gain_map  # noqa: E402

PAPER = (-0.325, 0.3)


def timed(fn):
    """``(value, seconds)`` of ``fn()`` (no memory tracing: tracemalloc slows Python code down)."""
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def measured(fn):
    """``(value, seconds, peak MiB)`` of ``fn()``, memory traced by tracemalloc."""
    tracemalloc.start()
    start = time.perf_counter()
    value = fn()
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    return value, seconds, peak


def one_test(out, reference):
    print("== one quadratic test (16), N = 15, C = 4, delta in [-0.325, 0.3] (delta at the plant output)")
    modes = loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")
    tests = [("kyp (multiplier + Riccati)", "kyp", lambda: MultiplierTest(modes)),
             ("first-order (L-BFGS)", "first_order", lambda: FirstOrderTest(modes, warm_start=False))]
    if reference:
        tests.append(("cvxpy/CLARABEL (interior point)", "clarabel", lambda: LMITest(modes)))
    for label, key, make in tests:
        test, build = timed(make)
        r, s = timed(lambda: test(*PAPER))
        margin = "none" if r.checked_margin is None else f"{r.checked_margin:.2e}"
        print(f"  {label:32s} {r.verdict:14s} margin {margin:>9s}  build {build:6.2f} s  test {s:7.2f} s "
              f"({r.solver_status})")
        out[f"test_n15_{key}_s"], out[f"test_n15_{key}_build_s"] = s, build
        out[f"test_n15_{key}_verdict"] = r.verdict
    out["test_n15_s"] = out["test_n15_kyp_s"]
    out["test_n15_verdict"] = out["test_n15_kyp_verdict"]
    if "test_n15_first_order_s" in out:
        out["test_n15_ratio_first_order_over_kyp"] = out["test_n15_first_order_s"] / out["test_n15_kyp_s"]


def maps(out, gains, maps_json, repeats):
    """The Fig. 8 map by both searches: best of ``repeats`` runs each, alternating (the machine is shared)."""
    rows_all = {}
    for gain_at in ("output", "input"):
        print(f"== Fig. 8 map, N = 15, {len(gains)} gains, delta at the plant {gain_at} (best of {repeats})")
        suffix = "" if gain_at == "output" else "_input"
        seconds = {"bisection": [], "linear": []}
        for _ in range(repeats):
            for method in seconds:
                rows, s = timed(lambda: gain_map(ControllerDesign.paper(15), gains, MapSettings(method=method), gain_at))
                rows_all[f"{method}, {gain_at}"] = rows
                seconds[method].append(s)
        for method, times in seconds.items():
            rows, s = rows_all[f"{method}, {gain_at}"], min(times)
            best = max(rows, key=lambda r: r["delta_max"] - r["delta_min"])
            solves = sum(r["solves"] for r in rows)
            print(f"  {method:9s} {s:7.1f} s  {solves:4d} solves   best C = {best['C']:g}: "
                  f"[{best['delta_min']:+.4f}, {best['delta_max']:+.4f}]   (runs: {', '.join(f'{t:.1f}' for t in times)} s)")
            for r in rows:
                print(f"     C = {r['C']:4g}  [{r['delta_min']:+.4f}, {r['delta_max']:+.4f}]  {r['solves']:3d} solves "
                      f"{r['seconds']:6.2f} s")
            out[f"map_{method}{suffix}_s"] = s
            out[f"map_{method}{suffix}_solves"] = solves
            out[f"map_{method}{suffix}_best"] = {k: best[k] for k in ("C", "delta_min", "delta_max")}
        out[f"map_ratio_linear_over_bisection{suffix}"] = out[f"map_linear{suffix}_s"] / out[f"map_bisection{suffix}_s"]
    if maps_json:
        with open(maps_json, "w") as fh:
            json.dump(rows_all, fh, indent=1)


def cost_against_n(out, ns):
    print("== cost against N: one quadratic test (kyp) on [-0.325, 0.3], C = 4, delta at the plant input")
    print(f"  {'N':>4s} {'order':>6s} {'unknowns':>9s} {'verdict':>14s} {'margin':>10s} {'build s':>8s} "
          f"{'test s':>8s} {'peak MiB':>9s}")
    table = []
    for N in ns:
        modes, poly_s = timed(lambda: loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="input"))
        test, build = timed(lambda: MultiplierTest(modes))
        r, s = timed(lambda: test(*PAPER))
        _, _, mem = measured(lambda: MultiplierTest(modes)(*PAPER))  # again, memory traced
        unknowns = modes.n * (modes.n + 1) // 2
        margin = float("nan") if r.checked_margin is None else r.checked_margin
        row = {"N": N, "order": modes.n, "unknowns_in_P": unknowns, "verdict": r.verdict, "margin": margin,
               "polytope_s": poly_s, "build_s": build, "test_s": s, "seconds": poly_s + build + s,
               "peak_mib": mem, "frequencies": len(test.frequencies)}
        table.append(row)
        print(f"  {N:4d} {modes.n:6d} {unknowns:9d} {r.verdict:>14s} {margin:10.2e} {poly_s + build:8.2f} "
              f"{s:8.2f} {row['peak_mib']:9.1f}")
        if N == 125:
            out["n125_s"], out["n125_verdict"], out["n125_peak_mib"] = row["seconds"], r.verdict, row["peak_mib"]
            out["n125_margin"] = margin
    out["cost_vs_N"] = table


def _without_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def map_n125(out, gains, workers, methods=("bisection", "screened"), gain_ats=("input", "output")):
    """The N = 125 map serially (region.gain_map, one realisation after the other) by each of
    ``methods``, then by the last of them as tasks on local clusters of each of ``workers``
    processes; rows compared, speed-ups and the 64-core estimate."""
    print(f"== Fig. 8 map, N = 125, gains {', '.join(f'{g:g}' for g in gains)}, delta at the plant "
          f"{' and '.join(gain_ats)}: serial ({', '.join(methods)}) and as tasks ({methods[-1]})")
    serial, t_serial = {}, {}
    for m in methods:
        serial[m], t_serial[m] = timed(lambda: {g: gain_map(ControllerDesign.paper(125), gains, MapSettings(method=m), g)
                                                for g in gain_ats})
        solves = sum(r["solves"] for g in gain_ats for r in serial[m][g])
        out[f"map_n125_serial_{m}_s"], out[f"map_n125_serial_{m}_solves"] = t_serial[m], solves
        print(f"  serial, {m:9s} (region.gain_map)  {t_serial[m]:8.1f} s  {solves:4d} tests"
              + (f"  {methods[0]} / this {t_serial[methods[0]] / t_serial[m]:5.2f}" if m != methods[0] else ""))
    if len(methods) > 1:
        diff = max(abs(a[k] - b[k]) for g in gain_ats for a, b in zip(serial[methods[0]][g], serial[methods[-1]][g])
                   for k in ("delta_min", "delta_max"))
        out["map_n125_bounds_max_difference"] = diff
        print(f"  largest difference of the bounds, {methods[0]} against {methods[-1]}: {diff:.4f}")
    last = methods[-1]
    for k in workers:
        with distributed.connect(workers=k) as client:
            run = distributed.run_map(ControllerDesign.paper(125), gains, gain_ats, MapSettings(method=last),
                                      client=client, progress=False)
        same = all(_without_seconds(run.rows[g]) == _without_seconds(serial[last][g]) for g in gain_ats)
        tasks = sum(t["seconds"] for t in run.tasks)
        longest = max(t["seconds"] for t in run.tasks)
        print(f"  {k} worker{'s' if k > 1 else ' '} (dask, {last})  {run.seconds:8.1f} s  serial / this "
              f"{t_serial[last] / run.seconds:5.2f}  rows identical: {same}  ({len(run.tasks)} tasks, {tasks:.0f} s "
              f"of task time, longest {longest:.0f} s)")
        out[f"map_n125_workers{k}_s"] = run.seconds
        out[f"map_n125_ratio_serial_over_workers{k}"] = t_serial[last] / run.seconds
        out[f"map_n125_workers{k}_identical"] = same
        out["map_n125_task_seconds"], out["map_n125_longest_task_s"] = tasks, longest
        out["map_n125_expected_64_cores_s"] = run.expected_wall(64)
    if workers:
        print(f"  expected on 64 cores: {out['map_n125_expected_64_cores_s']:.0f} s (task time / 64, at least the "
              f"longest chain of legs)")
    for m in methods:
        for g in gain_ats:
            for r in serial[m][g]:
                print(f"     {m:9s} {g:6s} C = {r['C']:4g}  [{r['delta_min']:+.4f}, {r['delta_max']:+.4f}]  "
                      f"{r['solves']:3d} tests {r['seconds']:7.1f} s")


#: the dwell-time rows: (N, delta tested); at N = 15, 0.45 lies beyond the quadratic (0.3) and the
#: switched (0.35) intervals and needs the runs graph; at N = 125 the Geromel-Colaneri graph
DWELL_CASES = ((15, 0.45), (125, 0.05))


def dwell_tests(out):
    print("== one dwell-time test (closed runs >= N samples, constant delta), C = 4, delta at the plant output")
    print(f"  {'N':>4s} {'order':>6s} {'delta':>6s} {'verdict':>14s} {'graph':>6s} {'margin':>10s} {'test s':>8s}"
          f"   destabilising above (s)")
    for N, delta in DWELL_CASES:
        modes = loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="output")
        test = FrozenDwellTest(modes, N)
        r, s = timed(lambda: test(delta))
        w, fs = timed(lambda: dwell_falsification_bound(modes, N, 1.0, start=0.4))
        margin = float("nan") if r.checked_margin is None else r.checked_margin
        form = r.graph.form if r.graph is not None else "-"
        unstable = None if w is None else w.delta
        if w is None:
            signal = "none found"
        elif len(w.sequence) == 1:
            signal = f"mode {w.sequence[0] + 1} frozen"
        else:
            signal = f"cycle {w.sequence.count(0)} open + {w.sequence.count(1)} closed"
        print(f"  {N:4d} {modes.n:6d} {delta:6.3f} {r.verdict:>14s} {form:>6s} {margin:10.2e} {s:8.2f}   "
              f"{unstable if unstable is None else format(unstable, '.4f')} ({fs:.1f} s, {signal})")
        out[f"dwell_n{N}_s"], out[f"dwell_n{N}_verdict"], out[f"dwell_n{N}_delta"] = s, r.verdict, delta
        out[f"dwell_n{N}_graph"], out[f"dwell_n{N}_margin"] = form, margin
        out[f"dwell_n{N}_unstable_max"], out[f"dwell_n{N}_falsify_s"] = unstable, fs


#: the frozen gc problem where the barrier method stops and interior point certifies (N = 15, C = 4,
#: delta at the plant input)
INTERIOR_CASE = (15, -0.93)


def dwell_interior(out):
    N, delta = INTERIOR_CASE
    print(f"== one frozen gc dwell problem, N = {N}, C = 4, delta = {delta} at the plant input: barrier "
          "against interior point (FrozenDwellTest(interior=True))")
    modes = loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="input")
    for label, interior in (("barrier", False), ("barrier, then interior point", True)):
        test = FrozenDwellTest(modes, N, form="gc", interior=interior)
        r, s = timed(lambda: test(delta))
        margin = float("nan") if r.checked_margin is None else r.checked_margin
        print(f"  {label:30s} {r.verdict:>14s} ({r.solver})  margin {margin:10.2e}  {s:7.2f} s")
        key = "interior" if interior else "barrier"
        out[f"dwell_{key}_n{N}_s"], out[f"dwell_{key}_n{N}_verdict"] = s, r.verdict
    print(f"  interior / barrier time: {out[f'dwell_interior_n{N}_s'] / out[f'dwell_barrier_n{N}_s']:.1f}")


def dwell_pieces(out):
    """The lower side at N = 15, C = 4, from the quadratic bound: dwell pieces (gc) against pieces of (16)."""
    N, h_min = 15, 1e-3
    print(f"== constant delta beyond the quadratic interval, N = {N}, C = 4, lower side, pieces down to {h_min:g}: "
          "Geromel-Colaneri dwell pieces against pieces of (16) (robustness.quadpieces)")
    design = ControllerDesign.paper(N, 4.0)
    tests = quadratic_tests(design)
    sides = quadratic_sides(design, tests=tests)
    start, seed = -sides["delta_min"], sides["certificates"]["min"]
    modes = design.polytope(seed[0])
    test = FrozenDwellTest(modes, N, form="gc")
    gc, gc_s = timed(lambda: constant_interval(test, -1, 1.0, h_min=h_min, certified=start, seed=test.seed(seed[1])))
    qp, qp_s = timed(lambda: quadratic_pieces(tests, -1, start, 1.0, h_min=h_min))
    for label, r, s in (("dwell pieces, gc graph", gc, gc_s), ("pieces of (16)", qp, qp_s)):
        print(f"  {label:24s} from {-start:+.4f} to {r.bound:+.4f}  {len(r.pieces):4d} pieces  {s:7.2f} s")
    print(f"  gc / (16) time: {gc_s / qp_s:.1f}")
    out["pieces_gc_n15_s"], out["pieces_gc_n15_bound"] = gc_s, gc.bound
    out["pieces_16_n15_s"], out["pieces_16_n15_bound"] = qp_s, qp.bound


def popov_guard(out, gains):
    """The N = 125 map legs at ``gains`` (input) with and without the Popov guard of the multiplier
    test (:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest._popov_violated`; ``POPOV_RTOL = inf``
    turns it off): bounds compared, time ratio."""
    print(f"== N = 125, gains {', '.join(f'{g:g}' for g in gains)}, delta at the plant input, bisection: "
          "Riccati equations the Popov function shows unsolvable skipped or solved")
    rtol = kyp.POPOV_RTOL
    try:
        kyp.POPOV_RTOL = float("inf")
        solved, solved_s = timed(lambda: gain_map(ControllerDesign.paper(125), gains))
    finally:
        kyp.POPOV_RTOL = rtol
    skipped, skipped_s = timed(lambda: gain_map(ControllerDesign.paper(125), gains))
    same = _without_seconds(solved) == _without_seconds(skipped)
    print(f"  all solved {solved_s:7.1f} s   skipped {skipped_s:7.1f} s   ratio {solved_s / skipped_s:5.2f}   "
          f"rows identical: {same}")
    out["popov_solved_s"], out["popov_skipped_s"] = solved_s, skipped_s
    out["popov_ratio"], out["popov_identical"] = solved_s / skipped_s, same


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", default="1,2,3,4,5,6,7,8,9,10")
    ap.add_argument("--ns", default="15,25,50,75,100,125")
    ap.add_argument("--reference", action=argparse.BooleanOptionalAction, default=True,
                    help="also time the interior-point (cvxpy/Clarabel) test at N = 15 (~20 s)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each map (the best is reported)")
    ap.add_argument("--maps-json", default=None, help="also write the rows of the maps to this JSON file")
    ap.add_argument("--dwell", action=argparse.BooleanOptionalAction, default=True,
                    help="also time one dwell-time test at N = 15 and N = 125, and one frozen problem by interior "
                         "point at N = 15 (about 1.5 min)")
    ap.add_argument("--popov", action=argparse.BooleanOptionalAction, default=True,
                    help="also time N = 125 map legs with and without the Popov guard (about 3 min)")
    ap.add_argument("--popov-gains", default="4", help="gains of those legs")
    ap.add_argument("--n125-map", action=argparse.BooleanOptionalAction, default=False,
                    help="also time the N = 125 map serial and as tasks (about an hour at 10 gains: see --n125-gains)")
    ap.add_argument("--n125-map-only", action="store_true", help="time the N = 125 map only")
    ap.add_argument("--n125-gains", default="1,2,3,4,5,6,7,8,9,10", help="gains of the N = 125 map")
    ap.add_argument("--n125-workers", default="1,2", help="local Dask clusters to time (processes, comma-separated)")
    ap.add_argument("--n125-methods", default="bisection,screened",
                    help="search methods of the serial N = 125 maps (the last one also runs on Dask)")
    args = ap.parse_args(argv)
    out = {}
    if not args.n125_map_only:
        one_test(out, args.reference)
        maps(out, [float(g) for g in args.gains.split(",")], args.maps_json, args.repeats)
        cost_against_n(out, [int(n) for n in args.ns.split(",")])
        if args.dwell:
            dwell_tests(out)
            dwell_interior(out)
            dwell_pieces(out)
        if args.popov:
            popov_guard(out, [float(g) for g in args.popov_gains.split(",")])
    if args.n125_map or args.n125_map_only:
        map_n125(out, [float(g) for g in args.n125_gains.split(",")],
                 [int(k) for k in args.n125_workers.split(",") if k.strip()],
                 tuple(m.strip() for m in args.n125_methods.split(",") if m.strip()))
    out["process_peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    print(f"== peak resident memory of this process: {out['process_peak_rss_mib']:.0f} MiB")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
