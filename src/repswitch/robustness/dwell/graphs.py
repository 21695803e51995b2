"""Which switching signals a dwell-time certificate covers: the graphs of its Lyapunov function.

A graph Lyapunov function assigns a matrix ``P_k`` to every node of a graph whose edges
``(i, w, j)`` carry words ``w`` (runs ``(mode, length)`` applied in order) with product ``M_w``;
it certifies the loop for the switching signals that are paths of the graph.  This module builds
the graphs (:class:`DwellGraph`); :mod:`repswitch.robustness.dwell.lyapunov` solves and re-checks
their conditions.

Dwell constraints of the rules the package offers
-------------------------------------------------
Mode 1 = switch open (Fig. 9), mode 2 = closed (Fig. 10), one sample = one step
``x+ = A_mode x``.

* :class:`~repswitch.switching.SwitchingLaw` with ``hold="period"`` (the default): every upward
  crossing of ``sigma`` by ``|S|`` closes the switch for ``N`` samples; a crossing while closed
  re-arms it for ``N`` more.  Closed runs therefore last **at least N samples** (any length
  ``>= N``, unbounded with repeated crossings); an open run lasts **at least one sample** (the
  switch can close again one sample after opening); the first run may be of either mode (a
  path of a graph below may start at any node).  This is the constraint certified here, with
  ``dwell = N``.
* ``SwitchingLaw(hold="level")`` (closed while ``|S| > sigma``): no dwell time in either mode,
  i.e. arbitrary switching: the quadratic and switched tests (:mod:`repswitch.robustness.quadratic.kyp`,
  :mod:`repswitch.robustness.quadratic.firstorder`) apply, and ``dwell = 1`` here is the same set of signals.
* :class:`~repswitch.switching.FixedMode`: no switching; stability is the spectral radius of one
  mode (:mod:`repswitch.robustness.bounds.spectral`).
* :class:`~repswitch.predictive.eventswitch.EventSwitch` (predictive scheme, another closed loop,
  :mod:`repswitch.predictive.closedloop`): closed runs of at least ``hold + 1`` and at most
  ``max_closed`` samples unless cut at ``max_closed``, open runs of at least one sample; a
  maximum dwell is not modelled here (dropping it only enlarges the set of signals, so a
  certificate with ``dwell = min(hold + 1, max_closed)`` remains valid).

Which graphs certify the law (:func:`check_graph`)
--------------------------------------------------
Let ``L_d`` be the switching signals whose every closed run that ends (is followed by an open
sample) lasts at least ``d`` samples; a graph certifies the law with dwell ``d`` if every signal
of ``L_d`` is the label of an infinite path (the words of its edges, concatenated).  Since
every edge word has at least one sample and the graph is finite, this holds iff every finite
prefix of a signal of ``L_d`` is a prefix of the label of a path that can be continued forever
(König's lemma on the paths consistent with longer and longer prefixes).

Both sets are regular: the prefixes of ``L_d`` are the words accepted by the automaton with states "open" and "closed for
``k = 1 .. d`` samples" (an open sample after ``k < d`` closed ones rejects); the prefixes of path
labels are read by the automaton whose states are the positions inside the edge words (after
the last sample of an edge, the first of every edge leaving its target), restricted to the nodes
from which an infinite path starts.  :func:`uncovered_signal` explores their product with the
subset construction (sets of positions as bit masks) and returns the shortest prefix that the
law admits and no path reads, ``None`` if there is none; :func:`check_graph` refuses a graph
with one.  The graphs built here all pass (``tests/robustness/dwell/test_graphs.py``); a graph
given by the user to :class:`~repswitch.robustness.dwell.lyapunov.FrozenDwellTest` is checked
before it is used.

Signals with closed runs ``>= d`` include those with closed runs ``>= d'`` for ``d' >= d``: a
certificate for dwell ``d`` holds for every longer dwell.

Formulation (derivation)
------------------------
A signal is a sequence of *cycles* ``(a, b)``: an open run of ``a >= 1`` samples, then a closed
run of ``b >= dwell`` samples, with state map ``Pi_ab = A_2^b A_1^a``; the last run may never end.
The conditions of a graph are

    ``P_i - M_w' P_j M_w > 0``  for every edge.                                        (D1)

If every admissible signal is a path of the graph (a concatenation of edge words), ``V`` at the
start of each word decreases strictly along it, so the state decays geometrically (finitely many
words, each contracting; within a word the state is bounded).  Three graphs for a constant
``delta`` (:data:`FORMS`) and one for a time-varying one:

* ``form="gc"`` — Geromel and Colaneri (Int. J. Control 79(7), 2006) for discrete time, one
  matrix per mode: ``P_o - A_1' P_o A_1 > 0``, ``P_o - A_1' P_c A_1 > 0`` (open, any length;
  the last open sample leads into the closed node), ``P_c - A_2' P_c A_2 > 0`` (closed beyond the
  dwell), ``P_c - (A_2^dwell)' P_o A_2^dwell > 0`` (the last ``dwell`` closed samples lead back to
  the open node).  Four conditions, two matrices.
* ``form="runs"`` — less conservative: the function at the start of an open run knows the class
  of the cycle that starts (a *future-dependent* path-complete graph), and long runs are handled
  by *chunks* instead of single steps.  Nodes ``oS`` (an open run of at most ``am`` samples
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
  ``Tc = P_c``, :func:`gc_nodes`), which is where the ``runs`` solve starts.
* ``form="cycles"`` — the *cycle-boundary* function: one matrix ``P`` at the start of every
  cycle, which only has to decrease over each whole cycle, ``P - Pi_ab' P Pi_ab > 0``, not at
  each sample inside it (the gc and runs graphs ask for a decrease along every run or chunk).
  It is the runs graph with ``oS = oL`` (nodes ``c``, ``To``, ``Tc``) and long ``am``, ``bm``
  (:func:`cycles_graph`): thousands of edges, solved by constraint generation and checked on
  every edge (:mod:`repswitch.robustness.dwell.lazy`).  A gc certificate is one too
  (``c = To = P_o``, ``Tc = P_c``).
* the *clock* graph (:func:`clock_graph`, a ``delta`` varying in time): every word a single
  step, so that each condition is convex in ``delta``; a clock-dependent Lyapunov function
  ``P_o`` (open), ``P_{c,1} .. P_{c,d}`` (``k``-th sample of the closed run, the last one for
  every sample from ``d`` on), with ``P_o > A_1'P_o A_1``, ``P_o > A_1'P_{c,1}A_1``,
  ``P_{c,k} > A_2'P_{c,k+1}A_2``, ``P_{c,d} > A_2'P_{c,d}A_2``, ``P_{c,d} > A_2'P_o A_2``: the
  discrete-time clock-dependent form of Geromel and Colaneri's dwell-time conditions (as in
  Briat, Automatica 2014), ``d + 1`` matrices.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import lru_cache

from ..._validate import check_choice, check_int

__all__ = ["FORMS", "SEQUENCES", "Edge", "DwellGraph", "gc_graph", "runs_graph", "cycles_graph", "clock_graph",
           "default_graphs", "gc_nodes", "check_graph", "uncovered_signal"]

#: Graph forms for a constant ``delta`` (module docstring).
FORMS = ("gc", "runs", "cycles")

#: Forms that name a sequence of graphs (:func:`default_graphs`).
SEQUENCES = ("auto", "auto+cycles")


@dataclass(frozen=True)
class Edge:
    """Edge ``source -> target`` of a graph Lyapunov function: the condition (D1) ``P_i - M_w' P_j M_w > 0``.

    Attributes
    ----------
    source, target : int
        Node indices ``i``, ``j``.
    runs : tuple of (mode, length)
        The word ``w``, runs applied in order (mode 0 = open, 1 = closed); ``M_w`` is the product
        of the mode powers, the first run rightmost.
    """

    source: int
    runs: tuple
    target: int

    @property
    def length(self) -> int:
        """Number of samples of the word."""
        return sum(k for _, k in self.runs)


@dataclass(frozen=True)
class DwellGraph:
    """Nodes and edges of a dwell-time Lyapunov function (module docstring).

    Attributes
    ----------
    form : str
        ``"gc"``, ``"runs"``, ``"cycles"`` or ``"clock"``.
    dwell : int
        Minimum length of a closed run.
    nodes : tuple of str
        A description of each node; node ``k`` carries the matrix ``P_k``.
    edges : tuple of Edge
    params : dict
        The run-length parameters of a chunked graph; ``"lazy": True`` marks a graph solved by
        constraint generation (:mod:`repswitch.robustness.dwell.lazy`).
    """

    form: str
    dwell: int
    nodes: tuple
    edges: tuple
    params: dict = field(default_factory=dict)

    @property
    def K(self) -> int:
        """Number of nodes (of matrices ``P_k``)."""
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

    Parameters
    ----------
    dwell : int
        Minimum length ``d`` of a closed run.
    am, bm : int
        Longest short open run, and closed runs ``[d, d + bm)`` taken whole.
    co, cc : int
        Chunk lengths inside a long open and a long closed run.
    f : int, in ``[1, am]``
        Shortest remainder of a long open run.

    The defaults give 173 edges.
    """
    d, p = _chunk_params(dwell, am, bm, co, cc, f)
    E = _chunked_edges(d, **p, starts=(0, 1), To=2, Tc=3)
    return DwellGraph("runs", d, ("open, short run next", "open, long run next", "long open run",
                                  "long closed run"), tuple(E), p)


def cycles_graph(dwell: int, am: int = 60, bm: int = 60, co: int = 20, cc: int = 20, f: int = 10) -> DwellGraph:
    """The cycle-boundary graph (module docstring, ``form="cycles"``): one matrix ``P`` at the start
    of every cycle ``(a, b)`` with ``a <= am``, ``b < dwell + bm`` (each cycle one edge, ``P`` only
    has to decrease over the whole cycle), chunked tails for longer runs.

    About ``am bm`` edges (4 903 with the defaults), too many to solve at once: solved by
    constraint generation (:mod:`repswitch.robustness.dwell.lazy`) and checked on every edge.  Parameters as
    :func:`runs_graph`.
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

    Parameters
    ----------
    dwell : int
    n : int
        State dimension of the loop: a solve costs about (number of conditions) x ``n^3``.
    form : {"auto", "auto+cycles", "gc", "runs", "cycles"}
        ``"auto"``: ``gc`` (4 conditions), then ``runs`` (173) if ``n <= 80`` (``N <= 35``);
        ``"auto+cycles"``: the same, then the cycle-boundary graph; a form of :data:`FORMS`: that graph alone.

    Returns
    -------
    tuple of DwellGraph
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


def _checked_edges(graph: DwellGraph) -> tuple:
    """The edges of ``graph`` as ``(source, word, target)`` with the word a tuple of modes, one per sample;
    a ``ValueError`` naming the edge for a node out of range, a mode other than 0 / 1 or an empty word."""
    K = len(graph.nodes)
    out = []
    for i, e in enumerate(graph.edges):
        where = f"graph {graph.form!r}: edge {i}"
        if not isinstance(e, Edge):
            raise ValueError(f"{where} must be an Edge, got {type(e).__name__}")
        for name, node in (("source", e.source), ("target", e.target)):
            if check_int(node, f"{where} {name}", minimum=0) >= K:
                raise ValueError(f"{where} {name} must be a node index in [0, {K - 1}], got {node}")
        try:
            runs = [(check_int(m, f"{where} mode", minimum=0), check_int(k, f"{where} run length", minimum=1))
                    for m, k in e.runs]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: runs must be (mode, length) pairs with mode 0 (open) or 1 (closed) and "
                             f"length >= 1 ({exc})") from None
        if not runs or any(m > 1 for m, _ in runs):
            raise ValueError(f"{where}: runs must be a non-empty sequence of (mode, length) with mode 0 (open) or "
                             f"1 (closed), got {e.runs!r}")
        out.append((int(e.source), tuple(m for m, k in runs for _ in range(k)), int(e.target)))
    return tuple(out)


@lru_cache(maxsize=32)
def _uncovered(dwell: int, K: int, edges: tuple):
    """:func:`uncovered_signal` on checked edges (cached: a map builds the same graphs for every gain)."""
    live = set(range(K))
    while True:   # the nodes from which an infinite path starts
        keep = {s for s, _, t in edges if s in live and t in live}
        if keep == live:
            break
        live = keep
    used = [(s, w, t) for s, w, t in edges if s in live and t in live]
    label, ends, starts, first = [0, 0], [0] * K, [0] * K, 0
    pos = 0
    for s, w, t in used:
        starts[s] |= 1 << pos
        for k, m in enumerate(w):
            label[m] |= 1 << (pos + k)
        ends[t] |= 1 << (pos + len(w) - 1)
        pos += len(w)
    all_ends = 0
    for j in range(K):
        all_ends |= ends[j]
        first |= starts[j]
    dead = -1

    def law(q, m):   # q: 0 open (or start), k in 1..dwell closed for k samples (dwell: at least dwell)
        if m == 1:
            return min(q + 1, dwell)
        return 0 if q in (0, dwell) else dead

    def read(S, m):
        S = S & label[m]
        nxt = (S & ~all_ends) << 1
        if S & all_ends:
            for j in range(K):
                if S & ends[j]:
                    nxt |= starts[j]
        return nxt

    parent = {(0, first): None}   # breadth first: the first miss is a shortest one
    queue = deque([(0, first)])
    while queue:
        state = queue.popleft()
        for m in (0, 1):
            q2 = law(state[0], m)
            if q2 == dead:
                continue
            S2 = read(state[1], m)
            if not S2:
                word, back = [m], state
                while parent[back] is not None:
                    back, mode = parent[back]
                    word.append(mode)
                return tuple(reversed(word))
            if (q2, S2) not in parent:
                parent[q2, S2] = (state, m)
                queue.append((q2, S2))
    return None


def uncovered_signal(graph: DwellGraph, dwell: int | None = None):
    """The shortest start of a signal of the law with dwell ``dwell`` (default ``graph.dwell``) that no path of
    ``graph`` reads (module docstring, "Which graphs certify the law"), as a tuple of modes (0 open, 1
    closed) one per sample; ``None`` if every signal of the law is a path of ``graph``."""
    if not isinstance(graph, DwellGraph):
        raise ValueError(f"graph must be a DwellGraph, got {type(graph).__name__}")
    d = check_int(graph.dwell if dwell is None else dwell, "dwell", minimum=1)
    return _uncovered(d, len(graph.nodes), _checked_edges(graph))


def _runs_text(word) -> str:
    runs = []
    for m in word:
        if runs and runs[-1][0] == m:
            runs[-1][1] += 1
        else:
            runs.append([m, 1])
    return ", ".join(f"{'closed' if m else 'open'} {k}" for m, k in runs)


def _built(graph: DwellGraph):
    """The graph this module's builder of ``graph.form`` makes with ``graph``'s dwell and parameters, or ``None``."""
    p = {k: v for k, v in graph.params.items() if k != "lazy"}
    try:
        if graph.form in ("gc", "clock"):
            return (gc_graph if graph.form == "gc" else clock_graph)(graph.dwell) if not p else None
        if graph.form in ("runs", "cycles"):
            return (runs_graph if graph.form == "runs" else cycles_graph)(graph.dwell, **p)
    except (TypeError, ValueError):
        return None
    return None


def check_graph(graph: DwellGraph, dwell: int | None = None) -> DwellGraph:
    """Return ``graph`` if its paths cover every signal of the law with dwell ``dwell`` (default ``graph.dwell``);
    raise a ``ValueError`` giving a signal they miss otherwise (module docstring): a certificate on such a
    graph would not be one for the law.

    A graph equal to the one this module builds for its form, dwell and parameters covers the law by
    construction (module docstring; ``tests/robustness/dwell/test_graphs.py`` runs :func:`uncovered_signal` on
    them): it is accepted without the exploration, which for the cycle-boundary graph at a long dwell takes
    minutes.  Any other graph is explored."""
    if not isinstance(graph, DwellGraph):
        raise ValueError(f"graph must be a DwellGraph, got {type(graph).__name__}")
    if (dwell is None or dwell == graph.dwell) and _built(graph) == graph:
        return graph
    word = uncovered_signal(graph, dwell)
    if word is not None:
        d = graph.dwell if dwell is None else dwell
        raise ValueError(f"graph {graph.form!r} does not cover the switching law with dwell {d}: no path of it reads "
                         f"the start of the signal ({_runs_text(word)}) that the law can produce, so a certificate "
                         "on it would not certify the law; refusing it")
    return graph
