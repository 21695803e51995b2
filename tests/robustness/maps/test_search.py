"""The searches of the certified interval (:func:`repswitch.robustness.maps.search.search_interval`) on
known regions: the linear path, the bisection, the screened search and its fewer full tests, bad arguments."""
import pytest

from repswitch.robustness import search_interval
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED


def test_search_path_on_a_known_region(region_test):
    test = region_test(-0.3, 0.2, 0.44)
    lin = search_interval(test, "linear", limits=(-1, 1))
    # diagonal stops at 0.2 (upper limit), lower leg at the width limit -0.24 -> -0.225 on the 0.025 grid
    assert (lin.delta_min, lin.delta_max) == (pytest.approx(-0.225), pytest.approx(0.2))
    bis = search_interval(test, "bisection", tol=0.001, limits=(-1, 1))
    assert bis.delta_max == pytest.approx(0.2, abs=0.001) and bis.delta_max <= 0.2
    assert bis.delta_min == pytest.approx(-0.44 + bis.delta_max, abs=0.001)
    assert bis.delta_max - bis.delta_min <= 0.44
    assert bis.solves < 40


class _ScreenedRegion:
    """Fake test with a screen (``full`` is the ``region_test`` fixture): the screen passes on a larger region than the full test certifies
    (a multiplier without a Riccati certificate near the boundary) when ``slack > 0``."""

    def __init__(self, full, lo_limit, hi_limit, width, slack):
        self.full, self.slack, self.limits, self.calls = full(lo_limit, hi_limit, width), slack, \
            (lo_limit, hi_limit, width), {"screen": 0, "full": 0}

    def screen(self, lo, hi):
        self.calls["screen"] += 1
        lo_limit, hi_limit, width = self.limits
        return min(lo - lo_limit, hi_limit - hi, width - (hi - lo)) + self.slack

    def __call__(self, lo, hi):
        self.calls["full"] += 1
        return self.full(lo, hi)


@pytest.mark.parametrize("slack", [0.0, 0.02])
def test_screened_search_finds_the_bisections_region_with_fewer_full_tests(region_test, slack):
    bis = search_interval(region_test(-0.3, 0.2, 0.44), "bisection", tol=0.001, limits=(-1, 1))
    fake = _ScreenedRegion(region_test, -0.3, 0.2, 0.44, slack)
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


def test_screened_search_needs_a_screen(region_test):
    with pytest.raises(ValueError, match="method 'screened' needs a test with a screen"):
        search_interval(region_test(-0.3, 0.2, 0.44), "screened")


def test_search_bad_arguments(region_test):
    test = region_test(-0.3, 0.2, 0.44)
    with pytest.raises(ValueError, match="method"):
        search_interval(test, "golden")
    with pytest.raises(ValueError, match="step"):
        search_interval(test, "linear", step=-0.1)
    with pytest.raises(ValueError, match="limits"):
        search_interval(test, "linear", limits=(0.1, 1.0))
