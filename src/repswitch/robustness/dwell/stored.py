"""Stored dwell-time certificates of one row of :mod:`repswitch.robustness.maps.dwell`: searched, saved, re-checked.

A row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` (the switching law's signals, a
constant gain error ``delta``) is proved by a chain of certificates on each side of ``delta = 0``:

* the interval of the quadratic test (16) from 0 (one ``P``, :func:`~repswitch.robustness.maps.dwell.quadratic_sides`);
* the pieces of (16) beyond it, each interval with its own ``P``
  (:func:`~repswitch.robustness.dwell.continuation.quadratic_pieces`);
* the interpolation intervals of a path of frozen dwell certificates (D1)
  (:func:`~repswitch.robustness.dwell.path.path_interval`), each ``[delta_a, delta_b]`` proved from
  the node matrices at its two ends.

With the clock-dependent certificate of a time-varying ``delta`` (:class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest`)
they are what a search of many seconds produces and what :func:`recheck_certificates` verifies in
a few: :func:`search_certificates` runs the search and keeps every matrix the row's bounds rest
on, :func:`save_certificates` writes them as ``NAME.npz`` (the matrices) beside ``NAME.json``
(a measurement of :func:`~repswitch.io.traces.load_measurement`: the design, the settings, the
row, the intervals, the code version and the sha256 of the ``.npz``), :func:`load_certificates`
reads them back (read only).

The re-check trusts nothing stored but the matrices: the mode matrices are rebuilt from the design
(``loop_polytope(N, C, gain_at=...)`` and its Lyapunov scaling, :func:`~repswitch.robustness.certificate.prepared_modes`),
every condition is formed again from them and checked by ``eigvalsh``
(:func:`~repswitch.robustness.certificate.recheck`, above the rounding floor
:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`; a frozen margin within that floor
with the conditions formed in ``longdouble``, :func:`~repswitch.robustness.dwell.extended.extended_margin`),
each interpolation interval by :func:`~repswitch.robustness.dwell.path.cover_segment`, and the
intervals must join without a gap from 0 to the row's bounds.  A changed matrix entry or another
gain ``C`` fails the conditions; another period ``N`` (a loop of another order) is refused.
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

import numpy as np

from ..._validate import check_choice, check_finite, check_int
from ...io.traces import data_dir, load_measurement
from ...plants import GAIN_AT
from ..certificate import CERTIFIED, DEFAULT_MARGIN, MIN_MARGIN, NOT_CERTIFIED, prepared_modes, recheck
from ..conditions import vertex_conditions
from ..maps import dwell as dwell_map
from ..polytope import loop_polytope
from .extended import GAIN, extended_margin
from .lyapunov import DWELL_MARGIN, DwellResult, FrozenDwellTest, TimeVaryingDwellTest, default_graphs, rounding_floor
from .path import cover_segment

__all__ = ["SIDES", "SEGMENT_MIN", "StoredCertificates", "CertificateCheck", "search_certificates",
           "save_certificates", "load_certificates", "recheck_certificates"]

#: The two sides of a row, ``"min"`` (``delta < 0``) and ``"max"`` (``delta > 0``), and their signs.
SIDES = {"min": -1.0, "max": 1.0}
#: Smallest half-width of a segment of :func:`~repswitch.robustness.dwell.path.cover_segment` (that of
#: :func:`~repswitch.robustness.dwell.path.path_interval`'s search).
SEGMENT_MIN = 1e-6


@dataclass
class StoredCertificates:
    """The certificates of one dwell row and of one time-varying interval (module docstring).

    Attributes
    ----------
    design : dict
        ``N``, ``C``, ``dwell``, ``gain_at`` (the realisation of the dwell certificates),
        ``tv_gain_at`` (that of the time-varying one).
    settings : dict
        The search's ``form``, ``path``, ``h_min``, ``tol``, ``margin`` (the row's, of the dwell
        certificates and the pieces of (16)) and ``quadratic_margin`` (of the quadratic sides).
    row : dict
        The row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` (numbers only).
    quadratic : dict
        Per side (:data:`SIDES`) ``None`` or ``{"gain_at", "delta_min", "delta_max", "P"}``: the
        certificate of (16) on the side's interval from 0, ``P`` in the test's coordinates (the
        Lyapunov-scaled loop of ``gain_at``).
    pieces : dict
        Per side, a list of ``{"gain_at", "delta_min", "delta_max", "P"}``: the pieces of (16), in order.
    path : dict
        Per side ``None`` or ``{"graph", "deltas", "P"}``: the ends ``deltas`` (``k + 1`` values, in
        order from 0) of the ``k`` interpolation intervals and, per end, the node matrices of the
        frozen certificate, ``P`` of shape ``(k + 1, K, n, n)`` (test coordinates, ``gain_at``).
    time_varying : dict or None
        ``{"delta_min", "delta_max", "P"}``: the clock-dependent certificate, ``P`` of shape
        ``(dwell + 1, n, n)`` (test coordinates of ``tv_gain_at``).
    """

    design: dict
    settings: dict
    row: dict
    quadratic: dict
    pieces: dict
    path: dict
    time_varying: dict | None = None


@dataclass
class CertificateCheck:
    """Outcome of :func:`recheck_certificates`.

    Attributes
    ----------
    certified : bool
        Every stored certificate holds and each side's intervals join from 0 to the row's bound.
    delta_min, delta_max : float
        Each side's bound proved by the checked certificates (where the chain is first broken, or
        the row's bound).
    checks : list of dict
        One per certificate: ``side``, ``kind`` (``"quadratic"``, ``"piece"``, ``"frozen"``,
        ``"interval"``), ``delta_min``, ``delta_max``, ``margin`` (normalised, re-checked),
        ``floor`` (the margin it must reach), ``ok``, ``segments`` (intervals only), ``check``.
    time_varying : DwellResult or None
        The re-checked clock-dependent certificate (``checked_margin``, ``verdict``).
    seconds : float
    """

    certified: bool
    delta_min: float
    delta_max: float
    checks: list = field(default_factory=list, repr=False)
    time_varying: DwellResult | None = None
    seconds: float = 0.0

    def summary(self) -> dict:
        """Per side and kind: number of certificates, smallest margin, segments; and the verdicts."""
        out = {"certified": self.certified, "delta_min": self.delta_min, "delta_max": self.delta_max,
               "seconds": self.seconds}
        for side in SIDES:
            for kind in ("quadratic", "piece", "frozen", "interval"):
                rows = [c for c in self.checks if c["side"] == side and c["kind"] == kind]
                out[f"{kind}_{side}"] = {"count": len(rows), "ok": all(c["ok"] for c in rows),
                                         "smallest_margin": min((c["margin"] for c in rows), default=None),
                                         "segments": sum(c.get("segments", 0) for c in rows)}
        if self.time_varying is not None:
            out["time_varying"] = {"verdict": self.time_varying.verdict,
                                   "margin": self.time_varying.checked_margin}
        return out


class _Recorder:
    """The certified solves of one :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` call and what its
    phases returned: classes recording every certified test, wrappers recording each phase's result."""

    def __init__(self):
        self.frozen = []      # (test, delta, graph form, node matrices) of every certified frozen solve
        self.quadratic = []   # (test, lo, hi, P) of every certified test of (16)
        self.sides = None     # the result of quadratic_sides
        self.pieces = {}      # side -> (tests, QuadraticPieces, records during the call)
        self.paths = {}       # side -> (test, PathCover, records during the call)

    def frozen_class(self):
        recorder = self

        class RecordingFrozenDwellTest(FrozenDwellTest):
            def __call__(self, delta, *args, **kwargs):
                r = super().__call__(delta, *args, **kwargs)
                if r.certified and r.graph is not None:
                    recorder.frozen.append((self, float(delta), r.graph.form, [np.array(P) for P in r.P]))
                return r

        return RecordingFrozenDwellTest

    def multiplier_class(self, base):
        recorder = self

        class RecordingMultiplierTest(base):
            def __call__(self, delta_min, delta_max):
                r = super().__call__(delta_min, delta_max)
                if r.certified:
                    recorder.quadratic.append((self, float(r.interval[0]), float(r.interval[1]), np.array(r.P[0])))
                return r

        return RecordingMultiplierTest

    def wrap(self, function, kind):
        def recorded(*args, **kwargs):
            first = len(self.frozen if kind == "paths" else self.quadratic)
            out = function(*args, **kwargs)
            if kind == "sides":
                self.sides = (kwargs["tests"], out, self.quadratic[first:])
            else:
                key = "max" if args[1] > 0 else "min"
                records = (self.frozen if kind == "paths" else self.quadratic)[first:]
                getattr(self, kind)[key] = (args[0], out, records)
            return out

        return recorded


def _last(records, test, lo, hi):
    """The matrix of the last record of ``test`` on ``[lo, hi]``."""
    found = [P for t, a, b, P in records if t is test and a == lo and b == hi]
    if not found:
        raise RuntimeError(f"no certificate recorded on [{lo!r}, {hi!r}]")
    return found[-1]


def _frozen_last(records, test, delta, form):
    """The node matrices of the last frozen certificate of ``test`` at ``delta`` with the graph ``form``
    (the one the path interpolated from: a path never solves again at a ``delta`` it has passed)."""
    found = [P for t, d, g, P in records if t is test and d == delta and g == form]
    if not found:
        raise RuntimeError(f"no frozen certificate recorded at {delta!r}")
    return found[-1]


def search_certificates(N: int, C: float, dwell: int | None = None, gain_at: str = "input", form: str = "gc",
                        path: str = "gc", h_min: float = 0.002, tol: float = 0.001, margin: float = DWELL_MARGIN,
                        tv_interval=None, tv_gain_at: str = "output", progress=None) -> StoredCertificates:
    """Run :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` (``start="pieces"``) and keep its certificates.

    The row is the search's own (same calls, same numbers): for the duration of the call the names
    ``FrozenDwellTest``, ``MultiplierTest``, ``quadratic_sides``, ``quadratic_pieces`` and
    ``path_interval`` of :mod:`repswitch.robustness.maps.dwell` are subclasses and wrappers that
    record every certified solve and each phase's result (nothing else changes), from which the
    certificates the row's intervals rest on are kept.  ``form`` and ``path``: the same graph (the
    path replaces that graph's pieces, so each side is (16), its pieces, then the path).
    ``tv_interval``: also the clock-dependent certificate of
    :class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest` on it (loop of ``tv_gain_at``).
    Every certificate is re-checked (:func:`recheck_certificates`) before it is returned.

    Returns
    -------
    StoredCertificates
    """
    N = check_int(N, "N", minimum=1)
    dwell = N if dwell is None else check_int(dwell, "dwell", minimum=1)
    check_choice(gain_at, "gain_at", GAIN_AT)
    check_choice(tv_gain_at, "tv_gain_at", GAIN_AT)
    if path is None or form != path:
        raise ValueError(f"form and path must be the same graph form (the path replaces its pieces), got {form!r}, "
                         f"{path!r}")
    rec = _Recorder()
    with mock.patch.object(dwell_map, "FrozenDwellTest", rec.frozen_class()), \
            mock.patch.object(dwell_map, "MultiplierTest", rec.multiplier_class(dwell_map.MultiplierTest)), \
            mock.patch.object(dwell_map, "quadratic_sides", rec.wrap(dwell_map.quadratic_sides, "sides")), \
            mock.patch.object(dwell_map, "quadratic_pieces", rec.wrap(dwell_map.quadratic_pieces, "pieces")), \
            mock.patch.object(dwell_map, "path_interval", rec.wrap(dwell_map.path_interval, "paths")):
        row = dwell_map.dwell_gain_row(N, C, dwell, gain_at=gain_at, form=form, margin=margin, tol=tol, h_min=h_min,
                                       path=path, progress=progress)
    if not row.get("certified_nominal"):
        raise ValueError(f"the nominal loop at N = {N}, C = {C:g} is unstable: nothing to store")
    quadratic, pieces, chains = {}, {}, {}
    tests, sides, records = rec.sides
    for key in SIDES:
        g = sides["by"][key]
        lo, hi = (sides["delta_min"], 0.0) if key == "min" else (0.0, sides["delta_max"])
        quadratic[key] = None if g is None else {"gain_at": g, "delta_min": lo, "delta_max": hi,
                                                 "P": _last(records, tests[g], lo, hi)}
        pieces[key] = []
        if key in rec.pieces:
            tests_q, qp, records_q = rec.pieces[key]
            for (c, h), name in zip(qp.pieces, qp.by):
                a, b = next((a, b) for t, a, b, _ in records_q
                            if t is tests_q[name] and 0.5 * (a + b) == c and 0.5 * (b - a) == h)
                pieces[key].append({"gain_at": name, "delta_min": a, "delta_max": b,
                                    "P": _last(records_q, tests_q[name], a, b)})
        chains[key] = None
        if key in rec.paths and rec.paths[key][1].pieces:
            test, cover, records_f = rec.paths[key]
            ends = [cover.pieces[0][0]] + [b for _, b in cover.pieces]
            chains[key] = {"graph": path, "deltas": np.array(ends),
                           "P": np.array([_frozen_last(records_f, test, e, path) for e in ends])}
    tv = None
    if tv_interval is not None:
        lo, hi = (float(v) for v in tv_interval)
        r = TimeVaryingDwellTest(loop_polytope(N, C, gain_at=tv_gain_at), dwell)(lo, hi)
        if r.certified:
            tv = {"delta_min": lo, "delta_max": hi, "P": np.array(r.P)}
    stored = StoredCertificates(
        {"N": N, "C": float(C), "dwell": dwell, "gain_at": gain_at, "tv_gain_at": tv_gain_at},
        {"form": form, "path": path, "h_min": float(h_min), "tol": float(tol), "margin": float(margin),
         "quadratic_margin": DEFAULT_MARGIN}, row, quadratic, pieces, chains, tv)
    check = recheck_certificates(stored)
    if not check.certified:
        bad = next(c for c in check.checks if not c["ok"])
        raise RuntimeError(f"a recorded certificate does not re-check: {bad}")
    return stored


def _json_default(x):
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_certificates(stored: StoredCertificates, path, measured: dict, regenerate: str) -> tuple[Path, Path]:
    """Write ``PATH.npz`` (the matrices, compressed) and ``PATH.json`` (everything else, a measurement).

    ``measured``: how they were produced (commit, calls, machine); ``regenerate``: the command
    that produces them again.  Returns the two paths (the caller lists them in ``MANIFEST``).
    """
    base = Path(path)
    if base.suffix:
        raise ValueError(f"path must be a file name without suffix, got {str(base)!r}")
    arrays, meta = {}, {"quadratic": {}, "pieces": {}, "path": {}}
    for key in SIDES:
        q = stored.quadratic[key]
        meta["quadratic"][key] = None if q is None else {k: v for k, v in q.items() if k != "P"}
        if q is not None:
            arrays[f"quadratic_{key}"] = q["P"]
        meta["pieces"][key] = [{k: v for k, v in p.items() if k != "P"} for p in stored.pieces[key]]
        if stored.pieces[key]:
            arrays[f"pieces_{key}"] = np.array([p["P"] for p in stored.pieces[key]])
        c = stored.path[key]
        meta["path"][key] = None if c is None else {"graph": c["graph"], "deltas": [float(d) for d in c["deltas"]]}
        if c is not None:
            arrays[f"path_{key}"] = c["P"]
    tv = stored.time_varying
    meta["time_varying"] = None if tv is None else {"delta_min": tv["delta_min"], "delta_max": tv["delta_max"]}
    if tv is not None:
        arrays["time_varying"] = tv["P"]
    npz, sidecar = base.with_suffix(".npz"), base.with_suffix(".json")
    np.savez_compressed(npz, **arrays)
    doc = {"description": (f"Dwell-time certificates of the row of repswitch.robustness.maps.dwell.dwell_gain_row at "
                           f"N = {stored.design['N']}, C = {stored.design['C']:g} (the switching law's signals, a "
                           "constant gain error) and the clock-dependent certificate of a time-varying delta: the "
                           f"matrices in {npz.name}, re-checked by repswitch.robustness.dwell.stored."
                           "recheck_certificates"),
           "measured": measured, "regenerate": regenerate,
           "values": {"design": stored.design, "settings": stored.settings, "row": stored.row, **meta,
                      "matrices": {"file": npz.name, "sha256": _sha256(npz), "arrays": sorted(arrays)}}}
    sidecar.write_text(json.dumps(doc, indent=1, default=_json_default) + "\n", encoding="utf-8")
    return npz, sidecar


def load_certificates(name: str, directory=None) -> StoredCertificates:
    """The certificates ``NAME.json`` + ``NAME.npz`` of ``directory`` (default: the data folder), read only.

    The sidecar is a measurement (:func:`~repswitch.io.traces.load_measurement`, checked against the
    ``MANIFEST``); the ``.npz`` must have the sha256 the sidecar gives.

    Raises
    ------
    ValueError
        A missing file, a sha256 that differs, a missing array.
    """
    doc = load_measurement(name, directory)
    v = doc["values"]
    npz = (data_dir() if directory is None else Path(directory)) / v["matrices"]["file"]
    if not npz.is_file():
        raise ValueError(f"certificate matrices not found: {npz}")
    actual = _sha256(npz)
    if actual != v["matrices"]["sha256"]:
        raise ValueError(f"{npz}: sha256 {actual} differs from the one of {name}.json, {v['matrices']['sha256']} "
                         "(modified or corrupted; regenerate it)")
    with np.load(npz, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    missing = [k for k in v["matrices"]["arrays"] if k not in arrays]
    if missing:
        raise ValueError(f"{npz}: missing array(s) {missing}")
    quadratic, pieces, path = {}, {}, {}
    for key in SIDES:
        q = v["quadratic"][key]
        quadratic[key] = None if q is None else {**q, "P": arrays[f"quadratic_{key}"]}
        pieces[key] = [{**p, "P": P} for p, P in zip(v["pieces"][key], arrays.get(f"pieces_{key}", []))]
        c = v["path"][key]
        path[key] = None if c is None else {"graph": c["graph"], "deltas": np.array(c["deltas"]),
                                            "P": arrays[f"path_{key}"]}
    tv = v["time_varying"]
    tv = None if tv is None else {**tv, "P": arrays["time_varying"]}
    return StoredCertificates(v["design"], v["settings"], v["row"], quadratic, pieces, path, tv)


def _quadratic_check(loops, side, kind, g, lo, hi, P, margin):
    conds = vertex_conditions(loops[g], "quadratic", lo, hi)
    m = recheck([P], conds)
    floor = max(margin, MIN_MARGIN, rounding_floor([P], conds))
    return {"side": side, "kind": kind, "gain_at": g, "delta_min": lo, "delta_max": hi, "margin": m,
            "floor": floor, "ok": m >= floor, "check": "eigvalsh, four vertex LMIs of (16)"}


def _frozen_check(test, graph, side, delta, Ps):
    mats = test.modes.at(delta)
    conds = test.conditions(delta, graph)
    m, check = recheck(Ps, conds), "eigvalsh"
    floor = max(test.margin, MIN_MARGIN, rounding_floor(Ps, conds))
    if -floor < m < floor and GAIN > 1.0:
        m, low = extended_margin(Ps, mats, graph.edges)
        floor, check = max(test.margin, MIN_MARGIN, low), "eigvalsh, conditions formed in longdouble"
    return {"side": side, "kind": "frozen", "delta_min": delta, "delta_max": delta, "margin": float(m),
            "floor": float(floor), "ok": bool(m >= floor), "check": f"{check}, {graph.form} graph (D1)"}


def recheck_certificates(stored: StoredCertificates, N: int | None = None, C: float | None = None) -> CertificateCheck:
    """Verify every stored certificate on the design ``N``, ``C`` (default: the stored design's).

    The conditions are rebuilt from the mode matrices of ``loop_polytope(N, C, gain_at=...)``
    (module docstring); each side's bound is where its chain of checked intervals from 0 ends,
    ``certified`` only if both reach the stored row's bounds and the time-varying certificate
    (if any) holds.

    Raises
    ------
    ValueError
        ``N`` not a positive integer, ``C`` not finite, or a loop whose order is not that of the
        stored matrices.

    Returns
    -------
    CertificateCheck
    """
    start = time.perf_counter()
    d, s = stored.design, stored.settings
    N = d["N"] if N is None else check_int(N, "N", minimum=1)
    C = d["C"] if C is None else check_finite(C, "C")
    dwell = d["dwell"]
    loops = {g: prepared_modes(loop_polytope(N, C, gain_at=g), True)[0] for g in GAIN_AT}
    order = next(np.shape(c["P"])[-1] for c in [*stored.quadratic.values(), *stored.path.values()] if c is not None)
    if loops[d["gain_at"]].n != order:
        raise ValueError(f"N = {N}: the loop has order {loops[d['gain_at']].n}, the stored certificates are of order "
                         f"{order} (stored for N = {d['N']})")
    checks, bounds = [], {}
    for key, side in SIDES.items():
        reached, broken = 0.0, False

        def extend(lo, hi, ok):
            """Join ``[lo, hi]`` to the checked chain ``[0, reached]`` of this side (no gap, nothing refused before)."""
            nonlocal reached, broken
            near, far = sorted((side * lo, side * hi))
            if broken or not ok or near > reached:
                broken = True
            else:
                reached = max(reached, far)

        q = stored.quadratic[key]
        if q is not None:
            c = _quadratic_check(loops, key, "quadratic", q["gain_at"], q["delta_min"], q["delta_max"], q["P"],
                                 s["quadratic_margin"])
            checks.append(c)
            extend(q["delta_min"], q["delta_max"], c["ok"])
        for p in stored.pieces[key]:
            c = _quadratic_check(loops, key, "piece", p["gain_at"], p["delta_min"], p["delta_max"], p["P"],
                                 s["margin"])
            checks.append(c)
            extend(p["delta_min"], p["delta_max"], c["ok"])
        chain = stored.path[key]
        if chain is not None:
            test = FrozenDwellTest(loop_polytope(N, C, gain_at=d["gain_at"]), dwell, margin=s["margin"],
                                   graphs=default_graphs(dwell, loops[d["gain_at"]].n, chain["graph"]))
            graph = test.graphs[-1]
            deltas, Ps = [float(x) for x in chain["deltas"]], chain["P"]
            frozen = [_frozen_check(test, graph, key, dl, list(P)) for dl, P in zip(deltas, Ps)]
            checks += frozen
            for k in range(len(deltas) - 1):
                a, b = deltas[k], deltas[k + 1]
                ok, segments, worst = (False, 0, -np.inf)
                if frozen[k]["ok"] and frozen[k + 1]["ok"]:
                    ok, segments, worst = cover_segment(test.modes, graph.edges, list(Ps[k]), list(Ps[k + 1]), a, b,
                                                        test.margin, SEGMENT_MIN)
                checks.append({"side": key, "kind": "interval", "delta_min": min(a, b), "delta_max": max(a, b),
                               "margin": float(worst), "floor": max(test.margin, MIN_MARGIN), "ok": bool(ok),
                               "segments": segments, "check": "cover_segment, interpolated frozen certificates"})
                extend(min(a, b), max(a, b), ok)
        bounds[key] = side * reached
    tv = None
    if stored.time_varying is not None:
        t = stored.time_varying
        test = TimeVaryingDwellTest(loop_polytope(N, C, gain_at=d["tv_gain_at"]), dwell, margin=s["margin"])
        Ps = list(t["P"])
        conds = test.conditions(t["delta_min"], t["delta_max"]) if len(Ps) == test.graph.K else []
        m = recheck(Ps, conds) if conds else -np.inf
        floor = max(test.margin, MIN_MARGIN, rounding_floor(Ps, conds)) if conds else np.inf
        tv = DwellResult(CERTIFIED if m >= floor else NOT_CERTIFIED, test.margin, None, m, test.solver + "/stored",
                         "stored", Ps, 0.0, (t["delta_min"], t["delta_max"]),
                         f"stored clock-dependent certificate re-checked by eigvalsh: margin {m:.3g}, "
                         f"floor {floor:.2g}",
                         signed_margin=m, graph=test.graph)
    row = stored.row
    certified = (bounds["min"] <= row["delta_min"] and bounds["max"] >= row["delta_max"]
                 and (tv is None or tv.certified))
    return CertificateCheck(bool(certified), bounds["min"], bounds["max"], checks, tv, time.perf_counter() - start)
