"""The shared linear algebra (:mod:`repswitch.robustness.linalg`) against numpy's definitions."""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.robustness.linalg import low_rank, sym

RNG = np.random.default_rng(7)


def test_sym_is_the_symmetric_part_of_a_matrix_and_of_each_matrix_of_a_stack():
    X = RNG.normal(size=(5, 5))
    assert np.array_equal(sym(X), (X + X.T) / 2) and np.array_equal(sym(X), sym(X).T)
    stack = RNG.normal(size=(3, 4, 4))
    assert np.array_equal(sym(stack), np.array([(M + M.T) / 2 for M in stack]))
    assert np.allclose(sym(X) + (X - X.T) / 2, X, rtol=0, atol=1e-15)  # symmetric + skew = X


def test_sym_of_a_complex_matrix_is_its_hermitian_part():
    H = RNG.normal(size=(2, 3, 3)) + 1j * RNG.normal(size=(2, 3, 3))
    S = sym(H)
    assert np.array_equal(S, np.array([(M + M.conj().T) / 2 for M in H]))
    assert np.array_equal(S, np.conj(np.swapaxes(S, 1, 2)))            # Hermitian: real eigenvalues
    assert np.allclose(np.linalg.eigvals(S[0]).imag, 0.0, atol=1e-12)
    assert np.array_equal(sym(H[0]), S[0]) and np.array_equal(sym(H[0]).imag.diagonal(), np.zeros(3))


def test_sym_of_a_cvxpy_expression_is_its_symmetric_part():
    import cvxpy as cp

    X = cp.Parameter((3, 3), value=RNG.normal(size=(3, 3)))
    assert np.allclose(sym(X).value, (X.value + X.value.T) / 2, rtol=0, atol=1e-15)


@pytest.mark.parametrize("rank", [0, 1, 2])
def test_low_rank_factors_reproduce_the_matrix_with_its_rank(rank):
    D = RNG.normal(size=(6, rank)) @ RNG.normal(size=(rank, 6)) if rank else np.zeros((6, 6))
    B, C = low_rank(D)
    assert B.shape == C.shape == (6, rank) == (6, np.linalg.matrix_rank(D))
    assert np.allclose(B @ C.T, D, atol=1e-12)
