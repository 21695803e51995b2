"""Intervals between interpolated frozen certificates (repswitch.robustness.dwell.path).

The bounds are checked against independent computations: the conditions rebuilt with
``matrix_power`` at sampled ``delta`` (the bound must lie below every sample), the Taylor
coefficients of a word expanded by brute force over the derivative positions (the chain bound
must lie above them), and, at ``N = 15``, an interval the chain pieces cannot cover.
"""
import itertools

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from repswitch.robustness.dwell.continuation import piece_margin
from repswitch.robustness.dwell.graphs import Edge, gc_graph
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.dwell.path import Derivatives, NormTables, cover_segment, segment_margins
from repswitch.robustness.linalg import low_rank
from repswitch.robustness.polytope import AffineModes


EDGES = (Edge(0, ((0, 1),), 0), Edge(0, ((0, 2), (1, 3)), 1), Edge(1, ((1, 3),), 0), Edge(1, ((1, 1),), 1))


def small_system(seed):
    """Two stable modes of order 4, rank-one derivatives, and two positive definite node matrices
    at each end of ``[-0.1, 0.1]``."""
    rng = np.random.default_rng(seed)
    A0 = []
    for _ in range(2):
        A = rng.standard_normal((4, 4))
        A0.append(0.8 * A / np.max(np.abs(np.linalg.eigvals(A))))
    Ad = [0.3 * np.outer(rng.standard_normal(4), rng.standard_normal(4)) for _ in range(2)]
    modes = AffineModes(tuple(A0), tuple(Ad))
    ends = []
    for _ in range(2):
        Ps = []
        for _ in range(2):
            X = rng.standard_normal((4, 4))
            Ps.append(X @ X.T + 0.5 * np.eye(4))
        ends.append(Ps)
    return modes, ends[0], ends[1]


def sampled_margins(modes, edges, Pa, Pb, da, db, center, s, samples=41):
    """``min over sampled delta of lambda_min(W F_e(delta) W) lambda_min(P_i(c)) / sc`` per edge,
    with ``F_e`` rebuilt by ``matrix_power`` and ``W`` by ``scipy.linalg.sqrtm``."""
    n = modes.n
    theta = (center - da) / (db - da)
    Pc = [(1 - theta) * A + theta * B for A, B in zip(Pa, Pb)]
    sc = max(sum(np.trace(P) for P in Q) / (len(Q) * n) for Q in (Pa, Pb))
    out = np.full(len(edges), np.inf)
    for d in np.linspace(center - s, center + s, samples):
        th = (d - da) / (db - da)
        P = [(1 - th) * A + th * B for A, B in zip(Pa, Pb)]
        mats = modes.at(d)
        for k, e in enumerate(edges):
            M = np.eye(n)
            for m, length in e.runs:
                M = np.linalg.matrix_power(mats[m], length) @ M
            W = np.linalg.inv(np.real(scipy.linalg.sqrtm(Pc[e.source])))
            F = P[e.source] - M.T @ P[e.target] @ M
            lam = np.linalg.eigvalsh(W @ F @ W)[0] * np.linalg.eigvalsh(Pc[e.source])[0] / sc
            out[k] = min(out[k], lam)
    return out


@settings(max_examples=25)
@given(seed=st.integers(0, 10_000), frac=st.floats(0.05, 1.0))
def test_segment_bound_lies_below_every_sample(seed, frac):
    modes, Pa, Pb = small_system(seed)
    s = 0.05 * frac
    center = -0.1 + s + (0.2 - 2 * s) * 0.37
    bound, floor, nodes = segment_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, center, s)
    sampled = sampled_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, center, s)
    assert nodes > 0 and np.all(floor < 1e-12)
    assert np.all(bound <= sampled + 1e-12)


def test_segment_bound_is_exact_at_zero_width_and_tight_for_narrow_segments():
    modes, Pa, Pb = small_system(3)
    exact = sampled_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, 0.02, 0.0, samples=1)
    b0 = segment_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, 0.02, 0.0)[0]
    assert b0 == pytest.approx(exact, rel=1e-9, abs=1e-12)
    b = segment_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, 0.02, 1e-4)[0]
    true = sampled_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, 0.02, 1e-4)
    assert np.all(b <= true) and np.all(true - b < 1e-3 * np.abs(exact) + 1e-6)


def brute_force_coefficients(modes, runs, center, V, W, kmax):
    """``||V T_k W||`` for ``k = 0..kmax``: ``T_k`` summed over every set of ``k`` steps whose factor is ``D_m``."""
    mats, Ds = modes.at(center), modes.Ad
    steps = [m for m, length in runs for _ in range(length)]
    out = []
    for k in range(kmax + 1):
        T = np.zeros((modes.n, modes.n))
        for pos in itertools.combinations(range(len(steps)), k):
            X = np.eye(modes.n)
            for t, m in enumerate(steps):
                X = (Ds[m] if t in pos else mats[m]) @ X
            T += X
        out.append(np.linalg.norm(V @ T @ W, 2))
    return np.array(out)


@pytest.mark.parametrize("runs", [((0, 3), (1, 4)), ((1, 6),), ((0, 7),)])
def test_chain_tail_bound_dominates_the_brute_force_expansion(runs):
    modes, Pa, _ = small_system(11)
    V, W = np.real(scipy.linalg.sqrtm(Pa[1])), np.linalg.inv(np.real(scipy.linalg.sqrtm(Pa[0])))
    der = Derivatives(modes.at(0.03), modes.Ad, 7)
    tables = NormTables(der, [low_rank(D) for D in modes.Ad], [V, V], [W, W], 7, 7)
    L = sum(k for _, k in runs)
    norms = brute_force_coefficients(modes, runs, 0.03, V, W, L)
    a = sum(k for m, k in runs if m == 0)
    # the k <= 2 coefficients of the product rule are the brute-force ones
    M, M1, M2 = der.word(runs)
    for k, X in enumerate((M, M1, 0.5 * M2)):
        assert np.linalg.norm(V @ X @ W, 2) == pytest.approx(norms[k], rel=1e-10)
    for s in (0.01, 0.1, 0.5):
        tail = tables.tails(a, L - a, 0, 1, s)
        k = np.arange(3, L + 1)
        exact = [np.sum(norms[3:] * s ** (k - r) * np.array([np.prod(range(kk - r + 1, kk + 1)) for kk in k]))
                 for r in range(3)]
        assert np.all(tail >= np.array(exact) * (1 - 1e-12))
        assert tail[0] < 50 * exact[0] + 1e-300   # a bound, not a blanket: within a modest factor here


def test_cover_rejects_matrices_that_do_not_certify():
    modes, Pa, Pb = small_system(5)
    ok, segments, worst = cover_segment(modes, EDGES, Pa, Pb, -0.1, 0.1, 1e-9, 1e-3)
    assert not ok and worst == -np.inf and segments >= 1   # random matrices are no certificate


def test_bad_segment_and_words_are_refused():
    modes, Pa, Pb = small_system(1)
    with pytest.raises(ValueError, match="must lie in"):
        segment_margins(modes, EDGES, Pa, Pb, -0.1, 0.1, 0.09, 0.05)
    with pytest.raises(ValueError, match="delta_a != delta_b"):
        segment_margins(modes, EDGES, Pa, Pb, 0.1, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="two switch modes"):
        segment_margins(AffineModes.certain(*modes.A0, modes.A0[0]), EDGES, Pa, Pb, -0.1, 0.1, 0.0, 0.01)
    with pytest.raises(ValueError, match="open run then a closed one"):
        segment_margins(modes, (Edge(0, ((1, 2), (0, 1)), 0),), Pa, Pb, -0.1, 0.1, 0.0, 0.01)


@pytest.mark.slow
def test_path_covers_what_fixed_matrices_cannot_n15(input15):
    """gc graph at N = 15, C = 4, input: between two frozen certificates 0.002 apart, neither end's
    fixed matrix pair (a chain piece of dwell) covers [-0.932, -0.93]; the interpolated pair covers
    all of it, re-checked at sampled delta on matrix_power conditions."""
    test = FrozenDwellTest(input15, 15, form="gc")
    ra, rb = test(-0.93), test(-0.932)                     # the second warm-started from the first
    assert ra.certified and rb.certified
    edges = gc_graph(15).edges
    assert max(piece_margin(test.modes, gc_graph(15), r.P, -0.931, 0.001)[0] for r in (ra, rb)) < 0
    ok, segments, worst = cover_segment(test.modes, edges, ra.P, rb.P, -0.93, -0.932, 1e-9, 1e-6)
    assert ok and worst > 0
    sampled = sampled_margins(test.modes, edges, ra.P, rb.P, -0.93, -0.932, -0.931, 0.001, samples=21)
    assert np.all(sampled >= worst)
