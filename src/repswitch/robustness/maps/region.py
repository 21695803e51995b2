"""The Fig. 8 map over feedback gains and the certified region of the ``(delta_min, delta_max)`` plane.

For each gain ``C`` the loop's polytope (:func:`~repswitch.robustness.polytope.loop_polytope`) is built for the
design with that gain, ``dataclasses.replace(design, C=C)`` (the paper: ``ControllerDesign.paper(15)``,
its ``Q``, the endoscope axis), the per-mode
spectral-radius interval (:mod:`repswitch.robustness.bounds.spectral`) bounds the search from outside, and the search of
:mod:`repswitch.robustness.maps.search` finds the largest certified interval.  :func:`region_boundary` traces, for one
gain, the whole boundary of the certified region: for each upper bound ``delta_max`` on a grid,
the lowest certifiable ``delta_min``.
"""
from __future__ import annotations

import numbers

import time
from dataclasses import dataclass, field, replace

from ..._validate import check_choice, check_finite, check_positive
from ..quadratic.firstorder import FirstOrderTest
from ..quadratic.kyp import MultiplierTest
from ..certificate import DEFAULT_MARGIN
from ..quadratic.lmi import LMITest
from ..polytope import AffineModes
from .search import METHODS, Recorder, bisection_leg, search_interval
from ..bounds.spectral import mode_intervals

__all__ = ["BACKENDS", "MapSettings", "default_backend", "make_test", "search_limits", "gain_map", "region_boundary"]

BACKENDS = ("kyp", "first-order", "cvxpy")


def default_backend(kind: str) -> str:
    """``"kyp"`` for the quadratic test (16), ``"first-order"`` for the switched test."""
    return "kyp" if kind == "quadratic" else "first-order"


def make_test(modes: AffineModes, kind: str = "quadratic", backend: str | None = None,
              margin: float = DEFAULT_MARGIN, **options):
    """A Lyapunov test callable ``test(delta_min, delta_max)``.

    ``backend=None`` is :func:`default_backend` of ``kind``.

    ``backend="kyp"`` is :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` (quadratic test only: a multiplier on
    the frequency response and a Riccati certificate; fast at any ``N``),
    ``"first-order"`` is :class:`~repswitch.robustness.quadratic.firstorder.FirstOrderTest` (quadratic or switched, any ``N``,
    slow to decide near the boundary), ``"cvxpy"`` is :class:`~repswitch.robustness.quadratic.lmi.LMITest` (interior point,
    small ``N``, the reference).
    """
    if backend is None:
        backend = default_backend(kind)
    if backend == "kyp":
        if kind != "quadratic":
            raise ValueError(f"the kyp backend tests the quadratic condition (16) only, got kind {kind!r}; "
                             "use backend 'first-order' or 'cvxpy' for the switched test")
        return MultiplierTest(modes, margin, **options)
    if backend == "first-order":
        return FirstOrderTest(modes, kind, margin, **options)
    if backend == "cvxpy":
        return LMITest(modes, kind, margin, **options)
    raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")


def search_limits(modes: AffineModes, intervals=None) -> tuple[float, float]:
    """Intersection of the per-mode spectral-radius intervals (clipped to ``[-1.5, 1.5]``).

    ``intervals``: the per-mode intervals if already computed (``mode_intervals(modes, reach=1.5)``).
    """
    if intervals is None:
        intervals = mode_intervals(modes, reach=1.5)
    lo = max(a for a, _ in intervals)
    hi = min(b for _, b in intervals)
    return (max(lo, -1.5), min(hi, 1.5))


@dataclass(frozen=True)
class MapSettings:
    """How the largest certified interval of one gain is searched (everything of a map but the design).

    Parameters
    ----------
    method : {"linear", "bisection", "screened"}
        Search of :func:`~repswitch.robustness.maps.search.search_interval` (the paper: ``"linear"``).
    kind : {"quadratic", "switched"}
        Lyapunov test (:mod:`repswitch.robustness.conditions`): (16) or the switched test.
    backend : {"kyp", "first-order", "cvxpy"} or None
        Solver of :func:`make_test`; ``None``: :func:`default_backend` of ``kind``.
    margin : float
        Strictness margin of the test (:data:`~repswitch.robustness.certificate.DEFAULT_MARGIN`).
    step, tol : float, > 0
        Step of the linear search (paper: 0.025) and resolution of the bisection (0.001).
    options : dict
        Further keyword arguments of the test (:func:`make_test`).
    """

    method: str = "bisection"
    kind: str = "quadratic"
    backend: str | None = None
    margin: float = DEFAULT_MARGIN
    step: float = 0.025
    tol: float = 0.001
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        check_choice(self.method, "method", METHODS)
        object.__setattr__(self, "options", dict(self.options))


def gain_map(design, gains, settings: MapSettings = MapSettings(), gain_at: str = "input",
             progress=None, designs: dict | None = None) -> list[dict]:
    """Largest certified interval for every gain: the data behind Fig. 8.

    Parameters
    ----------
    design : ControllerDesign
        The design whose feedback gain ``C`` is swept: gain ``C`` is analysed on
        ``dataclasses.replace(design, C=C)`` (the paper: ``ControllerDesign.paper(15)``).  Its ``C``
        must be a gain: a dynamic ``C`` (a PI, ...) is refused, the map would replace it by gains.
    gains : sequence of float
        The feedback gains ``C``; a gain that does not stabilise the model gives a row with
        ``certified_nominal`` False and the reason in ``note``.
    settings : MapSettings
        Test and search of every gain.
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation (:func:`~repswitch.robustness.polytope.loop_polytope`).
    progress : callable, optional
        Called with one line of text per test (:func:`~repswitch.robustness.maps.search.search_interval`).
    designs : dict, optional
        Designs by gain shared between maps of the same ``design``: gain ``C`` is analysed on
        ``designs[C]`` when present, and the design made for it is stored there, so that several maps
        (other settings, the other ``gain_at``) build each loop once, in the design's memo of mode
        matrices (:meth:`~repswitch.design.ControllerDesign.mode_matrices`); the numbers are those of
        new designs.

    Returns
    -------
    list of dict
        One per gain: ``C``, ``delta_min``, ``delta_max``, ``solves``, ``seconds``,
        ``spectral_min``, ``spectral_max`` (necessary bounds), ``certified_nominal``.
    """
    gains = [check_finite(C, f"gains[{i}]") for i, C in enumerate(gains)]
    if not gains:
        raise ValueError("gains must contain at least one gain")
    if not isinstance(design.C, numbers.Real):
        raise ValueError(f"gain_map sweeps a gain C: the design's C is a {type(design.C).__name__}; map the designs "
                         "dataclasses.replace(design, C=k * C) yourself to scale a dynamic C")
    s = settings
    rows = []
    for C in gains:
        if progress is not None:
            progress(f"C = {C:g}:")
        start = time.perf_counter()
        gain_design = designs.get(C) if designs is not None else None
        if gain_design is None:
            try:
                gain_design = replace(design, C=C)
            except ValueError as exc:  # C does not stabilise the model: nothing to certify
                rows.append({"C": C, "delta_min": 0.0, "delta_max": 0.0, "solves": 0,
                             "seconds": time.perf_counter() - start, "spectral_min": 0.0, "spectral_max": 0.0,
                             "certified_nominal": False, "note": str(exc)})
                continue
            if designs is not None:
                designs[C] = gain_design
        modes = gain_design.polytope(gain_at)
        try:
            limits = search_limits(modes)
        except ValueError as exc:  # nominal loop unstable: nothing to certify
            rows.append({"C": C, "delta_min": 0.0, "delta_max": 0.0, "solves": 0,
                         "seconds": time.perf_counter() - start, "spectral_min": 0.0, "spectral_max": 0.0,
                         "certified_nominal": False, "note": str(exc)})
            continue
        test = make_test(modes, s.kind, s.backend, s.margin, **s.options)
        res = search_interval(test, s.method, step=s.step, tol=s.tol, limits=limits, progress=progress)
        row = res.summary()
        row.update({"C": C, "seconds": time.perf_counter() - start, "spectral_min": limits[0],
                    "spectral_max": limits[1]})
        rows.append(row)
        if progress is not None:
            progress(f"C = {C:g}: [{row['delta_min']:+.4f}, {row['delta_max']:+.4f}] "
                     f"({row['solves']} solves, {row['seconds']:.1f} s)")
    return rows


def region_boundary(test, limits, uppers, tol: float = 0.001, progress=None) -> list[tuple[float, float]]:
    """Boundary of the certified region in the ``(delta_min, delta_max)`` plane.

    Parameters
    ----------
    test : callable
        ``test(delta_min, delta_max)`` (:func:`make_test`).
    limits : (float, float)
        Necessary bounds (:func:`search_limits`).
    uppers : sequence of float
        Grid of ``delta_max >= 0`` values.
    tol : float
        Resolution of each bisection.

    Returns
    -------
    list of (delta_max, lowest certified delta_min)
        Stops at the first ``delta_max`` for which ``[0, delta_max]`` is not certified.
    """
    tol = check_positive(tol, "tol")
    check = Recorder(test, progress)
    boundary = []
    for b in sorted(float(u) for u in uppers):
        if b < 0 or b >= limits[1]:
            raise ValueError(f"uppers must lie in [0, {limits[1]:.4f}) (the spectral bound), got {b}")
        ok, m = check(0.0, b, "corner")
        if not ok:
            break
        a = bisection_leg(check, lambda h, b=b: (-h, b), tol, "boundary", -limits[0], m)
        boundary.append((b, -a))
    return boundary
