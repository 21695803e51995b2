"""Searches for the largest certified interval ``[delta_min, delta_max]`` (paper §III-B, Fig. 8).

The certified intervals form a *region* of the ``(delta_min, delta_max)`` plane, downward
closed (a certificate of an interval certifies every sub-interval), not one interval:
growing both bounds separately gives a pair that is not jointly certifiable.  Both searches
therefore follow the same explicit path from the nominal point ``(0, 0)``:

1. *diagonal*: grow both bounds together, ``[-s, s]``, until the test fails (the paper's
   search "from delta = 0");
2. *lower side*: from ``[-s*, s*]``, lower the lower bound alone until it fails;
3. *upper side*: then raise the upper bound alone (lower bound kept) until it fails.

``linear`` walks each leg in the paper's fixed steps (0.025); ``bisection`` brackets each leg
between its last certified point and a failed one (first failure probe one tolerance away,
then the spectral-radius bound of :mod:`.spectral` as the far end) and halves the bracket to
the tolerance (0.001), taking a secant step on the signed margin instead of the midpoint when
it falls well inside the bracket.  A certified interval is downward closed along every leg,
so both converge to the same boundary point of each leg, to within their resolution.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_positive

__all__ = ["SearchResult", "linear_search", "bisection_search", "search_interval", "METHODS"]

METHODS = ("linear", "bisection")


@dataclass
class SearchResult:
    """Largest certified interval found along the search path.

    Attributes
    ----------
    delta_min, delta_max : float
        Certified bounds (``0, 0`` and ``certified_nominal = False`` if not even the
        nominal loop is certified).
    solves : int
        Number of Lyapunov tests run.
    seconds : float
        Wall-clock time of the search.
    history : list of dict
        Every test: ``delta_min``, ``delta_max``, ``verdict``, ``margin``, ``seconds``, ``leg``.
    """

    delta_min: float
    delta_max: float
    solves: int
    seconds: float
    method: str
    certified_nominal: bool = True
    history: list = field(default_factory=list, repr=False)

    def summary(self) -> dict:
        """JSON-friendly fields."""
        return {"delta_min": self.delta_min, "delta_max": self.delta_max, "solves": self.solves,
                "seconds": self.seconds, "method": self.method, "certified_nominal": self.certified_nominal}


class _Recorder:
    def __init__(self, test, progress):
        self.test, self.progress, self.history = test, progress, []

    def __call__(self, lo, hi, leg):
        r = self.test(lo, hi)
        margin = r.checked_margin if r.checked_margin is not None else -np.inf
        self.history.append({"delta_min": lo, "delta_max": hi, "verdict": r.verdict, "margin": margin,
                             "seconds": r.seconds, "leg": leg})
        if self.progress is not None:
            self.progress(f"  [{leg:8s}] [{lo:+.4f}, {hi:+.4f}] {r.verdict} (margin {margin:.2e}, {r.seconds:.2f} s)")
        return r.certified, margin


def _linear_leg(check, point, step, leg, limit):
    """Largest ``s`` (multiple of ``step``) with ``point(s)`` certified, ``s <= limit``."""
    s = 0.0
    while s + step <= limit + 1e-12:
        ok, _ = check(*point(s + step), leg)
        if not ok:
            break
        s = round(s + step, 12)
    return s


def _bisection_leg(check, point, tol, leg, limit):
    """Largest certified ``s`` to within ``tol`` on ``[0, limit]`` (``point(0)`` certified)."""
    if tol > limit:
        return 0.0
    ok, m = check(*point(tol), leg)
    if not ok:
        return 0.0
    lo, m_lo, hi, m_hi = tol, m, limit, None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if m_lo is not None and m_hi is not None and np.isfinite(m_hi) and m_lo > m_hi:
            secant = lo + (hi - lo) * m_lo / (m_lo - m_hi)
            if lo + 0.1 * (hi - lo) < secant < hi - 0.1 * (hi - lo):
                mid = secant
        ok, m = check(*point(mid), leg)
        if ok:
            lo, m_lo = mid, m
        else:
            hi, m_hi = mid, m
    return lo


def search_interval(test, method: str = "bisection", step: float = 0.025, tol: float = 0.001,
                    limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """Largest certified ``[delta_min, delta_max]`` along the path of the module docstring.

    Parameters
    ----------
    test : callable
        ``test(delta_min, delta_max)`` returning a
        :class:`~repswitch.robustness.certificate.LyapunovResult` (``LMITest``, ``FirstOrderTest``).
    method : {"linear", "bisection"}
        The paper's fixed-step search or the bisection.
    step : float
        Step of the linear search (paper: 0.025).
    tol : float
        Resolution of the bisection (0.001).
    limits : (float, float)
        ``(lower, upper)`` bounds no certificate can pass, e.g. the per-mode spectral-radius
        interval of :func:`~repswitch.robustness.spectral.mode_intervals`; ``lower < 0 < upper``.
    progress : callable, optional
        Called with one line of text per test.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    step = check_positive(step, "step")
    tol = check_positive(tol, "tol")
    lower, upper = (float(v) for v in limits)
    if not lower < 0.0 < upper:
        raise ValueError(f"limits must satisfy lower < 0 < upper, got {limits!r}")
    start = time.perf_counter()
    check = _Recorder(test, progress)
    ok, _ = check(0.0, 0.0, "nominal")
    if not ok:
        return SearchResult(0.0, 0.0, 1, time.perf_counter() - start, method, False, check.history)
    if method == "linear":
        leg = lambda point, leg, limit: _linear_leg(check, point, step, leg, limit)  # noqa: E731
    else:
        leg = lambda point, leg, limit: _bisection_leg(check, point, tol, leg, limit)  # noqa: E731
    s = leg(lambda s: (-s, s), "diagonal", min(-lower, upper))
    a = s + leg(lambda h: (-s - h, s), "lower", -lower - s)
    b = s + leg(lambda h: (-a, s + h), "upper", upper - s)
    return SearchResult(-a, b, len(check.history), time.perf_counter() - start, method, True, check.history)


def linear_search(test, step: float = 0.025, limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """The paper's search: from ``delta = 0`` in steps of ``step`` until the LMIs fail."""
    return search_interval(test, "linear", step=step, limits=limits, progress=progress)


def bisection_search(test, tol: float = 0.001, limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """Bisection to ``tol`` along the same path as :func:`linear_search`."""
    return search_interval(test, "bisection", tol=tol, limits=limits, progress=progress)
