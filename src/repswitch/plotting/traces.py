"""Fig. 13-style figures from recorded test-bed traces, and the breathing-variability sweep.

Fig. 13 of the paper shows, for each controller, the image position of the target
(px) against time (s) during one experiment: activation of the controller, two
reference steps, a manual push.  :func:`plot_experiment` draws one such panel from a
:class:`repswitch.io.traces.Trace`; :func:`fig13` stacks the three panels (a)(b)(c).

The figures follow :mod:`repswitch.plotting.style`: at most 7 in wide, legends outside the axes
and event labels in head room above the data, so that neither hides a curve.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..testbed.analysis import events
from .style import WIDTH, figure_legend_above, mark_times

__all__ = ["plot_experiment", "fig13", "plot_imperfections", "plot_variability"]


def plot_experiment(ax, trace, axis: str = "y", title: str = "", show_switch: bool = True):
    """Measured position ``Yd``, reference ``R`` and events of one recorded experiment (one image axis).

    The events (activation "on", reference steps "R", pushes) are dotted lines labelled in a band
    of head room added above the data (:func:`repswitch.plotting.style.mark_times`).
    """
    t = trace.t
    ev = events(trace.metadata)
    ax.plot(t, trace[f"d_{axis}"], color="0.75", lw=0.6, label="target motion $D$ (robot still)")
    ax.plot(t, trace[f"y_{axis}"], lw=0.8, label=f"measured position $Y_d$ ({axis})")
    ax.plot(t, trace[f"r_{axis}"], "k--", lw=0.8, label="reference $R$")
    sw = trace[f"switch_{axis}"]
    if show_switch and np.any(sw > 0.5):
        ax.fill_between(t, 0, 1, where=sw > 0.5, transform=ax.get_xaxis_transform(), color="C3", alpha=0.15,
                        lw=0, label="switch closed")
    ax.set_xlim(t[0], t[-1])
    mark_times(ax, [(ev["t_on"], "on")] + [(s, "R") for s in ev["steps"]] + [(p, "push") for p in ev["pushes"]])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("image position (px)")
    ax.set_title(title, loc="left")
    ax.grid(True, alpha=0.3)
    return ax


def fig13(traces: dict, axis: str = "y", figsize=(WIDTH, 7.6)):
    """Three stacked panels, one per ``label -> Trace`` (Fig. 13 (a), (b), (c)); one legend above them."""
    fig, axes = plt.subplots(len(traces), 1, figsize=figsize, squeeze=False)
    for ax, (label, trace) in zip(axes[:, 0], traces.items()):
        plot_experiment(ax, trace, axis, label)
        if ax is not axes[-1, 0]:
            ax.set_xlabel("")
    handles = {h.get_label(): h for ax in axes[:, 0] for h in ax.get_legend_handles_labels()[0]}
    figure_legend_above(fig, list(handles.values()), list(handles.keys()), ncol=2)
    fig.tight_layout()
    return fig


def plot_imperfections(table: dict, keys=("overshoot_px", "next_period_peak_px", "residual_rms_px"),
                       titles: dict | None = None, figsize=(WIDTH, 4.2)):
    """Horizontal bar charts of ``table[scheme][imperfection][key]``: one panel per key, one bar
    group per imperfection (named once, on the left).

    ``titles`` maps a key to its panel title (default: the key, underscores as spaces); a key
    ending in ``_px`` or ``_s`` gives its unit as the x label; one legend of the schemes is drawn
    above the panels.
    """
    fig, axes = plt.subplots(1, len(keys), figsize=figsize, sharey=True, squeeze=False)
    schemes = list(table)
    names = list(table[schemes[0]])
    y = np.arange(len(names))
    h = 0.8 / len(schemes)
    for ax, key in zip(axes[0], keys):
        for i, scheme in enumerate(schemes):
            ax.barh(y + (i - (len(schemes) - 1) / 2) * h, [table[scheme][n][key] for n in names], h,
                    label=scheme, color=f"C{i}")
        ax.set_title((titles or {}).get(key, key.replace("_", " ")))
        ax.set_xlabel({"px": "px", "s": "s"}.get(key.rsplit("_", 1)[-1], ""))
        ax.grid(True, axis="x", alpha=0.3)
    axes[0, 0].set_yticks(y, names)
    axes[0, 0].invert_yaxis()
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure_legend_above(fig, handles, labels, ncol=len(schemes))
    fig.tight_layout()
    return fig


def plot_variability(period_cvs, sweep: dict, figsize=(WIDTH, 3.0)):
    """Residual RMS (both schemes), false switches per minute and closed fraction against the period CV."""
    cv = 100 * np.asarray(period_cvs, dtype=float)
    fig, axes = plt.subplots(1, 3, figsize=figsize)
    for scheme, res in sweep.items():
        m = res["residual_rms_px"]
        axes[0].errorbar(cv, m.mean(1), m.std(1), marker="o", capsize=3, label=scheme)
    sw = sweep["switching"]
    axes[1].errorbar(cv, sw["closings_per_min"].mean(1), sw["closings_per_min"].std(1), marker="o", capsize=3)
    axes[2].errorbar(cv, 100 * sw["closed_fraction"].mean(1), 100 * sw["closed_fraction"].std(1), marker="o",
                     capsize=3)
    for ax, lab in zip(axes, ("residual RMS (px)", "false switches per minute", "time switch closed (%)")):
        ax.set_xlabel("period CV (%)")
        ax.set_title(lab)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    figure_legend_above(fig, handles, labels, ncol=2)
    fig.tight_layout()
    return fig
