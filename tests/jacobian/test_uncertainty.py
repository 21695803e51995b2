"""The set of Jacobian errors and its polygon (:mod:`repswitch.jacobian.uncertainty`): the polygon contains
the sector, reaches beyond its hull by exactly the stated excess, with the fewest pieces for a tolerance."""
import numpy as np
import pytest

from repswitch.jacobian.uncertainty import MAX_THETA, RotationScaleSet, as_matrix, rotation


def _inside(points, polygon, tol=1e-12):
    """Points inside a counter-clockwise convex polygon (every edge's cross product >= -tol)."""
    edges = np.roll(polygon, -1) - polygon
    rel = points[:, None] - polygon[None, :]
    return np.all((edges.conj() * rel).imag >= -tol, axis=1)


def _distance_to_sector_hull(p, region):
    """Distance from ``p`` to the hull of the sector: to the outer arc if ``p`` lies beyond it in its
    angle range, else 0 for the points of the polygon (checked by the caller to be inside the hull's
    angular and inner bounds)."""
    t = np.angle(p)
    return max(0.0, abs(p) - region.s_max) if abs(t) <= region.theta_max + 1e-12 else np.inf


@pytest.mark.parametrize("theta_deg, s_min, s_max", [(20.0, 1.0, 1.0), (35.0, 0.8, 1.25), (5.0, 0.9, 0.9)])
def test_polygon_contains_the_sector_and_excess_is_exact(theta_deg, s_min, s_max):
    region = RotationScaleSet(np.radians(theta_deg), s_min, s_max)
    rng = np.random.default_rng(7)
    for tol in (1e-2, 1e-3):
        poly = region.polygon(tol)
        K = region.pieces(tol)
        theta = rng.uniform(-region.theta_max, region.theta_max, 2000)
        s = rng.uniform(s_min, s_max, 2000)
        pts = np.concatenate([s * np.exp(1j * theta), s_max * np.exp(1j * np.linspace(-1, 1, 101) * region.theta_max)])
        assert np.all(_inside(pts, poly))
        worst = max(_distance_to_sector_hull(p, region) for p in poly)
        assert worst == pytest.approx(region.excess(K), rel=1e-12)
        assert region.excess(K) <= tol < (region.excess(K - 1) if K > 1 else np.inf)
        assert poly.size == K + (2 if s_min == s_max else 4)


def test_matrices_of_the_set():
    M = rotation(0.4, 1.2)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(M)), 1.2 * np.exp([-0.4j, 0.4j]), atol=1e-15)
    np.testing.assert_allclose(as_matrix(1.2 * np.exp(0.4j)), M, atol=1e-15)
    assert np.linalg.norm(as_matrix(0.3 - 0.4j), 2) == pytest.approx(0.5, rel=1e-15)
    region = RotationScaleSet(np.radians(10.0))
    for V, v in zip(region.vertices(), region.polygon()):
        np.testing.assert_array_equal(V, as_matrix(v))
    assert RotationScaleSet(0.0, 0.9, 1.1).polygon().tolist() == [0.9, 1.1]
    assert RotationScaleSet(0.0).polygon().tolist() == [1.0]


def test_bad_sets_are_named():
    with pytest.raises(ValueError, match="theta_max must lie in"):
        RotationScaleSet(MAX_THETA + 0.01)
    with pytest.raises(ValueError, match="theta_max must lie in"):
        RotationScaleSet(-0.1)
    with pytest.raises(ValueError, match="s_min must be <= s_max"):
        RotationScaleSet(0.1, 1.2, 1.1)
    with pytest.raises(ValueError, match="s_min must be > 0"):
        RotationScaleSet(0.1, 0.0, 1.1)
    with pytest.raises(ValueError, match="tol must be > 0"):
        RotationScaleSet(0.1).polygon(0.0)
