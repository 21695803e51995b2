"""Refutations of (16) by the multiplier test's dual (robustness.multiplier_dual), checked by
robustness.refute.check_multiplier_refutation against independent references: the LMIs in P
solved by cvxpy on small random loops, and the eigvalsh-re-checked certificates of the
multiplier test on the paper's loop (certified and refuted intervals must never overlap, and
must meet)."""
from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.quadratic.kyp import MultiplierTest, UncertainLFT, frequency_grid
from repswitch.robustness.refute.multiplier import (MultiplierRefutation, find_refutation, refute_quadratic,
                                                  refuted_bounds, vertex_deltas)
from repswitch.robustness.refute.certificate import check_multiplier_refutation


def _refutes(lft, lo, hi, points=200):
    cand = find_refutation(lft, lo, hi, frequency_grid(lft.A, points))
    return cand is not None and check_multiplier_refutation(lft, cand).refutes


def _lmi_margin(mats):
    """max t: P - A'PA >= t I at every vertex, P >= t I, trace P = n (cvxpy, the reference)."""
    n = mats[0].shape[0]
    P, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    cons = [cp.trace(P) == n, P >> t * np.eye(n)] + [P - A.T @ P @ A >> t * np.eye(n) for A in mats]
    prob = cp.Problem(cp.Maximize(t), cons)
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal"
    return float(t.value)


@pytest.mark.slow
def test_refutations_agree_with_the_lmis_in_p_on_random_loops():
    rng = np.random.default_rng(7)
    decided = {True: 0, False: 0}
    for _ in range(6):
        A = rng.normal(size=(3, 3))
        A *= 0.6 / max(abs(np.linalg.eigvals(A)))
        lft = UncertainLFT(A, 0.5 * rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2)))
        for hi in (0.1, 0.3, 0.6, 1.0):
            lo = -hi
            t = _lmi_margin([lft.closed(d, s) for d in (lo, hi) for s in (0.0, 1.0)])
            if abs(t) < 1e-4:                     # too close to the boundary for either to be sure
                continue
            assert _refutes(lft, lo, hi) == (t < 0), (hi, t)
            decided[t < 0] += 1
    assert decided[True] >= 3 and decided[False] >= 3   # both verdicts exercised


@pytest.fixture(scope="module")
def n15():
    return MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output"))


def test_certified_and_refuted_intervals_meet_at_n15(n15):
    # (16) at N = 15, C = 4, delta at the output, lower end -0.325: certified (eigvalsh re-check
    # of the Riccati P) up to 0.310, refuted from 0.312; no refutation where a P exists
    for hi in (0.3, 0.31):
        assert n15(-0.325, hi).certified
        cand, check = refute_quadratic(n15, -0.325, hi)
        assert cand is None or not check.refutes
    cand, check = refute_quadratic(n15, -0.325, 0.312)
    assert not n15(-0.325, 0.312).certified
    assert check.refutes and check.h > 1e3 * check.threshold
    # the same weights checked on a certified interval (other vertices) prove nothing
    moved = MultiplierRefutation(-0.325, 0.31, cand.frequencies, cand.H, cand.V)
    assert not check_multiplier_refutation(n15.lft, moved).refutes


def test_refuted_bounds_take_the_first_refuted_step_out(n15):
    """Just beyond a bound of the certified region the checked dual may not be found: the lower
    end of this interval (where the screened search stopped on one machine), moved out by 0.001,
    is not refuted there, by 0.002 it is.  With one try a bound is refuted one step out or not at
    all; with two, a bound the first try leaves open is decided one step further; every
    refutation reported is a checked one; tries must be a positive integer."""
    lo, hi = -0.31772546613632935, 0.31560885580605985
    assert n15(lo, hi).certified
    one = refuted_bounds(n15, lo, hi, 0.001, tries=1)
    two = refuted_bounds(n15, lo, hi, 0.001)
    for key, sign, bound in (("refuted_min", -1, lo), ("refuted_max", 1, hi)):
        assert one[key] is None or one[key] == pytest.approx(bound + sign * 0.001)
        assert two[key] == pytest.approx(bound + sign * (0.001 if one[key] is not None else 0.002))
        check = two["refutations"][key]
        assert check["refutes"] and check["h"] > check["threshold"]
    with pytest.raises(ValueError, match="tries"):
        refuted_bounds(n15, lo, hi, 0.001, tries=0)


def test_tampered_certificates_are_rejected(n15):
    cand, check = refute_quadratic(n15, -0.2, 0.45)
    assert check.refutes
    H = cand.H.copy()
    H[0] *= 3.0
    assert not check_multiplier_refutation(n15.lft, MultiplierRefutation(-0.2, 0.45, cand.frequencies, H, cand.V)).refutes
    w = cand.frequencies + 1e-3
    assert not check_multiplier_refutation(n15.lft, MultiplierRefutation(-0.2, 0.45, w, cand.H, cand.V)).refutes
    other = MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="input")).lft     # another loop
    assert not check_multiplier_refutation(other, cand).refutes
    back = MultiplierRefutation.from_dict(cand.to_dict())
    assert check_multiplier_refutation(n15.lft, back) == check


def test_bad_certificates_name_what_is_wrong(n15):
    cand, _ = refute_quadratic(n15, -0.2, 0.45)
    with pytest.raises(ValueError, match="refutation must hold H of shape"):
        check_multiplier_refutation(n15.lft, MultiplierRefutation(-0.2, 0.45, cand.frequencies[:1], cand.H, cand.V))
    with pytest.raises(ValueError, match="finite"):
        H = cand.H.copy()
        H[0, 0, 0] = np.nan
        check_multiplier_refutation(n15.lft, MultiplierRefutation(-0.2, 0.45, cand.frequencies, H, cand.V))
    with pytest.raises(ValueError, match="positive total trace"):
        check_multiplier_refutation(n15.lft, MultiplierRefutation(-0.2, 0.45, cand.frequencies, 0 * cand.H,
                                                                  0 * cand.V))
    with pytest.raises(ValueError, match="lies on a pole"):
        lft = UncertainLFT(np.array([[1.0]]), np.ones((1, 2)), np.ones((2, 1)), np.zeros((2, 2)))
        check_multiplier_refutation(lft, MultiplierRefutation(-0.1, 0.1, np.array([0.0]), np.eye(2)[None], cand.V))
    with pytest.raises(ValueError, match="test must be a MultiplierTest"):
        refute_quadratic(object(), -0.1, 0.1)
    with pytest.raises(ValueError, match="delta_min"):
        refute_quadratic(n15, 0.2, 0.1)


def test_vertex_order_is_the_checkers():
    assert [np.diag(D).tolist() for D in vertex_deltas(-0.3, 0.2)] == [[-0.3, 0], [-0.3, 1], [0.2, 0], [0.2, 1]]


@pytest.mark.xdist_group("loops-n125")          # with the stored N = 125 map's tests of quadratic/test_kyp.py
@pytest.mark.slow
def test_the_real_design_with_delta_at_the_output_is_refuted_and_at_the_input_is_not(out125_test):
    # N = 125, C = 4, the paper's interval: (16) has a certificate with delta at the plant input
    # (notebook 08) and none with delta at the output: refuted by a few frequencies
    cand, check = refute_quadratic(out125_test, -0.325, 0.3)
    assert check.refutes and check.h > 100 * check.threshold and check.frequencies <= 20
    inp = MultiplierTest(loop_polytope(ControllerDesign.paper(125, 4.0), gain_at="input"))
    cand, check = refute_quadratic(inp, -0.325, 0.3)
    assert cand is None or not check.refutes
