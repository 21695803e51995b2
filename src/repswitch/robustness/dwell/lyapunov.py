"""Is the loop stable under the dwell times of the real switching law, for one constant ``delta``
or for every ``delta`` varying in an interval?  (Beyond §III-B.)

The quadratic test (16) and the switched test of Daafouz et al. prove stability under *arbitrary*
switching.  The switching law of :mod:`repswitch.switching` closes the switch for at least ``N``
samples; the tests here certify the loop for exactly the signals such a rule can produce, by a
graph Lyapunov function (:mod:`repswitch.robustness.dwell.graphs`, conditions (D1)).

* :class:`FrozenDwellTest` — (D1) at one *constant* gain error ``delta`` (the Jacobian error is a
  constant of the set-up), the words' products computed as matrices at that ``delta``.  Since
  ``M_w`` is a polynomial of degree ``|w|`` in ``delta``, a frozen certificate proves that one
  ``delta`` only; :mod:`repswitch.robustness.dwell.continuation` extends it to intervals.
* :class:`TimeVaryingDwellTest` — every ``delta`` sequence in ``[delta_min, delta_max]`` (the
  polytope of §III-B with the dwell constraint): the clock graph
  (:func:`~repswitch.robustness.dwell.graphs.clock_graph`), whose single-step conditions are convex
  in ``delta`` and are imposed at both vertices.

For a constant ``delta`` both realisations of the gain error (plant input or output) are similar
(the state ``x_p -> (1 + delta) x_p`` of the plant maps one onto the other in both modes), so a
frozen certificate of one is one of the other, and a constant ``delta`` certified in either is
stable in both.

Acceptance
----------
Every certificate is re-checked by :func:`~repswitch.robustness.certificate.recheck`
(``eigvalsh``) on the conditions rebuilt from the mode matrices, and accepted only above
``max(margin, MIN_MARGIN, rounding floor)``, the floor (:func:`rounding_floor`) being
``4 n eps (||P_i|| + ||M||^2 ||P_j||)`` relative to the mean eigenvalue.  A margin within that
floor is re-checked once more with the conditions formed in ``longdouble``
(:mod:`repswitch.robustness.dwell.extended`, a floor about 2000 times smaller that also bounds the
words' own rounding).  The matched outer bounds (admissible destabilising cycles) are in
:mod:`repswitch.robustness.bounds.falsify`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..._validate import check_int, check_positive
from ...closedloop import spectral_radius
from ..certificate import (
    CERTIFIED, INCONCLUSIVE, MIN_MARGIN, NOT_CERTIFIED, SPECTRAL_TOL, LyapunovResult, check_margin,
    mean_eigenvalue, prepared_modes, recheck)
from ..linalg import sym
from ..polytope import AffineModes, check_interval
from .barrier import solve_graph
from .extended import GAIN, extended_margin
from .graphs import DwellGraph, check_graph, clock_graph, default_graphs, gc_graph, gc_nodes
from .interior import interior_fits, solve_graph_interior
from .lazy import solve_lazy

__all__ = ["DWELL_MARGIN", "INTERIOR_FAILURES", "DwellResult", "Powers", "rounding_floor", "FrozenDwellTest",
           "TimeVaryingDwellTest"]

#: Normalised margin of a dwell certificate (smaller than the quadratic tests' 1e-6: the words
#: contract per cycle, and near the boundary the certificates are ill-conditioned; the rounding
#: floor of :func:`rounding_floor` is enforced on top).
DWELL_MARGIN = 1e-9

#: Consecutive interior-point solves without a certificate after which a test stops trying it.
INTERIOR_FAILURES = 2

@dataclass
class DwellResult(LyapunovResult):
    """A :class:`~repswitch.robustness.certificate.LyapunovResult` that also names the graph of its certificate."""

    graph: DwellGraph | None = None


class Powers:
    """Cached powers ``A_m^k`` of the modes at one ``delta``, and the products ``M_w`` of words.

    Parameters
    ----------
    mats : sequence of (n, n) arrays
        The mode matrices ``A_m`` (e.g. ``modes.at(delta)``).

    ``powers(m, k)`` is ``A_m^k`` (computed once, by repeated products); :meth:`word` is ``M_w``.
    """

    def __init__(self, mats):
        self.mats = mats
        self.cache = {(m, 0): np.eye(mats[0].shape[0]) for m in range(len(mats))}

    def __call__(self, m, k):
        if (m, k) not in self.cache:
            j = max(kk for mm, kk in self.cache if mm == m and kk <= k)
            X = self.cache[m, j]
            for i in range(j + 1, k + 1):
                X = self.mats[m] @ X
                self.cache[m, i] = X
        return self.cache[m, k]

    def word(self, runs):
        """``M_w`` of the word ``runs`` (``(mode, length)`` applied in order, the first rightmost)."""
        M = np.eye(self.mats[0].shape[0])
        for m, k in runs:
            M = self(m, k) @ M
        return M


def rounding_floor(Ps, conditions) -> float:
    """A normalised margin that rounding in forming and re-checking the conditions could reach.

    ``4 n eps (||P_i||_2 + ||M||_2^2 ||P_j||_2)`` over the mean eigenvalue of the certificate, the
    largest over the conditions (forward error of ``P_i - M' P_j M`` plus ``eigvalsh``'s backward
    error): a certificate is accepted only above it.
    """
    Ps = [np.asarray(P, dtype=float) for P in Ps]
    n = Ps[0].shape[0]
    scale = mean_eigenvalue(Ps)
    norms = [np.linalg.norm(P, 2) for P in Ps]
    worst = max(norms)
    for i, M, j in conditions:
        worst = max(worst, norms[i] + np.linalg.norm(M, 2) ** 2 * norms[j])
    return float(4.0 * n * np.finfo(float).eps * worst / scale) if scale > 0 else np.inf


def _stable(mats) -> tuple[bool, float]:
    rho = max(spectral_radius(A) for A in mats)
    return rho < 1.0 - SPECTRAL_TOL, rho


class FrozenDwellTest:
    """Dwell-time certificate (D1) at one constant ``delta`` (module docstring).

    Parameters
    ----------
    modes : AffineModes
        The two switch modes ``A_1(delta)`` (open), ``A_2(delta)`` (closed).
    dwell : int
        Minimum length of a closed run (``N`` for the default switching law).
    form : {"auto", "gc", "runs"}
        Graphs tried in order (:func:`default_graphs`); with several, a certificate of an earlier
        graph is accepted only if its margin reaches ``accept`` (small margins give small pieces).
    margin : float
        Normalised margin the re-checked certificate must reach (also above the rounding floor).
    scale : bool
        Work in the coordinates of the nominal loop's Lyapunov scaling.
    warm_start : bool
        Start each solve from the last certificate of the same graph (continuations in ``delta``),
        with the barrier just below its margin there (``warm`` of :func:`~repswitch.robustness.dwell.barrier.solve_graph`).
    max_newton : int
        Newton steps of the barrier solver (:func:`~repswitch.robustness.dwell.barrier.solve_graph`): the
        bound on the work of each graph's solve.  Near the boundary of the certified set a solve that
        does not reach the margin takes all of them and the call answers *inconclusive*; a count, not a
        time budget, so the verdict is the same on every machine (``deadline`` of :meth:`__call__` is
        the time budget of a lazy graph).
    polish : int
        Newton steps after the margin is reached (larger margins, larger pieces).
    accept : float
        Margin at which an earlier graph's certificate is accepted without trying the next.
    graphs : sequence of DwellGraph, optional
        The graphs to try instead of ``form``'s (e.g. a smaller :func:`runs_graph`); each must cover
        every signal of the law with this dwell (:func:`~repswitch.robustness.dwell.graphs.check_graph`,
        checked here: a ``ValueError`` with a signal it misses otherwise).
    interior : bool
        Where the barrier solve of a graph does not certify and the problem is small enough
        (:func:`~repswitch.robustness.dwell.interior.interior_fits`: the gc graph up to ``N = 26``), solve it again by
        interior point (:func:`~repswitch.robustness.dwell.interior.solve_graph_interior`), which
        is more accurate near the boundary of the certified set; its certificate or checked dual
        bound is judged like the barrier's.  After :data:`INTERIOR_FAILURES` consecutive
        interior-point solves without a certificate the test stops trying it (a continuation
        moving outward has then reached what the graph can certify).

    Calling the test (:meth:`__call__`) with a ``delta`` returns a :class:`DwellResult`.
    """

    def __init__(self, modes: AffineModes, dwell: int, form: str = "auto", margin: float = DWELL_MARGIN,
                 scale: bool = True, warm_start: bool = True, max_newton: int = 60, polish: int = 6,
                 accept: float = 1e-2, graphs=None, interior: bool = False):
        if not isinstance(modes, AffineModes) or modes.n_modes != 2:
            raise ValueError("modes must be an AffineModes with two switch modes (open, closed)")
        self.margin = check_margin(margin)
        self.modes, self.scaling = prepared_modes(modes, scale)
        self.dwell = check_int(dwell, "dwell", minimum=1)
        self.graphs = default_graphs(self.dwell, self.modes.n, form) if graphs is None else tuple(graphs)
        if not self.graphs or any(not isinstance(g, DwellGraph) or g.dwell != self.dwell for g in self.graphs):
            raise ValueError(f"graphs must be DwellGraph objects of dwell {self.dwell}")
        for g in self.graphs:   # a certificate on a graph that misses a signal of the law would not be one
            check_graph(g, self.dwell)
        self.warm_start = bool(warm_start)
        self.max_newton = check_int(max_newton, "max_newton", minimum=1)
        self.polish = check_int(polish, "polish", minimum=0)
        self.accept = check_positive(accept, "accept")
        self.interior = bool(interior)
        self.interior_failures = 0  # consecutive interior-point solves without a certificate
        self.last = {}  # graph form -> last certified node matrices
        self.active = {}  # lazy graph form -> the edges its last certificate was solved for
        self.solver = "dwell-" + "+".join(g.form for g in self.graphs) + "/barrier" + ("+interior" if interior else "")

    def conditions(self, delta: float, graph: DwellGraph | None = None):
        """The ``(i, M_w(delta), j)`` triples of ``graph`` (default: the last one), in the test's coordinates."""
        graph = self.graphs[-1] if graph is None else graph
        pw = Powers(self.modes.at(delta))
        return [(e.source, pw.word(e.runs), e.target) for e in graph.edges]

    def _starts(self, graph, mats, previous):
        if self.warm_start and graph.form in self.last:
            return self.last[graph.form]
        if graph.form == "gc":
            return None
        if previous is not None and previous.graph is not None and previous.graph.form == "gc" and previous.P:
            Po, Pc = previous.P          # a gc certificate is a runs or cycles certificate (module docstring)
        else:
            pw = Powers(mats)
            sol = solve_graph([(e.source, pw.word(e.runs), e.target) for e in gc_graph(self.dwell).edges], 2,
                              self.modes.n, target=self.margin, max_newton=self.max_newton)
            Po, Pc = sol.P
        return gc_nodes((Po, Pc), graph)

    def __call__(self, delta: float, starts=None, interior: bool = True, deadline: float | None = None,
                 near: bool = True) -> DwellResult:
        """Certify the dwell-constrained loop at the constant gain error ``delta``.

        ``starts``: node matrices of the first graph to start its solve from (in the test's
        coordinates, e.g. :meth:`seed` of a common quadratic certificate), instead of the last
        certificate or a fresh start; if they are a certificate, the solve starts near them
        (``warm`` of :func:`~repswitch.robustness.dwell.barrier.solve_graph`).  ``interior=False``: the barrier method
        only for this call (where the test's ``interior`` would try interior point).  ``deadline``: a
        ``time.perf_counter()`` value after which a lazy graph's constraint generation stops
        (undecided, :func:`~repswitch.robustness.dwell.lazy.solve_lazy`).  ``near=False``: the barrier starts one unit
        below the last certificate's margin instead of just below it (a solve that recentres)."""
        lo, hi = check_interval(delta, delta)
        start = time.perf_counter()
        mats = self.modes.at(lo)
        ok, rho = _stable(mats)
        if not ok:
            return DwellResult(NOT_CERTIFIED, self.margin, None, None, self.solver, "unstable_mode", [],
                               time.perf_counter() - start, (lo, hi),
                               f"a frozen mode is unstable or marginal at delta = {lo:g} (spectral radius "
                               f"{rho:.12g}): a run that never ends grows, nothing can be certified", 0,
                               signed_margin=-1.0)
        result = None
        for k, graph in enumerate(self.graphs):
            pw = Powers(mats)
            first = starts if k == 0 and starts is not None else self._starts(graph, mats, result)
            if graph.params.get("lazy"):  # checked on every edge by the solver (lazygraph)
                sol = solve_lazy(graph.edges, pw.word, graph.K, self.modes.n, max(self.margin, MIN_MARGIN),
                                 starts=first, active=self.active.get(graph.form) if self.warm_start else None,
                                 max_newton=self.max_newton, warm=k == 0 and starts is not None, deadline=deadline)
                if sol.status == "certified":
                    self.active[graph.form] = sol.active
                result = self._verdict(sol, None, graph, (lo, hi), time.perf_counter() - start)
            else:
                conds = [(e.source, pw.word(e.runs), e.target) for e in graph.edges]
                continuing = near and starts is None and self.warm_start and graph.form in self.last
                sol = solve_graph(conds, graph.K, self.modes.n, starts=first,
                                  target=self.margin, max_newton=self.max_newton, polish=self.polish,
                                  warm=(k == 0 and starts is not None) or continuing)
                result = self._verdict(sol, conds, graph, (lo, hi), time.perf_counter() - start, mats=mats)
            if (not result.certified and self.interior and interior and self.interior_failures < INTERIOR_FAILURES
                    and not graph.params.get("lazy") and interior_fits(graph.K, self.modes.n, len(conds))):
                ip = self._verdict(solve_graph_interior(conds, graph.K, self.modes.n), conds, graph, (lo, hi),
                                   time.perf_counter() - start, "interior", mats=mats)
                self.interior_failures = 0 if ip.certified else self.interior_failures + 1
                if ip.certified or ip.verdict == NOT_CERTIFIED:
                    result = ip
            last = k == len(self.graphs) - 1
            if result.certified and (last or result.checked_margin >= self.accept):
                break
        return result

    def seed(self, P) -> list:
        """The node matrices of the first graph given by one matrix ``P`` (the modes' coordinates).

        A common quadratic Lyapunov function of both modes at a ``delta`` (``P - A_m' P A_m > 0``,
        e.g. a certificate of (16) whose interval contains it) satisfies every condition (D1) of
        any graph with ``P`` at every node: each word is a product of steps that contract in the
        ``P``-norm.  Returned in the test's coordinates (``S^-T P S^-1``), for ``starts``.
        """
        Sinv = np.linalg.inv(self.scaling)
        P = np.asarray(P, dtype=float)
        Pz = Sinv.T @ sym(P) @ Sinv
        return [Pz] * self.graphs[0].K

    def _verdict(self, sol, conds, graph, interval, seconds, method="barrier", mats=None) -> DwellResult:
        """``conds=None``: ``sol`` is a :class:`~repswitch.robustness.dwell.lazy.LazySolution`, checked on every edge.  A
        margin within the double-precision floor is checked again with the conditions formed in
        ``longdouble`` from the mode matrices ``mats`` (:func:`~repswitch.robustness.dwell.extended.extended_margin`)."""
        check = "eigvalsh"
        if conds is None:
            checked, floor, conds, method = sol.margin, max(self.margin, MIN_MARGIN, sol.floor), graph.edges, "lazy"
        else:
            checked = recheck(sol.P, conds)
            floor = max(self.margin, MIN_MARGIN, rounding_floor(sol.P, conds))
            if -floor < checked < floor and mats is not None and GAIN > 1.0:
                checked, low = extended_margin(sol.P, mats, graph.edges)
                floor, check = max(self.margin, MIN_MARGIN, low), "eigvalsh, conditions formed in longdouble"
        name = f"dwell-{graph.form}/{method}"
        if checked >= floor:
            if self.warm_start:
                self.last[graph.form] = [np.array(P) for P in sol.P]
            return DwellResult(CERTIFIED, self.margin, sol.margin, checked, name, "optimal", list(sol.P), seconds,
                               interval, f"dwell certificate ({graph.form}, {len(conds)} conditions) re-checked "
                               f"by {check}: margin {checked:.3g} >= floor {floor:.2g}", sol.iterations,
                               sol.dual_bound, signed_margin=checked, graph=graph)
        if sol.dual_bound < self.margin:
            return DwellResult(NOT_CERTIFIED, self.margin, sol.margin, checked, name, "infeasible", list(sol.P),
                               seconds, interval, f"dual certificate: no {graph.form} dwell function reaches "
                               f"margin {self.margin:g} (bound {sol.dual_bound:.3g})", sol.iterations,
                               sol.dual_bound, signed_margin=min(checked, 0.0), graph=graph)
        return DwellResult(INCONCLUSIVE, self.margin, sol.margin, checked, name, sol.status, list(sol.P), seconds,
                           interval, f"no certificate found (re-checked by {check}: margin {checked:.3g} < floor "
                           f"{floor:.2g}, {sol.status}): undecided", sol.iterations, sol.dual_bound,
                           signed_margin=min(checked, 0.0), graph=graph)


class TimeVaryingDwellTest:
    """Dwell-time test for a ``delta`` varying arbitrarily in ``[delta_min, delta_max]`` (the polytope case).

    Clock-dependent Lyapunov function (:func:`clock_graph`): one matrix for the open mode and
    one per sample of the closed run up to the dwell, ``P_i - A_m(delta)' P_j A_m(delta) > 0`` for
    every single-step edge at both vertices ``delta_min``, ``delta_max`` (convex in ``delta``,
    so it holds on the whole interval, for every sequence ``delta_k``); with every ``P_{c,k}``
    equal it is the switched test of Daafouz et al. (arbitrary switching), which is where the
    solver starts from (so it certifies at least what that test certifies, up to the solver's
    budget); re-checked by :func:`~repswitch.robustness.certificate.recheck` on the vertex matrices.  ``dwell + 1``
    matrices: meant for small ``N`` (``N = 15``: 16 matrices of order 40).  Same interface as the
    quadratic tests, so :func:`~repswitch.robustness.maps.search.search_interval` finds the largest interval along the
    paper's path.

    Parameters
    ----------
    modes : AffineModes
    dwell : int
    margin : float
    scale : bool
    max_newton, polish : int
        Barrier solver budget (:func:`~repswitch.robustness.dwell.barrier.solve_graph`).
    """

    def __init__(self, modes: AffineModes, dwell: int, margin: float = DWELL_MARGIN, scale: bool = True,
                 max_newton: int = 80, polish: int = 0):
        if not isinstance(modes, AffineModes) or modes.n_modes != 2:
            raise ValueError("modes must be an AffineModes with two switch modes (open, closed)")
        self.margin = check_margin(margin)
        self.modes, self.scaling = prepared_modes(modes, scale)
        self.dwell = check_int(dwell, "dwell", minimum=1)
        self.graph = clock_graph(self.dwell)
        self.max_newton = check_int(max_newton, "max_newton", minimum=1)
        self.polish = check_int(polish, "polish", minimum=0)
        self.solver = "dwell-tv-clock/barrier"
        self._last = None

    def _switched_start(self, lo, hi):
        """Start: the switched (Daafouz et al.) certificate ``P_1, P_2`` at the vertices, as
        ``P_o = P_1``, ``P_{c,k} = P_2`` (a clock certificate whenever it is one)."""
        n = self.modes.n
        A1, A2 = self.modes.at(0.5 * (lo + hi))
        X = [scipy.linalg.solve_discrete_lyapunov(A.T, np.eye(n)) for A in (A1, A2)]
        ends = (lo,) if lo == hi else (lo, hi)
        sw = [(i, self.modes.at(d)[i], j) for d in ends for i in (0, 1) for j in (0, 1)]
        sol = solve_graph(sw, 2, n, starts=X, precondition=True, target=self.margin, max_newton=self.max_newton,
                          polish=4)
        P1, P2 = sol.P
        return [P1] + [P2] * self.dwell

    def conditions(self, delta_min: float, delta_max: float):
        """Every single-step edge at both vertices, as ``(i, A, j)``."""
        ends = (delta_min,) if delta_min == delta_max else (delta_min, delta_max)
        out = []
        for d in ends:
            mats = self.modes.at(d)
            out += [(e.source, mats[e.runs[0][0]], e.target) for e in self.graph.edges]
        return out

    def __call__(self, delta_min: float, delta_max: float) -> DwellResult:
        lo, hi = check_interval(delta_min, delta_max)
        start = time.perf_counter()
        for d in (lo, hi):
            ok, rho = _stable(self.modes.at(d))
            if not ok:
                return DwellResult(NOT_CERTIFIED, self.margin, None, None, self.solver, "unstable_mode", [],
                                   time.perf_counter() - start, (lo, hi),
                                   f"a frozen mode is unstable at delta = {d:g} (spectral radius {rho:.12g})", 0,
                                   signed_margin=-1.0, graph=self.graph)
        conds = self.conditions(lo, hi)
        starts = self._last if self._last is not None else self._switched_start(lo, hi)
        sol = solve_graph(conds, self.graph.K, self.modes.n, starts=starts, precondition=False,
                          target=self.margin, max_newton=self.max_newton, polish=self.polish)
        checked = recheck(sol.P, conds)
        floor = max(self.margin, MIN_MARGIN, rounding_floor(sol.P, conds))
        seconds = time.perf_counter() - start
        if checked >= floor:
            self._last = [np.array(P) for P in sol.P]
            return DwellResult(CERTIFIED, self.margin, sol.margin, checked, self.solver, "optimal", list(sol.P),
                               seconds, (lo, hi), f"clock-dependent certificate ({self.graph.K} matrices, "
                               f"{len(conds)} vertex conditions) re-checked by eigvalsh: margin {checked:.3g}",
                               sol.iterations, sol.dual_bound, signed_margin=checked, graph=self.graph)
        verdict = NOT_CERTIFIED if sol.dual_bound < self.margin else INCONCLUSIVE
        return DwellResult(verdict, self.margin, sol.margin, checked, self.solver,
                           "infeasible" if verdict == NOT_CERTIFIED else sol.status, list(sol.P), seconds, (lo, hi),
                           f"no clock-dependent certificate (re-checked margin {checked:.3g} < floor {floor:.2g}; "
                           f"dual bound {sol.dual_bound:.3g})", sol.iterations, sol.dual_bound,
                           signed_margin=min(checked, 0.0), graph=self.graph)
