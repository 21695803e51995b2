"""The cycle-boundary dwell graph and its constraint-generation solver (issue 12, item 1).

References: conditions rebuilt with ``numpy.linalg.matrix_power`` and checked by ``eigvalsh``
(as in test_dwell.py), the decomposition of every admissible cycle written out here, the
spectral radius of a destabilising cycle, and the graphs gc and runs of the same test.
"""
import numpy as np
import pytest

from repswitch.robustness import AffineModes, loop_polytope
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED, recheck
from repswitch.robustness.dwell import (FrozenDwellTest, _Powers, cycles_graph, default_graphs, gc_graph,
                                        piece_margin, rounding_floor, runs_graph)
from repswitch.robustness.lazygraph import edge_margins, solve_lazy

A1 = np.array([[0.0, 2.0], [0.1, 0.0]])
A2 = np.array([[0.0, 0.1], [2.0, 0.0]])
PAIR = AffineModes.certain(A1, A2)   # A2 A1 = diag(4, 0.01); A2^2 = 0.2 I


def rebuilt(graph, modes, delta):
    mats = modes.at(delta)
    out = []
    for e in graph.edges:
        M = np.eye(modes.n)
        for m, k in e.runs:
            M = np.linalg.matrix_power(mats[m], k) @ M
        out.append((e.source, M, e.target))
    return out


def eig_margin(Ps, conditions):
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    worst = min(np.linalg.eigvalsh(P)[0] for P in Ps)
    for i, M, j in conditions:
        F = Ps[i] - M.T @ Ps[j] @ M
        worst = min(worst, np.linalg.eigvalsh(0.5 * (F + F.T))[0])
    return worst / scale


@pytest.fixture(scope="module")
def input15():
    return loop_polytope(15, 4.0, gain_at="input")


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


def test_edge_margins_are_recheck_on_rebuilt_conditions(input15):
    g = cycles_graph(15, am=5, bm=4, co=3, cc=3, f=2)
    rng = np.random.default_rng(3)
    Ps = []
    for _ in range(g.K):
        X = rng.standard_normal((input15.n, input15.n))
        Ps.append(X @ X.T + input15.n * np.eye(input15.n))
    conds = rebuilt(g, input15, -0.3)
    margins, nodes, floor = edge_margins(Ps, _Powers(input15.at(-0.3)).word, list(g.edges))
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    per_edge = [np.linalg.eigvalsh(Ps[i] - M.T @ Ps[j] @ M)[0] / scale for i, M, j in conds]
    np.testing.assert_allclose(margins, per_edge, rtol=1e-9, atol=1e-9 * np.max(np.abs(per_edge)))
    assert min(margins.min(), nodes) == pytest.approx(recheck(Ps, conds), rel=1e-9)
    assert floor >= rounding_floor(Ps, conds)      # Frobenius norms: never a lower floor


def test_the_pair_is_certified_with_dwell_two_and_refuted_by_a_checked_dual_with_dwell_one():
    ok = FrozenDwellTest(PAIR, 2, graphs=(cycles_graph(2, am=4, bm=4, co=3, cc=3, f=2),), scale=False)(0.0)
    assert ok.verdict == CERTIFIED
    assert eig_margin(ok.P, rebuilt(ok.graph, PAIR, 0.0)) >= ok.margin
    g = cycles_graph(1, am=4, bm=4, co=3, cc=3, f=2)   # the cycle (1, 1) grows like rho(A2 A1) = 4
    sol = solve_lazy(g.edges, _Powers(PAIR.at(0.0)).word, g.K, 2, 1e-9)
    assert sol.status == "infeasible" and sol.dual_bound < 1e-9
    assert FrozenDwellTest(PAIR, 1, graphs=(g,), scale=False)(0.0).verdict == NOT_CERTIFIED


def test_cycle_boundary_certificate_beyond_the_gc_and_runs_graphs(input15):
    """At delta = -0.94 (N = 15, C = 4, input) the gc graph certifies nothing (nor does the runs
    graph: margin -0.107, measured, two minutes; the pieces of both stop at -0.9356 in
    data/dwell_c4.json); one matrix that decreases over each whole cycle does (a graph smaller
    than the default, for speed: 1 253 edges, about a minute)."""
    delta = -0.94
    assert not FrozenDwellTest(input15, 15, form="gc")(delta).certified
    test = FrozenDwellTest(input15, 15, graphs=(cycles_graph(15, am=30, bm=30, co=10, cc=10, f=5),))
    r = test(delta)
    assert r.verdict == CERTIFIED and r.graph.form == "cycles" and len(r.graph.edges) == 1253
    assert eig_margin(r.P, rebuilt(r.graph, test.modes, delta)) >= max(r.margin, 1e-5)
    # continuation: the next frozen solve starts from this certificate and its active edges
    assert len(test.active["cycles"]) < 60
    # chain pieces of the cycles certificate (a delta varying inside them): a narrow one holds
    m, floor = piece_margin(test.modes, r.graph, r.P, delta, 2e-6)
    assert m >= floor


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
