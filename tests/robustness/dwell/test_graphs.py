"""Which signals a dwell certificate covers (repswitch.robustness.dwell.graphs).

References: every admissible cycle ``(a, b)`` (closed runs ``>= dwell``, open runs ``>= 1``) and
every long run is decomposed by hand into edges of the graph, and the run lengths are summed.
"""
import pytest

from repswitch.robustness.dwell.graphs import (DwellGraph, Edge, check_graph, clock_graph, cycles_graph, default_graphs,
                                                gc_graph, runs_graph, uncovered_signal)


def test_gc_graph_is_geromel_colaneri():
    g = gc_graph(15)
    assert [(e.source, e.runs, e.target) for e in g.edges] == [
        (0, ((0, 1),), 0), (0, ((0, 1),), 1), (1, ((1, 1),), 1), (1, ((1, 15),), 0)]


def test_graphs_cover_every_admissible_cycle():
    """Every cycle (a, b), b >= dwell, and every long run decomposes into edges of the runs graph."""
    d = 5
    g = runs_graph(d, am=3, bm=2, co=4, cc=3, f=2)
    edges = {(e.source, e.runs, e.target) for e in g.edges}
    am, bm, co, cc, f = (g.params[k] for k in ("am", "bm", "co", "cc", "f"))

    def cycle_path(a, b, nxt):
        """Edges of cycle (a, b) from its start node to ``nxt`` (0 = short open run next, 1 = long)."""
        node, path = (0, a) if a <= am else (2, a - (am + 1 - f)), []
        rest = node[1]
        node = node[0]
        if node == 2:
            path.append((1, ((0, am + 1 - f),), 2))
            while rest >= f + co:
                path.append((2, ((0, co),), 2))
                rest -= co
        if b < d + bm:
            return path + [(node, ((0, rest), (1, b)), nxt)]
        path.append((node, ((0, rest), (1, bm)), 3))
        left = b - bm
        while left >= d + cc:
            path.append((3, ((1, cc),), 3))
            left -= cc
        return path + [(3, ((1, left),), nxt)]

    for a in range(1, 30):
        for b in range(d, d + 30):
            for nxt in (0, 1):
                path = cycle_path(a, b, nxt)
                assert all(p in edges for p in path), (a, b, path)
                assert sum(k for _, runs, _ in path for _, k in runs) == a + b


def test_every_admissible_cycle_is_a_path_of_the_cycles_graph():
    d = 5
    g = cycles_graph(d, am=4, bm=3, co=3, cc=2, f=2)
    assert g.K == 3 and g.params["lazy"]
    edges = {(e.source, e.runs, e.target) for e in g.edges}
    am, bm, co, cc, f = (g.params[k] for k in ("am", "bm", "co", "cc", "f"))
    assert len(edges) == len(g.edges) == am * bm + am + 1 + cc + 1 + 1 + co * bm + co

    def path(a, b):
        """Edges of the cycle (a, b) from the cycle node 0 back to it."""
        node, rest, out = 0, a, []
        if a > am:
            out.append((0, ((0, am + 1 - f),), 1))
            node, rest = 1, a - (am + 1 - f)
            while rest >= f + co:
                out.append((1, ((0, co),), 1))
                rest -= co
        if b < d + bm:
            return out + [(node, ((0, rest), (1, b)), 0)]
        out.append((node, ((0, rest), (1, bm)), 2))
        left = b - bm
        while left >= d + cc:
            out.append((2, ((1, cc),), 2))
            left -= cc
        return out + [(2, ((1, left),), 0)]

    for a in range(1, 40):
        for b in range(d, d + 40):
            p = path(a, b)
            assert all(x in edges for x in p), (a, b, p)
            assert sum(k for _, runs, _ in p for _, k in runs) == a + b
            assert [x[0] for x in p][0] == 0 and p[-1][2] == 0


def test_default_graphs_name_the_cycles_form():
    assert [g.form for g in default_graphs(15, 40, "cycles")] == ["cycles"]
    assert [g.form for g in default_graphs(15, 40)] == ["gc", "runs"]          # auto is unchanged
    assert [g.form for g in default_graphs(15, 40, "auto+cycles")] == ["gc", "runs", "cycles"]
    assert [g.form for g in default_graphs(125, 260, "auto+cycles")] == ["gc", "cycles"]
    with pytest.raises(ValueError, match=r"form must be one of .*'auto\+cycles'.*got 'cycle'"):
        default_graphs(15, 40, "cycle")
    assert cycles_graph(15).params == {"am": 60, "bm": 60, "co": 20, "cc": 20, "f": 10, "lazy": True}
    with pytest.raises(ValueError, match="f must be in"):
        cycles_graph(15, am=3, f=4)
    assert len(runs_graph(15).edges) == 173 and len(gc_graph(15).edges) == 4


# ----------------------------------------------------------------- check_graph: the graph covers the law
def _admitted(word, dwell) -> bool:
    """Reference: ``word`` starts a signal of the law (every closed run followed by an open sample >= dwell)."""
    run = 0
    for m in word:
        if m == 1:
            run += 1
        else:
            if 0 < run < dwell:
                return False
            run = 0
    return True


def _read(graph, word) -> bool:
    """Reference: some path of ``graph`` that can go on forever reads ``word`` (depth-first over its edges)."""
    live = set(range(graph.K))
    while True:
        keep = {e.source for e in graph.edges if e.source in live and e.target in live}
        if keep == live:
            break
        live = keep
    labels = [(e.source, tuple(m for m, k in e.runs for _ in range(k)), e.target) for e in graph.edges
              if e.source in live and e.target in live]

    def from_node(node, rest):
        if not rest:
            return True
        for s, w, t in labels:
            if s == node and tuple(rest[:len(w)]) == w[:len(rest)] and (len(rest) <= len(w) or from_node(t, rest[len(w):])):
                return True
        return False

    return any(from_node(n, tuple(word)) for n in live)


def _first_miss(graph, dwell, longest=11):
    """Reference: the shortest word (then the first in order, open before closed) the law admits and no path reads."""
    words = [()]
    for _ in range(longest):
        words = [w + (m,) for w in words for m in (0, 1) if _admitted(w + (m,), dwell)]
        for w in words:
            if not _read(graph, w):
                return w
    return None


SMALL = [gc_graph(1), gc_graph(3), clock_graph(1), clock_graph(4), runs_graph(2, am=2, bm=2, co=2, cc=2, f=1),
         runs_graph(3), cycles_graph(2, am=3, bm=3, co=2, cc=2, f=1), cycles_graph(3, am=4, bm=2, co=3, cc=2, f=2)]


@pytest.mark.parametrize("graph", SMALL, ids=[f"{g.form}-{g.dwell}-{len(g.edges)}" for g in SMALL])
def test_the_package_graphs_cover_the_law_as_the_reference_finds(graph):
    assert _first_miss(graph, graph.dwell) is None
    assert uncovered_signal(graph) is None and check_graph(graph) is graph


@pytest.mark.parametrize("dwell", [1, 2, 15, 125])
def test_the_default_graphs_cover_the_law_by_exploration(dwell):
    for graph in (gc_graph(dwell), runs_graph(dwell), clock_graph(dwell)):
        assert uncovered_signal(graph) is None, (graph.form, dwell)


@pytest.mark.slow
def test_the_cycle_boundary_graph_covers_the_law_by_exploration():
    assert uncovered_signal(cycles_graph(15)) is None


def _variant(graph, drop=None, replace=None):
    edges = [e for i, e in enumerate(graph.edges) if i != drop]
    if replace is not None:
        i, edge = replace
        edges[i] = edge
    return DwellGraph(graph.form, graph.dwell, graph.nodes, tuple(edges), {})


BROKEN = [
    DwellGraph("gc", 1, ("open", "closed"), (Edge(0, ((0, 1),), 0), Edge(1, ((1, 1),), 1)), {}),   # no switch
    _variant(gc_graph(3), drop=1),                                   # open never leads to closed
    _variant(gc_graph(3), replace=(3, Edge(1, ((1, 4),), 0))),       # a closed run of exactly 3 is missed
    _variant(gc_graph(3), drop=0),                                   # no open run longer than one sample
    _variant(runs_graph(2, am=2, bm=2, co=2, cc=2, f=1), drop=5),
    _variant(runs_graph(2, am=2, bm=2, co=2, cc=2, f=1), drop=9),
    _variant(cycles_graph(2, am=3, bm=3, co=2, cc=2, f=1), drop=0),
    _variant(clock_graph(3), drop=3),
]


@pytest.mark.parametrize("graph", BROKEN, ids=[f"{g.form}-{g.dwell}-{len(g.edges)}" for g in BROKEN])
def test_a_graph_that_misses_a_signal_is_refused_with_the_shortest_one(graph):
    word = _first_miss(graph, graph.dwell)
    assert word is not None and uncovered_signal(graph) == word
    with pytest.raises(ValueError, match="does not cover the switching law"):
        check_graph(graph)


def test_a_graph_for_a_longer_dwell_does_not_cover_a_shorter_one():
    assert uncovered_signal(gc_graph(5), dwell=4) == (1, 1, 1, 1, 0)
    assert uncovered_signal(gc_graph(4), dwell=5) is None          # fewer signals: still covered
