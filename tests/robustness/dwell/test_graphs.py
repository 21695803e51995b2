"""Which signals a dwell certificate covers (repswitch.robustness.dwell.graphs).

References: every admissible cycle ``(a, b)`` (closed runs ``>= dwell``, open runs ``>= 1``) and
every long run is decomposed by hand into edges of the graph, and the run lengths are summed.
"""
import pytest

from repswitch.robustness.dwell.graphs import cycles_graph, default_graphs, gc_graph, runs_graph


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
