"""The quadratic test over a set of Jacobian errors (:mod:`repswitch.jacobian.certificate`): a certificate
is a Lyapunov function of the two-axis loop anywhere in the sector (checked on matrices built anew), a
wrong affine form is caught by the independent re-check, its average over rotations of both axes is a
certificate too, nothing is certified beyond the destabilising rotation (the paper's design at ``N = 15``:
the stored dwell certificate of ``test_dwell.py``)."""
import numpy as np
import pytest

from repswitch.closedloop import spectral_radius
from repswitch.jacobian.certificate import JacobianQuadraticTest, certified_rotation, frozen_rotation_bound
from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.loop import CouplingModes, law_modes, two_axis_loop
from repswitch.jacobian.uncertainty import RotationScaleSet, rotation
from repswitch.robustness.certificate import CERTIFIED, INCONCLUSIVE, NOT_CERTIFIED, recheck


def _p_norm(P, A):
    """``||P^(1/2) A P^(-1/2)||_2``: below 1 iff ``P - A' P A > 0`` (for ``P > 0``)."""
    w, V = np.linalg.eigh(P)
    assert w.min() > 0
    R = (V * np.sqrt(w)) @ V.T
    return np.linalg.norm(R @ A @ np.linalg.inv(R), 2)


def _sector_points(region, n, seed):
    rng = np.random.default_rng(seed)
    return [rotation(t, s) for t, s in zip(rng.uniform(-region.theta_max, region.theta_max, n),
                                           rng.uniform(region.s_min, region.s_max, n))]


def test_certificate_holds_inside_the_sector(design7, quadratic7):
    region = RotationScaleSet(np.radians(3.0), 0.95, 1.05)
    cert = quadratic7(region)
    assert cert.verdict == CERTIFIED and cert.rechecked_margin >= cert.result.margin
    assert cert.vertices == region.polygon(1e-2).size == 5
    for M in _sector_points(region, 2, 3):
        for m in law_modes("common"):
            assert _p_norm(cert.P, np.asarray(two_axis_loop(design7, M, m).A)) < 1.0
    summary = cert.summary()
    assert summary["certified"] and summary["theta_max_deg"] == pytest.approx(3.0)
    # rotations of both axes' states commute with every a I + b E: the certificate averaged over them,
    # [[X, -Y], [Y, X]] (a Hermitian X + jY on the complex-gain loop), is one too, with no smaller margin
    n = cert.P.shape[0] // 2
    P11, P12, P21, P22 = cert.P[:n, :n], cert.P[:n, n:], cert.P[n:, :n], cert.P[n:, n:]
    X, Y = 0.5 * (P11 + P22), 0.5 * (P21 - P12)
    averaged = np.block([[X, -Y], [Y, X]])
    assert np.allclose(Y, -Y.T) and not np.allclose(averaged, cert.P)
    conds = [(0, np.asarray(two_axis_loop(design7, V, m).A), 0)
             for V in region.vertices(1e-2) for m in law_modes("common")]
    assert recheck([averaged], conds) >= recheck([cert.P], conds) - 1e-12 > 0


def test_a_wrong_affine_form_is_caught_by_the_recheck(design7, fast):
    test = JacobianQuadraticTest(design7, **fast)
    m = test.modes
    test.modes = CouplingModes(m.A, tuple(0.6 * b for b in m.B), m.C, m.modes, m.gain_at)  # tests 0.6 M
    cert = test(RotationScaleSet(np.radians(3.0)))
    assert cert.result.certified                           # the backend certified the loop it was given
    assert cert.rechecked_margin < 0 and cert.verdict == INCONCLUSIVE and not cert.certified


def test_nothing_beyond_the_destabilising_rotation(design7, quadratic7):
    bound = destabilising_rotation(design7)
    cert = quadratic7(RotationScaleSet(bound.theta_unstable + np.radians(0.2)))
    assert cert.verdict == NOT_CERTIFIED and "unstable" in cert.result.message


def test_frozen_bound_of_the_two_axis_matrices_is_the_complex_gain_one(design7):
    from dataclasses import replace

    fast = frozen_rotation_bound(JacobianQuadraticTest(design7))
    as_is = frozen_rotation_bound(JacobianQuadraticTest((design7, replace(design7))))   # equal, not identical
    assert as_is == pytest.approx(fast, abs=1e-8) and fast == destabilising_rotation(design7).theta_unstable
    per_axis = JacobianQuadraticTest(design7, law="per-axis")
    bound = frozen_rotation_bound(per_axis)
    assert bound == pytest.approx(fast, abs=1e-9)                    # the mixed modes go later
    radii = [spectral_radius(A) for A in per_axis.modes.at(rotation(bound))]
    assert max(radii) == pytest.approx(1.0, abs=1e-8)


def test_bad_input_is_named(design7, quadratic7):
    with pytest.raises(ValueError, match="region must be a RotationScaleSet"):
        quadratic7((0.0, 0.1))
    with pytest.raises(ValueError, match="margin must be"):
        JacobianQuadraticTest(design7, margin=0.0)


@pytest.mark.slow
def test_a_law_per_axis_certificate_covers_the_common_law(design7, fast):
    region = RotationScaleSet(np.radians(6.0))
    per_axis = JacobianQuadraticTest(design7, law="per-axis", **fast)(region)
    assert per_axis.certified
    for M in _sector_points(region, 1, 5):
        for m in law_modes("per-axis"):
            assert _p_norm(per_axis.P, np.asarray(two_axis_loop(design7, M, m).A)) < 1.0


@pytest.mark.slow
def test_certified_rotation_lies_below_the_destabilising_one(design7, quadratic7):
    search = certified_rotation(quadratic7, s=1.3, tol_deg=4.0)                    # the estimate's scale 1 / 1.3
    assert 0 < search.theta_max < search.theta_unstable == destabilising_rotation(design7, 1.3).theta_unstable
    assert search.certificate.certified and search.certificate.region.theta_max == search.theta_max
    for M in _sector_points(search.certificate.region, 2, 11):     # a Lyapunov function anywhere in the sector
        for m in law_modes("common"):
            assert _p_norm(search.certificate.P, np.asarray(two_axis_loop(design7, M, m).A)) < 1.0
    failed = [h["theta_deg"] for h in search.history if h["verdict"] != CERTIFIED]
    assert failed and min(failed) > np.degrees(search.theta_max)
    assert min(failed) - np.degrees(search.theta_max) <= 4.0 + 1e-9 or min(failed) == np.degrees(search.theta_unstable)
