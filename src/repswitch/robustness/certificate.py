"""Verdicts of a Lyapunov test and the independent re-check of its certificate.

cvxpy has no strict inequalities, so a test asks for a normalised margin ``eps``:
with the certificate scaled to a mean eigenvalue ``trace(P)/n = 1`` every matrix that must be positive
definite must have its smallest eigenvalue ``>= eps``.  Whatever a solver claims, a
test is *certified* only when :func:`recheck` (``numpy.linalg.eigvalsh`` on the returned
matrices) confirms this margin; a solver answer that is inaccurate, failed, or that does
not survive the re-check is *inconclusive*; an accurate answer that the margin cannot be
reached is *not certified*.

What *not certified* proves depends on the test: for the LMIs in ``P`` (:mod:`repswitch.robustness.quadratic.lmi`) and the
first-order test's dual certificate (:mod:`repswitch.robustness.quadratic.firstorder`) it means that no Lyapunov function of
the test's form reaches the margin; for the multiplier test (:mod:`repswitch.robustness.quadratic.kyp`), which is sufficient
only, it means that no multiplier of its class exists, and (16) itself is not refuted (a
refutation of (16) is a separate object: :mod:`repswitch.robustness.refute.multiplier`).

This module is the protocol every backend (:mod:`repswitch.robustness.quadratic.lmi`, :mod:`repswitch.robustness.quadratic.kyp`, :mod:`repswitch.robustness.quadratic.firstorder`, ...)
shares, so that backends are leaves that import nothing from each other: a test is a callable
``test(delta_min, delta_max) -> LyapunovResult``, built from :class:`~.polytope.AffineModes`
(:func:`prepared_modes`) with a margin checked by :func:`check_margin` (default
:data:`DEFAULT_MARGIN`); it refuses a vertex that :func:`unstable_vertex` flags and reports
*certified* only when :func:`recheck` confirms the margin on the matrices it returns.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..closedloop import spectral_radius
from .linalg import sym
from .polytope import AffineModes

__all__ = ["CERTIFIED", "NOT_CERTIFIED", "INCONCLUSIVE", "LyapunovResult", "recheck", "normalised_margin",
           "mean_eigenvalue", "decide",
           "MIN_MARGIN", "DEFAULT_MARGIN", "check_margin", "prepared_modes", "SPECTRAL_TOL", "unstable_vertex",
           "unstable_vertex_message"]

CERTIFIED = "certified"
NOT_CERTIFIED = "not certified"
INCONCLUSIVE = "inconclusive"

#: Solver statuses that count as an accurate answer (cvxpy's names).
ACCURATE = ("optimal",)

#: Smallest normalised margin a test may ask for.  :func:`recheck` measures eigenvalues of
#: matrices of mean eigenvalue 1 (``trace(P)/n = 1``), whose rounding errors are of order
#: ``n eps ||A||^2`` (1e-16 .. 1e-12 here): a margin below this floor could be passed by rounding
#: alone, e.g. by a rotation (spectral radius exactly 1).
MIN_MARGIN = 1e-9

#: A vertex whose spectral radius is ``>= 1 - SPECTRAL_TOL`` (``sqrt(eps)``, about 1.5e-8) is
#: never certified: :func:`numpy.linalg.eigvals` cannot tell it from an unstable one.
SPECTRAL_TOL = float(np.sqrt(np.finfo(float).eps))


#: Normalised margin a certificate must reach (smallest eigenvalue / mean eigenvalue of P).
DEFAULT_MARGIN = 1e-6


def check_margin(margin) -> float:
    """Validate a normalised margin.

    Parameters
    ----------
    margin : float
        Smallest eigenvalue over mean eigenvalue of the certificate, in ``[MIN_MARGIN, 1)``
        (:data:`~.certificate.MIN_MARGIN` = 1e-9: a smaller margin could be reached by rounding).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``margin`` is not a number in ``[MIN_MARGIN, 1)``.
    """
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not MIN_MARGIN <= margin < 1:
        raise ValueError(f"margin must be a number in [{MIN_MARGIN:g}, 1) (smaller margins are within "
                         f"rounding of the eigvalsh re-check), got {margin!r}")
    return float(margin)


def prepared_modes(modes: AffineModes, scale: bool):
    """The modes the test works on and the scaling ``S`` (``z = S x``)."""
    if not isinstance(modes, AffineModes):
        raise ValueError(f"modes must be an AffineModes, got {type(modes).__name__}")
    if not scale:
        return modes, np.eye(modes.n)
    try:
        return modes.lyapunov_scaled()
    except ValueError:  # nominal loop unstable: nothing to scale by
        return modes, np.eye(modes.n)


@dataclass
class LyapunovResult:
    """Outcome of one Lyapunov test (quadratic (16), switched, vertex-dependent).

    Attributes
    ----------
    verdict : str
        ``"certified"``, ``"not certified"`` or ``"inconclusive"``.
    margin : float
        Required normalised margin ``eps``.
    solver_margin : float or None
        The margin the solver claims (its optimal ``t``); ``None`` if it returned none.
    checked_margin : float or None
        The margin measured by :func:`recheck` on the returned certificate.
    solver : str
        Solver or method name.
    solver_status : str
        Status string of the solver (cvxpy's, or the first-order method's).
    P : list of ndarray
        The certificate (one matrix for the quadratic test, one per mode or per
        mode and vertex otherwise), in the coordinates the test was run in.
    seconds : float
        Wall-clock time of the solve.
    interval : tuple of float
        ``(delta_min, delta_max)`` tested.
    message : str
        Why the verdict is what it is.
    iterations : int or None
        Solver iterations.
    dual_bound : float or None
        Upper bound on the best achievable margin from a dual certificate (first-order test).
    signed_margin : float or None
        A margin that is continuous in the interval and changes sign where the test starts to
        fail (multiplier test: the frequency-domain margin ``gamma``); the bisection's secant
        step uses it when present, else ``checked_margin``.
    """

    verdict: str
    margin: float
    solver_margin: float | None
    checked_margin: float | None
    solver: str
    solver_status: str
    P: list = field(repr=False, default_factory=list)
    seconds: float = 0.0
    interval: tuple = (0.0, 0.0)
    message: str = ""
    iterations: int | None = None
    dual_bound: float | None = None
    signed_margin: float | None = None

    @property
    def certified(self) -> bool:
        """True only for a certificate that passed the independent re-check."""
        return self.verdict == CERTIFIED

    def summary(self) -> dict:
        """JSON-friendly fields (no matrices)."""
        return {"certified": self.certified, "verdict": self.verdict, "margin": self.margin,
                "solver_margin": self.solver_margin, "checked_margin": self.checked_margin,
                "solver": self.solver, "solver_status": self.solver_status, "seconds": self.seconds,
                "delta_min": self.interval[0], "delta_max": self.interval[1],
                "iterations": self.iterations, "dual_bound": self.dual_bound,
                "signed_margin": self.signed_margin, "message": self.message}


def mean_eigenvalue(Ps) -> float:
    """Mean eigenvalue ``s = sum_k trace(P_k) / (K n)`` of the ``K`` node matrices of a certificate.

    Every normalised margin divides by it (the solvers scale a certificate to ``s = 1``), so a
    margin does not depend on the arbitrary scale of ``P``.

    Parameters
    ----------
    Ps : non-empty sequence of (n, n) arrays
        Real symmetric, or complex Hermitian (whose trace is real: its real part is taken).

    Returns
    -------
    float
    """
    return float(np.real(sum(np.trace(P) for P in Ps))) / (len(Ps) * Ps[0].shape[0])


def normalised_margin(Ps, matrices) -> float:
    """Smallest eigenvalue over mean eigenvalue: the margin of a certificate.

    Parameters
    ----------
    Ps : sequence of (n, n) symmetric (or Hermitian) arrays
        Node matrices ``P_k`` (each must be positive definite).
    matrices : iterable of (n, n) arrays
        The other matrices that must be positive definite (e.g. ``P_i - A' P_j A``), symmetrised here.

    Returns
    -------
    float
        ``min(min_k lambda_min(P_k), min_F lambda_min(sym(F))) / s``, ``s`` =
        :func:`mean_eigenvalue` of ``Ps`` (``eigvalsh``); positive iff every matrix is positive definite.
    """
    worst = min(np.linalg.eigvalsh(P)[0] for P in Ps)
    for F in matrices:
        worst = min(worst, np.linalg.eigvalsh(sym(F))[0])
    return float(worst / mean_eigenvalue(Ps))


def recheck(Ps, conditions) -> float:
    """Smallest normalised eigenvalue of a Lyapunov certificate, by ``numpy.linalg.eigvalsh``.

    Parameters
    ----------
    Ps : sequence of (n, n) arrays
        Candidate matrices ``P_k`` (symmetrised here).
    conditions : iterable of (i, A, j)
        Each triple requires ``P_i - A' P_j A > 0``; the quadratic test (16) uses
        ``i = j = 0`` for every vertex ``A_ij``; the switched test of Daafouz, Riedinger and
        Iung (2002) uses ``P_i - A_i' P_j A_i > 0`` for all modes ``i, j``.

    Returns
    -------
    float
        :func:`normalised_margin` of the ``P_k`` and the conditions: positive iff every
        inequality holds strictly; ``-inf`` for non-finite input or a mean eigenvalue ``<= 0``.
    """
    Ps = [sym(np.asarray(P, dtype=float)) for P in Ps]
    if not Ps or not all(np.all(np.isfinite(P)) for P in Ps):
        return -np.inf
    if not mean_eigenvalue(Ps) > 0:
        return -np.inf
    return normalised_margin(Ps, (Ps[i] - A.T @ Ps[j] @ A for i, A, j in conditions))


def unstable_vertex(modes, delta_min: float, delta_max: float):
    """The first vertex matrix that no test may certify, or ``None``.

    Parameters
    ----------
    modes : AffineModes
        The switch modes ``A_i(delta)``.
    delta_min, delta_max : float
        The interval tested; its ends are the vertices.

    Returns
    -------
    tuple or None
        ``(mode index, delta, spectral radius)`` of the first vertex whose spectral radius is
        ``>= 1 - SPECTRAL_TOL`` (unstable, marginally stable, or too close to tell).
    """
    for d in sorted({delta_min, delta_max}):
        for m, A in enumerate(modes.at(d)):
            rho = spectral_radius(A)
            if not rho < 1.0 - SPECTRAL_TOL:  # also catches NaN
                return m, d, rho
    return None


def unstable_vertex_message(bad) -> str:
    """Why a vertex returned by :func:`unstable_vertex` cannot be certified."""
    m, d, rho = bad
    return (f"mode {m + 1} is unstable or marginally stable at delta = {d:g} (spectral radius {rho:.12g} "
            f">= 1 - {SPECTRAL_TOL:.1e}): no Lyapunov certificate is accepted")


def decide(status: str, solver_margin, checked_margin, margin: float) -> tuple[str, str]:
    """Verdict and explanation from a solver status and the re-checked margin.

    * accurate status and re-checked margin ``>= margin``: certified;
    * accurate status and solver margin ``< margin``: not certified (the LMIs with this
      margin are infeasible: the best achievable margin is below it);
    * anything else (inaccurate, failed, or a claim the re-check refutes): inconclusive.
    """
    if status not in ACCURATE:
        return INCONCLUSIVE, f"solver status {status!r} is not an accurate answer: nothing is certified"
    if solver_margin is None or not np.isfinite(solver_margin):
        return INCONCLUSIVE, "the solver returned no margin"
    if solver_margin < margin:
        return NOT_CERTIFIED, (f"LMIs infeasible at margin {margin:g}: the best margin is "
                               f"{solver_margin:.3g}")
    if checked_margin is not None and checked_margin >= margin:
        return CERTIFIED, f"certificate re-checked by eigvalsh: margin {checked_margin:.3g} >= {margin:g}"
    return INCONCLUSIVE, (f"solver claims margin {solver_margin:.3g} but the eigvalsh re-check gives "
                          f"{checked_margin if checked_margin is None else format(checked_margin, '.3g')}")
