"""What one Lyapunov test costs, estimated before it is built, and the limits a request must keep.

A test of the endoscope loop with a PRC of ``N`` samples works on ``n = 2 N + 10`` states
(:data:`ENDOSCOPE_STATES`; the PRC's ring of ``N`` samples and the ``N + d`` samples of
the plant model's delay line, plus ``Q`` and ``C``).  Its cost grows as a power of ``n``, with
an exponent that depends on the backend:

* kyp: time ``n^3.5`` (Riccati equations of order ``n``, QZ), memory ``n``;
* cvxpy: time ``n^5`` (interior point on ``n (n + 1) / 2`` unknowns), memory ``n^3.3`` (dense
  KKT systems);
* first-order: time ``n^2`` (iterations of ``n x n`` eigenvalues), memory ``n^1.2``.

The reference points were measured with ``repswitch certify`` on the 2-core machine of this
repository (1 BLAS thread; kyp: 30 s and 0.4 GB at ``N = 125``, 418 s and 0.4 GB at ``N = 250``
under a load of about 2x; cvxpy: 39 s and 1.1 GB at ``N = 15``, 116 s and 2.2 GB at ``N = 20``, 8.7 GB and
still running after 5 min at ``N = 30``; first-order: 28 s at ``N = 15``, 103 s at ``N = 60``, more
than 10 min at ``N = 125``, 0.2 GB),
and building the loop itself takes 1.4 s at ``N = 125``, 13 s at ``N = 500`` and 5 min at
``N = 2000``.  The switched test (two Lyapunov matrices, more vertex conditions) is counted
:data:`SWITCHED_FACTOR` times the quadratic one.

Another design (``--design FILE``) has ``n = k N + c`` states (:class:`StateCount`): each sample of
the period adds a state to every shift register of ``N`` samples in the loop, ``k = 2`` for the paper's
law (Figs. 9-10) and ``k = 4`` for the memory gate (the PRC's delay and memory, the event's reference
and the event memory, :func:`~repswitch.closedloop.switched_loop`); the constant ``c`` holds the
design's model, ``Q`` and ``C``.  Both are counted on the design's own loop, built at its two shortest
periods (:func:`loop_states`).

The estimates are orders of magnitude, not promises: they are used to refuse, before any
work, a request that would run for hours or exhaust the memory (:func:`check_budget`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from .._validate import check_choice, check_int, check_positive
from .design import shortest_period

__all__ = ["Cost", "COSTS", "LOOP_BUILD", "SWITCHED_FACTOR", "MAX_SECONDS", "max_bytes",
           "StateCount", "ENDOSCOPE_STATES", "endoscope_loop_states", "loop_states", "estimate", "check_budget"]


@dataclass(frozen=True)
class Cost:
    """``seconds = seconds_ref (n / n_ref)^time_exponent``, ``bytes = bytes_ref (n / n_ref)^memory_exponent``."""

    n_ref: int
    seconds_ref: float
    time_exponent: float
    bytes_ref: float
    memory_exponent: float

    def at(self, n: int) -> tuple[float, float]:
        """``(seconds, bytes)`` at ``n`` states."""
        r = n / self.n_ref
        return self.seconds_ref * r ** self.time_exponent, self.bytes_ref * r ** self.memory_exponent


#: Measured cost of one test of each backend (see the module docstring), quadratic kind.
COSTS = {
    "kyp": Cost(260, 30.0, 3.5, 0.4e9, 1.0),
    "cvxpy": Cost(40, 39.0, 5.0, 1.1e9, 3.3),
    "first-order": Cost(130, 103.0, 2.0, 0.18e9, 1.2),
}
#: Building the loop's two modes (python-control ``interconnect``) at ``n`` states.
LOOP_BUILD = Cost(1010, 13.0, 2.3, 0.05e9, 2.0)
#: The switched test costs about this many quadratic tests.
SWITCHED_FACTOR = 4.0
#: Longest request accepted, s.
MAX_SECONDS = 3600.0


def max_bytes() -> float:
    """Half of the machine's physical memory (12 GB on the 24 GB machine of this repository)."""
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):   # not a POSIX system: assume 8 GB
        return 8e9


@dataclass(frozen=True)
class StateCount:
    """``n = per_sample N + offset``: the states of a loop with a PRC of ``N`` samples."""

    per_sample: int
    offset: int

    def at(self, N: int) -> int:
        """States at the period ``N``."""
        return self.per_sample * check_int(N, "N", minimum=1) + self.offset


#: The endoscope loop of the paper's design (``C = 4``, the paper's ``Q``, the law (11)).
ENDOSCOPE_STATES = StateCount(2, 10)


def endoscope_loop_states(N: int) -> int:
    """States of the endoscope loop with a PRC of ``N`` samples, both realisations of the gain
    error (:func:`~repswitch.robustness.polytope.loop_polytope` with its defaults)."""
    return ENDOSCOPE_STATES.at(N)


def loop_states(design) -> StateCount:
    """The :class:`StateCount` of the loop of ``design`` (a :class:`~repswitch.design.ControllerDesign`),
    read off the loop itself (:meth:`~repswitch.design.ControllerDesign.mode_matrices`) at the two shortest
    periods the design allows, ``N0 = max(m + d, 2 d - 1)`` (:func:`~repswitch.cli.design.shortest_period`:
    the PRC and the detector (11) causal) and ``N0 + 1``; the loops are built from shift registers, so the
    count is affine in ``N`` from ``N0`` on."""
    from dataclasses import replace

    N0 = shortest_period(design.model, design.q)
    n0, n1 = (replace(design, N=N).mode_matrices(0.0)[0].shape[0] for N in (N0, N0 + 1))
    return StateCount(n1 - n0, n0 - (n1 - n0) * N0)


def estimate(n: int, backend: str, kind: str = "quadratic", build: bool = True) -> tuple[float, float]:
    """``(seconds, bytes)`` of one test on ``n`` states (and of building the loop, if ``build``)."""
    n = check_int(n, "n", minimum=1)
    check_choice(backend, "backend", COSTS)
    check_choice(kind, "kind", ("quadratic", "switched"))
    seconds, nbytes = COSTS[backend].at(n)
    if kind == "switched":
        seconds, nbytes = SWITCHED_FACTOR * seconds, 2.0 * nbytes
    if build:
        b_seconds, b_bytes = LOOP_BUILD.at(n)
        seconds, nbytes = seconds + b_seconds, max(nbytes, b_bytes)
    return seconds, nbytes


def _largest_N(backend: str, kind: str, limit_s: float, limit_b: float, states: StateCount) -> int:
    """Largest ``N`` whose estimate on ``states.at(N)`` states stays within both limits (at least 1)."""
    lo, hi = 1, 1
    while all(e <= lim for e, lim in zip(estimate(states.at(hi), backend, kind), (limit_s, limit_b))):
        lo, hi = hi, 2 * hi
        if hi > 10 ** 7:
            return lo
    while hi - lo > 1:
        mid = (lo + hi) // 2
        ok = all(e <= lim for e, lim in zip(estimate(states.at(mid), backend, kind), (limit_s, limit_b)))
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo


def _human(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    hours = seconds / 3600
    return f"{hours:.0f} h" if hours < 1e6 else f"{hours:.3g} h"


def check_budget(N: int, backend: str, kind: str = "quadratic", tests: int = 1, name: str = "--N",
                 max_seconds: float = MAX_SECONDS, max_memory: float | None = None, fixed_seconds: float = 0.0,
                 what: str | None = None, states: StateCount = ENDOSCOPE_STATES) -> tuple[float, float]:
    """Refuse a request of ``tests`` tests of the loop of ``states.at(N)`` states (default: the
    endoscope loop, :data:`ENDOSCOPE_STATES`; another design: :func:`loop_states`) that is
    estimated to run longer than ``max_seconds`` or to need more than ``max_memory`` bytes (default
    :func:`max_bytes`); return the estimate ``(seconds, bytes)`` otherwise.

    ``fixed_seconds``: time the request spends on top of its tests whatever ``N`` (e.g. the time
    budgets of the pieces of a dwell map); ``what``: the request in the message (default: the tests).

    Raises
    ------
    ValueError
        Naming ``name``, the estimate, the limits and the largest ``N`` within them.
    """
    tests = check_int(tests, "tests", minimum=1)
    limit_s = check_positive(max_seconds, "max_seconds")
    limit_b = check_positive(max_bytes() if max_memory is None else max_memory, "max_memory")
    fixed = float(fixed_seconds)
    if not fixed >= 0:
        raise ValueError(f"fixed_seconds must be >= 0, got {fixed_seconds!r}")
    n = states.at(N)
    seconds, nbytes = estimate(n, backend, kind)
    seconds = seconds * tests + fixed
    if seconds > limit_s or nbytes > limit_b:
        largest = _largest_N(backend, kind, max(limit_s - fixed, 1e-9) / tests, limit_b, states)
        if what is None:
            what = f"{tests} {kind} tests" if tests > 1 else f"the {kind} test"
        raise ValueError(f"{name} {N}: {what} with the {backend} backend on the loop's {n} states would need about "
                         f"{_human(seconds)} and {nbytes / 1e9:.1f} GB (measured costs, "
                         f"repswitch.cli.budget); the limits are {_human(limit_s)} and {limit_b / 1e9:.0f} GB, "
                         f"{name} <= {largest} with this backend")
    return seconds, nbytes
