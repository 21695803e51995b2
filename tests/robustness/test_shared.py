"""The unit-circle subspace two modes share (repswitch.robustness.shared), on modes built with a known
invariant subspace: block upper triangular in a seeded orthonormal basis ``[Q_V, Q_W]``, the same unit-circle
block on ``Q_V`` in both modes, different couplings and quotients.  The memory gate's own modes are checked
against the roots of its memory polynomial in tests/test_switching.py."""
import numpy as np

from repswitch.robustness.shared import shared_subspace

THETA = 0.3


def _modes(top, seed=0):
    """``A_i = Q [[top, T12_i], [0, T22_i]] Q'`` for a 3 x 3 ``top``: mode 1's quotient stable, mode 2's with
    the eigenvalue 1 (as the reference's repetition of the memory gate)."""
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.standard_normal((6, 6)))[0]
    quotients = (np.triu(rng.standard_normal((3, 3)), 1) + np.diag([0.5, -0.2, 0.7]),
                 np.triu(rng.standard_normal((3, 3)), 1) + np.diag([1.0, 0.1, -0.4]))
    A = []
    for T22 in quotients:
        T = np.zeros((6, 6))
        T[:3, :3], T[:3, 3:], T[3:, 3:] = top, rng.standard_normal((3, 3)), T22
        A.append(Q @ T @ Q.T)
    return Q, A


def _rotation_and_minus_one():
    top = np.zeros((3, 3))
    top[:2, :2] = [[np.cos(THETA), -np.sin(THETA)], [np.sin(THETA), np.cos(THETA)]]
    top[2, 2] = -1.0
    return top


def test_the_shared_subspace_is_the_common_unit_circle_block():
    Q, (A1, A2) = _modes(_rotation_and_minus_one())
    shared = shared_subspace(A1, A2)
    assert shared.V.shape == (6, 3) and shared.W.shape == (6, 3)
    assert np.allclose(shared.V @ shared.V.T, Q[:, :3] @ Q[:, :3].T, atol=1e-12)     # span of Q_V
    assert np.allclose(shared.V.T @ shared.W, 0.0, atol=1e-12)
    assert shared.residual < 1e-14
    expected = np.array([np.exp(1j * THETA), np.exp(-1j * THETA), -1.0])
    assert np.allclose(np.sort_complex(shared.eigenvalues), np.sort_complex(expected), atol=1e-12)
    # the closest pair is e^(+-i theta): 2 sin(theta) apart
    assert np.isclose(shared.separation, 2 * np.sin(THETA), rtol=1e-12)


def test_a_second_mode_that_acts_otherwise_on_the_subspace_has_its_residual():
    Q, (A1, A2) = _modes(_rotation_and_minus_one())
    c = 0.1
    A2 = A2 + c * np.outer(Q[:, 3], Q[:, 0])         # moves Q_V e_1 out of V: ||(A2 - A1) V||_F = c
    shared = shared_subspace(A1, A2)
    scale = max(np.abs(A1).max(), np.abs(A2).max(), 1.0)
    # the largest of the 18 entries of a matrix of Frobenius norm c lies in [c / sqrt(18), c]
    assert c / np.sqrt(18) / scale - 1e-14 <= shared.residual <= c / scale + 1e-14


def test_a_jordan_block_on_the_circle_shows_as_a_vanishing_separation():
    top = np.diag([1.0, 1.0, -1.0])
    top[0, 1] = 1.0
    _, (A1, A2) = _modes(top)
    shared = shared_subspace(A1, A2)
    assert shared.V.shape[1] == 3 and shared.residual < 1e-13
    # a double eigenvalue 1 without two eigenvectors: the computed pair is about sqrt(eps) apart
    assert shared.separation < 1e-6


def test_modes_without_unit_circle_eigenvalues_share_nothing():
    _, (A1, A2) = _modes(np.diag([0.9, -0.5, 0.2]))
    shared = shared_subspace(A1, A2)
    assert shared.V.shape == (6, 0) and shared.W.shape == (6, 6)
    assert shared.residual == 0.0 and shared.eigenvalues.size == 0 and shared.separation == np.inf
