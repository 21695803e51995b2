"""Per gain: certified dwell-time interval and destabilising bounds side by side (``lmi-map --test dwell``).

For each feedback gain ``C`` and the switching law's dwell time (closed runs of at least
``dwell = N`` samples, :mod:`.dwell`), both for a *constant* unknown gain error ``delta``:

* ``delta_min``, ``delta_max`` — every constant ``delta`` in between is certified, by pieces whose
  chain certificates also cover a ``delta`` varying inside each piece
  (:func:`~.dwell.constant_interval`);
* ``frozen_delta_min``, ``frozen_delta_max`` — the outermost single ``delta`` with a frozen
  certificate met on the way (a point, not an interval);
* ``unstable_min``, ``unstable_max`` — the ``delta`` closest to the certified bounds on each side
  at which a signal the law can produce (a periodic cycle ``A_2^b A_1^a`` with ``b >= dwell``, or
  a run that never ends) has spectral radius above 1
  (:func:`~.falsify.dwell_falsification_bound`, scanned from the certified bound outwards, where
  nothing can destabilise): no certificate can exist there; ``None`` if none was found up to
  ``|delta| = 1.5``.

The per-mode spectral bounds (``spectral_min``, ``spectral_max``, :mod:`.spectral`) are the
necessary bounds of a switch that never switches.  Optionally (``time_varying=True``) the
interval certified for a ``delta`` varying arbitrarily in it (:class:`~.dwell.TimeVaryingDwellTest`
along the search path of :mod:`.search`) is added as ``tv_delta_min``, ``tv_delta_max``.
"""
from __future__ import annotations

import time

from .._validate import check_int, check_positive
from .dwell import DWELL_MARGIN, FrozenDwellTest, TimeVaryingDwellTest, constant_interval
from .falsify import dwell_falsification_bound
from .polytope import loop_polytope
from .region import search_limits
from .search import search_interval

__all__ = ["dwell_row", "dwell_gain_row", "dwell_map"]


def _signal(w):
    if w is None:
        return None
    a, b = w.sequence.count(0), w.sequence.count(1)
    return {"open": a, "closed": b, "growth": w.growth, "delta": w.delta,
            "kind": "frozen mode" if a + b == 1 else "cycle"}


def dwell_row(modes, C: float, dwell: int, form: str = "auto", margin: float = DWELL_MARGIN, tol: float = 0.001,
              h_min: float = 1e-4, budget: float | None = None, time_varying: bool = False, progress=None,
              certified: tuple[float, float] = (0.0, 0.0)) -> dict:
    """The row of one gain (module docstring) for the loop ``modes``.

    ``certified``: an interval ``[delta_min, delta_max]`` containing 0 already certified for
    arbitrary switching (e.g. by the quadratic test (16)); the pieces of each side start at its
    end (:func:`~.dwell.constant_interval`), recorded as ``certified_min``, ``certified_max``.

    The graphs of ``form`` (:func:`~.dwell.default_graphs`; ``"auto"``: Geromel-Colaneri, then
    the runs graph for small loops) are *phases*: each continues, with its own frozen
    certificates, from where the previous one stopped (the cheap graph covers the easy part,
    the rich one only the last stretch); ``phases_max``, ``phases_min`` record each phase's
    bound, solves and seconds.  ``budget`` is shared by the phases of a side.
    """
    dwell = check_int(dwell, "dwell", minimum=1)
    tol = check_positive(tol, "tol")
    start = time.perf_counter()
    limits = search_limits(modes)
    row = {"C": float(C), "dwell": dwell, "spectral_min": limits[0], "spectral_max": limits[1],
           "case": "constant delta"}
    lo, hi = (float(v) for v in certified)
    if not (lo <= 0.0 <= hi):
        raise ValueError(f"certified must be an interval (delta_min, delta_max) containing 0, got {certified!r}")
    row["certified_min"], row["certified_max"] = lo, hi
    graphs = FrozenDwellTest(modes, dwell, form=form, margin=margin).graphs
    solves = 0
    for side, key in ((1.0, "max"), (-1.0, "min")):
        limit = abs(limits[1 if side > 0 else 0])
        covered = min(hi if side > 0 else -lo, limit)
        phases, frozen, t_side = [], 0.0, time.perf_counter()
        for graph in graphs:  # each phase continues from where the previous one stopped
            left = None if budget is None else budget - (time.perf_counter() - t_side)
            if left is not None and left <= 0:
                break
            if progress is not None:
                progress(f"C = {C:g}: certifying towards {side * limit:+.4f} with the {graph.form} graph")
            test = FrozenDwellTest(modes, dwell, margin=margin, graphs=(graph,))
            r = constant_interval(test, side, limit, h_min=h_min, budget=left, progress=progress, certified=covered)
            covered, frozen = max(covered, abs(r.bound)), max(frozen, abs(r.frozen_bound))
            solves += r.solves
            phases.append({"graph": graph.form, "bound": r.bound, "solves": r.solves, "pieces": len(r.pieces),
                           "seconds": r.seconds, "stop": r.stop})
        row[f"delta_{key}"] = side * covered
        row[f"frozen_delta_{key}"] = side * frozen
        row[f"pieces_{key}"] = sum(ph["pieces"] for ph in phases)
        row[f"stop_{key}"] = phases[-1]["stop"] if phases else f"time budget of {budget:g} s spent"
        row[f"phases_{key}"] = phases
        row[f"certify_{key}_seconds"] = time.perf_counter() - t_side
        t0 = time.perf_counter()  # nothing destabilises where it is certified: scan from there
        w = dwell_falsification_bound(modes, dwell, side, tol=tol, start=covered)
        row[f"unstable_{key}"] = None if w is None else w.delta
        row[f"unstable_{key}_signal"] = _signal(w)
        row[f"falsification_{key}_seconds"] = time.perf_counter() - t0
        if progress is not None:
            progress(f"C = {C:g}: certified {side * covered:+.4f}, destabilising {row[f'unstable_{key}']} "
                     f"({row[f'falsification_{key}_seconds']:.1f} s)")
    row["solves"] = solves
    row["gap_max"] = None if row["unstable_max"] is None else row["unstable_max"] - row["delta_max"]
    row["gap_min"] = None if row["unstable_min"] is None else row["delta_min"] - row["unstable_min"]
    if time_varying:
        tv = TimeVaryingDwellTest(modes, dwell, margin=margin)
        res = search_interval(tv, "bisection", tol=tol, limits=limits, progress=progress)
        row["tv_delta_min"], row["tv_delta_max"] = res.delta_min, res.delta_max
        row["tv_solves"] = res.solves
    row["seconds"] = time.perf_counter() - start
    return row


def dwell_gain_row(N: int, C: float, dwell: int | None = None, q=None, gain_at: str = "input", form: str = "auto",
                   margin: float = DWELL_MARGIN, tol: float = 0.001, h_min: float = 1e-4, budget: float | None = None,
                   time_varying: bool = False, progress=None) -> dict:
    """:func:`dwell_row` of the endoscope loop with period ``N`` and gain ``C`` (``dwell`` defaults to
    ``N``: the default law), with ``certified_nominal``; a loop unstable at ``delta = 0`` gets a row of
    zeros and the reason (``note``)."""
    N = check_int(N, "N", minimum=1)
    dwell = N if dwell is None else check_int(dwell, "dwell", minimum=1)
    C = float(C)
    modes = loop_polytope(N, C, q=q, gain_at=gain_at)
    try:
        search_limits(modes)
    except ValueError as exc:  # nominal loop unstable
        return {"C": C, "dwell": dwell, "delta_min": 0.0, "delta_max": 0.0, "unstable_min": 0.0,
                "unstable_max": 0.0, "certified_nominal": False, "note": str(exc)}
    row = dwell_row(modes, C, dwell, form, margin, tol, h_min, budget, time_varying, progress)
    row["certified_nominal"] = True
    return row


def dwell_map(N: int, gains, dwell: int | None = None, q=None, gain_at: str = "input", form: str = "auto",
              margin: float = DWELL_MARGIN, tol: float = 0.001, h_min: float = 1e-4, budget: float | None = None,
              time_varying: bool = False, progress=None) -> list[dict]:
    """:func:`dwell_gain_row` for every gain at period ``N`` (``dwell`` defaults to ``N``: the default law)."""
    N = check_int(N, "N", minimum=1)
    gains = [float(C) for C in gains]
    if not gains:
        raise ValueError("gains must contain at least one gain")
    rows = []
    for C in gains:
        if progress is not None:
            progress(f"C = {C:g}:")
        row = dwell_gain_row(N, C, dwell, q, gain_at, form, margin, tol, h_min, budget, time_varying, progress)
        rows.append(row)
        if progress is not None and row["certified_nominal"]:
            progress(f"C = {C:g}: certified [{row['delta_min']:+.4f}, {row['delta_max']:+.4f}], destabilising "
                     f"{row['unstable_min']} / {row['unstable_max']} ({row['seconds']:.1f} s)")
    return rows
