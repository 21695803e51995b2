"""Stored certificates of rotations of the Jacobian estimate: searched once, re-checked live.

Two kinds: the dwell certificates of a constant rotation (below), and the quadratic certificates
(16) of the rotation map's rows (:func:`save_rotation_map`, after the dwell ones).

:func:`~repswitch.jacobian.dwell.dwell_rotation` bisects, per realisation, the largest constant
``M = s R(theta)`` certified under the common law's dwell times (conditions (D1), a graph of
:mod:`repswitch.robustness.dwell.graphs`), a search of a minute at ``N = 15``.
:func:`save_rotation_certificates` writes what it found as ``NAME.npz`` (per realisation the node
matrices ``P_k`` and the scaling ``S`` of the coordinates ``z = S x`` they are in) beside
``NAME.json`` (a measurement of :func:`~repswitch.io.traces.load_measurement`: the design, per
realisation ``theta``, ``s``, the graph, the destabilising rotation and its frozen eigenvalue, the
code version and the sha256 of the ``.npz``); :func:`load_rotation_certificates` reads them back.

:func:`recheck_rotation_certificates` trusts nothing stored but the matrices and the angles: the
two-axis mode matrices at ``s R(theta)`` are built anew by interconnection
(:func:`~repswitch.jacobian.loop.two_axis_loop`), carried into the stored coordinates
(``S A S^-1``, a congruence of every condition), the graph's words formed again and every
condition checked by ``eigvalsh`` (:func:`~repswitch.robustness.certificate.recheck`) above the
rounding floor (:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`; a margin within it
with the conditions formed in ``longdouble``,
:func:`~repswitch.robustness.dwell.extended.extended_margin`); the destabilising rotation is
re-checked by the eigenvalues of the two-axis matrix built anew there (:func:`~repswitch.jacobian.maps.frozen_witness`:
modulus 1).  A design other than the stored one is refused.

:func:`save_rotation_map` stores the rows of a certified rotation map
(:func:`~repswitch.jacobian.maps.rotation_map`, common law, one design): ``NAME.json`` (a
measurement; the rows, their settings, the design, the sha256 of the ``.npz`` and of every
array) and ``NAME.npz`` with, per row, the certificate of its set ``{R(theta) : |theta| <=
theta_max_deg}`` found again by the multiplier test of :mod:`~repswitch.jacobian.kyp` and
re-checked: the upper triangle of the axis block ``P_1`` of ``x' (I_2 ⊗ P_1) x``, in the loop's own
coordinates (``n (n + 1) / 2`` numbers of the SISO loop's ``n`` states, a quarter of the two-axis
matrix).  :func:`recheck_rotation_map` trusts only those matrices and angles: the polygon's
vertices and the two-axis mode matrices at them are built anew
(:func:`~repswitch.jacobian.certificate.loop_recheck`, in the coordinates of the design's own
Lyapunov scaling, a congruence), and the destabilising rotation's eigenvalue is recomputed
(:func:`~repswitch.jacobian.maps.frozen_witness`).
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..robustness.certificate import MIN_MARGIN, recheck
from ..robustness.dwell.extended import GAIN, extended_margin
from ..robustness.dwell.graphs import FORMS, default_graphs
from ..robustness.dwell.lyapunov import DWELL_MARGIN, Powers, rounding_floor
from ..robustness.dwell.stored import certificate_design, check_certificate_design, load_matrices, save_matrices
from .certificate import JacobianQuadraticTest, loop_recheck
from .dwell import DwellRotation
from .loop import law_modes, two_axis_loop
from .maps import frozen_witness
from .uncertainty import RotationScaleSet, rotation

__all__ = ["WITNESS_TOL", "RotationCertificateCheck", "save_rotation_certificates", "load_rotation_certificates",
           "recheck_rotation_certificates", "save_rotation_map", "load_rotation_map", "recheck_rotation_map"]

#: Largest ``| |lambda| - 1 |`` of the stored destabilising rotation's frozen eigenvalue, re-checked.
WITNESS_TOL = 1e-8


@dataclass
class RotationCertificateCheck:
    """Outcome of :func:`recheck_rotation_certificates` (and of :func:`recheck_rotation_map`, whose rows
    also have ``C``).

    Attributes
    ----------
    certified : bool
        Every stored certificate holds above its floor and every destabilising eigenvalue has modulus 1
        (within :data:`WITNESS_TOL`).
    rows : list of dict
        Per realisation: ``gain_at``, ``theta_deg``, ``theta_unstable_deg``, ``margin`` (normalised,
        re-checked), ``floor``, ``check``, ``modulus`` (of the frozen eigenvalue at
        ``theta_unstable``), ``ok``.
    seconds : float
    """

    certified: bool
    rows: list = field(default_factory=list)
    seconds: float = 0.0


def save_rotation_certificates(searches, design, path, measured: dict, regenerate: str) -> tuple[Path, Path]:
    """Write ``PATH.npz`` (the matrices) and ``PATH.json`` (everything else, a measurement).

    Parameters
    ----------
    searches : sequence of DwellRotation
        One per realisation (:func:`~repswitch.jacobian.dwell.dwell_rotation`), each with a certificate.
    design : ControllerDesign
        The design they are of (:func:`~repswitch.robustness.dwell.stored.certificate_design`).
    path : str or Path
        File name without suffix.
    measured, regenerate
        How they were produced (commit, calls, machine) and the command that produces them again.

    Returns
    -------
    (Path, Path)
        The two files (the caller lists them in ``MANIFEST``).
    """
    base = Path(path)
    if base.suffix:
        raise ValueError(f"path must be a file name without suffix, got {str(base)!r}")
    record = certificate_design(design)
    arrays, rows = {}, []
    for search in searches:
        if not isinstance(search, DwellRotation) or search.certificate is None or not search.certificate.certified:
            raise ValueError("searches must be DwellRotation results with a certified rotation")
        cert, g = search.certificate, search.gain_at
        arrays[f"P_{g}"] = np.array(cert.result.P)
        arrays[f"S_{g}"] = np.array(cert.scaling)
        rows.append({"gain_at": g, "theta": search.theta, "theta_deg": float(np.degrees(search.theta)), "s": search.s,
                     "dwell": cert.dwell, "graph": cert.result.graph.form, "margin": cert.result.margin,
                     "rechecked_margin": cert.rechecked_margin, "theta_unstable": search.theta_unstable,
                     "theta_unstable_deg": float(np.degrees(search.theta_unstable)),
                     "unstable": frozen_witness(design, search.theta_unstable, search.s, "common", g),
                     "tests": len(search.history)})
    doc = {"description": (f"Dwell certificates (D1) of the two-axis loop at N = {record['N']}, C = {record['C']:g} "
                           "under the common switching law for the largest constant rotation s R(theta) of the "
                           "Jacobian estimate found, per realisation, beside the destabilising rotation and its "
                           f"frozen eigenvalue: the matrices in {base.with_suffix('.npz').name}, re-checked by "
                           "repswitch.jacobian.stored.recheck_rotation_certificates"),
           "measured": measured, "regenerate": regenerate,
           "values": {"design": record, "law": "common", "rows": rows}}
    return save_matrices(base, arrays, doc)


def load_rotation_certificates(name: str, directory=None) -> dict:
    """The certificates ``NAME.json`` + ``NAME.npz`` of ``directory`` (default: the data folder), read only.

    Returns the sidecar's ``values`` with each row's ``P`` and ``S`` added.

    Raises
    ------
    ValueError
        A missing file, a sha256 that differs from the sidecar's (or the ``MANIFEST``'s), a missing array.
    """
    v, arrays = load_matrices(name, directory)
    rows = [{**r, "P": arrays[f"P_{r['gain_at']}"], "S": arrays[f"S_{r['gain_at']}"]} for r in v["rows"]]
    return {**v, "rows": rows}


def _recheck_row(design, row) -> dict:
    """One realisation's certificate and destabilising eigenvalue, on matrices built anew."""
    g, S = row["gain_at"], np.asarray(row["S"], dtype=float)
    if row["graph"] not in FORMS:
        raise ValueError(f"graph must be one of {FORMS}, got {row['graph']!r}")
    if row["dwell"] != design.N:
        raise ValueError(f"dwell {row['dwell']} is not the law's N = {design.N}")
    M = rotation(row["theta"], row["s"])
    Sinv = np.linalg.inv(S)
    mats = [S @ np.asarray(two_axis_loop(design, M, m, g).A) @ Sinv for m in law_modes("common")]
    graph = default_graphs(row["dwell"], mats[0].shape[0], row["graph"])[-1]
    Ps = [np.asarray(P, dtype=float) for P in row["P"]]
    pw = Powers(mats)
    conds = [(e.source, pw.word(e.runs), e.target) for e in graph.edges] if len(Ps) == graph.K else []
    margin, check = (recheck(Ps, conds), "eigvalsh") if conds else (-np.inf, "wrong number of node matrices")
    required = max(row.get("margin", DWELL_MARGIN), MIN_MARGIN)
    floor = max(required, rounding_floor(Ps, conds)) if conds else np.inf
    if conds and -floor < margin < floor and GAIN > 1.0:
        margin, low = extended_margin(Ps, mats, graph.edges)
        floor, check = max(required, low), "eigvalsh, conditions formed in longdouble"
    modulus = frozen_witness(design, row["theta_unstable"], row["s"], "common", g)["modulus"]
    ok = bool(margin >= floor and abs(modulus - 1.0) <= WITNESS_TOL and row["theta"] < row["theta_unstable"])
    return {"gain_at": g, "theta_deg": float(np.degrees(row["theta"])),
            "theta_unstable_deg": float(np.degrees(row["theta_unstable"])), "margin": float(margin),
            "floor": float(floor), "check": f"{check}, {graph.form} graph (D1)", "modulus": modulus, "ok": ok}


def recheck_rotation_certificates(stored: dict, design) -> RotationCertificateCheck:
    """Verify every stored certificate on ``design``, the design it was stored for (module docstring).

    Parameters
    ----------
    stored : dict
        :func:`load_rotation_certificates`'s.
    design : ControllerDesign
        Its plant, ``N``, ``Q``, ``C`` and law's ``gate`` must be the stored ones
        (:func:`~repswitch.robustness.dwell.stored.check_certificate_design`).

    Raises
    ------
    ValueError
        ``design`` is not the stored design (naming what differs).
    """
    start = time.perf_counter()
    check_certificate_design(design, stored["design"])
    rows = [_recheck_row(design, r) for r in stored["rows"]]
    return RotationCertificateCheck(bool(rows) and all(r["ok"] for r in rows), rows, time.perf_counter() - start)


def _array_name(gain_at: str, C: float) -> str:
    return f"P_{gain_at}_C{C:g}"


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def save_rotation_map(out: dict, design, path, measured: dict, regenerate: dict) -> tuple[Path, Path]:
    """Write the certified rows of a rotation map as ``PATH.npz`` (matrices) and ``PATH.json`` (module docstring).

    Parameters
    ----------
    out : dict
        The output of ``repswitch lmi-map --jacobian rotation`` (``N``, ``law``, ``polygon_tol``,
        ``margin``, ``backend``, ``gains``: the rows per realisation), common law, multiplier test.
    design : ControllerDesign
        The map's design (row ``C``: ``dataclasses.replace(design, C=C)``), of ``out``'s ``N``.
    path : str or Path
        File name without suffix.
    measured, regenerate : dict
        How the map was produced and the commands that produce it again.

    Raises
    ------
    ValueError
        Another law, test or ``N``; a row whose set the multiplier test does not certify again.
    """
    base = Path(path)
    if base.suffix:
        raise ValueError(f"path must be a file name without suffix, got {str(base)!r}")
    record = certificate_design(design)
    if (out.get("law") != "common" or out.get("backend") != "multiplier" or out.get("N") != record["N"]
            or out.get("scales") != [1.0]):
        raise ValueError(f"out must be a certified rotation map of the common law by the multiplier test at N = "
                         f"{record['N']}, scales [1.0], got law {out.get('law')!r}, test {out.get('backend')!r}, "
                         f"N {out.get('N')!r}, scales {out.get('scales')!r}")
    arrays, rows = {}, {}
    for g, grow in out["gains"].items():
        rows[g] = []
        for row in grow:
            row = {k: v for k, v in row.items() if k != "seconds"}
            if row["theta_max_deg"]:
                d = replace(design, C=float(row["C"]))
                test = JacobianQuadraticTest(d, "common", g, out["polygon_tol"], out["margin"], "multiplier")
                cert = test(RotationScaleSet(np.radians(row["theta_max_deg"])))
                if not cert.certified:
                    raise ValueError(f"C = {row['C']:g}, {g}: the set |theta| <= {row['theta_max_deg']:.6g} deg is not "
                                     f"certified again ({cert.verdict})")
                n = cert.P.shape[0] // 2
                tri = cert.P[:n, :n][np.triu_indices(n)]
                name = _array_name(g, float(row["C"]))
                arrays[name] = tri
                row["stored"] = {"array": name, "sha256": _digest(tri), "rechecked_margin": cert.rechecked_margin,
                                 "vertices": cert.vertices}
            rows[g].append(row)
    doc = {"description": (f"The two-axis rotation map at N = {record['N']} with certificates "
                           "(repswitch.jacobian.maps, lmi-map --jacobian rotation): per gain and realisation "
                           "(M = R(theta) at the plant input, at its output), common switching law, s = 1, the "
                           "largest theta_max certified by the quadratic test (16) over the polygon of the arc "
                           "|theta| <= theta_max (the multiplier test of the complex-gain channel, "
                           "repswitch.jacobian.kyp; every certificate re-checked on the two-axis matrices built "
                           "anew) beside the destabilising constant rotation and its frozen eigenvalue; the "
                           f"certificates in {base.with_suffix('.npz').name}, re-checked by "
                           "repswitch.jacobian.stored.recheck_rotation_map"),
           "measured": measured, "regenerate": regenerate,
           "units": {"theta_max_deg": "deg", "theta_unstable_deg": "deg", "s": "1 (scale of M)", "seconds": "s"},
           "values": {"design": record, "N": record["N"], "law": "common", "test": "multiplier",
                      "polygon_tol": out["polygon_tol"], "tol_deg": out["tol_deg"], "margin": out["margin"],
                      "gain_at": out["gain_at"], "scales": out["scales"], "rows": rows, "seconds": out["seconds"]}}
    return save_matrices(base, arrays, doc)


def load_rotation_map(name: str, directory=None) -> dict:
    """The stored map ``NAME.json`` + ``NAME.npz`` of ``directory`` (default: the data folder), read only.

    Returns the sidecar's ``values``; each certified row's ``stored`` gets ``P``, the symmetric axis
    block rebuilt from its triangle.

    Raises
    ------
    ValueError
        A missing file, a sha256 of the ``.npz`` or of an array that differs from the sidecar's (or
        the ``MANIFEST``'s), a missing array.
    """
    v, arrays = load_matrices(name, directory)
    rows = {}
    for g, grow in v["rows"].items():
        rows[g] = []
        for row in grow:
            if row.get("stored"):
                st = row["stored"]
                tri = arrays[st["array"]]
                if _digest(tri) != st["sha256"]:
                    raise ValueError(f"{name}.npz: array {st['array']} has sha256 {_digest(tri)}, the sidecar gives "
                                     f"{st['sha256']} (modified or corrupted; regenerate it)")
                n = int(round((np.sqrt(8 * tri.size + 1) - 1) / 2))
                P = np.zeros((n, n))
                P[np.triu_indices(n)] = tri
                row = {**row, "stored": {**st, "P": P + np.triu(P, 1).T}}
            rows[g].append(row)
    return {**v, "rows": rows}


def recheck_rotation_map(stored: dict, design, gains=None) -> RotationCertificateCheck:
    """Verify the stored certificates of the rows of ``gains`` (default: all) on ``design``, the map's design.

    Per row: the margin of ``I_2 ⊗ P_1`` (:func:`~repswitch.jacobian.certificate.loop_recheck`) at
    every vertex of the stored set's polygon and both common modes, the two-axis matrices built
    anew, against the stored ``margin``; the modulus of the frozen eigenvalue at
    ``theta_unstable_deg`` (1 within :data:`WITNESS_TOL`) and ``theta_max_deg < theta_unstable_deg``.

    Parameters
    ----------
    stored : dict
        :func:`load_rotation_map`'s.
    design : ControllerDesign
        The map's design (its plant, ``N``, ``Q`` and law's ``gate`` the stored ones; ``C`` per row).
    gains : sequence of float, optional

    Returns
    -------
    RotationCertificateCheck
        ``rows``: per row ``C``, ``gain_at``, ``theta_deg``, ``theta_unstable_deg``, ``margin``
        (re-checked), ``floor`` (the stored margin), ``check``, ``modulus``, ``ok``.

    Raises
    ------
    ValueError
        ``design`` is not the map's (naming what differs); a gain the map has no certified row of.
    """
    start = time.perf_counter()
    check_certificate_design(design, stored["design"], ("plant", "N", "Q", "gate"), "the map was stored for")
    rows = [r for rs in stored["rows"].values() for r in rs if r.get("stored")]
    if gains is not None:
        wanted = {float(C) for C in gains}
        missing = sorted(wanted - {float(r["C"]) for r in rows})
        if missing:
            raise ValueError(f"gains {missing} have no stored certified row (stored: "
                             f"{sorted({float(r['C']) for r in rows})})")
        rows = [r for r in rows if float(r["C"]) in wanted]
    out = []
    for r in rows:
        dC, g = replace(design, C=float(r["C"])), r["gain_at"]
        P1 = np.asarray(r["stored"]["P"], dtype=float)
        S1 = dC.polytope(g).lyapunov_scaled()[1]          # the design's own scaling: a congruence
        Sinv = np.linalg.inv(S1)
        S, P = np.kron(np.eye(2), S1), np.kron(np.eye(2), Sinv.T @ P1 @ Sinv)
        theta = np.radians(r["theta_max_deg"])
        vertices = RotationScaleSet(theta).vertices(stored["polygon_tol"])
        margin = loop_recheck(dC, vertices, "common", g, P, S)
        modulus = frozen_witness(dC, np.radians(r["theta_unstable_deg"]), 1.0, "common", g)["modulus"]
        ok = bool(margin >= stored["margin"] and abs(modulus - 1.0) <= WITNESS_TOL
                  and r["theta_max_deg"] < r["theta_unstable_deg"])
        out.append({"C": float(r["C"]), "gain_at": g, "theta_deg": float(r["theta_max_deg"]),
                    "theta_unstable_deg": float(r["theta_unstable_deg"]), "margin": float(margin),
                    "floor": float(stored["margin"]),
                    "check": f"eigvalsh, (16) at {len(vertices)} vertices x 2 modes", "modulus": modulus, "ok": ok})
    return RotationCertificateCheck(bool(out) and all(r["ok"] for r in out), out, time.perf_counter() - start)
