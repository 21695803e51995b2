"""How far beyond a certified interval is every *constant* ``delta`` still certified?  One-sided walks.

A frozen dwell certificate (:class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`) proves
one ``delta``; the quadratic test (16) proves one interval around 0.  The three walkers here
extend ``[0, certified]`` on one side (``side = -1`` or ``+1``) towards a ``limit`` (e.g. a
spectral or destabilising bound), each by intervals that it proves in its own way, and return a
:class:`ConstantInterval` (``bound``: every constant ``delta`` between 0 and it is certified):

* :func:`constant_interval` — each piece ``[c - h, c + h]`` by one frozen certificate and its
  chain of single steps (:func:`piece_margin`): every ``delta`` sequence inside the piece;
* :func:`quadratic_pieces` — each piece by (16) on it, in either realisation of the gain error:
  every ``delta`` sequence inside the piece, for arbitrary switching;
* :func:`path_interval` — each interval between two frozen certificates with interpolated
  matrices (:mod:`repswitch.robustness.dwell.path`): every constant ``delta``, each with its own
  matrices.

None of them covers a ``delta`` jumping between pieces; the union of the pieces is certified for
every *constant* ``delta`` (for a constant ``delta`` the realisations of the gain error are
similar, :mod:`repswitch.robustness.dwell.lyapunov`).  Each walker grows the certified set by a
piece that starts inside it, doubles its step after a success (up to the largest) and halves it
after a failure, and stops at the limit, when the step falls below the smallest, or when its
``budget`` of seconds is spent.

Pieces of a frozen certificate (derivation)
-------------------------------------------
A piece ``[c - h, c + h]`` is certified by replacing each word of the graph by a chain of single
steps (one matrix after each step) built backward from ``P_j``::

    Q_L = P_j,   Q_{k-1} = A' Q_k A + h |A_d' Q_k A + A' Q_k A_d| + h^2 A_d' Q_k A_d + eps_k I

with ``A = A_m(c)``, ``A_d = dA_m/ddelta`` and ``|S|`` the matrix absolute value.  For every
``delta = c + s`` with ``|s| <= h``,
``A(delta)' Q A(delta) = A'QA + s S + s^2 A_d'QA_d <= Q_{k-1} - eps_k I`` (because ``s S <= h|S|``),
so ``P_i - Q_0 > 0`` (checked by ``eigvalsh``) proves ``P_i - M' P_j M > 0`` for every product of
single steps with ``delta_k`` in the piece: the piece is certified for a *time-varying* ``delta``
inside it (and hence for every constant one).  ``eps_k`` bounds the rounding of the chain.
:func:`constant_interval` covers the side by such pieces, each centre's frozen certificate
warm-started from the last one.

Pieces of (16)
--------------
(16) certifies an interval with *one* Lyapunov matrix for both switch modes and every ``delta``
in it (arbitrary switching, hence every signal of the switching law).  A constant gain error needs
no matrix common to all ``delta``: :func:`quadratic_pieces` certifies short pieces ``[a, b]``
beyond the interval of (16), each by (16) on its own (its own ``P``, re-checked by ``eigvalsh`` on
its four vertex LMIs, accepted above the dwell tests' rounding floor), in either realisation of
the gain error, the one of the last certified piece first.

Paths of frozen certificates
----------------------------
:func:`path_interval` solves frozen certificates at steps along the side, each warm-started from
the last, and proves each interval between two of them with the interpolated matrices
(:func:`~repswitch.robustness.dwell.path.cover_segment`): every constant ``delta`` of it has its
own certificate ``P(delta)``, which is not limited by the piece width a fixed set of matrices
allows near the boundary of the certified set.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..._validate import check_positive
from ..certificate import MIN_MARGIN, mean_eigenvalue, normalised_margin
from ..linalg import low_rank, sym
from ..polytope import AffineModes
from .graphs import DwellGraph
from .lyapunov import FrozenDwellTest, rounding_floor
from .path import cover_segment

__all__ = ["INTERIOR_HALF_WIDTH", "ConstantInterval", "piece_margin", "constant_interval", "QuadraticPieces",
           "quadratic_floor", "quadratic_pieces", "PathCover", "path_interval"]

#: Largest piece half-width at which :func:`constant_interval` lets a frozen test use interior
#: point: a new certificate for a wider piece is sought far out, where the barrier method does as
#: well, and a failure there would count towards
#: :data:`~repswitch.robustness.dwell.lyapunov.INTERIOR_FAILURES` (making the outcome depend on
#: where the continuation started).
INTERIOR_HALF_WIDTH = 1e-3


@dataclass
class ConstantInterval:
    """Result of a walker on one side of ``delta = 0`` (module docstring).

    Attributes
    ----------
    bound : float
        Every constant ``delta`` between 0 and ``bound`` is certified.
    frozen_bound : float
        The outermost ``delta`` with a frozen certificate (a point, not an interval).
    pieces : list of (float, float)
        The certified pieces: ``(center, h)`` for ``[center - h, center + h]``
        (:func:`constant_interval`, :func:`quadratic_pieces`) or ``(delta_a, delta_b)``
        (:func:`path_interval`).
    solves : int
        Frozen solves (tests of (16) for :func:`quadratic_pieces`).
    seconds : float
    stop : str
        Why the walk stopped.
    """

    bound: float
    frozen_bound: float
    pieces: list = field(default_factory=list, repr=False)
    solves: int = 0
    seconds: float = 0.0
    stop: str = ""


def _walk_args(side, limit, begun: float, name: str, budget) -> tuple[float, float, float, float | None]:
    """The checked ``side`` (``-1.0`` or ``1.0``), ``limit > 0``, start ``begun`` in ``[0, limit]``
    (the parameter ``name``) and ``budget`` (``None`` or ``> 0`` s) of a walker."""
    if side not in (-1, 1, -1.0, 1.0):
        raise ValueError(f"side must be -1 or +1, got {side!r}")
    limit = check_positive(limit, "limit")
    begun = float(begun)
    if not (np.isfinite(begun) and 0.0 <= begun <= limit):
        raise ValueError(f"{name} must be in [0, limit = {limit:g}], got {begun!r}")
    return float(side), limit, begun, None if budget is None else check_positive(budget, "budget")


def _spent(budget: float | None, start: float) -> str:
    """Why a walk with ``budget`` seconds from ``start`` (``time.perf_counter()``) stops now, or ``""``."""
    if budget is not None and time.perf_counter() - start > budget:
        return f"time budget of {budget:g} s spent"
    return ""


def _abs_sym_low_rank(Cm, U):
    """``|C U' + U C'|`` for ``n x r`` matrices (rank ``<= 2 r``), by a ``2r x 2r`` eigenproblem."""
    W = np.hstack([Cm, U])
    Qw, R = np.linalg.qr(W)
    r = Cm.shape[1]
    J = np.block([[np.zeros((r, r)), np.eye(r)], [np.eye(r), np.zeros((r, r))]])
    lam, V = np.linalg.eigh(R @ J @ R.T)
    X = Qw @ V
    return (X * np.abs(lam)) @ X.T


def piece_margin(modes: AffineModes, graph: DwellGraph, Ps, center: float, h: float) -> tuple[float, float]:
    """Re-checked margin of the chain certificate of the piece ``[center - h, center + h]``.

    Builds, for every edge of ``graph``, the backward chain of the module docstring from the node
    matrices ``Ps`` (a certificate in the coordinates of ``modes``).

    Parameters
    ----------
    modes : AffineModes
        The modes in the certificate's coordinates (e.g. ``FrozenDwellTest.modes``).
    graph : DwellGraph
    Ps : sequence of (n, n) arrays
        Node matrices of ``graph``.
    center : float
    h : float, >= 0
        Half-width of the piece.

    Returns
    -------
    margin : float
        :func:`~repswitch.robustness.certificate.normalised_margin` of the ``P_k`` and every
        ``P_i - Q_0``.
    floor : float
        The rounding floor on the same scale (at least ``MIN_MARGIN``).  The piece is certified for
        every sequence of ``delta`` in it iff ``margin >= floor`` (and the test's margin).
    """
    h = float(h)
    if not h >= 0:
        raise ValueError(f"h must be >= 0, got {h!r}")
    n = modes.n
    A = modes.at(center)
    lr = [low_rank(D) for D in modes.Ad]
    Ps = [sym(np.asarray(P)) for P in Ps]
    scale = mean_eigenvalue(Ps)
    eps = np.finfo(float).eps
    normA = [np.linalg.norm(a, 2) for a in A]
    normD = [np.linalg.norm(B, 2) * np.linalg.norm(Cm, 2) if B.shape[1] else 0.0 for B, Cm in lr]
    memo = {}

    def step(Q, m):
        Am = A[m]
        B, Cm = lr[m]
        Q2 = Am.T @ Q @ Am
        if B.shape[1]:
            U = Am.T @ (Q @ B)                      # S = Cm U' + U Cm'  (A_d = B Cm')
            Q2 = Q2 + h * _abs_sym_low_rank(Cm, U) + h * h * (Cm @ (B.T @ Q @ B) @ Cm.T)
        bound = 8.0 * n * eps * (normA[m] + h * normD[m]) ** 2 * np.linalg.norm(Q, 2)  # rounding of the step
        return sym(Q2) + bound * np.eye(n)

    def chain(j, runs):
        """``Q`` after the word ``runs`` (applied in order) backward from ``P_j``; memoised on suffixes.

        A loop over the samples from the last one back (no recursion: a word may be a thousand samples)."""
        suffixes, rest = [], ()
        for m, k in reversed(runs):       # the suffixes of the word, shortest first
            suffixes += [((m, i),) + rest for i in range(1, k + 1)]
            rest = ((m, k),) + rest
        Q = Ps[j]
        for suffix in suffixes:
            key = (j, suffix)
            if key not in memo:
                memo[key] = step(Q, suffix[0][0])
            Q = memo[key]
        return Q

    Qs = [chain(e.target, tuple(e.runs)) for e in graph.edges]
    floor = 0.0
    for e, Q in zip(graph.edges, Qs):
        floor = max(floor, 4.0 * n * eps * (np.linalg.norm(Ps[e.source], 2) + np.linalg.norm(Q, 2)))
    margin = normalised_margin(Ps, (Ps[e.source] - Q for e, Q in zip(graph.edges, Qs)))
    return margin, max(floor / scale, MIN_MARGIN)


def _piece_ok(test, cert, c, h) -> bool:
    m, floor = piece_margin(test.modes, cert.graph, cert.P, c, h)
    return m >= max(floor, test.margin)


def constant_interval(test: FrozenDwellTest, side: float, limit: float, h0: float = 0.02, h_min: float = 1e-4,
                      budget: float | None = None, progress=None, certified: float = 0.0,
                      seed=None) -> ConstantInterval:
    """Certify every constant ``delta`` from 0 towards ``side * limit`` by pieces of frozen certificates.

    The certified set ``[0, covered]`` grows by pieces ``[c - h, c + h]`` with ``c - h <= covered``
    (:func:`piece_margin`): first with the last certificate (its chain at the new centre), else
    with a new frozen certificate at ``c`` (warm-started from the last one; interior point only for
    pieces up to :data:`INTERIOR_HALF_WIDTH`); a failed piece halves ``h``.

    Parameters
    ----------
    test : FrozenDwellTest
    side : {-1, +1}
        Direction.
    limit : float
        ``|delta|`` beyond which nothing is tried (e.g. a spectral or destabilising bound).
    h0 : float
        Largest piece half-width.
    h_min : float
        Smallest piece half-width: the walk stops when no piece of this size extends the
        certified set (the certificates' own margins vanish near the boundary).
    budget : float, optional
        Seconds after which the walk stops (what is certified so far is returned).
    progress : callable, optional
        Called with a line of text after each certified piece.
    certified : float, in ``[0, limit]``
        ``|delta|`` up to which this side is already certified for arbitrary switching (e.g. by
        the quadratic test (16), in either realisation of the gain error: for a constant
        ``delta`` they are similar), hence for the law's signals: the pieces start there, from a
        frozen certificate at ``side * certified``.
    seed : list of arrays, optional
        Node matrices (the test's coordinates, :meth:`FrozenDwellTest.seed`) to start that
        frozen solve from, e.g. the certificate of (16) that certified this side (the nominal
        loop's certificate is a poor start far from 0).

    Returns
    -------
    ConstantInterval
    """
    side, limit, certified, budget = _walk_args(side, limit, certified, "certified", budget)
    h0 = check_positive(h0, "h0")
    h_min = check_positive(h_min, "h_min")
    start = time.perf_counter()
    r = test(0.0)
    solves, pieces, frozen_bound, covered = 1, [], 0.0, certified
    if not r.certified:
        return ConstantInterval(0.0, 0.0, [], solves, time.perf_counter() - start, f"nominal: {r.message}")
    if certified > 0.0:  # continue from a frozen certificate at the end of the certified part
        edge = test(side * certified, starts=seed)
        solves += 1
        if edge.certified:
            r, frozen_bound = edge, certified
    cert, h, fresh = r, h0, True
    stop = "limit reached"
    while covered < limit:
        spent = _spent(budget, start)
        if spent:
            stop = spent
            break
        c = covered + h if pieces or covered > 0.0 else 0.0  # the first piece from 0 is centred on the nominal loop
        if _piece_ok(test, cert, side * c, h):
            covered = c + h
            pieces.append((side * c, h))
            if progress is not None:
                progress(f"  [constant {'+' if side > 0 else '-'}] certified up to {side * covered:+.4f} "
                         f"(piece {h:.2e}, {solves} solves, {time.perf_counter() - start:.1f} s)")
            h, fresh = min(2.0 * h, h0), False
            continue
        if not fresh:  # a new certificate at the centre, warm-started from the last one
            r = test(side * c, interior=h <= INTERIOR_HALF_WIDTH)
            solves += 1
            if r.certified:
                cert, fresh = r, True
                frozen_bound = max(frozen_bound, c)
                continue
        h *= 0.5
        fresh = False
        if h < h_min:
            stop = (f"no piece of half-width >= {h_min:g} extends [0, {side * covered:+.4f}]"
                    + ("" if r.certified else f" (frozen test at {side * c:+.4f}: {r.verdict})"))
            break
    return ConstantInterval(side * min(covered, limit), side * max(frozen_bound, min(covered, limit)), pieces,
                            solves, time.perf_counter() - start, stop)


@dataclass
class QuadraticPieces(ConstantInterval):
    """:class:`ConstantInterval` of :func:`quadratic_pieces` (``frozen_bound`` = ``bound``).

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


def quadratic_floor(test, P, lo: float, hi: float) -> float:
    """:func:`~repswitch.robustness.dwell.lyapunov.rounding_floor` of a certificate ``P`` of (16) on ``[lo, hi]``.

    Parameters
    ----------
    test : MultiplierTest
        The test that returned ``P`` (``P`` in its coordinates, ``test.modes``).
    P : (n, n) array
    lo, hi : float

    Returns
    -------
    float
        The floor over the four vertex conditions ``P - A' P A``.
    """
    return rounding_floor([P], [(0, A, 0) for d in (lo, hi) for A in test.modes.at(d)])


def quadratic_pieces(tests: dict, side: float, start: float, limit: float, h0: float = 0.02,
                     h_min: float = 1e-4, budget: float | None = None, progress=None, record=None) -> QuadraticPieces:
    """Extend the certified set ``[0, start]`` (one side) towards ``side * limit`` by pieces of (16).

    Each step tests ``[covered, covered + 2 h]`` (signed by ``side``); a certified piece extends
    the set and doubles ``h`` (up to ``h0``), a failed one halves it, down to ``h_min``.

    Parameters
    ----------
    tests : dict of str -> MultiplierTest
        Tests of (16) on the loops of the realisations of the gain error (similar for a
        constant ``delta``), tried in order (the one of the last certified piece first).  A
        piece is accepted at the test's margin and above the rounding floor of its certificate
        (:func:`quadratic_floor`): the dwell tests' rule, so that a row of
        :mod:`repswitch.robustness.maps.dwell` accepts all its certificates alike.
    side : {-1, +1}
    start : float, in ``[0, limit]``
        ``|delta|`` up to which the side is already certified (e.g. :func:`~repswitch.robustness.maps.dwell.quadratic_sides`).
    limit : float
        ``|delta|`` beyond which nothing is tried (a mode's spectral bound).
    h0, h_min : float
        Largest and smallest half-width of a piece.
    budget : float, optional
        Seconds after which no new piece is tried.
    progress : callable, optional
        Called with a line of text after each certified piece.
    record : callable, optional
        Called as ``record(name, delta_min, delta_max, P)`` with each accepted piece: the key of
        its test in ``tests`` and its certificate of (16), ``P`` in that test's coordinates.

    Returns
    -------
    QuadraticPieces
    """
    if not tests:
        raise ValueError("tests must name at least one test of (16)")
    side, limit, start, budget = _walk_args(side, limit, start, "start", budget)
    h0 = check_positive(h0, "h0")
    h_min = check_positive(h_min, "h_min")
    t0 = time.perf_counter()
    order, covered, h = list(tests), start, h0
    pieces, by, seed, solves, stop = [], [], None, 0, "limit reached"
    while covered < limit:
        spent = _spent(budget, t0)
        if spent:
            stop = spent
            break
        outer = min(covered + 2.0 * h, limit)
        lo, hi = sorted((side * covered, side * outer))
        won = None
        for name in order:
            r = tests[name](lo, hi)
            solves += 1
            if r.certified and r.checked_margin >= quadratic_floor(tests[name], r.P[0], lo, hi):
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
        if record is not None:
            record(won, lo, hi, r.P[0])
        seed = (won, test.scaling.T @ r.P[0] @ test.scaling)
        order = [won] + [k for k in order if k != won]
        if progress is not None:
            progress(f"  [(16) pieces {'+' if side > 0 else '-'}] certified up to {side * covered:+.4f} "
                     f"([{lo:+.4f}, {hi:+.4f}], {won}, {solves} tests, {time.perf_counter() - t0:.1f} s)")
        h = min(2.0 * h, h0)
    bound = side * covered
    return QuadraticPieces(bound, bound, pieces, solves, time.perf_counter() - t0, stop, by, seed)


@dataclass
class PathCover(ConstantInterval):
    """:class:`ConstantInterval` of :func:`path_interval`: ``pieces`` are the interpolation
    intervals ``(delta_a, delta_b)`` (each ``delta`` its own certificate).

    Attributes
    ----------
    segments : int
        Segments checked by :func:`~repswitch.robustness.dwell.path.cover_segment`.
    margins : list of float
        Per interval, the smallest accepted normalised bound.
    """

    segments: int = 0
    margins: list = field(default_factory=list, repr=False)


def path_interval(test: FrozenDwellTest, side: float, limit: float, certified: float, step: float = 1e-3,
                  step_min: float = 1.25e-4, s_min: float = 1e-6, budget: float | None = None, progress=None,
                  seed=None, record=None) -> PathCover:
    """Extend ``[0, side * certified]`` (already certified for every constant ``delta``) towards
    ``side * limit`` by interpolation intervals between frozen certificates (module docstring).

    Frozen certificates of the test's graph (one graph: ``test.graphs[-1]``) at steps of at most
    ``step`` (halved when a solve or a cover fails, down to ``step_min``; doubled back after a
    success), each warm-started from the last; each interval between two is proved by
    :func:`~repswitch.robustness.dwell.path.cover_segment` with segments down to ``s_min``.

    Parameters
    ----------
    test : FrozenDwellTest
    side : {-1, +1}
    limit : float
        ``|delta|`` beyond which nothing is tried.
    certified : float, in ``[0, limit]``
        ``|delta|`` up to which the side is certified; the first frozen certificate is solved there.
    step, step_min : float
        Largest and smallest distance between consecutive frozen certificates.
    s_min : float
        Smallest half-width of a segment of :func:`~repswitch.robustness.dwell.path.cover_segment`.
    budget : float, optional
        Seconds, checked before each step; it also ends a frozen solve's constraint generation
        (``deadline`` of :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest`).
    progress : callable, optional
        Called with a line of text after each certified interval.
    seed : list of arrays, optional
        Node matrices to start the first frozen solve from (:meth:`FrozenDwellTest.seed`).
    record : callable, optional
        Called as ``record(delta_a, P_a, delta_b, P_b)`` with each accepted interval: its ends and
        the node matrices of the frozen certificates there (lists of arrays, the test's coordinates).

    Returns
    -------
    PathCover
        ``bound`` (every constant ``delta`` between 0 and it is certified), ``frozen_bound``,
        ``pieces`` = the intervals ``(delta_a, delta_b)``.
    """
    side, limit, certified, budget = _walk_args(side, limit, certified, "certified", budget)
    step = check_positive(step, "step")
    step_min = check_positive(step_min, "step_min")
    s_min = check_positive(s_min, "s_min")
    if step_min > step:
        raise ValueError(f"step_min must be <= step = {step:g}, got {step_min:g}")
    start = time.perf_counter()
    deadline = None if budget is None else start + budget  # also ends a frozen solve's constraint generation
    edges = test.graphs[-1].edges
    r = test(side * certified, starts=seed, deadline=deadline)
    solves, pieces, margins, segments = 1, [], [], 0
    if r.certified and seed is not None:
        # from a seed (e.g. a certificate of (16)) the solve stays near the seed, and the next one does
        # not interpolate with it; solved once more from its own certificate along the barrier's path
        # from far inside, the start interpolates with its neighbours
        again = test(side * certified, deadline=deadline, near=False)
        solves += 1
        if again.certified:
            r = again
    covered, frozen = certified, certified
    if not r.certified:
        return PathCover(side * covered, side * frozen, [], solves, time.perf_counter() - start,
                         f"no frozen certificate at the start {side * certified:+.4f}: {r.message}")
    Pa, h, stop = list(r.P), step, "limit reached"
    while covered < limit:
        spent = _spent(budget, start)
        if spent:
            stop = spent
            break
        c = min(covered + h, limit)
        b = test(side * c, deadline=deadline)
        solves += 1
        ok = False
        if b.certified:
            frozen = max(frozen, c)
            ok, k, worst = cover_segment(test.modes, edges, Pa, b.P, side * covered, side * c, test.margin, s_min)
            segments += k
        if ok:
            if record is not None:
                record(side * covered, Pa, side * c, list(b.P))
            pieces.append((side * covered, side * c))
            margins.append(worst)
            covered, Pa, h = c, list(b.P), min(2.0 * h, step)
            if progress is not None:
                progress(f"  [path {'+' if side > 0 else '-'}] certified up to {side * covered:+.4f} (step {h:.2e}, "
                         f"{solves} solves, {segments} segments, {time.perf_counter() - start:.1f} s)")
            continue
        h *= 0.5
        if h < step_min:
            stop = (f"no interval of length >= {step_min:g} extends [0, {side * covered:+.4f}] "
                    + (f"(frozen test at {side * c:+.4f}: {b.verdict})" if not b.certified else
                       "(its frozen certificates do not interpolate)"))
            break
    return PathCover(side * covered, side * frozen, pieces, solves, time.perf_counter() - start, stop,
                     segments, margins)
