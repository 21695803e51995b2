"""Time series on the paper's axes (``repswitch.plotting.timeseries``): readable at the book's width."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from repswitch.plotting.style import FONT, HEADROOM, WIDTH  # noqa: E402
from repswitch.plotting.timeseries import mark_events, plot_runs  # noqa: E402
from repswitch.scenarios import get_scenario  # noqa: E402


class _Run:
    """The attributes of a simulation result the helpers read."""
    def __init__(self, t, y, r):
        self.t, self.y, self.r = t, y, r


@pytest.fixture
def runs():
    t = np.arange(0.0, 100.0, 0.04)
    r = np.where(t >= 50.0, 50.0, 0.0)
    return [_Run(t, r + 100.0 * np.cos(np.pi * t / 5.0) ** 4 * (t < 10.0), r) for _ in range(2)]


def test_stacked_runs_fit_the_books_width_with_one_legend_above_the_data(runs):
    sc = get_scenario("fig2", duration=100.0, period=5.0)
    fig = plot_runs(runs, ["$\\delta = 0$", "$\\delta = 0.3$"], "", sc)
    try:
        assert fig.get_size_inches()[0] == WIDTH == 7.0
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        sizes = [t.get_fontsize() for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]
        assert min(sizes) >= FONT == 9
        legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
        assert len(legends) == 1 and [t.get_text() for t in legends[0].get_texts()] == ["output $Y_d$", "reference $R$"]
        box = legends[0].get_window_extent(renderer)
        assert not any(box.overlaps(a.get_window_extent(renderer)) for a in fig.axes)     # clear of every panel
        assert [a.get_title(loc="left") for a in fig.axes] == ["$\\delta = 0$", "$\\delta = 0.3$"]
    finally:
        plt.close(fig)


def test_event_labels_get_head_room_above_the_data_on_linear_and_log_axes():
    sc = get_scenario("fig2", duration=100.0, period=5.0)        # on at 5 s, R at 50 s, D at 80 s
    fig, (lin, log) = plt.subplots(2, 1)
    try:
        lin.plot([0, 100], [0, 100]); lin.set_xlim(0, 100); lin.set_ylim(0, 100)
        log.semilogy([0, 100], [1e-4, 1e2]); log.set_xlim(0, 100); log.set_ylim(1e-4, 1e2)
        mark_events(lin, sc); mark_events(log, sc)
        assert lin.get_ylim() == pytest.approx((0.0, 100.0 * (1 + HEADROOM)))
        assert np.log10(log.get_ylim()[1]) == pytest.approx(2 + 6 * HEADROOM)
        assert [t.get_text() for t in lin.texts] == ["on", "R", "D"]
        assert [t.xy[0] for t in lin.texts] == [5.0, 50.0, 80.0]
    finally:
        plt.close(fig)
