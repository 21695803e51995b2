"""Exact per-mode stability intervals from the spectral radius (a necessary condition).

For a constant ``delta`` and a frozen switch, mode ``i`` is stable iff
``rho(A_i(delta)) < 1``.  The interval around ``delta = 0`` on which this holds bounds every
Lyapunov certificate of §III-B from outside: no test (16), switched or vertex-dependent, can
certify beyond it.  The crossings ``rho = 1`` are located by an outward scan and refined by
Brent's method on the continuous function ``rho(A_i(delta)) - 1``.
"""
from __future__ import annotations

import numpy as np
import scipy.optimize

from .._validate import check_positive
from ..closedloop import spectral_radius
from .polytope import AffineModes

__all__ = ["spectral_radius_at", "mode_interval", "mode_intervals"]


def spectral_radius_at(modes: AffineModes, mode: int, delta: float) -> float:
    """``rho(A_mode(delta))``."""
    return spectral_radius(modes.at(delta)[mode])


def _crossing(f, direction, step, reach, xtol):
    s_prev = 0.0
    s = step
    while s <= reach + 1e-12:
        if f(direction * s) >= 0.0:
            root = scipy.optimize.brentq(lambda u: f(direction * u), s_prev, s, xtol=xtol)
            return direction * root
        s_prev, s = s, s + step
    return direction * np.inf


def mode_interval(modes: AffineModes, mode: int, step: float = 0.005, reach: float = 5.0,
                  xtol: float = 1e-9) -> tuple[float, float]:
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

    Raises
    ------
    ValueError
        If the mode is unstable at ``delta = 0``.
    """
    step = check_positive(step, "step")
    reach = check_positive(reach, "reach")
    if not 0 <= mode < modes.n_modes:
        raise ValueError(f"mode must be in [0, {modes.n_modes - 1}], got {mode!r}")
    f = lambda d: spectral_radius_at(modes, mode, d) - 1.0  # noqa: E731
    if f(0.0) >= 0:
        raise ValueError(f"mode {mode} is not stable at delta = 0 (spectral radius {f(0.0) + 1:.6f})")
    return _crossing(f, -1.0, step, reach, xtol), _crossing(f, 1.0, step, reach, xtol)


def mode_intervals(modes: AffineModes, **kwargs) -> list[tuple[float, float]]:
    """:func:`mode_interval` of every mode; their intersection is necessary for any certificate."""
    return [mode_interval(modes, m, **kwargs) for m in range(modes.n_modes)]
