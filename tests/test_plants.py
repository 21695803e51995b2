"""Plants (eq. (1), (3), (12)-(13), :mod:`repswitch.plants`) against independent evaluations: the endoscope
axis, gain-error copies, a general plant against python-control, the minimum-phase and stability
checks, the exact division by ``1 - z^-1``, bad plants and gain errors refused."""
import control
import numpy as np
import pytest

from repswitch.plants import DiscretePlant, divide_by_one_minus_z

W = np.linspace(0.05, 78.0, 57)  # rad/s, below the Nyquist frequency pi/Ts = 78.5 rad/s


def _ss_freq(A, B, C, D, z):
    n = A.shape[0]
    return np.array([(C @ np.linalg.solve(zi * np.eye(n) - A, B) + D)[0, 0] for zi in z])


def test_endoscope_axis_is_Ts_z4_over_integrator(axis):
    z = np.exp(1j * W * axis.Ts)
    expected = axis.Ts * z**-4 / (1 - z**-1)
    assert np.allclose(axis.frequency_response(W), expected, rtol=1e-12)
    tf = axis.to_tf()
    assert np.allclose(np.squeeze(tf(z)), expected, rtol=1e-10)
    A, B, C, D = axis.state_space()
    assert A.shape == (4, 4)  # order deg + d - 1 = 1 + 3: minimal
    assert np.allclose(_ss_freq(A, B, C, D, z), expected, rtol=1e-10)
    assert axis.has_integral_effect() and axis.is_minimum_phase() and axis.is_stable_or_integral()


@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_gain_error_copy_scales_the_transfer_function(axis, gain_at):
    p = axis.with_gain_error(-0.3)
    z = np.exp(1j * W * axis.Ts)
    assert np.allclose(_ss_freq(*p.state_space(gain_at), z), 0.7 * axis.frequency_response(W), rtol=1e-10)
    s = control.ss(*p.state_space(gain_at), p.Ts)
    assert np.linalg.matrix_rank(control.ctrb(s.A, s.B)) == 4
    assert np.linalg.matrix_rank(control.obsv(s.A, s.C)) == 4


def test_general_plant_matches_python_control():
    p = DiscretePlant(b=[1.0, 0.5], a=[1.0, -1.2, 0.35], d=2, Ts=0.01)
    z = np.exp(1j * np.linspace(1, 300, 40) * p.Ts)
    ref = control.tf([1.0, 0.5], [1.0, -1.2, 0.35], 0.01) * control.tf([1], [1, 0], 0.01)
    assert np.allclose(_ss_freq(*p.state_space(), z), np.squeeze(ref(z)), rtol=1e-10)
    assert np.allclose(np.squeeze(p.to_tf()(z)), np.squeeze(ref(z)), rtol=1e-10)
    assert p.is_minimum_phase() and not p.has_integral_effect()
    assert np.allclose(sorted(p.poles.real), [0.5, 0.7])


def test_minimum_phase_and_stability_checks():
    assert not DiscretePlant(b=[1.0, -1.5], a=[1.0], d=1, Ts=0.1).is_minimum_phase()
    assert not DiscretePlant(b=[1.0], a=[1.0, -1.5], d=1, Ts=0.1).is_stable_or_integral()
    p = DiscretePlant(b=[1.0], a=[1.0, -2.0, 1.0], d=1, Ts=0.1)  # double integrator
    assert p.integrator_order() == 2 and np.allclose(p.reduced_denominator(), [1.0])


@pytest.mark.parametrize("kwargs, name", [
    (dict(b=[1.0], a=[2.0, -1.0], d=1, Ts=0.1), "monic"),
    (dict(b=[1.0], a=[1.0, -1.0], d=0, Ts=0.1), "d must"),
    (dict(b=[1.0], a=[1.0, -1.0], d=1, Ts=0.0), "Ts"),
    (dict(b=[np.nan], a=[1.0], d=1, Ts=0.1), "b must"),
])
def test_bad_plants_are_rejected(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DiscretePlant(**kwargs)


@pytest.mark.parametrize("bad", [np.nan, np.inf, "0.1"])
def test_non_finite_delta_is_rejected(axis, bad):
    with pytest.raises(ValueError, match="delta"):
        axis.with_gain_error(bad)


def test_division_by_one_minus_z_is_exact():
    p = np.convolve([1.0, -1.0], [1.0, 2.0, -0.5])               # (1 - z^-1)(1 + 2 z^-1 - 0.5 z^-2)
    np.testing.assert_array_equal(p, [1.0, 1.0, -2.5, 0.5])
    np.testing.assert_array_equal(divide_by_one_minus_z(p), [1.0, 2.0, -0.5])
    np.testing.assert_array_equal(divide_by_one_minus_z([1.0, -2.0, 1.0]), [1.0, -1.0])   # (1 - z^-1)^2
    with pytest.raises(ValueError, match=r"does not vanish at z = 1 \(p\(1\) = 0.5\)"):
        divide_by_one_minus_z([1.0, -0.5])
    plant = DiscretePlant(b=[0.04], a=[1.0, -2.0, 1.0], d=4, Ts=0.04)    # two integrators
    assert plant.integrator_order() == 2 and plant.reduced_denominator().tolist() == [1.0]
