"""Figures of the real-breathing study (notebook 09): recordings, residuals, spread sweep, pushes, gain error."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_recordings", "plot_errors", "plot_spread_sweep", "plot_push_effect", "plot_delta_grid"]


def _finish_R(fig, ax, xlabel):
    """Axes of a figure of the ratio ``R`` (log scale) against ``xlabel``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel("R = RMS / RMS of C alone")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_recordings(traces: dict, cycles: dict, window: float = 60.0, figsize=(10, 2.4)):
    """Per recording: the motion (px) over the first ``window`` s, and the histogram of its cycle lengths."""
    fig, axes = plt.subplots(len(traces), 2, figsize=(figsize[0], figsize[1] * len(traces)), squeeze=False,
                             gridspec_kw={"width_ratios": [3, 1]})
    for (name, (t, d)), (ax, hx) in zip(traces.items(), axes):
        k = t < window
        ax.plot(t[k], d[k], lw=0.8)
        ax.set_title(name, fontsize=8, loc="left")
        ax.set_ylabel("D (px)")
        ax.grid(True, alpha=0.3)
        c = cycles[name]
        hx.hist(c, bins=np.arange(1.0, 9.01, 0.25), color="C1")
        hx.set_title(f"cycles: {np.mean(c):.2f} s ± {100 * np.std(c) / np.mean(c):.0f} %", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("cycle length (s)")
    fig.tight_layout()
    return fig


def plot_errors(runs: dict, t0: float, t1: float, title: str = "", figsize=(10, 1.9)):
    """Image error (px) of each run over ``[t0, t1)``, the closed switch shaded."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(figsize[0], figsize[1] * len(runs)), sharex=True, sharey=True,
                             squeeze=False)
    for ax, (label, res) in zip(axes[:, 0], runs.items()):
        k = (res["t"] >= t0) & (res["t"] < t1)
        t, e = res["t"][k], res["error"][k]
        ax.plot(t, e, lw=0.7)
        sw = res["switch"][k] > 0.5
        if sw.any():
            ax.fill_between(t, 0, 1, where=sw, transform=ax.get_xaxis_transform(), color="C3", alpha=0.2, lw=0,
                            label="switch closed")
            ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"{label}: RMS {np.sqrt(np.mean(e ** 2)):.2f} px", fontsize=8, loc="left")
        ax.set_ylabel("Yd - R (px)")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_spread_sweep(rows: list, labels: dict, figsize=(6, 3.5)):
    """``R`` against the cycle-length spread of synthetic breathing, one line per scheme."""
    fig, ax = plt.subplots(figsize=figsize)
    for scheme, label in labels.items():
        pts = sorted((r["spread"], r["R"]) for r in rows if r["scheme"] == scheme)
        if pts:
            ax.plot(*zip(*[(100 * s, R) for s, R in pts]), "o-", label=label)
    return _finish_R(fig, ax, "cycle-length spread (%)")


def plot_push_effect(effects: dict, t_push: float, period: float, figsize=(10, 3.2)):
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
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_delta_grid(deltas, R: dict, certified: tuple | None = None, paper=(-0.325, 0.3), figsize=(6, 3.5)):
    """``R`` against a constant gain error ``delta`` (adaptation on), the certified interval shaded."""
    fig, ax = plt.subplots(figsize=figsize)
    for label, values in R.items():
        ax.plot(deltas, values, "o-", label=label)
    if certified is not None:
        ax.axvspan(*certified, color="C2", alpha=0.15, label="certified (frozen predictor)")
    ax.axvline(paper[0], color="k", ls="--", lw=0.8)
    ax.axvline(paper[1], color="k", ls="--", lw=0.8, label="paper's interval (Fig. 8)")
    return _finish_R(fig, ax, "gain error δ")
