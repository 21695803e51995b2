"""Dual (infeasibility) certificates of Lyapunov tests, checked without the solver (robustness.refute)."""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.closedloop import spectral_radius
from repswitch.robustness.dwell.barrier import solve_graph
from repswitch.robustness.refute.certificate import dual_bound


def test_scalar_condition_bound_is_exact():
    # P - 1.21 P > 0 has no solution; W = 1 gives G = 1 - 1.21: bound K n (-0.21) / trace = -0.21
    r = dual_bound([(0, np.array([[1.1]]), 0)], 1, [np.array([[1.0]])])
    assert r.bound == pytest.approx(-0.21, rel=1e-12) and r.refutes
    r = dual_bound([(0, np.array([[0.9]]), 0)], 1, [np.array([[1.0]])])
    assert r.bound == pytest.approx(0.19, rel=1e-12) and not r.refutes


def test_solver_weights_refute_a_pair_with_no_common_quadratic_lyapunov_function():
    a = 0.8
    A1, A2 = a * np.array([[1.0, 1.0], [0.0, 1.0]]), a * np.array([[1.0, 0.0], [1.0, 1.0]])
    assert max(spectral_radius(A1), spectral_radius(A2)) < 1 < spectral_radius(A1 @ A2)  # each stable, JSR > 1
    conds = [(0, A1, 0), (0, A2, 0)]
    sol = solve_graph(conds, 1, 2, target=1e-6, max_newton=200)
    r = dual_bound(conds, 1, sol.weights, sol.node_weights)
    assert r.refutes and r.bound < -0.1 and r.weight_min >= 0


def test_no_weights_refute_a_quadratically_stable_set():
    rng = np.random.default_rng(0)
    A1, A2 = 0.4 * np.array([[1.0, 1.0], [0.0, 1.0]]), 0.4 * np.array([[1.0, 0.0], [1.0, 1.0]])
    conds = [(0, A1, 0), (0, A2, 0)]
    assert solve_graph(conds, 1, 2, target=1e-6).margin > 0.1         # P = I works: ||A_i|| < 1
    for _ in range(200):                                               # weak duality: no W can refute
        Ys = [rng.normal(size=(2, 2)) for _ in range(3)]
        r = dual_bound(conds, 1, [Y @ Y.T for Y in Ys[:2]], [Ys[2] @ Ys[2].T])
        assert not r.refutes


def test_bad_weights_are_refused():
    conds = [(0, np.eye(2) * 0.5, 0)]
    with pytest.raises(ValueError, match="one matrix per condition"):
        dual_bound(conds, 1, [])
    with pytest.raises(ValueError, match="positive semidefinite"):
        dual_bound(conds, 1, [np.diag([1.0, -1.0])])
    with pytest.raises(ValueError, match="all zero"):
        dual_bound(conds, 1, [np.zeros((2, 2))])
    with pytest.raises(ValueError, match="finite square"):
        dual_bound(conds, 1, [np.full((2, 2), np.nan)])
