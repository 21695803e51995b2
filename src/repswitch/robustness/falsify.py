"""Falsification: switching sequences that destabilise the loop for a constant ``delta``.

A periodic switching sequence ``sigma`` of length ``L`` with
``rho(A_sigma_L ... A_sigma_1)^(1/L) > 1`` makes the state grow without bound, so the loop
is *not* stable under arbitrary switching at that ``delta`` (whatever any Lyapunov test
says), and ``max_sigma rho(prod)^(1/L)`` is a lower bound on the joint spectral radius.
This gives outer (upper) bounds on the interval of §III-B for arbitrary switching; the
gap to the certified interval of (16) shows how conservative the quadratic test is.

Sequences tried: every word over the modes up to ``max_length`` (exhaustive), and the
dwell-time words ``A_1^a A_2^b`` (``a`` samples open, ``b`` closed, up to ``max_dwell``),
which include the switching law's pattern (switch closed for one period ``N``).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .._validate import check_int, check_positive
from .polytope import AffineModes

__all__ = ["Destabiliser", "worst_sequence", "falsification_interval", "GROWTH_TOL"]

#: Growth per sample that counts as destabilising: ``rho^(1/L) > 1 + GROWTH_TOL``.
GROWTH_TOL = 1e-9


@dataclass
class Destabiliser:
    """The worst switching sequence found at one ``delta``.

    Attributes
    ----------
    delta : float
    growth : float
        ``rho(product)^(1/L)``; ``> 1`` means destabilising.
    sequence : tuple of int
        Mode indices (0-based) in the order applied.
    """

    delta: float
    growth: float
    sequence: tuple

    @property
    def destabilising(self) -> bool:
        """Growth above 1 beyond rounding (``1 + 1e-9``): a marginal mode is not counted."""
        return self.growth > 1.0 + GROWTH_TOL


def _rho(M) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def worst_sequence(modes: AffineModes, delta: float, max_length: int = 6, max_dwell: int = 30,
                   dwell_step: int = 1) -> Destabiliser:
    """Largest ``rho(product)^(1/L)`` over the sequences of the module docstring at ``delta``.

    Dwell times ``a, b`` run over ``1, 1 + dwell_step, ...`` up to ``max_dwell``.
    """
    max_length = check_int(max_length, "max_length", minimum=1)
    max_dwell = check_int(max_dwell, "max_dwell", minimum=1)
    dwell_step = check_int(dwell_step, "dwell_step", minimum=1)
    A = modes.at(delta)
    best = Destabiliser(delta, -np.inf, ())
    products = {(): np.eye(modes.n)}
    for L in range(1, max_length + 1):
        layer = {}
        for word, M in products.items():
            if len(word) != L - 1:
                continue
            for m in range(modes.n_modes):
                layer[word + (m,)] = A[m] @ M
        products.update(layer)
        for word, M in layer.items():
            g = _rho(M) ** (1.0 / L)
            if g > best.growth:
                best = Destabiliser(delta, g, word)
    if modes.n_modes == 2:
        powers = [[np.eye(modes.n)], [np.eye(modes.n)]]
        for m in (0, 1):
            for _ in range(max_dwell):
                powers[m].append(A[m] @ powers[m][-1])
        for a, b in itertools.product(range(1, max_dwell + 1, dwell_step), repeat=2):
            g = _rho(powers[1][b] @ powers[0][a]) ** (1.0 / (a + b))
            if g > best.growth:
                best = Destabiliser(delta, g, (0,) * a + (1,) * b)
    return best


def falsification_interval(modes: AffineModes, step: float = 0.01, reach: float = 1.5, **kwargs):
    """Smallest ``|delta|`` on each side of 0 with a destabilising sequence (outer bounds).

    Returns
    -------
    (Destabiliser or None, Destabiliser or None)
        The first destabilising ``delta`` found scanning down from 0 and up from 0 in steps
        of ``step`` up to ``reach``; ``None`` if none was found.
    """
    step = check_positive(step, "step")
    reach = check_positive(reach, "reach")
    found = []
    for direction in (-1.0, 1.0):
        hit = None
        for k in range(1, int(round(reach / step)) + 1):
            w = worst_sequence(modes, direction * k * step, **kwargs)
            if w.destabilising:
                hit = w
                break
        found.append(hit)
    return tuple(found)
