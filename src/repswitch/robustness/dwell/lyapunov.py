"""Stability of the switched loop under the dwell times of the real switching law (beyond §III-B).

The quadratic test (16) and the switched test of Daafouz et al. prove stability under *arbitrary*
switching.  The switching law of :mod:`repswitch.switching` cannot switch arbitrarily; this module
certifies the loop for exactly the switching signals a rule can produce.

Dwell constraints of the rules the package offers
-------------------------------------------------
Mode 1 = switch open (Fig. 9), mode 2 = closed (Fig. 10), one sample = one step
``x+ = A_mode x``.

* :class:`~repswitch.switching.SwitchingLaw` with ``hold="period"`` (the default): every upward
  crossing of ``sigma`` by ``|S|`` closes the switch for ``N`` samples; a crossing while closed
  re-arms it for ``N`` more.  Closed runs therefore last **at least N samples** (any length
  ``>= N``, unbounded with repeated crossings); an open run lasts **at least one sample** (the
  switch can close again one sample after opening); the first run may be of either mode (a
  path of a graph below may start at any node).  This is the
  constraint certified here, with ``dwell = N``.
* ``SwitchingLaw(hold="level")`` (closed while ``|S| > sigma``): no dwell time in either mode,
  i.e. arbitrary switching: the quadratic and switched tests (:mod:`repswitch.robustness.quadratic.kyp`, :mod:`repswitch.robustness.quadratic.firstorder`)
  apply, and ``dwell = 1`` here is the same set of signals.
* :class:`~repswitch.switching.FixedMode`: no switching; stability is the spectral radius of one
  mode (:mod:`repswitch.robustness.bounds.spectral`).
* :class:`~repswitch.predictive.eventswitch.EventSwitch` (predictive scheme, another closed loop,
  :mod:`repswitch.predictive.closedloop`): closed runs of at least ``hold + 1`` and at most
  ``max_closed`` samples unless cut at ``max_closed``, open runs of at least one sample; a
  maximum dwell is not modelled here (dropping it only enlarges the set of signals, so a
  certificate with ``dwell = min(hold + 1, max_closed)`` remains valid).

Signals with closed runs ``>= d`` include those with closed runs ``>= d'`` for ``d' >= d``: a
certificate for dwell ``d`` holds for every longer dwell.

Formulation (derivation)
------------------------
A signal is a sequence of *cycles* ``(a, b)``: an open run of ``a >= 1`` samples, then a closed
run of ``b >= dwell`` samples, with state map ``Pi_ab = A_2^b A_1^a``; the last run may never end.
A *graph Lyapunov function* assigns a matrix ``P_k`` to nodes of a graph whose edges
``(i, w, j)`` carry words ``w`` (runs ``(mode, length)`` applied in order) with product ``M_w``;
the conditions are

    ``P_i - M_w' P_j M_w > 0``  for every edge.                                        (D1)

If every admissible signal is a path of the graph (a concatenation of edge words), ``V`` at the
start of each word decreases strictly along it, so the state decays geometrically (finitely many
words, each contracting; within a word the state is bounded).  Three graphs are provided:

* ``form="gc"`` — Geromel and Colaneri (Int. J. Control 79(7), 2006) for discrete time, one
  matrix per mode: ``P_o - A_1' P_o A_1 > 0``, ``P_o - A_1' P_c A_1 > 0`` (open, any length;
  the last open sample leads into the closed node), ``P_c - A_2' P_c A_2 > 0`` (closed beyond the
  dwell), ``P_c - (A_2^dwell)' P_o A_2^dwell > 0`` (the last ``dwell`` closed samples lead back to
  the open node).  Four conditions, two matrices.
* ``form="runs"`` — less conservative: the function at the start of an open run knows the class
  of the cycle that starts (a *future-dependent* path-complete graph; letting it depend on the
  past instead was measured to be no better than ``gc`` here), and long runs are handled by
  *chunks* instead of single steps.  Nodes ``oS`` (an open run of at most ``am`` samples
  starts), ``oL`` (a longer one starts), ``To`` (inside a long open run), ``Tc`` (inside a long
  closed run); edges (``d = dwell``)::

      oS -> oS, oL : A_2^b A_1^a           a in [1, am],  b in [d, d + bm)
      oS -> Tc     : A_2^bm A_1^a          a in [1, am]   (closed run >= d + bm)
      Tc -> Tc     : A_2^cc                               (cc more closed samples)
      Tc -> oS, oL : A_2^r                 r in [d, d + cc) (the run ends)
      oL -> To     : A_1^(am + 1 - f)
      To -> To     : A_1^co
      To -> oS, oL : A_2^b A_1^r           r in [f, f + co),  b in [d, d + bm)
      To -> Tc     : A_2^bm A_1^r          r in [f, f + co)

  An open run of length ``a > am`` is ``(am + 1 - f) + q co + r`` with ``r in [f, f + co)``, a
  closed run ``b >= d + bm`` is ``bm + q cc + r`` with ``r in [d, d + cc)``: every admissible
  signal is a path.  A ``gc`` certificate gives a ``runs`` certificate (``oS = oL = To = P_o``,
  ``Tc = P_c``), which is where the ``runs`` solve starts.
* ``form="cycles"`` — the *cycle-boundary* function: one matrix ``P`` at the start of every
  cycle, which only has to decrease over each whole cycle, ``P - Pi_ab' P Pi_ab > 0``, not at
  each sample inside it (the gc and runs graphs ask for a decrease along every run or chunk).
  It is the runs graph with ``oS = oL`` (nodes ``c``, ``To``, ``Tc``) and long ``am``, ``bm``
  (:func:`cycles_graph`): thousands of edges, solved by constraint generation and checked on
  every edge (:mod:`repswitch.robustness.dwell.lazy`).  A gc certificate is one too (``c = To = P_o``, ``Tc = P_c``).

(D1) with a frozen ``delta`` is the *constant* gain-error case (the Jacobian error is a
constant of the set-up), the products being computed as matrices.  Since ``M_w`` is a
polynomial of degree ``|w|`` in ``delta``, a frozen certificate proves nothing about its
neighbours; a *piece* ``[c - h, c + h]`` is certified by replacing each word by a chain of
single steps (one matrix after each step) built backward from ``P_j``::

    Q_L = P_j,   Q_{k-1} = A' Q_k A + h |A_d' Q_k A + A' Q_k A_d| + h^2 A_d' Q_k A_d + eps_k I

with ``A = A_m(c)``, ``A_d = dA_m/ddelta`` and ``|S|`` the matrix absolute value.  For every
``delta = c + s`` with ``|s| <= h``,
``A(delta)' Q A(delta) = A'QA + s S + s^2 A_d'QA_d <= Q_{k-1} - eps_k I`` (because ``s S <= h|S|``),
so ``P_i - Q_0 > 0`` (checked by ``eigvalsh``) proves ``P_i - M' P_j M > 0`` for every product of
single steps with ``delta_k`` in the piece: the piece is certified for a *time-varying* ``delta``
inside it (and hence for every constant one).  ``eps_k`` bounds the rounding of the chain.
:func:`constant_interval` covers ``[0, delta]`` on each side by such pieces (continuation: each
centre's frozen certificate is warm-started from the last one).

*Time-varying* ``delta`` in ``[delta_min, delta_max]`` (the polytope of §III-B with the dwell
constraint), :class:`TimeVaryingDwellTest`: a chain over a whole interval is too loose, so the
words are split into single steps from the start (:func:`clock_graph`): a clock-dependent
Lyapunov function ``P_o`` (open), ``P_{c,1} .. P_{c,d}`` (``k``-th sample of the closed run, the
last one for every sample from ``d`` on), with ``P_o > A_1'P_o A_1``, ``P_o > A_1'P_{c,1}A_1``,
``P_{c,k} > A_2'P_{c,k+1}A_2``, ``P_{c,d} > A_2'P_{c,d}A_2``, ``P_{c,d} > A_2'P_o A_2`` at both
vertices (each condition is convex in ``delta``): the discrete-time clock-dependent form of
Geromel and Colaneri's dwell-time conditions (as in Briat, Automatica 2014), ``d + 1`` matrices.

Which result covers which case: a frozen certificate (D1) — that one constant ``delta``; a
piece and :func:`constant_interval` — every ``delta`` sequence inside each piece, hence every
constant ``delta`` of the union (not a ``delta`` jumping between pieces); an interval between two
frozen certificates with interpolated matrices (:mod:`repswitch.robustness.dwell.path`) — every constant ``delta`` in
it, each with its own matrices, and no varying ``delta``; the clock certificate — every
``delta`` sequence in ``[delta_min, delta_max]``.  For a constant ``delta`` both
realisations of the gain error (plant input or output) are similar (the state
``x_p -> (1 + delta) x_p`` of the plant maps one onto the other in both modes), so a frozen
certificate of one is one of the other, and a constant ``delta`` certified in either is stable
in both.  A piece is not realisation-free (it also covers a ``delta`` varying inside it), and
the pieces reach further in one: at ``N = 15``, ``C = 4`` (gc graph, ``h_min = 1e-3``, from
the bounds of (16)) the lower side reaches -0.8925 in the input realisation and -0.8025 in the
output one.

Every certificate is re-checked by :func:`~repswitch.robustness.certificate.recheck`
(``eigvalsh``) on the conditions rebuilt from the mode matrices, and accepted only above
``max(margin, MIN_MARGIN, rounding floor)``, the floor being ``4 n eps (||P_i|| + ||M||^2 ||P_j||)``
relative to the mean eigenvalue.  A margin within that floor is re-checked once more with the
conditions formed in ``longdouble`` (:mod:`repswitch.robustness.dwell.extended`, a floor about 2000 times smaller that also
bounds the words' own rounding): at ``N = 125``, ``C = 4``, ``delta = -0.8936`` (gc graph, seeded by
(16)) the margin 7.05e-8 lies under the double floor 2.4e-7 and above the extended one, 1.1e-10.
The matched outer bounds (admissible destabilising cycles) are in :mod:`repswitch.robustness.bounds.falsify`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..._validate import check_choice, check_int, check_positive
from ...closedloop import spectral_radius
from ..certificate import (
    CERTIFIED, INCONCLUSIVE, MIN_MARGIN, NOT_CERTIFIED, SPECTRAL_TOL, LyapunovResult, check_margin,
    prepared_modes, recheck)
from .extended import GAIN, extended_margin
from .interior import interior_fits, solve_graph_interior
from .barrier import solve_graph
from .lazy import solve_lazy
from ..polytope import AffineModes, check_interval

__all__ = ["FORMS", "SEQUENCES", "DWELL_MARGIN", "INTERIOR_FAILURES", "INTERIOR_HALF_WIDTH", "Edge", "DwellGraph",
           "DwellResult", "gc_graph", "runs_graph", "cycles_graph", "clock_graph", "default_graphs", "gc_nodes",
           "rounding_floor",
           "FrozenDwellTest", "piece_margin", "TimeVaryingDwellTest", "constant_interval", "ConstantInterval"]

FORMS = ("gc", "runs", "cycles")

#: Forms that name a sequence of graphs (:func:`default_graphs`).
SEQUENCES = ("auto", "auto+cycles")

#: Normalised margin of a dwell certificate (smaller than the quadratic tests' 1e-6: the words
#: contract per cycle, and near the boundary the certificates are ill-conditioned; the rounding
#: floor of :func:`rounding_floor` is enforced on top).
DWELL_MARGIN = 1e-9

#: Consecutive interior-point solves without a certificate after which a test stops trying it.
INTERIOR_FAILURES = 2

#: Largest piece half-width at which :func:`constant_interval` lets a frozen test use interior
#: point: a new certificate for a wider piece is sought far out, where the barrier method does as
#: well, and a failure there would count towards :data:`INTERIOR_FAILURES` (which then depended on
#: where the continuation started: from -0.9307 instead of -0.9305 at ``N = 15`` the gc phase
#: gave interior point up at -0.9311 instead of reaching -0.9356).
INTERIOR_HALF_WIDTH = 1e-3


@dataclass(frozen=True)
class Edge:
    """Edge ``source -> target`` of a graph Lyapunov function; ``runs`` = ((mode, length), ...) in order."""

    source: int
    runs: tuple
    target: int

    @property
    def length(self) -> int:
        return sum(k for _, k in self.runs)


@dataclass(frozen=True)
class DwellGraph:
    """Nodes and edges of a dwell-time Lyapunov function (module docstring)."""

    form: str
    dwell: int
    nodes: tuple
    edges: tuple
    params: dict = field(default_factory=dict)

    @property
    def K(self) -> int:
        return len(self.nodes)


def gc_graph(dwell: int) -> DwellGraph:
    """Geromel-Colaneri: ``P_o``, ``P_c`` and four conditions (module docstring)."""
    d = check_int(dwell, "dwell", minimum=1)
    edges = (Edge(0, ((0, 1),), 0), Edge(0, ((0, 1),), 1), Edge(1, ((1, 1),), 1), Edge(1, ((1, d),), 0))
    return DwellGraph("gc", d, ("open", "closed"), edges, {})


def _chunked_edges(d: int, am: int, bm: int, co: int, cc: int, f: int, starts: tuple, To: int, Tc: int) -> list:
    """Edges of the graphs with chunked tails (module docstring): ``starts`` are the nodes at which
    a cycle starts (the first for a short open run next, the last for a long one), ``To``, ``Tc``
    the nodes inside a long open and a long closed run."""
    oS, oL = starts[0], starts[-1]
    E = []
    for a in range(1, am + 1):
        for b in range(d, d + bm):
            E += [Edge(oS, ((0, a), (1, b)), s) for s in starts]
        E.append(Edge(oS, ((0, a), (1, bm)), Tc))
    E.append(Edge(Tc, ((1, cc),), Tc))
    for r in range(d, d + cc):
        E += [Edge(Tc, ((1, r),), s) for s in starts]
    E.append(Edge(oL, ((0, am + 1 - f),), To))
    E.append(Edge(To, ((0, co),), To))
    for r in range(f, f + co):
        for b in range(d, d + bm):
            E += [Edge(To, ((0, r), (1, b)), s) for s in starts]
        E.append(Edge(To, ((0, r), (1, bm)), Tc))
    return E


def _chunk_params(dwell, am, bm, co, cc, f) -> tuple[int, dict]:
    """The checked dwell and run-length parameters of a graph with chunked tails."""
    d = check_int(dwell, "dwell", minimum=1)
    p = {"am": check_int(am, "am", minimum=1), "bm": check_int(bm, "bm", minimum=1),
         "co": check_int(co, "co", minimum=1), "cc": check_int(cc, "cc", minimum=1), "f": check_int(f, "f", minimum=1)}
    if p["f"] > p["am"]:
        raise ValueError(f"f must be in [1, am] = [1, {p['am']}], got {p['f']}")
    return d, p


def runs_graph(dwell: int, am: int = 6, bm: int = 4, co: int = 12, cc: int = 4, f: int = 4) -> DwellGraph:
    """The future-dependent graph with chunked tails (module docstring, ``form="runs"``).

    The defaults (173 edges) were tuned at ``N = 15``, ``C = 4``: they certify up to
    ``delta = 0.468``, against a destabilising signal from 0.4742.
    """
    d, p = _chunk_params(dwell, am, bm, co, cc, f)
    E = _chunked_edges(d, **p, starts=(0, 1), To=2, Tc=3)
    return DwellGraph("runs", d, ("open, short run next", "open, long run next", "long open run",
                                  "long closed run"), tuple(E), p)


def cycles_graph(dwell: int, am: int = 60, bm: int = 60, co: int = 20, cc: int = 20, f: int = 10) -> DwellGraph:
    """The cycle-boundary graph (module docstring, ``form="cycles"``): one matrix ``P`` at the start
    of every cycle ``(a, b)`` with ``a <= am``, ``b < dwell + bm`` (each cycle one edge, ``P`` only
    has to decrease over the whole cycle), chunked tails for longer runs.

    About ``am bm`` edges (4 903 with the defaults), far too many to solve at once: solved by
    constraint generation (:mod:`repswitch.robustness.dwell.lazy`) and checked on every edge.  The defaults were
    measured at ``N = 15``, ``C = 4``, ``delta`` at the plant input: frozen certificates down to
    ``delta = -0.955`` (margin ``2.1e-6``, 109 s from a fresh start), where the gc and runs graphs
    certify nothing beyond ``-0.9356``.
    """
    d, p = _chunk_params(dwell, am, bm, co, cc, f)
    E = _chunked_edges(d, **p, starts=(0,), To=1, Tc=2)
    return DwellGraph("cycles", d, ("a cycle starts", "long open run", "long closed run"), tuple(E),
                      {**p, "lazy": True})


def clock_graph(dwell: int) -> DwellGraph:
    """Clock-dependent single-step graph (time-varying ``delta``, module docstring).

    Nodes ``o`` (an open sample), ``c_1 .. c_{d-1}`` (the ``k``-th sample of a closed run) and
    ``c_d`` (the ``d``-th or a later one); every edge is one step, so each condition is convex in
    ``delta`` and holds on the interval if it holds at both ends.
    """
    d = check_int(dwell, "dwell", minimum=1)
    o = 0
    c = list(range(1, d + 1))  # c[k - 1] is c_k
    E = [Edge(o, ((0, 1),), o), Edge(o, ((0, 1),), c[0])]
    E += [Edge(c[k], ((1, 1),), c[k + 1]) for k in range(d - 1)]
    E += [Edge(c[-1], ((1, 1),), c[-1]), Edge(c[-1], ((1, 1),), o)]
    return DwellGraph("clock", d, ("open",) + tuple(f"closed, sample {k}" + ("+" if k == d else "")
                                                   for k in range(1, d + 1)), tuple(E), {})


def default_graphs(dwell: int, n: int, form: str = "auto") -> tuple:
    """The graphs a frozen test tries, in order.

    ``"auto"``: ``gc`` first (4 conditions, a fraction of a second at ``N = 15``), then ``runs``
    (173 conditions, about ten seconds) for small loops (state dimension ``n <= 80``, i.e.
    ``N <= 35``) only: the cost of a solve grows like (number of conditions) x ``n^3`` and at
    ``N = 125`` (``n = 260``) one ``runs`` solve takes far too long.  ``"auto+cycles"``: the same,
    then the cycle-boundary graph (a frozen solve at ``N = 15`` takes one to two minutes from a
    fresh start, about twenty seconds warm-started in a continuation).
    """
    forms = {"auto": ("gc", "runs") if n <= 80 else ("gc",), "auto+cycles": ("gc", "runs", "cycles") if n <= 80
             else ("gc", "cycles"), "gc": ("gc",), "runs": ("runs",), "cycles": ("cycles",)}
    check_choice(form, "form", forms)
    build = {"gc": gc_graph, "runs": runs_graph, "cycles": cycles_graph}
    return tuple(build[f](dwell) for f in forms[form])


def gc_nodes(P, graph: DwellGraph) -> list:
    """A Geromel-Colaneri certificate ``(P_o, P_c)`` as node matrices of ``graph`` (any form).

    Every node but the last (inside a long closed run) is an open node, so ``P_o`` there and
    ``P_c`` at the last one satisfy every condition of the runs and cycles graphs (module docstring).
    """
    Po, Pc = P
    return [Po] * (graph.K - 1) + [Pc]


@dataclass
class DwellResult(LyapunovResult):
    """A :class:`~repswitch.robustness.certificate.LyapunovResult` that also names the graph of its certificate."""

    graph: DwellGraph | None = None


class _Powers:
    """Cached powers ``A_m^k`` of the two modes at one ``delta``."""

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
    scale = sum(np.trace(P) for P in Ps) / (len(Ps) * n)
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
        Newton steps of the barrier solver (:func:`~repswitch.robustness.dwell.barrier.solve_graph`).
    polish : int
        Newton steps after the margin is reached (larger margins, larger pieces).
    accept : float
        Margin at which an earlier graph's certificate is accepted without trying the next.
    graphs : sequence of DwellGraph, optional
        The graphs to try instead of ``form``'s (e.g. a smaller :func:`runs_graph`).
    interior : bool
        Where the barrier solve of a graph does not certify and the problem is small enough
        (:func:`~repswitch.robustness.dwell.interior.interior_fits`: the gc graph up to ``N = 26``), solve it again by
        interior point (:func:`~repswitch.robustness.dwell.interior.solve_graph_interior`, about 15 s at ``N = 15``), which
        is more accurate near the boundary of the certified set; its certificate or checked dual
        bound is judged like the barrier's.  After :data:`INTERIOR_FAILURES` consecutive
        interior-point solves without a certificate the test stops trying it (a continuation
        moving outward has then reached what the graph can certify; at ``N = 15``, ``C = 4``,
        input, pieces down to ``1e-5``, from the pieces of (16) at -0.9306 the lower side's gc phase
        ends at -0.9356 in 15 min; by the barrier method alone it stopped at -0.9311).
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
        pw = _Powers(self.modes.at(delta))
        return [(e.source, pw.word(e.runs), e.target) for e in graph.edges]

    def _starts(self, graph, mats, previous):
        if self.warm_start and graph.form in self.last:
            return self.last[graph.form]
        if graph.form == "gc":
            return None
        if previous is not None and previous.graph is not None and previous.graph.form == "gc" and previous.P:
            Po, Pc = previous.P          # a gc certificate is a runs or cycles certificate (module docstring)
        else:
            pw = _Powers(mats)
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
            pw = _Powers(mats)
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
        Pz = Sinv.T @ (0.5 * (P + P.T)) @ Sinv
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


def _low_rank(D, tol=1e-12):
    """``D = B C'`` with ``B, C`` of ``r`` columns (``r`` = numerical rank)."""
    U, s, Vt = np.linalg.svd(D)
    if s[0] == 0:
        return np.zeros((D.shape[0], 0)), np.zeros((D.shape[0], 0))
    r = int(np.sum(s > tol * s[0]))
    return U[:, :r] * s[:r], Vt[:r].T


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
    matrices ``Ps`` (a certificate in the coordinates of ``modes``) and returns
    ``(min over edges of lambda_min(P_i - Q_0), and over nodes of lambda_min(P_k),
    over the mean eigenvalue; rounding floor)``.  The piece is certified for every sequence of
    ``delta`` in it iff the first is ``>=`` the second (and the test's margin).
    """
    h = float(h)
    if not h >= 0:
        raise ValueError(f"h must be >= 0, got {h!r}")
    n = modes.n
    A = modes.at(center)
    lr = [_low_rank(D) for D in modes.Ad]
    Ps = [0.5 * (np.asarray(P) + np.asarray(P).T) for P in Ps]
    scale = sum(np.trace(P) for P in Ps) / (len(Ps) * n)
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
        return 0.5 * (Q2 + Q2.T) + bound * np.eye(n)

    def chain(j, runs):
        """``Q`` after the word ``runs`` (applied in order) backward from ``P_j``; memoised on suffixes."""
        key = (j, runs)
        if key in memo:
            return memo[key]
        if not runs:
            Q = Ps[j]
        else:
            m, k = runs[0]
            rest = runs[1:]
            Q = chain(j, rest) if k == 1 else chain(j, ((m, k - 1),) + rest)
            Q = step(Q, m)
        memo[key] = Q
        return Q

    worst, floor = np.inf, 0.0
    for e in graph.edges:
        Q = chain(e.target, tuple(e.runs))
        F = Ps[e.source] - Q
        worst = min(worst, float(np.linalg.eigvalsh(0.5 * (F + F.T))[0]))
        floor = max(floor, 4.0 * n * eps * (np.linalg.norm(Ps[e.source], 2) + np.linalg.norm(Q, 2)))
    worst = min(worst, min(float(np.linalg.eigvalsh(P)[0]) for P in Ps))
    return worst / scale, max(floor / scale, MIN_MARGIN)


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


@dataclass
class ConstantInterval:
    """Result of :func:`constant_interval` on one side of ``delta = 0``.

    Attributes
    ----------
    bound : float
        Every constant ``delta`` between 0 and ``bound`` is certified (pieces, module docstring).
    frozen_bound : float
        The outermost ``delta`` with a frozen certificate (a point, not an interval).
    pieces : list of (center, h)
        The certified pieces ``[center - h, center + h]``.
    solves : int
        Frozen solves.
    seconds : float
    stop : str
        Why the continuation stopped.
    """

    bound: float
    frozen_bound: float
    pieces: list = field(default_factory=list, repr=False)
    solves: int = 0
    seconds: float = 0.0
    stop: str = ""


def _piece_ok(test, cert, c, h) -> bool:
    m, floor = piece_margin(test.modes, cert.graph, cert.P, c, h)
    return m >= max(floor, test.margin)


def constant_interval(test: FrozenDwellTest, side: float, limit: float, h0: float = 0.02, h_min: float = 1e-4,
                      budget: float | None = None, progress=None, certified: float = 0.0,
                      seed=None) -> ConstantInterval:
    """Certify every constant ``delta`` from 0 towards ``side * limit`` by pieces (continuation).

    The certified set ``[0, covered]`` grows by pieces ``[c - h, c + h]`` with ``c - h <= covered``:
    first with the last certificate (its chain at the new centre), else with a new frozen
    certificate at ``c`` (warm-started from the last one); a failed piece halves ``h``.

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
        Smallest piece half-width: the continuation stops when no piece of this size extends the
        certified set (the certificates' own margins vanish near the boundary).
    budget : float, optional
        Seconds after which the continuation stops (what is certified so far is returned).
    certified : float, >= 0
        ``|delta|`` up to which this side is already certified for arbitrary switching (e.g. by
        the quadratic test (16), in either realisation of the gain error: for a constant
        ``delta`` they are similar), hence for the law's signals: the pieces start there, from a
        frozen certificate at ``side * certified``.
    seed : list of arrays, optional
        Node matrices (the test's coordinates, :meth:`FrozenDwellTest.seed`) to start that
        frozen solve from, e.g. the certificate of (16) that certified this side: the nominal
        loop's certificate is a poor start far from 0 (at ``N = 125`` its solve stalls).

    Returns
    -------
    ConstantInterval
    """
    if side not in (-1, 1, -1.0, 1.0):
        raise ValueError(f"side must be -1 or +1, got {side!r}")
    limit = check_positive(limit, "limit")
    h0 = check_positive(h0, "h0")
    h_min = check_positive(h_min, "h_min")
    if budget is not None:
        budget = check_positive(budget, "budget")
    certified = float(certified)
    if not (np.isfinite(certified) and 0.0 <= certified <= limit):
        raise ValueError(f"certified must be in [0, limit = {limit:g}], got {certified!r}")
    start = time.perf_counter()
    side = float(side)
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
        if budget is not None and time.perf_counter() - start > budget:
            stop = f"time budget of {budget:g} s spent"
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
        if not fresh:  # a new certificate at the centre, warm-started from the last one (interior
            # point only for narrow pieces: INTERIOR_HALF_WIDTH)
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
