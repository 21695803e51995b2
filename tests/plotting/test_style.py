"""The figure style of the book (``repswitch.plotting.style``): legends and event labels clear of the data."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from repswitch.plotting.style import (FONT, HEADROOM, WIDTH, figure_legend_above, legend_above,  # noqa: E402
                                      legend_below, mark_times)


def _boxes(fig, legend, ax):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return legend.get_window_extent(renderer), ax.get_window_extent(renderer)


def test_legend_above_sits_over_the_axes():
    fig, ax = plt.subplots(figsize=(WIDTH, 3))
    try:
        ax.plot([0, 1], [0, 1], label="a"); ax.plot([0, 1], [1, 0], label="b")
        leg = legend_above(ax)
        box, axes = _boxes(fig, leg, ax)
        assert box.y0 >= axes.y1 - 1
        assert all(t.get_fontsize() >= FONT for t in leg.get_texts())
    finally:
        plt.close(fig)


@pytest.mark.parametrize("label, ncol", [("short", 2), ("a label of more than thirty-eight characters", 1)])
def test_legend_below_sits_under_the_axes_in_two_columns_when_labels_are_short(label, ncol):
    fig, ax = plt.subplots(figsize=(WIDTH, 3))
    try:
        ax.plot([0, 1], [0, 1], label=label); ax.plot([0, 1], [1, 0], label="b")
        leg = legend_below(ax)
        box, axes = _boxes(fig, leg, ax)
        assert box.y1 <= axes.y0 + 1
        assert leg._ncols == ncol
    finally:
        plt.close(fig)


def test_figure_legend_above_clears_every_panel():
    fig, axes = plt.subplots(2, 1, figsize=(WIDTH, 4))
    try:
        lines = [axes[0].plot([0, 1], [0, 1])[0], axes[1].plot([0, 1], [1, 0])[0]]
        fig.tight_layout()
        leg = figure_legend_above(fig, lines, ["a", "b"])
        for ax in axes:
            box, panel = _boxes(fig, leg, ax)
            assert not box.overlaps(panel)
    finally:
        plt.close(fig)


def test_mark_times_adds_head_room_and_skips_events_outside_the_time_range():
    fig, ax = plt.subplots()
    try:
        ax.plot([0, 10], [0, 50]); ax.set_xlim(0, 10); ax.set_ylim(0, 50)
        mark_times(ax, [(2.0, "on"), (12.0, "late"), (7.0, "push")])
        assert ax.get_ylim() == pytest.approx((0.0, 50.0 * (1 + HEADROOM)))
        assert [t.get_text() for t in ax.texts] == ["on", "push"]
        assert all(t.get_fontsize() >= FONT for t in ax.texts)
    finally:
        plt.close(fig)
