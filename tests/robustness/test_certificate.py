"""Lyapunov tests on small matrix pairs with known answers; forced solver failures."""
import numpy as np
import pytest

from repswitch.robustness import (CERTIFIED, INCONCLUSIVE, NOT_CERTIFIED, AffineModes, FirstOrderTest, LMITest,
                                  recheck)
from repswitch.robustness.certificate import decide
from repswitch.robustness.bounds.falsify import worst_sequence


def rotation(theta, r):
    c, s = np.cos(theta), np.sin(theta)
    return r * np.array([[c, -s], [s, c]])


# Scaled rotations are normal with norm r < 1: P = I is a common Lyapunov function.
STABLE_PAIR = AffineModes.certain(rotation(0.3, 0.9), rotation(1.1, 0.8))
# Individually stable (eigenvalues +-sqrt(0.2)) but A1 A2 = diag(4, 0.01): alternating switching
# grows like 2^k, so no common (nor switched) Lyapunov function exists.
UNSTABLE_PAIR = AffineModes.certain(np.array([[0.0, 2.0], [0.1, 0.0]]), np.array([[0.0, 0.1], [2.0, 0.0]]))


def independent_check(P, matrices, margin):
    """P > 0 and P - A'PA >= margin * trace(P)/n for every A, by eigvalsh."""
    scale = np.trace(P) / P.shape[0]
    assert np.linalg.eigvalsh(P)[0] > 0
    for A in matrices:
        assert np.linalg.eigvalsh(P - A.T @ P @ A)[0] >= margin * scale


@pytest.mark.parametrize("make", [lambda m, k: LMITest(m, k), lambda m, k: FirstOrderTest(m, k)])
@pytest.mark.parametrize("kind", ["quadratic", "switched"])
def test_stable_pair_is_certified_and_certificate_verifies(make, kind):
    test = make(STABLE_PAIR, kind)
    r = test(0.0, 0.0)
    assert r.verdict == CERTIFIED and r.certified
    assert r.checked_margin >= r.margin
    A = test.modes.A0  # the coordinates the certificate is expressed in
    if kind == "quadratic":
        independent_check(r.P[0], A, r.margin)
    else:
        for i in range(2):
            for j in range(2):
                M = r.P[i] - A[i].T @ r.P[j] @ A[i]
                assert np.linalg.eigvalsh(M)[0] > 0


def test_stable_pair_certificate_in_raw_coordinates():
    test = LMITest(STABLE_PAIR, scale=True)
    r = test(0.0, 0.0)
    S = test.scaling
    P_raw = S.T @ r.P[0] @ S  # z = S x
    independent_check(P_raw, STABLE_PAIR.A0, 1e-9)


@pytest.mark.parametrize("make", [lambda m, k: LMITest(m, k), lambda m, k: FirstOrderTest(m, k)])
@pytest.mark.parametrize("kind", ["quadratic", "switched"])
def test_pair_with_unstable_switching_is_not_certified(make, kind):
    r = make(UNSTABLE_PAIR, kind)(0.0, 0.0)
    assert r.verdict == NOT_CERTIFIED
    assert not r.certified


def test_first_order_dual_certificate_is_valid_upper_bound():
    # The cvxpy optimum is the best margin; the first-order primal is below it, its dual bound above.
    modes = AffineModes((rotation(0.3, 0.7), np.array([[0.5, 0.6], [0.0, 0.4]])),
                        (rotation(0.3, 0.2), np.zeros((2, 2))))
    exact = LMITest(modes, scale=False)(-0.5, 0.5)
    fast = FirstOrderTest(modes, scale=False, margin=0.999)(-0.5, 0.5)  # unreachable margin: runs all rounds
    assert exact.verdict == CERTIFIED
    assert fast.checked_margin <= exact.solver_margin + 1e-6
    assert fast.dual_bound >= exact.solver_margin - 1e-6
    assert fast.verdict == NOT_CERTIFIED  # proved by the dual certificate
    assert fast.dual_bound - fast.checked_margin < 0.2 * exact.solver_margin


def test_falsification_finds_the_analytic_growth_rate():
    w = worst_sequence(UNSTABLE_PAIR, 0.0, max_length=4, max_dwell=3)
    assert w.destabilising
    assert w.growth == pytest.approx(2.0, rel=1e-12)  # rho(A1 A2)^(1/2) = sqrt(4)
    assert sorted(w.sequence) == [0, 1]
    assert worst_sequence(STABLE_PAIR, 0.0).growth <= 0.9 + 1e-12  # products of norms <= 0.9^L


def test_unstable_vertex_is_not_certified_without_solving():
    modes = AffineModes((np.array([[0.5]]),), (np.array([[1.0]]),))  # A(delta) = 0.5 + delta
    r = FirstOrderTest(modes)(-0.2, 0.6)
    assert r.verdict == NOT_CERTIFIED and r.solver_status == "unstable_vertex"
    assert FirstOrderTest(modes)(-1.2, 0.4).certified


def test_recheck_refutes_bad_certificates():
    A = [rotation(0.3, 0.9)]
    assert recheck([np.eye(2)], [(0, A[0], 0)]) == pytest.approx(1 - 0.81)
    assert recheck([-np.eye(2)], [(0, A[0], 0)]) == -np.inf
    assert recheck([np.diag([1.0, -1.0])], [(0, A[0], 0)]) < 0
    assert recheck([np.full((2, 2), np.nan)], [(0, A[0], 0)]) == -np.inf


@pytest.mark.parametrize("status, t, checked, verdict", [
    ("optimal", 0.1, 0.1, CERTIFIED),
    ("optimal", 0.1, -0.2, INCONCLUSIVE),       # solver claim refuted by the re-check
    ("optimal", -0.3, -0.3, NOT_CERTIFIED),     # accurate: margin unreachable
    ("optimal_inaccurate", 0.1, 0.1, INCONCLUSIVE),
    ("infeasible_inaccurate", None, None, INCONCLUSIVE),
    ("solver_error: boom", None, None, INCONCLUSIVE),
])
def test_decide(status, t, checked, verdict):
    assert decide(status, t, checked, 1e-6)[0] == verdict


def test_iteration_limit_is_inconclusive():
    r = LMITest(STABLE_PAIR, solver_options={"max_iter": 1})(0.0, 0.0)
    assert r.verdict == INCONCLUSIVE and r.solver_status != "optimal"
    r = LMITest(STABLE_PAIR, solver="SCS", solver_options={"max_iters": 2})(0.0, 0.0)
    assert r.verdict == INCONCLUSIVE


def test_first_order_budget_exhausted_is_inconclusive():
    # Certifiable, but the margin demanded is above what 1 iteration reaches: undecided, not certified.
    modes = AffineModes.certain(rotation(0.3, 0.9), np.array([[0.6, 0.5], [0.0, 0.6]]))
    r = FirstOrderTest(modes, margin=0.3, rounds=1, max_iter=1, scale=False)(0.0, 0.0)
    assert r.verdict in (INCONCLUSIVE, NOT_CERTIFIED)
    assert not r.certified


def test_inaccurate_status_is_never_certified(monkeypatch):
    test = LMITest(STABLE_PAIR)
    original = test.problem.solve

    def inaccurate(*args, **kwargs):
        original(*args, **kwargs)
        test.problem._status = "optimal_inaccurate"

    monkeypatch.setattr(test.problem, "solve", inaccurate)
    r = test(0.0, 0.0)
    assert r.solver_status == "optimal_inaccurate"
    assert r.checked_margin > 0  # the matrix itself would pass ...
    assert r.verdict == INCONCLUSIVE  # ... but an inaccurate answer is not a certificate


def test_solver_error_is_inconclusive(monkeypatch):
    import cvxpy as cp

    test = LMITest(STABLE_PAIR)

    def failing(*args, **kwargs):
        raise cp.error.SolverError("forced failure")

    monkeypatch.setattr(test.problem, "solve", failing)
    r = test(0.0, 0.0)
    assert r.verdict == INCONCLUSIVE and "forced failure" in r.solver_status


def test_wrong_certificate_from_solver_is_inconclusive(monkeypatch):
    test = LMITest(UNSTABLE_PAIR)
    original = test.problem.solve

    def lying(*args, **kwargs):
        original(*args, **kwargs)
        test._P[0].value = np.eye(2)   # claims P = I with a large margin
        test._t.value = 0.5

    monkeypatch.setattr(test.problem, "solve", lying)
    r = test(0.0, 0.0)
    assert r.solver_status == "optimal" and r.solver_margin == 0.5
    assert r.verdict == INCONCLUSIVE and r.checked_margin < 0


@pytest.mark.parametrize("kwargs, word", [({"margin": 0.0}, "margin"), ({"margin": 2.0}, "margin"),
                                          ({"kind": "cubic"}, "kind"), ({"solver": "NOPE"}, "solver")])
def test_bad_test_arguments(kwargs, word):
    with pytest.raises(ValueError, match=word):
        LMITest(STABLE_PAIR, **kwargs)


def test_bad_interval():
    with pytest.raises(ValueError, match="delta_min must be <= delta_max"):
        FirstOrderTest(STABLE_PAIR)(0.3, -0.3)
    with pytest.raises(ValueError, match="delta_max"):
        FirstOrderTest(STABLE_PAIR)(0.0, float("nan"))


def test_marginal_mode_is_not_called_destabilising():
    marginal = AffineModes.certain(np.array([[1.0, 0.0], [0.0, 0.5]]), np.array([[0.5, 0.0], [0.0, 1.0]]))
    w = worst_sequence(marginal, 0.0, max_length=3, max_dwell=3)
    assert w.growth == pytest.approx(1.0) and not w.destabilising
