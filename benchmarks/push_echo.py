"""Benchmark: the echo of a push through the switching scheme, per law, plant, push and Q.

Metric (px).  Breathing of 100 px and period ``T = N Ts`` (``N = 50``), PRC active from ``2 T``,
``C = Cref = 2``, the default threshold; a push of ``+20`` px at ``t_p = 10.3 T``, held, or released
``L`` later (``L / T`` in 0.25, 0.5, 1, 1.5, 3).  The push's effect is the error of the run minus
that of the same run without the push, for the switching scheme and for ``C`` alone (the feedback
scheme with the PRC never active).  The excess in period ``j`` is

    max |effect_switching| - max |effect_C alone|   over [t_r + j T, t_r + (j + 1) T),  j = 1, 2,

with ``t_r`` the release (``t_p`` for a held push): what the PRC adds to the push one and two
periods after the push has ended.  Goal of the law: both excesses <= 2 % of the push (0.4 px).
Plants: the stage ``z^-2 (0.02 + 0.015 z^-1) / (1 - 1.6 z^-1 + 0.64 z^-2)``, a first-order lag
``z^-1 0.1 / (1 - 0.9 z^-1)`` (both ``Ts = 0.01`` s) and the endoscope axis at ``Ts = 0.04`` s.  The
laws: the paper's (``hold="period"``, ``gate="action"``) and the memory gate with the event hold
(``hold="event"``, ``gate="memory"``, ``max_closed = 3 N``, ``reopen_delay = floor(N / 2)``,
``event_level = 5``, ``handover = 5`` periods: the event memory of :class:`repswitch.prc.GatedRepetitiveLaw`).  The last line is one JSON object: excess
per law, plant, Q and push.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import replace

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q, unit_q
from repswitch.metrics import push_excess
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.scenarios import Scenario
from repswitch.schemes import simulate
from repswitch.switching import SwitchingLaw

N = 50
PUSH = 20.0
RELEASES = (None, 0.25, 0.5, 1.0, 1.5, 3.0)
PLANTS = {"stage": DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01),
          "first-order": DiscretePlant(b=[0.1], a=[1, -0.9], d=1, Ts=0.01),
          "endoscope": endoscope_axis(0.04)}


LAWS = {"paper": dict(hold="period", gate="action"), "memory-event": dict(hold="event", gate="memory")}


def excess(model, q, law, release):
    """``(excess +1 T, excess +2 T)`` (px) of a push released ``release`` periods after it (None: held)."""
    T = N * model.Ts
    steps = ((10.3 * T, PUSH),) if release is None else ((10.3 * T, PUSH), ((10.3 + release) * T, -PUSH))
    sc = Scenario("push", Ts=model.Ts, duration=20 * T, period=T, t_on=2 * T, amplitude=100.0,
                  disturbance_steps=steps)
    sc0 = replace(sc, disturbance_steps=())
    design = ControllerDesign(model, N, q, C=2.0, Cref=2.0)
    design = replace(design, switching=SwitchingLaw(design.sigma, **LAWS[law]))
    sw, sw0 = simulate("switching", sc, design), simulate("switching", sc0, design)
    ca, ca0 = (simulate("feedback", replace(s, t_on=1e9), design) for s in (sc, sc0))
    return push_excess(sw.t, sw.error - sw0.error, ca.error - ca0.error, (10.3 + (release or 0.0)) * T, T)


def main() -> dict:
    warnings.simplefilter("ignore", UserWarning)          # Q = 1 and the push-free runs are intended
    out = {}
    for law in LAWS:
        for name, model in PLANTS.items():
            for qname, q in (("unit", unit_q()), ("paper", paper_q())):
                for release in RELEASES:
                    key = f"{law}/{name}/{qname}/{'held' if release is None else f'{release:g}T'}"
                    out[key] = excess(model, q, law, release)
                    print(f"{key:32s} +1T {out[key][0]:+7.2f}  +2T {out[key][1]:+7.2f} px", flush=True)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
