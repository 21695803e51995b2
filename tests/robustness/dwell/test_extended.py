"""The extended-precision re-check of dwell certificates (repswitch.robustness.dwell.extended).

References are exact: the conditions ``P_i - M' P_j M`` are formed in rational arithmetic
(:class:`fractions.Fraction`) from the very double matrices given, then rounded once to double.
"""
from fractions import Fraction

import numpy as np
import pytest

import repswitch.robustness.dwell.lyapunov as dwell
from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.certificate import CERTIFIED, recheck
from repswitch.robustness.dwell.graphs import Edge, gc_graph
from repswitch.robustness.dwell.lyapunov import rounding_floor, Powers
from repswitch.robustness.dwell.extended import GAIN, extended_margin

needs_long = pytest.mark.skipif(GAIN <= 1.0, reason="numpy.longdouble is double on this platform")


def _exact(X):
    return [[Fraction(float(x)) for x in row] for row in np.asarray(X)]


def _mul(X, Y):
    return [[sum(a * b for a, b in zip(row, col)) for col in zip(*Y)] for row in X]


def _exact_margin(Ps, mats, edges):
    """The margin from conditions formed exactly, rounded once to double, then ``eigvalsh``."""
    n = Ps[0].shape[0]
    Ps = [0.5 * (P + P.T) for P in Ps]
    scale = sum(np.trace(P) for P in Ps) / (len(Ps) * n)
    A = [_exact(X) for X in mats]
    worst = min(np.linalg.eigvalsh(P)[0] for P in Ps)
    for e in edges:
        M = _exact(np.eye(n))
        for m, k in e.runs:
            for _ in range(k):
                M = _mul(A[m], M)
        Mt = [list(r) for r in zip(*M)]
        F = [[p - q for p, q in zip(r1, r2)] for r1, r2 in
             zip(_exact(Ps[e.source]), _mul(Mt, _mul(_exact(Ps[e.target]), M)))]
        Fd = np.array([[float(x) for x in row] for row in F])
        worst = min(worst, np.linalg.eigvalsh(0.5 * (Fd + Fd.T))[0])
    return worst / scale


def _nonnormal(n=4, k=6, c=0.05):
    """A Jordan-like mode (``||A^k||`` about 1e4) and a certificate whose conditions are ``c I``."""
    A = 0.5 * np.eye(n) + np.diag(np.full(n - 1, 4.0), 1)
    M = np.linalg.matrix_power(A, k)
    P1 = np.eye(n)
    P0 = M.T @ M + c * np.eye(n)  # exact: dyadic entries, no rounding
    return A, M, P0, P1


@needs_long
def test_extended_margin_matches_exact_arithmetic_on_a_random_graph():
    rng = np.random.default_rng(7)
    n = 5
    mats = [0.4 * rng.standard_normal((n, n)) for _ in range(2)]
    Ps = []
    for _ in range(2):
        X = rng.standard_normal((n, n))
        Ps.append(X @ X.T + 3.0 * np.eye(n))
    edges = list(gc_graph(3).edges) + [Edge(0, ((0, 2), (1, 3)), 1)]
    margin, floor = extended_margin(Ps, mats, edges)
    ref = _exact_margin(Ps, mats, edges)
    assert abs(margin - ref) <= floor
    assert floor < 1e-13  # only double's own rounding of F and eigvalsh remain


def _skewed(c):
    """``M = A^4`` of norm 1024 mapping into a direction where ``P_j`` is small (2^-20), and a
    ``P_i`` with ``P_i - M' P_j M = c I``: ``||M||^2 ||P_j||`` is a million times ``||P_i||``."""
    A = np.array([[0.5, 0.0], [2.0 ** 14, 0.5]])
    M = np.linalg.matrix_power(A, 4)  # [[1/16, 0], [2^11, 1/16]]: exact
    Pj = np.diag([1.0, 2.0 ** -20])
    return A, [M.T @ Pj @ M + c * np.eye(2), Pj]


@needs_long
def test_extended_floor_decides_what_the_double_floor_cannot():
    edges = [Edge(0, ((0, 4),), 1)]
    for c in (1e-9, -1e-9):
        A, P = _skewed(c)
        conds = [(0, np.linalg.matrix_power(A, 4), 1)]
        margin, floor = extended_margin(P, [A, A], edges)
        ref = _exact_margin(P, [A, A], edges)
        assert abs(margin - ref) <= floor
        assert floor < abs(ref) < rounding_floor(P, conds)  # undecided in double, decided here
        assert (margin > floor) == (c > 0)


def test_the_floor_bounds_doubles_actual_rounding_of_a_long_non_normal_word():
    """The same bounds in double precision cover the rounding one sees against exact arithmetic,
    and are not vacuous (within 1e4 times of it: 1.5e3 here)."""
    rng = np.random.default_rng(11)
    n = 4
    A = 0.6 * np.eye(n) + np.diag(rng.uniform(2.0, 3.0, n - 1), 1) + 1e-3 * rng.standard_normal((n, n))
    edges = [Edge(0, ((0, 12),), 1)]
    M = np.linalg.matrix_power(A, 12)
    X = rng.standard_normal((n, n))
    Pj = X @ X.T + np.eye(n)
    P = [M.T @ Pj @ M + np.eye(n), Pj]
    ref = _exact_margin(P, [A, A], edges)
    margin, floor = extended_margin(P, [A, A], edges, dtype=np.float64)
    assert 0.0 < abs(margin - ref) <= floor < 1e4 * abs(margin - ref)


def test_extended_margin_of_bad_input_is_not_a_certificate():
    A, M, P0, P1 = _nonnormal()
    bad = P0.copy()
    bad[0, 0] = np.nan
    assert extended_margin([bad, P1], [A, A], [Edge(0, ((0, 6),), 1)]) == (-np.inf, np.inf)
    assert extended_margin([-P0, -P1], [A, A], [Edge(0, ((0, 6),), 1)]) == (-np.inf, np.inf)


def test_extended_words_equal_the_double_words():
    rng = np.random.default_rng(3)
    mats = [0.3 * rng.standard_normal((6, 6)) for _ in range(2)]
    Ps = [np.eye(6), 2.0 * np.eye(6)]
    edges = list(gc_graph(4).edges)
    pw = Powers(mats)
    conds = [(e.source, pw.word(e.runs), e.target) for e in edges]
    margin, floor = extended_margin(Ps, mats, edges)
    assert abs(margin - recheck(Ps, conds)) <= rounding_floor(Ps, conds) + floor


@needs_long
@pytest.mark.slow
def test_a_frozen_test_decides_within_doubles_floor_by_the_extended_check(monkeypatch):
    """The double floor raised above every margin (as at N = 125): the frozen test then accepts a
    gc certificate on the extended check alone, and still refuses what is not one."""
    modes = loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="input")
    plain = dwell.FrozenDwellTest(modes, 15, form="gc")(0.3)
    assert plain.verdict == CERTIFIED and "longdouble" not in plain.message
    monkeypatch.setattr(dwell, "rounding_floor", lambda Ps, conds: 1.0)
    test = dwell.FrozenDwellTest(modes, 15, form="gc")
    r = test(0.3)
    assert r.verdict == CERTIFIED and "formed in longdouble" in r.message
    conds = test.conditions(0.3)
    assert r.checked_margin == pytest.approx(recheck(r.P, conds), rel=1e-9)
    assert test(0.48).verdict != CERTIFIED  # beyond what the gc graph certifies (test_dwell)
