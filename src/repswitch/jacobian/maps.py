"""Per feedback gain: the certified rotation of the Jacobian estimate beside the destabilising one, both realisations.

The two-axis counterpart of the Fig. 8 map (:mod:`repswitch.robustness.maps`): for every gain
``C`` the design ``dataclasses.replace(design, C=C)`` on both axes, the plant ``M P̂`` with
``M = s R(theta)`` (:mod:`~repswitch.jacobian.uncertainty`) and a switching law of
:data:`~repswitch.jacobian.loop.LAWS`; one row per gain and realisation (``gain_at``):

* ``theta_max_deg`` — the largest ``theta_max`` whose set ``{R(theta) : |theta| <= theta_max}``
  (``s = 1``) is certified by the quadratic test (16) over its polygon
  (:func:`~repswitch.jacobian.certificate.certified_rotation`, to ``tol_deg``): the loop is stable
  for any rotation varying in time within it and any switching of the law's modes; every
  certificate re-checked on mode matrices built anew
  (:func:`~repswitch.jacobian.certificate.loop_recheck`), its margin in ``rechecked_margin``;
* ``theta_unstable_deg`` — the smallest constant rotation at which a mode the law can hold for
  ever has an eigenvalue on the unit circle
  (:func:`~repswitch.jacobian.certificate.frozen_rotation_bound`), backed by that eigenvalue
  (``unstable``: the mode, the eigenvalue and its modulus, of the two-axis matrix built anew by
  :func:`~repswitch.jacobian.loop.two_axis_loop`): no certificate of the law's switching reaches it;
* ``theta_dwell_deg`` — with :attr:`RotationMapSettings.dwell` (common law, ``hold="period"``): the
  largest *constant* rotation found with a dwell certificate (D1) of the law's signals
  (:func:`~repswitch.jacobian.dwell.dwell_rotation`, the gc graph; ``dwell_certificate``: its
  re-checked margin), which a constant Jacobian error is; ``None`` otherwise;
* ``region`` — per scale ``s`` of the grid :attr:`RotationMapSettings.scales`, the same pair at
  that scale: the certified region of the ``(theta, s)`` plane is, on each grid scale, the arc
  ``|theta| <= theta_max(s)`` (every ``M = s R(theta(t))`` of that scale with a rotation varying
  in time within it is certified); between the grid's scales nothing is claimed.  Beyond
  ``theta_unstable(s)`` the loop with the constant ``s R(theta)`` has an unstable frozen mode.

Each row is a task of :mod:`repswitch.robustness.maps.distributed` (:class:`RotationTask`,
:func:`~repswitch.robustness.maps.distributed.run_row_task`): cached under a key over the design,
the settings and the package's sources, run in this process or on a Dask cluster
(:func:`rotation_map`).

The certificates come from one of two tests of (16) over the polygon (``RotationMapSettings.test``,
the row's ``test``): under the common law the multiplier test of the complex-gain channel
(:mod:`~repswitch.jacobian.kyp`; 0.1 s a test at ``N = 7`` and ``N = 15``, about 5 s at ``N = 125``,
certified ``theta_max`` within the bisection's resolution of the first-order test's at ``N = 7``,
at most slightly smaller), under a law per axis the first-order test on the ``2 n`` states of the
two axes (:mod:`repswitch.robustness.quadratic.firstorder`; about 4 s a test at ``N = 7``, 10 to 20
s at ``N = 15``, beyond a quarter of an hour at ``N = 125``, 520 states).
``RotationMapSettings(certify=False)`` gives the destabilising rows alone, in seconds;
:func:`recheck_unstable` re-checks stored rows by frozen spectra, and
:mod:`~repswitch.jacobian.stored` stored certified rows by their certificates.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from .._validate import check_choice, check_int, check_positive
from ..closedloop import spectral_radius
from ..plants import GAIN_AT, check_gain_at
from ..robustness.certificate import DEFAULT_MARGIN, check_margin
from .certificate import TESTS, JacobianQuadraticTest, certified_rotation, frozen_rotation_bound
from .dwell import check_dwell_law, dwell_rotation
from .loop import LAWS, law_modes, two_axis_loop
from .uncertainty import rotation

__all__ = ["RotationMapSettings", "frozen_witness", "rotation_row", "RotationTask", "rotation_map", "BOUND_TOL",
           "recheck_unstable"]

#: Largest ``|rho - 1|`` of the frozen spectral radius at a stored destabilising rotation (:func:`recheck_unstable`).
BOUND_TOL = 1e-8


@dataclass(frozen=True)
class RotationMapSettings:
    """How the rows of :func:`rotation_map` are searched (everything of a row but the design and ``gain_at``).

    Parameters
    ----------
    law : {"common", "per-axis"}
        The switching law of the two-axis loop (:data:`~repswitch.jacobian.loop.LAWS`).
    scales : tuple of float
        The scales ``s > 0`` of the region (module docstring); ``s = 1`` is the row's own search.
    tol : float
        Largest excess of the polygon over the set's hull, ``||.||_2`` of ``M``
        (:class:`~repswitch.jacobian.certificate.JacobianQuadraticTest`).
    tol_deg : float
        Resolution of the bisection on ``theta_max``, degrees.
    margin : float
        Normalised margin of a certificate.
    rounds, max_iter : int
        Smoothing levels and L-BFGS iterations per level of the first-order test
        (:class:`~repswitch.robustness.quadratic.firstorder.FirstOrderTest`).
    test : {"multiplier", "first-order"} or None
        The test of (16) (:data:`~repswitch.jacobian.certificate.TESTS`); ``None`` (default): the
        multiplier test under the common law (where it applies; the faster by two orders of
        magnitude), the first-order test under a law per axis.  Stored as the test chosen.
    certify : bool
        Search the certified rotations; ``False``: the destabilising ones only (``theta_max_deg`` is
        ``None``), seconds per row where the first-order test of (16) takes hours (the two axes at
        ``N = 125``: 520 states).
    dwell : bool
        Also the largest constant rotation with a dwell certificate, to ``tol_deg``
        (``theta_dwell_deg``; the common law only).
    """

    law: str = "common"
    scales: tuple = (1.0,)
    tol: float = 1e-2
    tol_deg: float = 0.1
    margin: float = DEFAULT_MARGIN
    rounds: int = 7
    max_iter: int = 200
    certify: bool = True
    dwell: bool = False
    test: str | None = None

    def __post_init__(self):
        check_choice(self.law, "law", LAWS)
        if self.test is None:
            object.__setattr__(self, "test", "multiplier" if self.law == "common" else "first-order")
        check_choice(self.test, "test", TESTS)
        if self.test == "multiplier" and self.law != "common":
            raise ValueError(f"test 'multiplier' applies to the common law (the complex-gain loops), got law "
                             f"{self.law!r}; use test 'first-order'")
        scales = tuple(sorted({check_positive(s, "scales entry") for s in self.scales}))
        if not scales:
            raise ValueError("scales must contain at least one scale s > 0")
        object.__setattr__(self, "scales", scales)
        object.__setattr__(self, "tol", check_positive(self.tol, "tol"))
        object.__setattr__(self, "tol_deg", check_positive(self.tol_deg, "tol_deg"))
        object.__setattr__(self, "margin", check_margin(self.margin))
        check_int(self.rounds, "rounds", minimum=1)
        check_int(self.max_iter, "max_iter", minimum=1)
        for name in ("certify", "dwell"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.dwell and self.law != "common":
            raise ValueError("dwell applies to the common law (one switch, closed runs of at least N samples), got "
                             f"law {self.law!r}")


def frozen_witness(design, theta: float, s: float = 1.0, law: str = "common", gain_at: str = "input") -> dict:
    """The eigenvalue of largest modulus over the law's modes of the two-axis loop at ``M = s R(theta)``,
    the matrices built anew by :func:`~repswitch.jacobian.loop.two_axis_loop`.

    Returns
    -------
    dict
        ``theta_deg``, ``s``, ``mode`` (``[mode of x, mode of y]``), ``eigenvalue`` (``[real, imag]``),
        ``modulus``: at a destabilising rotation the modulus is 1 (to the accuracy of the bound).
    """
    M = rotation(theta, s)
    best = None
    for modes in law_modes(law):
        lam = np.linalg.eigvals(np.asarray(two_axis_loop(design, M, modes, gain_at).A))
        k = int(np.argmax(np.abs(lam)))
        if best is None or abs(lam[k]) > abs(best[1]):
            best = (modes, lam[k])
    modes, lam = best
    return {"theta_deg": float(np.degrees(theta)), "s": float(s), "mode": list(modes),
            "eigenvalue": [float(lam.real), float(lam.imag)], "modulus": float(abs(lam))}


def _scale_entry(test: JacobianQuadraticTest, design, s: float, settings: RotationMapSettings) -> dict:
    """Certified and destabilising rotation at the scale ``s``, with the witness and the certificate's re-check."""
    rho = frozen_witness(design, 0.0, s, settings.law, test.gain_at)["modulus"]
    if rho >= 1.0:
        return {"s": s, "theta_max_deg": 0.0 if settings.certify else None, "theta_unstable_deg": 0.0,
                "unstable": None, "certificate": None,
                "tests": 0, "theta_dwell_deg": 0.0 if settings.dwell else None, "dwell_certificate": None,
                "note": f"the loop with M = {s:g} I (no rotation) is unstable (spectral radius {rho:.6f})"}
    if settings.certify:
        search = certified_rotation(test, s, settings.tol_deg)
        theta_max, theta_unstable, cert, tests = search.theta_max, search.theta_unstable, search.certificate, \
            len(search.history)
    else:
        theta_max, theta_unstable, cert, tests = None, frozen_rotation_bound(test, s), None, 0
    witness = (frozen_witness(design, theta_unstable, s, settings.law, test.gain_at)
               if np.isfinite(theta_unstable) else None)
    dwell = dwell_rotation(design, s, test.gain_at, settings.tol_deg, form="gc") if settings.dwell else None
    return {"s": s, "theta_max_deg": None if theta_max is None else float(np.degrees(theta_max)),
            "theta_unstable_deg": float(np.degrees(theta_unstable)), "unstable": witness,
            "certificate": None if cert is None else {k: cert.summary()[k] for k in
                                                      ("theta_max_deg", "vertices", "excess", "verdict",
                                                       "rechecked_margin")},
            "tests": tests, "theta_dwell_deg": None if dwell is None else float(np.degrees(dwell.theta)),
            "dwell_certificate": None if dwell is None or dwell.certificate is None else
            {"graph": dwell.certificate.result.graph.form, "rechecked_margin": dwell.certificate.rechecked_margin,
             "tests": len(dwell.history)},
            "note": None}


def rotation_row(design, gain_at: str = "input", settings: RotationMapSettings = RotationMapSettings()) -> dict:
    """One row of the map (module docstring) for ``design`` (both axes) and the realisation ``gain_at``.

    Returns
    -------
    dict
        ``C``, ``N``, ``gain_at``, ``law``, ``test`` (the test of (16), ``None`` without certificates),
        ``theta_max_deg``, ``theta_unstable_deg``, ``unstable``, ``certificate``, ``tests``,
        ``theta_dwell_deg``, ``dwell_certificate``, ``note`` (those of ``s = 1``), ``region``
        (one entry with these keys and ``s`` per scale of the grid), ``seconds``.
    """
    start = time.perf_counter()
    check_gain_at(gain_at)
    if settings.dwell:
        check_dwell_law(design)
    options = {"rounds": settings.rounds, "max_iter": settings.max_iter} if settings.test == "first-order" else {}
    test = JacobianQuadraticTest(design, settings.law, gain_at, settings.tol, settings.margin, settings.test,
                                 **options)
    entries = {s: _scale_entry(test, design, s, settings) for s in sorted(set(settings.scales) | {1.0})}
    one = entries[1.0]
    return {"C": float(design.C), "N": int(design.N), "gain_at": gain_at, "law": settings.law,
            "test": settings.test if settings.certify else None,
            **{k: one[k] for k in ("theta_max_deg", "theta_unstable_deg", "unstable", "certificate", "tests",
                                   "theta_dwell_deg", "dwell_certificate", "note")},
            "region": [entries[s] for s in settings.scales], "seconds": time.perf_counter() - start}


@dataclass(frozen=True)
class RotationTask:
    """One row of the rotation map as a row task (:func:`~repswitch.robustness.maps.distributed.run_row_task`)."""

    design: object
    gain_at: str
    settings: RotationMapSettings

    #: The task's label in its cache key.
    legs = ("jacobian-rotation",)

    def describe(self) -> dict:
        """Everything that determines the row, as JSON (the design as
        :func:`~repswitch.robustness.maps.distributed.design_digest`)."""
        from ..robustness.maps.distributed import design_digest

        return {"design": design_digest(self.design), "N": self.design.N, "C": float(self.design.C),
                "gain_at": self.gain_at, "kind": "jacobian-rotation",
                "method": "bisection", **asdict(self.settings)}

    def row(self) -> dict:
        """The row (:func:`rotation_row`)."""
        return rotation_row(self.design, self.gain_at, self.settings)


def rotation_map(design, gains, gain_ats=GAIN_AT, settings: RotationMapSettings = RotationMapSettings(),
                 client=None, cache=None, progress: bool = True):
    """The rows of every gain in ``gains`` and realisation in ``gain_ats``, as row tasks.

    Parameters
    ----------
    design : ControllerDesign
        The design of both axes; gain ``C`` is searched on ``dataclasses.replace(design, C=C)``.
    gains : sequence of float
    gain_ats : sequence of {"input", "output"}
    settings : RotationMapSettings
    client, cache, progress
        As :func:`repswitch.robustness.maps.distributed.run_map` (a Dask client, a cache folder, a
        progress bar).

    Returns
    -------
    repswitch.robustness.maps.distributed.MapRun
        ``rows`` is ``{gain_at: rows in the order of gains}``; ``tasks`` one per row.
    """
    from ..robustness.maps.distributed import MapRun, run_row_tasks

    gains = [float(C) for C in gains]
    gain_ats = [check_gain_at(g) for g in gain_ats]
    if not gains or not gain_ats:
        raise ValueError("gains and gain_ats must each contain at least one value")
    tasks = [RotationTask(replace(design, C=C), g, settings) for g in gain_ats for C in gains]
    start = time.perf_counter()
    results = run_row_tasks(tasks, client, cache, progress)
    rows = {g: [] for g in gain_ats}
    report = []
    for i, (task, result) in enumerate(zip(tasks, results)):
        rows[task.gain_at].append(result["row"])
        report.append(dict(result["task"], gain_at=task.gain_at, C=task.design.C, chain=i))
    return MapRun(rows, report, time.perf_counter() - start)


def recheck_unstable(rows, design, below_deg: float = 0.01) -> list[dict]:
    """Re-check the destabilising rotations of stored rows (of :func:`rotation_map`) by frozen spectra alone.

    For every row and every entry of its region with a finite ``theta_unstable_deg``: the largest
    spectral radius over the law's modes at ``M = s R(theta_unstable)`` must be 1 (within
    :data:`BOUND_TOL`) and below 1 at ``below_deg`` degrees less.  Computed on the complex-gain loops
    (:class:`~repswitch.jacobian.complexgain.ComplexGainLoop`, one design and the common law: ``n x n``
    eigenvalue problems, independent of the two-axis matrices the rows were found on), else on the
    two-axis mode matrices.

    Parameters
    ----------
    rows : sequence of dict
        Rows of one law (each with ``C``, ``gain_at``, ``law``, ``region``).
    design : ControllerDesign
        The map's design (row ``C``'s loop is ``dataclasses.replace(design, C=C)``).
    below_deg : float, > 0

    Returns
    -------
    list of dict
        Per entry ``C``, ``gain_at``, ``s``, ``theta_unstable_deg``, ``radius``, ``radius_below``, ``ok``.
    """
    from .complexgain import ComplexGainLoop, check_similar
    from .loop import coupling_modes

    below = np.radians(check_positive(below_deg, "below_deg"))
    out = []
    for row in rows:
        d = replace(design, C=float(row["C"]))
        try:
            check_similar(d, row["law"])
            loop = ComplexGainLoop(d, row["gain_at"])

            def radius(theta, s, loop=loop):
                return max(loop.radii(s * np.exp(1j * theta)))
        except ValueError:
            modes = coupling_modes(d, row["law"], row["gain_at"])

            def radius(theta, s, modes=modes):
                return max(spectral_radius(A) for A in modes.at(rotation(theta, s)))
        for e in row["region"]:
            if e["theta_unstable_deg"] is None or not np.isfinite(e["theta_unstable_deg"]) or e["note"]:
                continue
            t = np.radians(e["theta_unstable_deg"])
            r, r_below = radius(t, e["s"]), radius(t - below, e["s"])
            out.append({"C": float(row["C"]), "gain_at": row["gain_at"], "s": e["s"],
                        "theta_unstable_deg": e["theta_unstable_deg"], "radius": float(r),
                        "radius_below": float(r_below), "ok": bool(abs(r - 1.0) <= BOUND_TOL and r_below < 1.0)})
    return out
