"""What every figure of the book must satisfy to be readable at the width it is shown (about 672 px):
at most 7 in wide, no text under 9 pt, every legend clear of every axes' data area."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

WIDTH_IN = 7.0
SMALLEST_PT = 9.0


def _problems(fig) -> list[str]:
    out = []
    width = fig.get_size_inches()[0]
    if width > WIDTH_IN + 1e-9:
        out.append(f"figure {width:.2f} in wide (at most {WIDTH_IN})")
    fig.canvas.draw()
    for text in fig.findobj(matplotlib.text.Text):
        if text.get_visible() and text.get_text().strip() and text.get_fontsize() < SMALLEST_PT:
            out.append(f"text {text.get_text()!r} at {text.get_fontsize():.1f} pt")
    renderer = fig.canvas.get_renderer()
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None] + list(fig.legends)
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            if box.overlaps(ax.get_window_extent(renderer)):
                out.append(f"legend {[t.get_text() for t in legend.get_texts()]} over an axes")
    return out


@pytest.fixture
def readable():
    """``readable(fig)``: the list of what makes ``fig`` hard to read (empty when it is fine); closes it."""
    def check(fig):
        try:
            return _problems(fig)
        finally:
            plt.close(fig)
    return check
