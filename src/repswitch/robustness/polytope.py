"""The uncertain switched loop as a polytope of matrices, paper §III-B.

The gain error ``delta`` of ``P = (1 + delta) P̂`` (eq. (21)) enters the closed-loop
state matrices of both switch modes affinely, ``A_i(delta) = A_i0 + delta A_id``, so for
``delta`` in ``[delta_min, delta_max]`` each ``A_i`` lies in the segment (polytope) spanned
by its two vertices ``A_i(delta_min)`` and ``A_i(delta_max)``: the LMIs (16) are written at
the ``2 x 2`` vertices.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._validate import check_finite
from ..plants import check_gain_at
from .linalg import sym

__all__ = ["AffineModes", "affine_modes", "loop_polytope", "check_interval"]


def check_interval(delta_min, delta_max) -> tuple[float, float]:
    """Validate an uncertainty interval ``delta_min <= delta_max``; return it as floats."""
    lo = check_finite(delta_min, "delta_min")
    hi = check_finite(delta_max, "delta_max")
    if lo > hi:
        raise ValueError(f"delta_min must be <= delta_max, got delta_min = {lo} > delta_max = {hi}")
    return lo, hi


@dataclass(frozen=True)
class AffineModes:
    """Switch modes ``A_i(delta) = A0[i] + delta * Ad[i]`` of an uncertain switched system.

    Parameters
    ----------
    A0 : tuple of (n, n) arrays
        Mode matrices at ``delta = 0`` (for the endoscope loop: switch open, closed).
    Ad : tuple of (n, n) arrays
        Their derivatives with respect to ``delta`` (zero for a certain system).
    """

    A0: tuple
    Ad: tuple

    def __post_init__(self):
        A0 = tuple(np.array(a, dtype=float) for a in self.A0)
        Ad = tuple(np.array(a, dtype=float) for a in self.Ad)
        if not A0 or len(A0) != len(Ad):
            raise ValueError(f"A0 and Ad must be non-empty and of equal length, got {len(A0)} and {len(Ad)}")
        n = A0[0].shape[0]
        for a in A0 + Ad:
            if a.shape != (n, n):
                raise ValueError(f"every mode matrix must be {n}x{n}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError("mode matrices must be finite")
        object.__setattr__(self, "A0", A0)
        object.__setattr__(self, "Ad", Ad)

    @classmethod
    def certain(cls, *matrices) -> "AffineModes":
        """Modes that do not depend on ``delta`` (e.g. a plain matrix pair)."""
        return cls(tuple(matrices), tuple(np.zeros_like(np.asarray(m, dtype=float)) for m in matrices))

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A0[0].shape[0]

    @property
    def n_modes(self) -> int:
        """Number of switch modes."""
        return len(self.A0)

    @property
    def sha256(self) -> str:
        """SHA-256 of the float64 bytes of every ``A0[i]`` and ``Ad[i]`` (C order): the identity of
        the system, equal for a system built again bit for bit (same code, same platform)."""
        digest = hashlib.sha256(np.int64(self.n).tobytes() + np.int64(self.n_modes).tobytes())
        for a in self.A0 + self.Ad:
            digest.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
        return digest.hexdigest()

    def at(self, delta: float) -> list[np.ndarray]:
        """``[A_1(delta), A_2(delta), ...]``."""
        delta = check_finite(delta, "delta")
        return [a0 + delta * ad for a0, ad in zip(self.A0, self.Ad)]

    def vertices(self, delta_min: float, delta_max: float) -> list[np.ndarray]:
        """The ``A_ij`` of (16): every mode ``i`` at both ends ``j`` of the interval."""
        lo, hi = check_interval(delta_min, delta_max)
        return [a for d in ((lo,) if lo == hi else (lo, hi)) for a in self.at(d)]

    def transformed(self, S: np.ndarray) -> "AffineModes":
        """The same system in the coordinates ``z = S x``: ``A -> S A S^-1``."""
        S = np.asarray(S, dtype=float)
        Sinv = np.linalg.inv(S)
        return AffineModes(tuple(S @ a @ Sinv for a in self.A0), tuple(S @ a @ Sinv for a in self.Ad))

    def lyapunov_scaled(self, delta: float = 0.0) -> tuple["AffineModes", np.ndarray]:
        """Rescale the state by the nominal modes' Lyapunov function.

        ``P0 = sum_i X_i`` with ``A_i(delta)' X_i A_i(delta) - X_i = -I`` sums the modes'
        Lyapunov matrices (not necessarily a common one); ``S = P0^(1/2)`` makes ``P = I`` the
        starting guess and
        keeps the certificate ``P`` of (16) well conditioned (in the raw coordinates its
        trace under ``P >= I`` is ~1e5).  Definiteness is invariant under the congruence
        ``P_raw = S' P S``.  Returns the scaled modes and ``S``.
        """
        P0 = sum(scipy.linalg.solve_discrete_lyapunov(a.T, np.eye(self.n)) for a in self.at(delta))
        w, V = np.linalg.eigh(sym(P0))
        if w.min() <= 0:
            raise ValueError(f"the modes at delta = {delta} are not all Schur stable: no Lyapunov scaling")
        S = (V * np.sqrt(w)) @ V.T
        return self.transformed(S), S


def affine_modes(matrices) -> AffineModes:
    """The :class:`AffineModes` of a loop whose mode matrices ``matrices(delta)`` are affine in ``delta``.

    Built from ``delta = 0`` and ``delta = 1``; affinity is checked at ``delta = -0.5`` (relative
    residual at most 1e-9).
    """
    A0 = matrices(0.0)
    A1 = matrices(1.0)
    modes = AffineModes(A0, tuple(b - a for a, b in zip(A0, A1)))
    err = max(np.abs(c - m).max() for c, m in zip(matrices(-0.5), modes.at(-0.5)))
    if err > 1e-9 * max(1.0, max(np.abs(a).max() for a in A0)):
        raise ValueError(f"the closed loop is not affine in delta (residual {err:.2e})")
    return modes


def loop_polytope(design, gain_at: str = "input") -> AffineModes:
    """The modes of a design's loop (Figs. 9, 10) as an :class:`AffineModes`.

    Built by :func:`affine_modes` from the design's mode matrices ``design.mode_matrices(delta,
    gain_at)`` (:meth:`repswitch.design.ControllerDesign.mode_matrices`, i.e.
    :func:`repswitch.closedloop.mode_matrices`).  ``design.polytope(gain_at)`` is the same.

    Parameters
    ----------
    design : AnalysedDesign
        The design (:class:`~repswitch.design.ControllerDesign`, e.g.
        ``ControllerDesign.paper(15, C)`` for the paper's LMI map, or
        :class:`~repswitch.predictive.design.PredictiveDesign`): anything with a method
        ``mode_matrices(delta, gain_at)`` returning the two mode matrices.
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation (same transfer function).
    """
    if not callable(getattr(design, "mode_matrices", None)):
        raise ValueError(f"design must be a design with mode_matrices(delta, gain_at), got {type(design).__name__}")
    check_gain_at(gain_at)
    return affine_modes(lambda delta: design.mode_matrices(delta, gain_at))
