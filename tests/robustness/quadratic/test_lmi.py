"""The LMI tests in cvxpy (:class:`repswitch.robustness.quadratic.lmi.LMITest`) against closed forms: scalar modes,
where (16) holds iff every vertex has modulus below one, and scaled rotations, whose optimal ``P`` is the
identity."""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.robustness.polytope import AffineModes
from repswitch.robustness.quadratic.lmi import LMITest

# a_1(delta) = 0.5 + 0.4 delta, a_2(delta) = -0.3 + 0.5 delta: |a_1| < 1 on (-3.75, 1.25), |a_2| < 1 on (-1.4, 2.6)
SCALAR = AffineModes(([[0.5]], [[-0.3]]), ([[0.4]], [[0.5]]))


@pytest.mark.parametrize("kind", ["quadratic", "switched"])
@pytest.mark.parametrize("interval, certified", [((-1.3, 1.2), True), ((-1.3, 1.3), False), ((-1.5, 1.0), False)])
def test_scalar_modes_are_certified_iff_every_vertex_is_inside_the_unit_circle(kind, interval, certified):
    vertices = [a0[0, 0] + d * ad[0, 0] for a0, ad in zip(SCALAR.A0, SCALAR.Ad) for d in interval]
    assert (max(abs(a) for a in vertices) < 1.0) == certified               # the closed form
    result = LMITest(SCALAR, kind)(*interval)
    assert result.certified == certified and result.verdict == ("certified" if certified else "not certified")


@pytest.mark.parametrize("kind", ["quadratic", "switched"])
def test_two_nilpotent_modes_whose_product_grows_are_not_certified_by_the_solver(kind):
    # each mode alone is stable (both eigenvalues 0), but A_1 A_2 = diag(1.44, 0): alternating switching grows,
    # so no Lyapunov function of either kind exists, and the solver (not the spectral pre-check) says so
    A1, A2 = np.array([[0.0, 1.2], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.2, 0.0]])
    assert max(abs(np.linalg.eigvals(A1 @ A2))) == pytest.approx(1.44)
    result = LMITest(AffineModes((A1, A2), (np.zeros((2, 2)), np.zeros((2, 2)))), kind)(-0.1, 0.1)
    assert not result.certified and result.solver_margin is not None and result.solver_margin < 0


def _rotation(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def test_scaled_rotations_reach_the_margin_of_the_identity():
    # A_i(delta) = (0.9 + delta) R(theta_i): A' A = (0.9 + delta)^2 I, so P = I is optimal and
    # t* = 1 - max (0.9 + delta_j)^2 over the two ends (tr P = n)
    modes = AffineModes((0.9 * _rotation(0.3), 0.9 * _rotation(-1.1)), (_rotation(0.3), _rotation(-1.1)))
    test = LMITest(modes, "quadratic", scale=False)
    inside = test(-0.5, 0.05)
    assert inside.certified and inside.solver_margin == pytest.approx(1.0 - 0.95 ** 2, abs=1e-6)
    assert np.allclose(inside.P[0], np.eye(2), atol=1e-5)
    outside = test(-0.5, 0.15)                    # a vertex of spectral radius 1.05: refused before any solve
    assert not outside.certified and outside.solver_margin is None and "spectral radius 1.05" in outside.message
