"""The target motion of the test bed (:mod:`repswitch.testbed.motion`): a push is a held minimum-jerk
movement, human breathing without variability is the device's motion and varies as asked."""
import numpy as np
import pytest

from repswitch.testbed import DeviceMotion, HumanBreathing, Push


def test_push_is_a_held_minimum_jerk_movement():
    p = Push(2.0, (10.0, -40.0), duration=0.5)
    t = np.array([0.0, 2.0, 2.25, 2.5, 9.0])
    np.testing.assert_allclose(p(t), [[0, 0], [0, 0], [5, -20], [10, -40], [10, -40]], atol=1e-12)
    tt = np.linspace(1.9, 2.6, 7001)
    v = np.gradient(p(tt)[:, 1], tt)
    assert abs(v[np.argmin(abs(tt - 2.0))]) < 1e-3 and abs(v[np.argmin(abs(tt - 2.5))]) < 1e-3
    assert np.max(np.abs(v)) == pytest.approx(1.875 * 40 / 0.5, rel=1e-3)  # 15/8 of the mean speed


def test_human_breathing_without_variability_is_the_device_and_varies_as_asked():
    t = np.arange(0, 30, 0.04)
    np.testing.assert_allclose(HumanBreathing(period_cv=0, amplitude_cv=0)(t), DeviceMotion()(t), atol=1e-9)
    h = HumanBreathing(period_cv=0.1, amplitude_cv=0.0, seed=2)
    _, periods, gains = h.cycles(5000.0)
    assert np.std(periods) / np.mean(periods) == pytest.approx(0.1, rel=0.1)
    assert np.all(gains == 1.0)
    np.testing.assert_array_equal(h.cycles(50.0)[1], periods[: h.cycles(50.0)[1].size])  # duration-independent
