"""``--design FILE``: ``simulate``, ``certify``, ``lmi-map`` and ``replay`` on the design of a TOML file.

Without the option every command runs on the paper's endoscope axis, as its own options say.  With
it, the design of the file (:func:`repswitch.io.designfile.load_design`) replaces them: an option
that the file sets (the plant's ``Ts``, ``N``, ``Q``, ``C``, ``Cref``, the law, its noise level) is
refused, whether the file gives that value or leaves it to its default, so that a result is never
computed for a mixture of the two.  The file is read and checked before anything is computed or
written.

Without the option, every command builds its design from its own options before anything is computed
or printed, through the same checks: the period against :func:`check_period` (the causal PRC and
detector, and the command's own longest period), the gains through :func:`checked_design`, which
turns the design's refusal of a gain into a message naming the option that set it and the gains the
model allows (:func:`stabilising_gains`).
"""
from __future__ import annotations

import math

import numpy as np

from ..design import ControllerDesign
from ..io.designfile import DesignFile, design_record, load_design

__all__ = ["add_design_option", "design_file", "record", "shortest_period", "check_period", "stabilising_gains",
           "gain_range", "checked_design"]


def add_design_option(parser) -> None:
    """Add ``--design FILE`` to the sub-command's parser."""
    parser.add_argument("--design", default=None, metavar="FILE",
                        help="TOML design file: plant (b, a, d, Ts), N or period, Q, C, Cref, switch law and noise "
                             "(schema: repswitch.io.designfile; the options it sets, such as --N, are then refused); "
                             "default: the paper's endoscope axis")


def design_file(args, fixed: dict) -> DesignFile | None:
    """The file of ``--design``, read and checked; ``None`` without the option.

    ``fixed`` maps each option the file replaces (``"--N"``) to its attribute of ``args`` (``"N"``),
    whose default must be ``None``: an option given with ``--design`` is refused (``ValueError``).
    """
    if args.design is None:
        return None
    given = [option for option, dest in fixed.items() if getattr(args, dest) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --design {args.design}: the design file holds "
                         f"the design (a value it leaves out is the file's default, not the option's); change the "
                         f"file or leave out {', '.join(given)}")
    return load_design(args.design)


def record(design: ControllerDesign, source: DesignFile | None) -> dict:
    """The ``"design"`` entry of a command's JSON: the file's record (:meth:`DesignFile.record
    <repswitch.io.designfile.DesignFile.record>`, ``design`` being the file's), else
    :func:`~repswitch.io.designfile.design_record` of ``design``."""
    return source.record() if source is not None else design_record(design)


def shortest_period(model, q) -> int:
    """The smallest ``N`` a design of ``model`` and ``q`` admits, ``max(m + d, 2 d - 1)``: ``P̂^-1 Q z^-N``
    causal (eq. (2), :class:`~repswitch.prc.RepetitiveController`) and the detector ``S`` (11) causal
    (:mod:`repswitch.switching`)."""
    return max(q.m + model.d, 2 * model.d - 1)


def check_period(N: int, option: str, model, q, longest: int | None = None, why: str = "") -> int:
    """``N`` if ``shortest_period(model, q) <= N <= longest`` (``longest`` ``None``: no upper bound);
    otherwise a ``ValueError`` naming ``option``, the allowed range and, for the upper bound, ``why``."""
    shortest = shortest_period(model, q)
    if longest is not None and longest < shortest:
        raise ValueError(f"{option} cannot be chosen: {why}, so N <= {longest}, but the causal PRC and detector "
                         f"need N >= {shortest}")
    if N < shortest or (longest is not None and N > longest):
        allowed = f"in [{shortest}, {longest}]" if longest is not None else f">= {shortest}"
        reasons = [f"N must be >= m + d = {q.m} + {model.d} = {q.m + model.d} (P̂^-1 Q z^-N causal) and >= 2 d - 1 = "
                   f"{2 * model.d - 1} (the detector S (11) causal)"]
        if longest is not None and N > longest:
            reasons.append(why)
        raise ValueError(f"{option} must be an integer {allowed}, got {N}: {'; '.join(reasons)}")
    return N


def stabilising_gains(model) -> list[tuple[float, float]]:
    """The intervals of static gains ``C`` for which ``1 + P̂ C`` has no pole outside the unit circle
    (:func:`repswitch.closedloop.check_stabilises` accepts them), ``P̂`` being ``model``.

    A pole crosses the unit circle at ``z = e^{j w}`` for the real gains ``C = -1 / P̂(e^{j w})`` at
    the frequencies where ``P̂(e^{j w})`` is real (and ``C = 0`` on a model with integral effect,
    whose pole ``z = 1`` is on the circle); between two consecutive such gains the number of poles
    outside the circle is constant, so one gain in between decides the interval.  Each interval is
    closed (a pole on the circle is allowed); ``-inf`` or ``inf`` as an end: unbounded.
    """
    from scipy.optimize import brentq

    from ..closedloop import check_stabilises

    def response(w):
        return model.frequency_response(np.asarray(w, dtype=float) / model.Ts)

    w = np.linspace(0.0, math.pi, 20001)[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        imag = response(w).imag
        crossings = [w[-1]] + [brentq(lambda x: response(x).imag, w[i], w[i + 1])
                               for i in np.flatnonzero(np.sign(imag[:-1]) * np.sign(imag[1:]) < 0)]
        values = response(np.asarray(crossings))
    gains = {0.0} if model.has_integral_effect() else {float(-1.0 / response(0.0).real)}
    gains |= {float(-1.0 / g.real) for g in values if np.isfinite(g) and g.real != 0}
    edges = sorted(g for g in gains if math.isfinite(g))

    def stable(c):
        try:
            check_stabilises(model, c, "C")
        except ValueError:
            return False
        return True

    span = max(1.0, abs(edges[0]), abs(edges[-1]))
    bounds = [-math.inf] + edges + [math.inf]
    probes = [edges[0] - span] + [0.5 * (a + b) for a, b in zip(edges, edges[1:])] + [edges[-1] + span]
    out = []
    for (lo, hi), probe in zip(zip(bounds, bounds[1:]), probes):
        if stable(probe):
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
    return out


def _inward(value: float, up: bool) -> str:
    """``value`` with 4 significant digits, rounded towards the inside of its interval (up for a lower
    end): every gain the text shows as allowed is allowed."""
    if value == 0 or math.isinf(value):
        return f"{value:g}"
    scale = 10.0 ** (math.floor(math.log10(abs(value))) - 3)
    return f"{(math.ceil(value / scale) if up else math.floor(value / scale)) * scale:.4g}"


def gain_range(model, name: str = "C") -> str:
    """The gains of :func:`stabilising_gains` as text, e.g. ``"in [0, 11.12]"`` (4 digits, rounded inwards)."""
    def interval(lo, hi):
        if math.isinf(lo) and math.isinf(hi):
            return "any real number"
        if math.isinf(lo):
            return f"<= {_inward(hi, False)}"
        if math.isinf(hi):
            return f">= {_inward(lo, True)}"
        return f"in [{_inward(lo, True)}, {_inward(hi, False)}]"

    intervals = stabilising_gains(model)
    if not intervals:
        return f"a dynamic controller: no gain {name} keeps every pole of 1 + P̂ {name} inside the unit circle"
    return " or ".join(interval(lo, hi) for lo, hi in intervals)


def checked_design(make, model, gains: dict):
    """``make()``, the design a command analyses, built before anything is computed or printed.

    ``gains`` maps each gain of the design that an option sets (``"C"``, ``"Cref"``) to the option as
    given (``"--C 20"``, ``"--gains entry 40"``).  The design refuses a gain that destabilises the model
    ``model`` with a ``ValueError`` whose message starts with the gain's name (the convention of
    ``repswitch._validate``); it is raised again naming the option and the gains allowed
    (:func:`gain_range`), the design's reason kept.  Other refusals are raised as they are.
    """
    try:
        return make()
    except ValueError as exc:
        reason = str(exc)
        name = reason.split(" ", 1)[0]
        if name not in gains:
            raise
        raise ValueError(f"{gains[name]}: {name} must be {gain_range(model, name)} for the model P̂ "
                         f"(Ts = {model.Ts:g} s) ({reason})") from None
