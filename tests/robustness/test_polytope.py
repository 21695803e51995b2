"""The endoscope loop's polytope (:func:`repswitch.robustness.polytope.loop_polytope`): the closed loop of
Figs. 9, 10 at any gain error, its Lyapunov scaling a similarity, bad arguments named."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.closedloop import mode_matrices, spectral_radius
from repswitch.robustness import loop_polytope


def test_polytope_matches_the_closed_loop_at_any_delta(input15):
    for delta in (-0.7, 0.13, 0.45):
        for A, B in zip(input15.at(delta), mode_matrices(ControllerDesign.paper(15, 4.0), delta)):
            np.testing.assert_allclose(A, B, atol=1e-12)
    assert input15.n == 40
    assert np.linalg.matrix_rank(input15.Ad[0]) == 1  # delta scales one input: rank-one perturbation


def test_lyapunov_scaling_is_a_similarity(input15):
    scaled, S = input15.lyapunov_scaled()
    for A, B in zip(scaled.at(0.2), input15.at(0.2)):
        np.testing.assert_allclose(A @ S, S @ B, atol=1e-9 * np.abs(S).max())
        assert spectral_radius(A) == pytest.approx(spectral_radius(B), abs=1e-6)
    assert np.linalg.cond(S) > 10  # the raw coordinates are badly scaled


@pytest.mark.parametrize("kwargs, word", [({"N": 3}, "N"), ({"C": float("inf")}, "C"),
                                          ({"gain_at": "middle"}, "gain_at")])
def test_loop_polytope_bad_arguments(kwargs, word):
    args = {"N": 15, "C": 4.0} | kwargs
    with pytest.raises(ValueError, match=word):
        loop_polytope(ControllerDesign.paper(args.pop("N"), args.pop("C")), **args)


def test_sha256_identifies_the_system_bit_for_bit(input15):
    """A system built again has the same digest; one ulp in one entry, or the roles of ``A0`` and
    ``Ad`` exchanged, give another."""
    from repswitch.robustness.polytope import AffineModes

    again = ControllerDesign.paper(15, 4.0).polytope("input")
    assert again.sha256 == input15.sha256 and len(input15.sha256) == 64
    A0 = [a.copy() for a in input15.A0]
    A0[1][3, 7] = np.nextafter(A0[1][3, 7], np.inf)
    assert AffineModes(tuple(A0), input15.Ad).sha256 != input15.sha256
    assert AffineModes(input15.Ad, input15.A0).sha256 != input15.sha256
