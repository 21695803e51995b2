"""Pole maps: closed-loop eigenvalues against the unit circle (stability of the PRC loop, §II-A)."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_poles"]


def plot_poles(ax, poles, label: str = "", radius: float | None = None, **kw):
    """Scatter ``poles`` in the z-plane with the unit circle and, optionally, a circle of ``radius``."""
    th = np.linspace(0, 2 * np.pi, 721)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8)
    if radius is not None:
        ax.plot(radius * np.cos(th), radius * np.sin(th), ":", lw=0.8, color=kw.get("color", "C0"))
    p = np.asarray(poles)
    ax.plot(p.real, p.imag, "o", ms=2.5, mfc="none", label=label, **kw)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.grid(True, alpha=0.3)
    return ax
