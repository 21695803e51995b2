"""Benchmark: the block simulator against python-control ``forced_response`` (same process).

A 200 s run of the switching scheme at N = 125 (fig5 timings, delta = 0.3) through
``repswitch.schemes.simulate`` (block method and per-sample reference method), and
the same 200 s through the mode-1 closed-loop state space (Fig. 9, order 260) with
``control.forced_response``; then a batch of 100 delta values against 100 single
runs.  CPU time (``time.process_time``), best of several repetitions.  The last line
is one JSON object.
"""
from __future__ import annotations

import json
import time

import control
import numpy as np

from repswitch.closedloop import switched_loop
from repswitch.design import ControllerDesign
from repswitch.plants import endoscope_axis
from repswitch.scenarios import get_scenario
from repswitch.schemes import simulate


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def main() -> dict:
    design = ControllerDesign(endoscope_axis(), 125)
    sc = get_scenario("fig5", duration=200.0)
    loop = switched_loop(design.prc, 4.0, 0.3, 1)
    U = np.vstack([sc.reference(), sc.disturbance()])
    deltas = np.linspace(-0.3, 0.3, 100)

    sim_s = best(lambda: simulate("switching", sc, design, delta=0.3), 7)
    sample_s = best(lambda: simulate("switching", sc, design, delta=0.3, method="sample"), 3)
    fr_s = best(lambda: control.forced_response(loop, T=sc.t, U=U), 3)
    batch_s = best(lambda: simulate("switching", sc, design, delta=deltas), 2)
    singles_s = 100 * sim_s
    figures = {
        "samples": int(sc.t.size),
        "sim_ms": round(1e3 * sim_s, 2),
        "sim_per_sample_ms": round(1e3 * sample_s, 2),
        "forced_response_ms": round(1e3 * fr_s, 2),
        "ratio": round(fr_s / sim_s, 2),
        "batch100_ms": round(1e3 * batch_s, 1),
        "singles100_ms": round(1e3 * singles_s, 1),
        "batch_ratio": round(singles_s / batch_s, 2),
        "goal": "ratio >= 5, sim_ms < 50, batch_ratio > 1",
    }
    print(f"200 s switching run, N = 125 ({sc.t.size} samples), CPU time, best of several:")
    print(f"  repswitch block simulator      {figures['sim_ms']:8.2f} ms")
    print(f"  repswitch per-sample reference {figures['sim_per_sample_ms']:8.2f} ms")
    print(f"  control.forced_response (mode 1, order {loop.nstates}) {figures['forced_response_ms']:8.2f} ms")
    print(f"  ratio forced_response / block  {figures['ratio']:8.2f}")
    print(f"  batch of 100 deltas {figures['batch100_ms']:.1f} ms vs 100 single runs {figures['singles100_ms']:.1f} ms")
    print(json.dumps(figures))
    return figures


if __name__ == "__main__":
    main()
