"""Constant gain errors beyond the quadratic interval: pieces of the quadratic test (16).

The quadratic test (16) certifies one interval ``[delta_min, delta_max]`` around 0 with *one*
Lyapunov matrix for both switch modes and every ``delta`` in it (a ``delta`` varying in time,
arbitrary switching).  A *constant* gain error needs no matrix common to all ``delta``: the
certified set is extended by short pieces ``[a, b]`` beyond that interval, each certified by
(16) on its own (its own ``P``, re-checked by ``eigvalsh`` on its four vertex LMIs), in either
realisation of the gain error (for a constant ``delta`` they are similar, :mod:`repswitch.robustness.dwell.lyapunov`).

Which case it covers: every constant ``delta`` in the union of the pieces (and a ``delta``
varying inside one piece, in the realisation that certified it, not one jumping between
pieces), for arbitrary switching, hence for every signal of the switching law: the case of the
dwell pieces of :func:`~repswitch.robustness.dwell.lyapunov.constant_interval`, found for the price of a few tests of (16)
each instead of frozen graph problems.  Both realisations are tried, the one of the last
certified piece first.

Measured (``C = 4``, pieces up to 0.04 wide, ``data/dwell_c4.json``): at ``N = 15`` the lower
side goes from -0.6325 (one ``P`` on ``[delta, 0]``) to -0.9306 in 14 s (pieces down to
``1e-5``; 13 pieces of the input realisation, 9 of the output one), where the Geromel-Colaneri
dwell pieces of :mod:`repswitch.robustness.dwell.lyapunov` need 15 minutes by interior point to go on to -0.9356; at ``N =
125`` from -0.511 to -0.894 in 4 minutes (pieces down to ``1e-3``; -0.866 at the map's margin
``1e-6`` instead of a row's ``1e-9``), where the frozen graph problems of order 260 then extended
nothing in seven minutes (and nothing on the upper side in eleven) until the barrier method of
:mod:`repswitch.robustness.dwell.barrier` was preconditioned; the gc path of :mod:`repswitch.robustness.dwell.path` now takes the upper side
to +0.381 in 16 minutes.  Interior point on (16)
itself finds no ``P`` on ``[-0.936, -0.934]`` at ``N = 15`` (best margin ``-1.5e-6``): the
pieces stop where (16) does.  On the upper side the loop has no common quadratic Lyapunov
function near the destabilising bounds (``N = 15``: arbitrary switching is destabilised at
+0.44) and the pieces add little (+0.3801 to +0.3818 at ``N = 15``, +0.3645 to +0.3670 at
``N = 125``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..._validate import check_positive
from .lyapunov import ConstantInterval, rounding_floor

__all__ = ["QuadraticPieces", "quadratic_pieces"]


@dataclass
class QuadraticPieces(ConstantInterval):
    """:class:`~repswitch.robustness.dwell.lyapunov.ConstantInterval` of :func:`quadratic_pieces` (``frozen_bound`` = ``bound``).

    Attributes
    ----------
    by : list of str
        The realisation (key of ``tests``) that certified each piece.
    seed : (str, ndarray) or None
        The realisation and the certificate ``P`` of (16) of the outermost piece, in the plant
        coordinates of its loop: a common quadratic Lyapunov matrix of both modes at ``bound``.
    """

    by: list | None = None
    seed: tuple | None = None


def _floor(test, P, lo, hi) -> float:
    """:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor` of a certificate ``P`` of (16) on ``[lo, hi]`` (the test's coordinates)."""
    return rounding_floor([P], [(0, A, 0) for d in (lo, hi) for A in test.modes.at(d)])


def quadratic_pieces(tests: dict, side: float, start: float, limit: float, h0: float = 0.02,
                     h_min: float = 1e-4, budget: float | None = None, progress=None) -> QuadraticPieces:
    """Extend the certified set ``[0, start]`` (one side) towards ``side * limit`` by pieces of (16).

    Each step tests ``[covered, covered + 2 h]`` (signed by ``side``); a certified piece extends
    the set and doubles ``h`` (up to ``h0``), a failed one halves it, down to ``h_min``.

    Parameters
    ----------
    tests : dict of str -> MultiplierTest
        Tests of (16) on the loops of the realisations of the gain error (similar for a
        constant ``delta``), tried in order (the one of the last certified piece first).  A
        piece is accepted at the test's margin and above the rounding floor of its certificate
        (:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor`): the dwell tests' rule, so that a row of
        :mod:`repswitch.robustness.maps.dwell` accepts all its certificates alike.
    side : {-1, +1}
    start : float, >= 0
        ``|delta|`` up to which the side is already certified (e.g. :func:`~repswitch.robustness.maps.dwell.quadratic_sides`).
    limit : float, >= start
        ``|delta|`` beyond which nothing is tried (a mode's spectral bound).
    h0, h_min : float
        Largest and smallest half-width of a piece.
    budget : float, optional
        Seconds after which no new piece is tried.
    progress : callable, optional

    Returns
    -------
    QuadraticPieces
    """
    if side not in (-1, 1, -1.0, 1.0):
        raise ValueError(f"side must be -1 or +1, got {side!r}")
    if not tests:
        raise ValueError("tests must name at least one test of (16)")
    limit = check_positive(limit, "limit")
    start = float(start)
    if not (np.isfinite(start) and 0.0 <= start <= limit):
        raise ValueError(f"start must be in [0, limit = {limit:g}], got {start!r}")
    h0 = check_positive(h0, "h0")
    h_min = check_positive(h_min, "h_min")
    if budget is not None:
        budget = check_positive(budget, "budget")
    side = float(side)
    t0 = time.perf_counter()
    order, covered, h = list(tests), start, h0
    pieces, by, seed, solves, stop = [], [], None, 0, "limit reached"
    while covered < limit:
        if budget is not None and time.perf_counter() - t0 > budget:
            stop = f"time budget of {budget:g} s spent"
            break
        outer = min(covered + 2.0 * h, limit)
        lo, hi = sorted((side * covered, side * outer))
        won = None
        for name in order:
            r = tests[name](lo, hi)
            solves += 1
            if r.certified and r.checked_margin >= _floor(tests[name], r.P[0], lo, hi):
                won = name
                break
        if won is None:
            h *= 0.5
            if h < h_min:
                stop = f"no piece of (16) of half-width >= {h_min:g} extends [0, {side * covered:+.4f}]"
                break
            continue
        test = tests[won]
        covered = outer
        pieces.append((0.5 * (lo + hi), 0.5 * (hi - lo)))
        by.append(won)
        seed = (won, test.scaling.T @ r.P[0] @ test.scaling)
        order = [won] + [k for k in order if k != won]
        if progress is not None:
            progress(f"  [(16) pieces {'+' if side > 0 else '-'}] certified up to {side * covered:+.4f} "
                     f"([{lo:+.4f}, {hi:+.4f}], {won}, {solves} tests, {time.perf_counter() - t0:.1f} s)")
        h = min(2.0 * h, h0)
    bound = side * covered
    return QuadraticPieces(bound, bound, pieces, solves, time.perf_counter() - t0, stop, by, seed)
