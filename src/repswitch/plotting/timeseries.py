"""Time series on the paper's axes: time in s (0-100 s), image position in pixels.

The paper's simulation figures (Figs. 2, 5, 11, 12) show the measured image position of the
target ``Yd`` and the reference ``R`` against time; these helpers draw the same quantities
from :class:`~repswitch.schemes.SimulationResult` objects, one panel per run, with the
scenario's events (PRC activation, reference and disturbance steps) marked.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import TEXT, WIDTH, legend_above, mark_times

__all__ = ["paper_axes", "mark_events", "plot_output", "plot_runs", "plot_batch", "plot_detector"]

YLABEL = "image position (px)"
SIGNALS = {"y": "output $Y_d$", "e": "PRC error $E$", "yth": "ideal response $Y_{th}$"}


def paper_axes(ax, t_range=(0.0, 100.0), ylabel: str = YLABEL, xlabel: str = "time (s)"):
    """Label ``ax`` like the paper's figures: time (s) on ``t_range``, pixels on y."""
    ax.set_xlim(*t_range)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return ax


def mark_events(ax, scenario, color: str = "0.4"):
    """Dotted vertical lines at the PRC activation ("on") and at every reference ("R") and
    disturbance ("D") step of ``scenario``, labelled in head room above the data
    (:func:`repswitch.plotting.style.mark_times`).

    Call it after the data are drawn and the time range is set: events outside ``ax.get_xlim()``
    are skipped.
    """
    events = [(scenario.t_on, "on")] + [(t, "R") for t, _ in scenario.reference_steps] + \
             [(t, "D") for t, _ in scenario.disturbance_steps]
    return mark_times(ax, events, color)


def plot_output(ax, res, label: str | None = None, signal: str = "y", reference: bool = True,
                t_range=(0.0, 100.0), **kw):
    """Draw one run's ``signal`` (default the measured output ``Yd``) and the reference ``R``."""
    ax.plot(res.t, getattr(res, signal), lw=0.9, label=label or SIGNALS.get(signal, signal), **kw)
    if reference:
        ax.plot(res.t, res.r, "k--", lw=0.8, label="reference $R$")
    return paper_axes(ax, t_range)


def plot_runs(results, labels, title: str = "", scenario=None, signal: str = "y", t_range=(0.0, 100.0),
              reference: bool = True, height: float = 1.7, ylim=None):
    """One panel per run (shared time axis), as in the paper's stacked simulation figures.

    Each panel is named by its entry of ``labels`` (left, above it); the legend of the curves is
    drawn once, above the first panel.  ``title`` (optional) goes above the figure.
    """
    fig, axes = plt.subplots(len(results), 1, figsize=(WIDTH, height * len(results) + 0.7), sharex=True,
                             squeeze=False)
    for ax, res, lab in zip(axes[:, 0], results, labels):
        plot_output(ax, res, None, signal, reference, t_range, color="C0")
        if ylim is not None:
            ax.set_ylim(*ylim)
        if scenario is not None:
            mark_events(ax, scenario)
        ax.set_title(lab, loc="left", fontsize=TEXT, pad=3)
        if ax is not axes[-1, 0]:
            ax.set_xlabel("")
    legend_above(axes[0, 0])
    if title:
        fig.suptitle(title, fontsize=TEXT)
    fig.tight_layout(h_pad=0.6)
    return fig


def plot_batch(res, title: str = "", scenario=None, signal: str = "y", t_range=(0.0, 100.0), ylim=None):
    """:func:`plot_runs` for a batch result over ``delta`` (one panel per value)."""
    deltas = np.atleast_1d(res.delta)
    runs = [res.select(i) for i in range(deltas.size)] if np.ndim(res.y) == 2 else [res]
    return plot_runs(runs, [f"$\\delta = {d:g}$" for d in deltas], title, scenario, signal, t_range, ylim=ylim)


def plot_detector(ax, res, sigma: float, t_range=(0.0, 100.0), label: str = "$|S|$ (11)"):
    """``|S|`` (11) on a log scale against the threshold ``sigma``, switch-closed intervals shaded;
    the legend above the panel (:func:`repswitch.plotting.style.legend_above`)."""
    s = np.abs(np.asarray(res.detector))
    ax.semilogy(res.t, np.maximum(s, 1e-3), lw=0.9, label=label)
    ax.axhline(sigma, color="r", ls="--", lw=0.9, label=f"$\\sigma = {sigma:.3g}$")
    closed = np.asarray(res.switch) > 0.5
    if closed.any():
        ax.fill_between(res.t, 1e-3, s.max() * 10, where=closed, color="orange", alpha=0.25, step="post",
                        label="switch closed")
    ax.set_ylim(1e-3, max(s.max(), sigma) * 10)
    legend_above(ax)
    return paper_axes(ax, t_range, ylabel="$|S|$ (px · samples)")
