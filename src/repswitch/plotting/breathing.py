"""Figures of the real-breathing study (notebook 09): recordings, residuals, spread sweep, pushes, gain error.

The figures follow :mod:`repswitch.plotting.style`: at most 7 in wide, legends outside the axes
(below a single panel, above stacked panels), clear of the data.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import WIDTH, figure_legend_above, legend_below

__all__ = ["plot_recordings", "plot_errors", "plot_spread_sweep", "plot_push_effect", "plot_delta_grid"]


def _finish_R(fig, ax, xlabel):
    """Axes of a figure of the ratio ``R`` (log scale) against ``xlabel``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel("R = RMS / RMS of C alone")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    legend_below(ax)
    fig.tight_layout()
    return fig


def plot_recordings(traces: dict, cycles: dict, groups: dict | None = None, window: float = 60.0,
                    row_height: float = 1.9):
    """The recordings, one row per group: their motion (px) over the first ``window`` s, overlaid,
    and the distribution of their cycle lengths (a box each, labelled with its mean and spread).

    Parameters
    ----------
    traces : dict
        ``name -> (t, d)``: time (s) and motion (px) of each recording.
    cycles : dict
        ``name -> cycle lengths (s)`` (:func:`repswitch.io.recordings.cycle_lengths`).
    groups : dict, optional
        ``row title -> {label: name}``: the recordings drawn together (e.g. the three markers of
        one session), a label keeping its colour in every row; default one row per recording.
    window : float
        Length (s) of motion drawn.
    row_height : float
        Height (in) of one row; the figure is :data:`~repswitch.plotting.style.WIDTH` wide.
    """
    groups = groups or {name: {name: name} for name in traces}
    colours = {}
    for members in groups.values():
        for label in members:
            colours.setdefault(label, f"C{len(colours)}")
    fig, axes = plt.subplots(len(groups), 2, figsize=(WIDTH, row_height * len(groups) + 0.5), squeeze=False,
                             sharex="col", gridspec_kw={"width_ratios": [2.6, 1]})
    for (title, members), (ax, bx) in zip(groups.items(), axes):
        stats = []
        for label, name in members.items():
            t, d = traces[name]
            k = t < window
            ax.plot(t[k], d[k], lw=0.8, color=colours[label], label=label)
            c = np.asarray(cycles[name], dtype=float)
            stats.append(f"{np.mean(c):.2f} s ± {100 * np.std(c) / np.mean(c):.0f} %")
        ax.set_title(title, loc="left")
        ax.set_ylabel("D (px)")
        ax.grid(True, alpha=0.3)
        y = np.arange(len(members))[::-1]
        box = bx.boxplot([cycles[name] for name in members.values()], positions=y, orientation="horizontal", widths=0.6,
                         patch_artist=True, showfliers=False, medianprops={"color": "k"})
        for patch, label in zip(box["boxes"], members):
            patch.set_facecolor(colours[label])
            patch.set_alpha(0.6)
        bx.set_yticks(y, stats)
        bx.yaxis.tick_right()
        bx.set_ylim(-0.6, len(members) - 0.4)
        bx.grid(True, axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("cycle length (s)")
    fig.tight_layout(h_pad=0.6)
    if len(colours) > 1:
        handles = {h.get_label(): h for ax in axes[:, 0] for h in ax.get_lines()}
        figure_legend_above(fig, [handles[label] for label in colours], list(colours), ncol=len(colours))
    return fig


def plot_errors(runs: dict, t0: float, t1: float, title: str = "", figsize=(WIDTH, 1.5)):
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
        figure_legend_above(fig, [shaded], ["switch closed"], ncol=1, loc="lower right")
    if title:
        fig.suptitle(title, x=0.0, ha="left", y=1.0, va="bottom")
    fig.tight_layout(h_pad=0.4)
    return fig


def plot_spread_sweep(rows: list, labels: dict, figsize=(WIDTH, 5.2)):
    """``R`` against the cycle-length spread of synthetic breathing, one line per scheme."""
    fig, ax = plt.subplots(figsize=figsize)
    for k, (scheme, label) in enumerate(labels.items()):
        pts = sorted((r["spread"], r["R"]) for r in rows if r["scheme"] == scheme)
        if pts:
            ax.plot(*zip(*[(100 * s, R) for s, R in pts]), "os^dvP<>"[k % 8] + "-", label=label)
    return _finish_R(fig, ax, "cycle-length spread (%)")


def plot_push_effect(effects: dict, t_push: float, period: float, figsize=(WIDTH, 4.0)):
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
    legend_below(ax)
    fig.tight_layout()
    return fig


def plot_delta_grid(deltas, R: dict, certified: tuple | None = None, paper=(-0.325, 0.3), figsize=(WIDTH, 5.2)):
    """``R`` against a constant gain error ``delta`` (adaptation on), the certified interval shaded."""
    fig, ax = plt.subplots(figsize=figsize)
    for label, values in R.items():
        ax.plot(deltas, values, "o-", label=label)
    if certified is not None:
        ax.axvspan(*certified, color="C2", alpha=0.15, label="certified (frozen predictor)")
    ax.axvline(paper[0], color="k", ls="--", lw=0.8)
    ax.axvline(paper[1], color="k", ls="--", lw=0.8, label="paper's interval (Fig. 8)")
    return _finish_R(fig, ax, "gain error δ")
