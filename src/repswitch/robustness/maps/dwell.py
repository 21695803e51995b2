"""Per gain: certified dwell-time interval and destabilising bounds side by side (``lmi-map --test dwell``).

For each feedback gain ``C`` and the switching law's dwell time (closed runs of at least
``dwell = N`` samples, :mod:`repswitch.robustness.dwell.lyapunov`), both for a *constant* unknown gain error ``delta``:

* ``delta_min``, ``delta_max`` — every constant ``delta`` in between is certified, by pieces whose
  chain certificates also cover a ``delta`` varying inside each piece
  (:func:`~repswitch.robustness.dwell.continuation.constant_interval`);
* ``frozen_delta_min``, ``frozen_delta_max`` — the outermost single ``delta`` with a frozen
  certificate met on the way (a point, not an interval);
* ``unstable_min``, ``unstable_max`` — the ``delta`` closest to the certified bounds on each side
  at which a signal the law can produce (a periodic cycle ``A_2^b A_1^a`` with ``b >= dwell``, or
  a run that never ends) has spectral radius above 1
  (:func:`~repswitch.robustness.bounds.falsify.dwell_falsification_bound`, scanned from the certified bound outwards, where
  nothing can destabilise): no certificate can exist there; ``None`` if none was found up to
  ``|delta| = 1.5``.

The pieces of each side start where the quadratic test (16) already certifies the loop for
arbitrary switching (``start="quadratic"``, :func:`quadratic_sides`: ``[delta, 0]`` and ``[0,
delta]`` searched by bisection in both realisations of the gain error, which for a constant
``delta`` are similar), recorded as ``certified_min``, ``certified_max``; by default (``start="pieces"``)
short intervals of (16), each with its own certificate and in either realisation, extend each
side first (:mod:`repswitch.robustness.dwell.continuation`, the phase ``"quadratic"`` of ``phases_min``, ``phases_max``),
and the dwell pieces start beyond them; ``start="zero"`` starts them at the nominal loop.

With ``path`` (a graph form, e.g. ``"cycles"``) a last phase of each side (``"kind": "path"`` in
``phases_min``, ``phases_max``) continues from the side's bound by intervals between frozen
certificates of that graph whose matrices are interpolated (:func:`~repswitch.robustness.dwell.continuation.path_interval`):
these cover every *constant* ``delta`` in them, each with its own certificate, but not a
``delta`` varying inside them (the chain pieces of the earlier phases cover that too).

The per-mode spectral bounds (``spectral_min``, ``spectral_max``, :mod:`repswitch.robustness.bounds.spectral`) are the
necessary bounds of a switch that never switches.  Optionally (``time_varying=True``) the
interval certified for a ``delta`` varying arbitrarily in it (:class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest`
along the search path of :mod:`repswitch.robustness.maps.search`) is added as ``tv_delta_min``, ``tv_delta_max``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

from ..._validate import check_choice, check_int, check_positive
from ...plants import GAIN_AT, check_gain_at
from ..certificate import DEFAULT_MARGIN
from ..dwell.continuation import constant_interval, path_interval, quadratic_pieces
from ..dwell.graphs import FORMS, default_graphs, gc_nodes
from ..dwell.lyapunov import DWELL_MARGIN, FrozenDwellTest, TimeVaryingDwellTest
from ..bounds.falsify import dwell_falsification_bound
from ..quadratic.kyp import MultiplierTest
from .region import search_limits
from .search import Recorder, search_interval, walk_leg

__all__ = ["STARTS", "DwellSettings", "check_start", "check_path", "quadratic_tests", "quadratic_sides", "dwell_row",
           "dwell_gain_row", "dwell_map"]

#: Where the dwell pieces of :func:`dwell_gain_row` start: beyond the pieces of (16) that extend the
#: quadratic test's bounds (:mod:`repswitch.robustness.dwell.continuation`), at those bounds, or at ``delta = 0``.
STARTS = ("pieces", "quadratic", "zero")


def check_start(start: str) -> str:
    """Return ``start``; raise unless it is one of :data:`STARTS`."""
    check_choice(start, "start", STARTS)
    return start


def check_path(path):
    """Return ``path``; raise unless it is ``None`` or one of the graph forms :data:`~repswitch.robustness.dwell.graphs.FORMS`."""
    if path is not None and path not in FORMS:
        raise ValueError(f"path must be None or one of {FORMS}, got {path!r}")
    return path


@dataclass(frozen=True)
class DwellSettings:
    """How the row of one gain is certified and bounded (everything of a dwell map but the design).

    Parameters
    ----------
    dwell : int, >= 1, or None
        Dwell time of the switching law (closed runs of at least ``dwell`` samples); ``None``: the
        design's ``N`` (the default law).
    gain_at : {"input", "output"}
        Realisation of the gain error of the loop whose row is computed.
    form : str
        Graphs of the frozen test, in phases (:func:`~repswitch.robustness.dwell.graphs.default_graphs`;
        ``"auto"``: Geromel-Colaneri, then the runs graph for small loops).
    margin : float
        Strictness margin of the dwell pieces (:data:`~repswitch.robustness.dwell.lyapunov.DWELL_MARGIN`).
    tol : float, > 0
        Resolution of the quadratic sides, the falsification scan and the time-varying search.
    h_min : float
        Smallest half-width of a certified piece of ``delta``.
    budget : float or None
        Time budget of each side, s (``None``: none; with one a row depends on the machine's speed).
    time_varying : bool
        Also certify an interval for a ``delta`` varying arbitrarily in it (``tv_delta_min``, ``tv_delta_max``).
    start : {"pieces", "quadratic", "zero"}
        Where the dwell pieces start (:data:`STARTS`, :func:`dwell_gain_row`).
    interior : bool
        Solve again by interior point the frozen solves the barrier method does not certify.
    path : str or None
        A graph form: a last phase of interpolated certificates (:func:`dwell_row`).
    """

    dwell: int | None = None
    gain_at: str = "input"
    form: str = "auto"
    margin: float = DWELL_MARGIN
    tol: float = 0.001
    h_min: float = 1e-4
    budget: float | None = None
    time_varying: bool = False
    start: str = "pieces"
    interior: bool = False
    path: str | None = None

    def __post_init__(self):
        if self.dwell is not None:
            object.__setattr__(self, "dwell", check_int(self.dwell, "dwell", minimum=1))
        check_gain_at(self.gain_at)
        object.__setattr__(self, "tol", check_positive(self.tol, "tol"))
        check_start(self.start)
        check_path(self.path)


def _signal(w):
    if w is None:
        return None
    a, b = w.sequence.count(0), w.sequence.count(1)
    return {"open": a, "closed": b, "growth": w.growth, "delta": w.delta,
            "kind": "frozen mode" if a + b == 1 else "cycle"}


def quadratic_tests(design, margin: float = DEFAULT_MARGIN) -> dict:
    """``{gain_at: MultiplierTest}``: the tests of (16) on the design's loop in each realisation of the gain error."""
    return {gain_at: MultiplierTest(design.polytope(gain_at), margin=margin) for gain_at in GAIN_AT}


def quadratic_sides(design, tol: float = 0.001, margin: float = DEFAULT_MARGIN, progress=None, tests=None,
                    record=None) -> dict:
    """Per side, how far the quadratic test (16) certifies the loop from ``delta = 0``.

    For each realisation of the gain error (:data:`~repswitch.plants.GAIN_AT`), the multiplier
    test (:class:`~repswitch.robustness.quadratic.kyp.MultiplierTest`, every certificate re-checked by ``eigvalsh``) bisects
    ``[-a, 0]`` and ``[0, b]`` (the lower and upper legs of :mod:`repswitch.robustness.maps.search` from the nominal loop,
    to ``tol``).  A certificate of ``[0, b]`` in either realisation holds for every constant
    ``delta`` in it in both (they are similar for a constant ``delta``) and for arbitrary
    switching, hence for the signals of the switching law: the sides are the larger of the two.
    ``tests``: those of :func:`quadratic_tests` (built here by default; ``margin`` is theirs).
    ``record``: a callable told of each side's certificate (:func:`dwell_row`, event ``"quadratic"``).

    Returns
    -------
    dict
        ``delta_min``, ``delta_max`` (``0.0`` where nothing is certified), ``by`` (the realisation
        of each side, ``None`` for 0), ``solves``, ``seconds`` and ``certificates``: per side,
        ``(gain_at, P)`` with ``P`` the certificate of (16) on that side's interval in the plant
        coordinates of ``design.polytope(gain_at)`` (``None`` for 0); ``nominal``: whether a re-checked
        certificate of (16) holds at ``delta = 0`` in either realisation.
    """
    start = time.perf_counter()
    tol = check_positive(tol, "tol")
    sides, best, solves, nominal_ok = {"min": 0.0, "max": 0.0}, {"min": None, "max": None}, 0, False
    tests = quadratic_tests(design, margin) if tests is None else tests
    for gain_at in GAIN_AT:
        limits = search_limits(design.polytope(gain_at))
        check = Recorder(tests[gain_at], progress)
        ok, _ = check(0.0, 0.0, "nominal")
        nominal = check.last_certified
        nominal_ok = nominal_ok or bool(ok)
        if ok:
            for key, leg in (("min", "lower"), ("max", "upper")):
                check.last_certified = nominal  # both legs start from the nominal loop
                extent = walk_leg(check, "bisection", leg, limits, tol=tol)
                if extent > sides[key]:
                    sides[key], best[key] = extent, (gain_at, check.test)
        solves += len(check.history)
    certificates = {}
    for key, won in best.items():  # the certificate of each side's interval, solved again
        certificates[key] = None
        if won is not None:
            gain_at, test = won
            lo, hi = (-sides[key], 0.0) if key == "min" else (0.0, sides[key])
            r = test(lo, hi)
            solves += 1
            if r.certified:
                certificates[key] = (gain_at, test.scaling.T @ r.P[0] @ test.scaling)
                if record is not None:
                    record({"kind": "quadratic", "side": key, "gain_at": gain_at, "delta_min": lo,
                            "delta_max": hi, "P": r.P[0]})
    return {"delta_min": -sides["min"], "delta_max": sides["max"], "nominal": nominal_ok,
            "by": {k: None if v is None else v[0] for k, v in best.items()}, "solves": solves,
            "seconds": time.perf_counter() - start, "certificates": certificates}


def dwell_row(design, settings: DwellSettings = DwellSettings(), progress=None,
              certified: tuple[float, float] = (0.0, 0.0), seeds=None, piece_tests=None, record=None) -> dict:
    """The row of one gain (module docstring): the loop ``modes = design.polytope(settings.gain_at)`` of
    the design (gain ``design.C``) with the dwell time, graphs, margins and budget of ``settings``.

    ``certified``: an interval ``[delta_min, delta_max]`` containing 0 already certified for
    arbitrary switching (e.g. by the quadratic test (16)); the pieces of each side start at its
    end (:func:`~repswitch.robustness.dwell.continuation.constant_interval`), recorded as ``certified_min``, ``certified_max``.
    ``seeds``: ``{"min": P, "max": P}`` (either may be missing or ``None``), a common quadratic
    Lyapunov matrix of both modes at that end, in the coordinates of ``modes``: the first
    frozen solve of the side starts from it (:meth:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest.seed`).

    The graphs of ``form`` (:func:`~repswitch.robustness.dwell.graphs.default_graphs`; ``"auto"``: Geromel-Colaneri, then
    the runs graph for small loops; ``"auto+cycles"``: then the cycle-boundary graph) are *phases*: each continues, with its own frozen
    certificates, from where the previous one stopped (the cheap graph covers the easy part,
    the rich one only the last stretch); ``phases_max``, ``phases_min`` record each phase's
    bound, solves and seconds.  ``settings.budget`` is shared by the phases of a side.  ``interior``: frozen
    solves the barrier method does not certify are solved again by interior point where small
    enough (:class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`).

    ``piece_tests``: ``{gain_at: test of (16)}`` on loops similar to ``modes`` for a constant
    ``delta`` (e.g. :func:`quadratic_tests`): a first phase (``"graph": "quadratic"``) extends
    each side by pieces of (16) (:func:`~repswitch.robustness.dwell.continuation.quadratic_pieces`, smallest half-width
    ``h_min``, within the side's ``budget``); the test of ``settings.gain_at`` (on ``modes`` itself) is
    tried first, and its outermost piece seeds the graph phase that follows.

    ``path``: a graph form (:data:`~repswitch.robustness.dwell.graphs.FORMS`); after the graph phases, a phase of
    :func:`~repswitch.robustness.dwell.continuation.path_interval` with that graph (constant ``delta`` only, module docstring)
    continues each side within what is left of its ``budget``.  It replaces the pieces of the same
    graph (``form="gc"``, ``path="gc"``: the pieces of (16), then the path), and starts from the
    last gc certificate, else from the outermost certificate of (16).

    ``record``: a callable told of the accepted certificates of (16) and of the path, one dict each
    (the row is the same with and without it; the pieces of the graph phases are not told, so with
    ``form == path`` these are all the certificates the row's bounds rest on,
    :func:`~repswitch.robustness.dwell.stored.search_certificates`):

    * ``{"kind": "quadratic", "side", "gain_at", "delta_min", "delta_max", "P"}``: the certificate of
      (16) on a side's interval from 0 (:func:`quadratic_sides`, from :func:`dwell_gain_row`);
    * ``{"kind": "piece", "side", "gain_at", "delta_min", "delta_max", "P"}``: each piece of (16),
      in order;
    * ``{"kind": "interval", "side", "graph", "delta_a", "P_a", "delta_b", "P_b"}``: each
      interpolation interval of the path, in order, with the node matrices (a list) of the frozen
      certificates of ``graph`` at its two ends.

    ``side`` is ``"min"`` or ``"max"``; every ``P`` is in the coordinates of its test (the
    Lyapunov-scaled loop of ``design.polytope(gain_at)``, ``gain_at = settings.gain_at`` for the path).
    """
    st = settings
    C, dwell, form, margin, tol, h_min, budget, interior, path = (
        design.C, design.N if st.dwell is None else st.dwell, st.form, st.margin, st.tol, st.h_min, st.budget,
        st.interior, st.path)
    own = st.gain_at
    start = time.perf_counter()
    modes = design.polytope(own)
    limits = search_limits(modes)
    row = {"C": C, "dwell": dwell, "spectral_min": limits[0], "spectral_max": limits[1],
           "case": "constant delta", "interior": bool(interior), "path": path}
    lo, hi = (float(v) for v in certified)
    if not (lo <= 0.0 <= hi):
        raise ValueError(f"certified must be an interval (delta_min, delta_max) containing 0, got {certified!r}")
    row["certified_min"], row["certified_max"] = lo, hi
    # the path of a graph supersedes that graph's pieces (at N = 125 its failing frozen solves, minutes
    # each, spent a side's budget before the path began)
    graphs = [g for g in FrozenDwellTest(modes, dwell, form=form, margin=margin).graphs if g.form != path]
    solves = 0
    for side, key in ((1.0, "max"), (-1.0, "min")):
        limit = abs(limits[1 if side > 0 else 0])
        covered = min(hi if side > 0 else -lo, limit)
        seed = (seeds or {}).get(key) if covered > 0.0 else None  # valid at the end of the certified part
        phases, frozen, t_side = [], 0.0, time.perf_counter()
        if piece_tests:
            tests = {k: piece_tests[k] for k in sorted(piece_tests, key=lambda k: k != own)}
            told = None if record is None else (
                lambda name, a, b, P, key=key: record({"kind": "piece", "side": key, "gain_at": name, "delta_min": a,
                                                       "delta_max": b, "P": P}))
            qp = quadratic_pieces(tests, side, covered, limit, h_min=h_min, budget=budget, progress=progress,
                                  record=told)
            if qp.pieces:
                covered = frozen = abs(qp.bound)
                seed = qp.seed[1] if qp.seed[0] == own else None
            solves += qp.solves
            phases.append({"graph": "quadratic", "bound": qp.bound, "solves": qp.solves, "pieces": len(qp.pieces),
                           "seconds": qp.seconds, "stop": qp.stop, "by": {k: qp.by.count(k) for k in tests}})
        tests = {}  # graph form -> the phase's test (its last certificates start the path phase)
        for graph in graphs:  # each phase continues from where the previous one stopped
            left = None if budget is None else budget - (time.perf_counter() - t_side)
            if left is not None and left <= 0:
                break
            if progress is not None:
                progress(f"C = {C:g}: certifying towards {side * limit:+.4f} with the {graph.form} graph")
            test = tests[graph.form] = FrozenDwellTest(modes, dwell, margin=margin, graphs=(graph,),
                                                       interior=interior)
            r = constant_interval(test, side, limit, h_min=h_min, budget=left, progress=progress, certified=covered,
                                  seed=None if seed is None else test.seed(seed))
            seed = None  # the next phase starts where this one stopped
            covered, frozen = max(covered, abs(r.bound)), max(frozen, abs(r.frozen_bound))
            solves += r.solves
            phases.append({"graph": graph.form, "bound": r.bound, "solves": r.solves, "pieces": len(r.pieces),
                           "seconds": r.seconds, "stop": r.stop})
        left = None if budget is None else budget - (time.perf_counter() - t_side)
        if path is not None and (left is None or left > 0) and covered < limit:
            if progress is not None:
                progress(f"C = {C:g}: interpolated {path} certificates towards {side * limit:+.4f}")
            test = tests.get(path) or FrozenDwellTest(modes, dwell, margin=margin,
                                                      graphs=default_graphs(dwell, modes.n, path))
            gc = tests["gc"].last.get("gc") if "gc" in tests and path != "gc" else None
            if gc is not None:
                first = gc_nodes(gc, test.graphs[0])  # a gc certificate is one of every graph
            else:  # the outermost certificate of (16), unless a graph phase used it
                first = None if seed is None else test.seed(seed)
            told = None if record is None else (
                lambda a, Pa, b, Pb, key=key: record({"kind": "interval", "side": key, "graph": path, "delta_a": a,
                                                      "P_a": Pa, "delta_b": b, "P_b": Pb}))
            r = path_interval(test, side, limit, covered, budget=left, progress=progress, seed=first, record=told)
            covered, frozen = max(covered, abs(r.bound)), max(frozen, abs(r.frozen_bound))
            solves += r.solves
            phases.append({"graph": path, "kind": "path", "bound": r.bound, "solves": r.solves,
                           "pieces": len(r.pieces), "segments": r.segments, "seconds": r.seconds, "stop": r.stop})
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
            reached = f"certified {side * covered:+.4f}" if covered > 0 else "nothing certified on this side"
            progress(f"C = {C:g}: {reached}, destabilising {row[f'unstable_{key}']} "
                     f"({row[f'falsification_{key}_seconds']:.1f} s)")
    row["solves"] = solves
    row["gap_max"] = None if row["unstable_max"] is None else row["unstable_max"] - row["delta_max"]
    row["gap_min"] = None if row["unstable_min"] is None else row["delta_min"] - row["unstable_min"]
    if st.time_varying:
        tv = TimeVaryingDwellTest(modes, dwell, margin=margin)
        res = search_interval(tv, "bisection", tol=tol, limits=limits, progress=progress)
        row["tv_delta_min"], row["tv_delta_max"] = res.delta_min, res.delta_max
        row["tv_solves"] = res.solves
    row["seconds"] = time.perf_counter() - start
    return row


def dwell_gain_row(design, settings: DwellSettings = DwellSettings(), progress=None, record=None) -> dict:
    """:func:`dwell_row` of the design's loop (``settings.dwell`` defaults to the design's ``N``: the default
    law), with ``certified_nominal`` (true only when a certificate re-checked by ``eigvalsh`` holds at
    ``delta = 0``: the quadratic sides' of (16), else a frozen dwell certificate); a loop unstable at ``delta = 0`` gets a row of zeros and the reason
    (``note``).  ``settings.start="quadratic"``: the pieces start at the bounds of :func:`quadratic_sides`
    (to ``tol``; ``quadratic`` in the row), each side's first frozen solve from its certificate of (16)
    where it is of the realisation ``settings.gain_at``; ``"pieces"`` (the default): the same, then
    pieces of (16) in both realisations (:mod:`repswitch.robustness.dwell.continuation`, the phase
    ``"quadratic"`` of each side, accepted at ``margin`` as the dwell pieces, where the quadratic
    sides use the map's margin of (16)) before the dwell pieces; ``"zero"``: at ``delta = 0``.

    Parameters
    ----------
    design : ControllerDesign
        The design of the row (its model, ``N``, ``Q`` and gain ``C``).
    settings : DwellSettings
        Dwell time, realisation, graphs, margins, budget and start of the row.
    progress : callable, optional
        Called with one line of text per step.
    record : callable, optional
        Told of the accepted certificates of (16) and of the path, the quadratic sides' included
        (:func:`dwell_row`).
    """
    st = settings
    dwell = design.N if st.dwell is None else st.dwell
    try:
        search_limits(design.polytope(st.gain_at))
    except ValueError as exc:  # nominal loop unstable
        return {"C": design.C, "dwell": dwell, "delta_min": 0.0, "delta_max": 0.0, "unstable_min": 0.0,
                "unstable_max": 0.0, "certified_nominal": False, "note": str(exc)}
    tests = quadratic_tests(design) if st.start != "zero" else None
    quadratic = (quadratic_sides(design, st.tol, progress=progress, tests=tests, record=record)
                 if tests is not None else None)
    certified, seeds = (0.0, 0.0), {}
    if quadratic is not None:
        certified = (quadratic["delta_min"], quadratic["delta_max"])
        certificates = quadratic.pop("certificates")  # matrices: seeds, not part of the row
        seeds = {k: v[1] for k, v in certificates.items() if v is not None and v[0] == st.gain_at}
    pieces = quadratic_tests(design, st.margin) if st.start == "pieces" else None  # at the row's margin
    row = dwell_row(design, replace(st, dwell=dwell), progress, certified, seeds, piece_tests=pieces, record=record)
    row["certified_nominal"] = _nominal_certified(design, st, dwell, quadratic)
    row["start"], row["quadratic"] = st.start, quadratic
    if quadratic is not None:
        row["seconds"] += quadratic["seconds"]
    return row


def _nominal_certified(design, settings: DwellSettings, dwell: int, quadratic) -> bool:
    """Whether a re-checked certificate holds at ``delta = 0``: the quadratic sides' of (16), else a frozen dwell
    certificate of the settings' graphs (:class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`)."""
    if quadratic is not None and quadratic["nominal"]:
        return True
    test = FrozenDwellTest(design.polytope(settings.gain_at), dwell, form=settings.form, margin=settings.margin)
    return bool(test(0.0).certified)


def dwell_map(design, gains, settings: DwellSettings = DwellSettings(), progress=None) -> list[dict]:
    """:func:`dwell_gain_row` of ``dataclasses.replace(design, C=C)`` for every gain ``C`` (``settings.dwell``
    defaults to the design's ``N``: the default law)."""
    gains = [float(C) for C in gains]
    if not gains:
        raise ValueError("gains must contain at least one gain")
    rows = []
    for C in gains:
        if progress is not None:
            progress(f"C = {C:g}:")
        row = dwell_gain_row(replace(design, C=C), settings, progress)
        rows.append(row)
        if progress is not None and row["certified_nominal"]:
            progress(f"C = {C:g}: certified [{row['delta_min']:+.4f}, {row['delta_max']:+.4f}], destabilising "
                     f"{row['unstable_min']} / {row['unstable_max']} ({row['seconds']:.1f} s)")
    return rows
