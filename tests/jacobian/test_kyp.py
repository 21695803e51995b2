"""The multiplier test of the complex-gain channel (:mod:`repswitch.jacobian.kyp`): its certificate ``I_2 ⊗ P``
holds on the two-axis matrices built anew (and inside the sector), its margin is that of the realified
conditions, without rotation it is the scalar multiplier test on the interval of the scales, the real part of a
Hermitian certificate is one (the reduction the test rests on), a tampered certificate is refused, and the
first-order test certifies the same rotation to the bisection's resolution."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.certificate import JacobianQuadraticTest, certified_rotation, loop_recheck
from repswitch.jacobian.kyp import ComplexGainMultiplierTest, check_deltas, hermitian_margin
from repswitch.jacobian.loop import law_modes, two_axis_loop
from repswitch.jacobian.maps import RotationMapSettings
from repswitch.jacobian.uncertainty import RotationScaleSet, as_matrix, rotation
from repswitch.robustness.certificate import CERTIFIED, INCONCLUSIVE, recheck
from repswitch.robustness.quadratic.kyp import MultiplierTest


def _realified(X):
    """``[[Re X, -Im X], [Im X, Re X]]``: ``X`` acting on ``x_x + j x_y`` as a real map of ``[x_x; x_y]``."""
    return np.block([[X.real, -X.imag], [X.imag, X.real]])


def _p_norm(P, A):
    """``||P^(1/2) A P^(-1/2)||_2``: below 1 iff ``P - A' P A > 0`` (for ``P > 0``)."""
    w, V = np.linalg.eigh(P)
    assert w.min() > 0
    R = (V * np.sqrt(w)) @ V.T
    return np.linalg.norm(R @ A @ np.linalg.inv(R), 2)


@pytest.fixture(scope="module")
def kyp7(design7):
    return ComplexGainMultiplierTest(design7, "input")


def test_hermitian_margin_is_the_margin_of_the_realified_conditions():
    rng = np.random.default_rng(7)
    n = 6
    A = [0.3 * (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))) for _ in range(3)]
    L = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    P = L @ L.conj().T + n * np.eye(n)
    expected = recheck([_realified(P)], [(0, _realified(a), 0) for a in A])
    assert hermitian_margin(P, A) == pytest.approx(expected, rel=1e-10)
    assert hermitian_margin(np.full((n, n), np.nan), A) == -np.inf


def test_the_two_axis_loop_is_the_realified_complex_gain_loop(design7):
    lam = 1.02 * np.exp(0.3j)
    poly = design7.polytope("output")
    for m, (a0, ad) in zip(law_modes("common"), zip(poly.A0, poly.Ad)):
        two = np.asarray(two_axis_loop(design7, as_matrix(lam), m, "output").A)
        assert np.abs(two - _realified(a0 + (lam - 1.0) * ad)).max() < 1e-12


def test_certificate_holds_on_the_two_axis_matrices_and_inside_the_sector(design7, kyp7):
    region = RotationScaleSet(np.radians(15.0), 0.97, 1.0)
    result = kyp7.polygon(region.polygon(1e-2) - 1.0)
    assert result.verdict == CERTIFIED and result.checked_margin >= result.margin
    P = np.kron(np.eye(2), kyp7.scaling.T @ result.P[0] @ kyp7.scaling)   # I_2 ⊗ P in the loop's own coordinates
    vertices = region.vertices(1e-2)
    conds = [(0, np.asarray(two_axis_loop(design7, V, m).A), 0) for V in vertices for m in law_modes("common")]
    assert recheck([P], conds) > 0
    rng = np.random.default_rng(3)
    for t, s in zip(rng.uniform(-region.theta_max, region.theta_max, 3), rng.uniform(0.97, 1.0, 3)):
        for m in law_modes("common"):
            assert _p_norm(P, np.asarray(two_axis_loop(design7, rotation(t, s), m).A)) < 1.0
    cert = JacobianQuadraticTest(design7, tol=1e-2, test="multiplier")(region)
    assert cert.certified and cert.vertices == len(vertices)
    assert cert.rechecked_margin == pytest.approx(cert.result.checked_margin, rel=1e-8)


def test_without_rotation_it_is_the_scalar_test_on_the_interval_of_the_scales(design7, kyp7):
    scalar = MultiplierTest(design7.polytope("input"))
    for s_min, s_max in ((0.8, 1.2), (0.6, 1.4)):
        deltas = RotationScaleSet(0.0, s_min, s_max).polygon() - 1.0
        assert np.allclose(deltas, [s_min - 1.0, s_max - 1.0])
        ours, ref = kyp7.polygon(deltas), scalar(s_min - 1.0, s_max - 1.0)
        assert ours.verdict == ref.verdict
        assert ours.signed_margin == pytest.approx(ref.signed_margin, abs=1e-6)
    assert ref.verdict != CERTIFIED                          # the second interval reaches beyond the scalar bound


def test_the_real_part_of_a_hermitian_certificate_is_one(design7, quadratic7):
    region = RotationScaleSet(np.radians(3.0), 0.95, 1.05)
    cert = quadratic7(region)                                # the first-order test's P on the two axes
    assert cert.certified
    n = cert.P.shape[0] // 2
    X = 0.5 * (cert.P[:n, :n] + cert.P[n:, n:])
    conds = [(0, np.asarray(two_axis_loop(design7, V, m).A), 0) for V in region.vertices(1e-2)
             for m in law_modes("common")]
    assert recheck([np.kron(np.eye(2), X)], conds) > 0      # I_2 ⊗ Re(X + jY): the polygon is its own conjugate


def test_a_tampered_certificate_is_refused(design7, monkeypatch):
    test = JacobianQuadraticTest(design7, tol=1e-2, test="multiplier")
    region = RotationScaleSet(np.radians(10.0))
    honest = test.multiplier.polygon

    def tampered(deltas):
        r = honest(deltas)
        w, V = np.linalg.eigh(r.P[0])
        r.P = [r.P[0] - 1.01 * w[0] * np.outer(V[:, 0], V[:, 0])]   # no longer positive definite
        return r

    monkeypatch.setattr(test.multiplier, "polygon", tampered)
    cert = test(region)
    assert cert.result.certified and cert.rechecked_margin < 0
    assert cert.verdict == INCONCLUSIVE and not cert.certified
    monkeypatch.undo()
    cert = test(region)
    S = np.kron(np.eye(2), test.multiplier.scaling)
    P = np.kron(np.eye(2), cert.result.P[0])
    beyond = RotationScaleSet(np.radians(24.0)).vertices(1e-2)          # the same P on a larger set
    assert cert.certified and loop_recheck(design7, beyond, "common", "input", P, S) < cert.result.margin


def test_only_the_complex_gain_loop_is_accepted(design7):
    with pytest.raises(ValueError, match="test 'multiplier' needs the complex-gain loop: law must be 'common'"):
        JacobianQuadraticTest(design7, law="per-axis", test="multiplier")
    with pytest.raises(ValueError, match="test 'multiplier' needs the complex-gain loop: design must be one"):
        JacobianQuadraticTest((design7, replace(design7, C=3.0)), test="multiplier")
    with pytest.raises(ValueError, match="test must be 'first-order' or 'multiplier'"):
        JacobianQuadraticTest(design7, test="kyp")
    with pytest.raises(ValueError, match="test 'multiplier' applies to the common law"):
        RotationMapSettings(law="per-axis", test="multiplier")
    assert RotationMapSettings().test == "multiplier" and RotationMapSettings(law="per-axis").test == "first-order"
    with pytest.raises(ValueError, match="deltas must be symmetric about the real axis"):
        check_deltas([0.1 + 0.2j, 0.1])
    with pytest.raises(ValueError, match="deltas must be a non-empty 1-D sequence"):
        check_deltas([[0.1]])


@pytest.mark.slow
def test_the_first_order_test_certifies_the_same_rotation(design7):
    """The multiplier test's bisection to 0.1 deg against the first-order test (16) on the two-axis
    matrices: the first-order test certifies the arc of the multiplier's ``theta_max`` and not the one
    0.1 deg beyond, so the two largest rotations agree to the resolution (the multiplier test is
    sufficient only; measured 0.04 deg smaller at the input, 0.006 at the output).  Both on the polygon of
    one piece (excess up to 0.1, three vertices): the rotation the tests reach is set at the arc's ends,
    vertices of every polygon (the multiplier's ``theta_max`` is that of the polygon of excess 1e-2)."""
    for g in ("input", "output"):
        kyp = certified_rotation(JacobianQuadraticTest(design7, "common", g, 0.1, test="multiplier"), tol_deg=0.1)
        first = JacobianQuadraticTest(design7, "common", g, 0.1)
        assert kyp.certificate.certified and 0 < kyp.theta_max < kyp.theta_unstable
        assert kyp.certificate.vertices == 3
        assert first(RotationScaleSet(kyp.theta_max)).certified
        assert not first(RotationScaleSet(kyp.theta_max + np.radians(0.1))).certified
