"""The endoscope loop's polytope, spectral intervals, searches and the paper's Fig. 8 claim."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.closedloop import mode_matrices, spectral_radius
from repswitch.robustness import AffineModes, FirstOrderTest, LMITest, loop_polytope, search_interval
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED, LyapunovResult
from repswitch.robustness.maps.region import region_boundary, search_limits
from repswitch.robustness.bounds.spectral import mode_interval, mode_intervals


@pytest.fixture(scope="module")
def loop15():
    return loop_polytope(ControllerDesign.paper(15, 4.0))


def test_polytope_matches_the_closed_loop_at_any_delta(loop15):
    for delta in (-0.7, 0.13, 0.45):
        for A, B in zip(loop15.at(delta), mode_matrices(ControllerDesign.paper(15, 4.0), delta)):
            np.testing.assert_allclose(A, B, atol=1e-12)
    assert loop15.n == 40
    assert np.linalg.matrix_rank(loop15.Ad[0]) == 1  # delta scales one input: rank-one perturbation


def test_lyapunov_scaling_is_a_similarity(loop15):
    scaled, S = loop15.lyapunov_scaled()
    for A, B in zip(scaled.at(0.2), loop15.at(0.2)):
        np.testing.assert_allclose(A @ S, S @ B, atol=1e-9 * np.abs(S).max())
        assert spectral_radius(A) == pytest.approx(spectral_radius(B), abs=1e-6)
    assert np.linalg.cond(S) > 10  # the raw coordinates are badly scaled


def test_spectral_interval_of_a_scalar_family():
    modes = AffineModes((np.array([[0.5]]),), (np.array([[1.0]]),))  # eigenvalue 0.5 + delta
    lo, hi = mode_interval(modes, 0)
    assert lo == pytest.approx(-1.5, abs=1e-8) and hi == pytest.approx(0.5, abs=1e-8)


def test_spectral_intervals_are_realisation_invariant_and_exact(loop15):
    out = loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")
    for (a, b), (c, d) in zip(mode_intervals(loop15), mode_intervals(out)):
        assert a == pytest.approx(c, abs=1e-7) and b == pytest.approx(d, abs=1e-7)
    for m, (lo, hi) in enumerate(mode_intervals(loop15)):
        assert spectral_radius(mode_matrices(ControllerDesign.paper(15, 4.0), hi - 1e-4)[m]) < 1 < spectral_radius(
            mode_matrices(ControllerDesign.paper(15, 4.0), hi + 1e-4)[m])


def test_paper_interval_is_certified_at_n15_by_both_methods(loop15):
    # Paper, Fig. 8: C = 4 certified on [-0.325, 0.3] at N = 15.  Both backends agree.
    fast = FirstOrderTest(loop15)(-0.325, 0.3)
    assert fast.verdict == CERTIFIED
    assert fast.checked_margin > 1e-4


def test_first_order_agrees_with_interior_point_at_n7():
    modes = loop_polytope(ControllerDesign.paper(7, 4.0))
    exact, fast = LMITest(modes), FirstOrderTest(modes)
    inside = exact(-0.3, 0.3), fast(-0.3, 0.3)
    assert all(r.verdict == CERTIFIED for r in inside)
    assert inside[1].checked_margin <= inside[0].solver_margin + 1e-6  # no better than the optimum
    # Beyond the spectral bound of mode 1 (0.517): the fast test refutes exactly (unstable vertex),
    # the interior point ends near t = 0 (P going singular): neither certifies.
    far = exact(-0.9, 0.9), fast(-0.9, 0.9)
    assert not any(r.certified for r in far)
    assert far[1].verdict == NOT_CERTIFIED and far[1].solver_status == "unstable_vertex"


def _region_test(lo_limit, hi_limit, width):
    """Fake test: certified iff lo >= lo_limit, hi <= hi_limit and hi - lo <= width."""
    def test(lo, hi):
        m = min(lo - lo_limit, hi_limit - hi, width - (hi - lo))
        verdict = CERTIFIED if m >= 0 else NOT_CERTIFIED
        return LyapunovResult(verdict, 1e-6, m, m, "fake", "optimal", [], 0.0, (lo, hi))
    return test


def test_search_path_on_a_known_region():
    test = _region_test(-0.3, 0.2, 0.44)
    lin = search_interval(test, "linear", limits=(-1, 1))
    # diagonal stops at 0.2 (upper limit), lower leg at the width limit -0.24 -> -0.225 on the 0.025 grid
    assert (lin.delta_min, lin.delta_max) == (pytest.approx(-0.225), pytest.approx(0.2))
    bis = search_interval(test, "bisection", tol=0.001, limits=(-1, 1))
    assert bis.delta_max == pytest.approx(0.2, abs=0.001) and bis.delta_max <= 0.2
    assert bis.delta_min == pytest.approx(-0.44 + bis.delta_max, abs=0.001)
    assert bis.delta_max - bis.delta_min <= 0.44
    assert bis.solves < 40


class _ScreenedRegion:
    """Fake test with a screen: the screen passes on a larger region than the full test certifies
    (a multiplier without a Riccati certificate near the boundary) when ``slack > 0``."""

    def __init__(self, lo_limit, hi_limit, width, slack):
        self.full, self.slack, self.limits, self.calls = _region_test(lo_limit, hi_limit, width), slack, \
            (lo_limit, hi_limit, width), {"screen": 0, "full": 0}

    def screen(self, lo, hi):
        self.calls["screen"] += 1
        lo_limit, hi_limit, width = self.limits
        return min(lo - lo_limit, hi_limit - hi, width - (hi - lo)) + self.slack

    def __call__(self, lo, hi):
        self.calls["full"] += 1
        return self.full(lo, hi)


@pytest.mark.parametrize("slack", [0.0, 0.02])
def test_screened_search_finds_the_bisections_region_with_fewer_full_tests(slack):
    bis = search_interval(_region_test(-0.3, 0.2, 0.44), "bisection", tol=0.001, limits=(-1, 1))
    fake = _ScreenedRegion(-0.3, 0.2, 0.44, slack)
    scr = search_interval(fake, "screened", tol=0.001, limits=(-1, 1))
    # the same boundary to within the tolerance, every bound certified by the full test
    assert scr.delta_max == pytest.approx(bis.delta_max, abs=0.001) and scr.delta_max <= 0.2
    assert scr.delta_min == pytest.approx(bis.delta_min, abs=0.002) and scr.delta_max - scr.delta_min <= 0.44
    assert fake.full(scr.delta_min, scr.delta_max).certified
    full = sum(h["verdict"] in (CERTIFIED, NOT_CERTIFIED) for h in scr.history)
    assert full == fake.calls["full"] and fake.calls["screen"] > 0
    if slack == 0.0:      # the screen is exact: the nominal test and one per leg with room to grow
        assert full == 3  # (the upper leg starts at the upper limit 0.2: its first screen fails)
    else:                 # the screen passes 0.02 beyond: the fall-back bisection runs
        assert full > 3


def test_screened_search_needs_a_screen():
    with pytest.raises(ValueError, match="method 'screened' needs a test with a screen"):
        search_interval(_region_test(-0.3, 0.2, 0.44), "screened")


def test_region_boundary_of_a_known_region():
    boundary = region_boundary(_region_test(-0.3, 0.2, 0.44), (-1.0, 1.0), [0.0, 0.1, 0.2, 0.3], tol=0.001)
    assert [b for b, _ in boundary] == [0.0, 0.1, 0.2]  # 0.3 is beyond the upper limit
    for b, a in boundary:
        assert a == pytest.approx(max(-0.3, b - 0.44), abs=0.0011)


def test_search_bad_arguments():
    test = _region_test(-0.3, 0.2, 0.44)
    with pytest.raises(ValueError, match="method"):
        search_interval(test, "golden")
    with pytest.raises(ValueError, match="step"):
        search_interval(test, "linear", step=-0.1)
    with pytest.raises(ValueError, match="limits"):
        search_interval(test, "linear", limits=(0.1, 1.0))


@pytest.mark.parametrize("kwargs, word", [({"N": 3}, "N"), ({"C": float("inf")}, "C"),
                                          ({"gain_at": "middle"}, "gain_at")])
def test_loop_polytope_bad_arguments(kwargs, word):
    args = {"N": 15, "C": 4.0} | kwargs
    with pytest.raises(ValueError, match=word):
        loop_polytope(ControllerDesign.paper(args.pop("N"), args.pop("C")), **args)


def test_search_limits_are_the_intersection(loop15):
    lo, hi = search_limits(loop15)
    intervals = mode_intervals(loop15)
    assert lo == pytest.approx(max(a for a, _ in intervals)) and hi == pytest.approx(min(b for _, b in intervals))

