"""Stored dwell certificates of a constant rotation of the Jacobian estimate: searched once, re-checked live.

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
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.output import atomic_open, write_json
from ..io.traces import file_sha256
from ..robustness.certificate import MIN_MARGIN, recheck
from ..robustness.dwell.extended import GAIN, extended_margin
from ..robustness.dwell.graphs import FORMS, default_graphs
from ..robustness.dwell.lyapunov import DWELL_MARGIN, Powers, rounding_floor
from ..robustness.dwell.stored import design_record, load_matrices
from .dwell import DwellRotation
from .loop import law_modes, two_axis_loop
from .maps import frozen_witness
from .uncertainty import rotation

__all__ = ["WITNESS_TOL", "RotationCertificateCheck", "save_rotation_certificates", "load_rotation_certificates",
           "recheck_rotation_certificates"]

#: Largest ``| |lambda| - 1 |`` of the stored destabilising rotation's frozen eigenvalue, re-checked.
WITNESS_TOL = 1e-8


@dataclass
class RotationCertificateCheck:
    """Outcome of :func:`recheck_rotation_certificates`.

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
        The design they are of (:func:`~repswitch.robustness.dwell.stored.design_record`).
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
    record = design_record(design)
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
    npz, sidecar = base.with_suffix(".npz"), base.with_suffix(".json")
    with atomic_open(npz, "wb") as f:
        np.savez_compressed(f, **arrays)
    doc = {"description": (f"Dwell certificates (D1) of the two-axis loop at N = {record['N']}, C = {record['C']:g} "
                           "under the common switching law for the largest constant rotation s R(theta) of the "
                           "Jacobian estimate found, per realisation, beside the destabilising rotation and its "
                           f"frozen eigenvalue: the matrices in {npz.name}, re-checked by "
                           "repswitch.jacobian.stored.recheck_rotation_certificates"),
           "measured": measured, "regenerate": regenerate,
           "values": {"design": record, "law": "common", "rows": rows,
                      "matrices": {"file": npz.name, "sha256": file_sha256(npz), "arrays": sorted(arrays)}}}
    write_json(sidecar, doc)
    return npz, sidecar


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
        Its plant, ``N``, ``Q`` and ``C`` must be the stored ones.

    Raises
    ------
    ValueError
        ``design`` is not the stored design (naming what differs).
    """
    start = time.perf_counter()
    have, d = design_record(design), stored["design"]
    differ = [k for k in ("plant", "N", "Q", "C") if have[k] != d[k]]
    if differ:
        raise ValueError("design must be the one the certificates were stored for; it differs in "
                         + ", ".join(f"{k} ({have[k]!r}, stored {d[k]!r})" for k in differ))
    rows = [_recheck_row(design, r) for r in stored["rows"]]
    return RotationCertificateCheck(bool(rows) and all(r["ok"] for r in rows), rows, time.perf_counter() - start)
