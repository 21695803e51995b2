"""Figures of the robust-stability chapter (Fig. 8 map, certified region, bounds of one gain)."""
import matplotlib.pyplot as plt
import numpy as np

from repswitch.plotting.robustness import PAPER_FIG8, plot_bounds, plot_gain_map, plot_region

ROWS = [{"C": c, "delta_min": -0.1 * c, "delta_max": 0.08 * c, "spectral_min": -1.0, "spectral_max": 0.6}
        for c in (1.0, 2.0, 3.0, 4.0)]


def test_gain_map_draws_each_bound_and_names_each_series(readable):
    fig, ax = plt.subplots(figsize=(7, 4.2))
    plot_gain_map(ax, {"linear": ROWS, "bisection": ROWS[:3]}, necessary=ROWS)
    upper = ax.lines[0]
    np.testing.assert_allclose(upper.get_xdata(), [1, 2, 3, 4])
    np.testing.assert_allclose(upper.get_ydata(), [0.08, 0.16, 0.24, 0.32])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["each mode stable (necessary)", "linear", "bisection",
                      f"paper: C = 4, [{PAPER_FIG8['delta_min']}, {PAPER_FIG8['delta_max']}]"]
    assert readable(fig) == []


def test_region_draws_the_search_points_over_the_paper_star(readable):
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    boundary = [(0.0, -0.5), (0.2, -0.4), (0.3, -0.33)]
    plot_region(ax, {"quadratic": boundary}, points={"linear": (-0.325, 0.3)}, necessary=(-1.0, 0.5))
    lines = {line.get_label(): k for k, line in enumerate(ax.lines)}
    assert lines["linear"] > lines["paper (Fig. 8)"]          # the open marker stays visible
    np.testing.assert_allclose(ax.lines[0].get_xydata(), [(-0.5, 0.0), (-0.4, 0.2), (-0.33, 0.3)])
    assert readable(fig) == []


def test_bounds_bar_spans_each_certified_interval(readable):
    fig, ax = plt.subplots(figsize=(7, 3.8))
    plot_bounds(ax, {"quadratic": (-0.3, 0.3), "dwell": (-0.9, 0.45)}, {"destabilising": (None, 0.47)})
    bars = [(p.get_x(), p.get_x() + p.get_width()) for p in ax.patches]
    np.testing.assert_allclose(bars, [(-0.3, 0.3), (-0.9, 0.45)])
    assert [t.get_text() for t in ax.get_yticklabels()] == ["destabilising", "dwell", "quadratic"]
    assert readable(fig) == []


def test_the_readability_check_flags_what_it_should(readable):
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot([0, 1], [0, 1], label="data")
    ax.legend(fontsize=7, loc="upper left")
    problems = readable(fig)
    assert any("9.00 in wide" in p for p in problems)
    assert any("'data' at 7.0 pt" in p for p in problems)
    assert any("over an axes" in p for p in problems)
