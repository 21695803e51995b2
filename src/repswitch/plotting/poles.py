"""Pole maps: closed-loop eigenvalues against the unit circle (stability of the PRC loop, §II-A)."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_poles", "plot_radius_law"]


def plot_poles(ax, poles, label: str = "", radius: float | None = None, **kw):
    """Scatter ``poles`` in the z-plane with the unit circle and, optionally, a circle of ``radius``."""
    th = np.linspace(0, 2 * np.pi, 721)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8)
    if radius is not None:
        ax.plot(radius * np.cos(th), radius * np.sin(th), ":", lw=0.8, color=kw.get("color", "C0"))
    p = np.asarray(poles)
    ax.plot(p.real, p.imag, "o", ms=4, mfc="none", label=label, **kw)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.grid(True, alpha=0.3)
    return ax


def plot_radius_law(ax, deltas, radii, n: int, span: float = 1.2):
    """The pole radius of the PRC loop against the gain error: ``radii`` (one per value of
    ``deltas``, e.g. the spectral radii of the closed-loop state space) as markers on the curve
    :math:`|\\delta|^{1/N}` of (5), with the unit radius; ``span`` is the range of :math:`\\delta` drawn."""
    grid = np.linspace(-span, span, 961)
    ax.plot(grid, np.abs(grid) ** (1.0 / n), "k-", lw=0.9, label="$|\\delta|^{1/N}$")
    ax.axhline(1.0, color="0.5", ls="--", lw=0.8, label="unit radius")
    ax.plot(deltas, radii, "o", ms=6, mfc="none", color="C3", label="state space")
    ax.set_xlabel("gain error $\\delta$")
    ax.set_ylabel("pole radius")
    ax.grid(True, alpha=0.3)
    return ax
