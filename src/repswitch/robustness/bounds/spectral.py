"""Exact per-mode stability intervals from the spectral radius (a necessary condition).

For a constant ``delta`` and a frozen switch, mode ``i`` is stable iff
``rho(A_i(delta)) < 1``.  The interval around ``delta = 0`` on which this holds bounds every
Lyapunov certificate of §III-B from outside: no test (16), switched or vertex-dependent, can
certify beyond it.  The crossings ``rho = 1`` are located by an outward scan on the grid
``delta = +-k step`` and refined by Brent's method on the continuous function
``rho(A_i(delta)) - 1``.  The scan looks at every ``stride``-th grid point first and, at the
first unstable one, at the grid points just before it, so it finds the first unstable grid
point with about ``1 / stride`` of the eigenvalue computations of a scan of every point, and
Brent's method then gets the same bracket and the same function values (one ``eigvals`` per
point, each computed once): the same interval, bit for bit, unless the mode becomes unstable
and stable again between two looked-at points (an instability window narrower than
``stride * step``, as a scan of every point misses a stability window narrower than ``step``).
"""
from __future__ import annotations

import numpy as np
import scipy.optimize

from ..._validate import check_int, check_positive
from ...closedloop import spectral_radius
from ..polytope import AffineModes

__all__ = ["spectral_radius_at", "first_crossing", "mode_interval", "mode_intervals"]


def spectral_radius_at(modes: AffineModes, mode: int, delta: float) -> float:
    """``rho(A_mode(delta))``."""
    return spectral_radius(modes.at(delta)[mode])


def first_crossing(f, direction, step, reach, xtol, stride):
    """First crossing of ``f = 0`` along ``direction``: ``direction * root`` or ``direction * inf``.

    ``f`` is a continuous function of a real argument with ``f(0) < 0`` (e.g. a spectral radius
    minus 1); ``direction`` is ``+1`` or ``-1``, ``step`` the scan's grid spacing up to ``reach``,
    ``xtol`` the accuracy of Brent's method and ``stride`` the coarse scan's stride (module
    docstring).

    The grid is ``s_k = s_(k-1) + step`` (``s_0 = 0``) up to ``reach``; the bracket handed to
    Brent's method is ``[s_(k-1), s_k]`` with ``s_k`` the first grid point where ``f >= 0``,
    found by looking at every ``stride``-th point (and the last) first, then at the points
    between the last stable one looked at and the first unstable one.
    """
    grid = []
    s = step
    while s <= reach + 1e-12:
        grid.append(s)
        s = s + step
    values = {}

    def g(u):                                    # f along direction, each point computed once
        if u not in values:
            values[u] = f(direction * u)
        return values[u]

    coarse = list(range(stride - 1, len(grid), stride))
    if grid and (not coarse or coarse[-1] != len(grid) - 1):
        coarse.append(len(grid) - 1)
    first, prev = None, -1
    for c in coarse:
        if g(grid[c]) >= 0.0:
            first = next(k for k in range(prev + 1, c + 1) if g(grid[k]) >= 0.0)
            break
        prev = c
    if first is None:
        return direction * np.inf
    root = scipy.optimize.brentq(g, grid[first - 1] if first else 0.0, grid[first], xtol=xtol)
    return direction * root


def mode_interval(modes: AffineModes, mode: int, step: float = 0.005, reach: float = 5.0,
                  xtol: float = 1e-9, stride: int = 8) -> tuple[float, float]:
    """Largest ``(delta_lo, delta_hi)`` around 0 on which mode ``mode`` is Schur stable.

    Parameters
    ----------
    modes : AffineModes
    mode : int
        Mode index (0: switch open, 1: switch closed for the endoscope loop).
    step : float
        Scan step (a stability window narrower than it could be missed).
    reach : float
        Largest ``|delta|`` scanned; ``+-inf`` is returned if stable up to it.
    xtol : float
        Accuracy of the crossing.
    stride : int
        The scan looks at every ``stride``-th grid point first (module docstring); 1 looks at
        every point in turn.

    Raises
    ------
    ValueError
        If the mode is unstable at ``delta = 0``.
    """
    step = check_positive(step, "step")
    reach = check_positive(reach, "reach")
    stride = check_int(stride, "stride", minimum=1)
    if not 0 <= mode < modes.n_modes:
        raise ValueError(f"mode must be in [0, {modes.n_modes - 1}], got {mode!r}")
    f = lambda d: spectral_radius_at(modes, mode, d) - 1.0  # noqa: E731
    f0 = f(0.0)
    if f0 >= 0:
        raise ValueError(f"mode {mode} is not stable at delta = 0 (spectral radius {f0 + 1:.6f})")
    return first_crossing(f, -1.0, step, reach, xtol, stride), first_crossing(f, 1.0, step, reach, xtol, stride)


def mode_intervals(modes: AffineModes, **kwargs) -> list[tuple[float, float]]:
    """:func:`mode_interval` of every mode; their intersection is necessary for any certificate."""
    return [mode_interval(modes, m, **kwargs) for m in range(modes.n_modes)]
