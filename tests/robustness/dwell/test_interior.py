"""Interior point on graph Lyapunov problems (repswitch.robustness.dwell.interior).

References: scalar problems with an analytic optimum, and the dual bound of
:func:`repswitch.robustness.refute.certificate.dual_bound` (weak duality).
"""
import numpy as np
import pytest

from repswitch.robustness.dwell.interior import interior_fits, INTERIOR_MAX_UNKNOWNS, solve_graph_interior
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.refute.certificate import dual_bound


# conditions rebuilt here, and the barrier method on the same problem
@pytest.mark.parametrize("a", [0.0, 0.6, 0.95])
def test_scalar_problem_reaches_its_analytic_optimum(a):
    # K = 1, n = 1: P - a^2 P >= t, P >= t, P = 1 (trace normalisation): t* = 1 - a^2
    sol = solve_graph_interior([(0, np.array([[a]]), 0)], 1, 1)
    assert sol.margin == pytest.approx(1 - a * a, abs=1e-7)
    assert sol.dual_bound == pytest.approx(1 - a * a, abs=1e-6) and sol.dual_bound >= sol.margin - 1e-12


def test_an_expanding_scalar_problem_is_refuted_by_its_checked_dual():
    sol = solve_graph_interior([(0, np.array([[1.1]]), 0)], 1, 1)
    assert sol.margin == pytest.approx(1 - 1.21, abs=1e-6)            # the best P still fails by 0.21
    check = dual_bound([(0, np.array([[1.1]]), 0)], 1, sol.weights, sol.node_weights)
    assert check.refutes and check.bound == pytest.approx(-0.21, abs=1e-6)


def test_too_large_a_problem_is_refused_with_its_size():
    n = 100
    assert not interior_fits(2, n, 4) and 2 * n * (n + 1) // 2 > INTERIOR_MAX_UNKNOWNS
    with pytest.raises(ValueError, match="too large for interior point.*10100 unknowns"):
        solve_graph_interior([(0, np.eye(n), 1)], 2, n)


@pytest.mark.slow
def test_beyond_the_gc_graph_interior_point_finds_no_certificate_and_its_dual_bounds_its_margin(input8):
    # N = 8: at -0.92 the best gc function by interior point fails the re-check (margin about -1.3e-5);
    # the dual matrices it returns, checked by eigvalsh, bound every margin from above (weak duality)
    test = FrozenDwellTest(input8, 8, form="gc", interior=True)
    conds = test.conditions(-0.92)
    sol = solve_graph_interior(conds, 2, test.modes.n)
    assert -1e-4 < sol.margin < 0
    check = dual_bound(conds, 2, sol.weights, sol.node_weights)
    assert check.bound + check.floor >= sol.margin and sol.dual_bound == pytest.approx(check.bound + check.floor)
