"""The certified region (:mod:`repswitch.robustness.maps.region`): no false certificate from
:func:`~repswitch.robustness.maps.region.make_test`, whatever the backend; the region's boundary traced on
a known region; the search limits the intersection of the modes' spectral intervals.

Rotation pairs and matrices scaled to a spectral radius at, within ``SPECTRAL_TOL`` of, or
just beyond 1 are never certified; stable ones are, with the margin checked.  The paper's loop
at its spectral limits, with ``C = 0`` (the integrator left in the loop) or with a nominal loop
made marginal, is not certified by any backend.  The seeded loops over random draws sweep fixed
grids (each failure message names the draw); ``tests/test_properties.py`` searches the same
properties with ``hypothesis``.
"""
import re
import warnings

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import FirstOrderTest, LMITest
from repswitch.robustness.certificate import CERTIFIED, DEFAULT_MARGIN, NOT_CERTIFIED, SPECTRAL_TOL
from repswitch.robustness.bounds.spectral import mode_intervals
from repswitch.robustness.maps.region import MapSettings, gain_map, make_test, region_boundary, search_limits
from repswitch.robustness.polytope import AffineModes, loop_polytope


def rotation(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def random_orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
@pytest.mark.parametrize("kind, backend", [("quadratic", "first-order"), ("switched", "first-order"),
                                           ("quadratic", "cvxpy"), ("switched", "cvxpy")])
def test_a_rotation_pair_is_never_certified(kind, backend):
    rng = np.random.default_rng(10)
    for draw in range(6):
        theta = rng.uniform(0.05, np.pi)
        margin = float(10 ** rng.uniform(-9, -3))
        R = rotation(theta)
        r = make_test(AffineModes.certain(R, R), kind, backend, margin=margin)(0.0, 0.0)
        assert r.verdict == NOT_CERTIFIED and r.solver_status == "unstable_vertex", (draw, theta, margin, r.message)
        assert "marginally stable" in r.message


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
@pytest.mark.parametrize("kind, backend", [("quadratic", "first-order"), ("switched", "first-order"),
                                           ("quadratic", "cvxpy")])
def test_marginal_and_stable_matrices_at_the_threshold(kind, backend):
    """Random pairs scaled to a spectral radius 1 - gap: never certified within SPECTRAL_TOL of 1, else certified."""
    rng = np.random.default_rng(3)
    for draw in range(4):
        n = int(rng.integers(2, 4))
        mats = [random_orthogonal(rng, n) for _ in range(2)]  # common Lyapunov function P = I
        for gap in (0.0, 0.3 * SPECTRAL_TOL, -1e-12):         # marginal, marginal to eigvals, unstable
            modes = AffineModes.certain(*[(1 - gap) * Q for Q in mats])
            r = make_test(modes, kind, backend)(0.0, 0.0)
            assert r.verdict == NOT_CERTIFIED, (draw, gap, r.message)
        modes = AffineModes.certain(*[(1 - 1e-3) * Q for Q in mats])   # stable: 1 - rho^2 ~ 2e-3 >> 1e-6
        r = make_test(modes, kind, backend)(0.0, 0.0)
        assert r.verdict == CERTIFIED and r.checked_margin >= DEFAULT_MARGIN, (draw, r.message)


def test_the_loop_at_its_spectral_limit_is_never_certified_by_any_backend():
    modes = loop_polytope(ControllerDesign.paper(7, 4.0))   # the smallest admissible N
    lo, hi = search_limits(modes)                      # a mode has spectral radius 1 at each end
    assert max(np.max(np.abs(np.linalg.eigvals(A))) for A in modes.at(hi)) == pytest.approx(1.0, abs=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind, backend in (("quadratic", "kyp"), ("quadratic", "first-order"), ("switched", "first-order")):
            test = make_test(modes, kind, backend)
            assert test(0.0, hi).verdict == NOT_CERTIFIED, (kind, backend)
            assert test(lo, 0.0).verdict == NOT_CERTIFIED, (kind, backend)
            assert test(-0.2, 0.2).verdict == CERTIFIED, (kind, backend)  # genuinely stable: still certified


def test_lmi_and_first_order_agree_on_a_stable_pair():
    A1, A2 = np.array([[0.6, 0.3], [-0.2, 0.5]]), np.array([[0.4, -0.3], [0.1, 0.7]])
    modes = AffineModes((A1, A2), (0.1 * np.eye(2), 0.1 * np.eye(2)))
    for test in (LMITest(modes), FirstOrderTest(modes)):
        r = test(-0.2, 0.2)
        assert r.verdict == CERTIFIED and r.checked_margin >= DEFAULT_MARGIN


@pytest.mark.parametrize("backend", ["kyp", "first-order", "cvxpy"])
def test_c_zero_leaves_the_integrator_and_is_not_certified_by_any_backend(backend):
    modes = loop_polytope(ControllerDesign.paper(15, 0.0))
    result = make_test(modes, "quadratic", backend)(-0.325, 0.3)
    assert result.verdict == NOT_CERTIFIED and not result.certified
    assert "spectral radius 1" in result.message


def test_kyp_with_an_unstable_nominal_loop_certifies_nothing():
    """An interval away from delta = 0 whose ends are stable, around a nominal loop that is not:
    the multiplier test (built around delta = 0) must not answer."""
    modes = loop_polytope(ControllerDesign.paper(15, 4.0))
    result = make_test(modes, "quadratic", "kyp")
    result.nominal_radius = 1.0                     # as if mode 1 at delta = 0 were marginal
    out = result(-0.1, 0.1)
    assert out.verdict != CERTIFIED and "built around mode 1 at delta = 0" in out.message


def test_region_boundary_of_a_known_region(region_test):
    boundary = region_boundary(region_test(-0.3, 0.2, 0.44), (-1.0, 1.0), [0.0, 0.1, 0.2, 0.3], tol=0.001)
    assert [b for b, _ in boundary] == [0.0, 0.1, 0.2]  # 0.3 is beyond the upper limit
    for b, a in boundary:
        assert a == pytest.approx(max(-0.3, b - 0.44), abs=0.0011)


def test_search_limits_are_the_intersection(input15):
    lo, hi = search_limits(input15)
    intervals = mode_intervals(input15)
    assert lo == pytest.approx(max(a for a, _ in intervals)) and hi == pytest.approx(min(b for _, b in intervals))


@pytest.mark.slow
def test_maps_sharing_designs_give_the_rows_of_new_designs_and_keep_one_design_per_gain():
    """``gain_map(designs=...)``: the second map (the other realisation) reuses the designs the first made
    (one per gain, with that gain and the base design's N and Q); its rows equal those of maps on new designs."""
    base = ControllerDesign.paper(7)
    settings = MapSettings(tol=0.01)
    shared = {}
    rows = [gain_map(base, [2.0, 4.0], settings, gain_at=g, designs=shared) for g in ("input", "output")]
    fresh = [gain_map(base, [2.0, 4.0], settings, gain_at=g) for g in ("input", "output")]
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]  # noqa: E731
    assert [strip(r) for r in rows] == [strip(r) for r in fresh]
    assert sorted(shared) == [2.0, 4.0] and all(d.C == C for C, d in shared.items())
    assert all(d.N == 7 and d.q == base.q for d in shared.values())


@pytest.mark.parametrize("gains, named", [([float("nan")], "gains[0] must be finite"),
                                          ([4.0, float("inf")], "gains[1] must be finite"),
                                          ([4.0, "2"], "gains[1] must be a finite real number")])
def test_a_gain_that_is_not_a_finite_number_is_refused_by_its_position(gains, named):
    with pytest.raises(ValueError, match=re.escape(named)):
        gain_map(ControllerDesign.paper(15), gains)
