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

*Restricted to the switching law* (:func:`dwell_worst_sequence`, :func:`dwell_falsification_bound`):
only signals the law can produce are tried, i.e. closed runs of at least ``dwell`` samples
(``N`` for the default rule, see :mod:`repswitch.robustness.dwell.graphs`) and open runs of at least one: the periodic
cycles ``A_2^b A_1^a`` with ``a >= 1``, ``b >= dwell`` (short runs exhaustively, long runs on a
geometric grid, the grid's best cycle then moved to a local maximum of the growth over all run
lengths: on the lower side of ``delta`` the destabilising cycles are long, e.g. 91 samples open
and 102 closed at ``N = 15``, ``delta = -0.9653``), and the frozen modes (a run that never ends).  Each is a
signal of the law's class, so ``rho(A_2^b A_1^a)^(1 / (a + b)) > 1`` proves that no dwell-time
certificate exists at that constant ``delta``: these are the outer bounds matched with
:mod:`repswitch.robustness.dwell.lyapunov`.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..._validate import check_int, check_positive
from ...closedloop import spectral_radius
from ..polytope import AffineModes

__all__ = ["Destabiliser", "worst_sequence", "falsification_interval", "GROWTH_TOL", "dwell_lengths",
           "dwell_worst_sequence", "dwell_falsification_bound"]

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
            g = spectral_radius(M) ** (1.0 / L)
            if g > best.growth:
                best = Destabiliser(delta, g, word)
    if modes.n_modes == 2:
        powers = [[np.eye(modes.n)], [np.eye(modes.n)]]
        for m in (0, 1):
            for _ in range(max_dwell):
                powers[m].append(A[m] @ powers[m][-1])
        for a, b in itertools.product(range(1, max_dwell + 1, dwell_step), repeat=2):
            g = spectral_radius(powers[1][b] @ powers[0][a]) ** (1.0 / (a + b))
            if g > best.growth:
                best = Destabiliser(delta, g, (0,) * a + (1,) * b)
    return best


def falsification_interval(modes: AffineModes, step: float = 0.01, reach: float = 1.5,
                           certified: tuple[float, float] = (0.0, 0.0), **kwargs):
    """Smallest ``|delta|`` on each side of 0 with a destabilising sequence (outer bounds).

    Parameters
    ----------
    certified : (float, float)
        An interval ``[delta_min, delta_max]`` containing 0 already certified for arbitrary
        switching (e.g. by (16)): no sequence destabilises inside it, so the grid points in it
        are skipped (the result is the same as scanning them, found sooner).

    Returns
    -------
    (Destabiliser or None, Destabiliser or None)
        The first destabilising ``delta`` found scanning down from 0 and up from 0 on the grid
        ``k step`` up to ``reach``; ``None`` if none was found.
    """
    step = check_positive(step, "step")
    reach = check_positive(reach, "reach")
    lo, hi = (float(v) for v in certified)
    if not (lo <= 0.0 <= hi):
        raise ValueError(f"certified must be an interval (delta_min, delta_max) containing 0, got {certified!r}")
    found = []
    for direction, inside in ((-1.0, -lo), (1.0, hi)):
        hit = None
        for k in range(int(inside / step) + 1, int(round(reach / step)) + 1):
            w = worst_sequence(modes, direction * k * step, **kwargs)
            if w.destabilising:
                hit = w
                break
        found.append(hit)
    return tuple(found)


def dwell_lengths(short: int, longest: int, ratio: float = 1.25) -> list[int]:
    """``1 .. short`` then a geometric grid up to ``longest`` (run lengths beyond the minimum)."""
    short = check_int(short, "short", minimum=1)
    longest = check_int(longest, "longest", minimum=short)
    out = list(range(1, short + 1))
    x = float(short)
    while True:
        x *= ratio
        k = int(round(x))
        if k > longest:
            break
        if k > out[-1]:
            out.append(k)
    return out


def _default_grids(modes: AffineModes, dwell: int):
    """Open lengths ``a`` and closed lengths ``b`` tried: denser for small loops (``eigvals`` costs ``n^3``)."""
    if modes.n <= 80:
        opens = dwell_lengths(12, 30 * dwell + 100)
        extra = dwell_lengths(13, 30 * dwell + 100)
    else:
        opens = dwell_lengths(6, 6 * dwell, 1.5)
        extra = dwell_lengths(7, 6 * dwell, 1.5)
    return opens, [dwell + e - 1 for e in extra]


def _refine_cycle(A1, A2, dwell: int, a: int, b: int, growth: float) -> tuple[int, int, float]:
    """Integer pattern search from the cycle ``(a, b)`` for a larger growth ``rho(A_2^b A_1^a)^(1/(a+b))``.

    Steps ``(+-sa, 0), (0, +-sb), (+-sa, +-sb)`` from ``sa = max(1, a // 8)``, ``sb = max(1, b // 8)``,
    moving to the best improving neighbour and halving the steps when none improves, down to 1: the
    geometric grid's best cycle is moved to a local maximum of the growth on the lattice
    ``a >= 1``, ``b >= dwell`` (the growth is smooth in ``a``, ``b`` for long runs).
    """
    powers = {}

    def power(m, A, k):
        if (m, k) not in powers:
            powers[m, k] = np.linalg.matrix_power(A, k)
        return powers[m, k]

    def g(x, y):
        return spectral_radius(power(1, A2, y) @ power(0, A1, x)) ** (1.0 / (x + y))

    sa, sb = max(1, a // 8), max(1, b // 8)
    while True:
        moves = [(a + i * sa, b + j * sb) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j]
        cands = [(g(x, y), x, y) for x, y in moves if x >= 1 and y >= dwell]
        best = max(cands) if cands else (-np.inf, a, b)
        if best[0] > growth:
            growth, a, b = best
        elif sa == sb == 1:
            return a, b, growth
        else:
            sa, sb = max(1, sa // 2), max(1, sb // 2)


def dwell_worst_sequence(modes: AffineModes, delta: float, dwell: int, open_lengths=None,
                         closed_lengths=None, refine: bool = True) -> Destabiliser:
    """Largest growth over the signals of the switching law at a constant ``delta`` (module docstring).

    Parameters
    ----------
    modes : AffineModes
        Two modes: open (index 0) and closed (index 1).
    delta : float
    dwell : int
        Minimum closed run (``N`` for the default law).
    open_lengths, closed_lengths : sequences of int, optional
        The run lengths ``a >= 1`` and ``b >= dwell`` of the cycles ``A_2^b A_1^a`` tried
        (default: exhaustive short runs and a geometric grid of long ones).
    refine : bool
        Move the grid's best cycle to a local maximum of the growth over all integer run
        lengths (:func:`_refine_cycle`): between the grid's lengths lie cycles that grow faster
        (at ``N = 15``, ``delta = -0.9655`` the grid's best is (89, 111), growth below 1, a
        neighbouring cycle grows).  The cycle returned is still a signal of the law.

    Returns
    -------
    Destabiliser
        The cycle (or frozen mode, as a one-letter sequence) of largest growth
        ``rho^(1 / length)``.
    """
    dwell = check_int(dwell, "dwell", minimum=1)
    if modes.n_modes != 2:
        raise ValueError("modes must have two switch modes (open, closed)")
    opens, closeds = _default_grids(modes, dwell)
    opens = sorted({check_int(a, "open length", minimum=1) for a in (open_lengths or opens)})
    closeds = sorted({check_int(b, "closed length", minimum=dwell) for b in (closed_lengths or closeds)})
    A1, A2 = modes.at(delta)
    best = Destabiliser(delta, -np.inf, ())
    for m, A in enumerate((A1, A2)):  # a run that never ends
        g = spectral_radius(A)
        if g > best.growth:
            best = Destabiliser(delta, g, (m,))
    P1, X, k = {}, np.eye(modes.n), 0
    for a in opens:
        while k < a:
            X, k = A1 @ X, k + 1
        P1[a] = X
    X, k = np.eye(modes.n), 0
    for b in closeds:
        while k < b:
            X, k = A2 @ X, k + 1
        for a in opens:
            g = spectral_radius(X @ P1[a]) ** (1.0 / (a + b))
            if g > best.growth:
                best = Destabiliser(delta, g, (0,) * a + (1,) * b)
    if refine and len(best.sequence) > 1:
        a, b, g = _refine_cycle(A1, A2, dwell, best.sequence.count(0), best.sequence.count(1), best.growth)
        best = Destabiliser(delta, g, (0,) * a + (1,) * b)
    return best


def dwell_falsification_bound(modes: AffineModes, dwell: int, side: float, step: float = 0.02, tol: float = 0.001,
                              reach: float = 1.5, start: float = 0.0, **kwargs):
    """Smallest ``|delta|`` on one side with a destabilising signal of the switching law.

    Scans ``|delta| = start + step, start + 2 step, ...`` up to ``reach`` and bisects the first
    bracket to ``tol``.  ``start`` may be a certified bound (no destabilising signal exists
    below it).  A destabilising window narrower than ``step`` can be missed (at ``N = 15`` the
    lower one is ``[-1, -0.9653]``: at ``delta = -1`` the plant gain vanishes and the loop is
    marginal).

    Returns
    -------
    Destabiliser or None
        The destabilising signal at the reported bound (``delta`` is the bound), or ``None`` if
        none was found up to ``reach``.
    """
    if side not in (-1, 1, -1.0, 1.0):
        raise ValueError(f"side must be -1 or +1, got {side!r}")
    step = check_positive(step, "step")
    tol = check_positive(tol, "tol")
    reach = check_positive(reach, "reach")
    lo, hit = abs(float(start)), None
    x = lo
    while x < reach:
        x = min(x + step, reach)
        w = dwell_worst_sequence(modes, side * x, dwell, **kwargs)
        if w.destabilising:
            hit = w
            break
        lo = x
    if hit is None:
        return None
    hi = x
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        w = dwell_worst_sequence(modes, side * mid, dwell, **kwargs)
        if w.destabilising:
            hi, hit = mid, w
        else:
            lo = mid
    return hit
