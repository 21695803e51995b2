"""Frozen and time-varying dwell-time tests (repswitch.robustness.dwell.lyapunov).

References: certificates are re-checked by ``eigvalsh`` on conditions rebuilt with
``numpy.linalg.matrix_power`` (the ``rebuilt_conditions`` and ``eig_margin`` fixtures), a pair
of 2 x 2 modes has a known answer, and the intervals are compared with (16).
"""
import time

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import AffineModes, loop_polytope
from repswitch.robustness.bounds.falsify import dwell_worst_sequence
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED
from repswitch.robustness.dwell.barrier import GraphSolution
from repswitch.robustness.dwell.continuation import piece_margin
from repswitch.robustness.dwell.graphs import cycles_graph, gc_graph, runs_graph
from repswitch.robustness.dwell.lazy import solve_lazy
from repswitch.robustness.dwell.lyapunov import Powers, FrozenDwellTest, TimeVaryingDwellTest
from repswitch.robustness.quadratic.kyp import MultiplierTest


# Individually stable (eigenvalues +-sqrt(0.2)); A1 A2 = diag(4, 0.01): alternating grows like 2^k.
# A2^2 = 0.2 I, so once closed runs last >= 2 samples every cycle contracts.
A1 = np.array([[0.0, 2.0], [0.1, 0.0]])
A2 = np.array([[0.0, 0.1], [2.0, 0.0]])
PAIR = AffineModes.certain(A1, A2)


def test_pair_arbitrary_switching_destabilises_dwell_two_certifies(eig_margin, rebuilt_conditions):
    w = dwell_worst_sequence(PAIR, 0.0, 1, open_lengths=[1, 2, 3], closed_lengths=[1, 2, 3])
    assert w.destabilising and w.growth == pytest.approx(2.0, rel=1e-12)   # rho(A2 A1)^(1/2) = sqrt(4)
    assert FrozenDwellTest(PAIR, 1, form="gc", scale=False)(0.0).verdict != CERTIFIED
    for form in ("gc", "runs"):
        test = FrozenDwellTest(PAIR, 2, form=form, scale=False)
        r = test(0.0)
        assert r.verdict == CERTIFIED
        assert eig_margin(r.P, rebuilt_conditions(r.graph, PAIR, 0.0)) >= r.margin
    assert not dwell_worst_sequence(PAIR, 0.0, 2).destabilising


def test_the_pair_is_certified_with_dwell_two_and_refuted_by_a_checked_dual_with_dwell_one(eig_margin, rebuilt_conditions):
    ok = FrozenDwellTest(PAIR, 2, graphs=(cycles_graph(2, am=4, bm=4, co=3, cc=3, f=2),), scale=False)(0.0)
    assert ok.verdict == CERTIFIED
    assert eig_margin(ok.P, rebuilt_conditions(ok.graph, PAIR, 0.0)) >= ok.margin
    g = cycles_graph(1, am=4, bm=4, co=3, cc=3, f=2)   # the cycle (1, 1) grows like rho(A2 A1) = 4
    sol = solve_lazy(g.edges, Powers(PAIR.at(0.0)).word, g.K, 2, 1e-9)
    assert sol.status == "infeasible" and sol.dual_bound < 1e-9
    assert FrozenDwellTest(PAIR, 1, graphs=(g,), scale=False)(0.0).verdict == NOT_CERTIFIED


def test_frozen_certificate_n15_rechecked_by_the_first_graph(output15, eig_margin, rebuilt_conditions):
    """Inside the interval of (16) the Geromel-Colaneri graph (the first of "auto") certifies within
    its Newton budget, so the runs graph is never solved; re-checked in both coordinates."""
    test = FrozenDwellTest(output15, 15)
    r = test(0.3)
    assert r.verdict == CERTIFIED and r.graph.form == "gc" and r.iterations <= test.max_newton
    conds = rebuilt_conditions(r.graph, test.modes, 0.3)
    assert eig_margin(r.P, conds) >= r.margin
    assert eig_margin(r.P, conds) == pytest.approx(r.checked_margin, rel=1e-6)
    # in the raw coordinates of the loop (z = S x): P_raw = S' P S satisfies the same inequalities
    S = test.scaling
    for i, M, j in rebuilt_conditions(r.graph, output15, 0.3):
        F = S.T @ r.P[i] @ S - M.T @ S.T @ r.P[j] @ S @ M
        assert np.linalg.eigvalsh(0.5 * (F + F.T))[0] > 0


@pytest.mark.slow
def test_beyond_the_quadratic_interval_needs_the_runs_graph(input8, eig_margin, rebuilt_conditions):
    """N = 8, C = 4: delta = 0.46 is beyond what (16) certifies from 0 (about 0.415) and beyond the
    reach of the gc graph (about 0.453), inside the spectral bound 0.482: the runs graph certifies it."""
    delta = 0.46
    assert not MultiplierTest(input8)(0.0, delta).certified
    small = runs_graph(8, am=3, bm=2, co=6, cc=2, f=2)            # 52 edges: a faster test than the default's
    test = FrozenDwellTest(input8, 8, graphs=[gc_graph(8), small])
    r = test(delta)
    assert r.verdict == CERTIFIED and r.graph is small
    assert eig_margin(r.P, rebuilt_conditions(small, test.modes, delta)) >= r.margin
    assert FrozenDwellTest(input8, 8, form="gc")(delta).verdict != CERTIFIED   # gc alone falls short


def test_unstable_mode_is_never_certified(output15):
    r = FrozenDwellTest(output15, 15)(0.6)   # closed mode unstable beyond 0.5016
    assert r.verdict == NOT_CERTIFIED and r.P == []


def test_a_certificate_of_16_seeds_every_graph(output15, eig_margin, rebuilt_conditions):
    """seed(P) of a common quadratic certificate (16) on [-0.325, 0.3] satisfies every condition
    (D1) of the gc and runs graphs at both ends (rebuilt with matrix_power, checked by eigvalsh),
    and the frozen solve started from it certifies."""
    kt = MultiplierTest(output15)
    r = kt(-0.325, 0.3)
    assert r.certified
    P = kt.scaling.T @ r.P[0] @ kt.scaling                      # the plant's coordinates
    for graph in (gc_graph(15), runs_graph(15)):
        test = FrozenDwellTest(output15, 15, graphs=(graph,))
        seed = test.seed(P)
        assert len(seed) == graph.K
        for delta in (-0.325, 0.3):
            assert eig_margin(seed, rebuilt_conditions(graph, test.modes, delta)) > 0
    test = FrozenDwellTest(output15, 15, form="gc")
    res = test(0.3, starts=test.seed(P))
    assert res.certified
    assert eig_margin(res.P, rebuilt_conditions(gc_graph(15), test.modes, 0.3)) >= res.margin


@pytest.mark.slow
def test_time_varying_dwell_certifies_the_quadratic_interval(eig_margin):
    """A delta varying in [-0.325, 0.3] (a polytope of (16), N = 8) under the dwell: clock-dependent certificate."""
    tv = TimeVaryingDwellTest(loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="output"), 8)
    r = tv(-0.325, 0.3)
    assert r.certified
    conds = []  # independent: every single-step edge at both vertices, rebuilt from the modes
    for d in (-0.325, 0.3):
        mats = tv.modes.at(d)
        conds += [(e.source, mats[e.runs[0][0]], e.target) for e in r.graph.edges]
    assert len(r.P) == 9 and eig_margin(r.P, conds) >= r.margin
    assert not tv(-0.3, 0.6).certified  # beyond the open mode's spectral bound (0.482)


@pytest.mark.slow
def test_interior_point_certifies_where_the_barrier_stops(input8, eig_margin, rebuilt_conditions):
    # N = 8, C = 4, delta at the input, gc graph, -0.915: beyond the barrier method from scratch
    # within 20 Newton steps, certified by interior point (margin ~2e-5) and re-checked on
    # conditions rebuilt here
    delta = -0.915
    barrier = FrozenDwellTest(input8, 8, form="gc", max_newton=20)(delta)
    assert not barrier.certified
    test = FrozenDwellTest(input8, 8, form="gc", interior=True, max_newton=20)
    once = test(delta, interior=False)                            # the barrier only, for this call
    assert once.verdict == barrier.verdict and once.solver == "dwell-gc/barrier" and test.interior_failures == 0
    r = test(delta)
    assert r.verdict == CERTIFIED and r.solver == "dwell-gc/interior"
    assert test.solver == "dwell-gc/barrier+interior"
    Ps = [test.scaling.T @ P @ test.scaling for P in r.P]         # back to the coordinates of the modes
    m = eig_margin(Ps, rebuilt_conditions(gc_graph(8), input8, delta))
    assert 1e-5 < r.checked_margin < 1e-4 and m > 0
    assert test.last["gc"] is not None                            # the next barrier solve starts from it


def test_interior_point_is_given_up_after_consecutive_failures(input15, monkeypatch):
    # a continuation moving outward: after INTERIOR_FAILURES solves without a certificate, no more
    from repswitch.robustness.dwell import lyapunov as dwell

    calls = []

    def failing(conds, K, n):
        calls.append(1)
        return GraphSolution([np.eye(n)] * K, -1.0, np.inf, "optimal", 1, 0.0)

    monkeypatch.setattr(dwell, "solve_graph_interior", failing)
    test = FrozenDwellTest(input15, 15, form="gc", interior=True, max_newton=5)   # the barrier fails, cheaply
    for _ in range(dwell.INTERIOR_FAILURES + 2):
        assert not test(-0.95).certified
    assert len(calls) == dwell.INTERIOR_FAILURES == 2


@pytest.mark.slow
def test_cycle_boundary_certificate_beyond_the_gc_and_runs_graphs(input8, eig_margin, rebuilt_conditions):
    """At delta = -0.93 (N = 8, C = 4, input) the gc graph certifies nothing; one matrix that
    decreases over each whole cycle does (a cycles graph much smaller than the default: 161 edges)."""
    delta = -0.93
    assert not FrozenDwellTest(input8, 8, form="gc")(delta).certified
    test = FrozenDwellTest(input8, 8, graphs=(cycles_graph(8, am=10, bm=10, co=4, cc=4, f=2),))
    g = test.graphs[0]
    early = solve_lazy(g.edges, Powers(test.modes.at(delta)).word, g.K, test.modes.n, 1e-9,
                       deadline=time.perf_counter())   # a deadline already passed: one round, undecided
    assert early.status == "time_limit" and early.rounds == 1 and early.margin < 1e-9
    r = test(delta)
    assert r.verdict == CERTIFIED and r.graph.form == "cycles" and len(r.graph.edges) == 161
    assert eig_margin(r.P, rebuilt_conditions(r.graph, test.modes, delta)) >= max(r.margin, 1e-5)
    # continuation: the next frozen solve starts from this certificate and its active edges
    assert len(test.active["cycles"]) < 60
    # chain pieces of the cycles certificate (a delta varying inside them): a narrow one holds
    m, floor = piece_margin(test.modes, r.graph, r.P, delta, 2e-6)
    assert m >= floor
