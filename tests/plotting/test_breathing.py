"""Figures of the real-breathing chapter (notebook 09)."""
import numpy as np

from repswitch.plotting.breathing import (plot_delta_grid, plot_errors, plot_push_effect, plot_recordings,
                                          plot_spread_sweep)

LONG = "predictive, RLS with the period memory as a regressor + event switch"


def _run(seed):
    t = np.arange(0, 140, 0.04)
    error = np.random.default_rng(seed).normal(0, 2.0, t.size)
    return {"t": t, "error": error, "switch": (np.sin(t) > 0.5).astype(float)}


def test_recordings_one_row_per_session_each_box_labelled_with_its_mean_and_spread(readable):
    t = np.arange(0, 80, 0.04)
    rng = np.random.default_rng(3)
    names = [f"s{s}-{m}" for s in (1, 2, 3) for m in ("LAC", "UAC", "UCC")]
    traces = {n: (t, np.sin(2 * np.pi * t / 5 + k)) for k, n in enumerate(names)}
    cycles = {n: rng.uniform(3.0, 7.0, 20) for n in names}
    groups = {f"session {s}": {m: f"s{s}-{m}" for m in ("LAC", "UAC", "UCC")} for s in (1, 2, 3)}
    fig = plot_recordings(traces, cycles, groups)
    assert fig.get_size_inches()[1] <= 7.0                        # nine recordings, three rows
    assert [a.get_title(loc="left") for a in fig.axes[::2]] == ["session 1", "session 2", "session 3"]
    c = cycles["s2-UAC"]
    labels = [x.get_text() for x in fig.axes[3].get_yticklabels()]
    assert labels[1] == f"{np.mean(c):.2f} s ± {100 * np.std(c) / np.mean(c):.0f} %"
    assert [x.get_text() for x in fig.legends[0].get_texts()] == ["LAC", "UAC", "UCC"]
    assert [line.get_color() for line in fig.axes[4].lines[:3]] == ["C0", "C1", "C2"]
    assert max(fig.axes[0].lines[0].get_xdata()) < 60.0
    assert readable(fig) == []


def test_one_recording_alone_needs_no_legend(readable):
    t = np.arange(0, 80, 0.04)
    cycles = np.array([4.0, 5.0, 6.0])
    fig = plot_recordings({"rec": (t, np.sin(2 * np.pi * t / 5))}, {"rec": cycles})
    assert [x.get_text() for x in fig.axes[1].get_yticklabels()] == [f"5.00 s ± {100 * np.std(cycles) / 5:.0f} %"]
    assert fig.legends == []
    assert readable(fig) == []


def test_errors_rms_in_each_title_and_one_legend_above(readable):
    runs = {"C alone": _run(1), LONG: _run(2)}
    fig = plot_errors(runs, 100.0, 130.0, title="image error")
    for ax, res in zip(fig.axes, runs.values()):
        k = (res["t"] >= 100.0) & (res["t"] < 130.0)
        assert ax.get_title(loc="right") == f"RMS {np.sqrt(np.mean(res['error'][k] ** 2)):.2f} px"
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    assert readable(fig) == []


def test_R_figures_keep_their_legends_below_the_data(readable):
    rows = [{"scheme": s, "spread": sp, "R": R} for s, base in (("a", 0.1), ("b", 0.5)) for sp, R in
            ((0.0, base), (0.1, 2 * base))]
    fig = plot_spread_sweep(rows, {"a": "short", "b": LONG})
    np.testing.assert_allclose(fig.axes[0].lines[1].get_xydata(), [(0.0, 0.5), (10.0, 1.0)])
    assert fig.axes[0].get_legend()._ncols == 1               # a long label: one column
    assert readable(fig) == []
    fig = plot_delta_grid([-0.3, 0.0, 0.3], {"short": [1.0, 0.9, 1.1]}, certified=(-0.29, 0.29))
    assert readable(fig) == []
    t = np.arange(85, 110, 0.04)
    fig = plot_push_effect({"short": (t, np.zeros_like(t))}, 90.0, 5.0)
    assert fig.axes[0].get_xlim() == (89.0, 105.0)
    assert readable(fig) == []
