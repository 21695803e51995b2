"""Which Lyapunov inequalities a test imposes at the vertices of the polytope.

A condition ``(i, mode, end, j)`` reads ``P_i - A_mode(d_end)' P_j A_mode(d_end) > 0`` with
``d_0 = delta_min`` and ``d_1 = delta_max``:

* ``"quadratic"`` — one ``P`` for both modes, eq. (16) of the paper:
  ``(0, m, e, 0)`` for every mode ``m`` and end ``e``;
* ``"switched"`` — one ``P_m`` per mode (switched Lyapunov function
  ``V(x, sigma) = x' P_sigma x``), Daafouz, Riedinger and Iung, IEEE TAC 47(11), 2002,
  Theorem 2: ``P_m - A_m' P_k A_m > 0`` for every pair of modes ``(m, k)``, at both ends.

For a fixed set of ``P`` every condition is convex in ``delta`` (``x' A' P A x`` is a convex
quadratic of ``delta``), so holding at both ends it holds on the whole interval.
"""
from __future__ import annotations

from .._validate import check_choice
from .polytope import AffineModes

__all__ = ["KINDS", "lyapunov_conditions", "n_certificates", "vertex_conditions"]

KINDS = ("quadratic", "switched")


def n_certificates(kind: str, n_modes: int) -> int:
    """Number of Lyapunov matrices of a test."""
    check_choice(kind, "test kind", KINDS)
    return 1 if kind == "quadratic" else n_modes


def lyapunov_conditions(kind: str, n_modes: int, ends=(0, 1)) -> list[tuple[int, int, int, int]]:
    """The ``(i, mode, end, j)`` conditions of a test (see module docstring)."""
    if n_certificates(kind, n_modes) == 1:
        return [(0, m, e, 0) for e in ends for m in range(n_modes)]
    return [(m, m, e, k) for e in ends for m in range(n_modes) for k in range(n_modes)]


def vertex_conditions(modes: AffineModes, kind: str, delta_min: float, delta_max: float):
    """The conditions as ``(i, A, j)`` triples with the vertex matrices (for :func:`recheck`)."""
    ends = (0,) if delta_min == delta_max else (0, 1)
    deltas = (delta_min, delta_max)
    return [(i, modes.A0[m] + deltas[e] * modes.Ad[m], j)
            for i, m, e, j in lyapunov_conditions(kind, modes.n_modes, ends)]
