"""The barrier method for graph Lyapunov problems (repswitch.robustness.dwell.barrier).

References: margins re-checked by ``eigvalsh`` on conditions rebuilt here, the Hessian's node
blocks formed explicitly, and the preconditioner's inverse by ``numpy.linalg.solve``.
"""
import numpy as np
import pytest

from repswitch.robustness.certificate import recheck
from repswitch.robustness.dwell.barrier import Barrier, NEAR, solve_graph
from repswitch.robustness.dwell.graphs import gc_graph
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.quadratic.kyp import MultiplierTest


def test_a_warm_start_that_is_a_certificate_is_never_lost(output15, eig_margin, rebuilt_conditions):
    """solve_graph(warm=True) from a certificate (the seed of (16) at delta = 0.3): still a
    certificate after one Newton step, and at least as good as the start after the full budget."""
    kt = MultiplierTest(output15)
    r = kt(-0.325, 0.3)
    test = FrozenDwellTest(output15, 15, form="gc")
    seed = test.seed(kt.scaling.T @ r.P[0] @ kt.scaling)
    conds = rebuilt_conditions(gc_graph(15), test.modes, 0.3)
    start = eig_margin(seed, conds)
    assert start > 0
    one = solve_graph(conds, 2, test.modes.n, starts=seed, target=1e-9, max_newton=1, warm=True)
    assert eig_margin(one.P, conds) > 0
    full = solve_graph(conds, 2, test.modes.n, starts=seed, target=1e-9, max_newton=60, warm=True)
    assert eig_margin(full.P, conds) >= start


@pytest.mark.slow
def test_block_jacobi_preconditioner_certifies_near_the_gc_boundary(input15, eig_margin, rebuilt_conditions):
    # -0.9355 lies 1e-4 inside the interior-point limit of the gc graph (-0.9356): certified by the
    # preconditioned barrier from scratch (re-checked on conditions rebuilt here), not by the plain
    # conjugate gradients with the same budget of Newton steps
    delta = -0.9355
    test = FrozenDwellTest(input15, 15, form="gc")
    conds = test.conditions(delta, gc_graph(15))
    with_ = solve_graph(conds, 2, test.modes.n, max_newton=60)
    without = solve_graph(conds, 2, test.modes.n, max_newton=60, block_jacobi=False)
    Ps = [test.scaling.T @ P @ test.scaling for P in with_.P]
    assert eig_margin(Ps, rebuilt_conditions(gc_graph(15), input15, delta)) > 1e-7
    assert with_.margin > 1e-7 and without.margin < 0


@pytest.mark.slow
def test_a_continuation_starts_the_barrier_just_below_the_last_margin(input15):
    # the certificate of -0.92 violates the gc conditions of -0.921 (margin about -5e-5): started just
    # below that margin (warm) the solve certifies -0.921 in a few Newton steps, from one unit below
    # (the path from far inside) in several times more; both re-checked
    test = FrozenDwellTest(input15, 15, form="gc")
    a = [test(d) for d in (-0.90, -0.91, -0.92)][-1]
    conds = test.conditions(-0.921, gc_graph(15))
    assert -NEAR < recheck(a.P, conds) < 0
    near = solve_graph(conds, 2, test.modes.n, starts=a.P, target=1e-9, polish=6, warm=True)
    far = solve_graph(conds, 2, test.modes.n, starts=a.P, target=1e-9, polish=6)
    assert recheck(near.P, conds) >= 1e-9 and recheck(far.P, conds) >= 1e-9
    assert 3 * near.iterations < far.iterations


def test_block_jacobi_preconditioner_inverts_a_majorant_of_the_node_blocks():
    # without self-loops the Hessian's node block is X -> mu sum_a W_a X W_a (W_a: the source cone's
    # inverse, M F^-1 M' of the entering condition, the node cone's inverse); the preconditioner is
    # the inverse of X -> mu S X S, S = sum_a W_a, and sum_a W_a (x) W_a <= S (x) S <= m sum_a W_a (x) W_a
    rng = np.random.default_rng(3)
    n, mu = 5, 0.7
    M0, M1 = 0.15 * rng.standard_normal((2, n, n))
    bar = Barrier([(0, M0, 1), (1, M1, 0)], 2, n)
    invs = bar.inverses(np.array([np.eye(n) * 2.0, np.eye(n) * 1.5]), -0.5)
    W = [[invs[0], M1 @ invs[1] @ M1.T, invs[2]], [invs[1], M0 @ invs[0] @ M0.T, invs[3]]]
    S = [sum(Wk) for Wk in W]
    prec = bar.preconditioner(invs, mu)
    for k in range(2):
        X = rng.standard_normal((n, n))
        X = X + X.T
        V = np.zeros((2, n, n))
        V[k] = X
        H, _ = bar.hess(invs, mu, V, 0.0)
        assert np.allclose(H[k], mu * sum(Wa @ X @ Wa for Wa in W[k]), rtol=1e-10, atol=1e-12)
        block = sum(float(np.vdot(X, Wa @ X @ Wa)) for Wa in W[k])
        assert block <= float(np.vdot(X, S[k] @ X @ S[k])) <= 3 * block
    Y = rng.standard_normal((2, n, n))
    Y = bar.project(Y + Y.transpose(0, 2, 1))
    R, rt = prec(Y, 2.0)
    expect = bar.project(np.array([np.linalg.solve(S[k], np.linalg.solve(S[k], Y[k]).T) for k in range(2)]) / mu)
    assert np.allclose(R, expect, rtol=1e-9, atol=1e-12)
    assert rt == pytest.approx(2.0 / (mu * sum(np.trace(F @ F) for F in invs[:2])))
