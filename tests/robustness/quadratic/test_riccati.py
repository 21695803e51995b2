"""The doubling Riccati solver (robustness.riccati) against scipy.linalg.solve_discrete_are."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.quadratic.kyp import MultiplierTest
from repswitch.robustness.quadratic.riccati import doubling_dare, solve_dare


def _dare_residual(A, B, Q, R, S, X):
    K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + S.T)
    return np.linalg.norm(A.T @ X @ A - X - (A.T @ X @ B + S) @ K + Q) / max(1.0, np.linalg.norm(X))


def test_doubling_matches_scipy_on_random_lq_problems():
    rng = np.random.default_rng(3)
    for n in (3, 10, 40):
        A = rng.normal(size=(n, n)) / np.sqrt(n)
        B = rng.normal(size=(n, 2))
        Y = rng.normal(size=(n, n))
        Q, R, S = Y @ Y.T + np.eye(n), np.eye(2), 0.1 * rng.normal(size=(n, 2))
        X = doubling_dare(A, B, Q, R, S)
        ref = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
        assert X is not None and np.linalg.norm(X - ref) <= 1e-10 * np.linalg.norm(ref)
        assert _dare_residual(A, B, Q, R, S, X) < 1e-9
        K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + S.T)       # stabilising
        assert max(abs(np.linalg.eigvals(A - B @ K))) < 1


def test_doubling_matches_scipy_on_the_kyp_equation_of_the_loop():
    # the equation MultiplierTest solves (indefinite Q and R) at N = 15, delta at the output
    test = MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output"))
    assert test(-0.325, 0.3).certified
    Pi = np.tensordot(test._pi.value, test._basis, axes=1)
    C, D, A, B = test.lft.C, test.lft.D, test.lft.A, test.lft.B
    n = A.shape[0]
    CD = np.block([[C, D], [np.zeros((2, n)), np.eye(2)]])
    Th = CD.T @ Pi @ CD
    converged = 0
    for eta in (1e-4, 1e-5, 1e-6, 1e-7):
        args = (A, B, -(Th[:n, :n] + eta * np.eye(n)), -Th[n:, n:], -Th[:n, n:])
        X, ref = doubling_dare(*args), scipy.linalg.solve_discrete_are(*args[:4], s=args[4])
        # with indefinite Q and R the doubling need not converge (then solve_dare is scipy's);
        # when it does, it is scipy's solution
        if X is not None:
            converged += 1
            assert np.linalg.norm(X - ref) <= 1e-10 * np.linalg.norm(ref)
        assert np.linalg.norm(solve_dare(*args) - ref) <= 1e-10 * np.linalg.norm(ref)
    assert converged >= 2


def test_no_stabilising_solution_falls_back_to_scipy():
    # A = 2 with no input: no stabilising solution; the doubling gives up, scipy raises as before
    A, B = np.array([[2.0]]), np.zeros((1, 1))
    Q, R, S = np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1))
    assert doubling_dare(A, B, Q, R, S) is None
    with pytest.raises((np.linalg.LinAlgError, ValueError)):
        solve_dare(A, B, Q, R, S)
    assert doubling_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((1, 1)), np.zeros((2, 1))) is None  # R singular
