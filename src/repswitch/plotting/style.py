"""The style of the book's figures: one width, the text sizes, legends and event labels clear of the data.

Every figure of the book is at most :data:`WIDTH` in wide and is shown about 672 px wide, so that
text keeps its size in points: titles, axis labels and the block diagrams are set in :data:`TEXT`,
nothing is smaller than :data:`FONT`.  Legends sit outside the axes: :func:`legend_above` (one row
over a panel), :func:`legend_below` (under the x label of a single panel) and
:func:`figure_legend_above` (one legend over stacked or side-by-side panels).  :func:`mark_times`
draws events as dotted lines labelled in a band of head room (:data:`HEADROOM`) kept free above
the data.  Every module of :mod:`repswitch.plotting` takes these from here.
"""
from __future__ import annotations

__all__ = ["WIDTH", "FONT", "TEXT", "HEADROOM", "legend_above", "legend_below", "figure_legend_above",
           "mark_times"]

#: Width (in) of a full-width figure of the book: shown about 672 px wide, so 9 pt text stays 9 pt.
WIDTH = 7.0
#: Smallest font size (pt) of the book's figures: legends, event labels, tick labels.
FONT = 9
#: Font size (pt) of titles, axis labels and the block diagrams (matplotlib's default).
TEXT = 10
#: Head room above the data (fraction of the y range) where :func:`mark_times` writes its labels.
HEADROOM = 0.22
#: Labels of a legend below a 7 in wide panel at most this long (characters) share a row in two columns.
HALF_ROW_CHARS = 38


def legend_above(ax, ncol: int = 3):
    """The legend of ``ax`` in one row above it, right-aligned, clear of the data."""
    return ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=ncol, frameon=False, fontsize=FONT,
                     borderaxespad=0.2, handlelength=1.6, columnspacing=1.0)


def legend_below(ax, ncol: int | None = None):
    """The legend of ``ax`` under its x label, without a frame.

    ``ncol`` defaults to two columns when every label is at most :data:`HALF_ROW_CHARS` long,
    else one.
    """
    if ncol is None:
        labels = ax.get_legend_handles_labels()[1]
        ncol = 2 if max(map(len, labels), default=0) <= HALF_ROW_CHARS else 1
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, frameon=False, fontsize=FONT,
                     handlelength=1.8, columnspacing=1.2)


def figure_legend_above(fig, handles, labels, ncol: int = 2, loc: str = "lower center"):
    """One legend of ``fig`` above all its panels (``loc`` ``"lower center"`` or ``"lower right"``)."""
    x = {"lower center": 0.5, "lower right": 1.0}[loc]
    return fig.legend(handles, labels, loc=loc, bbox_to_anchor=(x, 1.0), ncol=ncol, frameon=False, fontsize=FONT)


def mark_times(ax, events, color: str = "0.4"):
    """Dotted vertical lines at the ``(time, label)`` pairs of ``events``, labelled in a band of
    head room (:data:`HEADROOM`) added above the data, on a linear or a log y axis.

    Call it after the data are drawn and the time range is set: events outside ``ax.get_xlim()``
    are skipped.
    """
    lo, hi = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    log = ax.get_yscale() == "log"
    ax.set_ylim(y0, y1 * (y1 / y0) ** HEADROOM if log else y1 + HEADROOM * (y1 - y0))
    for t, label in events:
        if not lo <= t <= hi:
            continue
        ax.axvline(t, color=color, ls=":", lw=0.8)
        ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2), textcoords="offset points",
                    fontsize=FONT, color=color, ha="left", va="top")
    return ax
