"""Figures of the real-breathing study (notebook 09): recordings, residuals, spread sweep, pushes, gain error.

Text keeps matplotlib's default size (10 pt): the figures are at most 7 in wide, shown about
672 px wide.  Legends sit outside the axes (below a single panel, above stacked panels), clear of
the data.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_recordings", "plot_errors", "plot_spread_sweep", "plot_push_effect", "plot_delta_grid"]


def _legend_below(ax):
    """The legend of ``ax`` under its x label, without a frame: two columns when every label is
    short enough for half the width of a 7 in figure, else one."""
    labels = ax.get_legend_handles_labels()[1]
    ncol = 2 if max(map(len, labels), default=0) <= 38 else 1
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, frameon=False)


def _finish_R(fig, ax, xlabel):
    """Axes of a figure of the ratio ``R`` (log scale) against ``xlabel``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel("R = RMS / RMS of C alone")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    _legend_below(ax)
    fig.tight_layout()
    return fig


def plot_recordings(traces: dict, cycles: dict, window: float = 60.0, figsize=(7.0, 1.7)):
    """Per recording: the motion (px) over the first ``window`` s, and the histogram of its cycle lengths.

    ``figsize`` is the width and the height of one row (one recording).
    """
    fig, axes = plt.subplots(len(traces), 2, figsize=(figsize[0], figsize[1] * len(traces) + 0.4), squeeze=False,
                             sharex="col", gridspec_kw={"width_ratios": [3, 1]})
    for (name, (t, d)), (ax, hx) in zip(traces.items(), axes):
        k = t < window
        ax.plot(t[k], d[k], lw=0.8)
        ax.set_title(name, loc="left")
        ax.set_ylabel("D (px)")
        ax.grid(True, alpha=0.3)
        c = cycles[name]
        hx.hist(c, bins=np.arange(1.0, 9.01, 0.25), color="C1")
        hx.set_title(f"{np.mean(c):.2f} s ± {100 * np.std(c) / np.mean(c):.0f} %")
        hx.set_yticks([])
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("cycle length (s)")
    fig.tight_layout(h_pad=0.4)
    return fig


def plot_errors(runs: dict, t0: float, t1: float, title: str = "", figsize=(7.0, 1.5)):
    """Image error (px) of each run over ``[t0, t1)``, the closed switch shaded; one legend above.

    ``figsize`` is the width and the height of one panel (one run).
    """
    fig, axes = plt.subplots(len(runs), 1, figsize=(figsize[0], figsize[1] * len(runs) + 0.5), sharex=True,
                             sharey=True, squeeze=False)
    shaded = None
    for ax, (label, res) in zip(axes[:, 0], runs.items()):
        k = (res["t"] >= t0) & (res["t"] < t1)
        t, e = res["t"][k], res["error"][k]
        ax.plot(t, e, lw=0.7)
        sw = res["switch"][k] > 0.5
        if sw.any():
            shaded = ax.fill_between(t, 0, 1, where=sw, transform=ax.get_xaxis_transform(), color="C3", alpha=0.2,
                                     lw=0, label="switch closed")
        ax.set_title(label, loc="left")
        ax.set_title(f"RMS {np.sqrt(np.mean(e ** 2)):.2f} px", loc="right")
        ax.set_ylabel("Yd - R (px)")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    if shaded is not None:
        fig.legend([shaded], ["switch closed"], loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    if title:
        fig.suptitle(title, x=0.0, ha="left", y=1.0, va="bottom")
    fig.tight_layout(h_pad=0.4)
    return fig


def plot_spread_sweep(rows: list, labels: dict, figsize=(7.0, 5.2)):
    """``R`` against the cycle-length spread of synthetic breathing, one line per scheme."""
    fig, ax = plt.subplots(figsize=figsize)
    for k, (scheme, label) in enumerate(labels.items()):
        pts = sorted((r["spread"], r["R"]) for r in rows if r["scheme"] == scheme)
        if pts:
            ax.plot(*zip(*[(100 * s, R) for s, R in pts]), "os^dvP<>"[k % 8] + "-", label=label)
    return _finish_R(fig, ax, "cycle-length spread (%)")


def plot_push_effect(effects: dict, t_push: float, period: float, figsize=(7.0, 4.0)):
    """What a push changes in the image error (run with push minus the same run without), per scheme;
    dotted lines one and two periods after the push (where an echo would be)."""
    fig, ax = plt.subplots(figsize=figsize)
    for label, (t, diff) in effects.items():
        ax.plot(t, diff, lw=0.8, label=label)
    for j in range(3):
        ax.axvline(t_push + j * period, color="0.4", ls=":", lw=0.8)
    ax.set_xlim(t_push - 1, t_push + 2 * period + 5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("effect of the push on Yd - R (px)")
    ax.grid(True, alpha=0.3)
    _legend_below(ax)
    fig.tight_layout()
    return fig


def plot_delta_grid(deltas, R: dict, certified: tuple | None = None, paper=(-0.325, 0.3), figsize=(7.0, 5.2)):
    """``R`` against a constant gain error ``delta`` (adaptation on), the certified interval shaded."""
    fig, ax = plt.subplots(figsize=figsize)
    for label, values in R.items():
        ax.plot(deltas, values, "o-", label=label)
    if certified is not None:
        ax.axvspan(*certified, color="C2", alpha=0.15, label="certified (frozen predictor)")
    ax.axvline(paper[0], color="k", ls="--", lw=0.8)
    ax.axvline(paper[1], color="k", ls="--", lw=0.8, label="paper's interval (Fig. 8)")
    return _finish_R(fig, ax, "gain error δ")
