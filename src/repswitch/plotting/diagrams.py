"""Block diagrams of the paper's schemes (Figs. 1, 3, 4, 6) and of the visual servo loop (Fig. 7).

Each function draws one diagram with matplotlib patches and returns its
:class:`matplotlib.figure.Figure`, 7 in wide with 10 pt text (:mod:`repswitch.plotting.style`), so
that it reads at its size in the book:

* :func:`prc_loop` — Fig. 1, the PRC ``Cr = P̂^-1 Q z^-N / (1 - Q z^-N)`` in the loop (§II-A);
* :func:`feedforward_scheme` — Fig. 3, reference tracking by ``Cref`` through the model ``P̂``,
  so that the PRC sees ``E = Yth - Yd`` only (§II-B);
* :func:`feedback_scheme` — Fig. 4, the feedback controller ``C`` sent to the plant and to a
  model, the PRC driven by ``Ŷ - Yd`` (eqs. (6)-(7), §II-C-1);
* :func:`switching_scheme` — Fig. 6, the switching law: the PRC split into its learning part
  ``Url = P̂^-1 Q z^-N Er`` and its periodic memory, ``Url`` subtracted from the plant input and
  injected into the model while the detector ``S`` (11) exceeds ``σ`` (§II-C-2);
* :func:`visual_servo_loop` — Fig. 7, one image axis of the endoscope, whose transfer from the
  velocity command to the feature is ``P(z) = J Ts z^-4 / (1 - z^-1)`` (§III-A).

:data:`DIAGRAMS` maps the paper's figure to its function; :func:`write_svgs` writes them all as
SVG files (the book's page of the schemes does so when it is built).
"""
from __future__ import annotations

import io
from pathlib import Path

from ..io.output import atomic_open
from .style import TEXT

__all__ = ["Diagram", "prc_loop", "feedforward_scheme", "feedback_scheme", "switching_scheme",
           "visual_servo_loop", "DIAGRAMS", "write_svgs"]

BLOCK_H = 0.48
RADIUS = 0.13


class Diagram:
    """A block diagram on a figure whose data coordinates are inches (origin bottom left).

    Parameters
    ----------
    width, height : float
        Size of the figure (in).

    Blocks and summing junctions are named; wires join points (``(x, y)`` tuples, or the port
    of a named element from :meth:`port`) and end in an arrow.
    """

    def __init__(self, width: float, height: float):
        import matplotlib.pyplot as plt

        self.fig = plt.figure(figsize=(width, height))
        self.ax = self.fig.add_axes((0, 0, 1, 1))
        self.ax.set_xlim(0, width)
        self.ax.set_ylim(0, height)
        self.ax.set_axis_off()
        self.elements: dict[str, tuple[float, float, float, float]] = {}

    def block(self, name: str, x: float, y: float, text: str, w: float = 0.8, h: float = BLOCK_H):
        """A rectangle centred at ``(x, y)`` holding ``text`` (mathtext allowed)."""
        from matplotlib.patches import Rectangle

        self.ax.add_patch(Rectangle((x - w / 2, y - h / 2), w, h, fill=False, lw=1.2))
        self.ax.text(x, y, text, ha="center", va="center", fontsize=TEXT)
        self.elements[name] = (x, y, w / 2, h / 2)

    def junction(self, name: str, x: float, y: float, signs: dict[str, str] | None = None):
        """A summing junction at ``(x, y)``; ``signs`` maps a side (``"l"``, ``"t"``, ``"b"``,
        ``"r"``) to the sign written beside the wire that enters there."""
        from matplotlib.patches import Circle

        self.ax.add_patch(Circle((x, y), RADIUS, fill=False, lw=1.2))
        self.elements[name] = (x, y, RADIUS, RADIUS)
        offsets = {"l": (-0.2, 0.15), "r": (0.22, -0.17), "t": (0.15, 0.21), "b": (0.15, -0.23)}
        for side, sign in (signs or {}).items():
            dx, dy = offsets[side]
            self.ax.text(x + dx, y + dy, sign, ha="center", va="center", fontsize=TEXT)

    def port(self, name: str, side: str) -> tuple[float, float]:
        """The middle of side ``"l"``, ``"r"``, ``"t"`` or ``"b"`` of a named element."""
        x, y, hw, hh = self.elements[name]
        return {"l": (x - hw, y), "r": (x + hw, y), "t": (x, y + hh), "b": (x, y - hh)}[side]

    def wire(self, *points, label: str | None = None, at: int = 0, above: bool = True, arrow: bool = True):
        """A polyline through ``points``, ending in an arrow; ``label`` written beside its
        segment number ``at`` (above it, or on its left for a vertical segment)."""
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        if arrow:
            self.ax.plot(xs[:-1], ys[:-1], "k-", lw=1.0)
            self.ax.annotate("", xy=points[-1], xytext=points[-2],
                             arrowprops={"arrowstyle": "-|>", "lw": 1.0, "color": "k", "shrinkA": 0, "shrinkB": 0})
        else:
            self.ax.plot(xs, ys, "k-", lw=1.0)
        if label:
            (x0, y0), (x1, y1) = points[at], points[at + 1]
            if y0 == y1:
                self.ax.text((x0 + x1) / 2, y0 + (0.1 if above else -0.1), label, ha="center",
                             va="bottom" if above else "top", fontsize=TEXT)
            else:
                self.ax.text(x0 - 0.08, (y0 + y1) / 2, label, ha="right", va="center", fontsize=TEXT)

    def dot(self, x: float, y: float):
        """A branch point."""
        self.ax.plot([x], [y], "ko", ms=3.5)

    def text(self, x: float, y: float, text: str, **kw):
        """Free text (a signal's name at a wire's end, a note)."""
        self.ax.text(x, y, text, fontsize=kw.pop("fontsize", TEXT), **kw)

    def labels(self) -> list[str]:
        """Every text of the diagram, in drawing order (what a test or a caption can check)."""
        return [t.get_text() for t in self.ax.texts if t.get_text()]


def prc_loop() -> Diagram:
    """Fig. 1: the prototype repetitive controller in the loop.

    ``E = R - Yd`` drives ``Cr = P̂^-1 Q z^-N / (1 - Q z^-N)`` (2); its action ``U`` drives the
    plant ``P``, whose output ``Y`` is disturbed by the periodic ``D`` to give ``Yd``.
    """
    d = Diagram(7.0, 2.1)
    y = 1.3
    d.junction("e", 1.0, y, {"l": "+", "b": "−"})
    d.block("cr", 2.6, y, r"$C_r = \hat P^{-1} Q z^{-N} / (1 - Q z^{-N})$", w=2.3)
    d.block("p", 4.4, y, r"$P$")
    d.junction("d", 5.4, y, {"t": "+", "l": "+"})
    d.wire((0.2, y), d.port("e", "l"), label=r"$R$")
    d.wire(d.port("e", "r"), d.port("cr", "l"), label=r"$E$")
    d.wire(d.port("cr", "r"), d.port("p", "l"), label=r"$U$")
    d.wire(d.port("p", "r"), d.port("d", "l"), label=r"$Y$")
    d.wire((5.4, 2.0), d.port("d", "t"))
    d.text(5.5, 1.85, r"$D$ (breathing)", va="center")
    d.wire(d.port("d", "r"), (6.8, y), label=r"$Y_d$")
    d.dot(6.1, y)
    d.wire((6.1, y), (6.1, 0.35), (1.0, 0.35), d.port("e", "b"))
    return d


def feedforward_scheme() -> Diagram:
    """Fig. 3: reference tracking by the feedforward controller ``Cref`` through the model ``P̂``.

    ``Cref`` is closed around the model ``P̂`` (its output ``Yth`` is the ideal response) and its
    action ``Uref`` goes to the model and to the plant, so the PRC, driven by
    ``E = Yth - Yd``, does not see a reference change (§II-B).
    """
    d = Diagram(7.0, 3.5)
    top, mid, low = 2.6, 1.5, 0.45
    d.junction("ref", 0.8, top, {"l": "+", "t": "−"})
    d.block("cref", 1.8, top, r"$C_{ref}$")
    d.block("model", 3.9, top, r"$\hat P$")
    d.junction("u", 2.8, mid, {"t": "+", "b": "+"})
    d.block("p", 3.9, mid, r"$P$")
    d.junction("d", 5.0, mid, {"b": "+", "l": "+"})
    d.junction("e", 5.6, low, {"r": "+", "t": "−"})
    d.block("cr", 3.9, low, r"$C_r$")
    d.wire((0.1, top), d.port("ref", "l"), label=r"$R$")
    d.wire(d.port("ref", "r"), d.port("cref", "l"), label=r"$E_{ref}$")
    d.wire(d.port("cref", "r"), d.port("model", "l"), label=r"$U_{ref}$", at=0)
    d.dot(2.8, top)
    d.wire((2.8, top), d.port("u", "t"))
    d.wire(d.port("model", "r"), (6.5, top), (6.5, low), d.port("e", "r"), label=r"$Y_{th}$")
    d.dot(4.8, top)
    d.wire((4.8, top), (4.8, 3.25), (0.8, 3.25), d.port("ref", "t"))
    d.wire(d.port("u", "r"), d.port("p", "l"), label=r"$U$")
    d.wire(d.port("p", "r"), d.port("d", "l"), label=r"$Y$")
    d.wire((5.0, 0.95), d.port("d", "b"))
    d.text(5.1, 1.0, r"$D$", va="center")
    d.wire(d.port("d", "r"), (6.2, mid), label=r"$Y_d$")
    d.dot(5.6, mid)
    d.wire((5.6, mid), d.port("e", "t"))
    d.wire(d.port("e", "l"), d.port("cr", "r"), label=r"$E$")
    d.wire(d.port("cr", "l"), (2.8, low), d.port("u", "b"), label=r"$U_r$")
    return d


def feedback_scheme() -> Diagram:
    """Fig. 4: the standard feedback controller ``C``, sent to the plant and to a model.

    ``Uc = C (Yth - Yd)`` drives the plant and the model ``P̂`` (output ``Ŷ``, (6)); the PRC is
    driven by ``Er = Ŷ - Yd``, so it does not see ``Uc`` ((7)); ``U = Uc + Ur``.
    """
    d = Diagram(7.0, 3.6)
    top, mid, low = 2.6, 1.5, 0.4
    d.junction("c", 0.8, top, {"l": "+", "b": "−"})
    d.block("ctrl", 1.8, top, r"$C$")
    d.block("model", 3.9, top, r"$\hat P$")
    d.junction("r", 5.8, top, {"l": "+", "b": "−"})
    d.junction("u", 2.8, mid, {"t": "+", "b": "+"})
    d.block("p", 3.9, mid, r"$P$")
    d.junction("d", 5.0, mid, {"t": "+", "l": "+"})
    d.block("cr", 3.9, low, r"$C_r$")
    d.wire((0.1, top), d.port("c", "l"), label=r"$Y_{th}$")
    d.wire(d.port("ctrl", "r"), d.port("model", "l"), label=r"$U_c$", at=0)
    d.wire(d.port("c", "r"), d.port("ctrl", "l"))
    d.dot(2.8, top)
    d.wire((2.8, top), d.port("u", "t"))
    d.wire(d.port("model", "r"), d.port("r", "l"), label=r"$\hat Y$")
    d.wire(d.port("u", "r"), d.port("p", "l"), label=r"$U$")
    d.wire(d.port("p", "r"), d.port("d", "l"), label=r"$Y$")
    d.wire((5.0, 2.15), d.port("d", "t"))
    d.text(5.1, 2.05, r"$D$", va="center")
    d.wire(d.port("d", "r"), (6.2, mid), label=r"$Y_d$", at=0)
    d.dot(5.8, mid)
    d.wire((5.8, mid), d.port("r", "b"))
    d.dot(5.5, mid)
    d.wire((5.5, mid), (5.5, 1.0), (0.8, 1.0), d.port("c", "b"))
    d.wire(d.port("r", "r"), (6.6, top), (6.6, low), d.port("cr", "r"), label=r"$E_r$", at=0)
    d.wire(d.port("cr", "l"), (2.8, low), d.port("u", "b"), label=r"$U_r$")
    return d


def switching_scheme() -> Diagram:
    """Fig. 6: the switching law.

    The PRC is drawn as its learning part ``L = P̂^-1 Q z^-N`` (output ``Url``) and its periodic
    memory (``Ur = Url + Q z^-N Ur``, the law (10)). While the detector ``S`` (11) of ``Er`` is
    above the threshold ``σ`` the switch is closed: ``Url`` is subtracted from the plant input
    (``Uc + Ur - Url``) and injected into the model (``Uc - Url``).
    """
    d = Diagram(7.0, 4.3)
    top, mid, sw, low, fb = 3.6, 2.5, 1.75, 1.0, 0.35
    d.junction("c", 0.75, top, {"l": "+", "b": "−"})
    d.block("ctrl", 1.6, top, r"$C$", w=0.7)
    d.junction("m", 3.4, top, {"l": "+", "b": "−"})
    d.block("model", 4.4, top, r"$\hat P$", w=0.7)
    d.junction("r", 5.8, top, {"l": "+", "b": "−"})
    d.junction("u", 2.5, mid, {"t": "+", "b": "+", "l": "−"})
    d.block("p", 4.4, mid, r"$P$", w=0.7)
    d.junction("d", 5.3, mid, {"b": "+", "l": "+"})
    d.block("l", 5.3, low, r"$\hat P^{-1} Q z^{-N}$", w=1.2)
    d.junction("g", 4.0, low, {"r": "+", "b": "+"})
    d.block("mem", 3.4, fb, r"$Q z^{-N}$", w=0.8, h=0.42)
    d.block("s", 5.9, sw, r"$|S| > \sigma$", w=0.9, h=0.42)
    d.wire((0.05, top), d.port("c", "l"), label=r"$Y_{th}$")
    d.wire(d.port("c", "r"), d.port("ctrl", "l"))
    d.wire(d.port("ctrl", "r"), d.port("m", "l"), label=r"$U_c$", at=0)
    d.dot(2.5, top)
    d.wire((2.5, top), d.port("u", "t"))
    d.wire(d.port("m", "r"), d.port("model", "l"))
    d.wire(d.port("model", "r"), d.port("r", "l"), label=r"$\hat Y$")
    d.wire(d.port("u", "r"), d.port("p", "l"), label=r"$U$")
    d.wire(d.port("p", "r"), d.port("d", "l"))
    d.wire((5.3, 2.05), d.port("d", "b"))
    d.text(5.2, 2.1, r"$D$", va="center", ha="right")
    d.wire(d.port("d", "r"), (6.3, mid), label=r"$Y_d$", at=0)
    d.dot(5.8, mid)
    d.wire((5.8, mid), d.port("r", "b"))
    d.dot(5.6, mid)
    d.wire((5.6, mid), (5.6, 3.05), (0.75, 3.05), d.port("c", "b"))
    # the error drives the learning part and the detector
    d.wire(d.port("r", "r"), (6.75, top), (6.75, low), d.port("l", "r"), label=r"$E_r$", at=1)
    d.dot(6.75, sw)
    d.wire((6.75, sw), d.port("s", "r"))
    d.wire(d.port("l", "l"), d.port("g", "r"), label=r"$U_{rl}$")
    d.wire(d.port("g", "l"), (2.5, low), d.port("u", "b"), label=r"$U_r$")
    d.dot(2.8, low)
    d.wire((2.8, low), (2.8, fb), d.port("mem", "l"))
    d.wire(d.port("mem", "r"), (4.0, fb), d.port("g", "b"))
    # the switch: Url, while closed, out of the plant input and into the model
    d.dot(4.6, low)
    d.wire((4.6, low), (4.6, 1.45), arrow=False)
    d.ax.plot([4.6, 4.35], [1.45, 1.72], "k-", lw=1.2)             # the open contact
    d.ax.plot([4.6], [1.75], "ko", ms=3.0, mfc="white")
    d.wire((4.6, 1.75), (4.6, sw), (2.0, sw), (2.0, mid), d.port("u", "l"), arrow=True)
    d.dot(3.4, sw)
    d.wire((3.4, sw), d.port("m", "b"))
    d.ax.plot([d.port("s", "l")[0], 4.5], [sw + 0.0, 1.6], "k--", lw=0.8)
    d.text(4.7, 1.28, "switch", fontsize=TEXT - 1)
    return d


def visual_servo_loop() -> Diagram:
    """Fig. 7: one image axis of the visual servo loop of the flexible endoscope.

    The controller's velocity command ``U`` (held over a period ``Ts``) is turned into joint
    velocities by the inverse of the estimated Jacobian ``Ĵ^+``; the feature moves at
    ``Ḟ = Lc Jq q̇``, integrates to ``F``, is disturbed by the breathing ``D`` and is measured by
    the camera three frames later, so that ``P(z) = J Ts z^-4 / (1 - z^-1)`` (§III-A).
    """
    d = Diagram(7.0, 2.4)
    y, back = 1.55, 0.45
    d.block("zoh", 0.75, y, "ZOH", w=0.62)
    d.block("jinv", 1.75, y, r"$\hat J^{+}$", w=0.62)
    d.block("joints", 2.85, y, "joints", w=0.75)
    d.block("jac", 4.0, y, r"$L_c J_q$", w=0.75)
    d.block("int", 5.0, y, r"$1/s$", w=0.55)
    d.junction("d", 5.75, y)
    d.block("cam", 6.45, y, r"$z^{-3}$", w=0.6)
    d.block("ctrl", 3.4, back, r"controller, $T_s = 0.04$ s", w=2.2)
    d.wire(d.port("zoh", "r"), d.port("jinv", "l"))
    d.wire(d.port("jinv", "r"), d.port("joints", "l"), label=r"$\dot q^*$")
    d.wire(d.port("joints", "r"), d.port("jac", "l"), label=r"$\dot q$")
    d.wire(d.port("jac", "r"), d.port("int", "l"), label=r"$\dot F$")
    d.wire(d.port("int", "r"), d.port("d", "l"), label=r"$F$")
    d.wire((5.75, 2.25), d.port("d", "t"))
    d.text(5.65, 2.15, r"$D$", va="center", ha="right")
    d.wire(d.port("d", "r"), d.port("cam", "l"))
    d.wire(d.port("cam", "b"), (6.45, back), d.port("ctrl", "r"), label=r"$Y$", at=0)
    d.wire(d.port("ctrl", "l"), (0.2, back), (0.2, y), d.port("zoh", "l"), label=r"$U$", at=1)
    d.text(6.45, 1.9, "camera", fontsize=TEXT - 1, ha="center", va="bottom")
    return d


#: The paper's figure -> the function drawing it.
DIAGRAMS = {"Fig. 1": prc_loop, "Fig. 3": feedforward_scheme, "Fig. 4": feedback_scheme,
            "Fig. 6": switching_scheme, "Fig. 7": visual_servo_loop}


def write_svgs(directory) -> list[Path]:
    """Write every diagram of :data:`DIAGRAMS` as ``fig1.svg`` ... ``fig7.svg`` into ``directory``.

    Parameters
    ----------
    directory : str or Path
        Folder of the SVG files (created if missing).

    Returns
    -------
    list of Path
        Every diagram's file, in the order of :data:`DIAGRAMS` (a file whose content is unchanged is
        left as it is).
    """
    import matplotlib.pyplot as plt

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for paper, draw in DIAGRAMS.items():
        path = directory / f"fig{paper.split()[-1]}.svg"
        svg = io.BytesIO()
        with plt.rc_context({"svg.hashsalt": "repswitch"}):      # the same file on every build
            diagram = draw()
            diagram.fig.savefig(svg, format="svg", metadata={"Date": None})
        plt.close(diagram.fig)
        if not (path.exists() and path.read_bytes() == svg.getvalue()):   # unchanged: Sphinx copies nothing
            with atomic_open(path, "wb") as fh:
                fh.write(svg.getvalue())
        paths.append(path)
    return paths
