"""The two-axis loop (:mod:`repswitch.jacobian.loop`): two copies of the SISO loop of Figs. 9-10 when
``M = I``, the gain-error loop of (21) per axis when ``M`` is diagonal, the sensitivity
``(I + M L)^-1`` of eq. (8) with the SISO loop's ``L`` in both modes, exactly affine in ``M``."""
import numpy as np
import pytest
import scipy.linalg

from repswitch.closedloop import mode_matrices, switched_loop
from repswitch.design import ControllerDesign
from repswitch.jacobian.loop import connect_by_name, coupling_channel, coupling_modes, law_modes, two_axis_loop
from repswitch.jacobian.uncertainty import rotation
from repswitch.plants import DiscretePlant
from repswitch.switching import SwitchingLaw


@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_identity_is_two_copies_of_the_siso_loop(design15, gain_at):
    siso = mode_matrices(design15, 0.0, gain_at)
    for m in (1, 2):
        loop = two_axis_loop(design15, np.eye(2), (m, m), gain_at)
        A = np.asarray(loop.A)
        # python-control's interconnect of the SISO loop and the closure by linear algebra: equal to rounding
        np.testing.assert_allclose(A, scipy.linalg.block_diag(siso[m - 1], siso[m - 1]), rtol=0, atol=1e-14)
        ref = switched_loop(design15.prc, 4.0, 0.0, m, gain_at)
        n = ref.nstates
        # inputs [r_x, r_y, d_x, d_y], outputs [yd_x, yd_y, et_x, et_y]; the SISO loop's [r, d], [yd, et]
        for a in (0, 1):
            rows, cols = slice(a * n, (a + 1) * n), [a, 2 + a]
            B, C, D = np.asarray(loop.B), np.asarray(loop.C), np.asarray(loop.D)
            for got, want in ((B[rows][:, cols], ref.B), (C[[a, 2 + a]][:, rows], ref.C), (D[[a, 2 + a]][:, cols], ref.D)):
                np.testing.assert_allclose(got, np.asarray(want), rtol=0, atol=1e-14)
            assert not np.any(np.asarray(loop.B)[rows][:, [1 - a, 3 - a]])


@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_diagonal_error_is_the_gain_error_loop_of_each_axis_in_each_mode(design7, gain_at):
    d1, d2 = 0.2, -0.15
    for modes in law_modes("per-axis"):
        A = np.asarray(two_axis_loop(design7, np.diag([1 + d1, 1 + d2]), modes, gain_at).A)
        ref = scipy.linalg.block_diag(mode_matrices(design7, d1, gain_at)[modes[0] - 1],
                                      mode_matrices(design7, d2, gain_at)[modes[1] - 1])
        np.testing.assert_allclose(A, ref, rtol=0, atol=1e-13)


@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_scaled_identity_is_the_scalar_gain_error_loop(design15, gain_at):
    s = 1.3
    siso = mode_matrices(design15, s - 1.0, gain_at)
    for k, A in enumerate(coupling_modes(design15, "common", gain_at).at(s * np.eye(2))):
        np.testing.assert_allclose(A, scipy.linalg.block_diag(siso[k], siso[k]), rtol=0, atol=1e-13)


@pytest.mark.parametrize("mode", [1, 2])
def test_sensitivity_is_the_matrix_form_of_eq8(design15, mode):
    """Yd = (I + M L)^-1 D with the scalar loop gain L = 1 / S - 1 of the SISO loop's sensitivity S."""
    M = np.array([[1.1, 0.25], [-0.3, 0.85]])
    siso = switched_loop(design15.prc, 4.0, 0.0, mode)
    for gain_at in ("input", "output"):
        loop = two_axis_loop(design15, M, (mode, mode), gain_at)
        for w in (0.05, 0.7, 2.1):
            z = np.exp(1j * w)
            L = 1.0 / siso(z)[0, 1] - 1.0
            ref = np.linalg.inv(np.eye(2) + M * L)
            np.testing.assert_allclose(loop(z)[:2, 2:], ref, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("law", ["common", "per-axis"])
@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_affine_form_is_the_interconnected_loop(design7, law, gain_at):
    rng = np.random.default_rng(30)
    modes = coupling_modes(design7, law, gain_at)
    assert modes.n == 2 * design7.mode_matrices(0.0)[0].shape[0] and modes.modes == law_modes(law)
    for M in (rng.normal(size=(2, 2)), rotation(0.4, 1.2)):
        for A, m in zip(modes.at(M), modes.modes):
            np.testing.assert_allclose(A, np.asarray(two_axis_loop(design7, M, m, gain_at).A), rtol=0, atol=1e-12)


def test_different_axis_controllers_and_the_memory_gate(design15):
    from dataclasses import replace

    other = replace(design15, C=2.0)
    A = np.asarray(two_axis_loop((design15, other), np.eye(2), (1, 2)).A)
    np.testing.assert_allclose(A, scipy.linalg.block_diag(mode_matrices(design15, 0.0)[0],
                                                          mode_matrices(other, 0.0)[1]), rtol=0, atol=1e-14)
    gated = replace(design15, switching=SwitchingLaw(1.0, "event", gate="memory"))
    A = np.asarray(two_axis_loop(gated, np.eye(2), (2, 2)).A)
    np.testing.assert_allclose(A, scipy.linalg.block_diag(*[mode_matrices(gated, 0.0)[1]] * 2), rtol=0, atol=1e-14)


def test_channel_has_no_feedthrough_and_bad_input_is_named(design15):
    ch = coupling_channel(design15, (1, 1))
    assert ch.ninputs == 6 and ch.noutputs == 6 and not np.any(np.asarray(ch.D)[4:, 4:])
    with pytest.raises(ValueError, match="M must be a finite real 2x2"):
        two_axis_loop(design15, np.ones((3, 3)), (1, 1))
    with pytest.raises(ValueError, match="M must be a finite real 2x2"):
        two_axis_loop(design15, [[1, np.nan], [0, 1]], (1, 1))
    with pytest.raises(ValueError, match="modes must be a pair"):
        two_axis_loop(design15, np.eye(2), (1, 3))
    with pytest.raises(ValueError, match="law must be"):
        coupling_modes(design15, "both")
    with pytest.raises(ValueError, match="gain_at must be"):
        coupling_modes(design15, "common", "middle")
    with pytest.raises(ValueError, match="same model"):
        two_axis_loop((design15, ControllerDesign(DiscretePlant([0.04], [1.0, -1.0], 3, 0.04), 15)), np.eye(2), (1, 1))
    with pytest.raises(ValueError, match="design must be a ControllerDesign or a pair"):
        two_axis_loop("paper", np.eye(2), (1, 1))


def test_connection_by_name_refuses_what_it_cannot_connect():
    import control

    gain = control.ss([], [], [], [[2.0]], 1.0, inputs=["a"], outputs=["b"])
    again = control.ss([], [], [], [[1.0]], 1.0, inputs=["b"], outputs=["b"])
    with pytest.raises(ValueError, match="'b' is the output of two blocks"):
        connect_by_name([gain, again], ["a"], ["b"], 1.0)
    with pytest.raises(ValueError, match="block input 'a' must be either"):
        connect_by_name([gain], [], ["b"], 1.0)
    with pytest.raises(ValueError, match=r"no block gives the output\(s\) \['c'\]"):
        connect_by_name([gain], ["a"], ["c"], 1.0)
    half = control.ss([], [], [], [[0.5]], 1.0, inputs=["b"], outputs=["a"])
    with pytest.raises(ValueError, match="algebraic loop is singular"):          # a = b / 2, b = 2 a: any a
        connect_by_name([gain, half], [], ["b"], 1.0)
