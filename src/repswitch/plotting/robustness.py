"""Robust stability figures: the Fig. 8 map over gains, the certified region and the bounds of one gain (§III-B).

The figures follow :mod:`repswitch.plotting.style`: at most 7 in wide, legends below the axes,
clear of the data.
"""
from __future__ import annotations

import numpy as np

from .style import legend_below

__all__ = ["plot_gain_map", "plot_region", "plot_bounds", "PAPER_FIG8"]

#: The paper's Fig. 8 result: best gain and its interval (N = 15, step 0.025).
PAPER_FIG8 = {"C": 4.0, "delta_min": -0.325, "delta_max": 0.3}


def _column(rows, key):
    return np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)


def plot_gain_map(ax, maps: dict, paper: dict | None = PAPER_FIG8, necessary=None, falsified=None):
    """Certified ``delta_min`` and ``delta_max`` against the gain ``C`` (the paper's Fig. 8).

    Parameters
    ----------
    ax : matplotlib Axes
    maps : dict
        ``label -> rows`` of :func:`repswitch.robustness.maps.region.gain_map` (e.g. quadratic
        linear, quadratic bisection, switched), one line style each.
    paper : dict, optional
        The paper's best point (drawn as an error bar).
    necessary : rows, optional
        Rows with ``spectral_min``/``spectral_max``: per-mode spectral-radius bounds (shaded).
    falsified : list of (C, delta_lo, delta_hi), optional
        Outer bounds from destabilising switching sequences (crosses).
    """
    if necessary is not None:
        C = _column(necessary, "C")
        ax.fill_between(C, _column(necessary, "spectral_min"), _column(necessary, "spectral_max"),
                        color="0.9", label="each mode stable (necessary)")
    for k, (label, rows) in enumerate(maps.items()):
        C = _column(rows, "C")
        style = dict(color=f"C{k}", marker="os^dv"[k % 5], ms=4)
        ax.plot(C, _column(rows, "delta_max"), "-", label=label, **style)
        ax.plot(C, _column(rows, "delta_min"), "-", **style)
    if falsified:
        f = np.array([(c, np.nan if lo is None else lo, np.nan if hi is None else hi) for c, lo, hi in falsified],
                     dtype=float)
        ax.plot(f[:, 0], f[:, 1], "kx", label="destabilising switching found")
        ax.plot(f[:, 0], f[:, 2], "kx")
    if paper is not None:
        ax.errorbar([paper["C"]], [0.5 * (paper["delta_min"] + paper["delta_max"])],
                    yerr=[[0.5 * (paper["delta_max"] - paper["delta_min"])]] * 2, fmt="none", ecolor="k",
                    capsize=6, lw=2, label=f"paper: C = {paper['C']:g}, [{paper['delta_min']}, {paper['delta_max']}]")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("feedback gain $C$")
    ax.set_ylabel(r"certified bounds of $\delta$")
    ax.grid(True, alpha=0.3)
    legend_below(ax, ncol=2)
    return ax


def plot_region(ax, boundaries: dict, points: dict | None = None, paper: dict | None = PAPER_FIG8,
                necessary=None):
    """Boundary of the certified region in the ``(delta_min, delta_max)`` plane.

    Parameters
    ----------
    boundaries : dict
        ``label -> [(delta_max, lowest delta_min), ...]`` of
        :func:`repswitch.robustness.maps.region.region_boundary`.
    points : dict, optional
        ``label -> (delta_min, delta_max)`` (search results) drawn as markers.
    necessary : (float, float), optional
        Spectral-radius limits, drawn as a dashed box.
    """
    for k, (label, pts) in enumerate(boundaries.items()):
        p = np.array(pts, dtype=float)
        ax.plot(p[:, 1], p[:, 0], "-", color=f"C{k}", label=label)
        ax.fill_betweenx(p[:, 0], p[:, 1], 0, color=f"C{k}", alpha=0.12)
    if paper is not None:
        ax.plot([paper["delta_min"]], [paper["delta_max"]], "r*", ms=10, label="paper (Fig. 8)")
    for k, (label, (lo, hi)) in enumerate((points or {}).items()):      # open markers over the star
        ax.plot([lo], [hi], "os^dv"[k % 5], color="k", mfc="none", ms=9, label=label)
    if necessary is not None:
        lo, hi = necessary
        ax.plot([lo, lo, 0], [0, hi, hi], "k--", lw=0.8, label="spectral-radius limit")
    ax.set_xlabel(r"$\delta_{\min}$")
    ax.set_ylabel(r"$\delta_{\max}$")
    ax.grid(True, alpha=0.3)
    legend_below(ax, ncol=2)
    return ax


def plot_bounds(ax, certified: dict, outer: dict | None = None, paper: dict | None = PAPER_FIG8):
    """Intervals of ``delta`` of one gain, one row each: what is certified against what is refuted.

    Parameters
    ----------
    ax : matplotlib Axes
    certified : dict
        ``label -> (delta_min, delta_max)``: intervals proved stable (a bar from ``delta_min`` to
        ``delta_max``), listed from the top.
    outer : dict, optional
        ``label -> (lower, upper)``: outer bounds (destabilising signals, spectral limits), drawn
        as a thin line between two crosses under the certified bars; ``None`` for a side where
        nothing was found is left open.
    paper : dict, optional
        The paper's certified interval (dotted vertical lines).
    """
    rows = [(label, lo, hi, True) for label, (lo, hi) in certified.items()]
    rows += [(label, lo, hi, False) for label, (lo, hi) in (outer or {}).items()]
    for k, (label, lo, hi, proved) in enumerate(rows):
        y = len(rows) - 1 - k
        if proved:
            ax.barh(y, hi - lo, left=lo, height=0.6, color=f"C{k}", alpha=0.8)
        else:
            ends = [v for v in (lo, hi) if v is not None]
            left = lo if lo is not None else min(ends + [0.0])
            right = hi if hi is not None else max(ends + [0.0])
            ax.plot([left, right], [y, y], "-", color="0.4", lw=1)
            ax.plot(ends, [y] * len(ends), "kx", ms=8)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows][::-1])
    if paper is not None:
        for v in (paper["delta_min"], paper["delta_max"]):
            ax.axvline(v, color="k", ls=":", lw=1)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel(r"gain error $\delta$")
    ax.grid(True, axis="x", alpha=0.3)
    return ax
