"""Stored dwell-time certificates of one row of :mod:`repswitch.robustness.maps.dwell`: searched, saved, re-checked.

A row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` (the switching law's signals, a
constant gain error ``delta``) is proved by a chain of certificates on each side of ``delta = 0``:

* the interval of the quadratic test (16) from 0 (one ``P``, :func:`~repswitch.robustness.maps.dwell.quadratic_sides`);
* the pieces of (16) beyond it, each interval with its own ``P``
  (:func:`~repswitch.robustness.dwell.continuation.quadratic_pieces`);
* the interpolation intervals of a path of frozen dwell certificates (D1)
  (:func:`~repswitch.robustness.dwell.continuation.path_interval`), each ``[delta_a, delta_b]`` proved from
  the node matrices at its two ends.

With the clock-dependent certificate of a time-varying ``delta``
(:class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest`), and optionally the bounds
of *arbitrary* switching at the same design (the switched Lyapunov function on the interval of
its linear search, the first destabilising switching sequences of
:func:`~repswitch.robustness.bounds.falsify.falsification_interval`), they are what a search of
many seconds produces and what :func:`recheck_certificates` verifies in a few:
:func:`search_certificates` runs the search and keeps every matrix the row's bounds rest on,
:func:`save_certificates` writes them as ``NAME.npz`` (the matrices) beside ``NAME.json``
(a measurement of :func:`~repswitch.io.traces.load_measurement`: the design, the settings, the
row, the intervals, the code version and the sha256 of the ``.npz``), :func:`load_certificates`
reads them back (read only).

The re-check trusts nothing stored but the matrices: the mode matrices are rebuilt from the design
(``design.polytope(gain_at)`` and its Lyapunov scaling, :func:`~repswitch.robustness.certificate.prepared_modes`),
every condition is formed again from them and checked by ``eigvalsh``
(:func:`~repswitch.robustness.certificate.recheck`, above the rounding floor
:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`; a frozen margin within that floor
with the conditions formed in ``longdouble``, :func:`~repswitch.robustness.dwell.extended.extended_margin`),
each interpolation interval by :func:`~repswitch.robustness.dwell.path.cover_segment`, each
destabilising signal of the row and sequence of arbitrary switching by the spectral radius of its
product, and the intervals must join without a gap from 0 to the row's bounds.  A changed matrix entry fails the
conditions; a design other than the stored one (plant, ``N``, ``Q``, ``C`` or the law's ``gate``,
:func:`certificate_design`) is refused.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..._validate import check_choice
from ...closedloop import spectral_radius
from ...design import ControllerDesign
from ...io.paths import data_dir
from ...io.output import atomic_open, write_json
from ...io.traces import file_sha256, load_measurement
from ...plants import GAIN_AT
from ..certificate import CERTIFIED, DEFAULT_MARGIN, MIN_MARGIN, NOT_CERTIFIED, prepared_modes, recheck
from ..bounds.falsify import Destabiliser, falsification_interval
from ..conditions import vertex_conditions
from ..maps.dwell import DwellSettings, dwell_gain_row
from ..maps.region import search_limits
from ..maps.search import search_interval
from .extended import GAIN, extended_margin
from .graphs import default_graphs
from .lyapunov import DwellResult, FrozenDwellTest, TimeVaryingDwellTest, rounding_floor
from .path import cover_segment

__all__ = ["SIDES", "SEGMENT_MIN", "SWITCHED_KEYS", "FALSIFY_KEYS", "StoredCertificates", "CertificateCheck",
           "certificate_design", "check_certificate_design", "search_certificates", "save_certificates",
           "save_matrices", "load_matrices", "load_certificates", "recheck_certificates", "stored_switched",
           "stored_destabilising"]

#: The two sides of a row, ``"min"`` (``delta < 0``) and ``"max"`` (``delta > 0``), and their signs.
SIDES = {"min": -1.0, "max": 1.0}
#: Smallest half-width of a segment of :func:`~repswitch.robustness.dwell.path.cover_segment` (that of
#: :func:`~repswitch.robustness.dwell.continuation.path_interval`'s search).
SEGMENT_MIN = 1e-6
#: The settings of the stored switched Lyapunov function (``switched`` of :func:`search_certificates`).
SWITCHED_KEYS = ("gain_at", "step", "margin")
#: The settings of the stored destabilising sequences (``falsify`` of :func:`search_certificates`).
FALSIFY_KEYS = ("gain_at", "step", "reach", "max_length", "max_dwell")


@dataclass
class StoredCertificates:
    """The certificates of one dwell row and of one time-varying interval (module docstring).

    Attributes
    ----------
    design : dict
        The design of :func:`certificate_design`: ``plant`` (``b``, ``a``, ``d``, ``Ts``, ``gain``), ``N``,
        ``Q`` (taps), ``C`` and ``gate`` (absent: ``"action"``).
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
    switched : dict or None
        ``{"gain_at", "step", "margin", "delta_min", "delta_max", "P"}``: the switched Lyapunov
        function of arbitrary switching (Daafouz et al., Theorem 2; the clock-dependent test with a
        dwell of one sample: nodes ``P_open``, ``P_closed``, ``P`` of shape ``(2, n, n)``) on the
        interval found by the linear search from 0 in steps of ``step``
        (:func:`~repswitch.robustness.maps.search.search_interval`).
    destabilising : dict or None
        ``{"gain_at", "step", "reach", "max_length", "max_dwell", "min", "max"}``: the settings of
        :func:`~repswitch.robustness.bounds.falsify.falsification_interval` and, per side, ``None``
        or the first destabilising sequence found, ``{"delta", "growth", "sequence"}``.
    """

    design: dict
    settings: dict
    row: dict
    quadratic: dict
    pieces: dict
    path: dict
    time_varying: dict | None = None
    switched: dict | None = None
    destabilising: dict | None = None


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
    switched : DwellResult or None
        The re-checked switched Lyapunov function of arbitrary switching.
    signals : dict
        Per side, the spectral radius of the product of the row's destabilising signal of the law
        (``unstable_SIDE_signal``: a frozen mode, or the cycle ``A_2^b A_1^a`` with ``a >= 1`` open
        and ``b >= dwell`` closed samples), computed again from the mode matrices at its ``delta``;
        ``-inf`` for a signal the law cannot produce, ``None`` where the row has none.
    destabilising : dict
        Per side of a stored sequence, its :class:`~repswitch.robustness.bounds.falsify.Destabiliser`
        with the growth ``rho(product)^(1/L)`` computed again from the mode matrices (``None``
        where none was stored).
    seconds : float
    """

    certified: bool
    delta_min: float
    delta_max: float
    checks: list = field(default_factory=list, repr=False)
    time_varying: DwellResult | None = None
    switched: DwellResult | None = None
    signals: dict = field(default_factory=dict)
    destabilising: dict = field(default_factory=dict)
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
        for name in ("time_varying", "switched"):
            r = getattr(self, name)
            if r is not None:
                out[name] = {"verdict": r.verdict, "margin": r.checked_margin}
        for key, rho in self.signals.items():
            out[f"signal_{key}"] = rho
        for key, w in self.destabilising.items():
            out[f"destabilising_{key}"] = None if w is None else {"delta": w.delta, "growth": w.growth}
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


def certificate_design(design) -> dict:
    """What stored certificates are of: the design's plant (``b``, ``a``, ``d``, ``Ts``, ``gain``),
    ``N``, the taps of ``Q``, the gain ``C`` (a float) and its law's ``gate`` (what the closed switch
    acts on, which changes the loop), as JSON values.  Not the design file's record
    (:func:`repswitch.io.designfile.design_record`): only what the loop is built from.

    Parameters
    ----------
    design : ControllerDesign

    Returns
    -------
    dict
        ``plant``, ``N``, ``Q``, ``C``, ``gate``.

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
            "N": int(design.N), "Q": [float(v) for v in design.q.taps], "C": float(design.C),
            "gate": design.law.gate}


def check_certificate_design(design, record: dict, keys=("plant", "N", "Q", "C", "gate"),
                             what: str = "the certificates were stored for") -> None:
    """Refuse ``design`` unless its :func:`certificate_design` is ``record`` in ``keys``.

    Parameters
    ----------
    design : ControllerDesign
    record : dict
        A stored :func:`certificate_design`; one without ``gate`` is of the paper's loop (``"action"``).
    keys : sequence of str
        The keys compared (a map over gains leaves out ``C``).
    what : str
        What was stored for the design, for the message.

    Raises
    ------
    ValueError
        Naming each key that differs, with both values.
    """
    have, stored = certificate_design(design), dict({"gate": "action"}, **record)
    differ = [k for k in keys if have[k] != stored[k]]
    if differ:
        raise ValueError(f"design must be the one {what}; it differs in "
                         + ", ".join(f"{k} ({have[k]!r}, stored {stored[k]!r})" for k in differ))


def search_certificates(design, settings: DwellSettings, tv_interval=None, tv_gain_at: str = "output",
                        switched: dict | None = None, falsify: dict | None = None, progress=None) -> StoredCertificates:
    """Run :func:`~repswitch.robustness.maps.dwell.dwell_gain_row` and keep the certificates of its row.

    The row is the search's own: the certificates are those its ``record`` hook is told of (the
    quadratic sides, the pieces of (16), the frozen certificates at the ends of the path's
    interpolation intervals).  ``settings.form`` and ``settings.path`` must be the same graph (the
    path replaces that graph's pieces, so each side is (16), its pieces, then the path: nothing is
    certified by a certificate that is not kept).  ``tv_interval``: also the clock-dependent
    certificate of :class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest` on it (loop
    of ``tv_gain_at``).  ``switched``: also the switched Lyapunov function of arbitrary switching
    (:class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest` with a dwell of one sample)
    on the interval of its linear search, and ``falsify``: the first destabilising sequences of
    arbitrary switching (:func:`~repswitch.robustness.bounds.falsify.falsification_interval`), both
    on the loop of their ``gain_at``.  Every certificate is re-checked
    (:func:`recheck_certificates`) before it is returned.

    Parameters
    ----------
    design : ControllerDesign
        The design of the row (a real gain ``C``, :func:`certificate_design`).
    settings : DwellSettings
        The row's settings (:class:`~repswitch.robustness.maps.dwell.DwellSettings`).
    tv_interval : (float, float), optional
    tv_gain_at : {"input", "output"}
    switched : dict, optional
        The keys :data:`SWITCHED_KEYS`: ``gain_at``, the linear search's ``step`` and the LMI ``margin``.
    falsify : dict, optional
        The keys :data:`FALSIFY_KEYS`: ``gain_at`` and the arguments ``step``, ``reach``,
        ``max_length``, ``max_dwell`` of ``falsification_interval``.
    progress : callable, optional
        Called with one line of text per step.

    Returns
    -------
    StoredCertificates
    """
    record = certificate_design(design)
    if not isinstance(settings, DwellSettings):
        raise ValueError(f"settings must be a DwellSettings, got {type(settings).__name__}")
    check_choice(tv_gain_at, "tv_gain_at", GAIN_AT)
    if settings.path is None or settings.form != settings.path:
        raise ValueError(f"form and path must be the same graph form (the path replaces its pieces), got "
                         f"{settings.form!r}, {settings.path!r}")
    sw = None if switched is None else _settings(switched, SWITCHED_KEYS, "switched")
    unstable = None if falsify is None else _settings(falsify, FALSIFY_KEYS, "falsify")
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
    if sw is not None:
        test = TimeVaryingDwellTest(design.polytope(sw["gain_at"]), 1, margin=float(sw["margin"]))
        found = search_interval(test, "linear", step=float(sw["step"]), limits=search_limits(test.modes))
        r = test(found.delta_min, found.delta_max)
        if found.certified_nominal and r.certified:
            sw.update(delta_min=found.delta_min, delta_max=found.delta_max, P=np.array(r.P))
        else:
            sw = None
    if unstable is not None:
        found = falsification_interval(design.polytope(unstable["gain_at"]), step=float(unstable["step"]),
                                       reach=float(unstable["reach"]), max_length=int(unstable["max_length"]),
                                       max_dwell=int(unstable["max_dwell"]))
        for key, w in zip(SIDES, found):
            unstable[key] = None if w is None else {"delta": float(w.delta), "growth": float(w.growth),
                                                    "sequence": [int(m) for m in w.sequence]}
    stored = StoredCertificates(record, {**asdict(settings), "quadratic_margin": DEFAULT_MARGIN,
                                         "tv_gain_at": tv_gain_at},
                                row, quadratic, rec.pieces, chains, tv, sw, unstable)
    check = recheck_certificates(stored, design)
    if not check.certified:
        bad = next(c for c in check.checks if not c["ok"])
        raise RuntimeError(f"a recorded certificate does not re-check: {bad}")
    return stored


def _settings(given: dict, keys: tuple, name: str) -> dict:
    """``given`` as a new dict, with exactly the keys ``keys`` and a ``gain_at`` of
    :data:`~repswitch.plants.GAIN_AT`."""
    if not isinstance(given, dict) or set(given) != set(keys):
        raise ValueError(f"{name} must be a dict with the keys {list(keys)}, got {given!r}")
    check_choice(given["gain_at"], f"{name}['gain_at']", GAIN_AT)
    return dict(given)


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
    sw = stored.switched
    meta["switched"] = None if sw is None else {k: v for k, v in sw.items() if k != "P"}
    if sw is not None:
        arrays["switched"] = sw["P"]
    meta["destabilising"] = stored.destabilising
    doc = {"description": (f"Dwell-time certificates of the row of repswitch.robustness.maps.dwell.dwell_gain_row at "
                           f"N = {stored.design['N']}, C = {stored.design['C']:g} (the switching law's signals, a "
                           "constant gain error), the clock-dependent certificate of a time-varying delta and the "
                           f"bounds of arbitrary switching: the matrices in {base.with_suffix('.npz').name}, "
                           "re-checked by repswitch.robustness.dwell.stored.recheck_certificates"),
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
    sw = v.get("switched")
    sw = None if sw is None else {**sw, "P": arrays["switched"]}
    return StoredCertificates(v["design"], v["settings"], v["row"], quadratic, pieces, path, tv, sw,
                              v.get("destabilising"))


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
    ``certified`` only if both reach the stored row's bounds, the time-varying certificate and the
    switched Lyapunov function (if any) hold and every stored destabilising sequence grows.

    Parameters
    ----------
    stored : StoredCertificates
    design : ControllerDesign
        Its plant, ``N``, ``Q``, ``C`` and law's ``gate`` must be the stored ones
        (:func:`check_certificate_design`).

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
    check_certificate_design(design, d)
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
    t, sw = stored.time_varying, stored.switched
    tv = None if t is None else _clock_check(design.polytope(s["tv_gain_at"]), dwell, s["margin"], t)
    sw = None if sw is None else _clock_check(design.polytope(sw["gain_at"]), 1, float(sw["margin"]), sw)
    unstable = {} if stored.destabilising is None else _destabilising_check(design, stored.destabilising)
    row = stored.row
    signals = {key: _signal_radius(design.polytope(gain_at), dwell, row.get(f"unstable_{key}_signal"))
               for key in SIDES}
    certified = (bounds["min"] <= row["delta_min"] and bounds["max"] >= row["delta_max"]
                 and (tv is None or tv.certified) and (sw is None or sw.certified)
                 and all(rho is None or rho > 1.0 for rho in signals.values())
                 and all(w is None or w.destabilising for w in unstable.values()))
    return CertificateCheck(bool(certified), bounds["min"], bounds["max"], checks, tv, sw, signals, unstable,
                            time.perf_counter() - start)


def _signal_radius(modes, dwell: int, w: dict | None) -> float | None:
    """Spectral radius of the product of the law's destabilising signal ``w`` (``kind``, ``open``,
    ``closed``, ``delta`` of a row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row`) from
    ``modes`` at its ``delta``: a frozen mode (``closed`` true: the closed one), or the cycle
    ``A_2^closed A_1^open``, which the law can produce only with ``open >= 1`` and ``closed >= dwell``
    (``-inf`` otherwise); ``None`` for no signal."""
    if w is None:
        return None
    A1, A2 = modes.at(w["delta"])
    if w["kind"] == "frozen mode":
        return spectral_radius(A2 if w["closed"] else A1)
    if not (w["open"] >= 1 and w["closed"] >= dwell):
        return -np.inf
    return spectral_radius(np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"]))


def _clock_check(modes, dwell: int, margin: float, stored: dict) -> DwellResult:
    """The stored clock-dependent certificate ``stored`` (``delta_min``, ``delta_max``, ``P``) of
    :class:`~repswitch.robustness.dwell.lyapunov.TimeVaryingDwellTest` with ``dwell`` on ``modes``,
    its conditions formed again and checked by ``eigvalsh`` above the rounding floor."""
    test = TimeVaryingDwellTest(modes, dwell, margin=margin)
    Ps = list(stored["P"])
    conds = test.conditions(stored["delta_min"], stored["delta_max"]) if len(Ps) == test.graph.K else []
    m = recheck(Ps, conds) if conds else -np.inf
    floor = max(test.margin, MIN_MARGIN, rounding_floor(Ps, conds)) if conds else np.inf
    return DwellResult(CERTIFIED if m >= floor else NOT_CERTIFIED, test.margin, None, m, test.solver + "/stored",
                       "stored", Ps, 0.0, (stored["delta_min"], stored["delta_max"]),
                       f"stored clock-dependent certificate (dwell {dwell}) re-checked by eigvalsh: margin {m:.3g}, "
                       f"floor {floor:.2g}", signed_margin=m, graph=test.graph)


def _destabilising_check(design, stored: dict) -> dict:
    """Per side, the stored destabilising sequence as a :class:`~repswitch.robustness.bounds.falsify.Destabiliser`
    whose growth ``rho(A_{s_L} ... A_{s_1})^(1/L)`` is computed again from the mode matrices of
    ``design.polytope(gain_at)`` at its ``delta`` (``None`` where none was stored); a ``delta`` off
    the grid ``k step`` of the search, or a mode index out of range, gets growth ``-inf``."""
    modes = design.polytope(stored["gain_at"])
    step, out = float(stored["step"]), {}
    for key in SIDES:
        w = stored.get(key)
        if w is None:
            out[key] = None
            continue
        delta, sequence = float(w["delta"]), tuple(int(m) for m in w["sequence"])
        growth = -np.inf
        k = round(delta / step)
        if sequence and abs(delta - k * step) <= 1e-12 and all(0 <= m < modes.n_modes for m in sequence):
            A, M = modes.at(delta), np.eye(modes.n)
            for m in sequence:
                M = A[m] @ M
            growth = spectral_radius(M) ** (1.0 / len(sequence))
        out[key] = Destabiliser(delta, growth, sequence)
    return out


def stored_switched(stored: StoredCertificates, check: CertificateCheck, settings: dict) -> dict | None:
    """The interval of the stored switched Lyapunov function, ``{"delta_min", "delta_max"}``, if it was
    searched with ``settings`` (the keys :data:`SWITCHED_KEYS`) and ``check`` (the
    :func:`recheck_certificates` of ``stored``) certifies it; ``None`` otherwise (search it)."""
    sw = stored.switched
    if sw is None or check.switched is None or not check.switched.certified:
        return None
    if {k: sw[k] for k in SWITCHED_KEYS} != _settings(settings, SWITCHED_KEYS, "settings"):
        return None
    return {"delta_min": float(sw["delta_min"]), "delta_max": float(sw["delta_max"])}


def stored_destabilising(stored: StoredCertificates, check: CertificateCheck, settings: dict) -> tuple | None:
    """The stored first destabilising sequences of arbitrary switching, ``(lower, upper)`` as
    re-checked by ``check`` (each a :class:`~repswitch.robustness.bounds.falsify.Destabiliser` or
    ``None``, as :func:`~repswitch.robustness.bounds.falsify.falsification_interval` returns), if
    they were searched with ``settings`` (the keys :data:`FALSIFY_KEYS`) and each grows; ``None``
    otherwise (search them)."""
    d = stored.destabilising
    if d is None or {k: d[k] for k in FALSIFY_KEYS} != _settings(settings, FALSIFY_KEYS, "settings"):
        return None
    found = tuple(check.destabilising.get(key) for key in SIDES)
    if any(w is not None and not w.destabilising for w in found):
        return None
    return found
