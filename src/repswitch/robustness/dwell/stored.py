"""Stored dwell-time certificates of one row of :mod:`repswitch.robustness.maps.dwell`: searched, saved, re-checked.

A row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` (the switching law's signals, a
constant gain error ``delta``) is proved by a chain of certificates on each side of ``delta = 0``:

* the interval of the quadratic test (16) from 0 (one ``P``, :func:`~repswitch.robustness.maps.dwell.quadratic_sides`);
* the pieces of (16) beyond it, each interval with its own ``P``
  (:func:`~repswitch.robustness.dwell.continuation.quadratic_pieces`);
* the interpolation intervals of a path of frozen dwell certificates (D1)
  (:func:`~repswitch.robustness.dwell.continuation.path_interval`), each ``[delta_a, delta_b]`` proved from
  the node matrices at its two ends.

With the clock-dependent certificate of a time-varying ``delta`` (:class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest`)
they are what a search of many seconds produces and what :func:`recheck_certificates` verifies in
a few: :func:`search_certificates` runs the search and keeps every matrix the row's bounds rest
on, :func:`save_certificates` writes them as ``NAME.npz`` (the matrices) beside ``NAME.json``
(a measurement of :func:`~repswitch.io.traces.load_measurement`: the design, the settings, the
row, the intervals, the code version and the sha256 of the ``.npz``), :func:`load_certificates`
reads them back (read only).

The re-check trusts nothing stored but the matrices: the mode matrices are rebuilt from the design
(``design.polytope(gain_at)`` and its Lyapunov scaling, :func:`~repswitch.robustness.certificate.prepared_modes`),
every condition is formed again from them and checked by ``eigvalsh``
(:func:`~repswitch.robustness.certificate.recheck`, above the rounding floor
:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`; a frozen margin within that floor
with the conditions formed in ``longdouble``, :func:`~repswitch.robustness.dwell.extended.extended_margin`),
each interpolation interval by :func:`~repswitch.robustness.dwell.path.cover_segment`, and the
intervals must join without a gap from 0 to the row's bounds.  A changed matrix entry fails the
conditions; a design other than the stored one (plant, ``N``, ``Q`` or ``C``, :func:`design_record`)
is refused.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..._validate import check_choice
from ...design import ControllerDesign
from ...io.paths import data_dir
from ...io.output import atomic_open, write_json
from ...io.traces import file_sha256, load_measurement
from ...plants import GAIN_AT
from ..certificate import CERTIFIED, DEFAULT_MARGIN, MIN_MARGIN, NOT_CERTIFIED, prepared_modes, recheck
from ..conditions import vertex_conditions
from ..maps.dwell import DwellSettings, dwell_gain_row
from .extended import GAIN, extended_margin
from .graphs import default_graphs
from .lyapunov import DwellResult, FrozenDwellTest, TimeVaryingDwellTest, rounding_floor
from .path import cover_segment

__all__ = ["SIDES", "SEGMENT_MIN", "StoredCertificates", "CertificateCheck", "design_record", "search_certificates",
           "save_certificates", "save_matrices", "load_matrices", "load_certificates", "recheck_certificates"]

#: The two sides of a row, ``"min"`` (``delta < 0``) and ``"max"`` (``delta > 0``), and their signs.
SIDES = {"min": -1.0, "max": 1.0}
#: Smallest half-width of a segment of :func:`~repswitch.robustness.dwell.path.cover_segment` (that of
#: :func:`~repswitch.robustness.dwell.continuation.path_interval`'s search).
SEGMENT_MIN = 1e-6


@dataclass
class StoredCertificates:
    """The certificates of one dwell row and of one time-varying interval (module docstring).

    Attributes
    ----------
    design : dict
        The design of :func:`design_record`: ``plant`` (``b``, ``a``, ``d``, ``Ts``, ``gain``), ``N``,
        ``Q`` (taps), ``C``.
    settings : dict
        The fields of the row's :class:`~repswitch.robustness.maps.dwell.DwellSettings` (``dwell``
        resolved; ``gain_at`` the realisation of the dwell certificates, ``margin`` that of the
        dwell certificates and the pieces of (16)), ``quadratic_margin`` (of the quadratic sides)
        and ``tv_gain_at`` (the realisation of the time-varying certificate).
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
    """The certificates one :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` call is told of
    (its ``record`` hook), per kind and side, in order."""

    def __init__(self):
        self.quadratic = {}                          # side -> {"gain_at", "delta_min", "delta_max", "P"}
        self.pieces = {key: [] for key in SIDES}     # side -> pieces of (16), in order
        self.intervals = {key: [] for key in SIDES}  # side -> interpolation intervals of the path, in order

    def __call__(self, event: dict):
        kind, key = event["kind"], event["side"]
        if kind == "quadratic":
            self.quadratic[key] = {k: event[k] for k in ("gain_at", "delta_min", "delta_max")}
            self.quadratic[key]["P"] = np.array(event["P"])
        elif kind == "piece":
            self.pieces[key].append({k: event[k] for k in ("gain_at", "delta_min", "delta_max")}
                                    | {"P": np.array(event["P"])})
        else:
            self.intervals[key].append(event)

    def path(self, key: str, graph: str):
        """The side's chain ``{"graph", "deltas", "P"}`` (``None`` without an interval)."""
        steps = self.intervals[key]
        if not steps:
            return None
        ends = [steps[0]["delta_a"]] + [e["delta_b"] for e in steps]
        nodes = [steps[0]["P_a"]] + [e["P_b"] for e in steps]
        return {"graph": graph, "deltas": np.array(ends), "P": np.array([[np.array(P) for P in Ps] for Ps in nodes])}


def design_record(design) -> dict:
    """What the stored certificates are of: the design's plant (``b``, ``a``, ``d``, ``Ts``, ``gain``),
    ``N``, the taps of ``Q`` and the gain ``C`` (a float), as JSON values.

    Raises
    ------
    ValueError
        ``design`` is not a :class:`~repswitch.design.ControllerDesign` with a real gain ``C``.
    """
    if not isinstance(design, ControllerDesign):
        raise ValueError(f"design must be a ControllerDesign, got {type(design).__name__}")
    if not isinstance(design.C, float):
        raise ValueError(f"C must be a real gain to store its certificates, got {type(design.C).__name__}")
    m = design.model
    return {"plant": {"b": [float(v) for v in m.b], "a": [float(v) for v in m.a], "d": int(m.d), "Ts": float(m.Ts),
                      "gain": float(m.gain)},
            "N": int(design.N), "Q": [float(v) for v in design.q.taps], "C": float(design.C)}


def search_certificates(design, settings: DwellSettings, tv_interval=None, tv_gain_at: str = "output",
                        progress=None) -> StoredCertificates:
    """Run :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` and keep the certificates of its row.

    The row is the search's own: the certificates are those its ``record`` hook is told of (the
    quadratic sides, the pieces of (16), the frozen certificates at the ends of the path's
    interpolation intervals).  ``settings.form`` and ``settings.path`` must be the same graph (the
    path replaces that graph's pieces, so each side is (16), its pieces, then the path: nothing is
    certified by a certificate that is not kept).  ``tv_interval``: also the clock-dependent
    certificate of :class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest` on it (loop
    of ``tv_gain_at``).  Every certificate is re-checked (:func:`recheck_certificates`) before it
    is returned.

    Parameters
    ----------
    design : ControllerDesign
        The design of the row (a real gain ``C``, :func:`design_record`).
    settings : DwellSettings
        The row's settings (:class:`~repswitch.robustness.maps.dwell.DwellSettings`).
    tv_interval : (float, float), optional
    tv_gain_at : {"input", "output"}
    progress : callable, optional
        Called with one line of text per step.

    Returns
    -------
    StoredCertificates
    """
    record = design_record(design)
    if not isinstance(settings, DwellSettings):
        raise ValueError(f"settings must be a DwellSettings, got {type(settings).__name__}")
    check_choice(tv_gain_at, "tv_gain_at", GAIN_AT)
    if settings.path is None or settings.form != settings.path:
        raise ValueError(f"form and path must be the same graph form (the path replaces its pieces), got "
                         f"{settings.form!r}, {settings.path!r}")
    settings = replace(settings, dwell=design.N if settings.dwell is None else settings.dwell)
    rec = _Recorder()
    row = dwell_gain_row(design, settings, progress, record=rec)
    if not row.get("certified_nominal"):
        raise ValueError(f"the nominal loop at N = {design.N}, C = {design.C:g} is unstable: nothing to store")
    quadratic = {key: rec.quadratic.get(key) for key in SIDES}
    chains = {key: rec.path(key, settings.path) for key in SIDES}
    tv = None
    if tv_interval is not None:
        lo, hi = (float(v) for v in tv_interval)
        r = TimeVaryingDwellTest(design.polytope(tv_gain_at), settings.dwell)(lo, hi)
        if r.certified:
            tv = {"delta_min": lo, "delta_max": hi, "P": np.array(r.P)}
    stored = StoredCertificates(record, {**asdict(settings), "quadratic_margin": DEFAULT_MARGIN,
                                         "tv_gain_at": tv_gain_at},
                                row, quadratic, rec.pieces, chains, tv)
    check = recheck_certificates(stored, design)
    if not check.certified:
        bad = next(c for c in check.checks if not c["ok"])
        raise RuntimeError(f"a recorded certificate does not re-check: {bad}")
    return stored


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
    doc = {"description": (f"Dwell-time certificates of the row of repswitch.robustness.maps.dwell.dwell_gain_row at "
                           f"N = {stored.design['N']}, C = {stored.design['C']:g} (the switching law's signals, a "
                           "constant gain error) and the clock-dependent certificate of a time-varying delta: the "
                           f"matrices in {base.with_suffix('.npz').name}, re-checked by repswitch.robustness.dwell.stored."
                           "recheck_certificates"),
           "measured": measured, "regenerate": regenerate,
           "values": {"design": stored.design, "settings": stored.settings, "row": stored.row, **meta}}
    return save_matrices(base, arrays, doc)


def save_matrices(base: Path, arrays: dict, doc: dict) -> tuple[Path, Path]:
    """Write ``arrays`` as ``BASE.npz`` (compressed, no pickles) and the measurement ``doc`` as its sidecar
    ``BASE.json``, with ``doc["values"]["matrices"]`` the ``.npz``'s file name, sha256 and array names:
    what :func:`load_matrices` reads back.  Both written atomically; returns their paths."""
    npz, sidecar = base.with_suffix(".npz"), base.with_suffix(".json")
    with atomic_open(npz, "wb") as f:
        np.savez_compressed(f, **arrays)
    doc["values"]["matrices"] = {"file": npz.name, "sha256": file_sha256(npz), "arrays": sorted(arrays)}
    write_json(sidecar, doc)
    return npz, sidecar


def load_matrices(name: str, directory=None) -> tuple[dict, dict]:
    """``(values, arrays)`` of stored certificates: the sidecar ``NAME.json`` of ``directory`` (default:
    the data folder; a measurement, :func:`~repswitch.io.traces.load_measurement`, checked against the
    ``MANIFEST``) and the arrays of the ``.npz`` it names, which must have the sha256 it gives and hold
    every array it lists.

    Raises
    ------
    ValueError
        A missing file, a sha256 that differs, a missing array.
    """
    v = load_measurement(name, directory)["values"]
    npz = (data_dir() if directory is None else Path(directory)) / v["matrices"]["file"]
    if not npz.is_file():
        raise ValueError(f"certificate matrices not found: {npz}")
    actual = file_sha256(npz)
    if actual != v["matrices"]["sha256"]:
        raise ValueError(f"{npz}: sha256 {actual} differs from the one of {name}.json, {v['matrices']['sha256']} "
                         "(modified or corrupted; regenerate it)")
    with np.load(npz, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    missing = [k for k in v["matrices"]["arrays"] if k not in arrays]
    if missing:
        raise ValueError(f"{npz}: missing array(s) {missing}")
    return v, arrays


def load_certificates(name: str, directory=None) -> StoredCertificates:
    """The certificates ``NAME.json`` + ``NAME.npz`` of ``directory`` (default: the data folder), read only.

    The sidecar is a measurement (:func:`~repswitch.io.traces.load_measurement`, checked against the
    ``MANIFEST``); the ``.npz`` must have the sha256 the sidecar gives.

    Raises
    ------
    ValueError
        A missing file, a sha256 that differs, a missing array.
    """
    v, arrays = load_matrices(name, directory)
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


def recheck_certificates(stored: StoredCertificates, design) -> CertificateCheck:
    """Verify every stored certificate on ``design``, the design they were stored for.

    The conditions are rebuilt from the mode matrices of ``design.polytope(gain_at)`` (module
    docstring); each side's bound is where its chain of checked intervals from 0 ends,
    ``certified`` only if both reach the stored row's bounds and the time-varying certificate
    (if any) holds.

    Parameters
    ----------
    stored : StoredCertificates
    design : ControllerDesign
        Its plant, ``N``, ``Q`` and ``C`` must be the stored ones (:func:`design_record`).

    Raises
    ------
    ValueError
        ``design`` is not the stored design (naming what differs).

    Returns
    -------
    CertificateCheck
    """
    start = time.perf_counter()
    d, s = stored.design, stored.settings
    have = design_record(design)
    differ = [k for k in ("plant", "N", "Q", "C") if have[k] != d[k]]
    if differ:
        raise ValueError("design must be the one the certificates were stored for; it differs in "
                         + ", ".join(f"{k} ({have[k]!r}, stored {d[k]!r})" for k in differ))
    dwell, gain_at = s["dwell"], s["gain_at"]
    loops = {g: prepared_modes(design.polytope(g), True)[0] for g in GAIN_AT}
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
            test = FrozenDwellTest(design.polytope(gain_at), dwell, margin=s["margin"],
                                   graphs=default_graphs(dwell, loops[gain_at].n, chain["graph"]))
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
        test = TimeVaryingDwellTest(design.polytope(s["tv_gain_at"]), dwell, margin=s["margin"])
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
