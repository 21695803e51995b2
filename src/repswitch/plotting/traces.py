"""Fig. 13-style figures from recorded test-bed traces, and the breathing-variability sweep.

Fig. 13 of the paper shows, for each controller, the image position of the target
(px) against time (s) during one experiment: activation of the controller, two
reference steps, a manual push.  :func:`plot_experiment` draws one such panel from a
:class:`repswitch.io.traces.Trace`; :func:`fig13` stacks the three panels (a)(b)(c).
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..testbed.analysis import events

__all__ = ["plot_experiment", "fig13", "plot_imperfections", "plot_variability"]


def plot_experiment(ax, trace, axis: str = "y", title: str = "", show_switch: bool = True):
    """Measured position ``Yd``, reference ``R`` and events of one recorded experiment (one image axis)."""
    t = trace.t
    ev = events(trace.metadata)
    ax.plot(t, trace[f"d_{axis}"], color="0.75", lw=0.6, label="target motion D (open loop)")
    ax.plot(t, trace[f"y_{axis}"], lw=0.8, label=f"measured {axis} (Yd)")
    ax.plot(t, trace[f"r_{axis}"], "k--", lw=0.8, label="reference R")
    sw = trace[f"switch_{axis}"]
    if show_switch and np.any(sw > 0.5):
        ax.fill_between(t, 0, 1, where=sw > 0.5, transform=ax.get_xaxis_transform(), color="C3", alpha=0.15,
                        lw=0, label="switch closed")
    for tt, label in [(ev["t_on"], "on")] + [(s, "R") for s in ev["steps"]] + [(p, "push") for p in ev["pushes"]]:
        ax.axvline(tt, color="0.4", ls=":", lw=0.8)
        ax.annotate(label, (tt, 1.0), xycoords=("data", "axes fraction"), fontsize=7, ha="left", va="top")
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("image position (px)")
    ax.set_title(title, fontsize=9, loc="left")
    ax.grid(True, alpha=0.3)
    return ax


def fig13(traces: dict, axis: str = "y", figsize=(9, 8)):
    """Three stacked panels, one per ``label -> Trace`` (Fig. 13 (a), (b), (c))."""
    fig, axes = plt.subplots(len(traces), 1, figsize=figsize, squeeze=False)
    for ax, (label, trace) in zip(axes[:, 0], traces.items()):
        plot_experiment(ax, trace, axis, label)
    axes[0, 0].legend(fontsize=7, loc="lower right", ncol=4)
    fig.tight_layout()
    return fig


def plot_imperfections(table: dict, keys=("overshoot_px", "next_period_peak_px", "residual_rms_px"),
                       figsize=(9, 4.0)):
    """Bar charts of ``table[scheme][imperfection][key]``: one panel per key, one bar group per imperfection."""
    fig, axes = plt.subplots(1, len(keys), figsize=figsize)
    schemes = list(table)
    names = list(table[schemes[0]])
    x = np.arange(len(names))
    for ax, key in zip(np.atleast_1d(axes), keys):
        for i, scheme in enumerate(schemes):
            ax.bar(x + (i - (len(schemes) - 1) / 2) * 0.8 / len(schemes),
                   [table[scheme][n][key] for n in names], 0.8 / len(schemes), label=scheme)
        ax.set_xticks(x, names, rotation=60, ha="right", fontsize=7)
        ax.set_title(key.replace("_", " "), fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_variability(period_cvs, sweep: dict, figsize=(9, 3.2)):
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
        ax.set_xlabel("period variability (CV, %)")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig
