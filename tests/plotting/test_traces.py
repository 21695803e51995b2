"""Figures of the test-bed chapter: Fig. 13 from recorded traces, the imperfection study, the variability sweep."""
import numpy as np

from repswitch.io import traces as tr
from repswitch.io.paths import data_dir
from repswitch.plotting.traces import fig13, plot_imperfections, plot_variability

NAMES = {"(a) PRC alone": "fig13a_prc", "(b) feedback, no switching": "fig13b_feedback",
         "(c) switching law": "fig13c_switching"}


def test_fig13_one_legend_above_the_panels_event_labels_inside(readable):
    runs = {label: tr.load_trace(data_dir() / f"{name}.csv", Ts=0.04) for label, name in NAMES.items()}
    fig = fig13(runs, "y")
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "target motion $D$ (robot still)", "measured position $Y_d$ (y)", "reference $R$", "switch closed"]
    top = fig.axes[0]
    y = runs["(a) PRC alone"]["y_y"]
    assert top.get_ylim()[1] > np.max(y) + 0.2 * np.ptp(y)     # head room for the event labels
    assert readable(fig) == []


def test_imperfections_bars_are_the_table_values(readable):
    table = {s: {n: {"next_period_peak_px": 10.0 * i + k, "residual_rms_px": 0.1 * (i + k)}
                 for k, n in enumerate(("control model", "noise", "all"))} for i, s in enumerate(("prc", "switching"))}
    fig = plot_imperfections(table, ("next_period_peak_px", "residual_rms_px"))
    widths = sorted(p.get_width() for p in fig.axes[0].patches)
    assert widths == sorted(v["next_period_peak_px"] for rows in table.values() for v in rows.values())
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["control model", "noise", "all"]
    assert fig.axes[0].get_xlabel() == "px"
    assert readable(fig) == []


def test_variability_means_and_spreads_over_seeds(readable):
    cvs = [0.0, 0.05]
    values = np.array([[1.0, 3.0], [4.0, 8.0]])             # CV x seed
    sweep = {s: {"residual_rms_px": values, "closings_per_min": values, "closed_fraction": values / 10}
             for s in ("feedback", "switching")}
    fig = plot_variability(cvs, sweep)
    line = fig.axes[0].lines[0]
    np.testing.assert_allclose(line.get_xdata(), [0.0, 5.0])
    np.testing.assert_allclose(line.get_ydata(), [2.0, 6.0])
    assert readable(fig) == []
