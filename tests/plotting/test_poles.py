"""Pole maps (``repswitch.plotting.poles``): the PRC loop's poles against the law of (5)."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from repswitch.plotting.poles import plot_poles, plot_radius_law  # noqa: E402


def test_the_radius_law_is_abs_delta_to_the_one_over_n():
    fig, ax = plt.subplots()
    try:
        plot_radius_law(ax, [-0.3, 0.9], [0.9904, 0.9992], 125)
        curve, unit, points = ax.lines
        x, y = curve.get_data()
        assert np.allclose(y, np.abs(x) ** (1 / 125)) and x.min() == -1.2 and x.max() == 1.2
        assert np.interp(0.3, x, y) == pytest.approx(0.3 ** (1 / 125), abs=1e-4)
        assert list(unit.get_ydata()) == [1.0, 1.0]
        assert list(points.get_xdata()) == [-0.3, 0.9] and list(points.get_ydata()) == [0.9904, 0.9992]
    finally:
        plt.close(fig)


def test_poles_are_drawn_with_the_unit_circle_and_their_own_circle():
    poles = 0.5 * np.exp(2j * np.pi * np.arange(8) / 8)
    fig, ax = plt.subplots()
    try:
        plot_poles(ax, poles, "p", radius=0.5, color="C1")
        unit, own, marks = ax.lines
        assert np.allclose(np.hypot(*unit.get_data()), 1.0) and np.allclose(np.hypot(*own.get_data()), 0.5)
        assert np.allclose(marks.get_xdata() + 1j * marks.get_ydata(), poles) and marks.get_label() == "p"
    finally:
        plt.close(fig)
