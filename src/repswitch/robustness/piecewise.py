"""Vertex-dependent (piecewise) Lyapunov certificates for a constant unknown ``delta``.

The quadratic test (16) and the switched test use one certificate for the whole interval and
therefore also prove stability for a *time-varying* ``delta``.  The gain error of the paper is
constant (a wrong Jacobian estimate), so a certificate may depend on ``delta``: splitting
``[delta_min, delta_max]`` into sub-intervals and certifying each one with its own Lyapunov
function (quadratic or switched, at the sub-interval's vertices) proves stability for every
constant ``delta`` of the interval and arbitrary switching.  It is a piecewise-constant
parameter-dependent Lyapunov function; refining the partition approaches the per-``delta``
(switched) stability limit.
"""
from __future__ import annotations

import time

import numpy as np

from .._validate import check_int
from .certificate import CERTIFIED, LyapunovResult
from .polytope import check_interval

__all__ = ["PiecewiseTest"]


class PiecewiseTest:
    """Certify ``[delta_min, delta_max]`` piece by piece with a Lyapunov test.

    Parameters
    ----------
    test : callable
        ``test(lo, hi)`` returning a :class:`~.certificate.LyapunovResult` (a new certificate per
        piece; e.g. :class:`~.firstorder.FirstOrderTest` with ``kind="switched"``).
    pieces : int
        Number of equal sub-intervals.
    """

    def __init__(self, test, pieces: int = 4):
        self.test = test
        self.pieces = check_int(pieces, "pieces", minimum=1)

    def __call__(self, delta_min: float, delta_max: float) -> LyapunovResult:
        """Certified iff every piece is; otherwise the verdict of the first piece that is not."""
        lo, hi = check_interval(delta_min, delta_max)
        start = time.perf_counter()
        edges = np.linspace(lo, hi, self.pieces + 1)
        results = []
        for a, b in zip(edges[:-1], edges[1:]):
            r = self.test(float(a), float(b))
            results.append(r)
            if r.verdict != CERTIFIED:
                break
        worst = min(results, key=lambda r: -np.inf if r.checked_margin is None else r.checked_margin)
        failed = next((r for r in results if r.verdict != CERTIFIED), None)
        decisive = failed if failed is not None else worst
        return LyapunovResult(decisive.verdict, decisive.margin, worst.solver_margin, worst.checked_margin,
                              f"piecewise({self.pieces})/{decisive.solver}", decisive.solver_status,
                              [P for r in results for P in r.P], time.perf_counter() - start, (lo, hi),
                              f"{len(results)} of {self.pieces} pieces tested: {decisive.message}",
                              sum(r.iterations or 0 for r in results))
