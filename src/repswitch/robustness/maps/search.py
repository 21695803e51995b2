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
between its last certified point and a failed one (the far end is the spectral-radius bound of
:mod:`repswitch.robustness.bounds.spectral`) and shrinks the bracket to the tolerance (0.001) by safeguarded secant steps
on the test's signed margin (:attr:`~repswitch.robustness.certificate.LyapunovResult.signed_margin`, else the
re-checked margin), confirmed one tolerance beyond when the slope puts the sign change that
close, and by halving when the margins say nothing.  A certified interval is downward closed
along every leg, so both converge to the same boundary point of each leg, to within their
resolution.

``screened`` is the bisection for a test with a cheap necessary first stage, ``test.screen(lo,
hi)`` (the multiplier test's frequency margin ``gamma``: its first second-order-cone programme,
without the strictness programme and the Riccati equations, which make a full test 3 to 30 times
dearer at ``N = 125``; no certificate where ``gamma <= 0``).  Each leg is bisected on the
screen's sign first; then the full test runs once at the last point the screen passed.  If it certifies, that is the leg's extent, with the screen's failure
one tolerance beyond; if not (a multiplier but no Riccati certificate), full tests step back
from that point by doubling steps until one certifies, and halve the bracket to the tolerance
(the ordinary bisection if they reach the leg's start).  A result's ``solves`` and ``history``
count the screens too (``"screened"`` / ``"screened out"`` entries).  Its bounds can differ
from ``bisection``'s where the full test fails at a point the screen passes (the two paths then
bracket different points).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..._validate import check_choice, check_positive

__all__ = ["SearchResult", "Recorder", "bisection_leg", "screened_leg", "check_screen", "linear_search",
           "bisection_search", "search_interval", "METHODS", "LEGS", "leg_path", "walk_leg"]

METHODS = ("linear", "bisection", "screened")

#: The legs of the search path, in order (module docstring).
LEGS = ("diagonal", "lower", "upper")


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


class Recorder:
    """A test that records every interval it is asked (``history``), reports each to ``progress``
    and remembers the margin of the last certified one (the start of the next bisection leg)."""

    def __init__(self, test, progress):
        self.test, self.progress, self.history = test, progress, []
        self.last_certified = None  # margin of the last certified interval (start of the next leg)

    def __call__(self, lo, hi, leg):
        r = self.test(lo, hi)
        margin = r.signed_margin if r.signed_margin is not None else r.checked_margin
        margin = -np.inf if margin is None else margin
        if not r.certified:  # a failed test with a positive margin (no certificate found) counts as 0
            margin = min(margin, 0.0)
        self.history.append({"delta_min": lo, "delta_max": hi, "verdict": r.verdict, "margin": margin,
                             "seconds": r.seconds, "leg": leg})
        if r.certified:
            self.last_certified = margin
        if self.progress is not None:
            self.progress(f"  [{leg:8s}] [{lo:+.4f}, {hi:+.4f}] {r.verdict} (margin {margin:.2e}, {r.seconds:.2f} s)")
        return r.certified, margin

    def screen(self, lo, hi, leg):
        """The test's cheap first stage on ``[lo, hi]``: ``(passed, its margin)``, recorded as a
        ``"screened"`` / ``"screened out"`` entry of ``history`` (``-inf`` when it says nothing)."""
        start = time.perf_counter()
        m = self.test.screen(lo, hi)
        m = -np.inf if m is None or not np.isfinite(m) else float(m)
        seconds = time.perf_counter() - start
        self.history.append({"delta_min": lo, "delta_max": hi, "verdict": "screened" if m > 0 else "screened out",
                             "margin": m, "seconds": seconds, "leg": leg})
        if self.progress is not None:
            self.progress(f"  [{leg:8s}] [{lo:+.4f}, {hi:+.4f}] screen {'passed' if m > 0 else 'failed'} "
                          f"(margin {m:.2e}, {seconds:.2f} s)")
        return m > 0, m


def _linear_leg(check, point, step, leg, limit):
    """Largest ``s`` (multiple of ``step``) with ``point(s)`` certified, ``s <= limit``."""
    s = 0.0
    while s + step <= limit + 1e-12:
        ok, _ = check(*point(s + step), leg)
        if not ok:
            break
        s = round(s + step, 12)
    return s


def _root_guess(lo, m_lo, hi, m_hi, prev):
    """Secant estimate of the sign change of the margin: regula falsi inside the bracket, else
    extrapolation from the last two certified points; ``None`` when the margins say nothing."""
    if m_hi is not None and np.isfinite(m_hi) and m_lo > m_hi:
        return lo + (hi - lo) * m_lo / (m_lo - m_hi)
    if prev is not None and np.isfinite(prev[1]) and prev[1] > m_lo:
        return lo + m_lo * (lo - prev[0]) / (prev[1] - m_lo)
    return None


def bisection_leg(check, point, tol, leg, limit, m_start):
    """Largest certified ``s`` to within ``tol`` on ``[0, limit]``; ``point(0)`` is certified with margin ``m_start``.

    The first probe is one tolerance out (it gives a slope); then each step tests the secant
    estimate of where the margin changes sign (extrapolated from the last two certified points
    until a failure brackets the sign change, and kept half a tolerance inside the bracket),
    and, when the bracket's slope puts the sign change within ``tol`` of that point, also the
    point one tolerance beyond it on the other side, which then closes the bracket.  The
    midpoint is taken when there is no estimate or after two steps that did not halve the
    bracket.  ``limit`` itself is never certifiable (the spectral bound) and is not tested.
    """
    lo, m_lo, hi, m_hi, prev, slow = 0.0, m_start, limit, None, None, 0
    while hi - lo > tol * (1 + 1e-9):  # a bracket of one tolerance, up to rounding, is closed
        if prev is None and m_hi is None:  # first probe: one tolerance out, for a slope
            ok, m = check(*point(tol), leg)
            if not ok:
                return lo
            prev, lo, m_lo = (lo, m_lo), tol, m
            continue
        bracketed = m_hi is not None and np.isfinite(m_hi) and m_lo > m_hi
        x = None if slow >= 2 else _root_guess(lo, m_lo, hi, m_hi, prev)
        if x is None or not np.isfinite(x):
            x, bracketed, slow = 0.5 * (lo + hi), False, 0
        else:  # keep a secant step at least half a tolerance inside the bracket
            x = min(max(x, lo + 0.5 * tol), hi - 0.5 * tol)
        width = hi - lo
        ok, m = check(*point(x), leg)
        if ok:
            prev, lo, m_lo = (lo, m_lo), x, m
            y = lo + tol
        else:
            hi, m_hi = x, m
            y = hi - tol
        # confirm one tolerance beyond only when the local slope puts the sign change that close
        near = bracketed and np.isfinite(m) and abs(m) * (hi - lo) < tol * max(m_lo - m_hi, 1e-300)
        if near and lo < y < hi:
            ok, m = check(*point(y), leg)
            if ok:
                prev, lo, m_lo = (lo, m_lo), y, m
            else:
                hi, m_hi = y, m
        slow = slow + 1 if hi - lo > 0.5 * width else 0  # two slow secant steps: bisect once
    return lo


def screened_leg(check, point, tol, leg, limit, m_start):
    """:func:`bisection_leg` on ``check.screen``, then full tests from where it stopped (module docstring)."""
    s = bisection_leg(check.screen, point, tol, leg, limit, m_start)
    if s == 0.0:
        return 0.0
    ok, _ = check(*point(s), leg)
    if ok:
        return s
    # a multiplier but no certificate at s: step back by doubling steps to a certified point,
    # then halve the bracket with full tests (the band where only the screen passes is thin)
    hi, back = s, tol
    while True:
        x = s - back
        if x <= 0.0:
            return bisection_leg(check, point, tol, leg, hi, m_start)
        ok, _ = check(*point(x), leg)
        if ok:
            break
        hi, back = x, 2.0 * back
    lo = x
    while hi - lo > tol * (1 + 1e-9):
        x = 0.5 * (lo + hi)
        ok, _ = check(*point(x), leg)
        lo, hi = (x, hi) if ok else (lo, x)
    return lo


def leg_path(leg: str, lower: float, upper: float, s: float = 0.0, a: float = 0.0):
    """``(point, limit)`` of one leg of the search path (module docstring).

    ``point(h)`` is the interval ``(delta_min, delta_max)`` tested at distance ``h`` along the
    leg and ``limit`` the distance at which the leg meets the necessary bounds ``(lower,
    upper)``; ``s`` is the extent of the diagonal, ``a = -delta_min`` after the lower leg.
    """
    if leg == "diagonal":
        return (lambda h: (-h, h)), min(-lower, upper)
    if leg == "lower":
        return (lambda h: (-s - h, s)), -lower - s
    if leg == "upper":
        return (lambda h: (-a, s + h)), upper - s
    raise ValueError(f"leg must be one of {LEGS}, got {leg!r}")


def walk_leg(check, method: str, leg: str, limits, s: float = 0.0, a: float = 0.0, step: float = 0.025,
             tol: float = 0.001) -> float:
    """Extent of one leg (:func:`leg_path`) by the linear search or the bisection, on the
    :class:`Recorder` ``check`` (a bisection starts from ``check.last_certified``, the margin of
    the leg's certified starting point)."""
    point, limit = leg_path(leg, *limits, s, a)
    if method == "linear":
        return _linear_leg(check, point, step, leg, limit)
    if method == "screened":
        return screened_leg(check, point, tol, leg, limit, check.last_certified)
    return bisection_leg(check, point, tol, leg, limit, check.last_certified)


def search_interval(test, method: str = "bisection", step: float = 0.025, tol: float = 0.001,
                    limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """Largest certified ``[delta_min, delta_max]`` along the path of the module docstring.

    Parameters
    ----------
    test : callable
        ``test(delta_min, delta_max)`` returning a
        :class:`~repswitch.robustness.certificate.LyapunovResult` (``LMITest``, ``FirstOrderTest``).
    method : {"linear", "bisection", "screened"}
        The paper's fixed-step search, the bisection, or the bisection on the test's screen
        first (needs ``test.screen``, e.g. :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest`).
    step : float
        Step of the linear search (paper: 0.025).
    tol : float
        Resolution of the bisection (0.001).
    limits : (float, float)
        ``(lower, upper)`` bounds no certificate can pass, e.g. the per-mode spectral-radius
        interval of :func:`~repswitch.robustness.bounds.spectral.mode_intervals`; ``lower < 0 < upper``.
    progress : callable, optional
        Called with one line of text per test.
    """
    check_choice(method, "method", METHODS)
    check_screen(test, method)
    step = check_positive(step, "step")
    tol = check_positive(tol, "tol")
    lower, upper = (float(v) for v in limits)
    if not lower < 0.0 < upper:
        raise ValueError(f"limits must satisfy lower < 0 < upper, got {limits!r}")
    start = time.perf_counter()
    check = Recorder(test, progress)
    ok, _ = check(0.0, 0.0, "nominal")
    if not ok:
        return SearchResult(0.0, 0.0, 1, time.perf_counter() - start, method, False, check.history)
    s = walk_leg(check, method, "diagonal", (lower, upper), step=step, tol=tol)
    a = s + walk_leg(check, method, "lower", (lower, upper), s, step=step, tol=tol)
    b = s + walk_leg(check, method, "upper", (lower, upper), s, a, step, tol)
    return SearchResult(-a, b, len(check.history), time.perf_counter() - start, method, True, check.history)


def check_screen(test, method: str) -> None:
    """Refuse the ``screened`` method for a test without a screen (clear message)."""
    if method == "screened" and not callable(getattr(test, "screen", None)):
        raise ValueError(f"method 'screened' needs a test with a screen (the kyp backend's MultiplierTest), "
                         f"got {type(test).__name__}")


def linear_search(test, step: float = 0.025, limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """The paper's search: from ``delta = 0`` in steps of ``step`` until the LMIs fail."""
    return search_interval(test, "linear", step=step, limits=limits, progress=progress)


def bisection_search(test, tol: float = 0.001, limits=(-1.0, 1.0), progress=None) -> SearchResult:
    """Bisection to ``tol`` along the same path as :func:`linear_search`."""
    return search_interval(test, "bisection", tol=tol, limits=limits, progress=progress)
