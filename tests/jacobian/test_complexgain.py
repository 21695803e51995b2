"""The complex-gain loops (:mod:`repswitch.jacobian.complexgain`): with one design and the common law the
two-axis spectrum is the union of the SISO spectra at ``delta = lambda(M) - 1``, for a rotation
``s e^(+-j theta)``; the destabilising rotation is where the two-axis loop's spectral radius is 1."""
from dataclasses import replace

import numpy as np
import pytest
import scipy.optimize

from repswitch.closedloop import spectral_radius
from repswitch.jacobian.complexgain import ComplexGainLoop, check_similar, coupling_gains, destabilising_rotation
from repswitch.jacobian.loop import coupling_modes, two_axis_loop
from repswitch.jacobian.uncertainty import rotation


def _same_spectrum(a, b, tol):
    """Eigenvalue lists equal up to order, by the optimal matching: within ``tol`` away from the origin,
    where the delay lines' nilpotent blocks put a cluster that rounding spreads to radius ``eps^(1/k)``
    (about 1e-3 here), and the same number of eigenvalues in that cluster."""
    assert a.size == b.size
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    far = np.abs(a[rows]) > 0.05
    return bool(cost[rows, cols][far].max() < tol and np.all(np.abs(b[cols][~far]) < 0.05))


def test_rotation_gains_are_s_exp_pm_j_theta():
    np.testing.assert_allclose(coupling_gains(rotation(0.3, 1.2)), 1.2 * np.exp([-0.3j, 0.3j]), atol=1e-15)


@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_two_axis_spectrum_is_the_union_of_the_complex_gain_loops(design7, gain_at):
    rng = np.random.default_rng(12)
    loop = ComplexGainLoop(design7, gain_at)
    modes = coupling_modes(design7, "common", gain_at)
    for M in (rotation(np.radians(20.0), 1.1), rotation(np.radians(-35.0), 0.9), rng.normal(1.0, 0.3, (2, 2))):
        fast = loop.spectrum(M)
        for k, A in enumerate(modes.at(M)):
            exact = np.linalg.eigvals(np.asarray(two_axis_loop(design7, M, modes.modes[k], gain_at).A))
            assert _same_spectrum(exact, fast[k], 1e-9)
            assert abs(spectral_radius(A) - max(loop.radii(coupling_gains(M)[0])[k],
                                                loop.radii(coupling_gains(M)[1])[k])) < 1e-9


def test_a_real_gain_is_the_gain_error_loop_of_eq21(design15):
    loop = ComplexGainLoop(design15)
    for A, ref in zip(loop.modes(1.25), design15.mode_matrices(0.25)):
        np.testing.assert_allclose(A.real, ref, atol=1e-13)
        assert not np.any(A.imag)


def test_destabilising_rotation_is_where_the_two_axis_loop_loses_stability(design15):
    bound = destabilising_rotation(design15)
    modes = coupling_modes(design15, "common")
    for k, theta in enumerate(bound.theta):
        radius = [spectral_radius(modes.at(rotation(sign * theta))[k]) for sign in (1, -1)]
        np.testing.assert_allclose(radius, 1.0, atol=1e-8)
        assert spectral_radius(modes.at(rotation(theta - np.radians(0.05)))[k]) < 1.0
        assert spectral_radius(modes.at(rotation(theta + np.radians(0.05)))[k]) > 1.0
    # the closed switch goes first: 26.3 degrees at N = 15, C = 4
    assert bound.theta_unstable == bound.theta[1] and 26.0 < bound.theta_unstable_deg < 26.7


def test_similarity_needs_identical_axes_and_one_switch(design15):
    with pytest.raises(ValueError, match="law must be 'common'"):
        check_similar(design15, "per-axis")
    with pytest.raises(ValueError, match="identical axis controllers"):
        ComplexGainLoop((design15, replace(design15, C=2.0)))
    # a law per axis: the mode (open, closed) is not the union of the two frozen modes' spectra
    M = rotation(np.radians(20.0))
    mixed = np.linalg.eigvals(np.asarray(two_axis_loop(design15, M, (1, 2)).A))
    loop, lam = ComplexGainLoop(design15), coupling_gains(M)
    for i, j in ((0, 1), (1, 0)):
        union = np.concatenate([np.linalg.eigvals(loop.modes(lam[0])[i]), np.linalg.eigvals(loop.modes(lam[1])[j])])
        assert not _same_spectrum(mixed, union, 1e-3)
    with pytest.raises(ValueError, match="s must be > 0"):
        destabilising_rotation(design15, s=-1.0)
    with pytest.raises(ValueError, match="is unstable"):
        destabilising_rotation(design15, s=1.6)
    with pytest.raises(ValueError, match="lambda must be a finite"):
        ComplexGainLoop(design15).modes(complex(np.inf, 0))
